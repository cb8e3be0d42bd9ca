"""Batched DAgger (Ross, Gordon & Bagnell 2011) from the classical expert: Stage 1 imitation of paper §3.1.1.

Round k (k = 0, 1, ...):

1. **Collect.** B sims of the task (:class:`usv_mj.envs.RslRlVecEnv`, auto-reset) run ``steps_per_round``
   decisions (0.1 s each). At every decision the expert (:class:`usv_mj.control.BaselineController`, on the
   core's perception) labels the current state; the env is driven by the mixture policy
   π_k = β_k π* + (1 − β_k) π̂_k, drawn per sim and decision, with β_k = ``beta_decay`` ** k: the expert alone
   in round 0 (behaviour cloning), then more and more the student's mean action. Each (observation, label) pair
   enters the aggregated dataset D (bounded: ``dataset_size`` samples, the oldest replaced first). The
   observation normalisers of actor and critic are updated with the visited observations.
2. **Fit.** ``updates`` Adam steps on mini-batches of D: the actor's mean action regressed on the labels
   (``mse``: the mean squared error; ``nll``: the Gaussian negative log-likelihood, which also fits the std).
3. **Evaluate.** The student's mean action over a fixed seeded episode set (:func:`run_episodes`).

Reproducibility: round k depends only on (task, seed, k), the weights and D at its start: its sims are the global
sims ``TRAIN_SIM_BASE + k·B + b`` of :class:`~usv_mj.tasks.core.MaritimeEnv` (never the evaluation episodes
0..E−1), its draws come from a generator seeded by (seed, k), and the expert starts fresh. So a run resumed from
the checkpoint of round k gives the same weights as an uninterrupted run (one torch thread).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np
import torch
import torch.nn.functional as F
from tensordict import TensorDict

from training.checkpoint import build_models, model_infos
from training.model_config import ModelConfig
from training.policy import actor_controller
from usv_mj.tasks.config import TaskConfig
from usv_mj.validation import check_choice, check_range

LOSSES = ("mse", "nll")
TRAIN_SIM_BASE = 1_000_000
"""Global sim index of round 0's first training sim (evaluation uses episodes 0..E−1, see the module doc)."""
LABEL = "expert_action"


@dataclasses.dataclass(frozen=True)
class DaggerConfig:
    """DAgger settings (module docstring)."""

    rounds: int = 4
    """DAgger rounds (the first one is behaviour cloning)."""
    steps_per_round: int = 1500
    """Decisions per sim per round (0.1 s each: 150 s); long enough that episodes end (they last up to 400 s)."""
    label_every: int = 1
    """Keep one labelled decision in ``label_every`` per sim (sim b keeps the decisions t with (t + b) % label_every
    == 0): consecutive decisions 0.1 s apart are nearly the same state, so long rounds fit a bounded dataset. The
    expert and the env still run every decision."""
    beta_decay: float = 0.5
    """β_k = beta_decay ** k, the probability that the expert acts in round k."""
    dataset_size: int = 200_000
    """Capacity of the aggregated dataset in samples (oldest replaced first)."""
    updates: int = 300
    """Gradient steps per round."""
    batch_size: int = 512
    """Samples per gradient step."""
    learning_rate: float = 1e-3
    """Adam learning rate."""
    loss: str = "mse"
    """``mse`` (mean action) or ``nll`` (Gaussian negative log-likelihood, mean and std)."""
    max_grad_norm: float = 1.0
    """Gradient-norm clip."""
    eval_episodes: int = 32
    """Episodes of the fixed evaluation set (indices 0..E−1 with the run's seed)."""
    eval_num_envs: int = 16
    """Sims stepped together in the evaluation (only the speed depends on it)."""

    def __post_init__(self) -> None:
        owner = "DaggerConfig"
        for name, high in (("rounds", 100_000), ("steps_per_round", 1_000_000), ("label_every", 1000),
                           ("dataset_size", 100_000_000),
                           ("updates", 10_000_000), ("batch_size", 1_000_000), ("eval_episodes", 1_000_000),
                           ("eval_num_envs", 4096)):
            check_range(owner, name, getattr(self, name), 1, high, integer=True)
        check_range(owner, "beta_decay", self.beta_decay, 0.0, 1.0)
        check_range(owner, "learning_rate", self.learning_rate, 0.0, 1.0, low_open=True)
        check_range(owner, "max_grad_norm", self.max_grad_norm, 0.0, float("inf"), low_open=True)
        check_choice(owner, "loss", self.loss, LOSSES)

    def beta(self, k: int) -> float:
        """β_k: the share of decisions the expert takes in round k (1 in round 0)."""
        return float(self.beta_decay ** k)


