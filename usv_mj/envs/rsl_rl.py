"""The rsl-rl 5.5.1 adapter: an :class:`rsl_rl.env.VecEnv` over the batched :class:`MaritimeEnv` (owner: tasks).

Thin by design: torch conversion and bookkeeping only; every reward, observation, termination and reset comes
from the core. Its surprises:

* rsl-rl does not call ``reset``: the core auto-resets finished sims inside :meth:`step`, and the observation
  returned for a done sim is already the first one of its next episode.
* ``dones`` = terminated | truncated; ``extras["time_outs"]`` = truncated, so PPO bootstraps the value of
  time-limit truncations instead of treating them as terminal.
* PPO's Gaussian samples leave the action box: :meth:`RslRlVecEnv.step` clips them to [-1, 1] (the core refuses
  anything outside) and counts them (``extras["action_clipped"]``, ``log["Actions/clipped_fraction"]``).
* ``episode_length_buf`` is kept for rsl-rl's bookkeeping only; the core's own clock decides truncation, so
  ``learn(init_at_random_ep_len=True)`` does not shorten episodes.

Observation groups (a :class:`TensorDict` with batch size ``[num_envs]``, N entity tokens), mapped to models by
the runner's ``obs_groups``:

=============== ============== ========= =====================================================================
group           shape          dtype     content
=============== ============== ========= =====================================================================
``policy``      (B, D)         float32   ego, task, z_dyn, then entities, entity_mask, adjacency flattened
``ego``         (B, 9)         float32   :mod:`usv_mj.tasks.observations`
``task``        (B, 6)         float32
``entities``    (B, N, 16)     float32
``entity_mask`` (B, N)         bool
``adjacency``   (B, N, N)      bool      TRG attention mask
``z_dyn``       (B, 8)         float32
=============== ============== ========= =====================================================================

A flat MLP uses :data:`OBS_GROUPS` (``{"actor": ["policy"], "critic": ["policy"]}``); a graph model such as
GGT-TPPO takes the structured groups, e.g. ``{"actor": list(STRUCTURED_GROUPS), "critic": [...]}``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from usv_mj.envs.actions import clip_actions
from usv_mj.scenarios import ScenarioSpec
from usv_mj.tasks.config import TaskConfig
from usv_mj.tasks.core import MaritimeEnv

STRUCTURED_GROUPS = ("ego", "task", "entities", "entity_mask", "adjacency", "z_dyn")
"""The observation groups of the core, one TensorDict entry each."""

POLICY_ORDER = ("ego", "task", "z_dyn", "entities", "entity_mask", "adjacency")
"""The order in which the groups are flattened into ``policy``."""

OBS_GROUPS = {"actor": ["policy"], "critic": ["policy"]}
"""The ``obs_groups`` of a flat MLP actor-critic."""

EPISODE_METRICS = ("success", "collision", "time_s", "path_length", "min_distance", "encounters_judged", "ccr")
"""Numeric episode metrics of the core logged as ``Episode/<name>`` when episodes end."""


class RslRlVecEnv(VecEnv):
    """B sims of one task as an rsl-rl ``VecEnv``.

    Args:
      config: the task.
      num_envs: B.
      seed: seed of the core.
      device: torch device of every returned tensor.
      scenarios: fixed scenarios to replay (see :class:`MaritimeEnv`).
      record: keep episode records in ``core.records``.
      sim_ids: global sim indices (see :class:`MaritimeEnv`).
    """

    def __init__(self, config: TaskConfig, num_envs: int, seed: int = 0, device: str | torch.device = "cpu",
                 scenarios: Sequence[ScenarioSpec] | None = None, record: bool = False,
                 sim_ids: Sequence[int] | None = None):
        self.core = MaritimeEnv(config, num_envs=num_envs, seed=seed, scenarios=scenarios, auto_reset=True,
                                record=record, sim_ids=sim_ids)
        self.num_envs = self.core.num_envs
        self.num_actions = 2
        self.max_episode_length = math.ceil(config.time_limit_s / self.core.dt - 1e-9)
        self.device = torch.device(device)
        self.episode_length_buf = torch.zeros(self.num_envs, dtype=torch.long, device=self.device)
        self.cfg = {"task": config.name, "num_envs": self.num_envs, "seed": seed, "config": dataclasses.asdict(config)}
        self._term_sums: dict[str, np.ndarray] = {}
        self._obs = self._to_tensordict(self.core.observation)
        self.clipped_actions = 0
        """Env steps whose action was clipped to the box, since construction."""

    def get_observations(self) -> TensorDict:
        return self._obs

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        """One control step; PPO's sampled actions are clipped to [-1, 1] (``extras["action_clipped"]`` marks the
        envs, ``extras["log"]["Actions/clipped_fraction"]`` their share, :attr:`clipped_actions` the total)."""
        actions, clipped = clip_actions("RslRlVecEnv.step", actions.detach().to("cpu", torch.float64).numpy(),
                                        self.num_envs)
        self.clipped_actions += int(clipped.sum())
        result = self.core.step(actions)
        done = result.terminated | result.truncated
        for name, value in result.terms.items():
            self._term_sums[name] = self._term_sums.get(name, 0.0) + value
        log: dict[str, float] = {"Actions/clipped_fraction": float(clipped.mean())}
        if done.any():  # mjlab style: per-episode sums of each reward term, and the core's episode metrics
            for name, total in self._term_sums.items():
                log[f"Episode_Reward/{name}"] = float(total[done].mean())
                total[done] = 0.0
            for name in EPISODE_METRICS:
                values = [float(e[name]) for e in result.episodes if e[name] is not None and np.isfinite(e[name])]
                if values:
                    log[f"Episode/{name}"] = float(np.mean(values))
        self.episode_length_buf += 1
        self.episode_length_buf[torch.from_numpy(done).to(self.device)] = 0
        self._obs = self._to_tensordict(result.observation)  # after the core's auto-reset of done sims
        extras = {"time_outs": torch.from_numpy(result.truncated.copy()).to(self.device), "log": log,
                  "episodes": result.episodes, "action_clipped": torch.from_numpy(clipped).to(self.device)}
        rewards = torch.tensor(result.reward, dtype=torch.float32, device=self.device)
        return self._obs, rewards, torch.from_numpy(done.astype(np.int64)).to(self.device), extras

    def _to_tensordict(self, observation: dict[str, np.ndarray]) -> TensorDict:
        b = self.num_envs
        policy = np.concatenate([observation[k].reshape(b, -1).astype(np.float32) for k in POLICY_ORDER], axis=1)
        groups = {k: torch.tensor(observation[k], device=self.device) for k in STRUCTURED_GROUPS}  # copies
        return TensorDict({"policy": torch.from_numpy(policy).to(self.device), **groups}, batch_size=[b],
                          device=self.device)