class Dataset:
    """The aggregated dataset D: a ring of ``capacity`` (observation groups, expert label) samples."""

    def __init__(self, capacity: int):
        self.capacity, self.count, self.cursor = int(capacity), 0, 0
        self.storage: TensorDict | None = None

    def add(self, batch: TensorDict) -> None:
        n = batch.batch_size[0]
        if n == 0:
            return
        if self.storage is None:
            self.storage = TensorDict({k: torch.zeros((self.capacity, *v.shape[1:]), dtype=v.dtype)
                                       for k, v in batch.items()}, batch_size=[self.capacity])
        index = (self.cursor + torch.arange(n)) % self.capacity
        self.storage[index] = batch
        self.cursor = int((self.cursor + n) % self.capacity)
        self.count = min(self.count + n, self.capacity)

    def sample(self, size: int, generator: torch.Generator) -> TensorDict:
        return self.storage[torch.randint(self.count, (size,), generator=generator)]

    def state_dict(self) -> dict:
        stored = None if self.storage is None else self.storage[:self.count].to_dict()
        return {"capacity": self.capacity, "count": self.count, "cursor": self.cursor, "storage": stored}

    def load_state_dict(self, state: dict) -> None:
        self.capacity, self.count, self.cursor = state["capacity"], state["count"], state["cursor"]
        self.storage = None
        if state["storage"] is not None:
            kept = TensorDict(state["storage"], batch_size=[self.count])
            self.storage = TensorDict({k: torch.zeros((self.capacity, *v.shape[1:]), dtype=v.dtype)
                                       for k, v in kept.items()}, batch_size=[self.capacity])
            self.storage[:self.count] = kept


class DaggerTrainer:
    """DAgger for one task (module docstring): :meth:`run_round` does round k; the state is :meth:`state_dict`.

    Args:
        task: Registered task name; ``task_config`` its config (with any overrides).
        model: The student's architecture (not recurrent: DAgger fits single decisions).
        config: DAgger settings.
        num_envs: B, sims collected together.
        seed: Seeds the model's initial weights (``torch.manual_seed``), the rounds' draws, and the evaluation set.
    """

    def __init__(self, task: str, task_config: TaskConfig, model: ModelConfig, config: DaggerConfig,
                 num_envs: int, seed: int, task_overrides: dict | None = None):
        if model.recurrent:
            raise ValueError("DAgger is not available for a recurrent model yet (it fits single decisions; a GRU "
                             "needs sequence batches): leave --recurrent out")
        check_range("DaggerTrainer", "num_envs", num_envs, 1, 4096, integer=True)
        self.task, self.task_config, self.model_config, self.config = task, task_config, model, config
        self.num_envs, self.seed = int(num_envs), int(seed)
        self.task_overrides = dict(task_overrides or {})
        self.round = 0
        """Rounds done."""
        torch.manual_seed(self.seed)
        probe = self._probe_observation()
        self.entity_slots = int(probe["entities"].shape[-2])
        self.actor, self.critic = build_models({"model": model_infos(model)}, probe)
        self.optimizer = torch.optim.Adam(self.actor.parameters(), lr=config.learning_rate)
        self.dataset = Dataset(config.dataset_size)
        self._groups = model.input_groups()

    def _probe_observation(self) -> TensorDict:
        from usv_mj.envs import RslRlVecEnv

        return RslRlVecEnv(self.task_config, num_envs=1, seed=self.seed, sim_ids=[TRAIN_SIM_BASE]).get_observations()

    def infos(self) -> dict:
        """The checkpoint's ``infos`` (:mod:`training.checkpoint`)."""
        return {"method": "dagger", "model": model_infos(self.model_config), "obs_groups":
                self.model_config.obs_groups(), "task": self.task, "task_overrides": self.task_overrides,
                "entity_slots": self.entity_slots,
                "round": self.round, "num_envs": self.num_envs, "seed": self.seed,
                "dagger": dataclasses.asdict(self.config)}

    # one round --------------------------------------------------------------------------------------------------

    def collect(self, k: int, progress: Callable[[int], None] | None = None) -> dict:
        """Round k's collection (module docstring, step 1); returns its statistics."""
        from usv_mj.control import BaselineController
        from usv_mj.envs import RslRlVecEnv

        b = self.num_envs
        env = RslRlVecEnv(self.task_config, num_envs=b, seed=self.seed,
                          sim_ids=range(TRAIN_SIM_BASE + k * b, TRAIN_SIM_BASE + (k + 1) * b))
        expert = BaselineController()
        generator = torch.Generator().manual_seed(self.seed * 1_000_003 + k)
        beta = self.config.beta(k)
        obs = env.get_observations()
        episodes, successes, expert_steps, kept = 0, 0, 0, 0
        self.actor.train(), self.critic.train()  # rsl-rl's normalisers learn only in training mode
        for step in range(self.config.steps_per_round):
            label = torch.as_tensor(np.asarray(expert(env.core), dtype=np.float64), dtype=torch.float32)
            label = label.clamp(-1.0, 1.0)
            self.actor.update_normalization(obs)
            self.critic.update_normalization(obs)
            by_expert = torch.rand(b, generator=generator) < beta
            expert_steps += int(by_expert.sum())
            action = label
            if not by_expert.all():
                with torch.inference_mode():
                    action = torch.where(by_expert[:, None], label, self.actor(obs).clamp(-1.0, 1.0))
            keep = (step + torch.arange(b)) % self.config.label_every == 0
            kept += int(keep.sum())
            self.dataset.add(TensorDict({**{g: obs[g][keep] for g in self._groups}, LABEL: label[keep]},
                                        batch_size=[int(keep.sum())]))
            obs, _, _, extras = env.step(action)
            for episode in extras["episodes"]:
                episodes += 1
                successes += bool(episode["success"])
            if progress is not None:
                progress(step + 1)
        samples = b * self.config.steps_per_round
        return {"beta": beta, "samples": samples, "labels_kept": kept, "expert_share": expert_steps / samples,
                "episodes_ended": episodes,
                "train_success_rate": successes / episodes if episodes else float("nan"),
                "dataset": self.dataset.count}

    def loss(self, batch: TensorDict) -> torch.Tensor:
        """The imitation loss of the actor on ``batch`` (``config.loss``)."""
        mean = self.actor(batch)
        if self.config.loss == "mse":
            return F.mse_loss(mean, batch[LABEL])
        std = self.actor.distribution.current_std().expand_as(mean)
        return -torch.distributions.Normal(mean, std).log_prob(batch[LABEL]).sum(-1).mean()

    def fit(self, k: int) -> dict:
        """Round k's supervised fit (module docstring, step 2); returns the mean loss of the first and last tenth."""
        generator = torch.Generator().manual_seed(self.seed * 1_000_003 + k + 500_000)
        losses = []
        self.actor.train()
        for _ in range(self.config.updates):
            batch = self.dataset.sample(min(self.config.batch_size, self.dataset.count), generator)
            loss = self.loss(batch)
            self.optimizer.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(self.actor.parameters(), self.config.max_grad_norm)
            self.optimizer.step()
            losses.append(float(loss.detach()))
        tenth = max(1, len(losses) // 10)
        return {"loss_first": float(np.mean(losses[:tenth])), "loss_last": float(np.mean(losses[-tenth:]))}

    def evaluate(self) -> dict:
        """The student's mean action over the fixed evaluation set (module docstring, step 3)."""
        from usv_mj.control.episodes import run_episodes

        actor = self.actor
        rows = run_episodes(self.task, self.config.eval_episodes, self.seed, lambda env: actor_controller(actor),
                            num_envs=self.config.eval_num_envs, **self.task_overrides)
        return {"eval_success_rate": float(np.mean([bool(r["success"]) for r in rows])),
                "eval_collision_rate": float(np.mean([bool(r["collision"]) for r in rows])),
                "eval_episodes": len(rows)}

    def run_round(self, progress: Callable[[int], None] | None = None) -> dict:
        """Collect, fit and evaluate round :attr:`round`; returns its row of the evaluation curve."""
        k = self.round
        start = time.perf_counter()
        row = {"round": k, **self.collect(k, progress)}
        collected = time.perf_counter()
        row.update(self.fit(k))
        fitted = time.perf_counter()
        row.update(self.evaluate())
        row.update(collect_s=collected - start, fit_s=fitted - collected, eval_s=time.perf_counter() - fitted)
        self.round = k + 1
        return row

    # state --------------------------------------------------------------------------------------------------------

    def state_dict(self) -> dict:
        """Everything a resumed run needs besides the models: the optimiser and the dataset."""
        return {"dagger_optimizer_state_dict": self.optimizer.state_dict()}

    def load(self, checkpoint: dict, dataset: dict) -> None:
        """Continue from a checkpoint (:mod:`training.checkpoint`) and the dataset saved with it."""
        self.actor.load_state_dict(checkpoint["actor_state_dict"])
        self.critic.load_state_dict(checkpoint["critic_state_dict"])
        self.optimizer.load_state_dict(checkpoint["dagger_optimizer_state_dict"])
        self.dataset.load_state_dict(dataset)
        self.round = int(checkpoint["iter"])
