"""The one episode runner: a fixed set of seeded episodes of a task through the deployment loop, batched.

Every evaluation (``usv-mj simulate`` / ``evaluate``, ``bench/baseline_eval.py``, ``bench/edge_case_analysis.py``)
runs its episodes here, through Algorithm 2's :class:`~usv_mj.control.deployment.Deployment`; with
:data:`~usv_mj.control.deployment.PLAIN` (the default: no shield, no emergency layer) it is a plain controller run.

**Which episodes.** The set is fixed before the run: episode indices 0..n-1 (or any given indices, e.g. the ones
a resumed run still lacks). Episode k is played with ``MaritimeEnv.reset(ids, episodes=k)``, so its scenario,
domain draws, sensor noise and traffic draws depend on (task, seed, k) alone: ``num_envs`` changes only the speed.
Slow outcomes (timeouts) are not under-represented, since no episode is dropped for ending late.

**Scheduling.** B = min(num_envs, n) sims; whenever a sim's episode ends, it starts the next episode of the set
that no sim has started yet. Sims left without one play spare episodes (indices past the set) that are not
counted, until the last counted episode ends.

**Hooks.** ``on_step(deployment, step, ended)`` runs after every decision, before finished sims are reset (their
final state is still in ``deployment.env``); ``ended`` holds the metric dicts, with the sim ``"env"``, of the counted
episodes that ended on that step. ``on_episode(info, record)`` receives each counted episode as it ends (its
record with ``record=True``, else None), e.g. to write it to disk at once.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence

import numpy as np

from usv_mj.control.deployment import PLAIN, Deployment, DeploymentConfig

StepHook = Callable[[Deployment, object, list], None]
"""``on_step(deployment, step_result, ended_metric_dicts)``."""
EpisodeHook = Callable[[dict, object], None]
"""``on_episode(metrics, record_or_None)``."""


def episode_set(episodes: int | Iterable[int]) -> list[int]:
    """The sorted episode indices of ``episodes``: a count n >= 1 (indices 0..n-1), or distinct indices >= 0."""
    if isinstance(episodes, int | np.integer) and not isinstance(episodes, bool):
        if episodes < 1:
            raise ValueError(f"run_episodes: episodes must be an integer >= 1, got {episodes!r}")
        return list(range(int(episodes)))
    indices = sorted(int(k) for k in episodes)
    if any(k < 0 for k in indices) or len(set(indices)) != len(indices):
        raise ValueError(f"run_episodes: episode indices must be distinct integers >= 0, got {indices!r}")
    return indices


def run_episodes(task: str, episodes: int | Sequence[int], seed: int, controller: Callable | None = None, *,
                 num_envs: int = 16, config: DeploymentConfig = PLAIN, record: bool = False,
                 on_step: StepHook | None = None, on_episode: EpisodeHook | None = None,
                 progress: Callable[[int, int], None] | None = None, **task_overrides) -> list[dict]:
    """Run a fixed set of seeded episodes of ``task`` through the deployment loop, batched over ``num_envs`` sims.

    Args:
        task: A registered task name (:data:`usv_mj.tasks.ALL_TASKS`).
        episodes: How many (indices 0..n-1), or which episode indices (see :func:`episode_set`).
        seed: Seed of the scenarios, domain randomisation, sensors and traffic.
        controller: ``factory(env) -> controller`` with ``controller(env) -> (B, 2)`` proposals [δ, τ]
            (:func:`usv_mj.control.controllers.make_controller`); default: the baseline.
        num_envs: Sims stepped together (B), >= 1; only the speed depends on it.
        config: Shield and emergency layer (default :data:`PLAIN`: neither).
        record: Keep each counted episode's :class:`~usv_mj.tasks.episode.EpisodeRecord` for ``on_episode``.
        on_step, on_episode: Hooks (module docstring).
        progress: Called as ``progress(done, total)`` whenever counted episodes end.
        **task_overrides: Fields of the task's :class:`~usv_mj.tasks.config.TaskConfig` to override.

    Returns:
        One metric dict per episode (those of :meth:`MaritimeEnv.step` plus ``"task"``, without the sim index
        ``"env"``), sorted by episode index.
    """
    from usv_mj.control.controllers import make_controller
    from usv_mj.tasks import MaritimeEnv, task_config

    todo = episode_set(episodes)
    if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
        raise ValueError(f"run_episodes: num_envs must be an integer >= 1, got {num_envs!r}")
    factory = controller if controller is not None else make_controller("baseline")
    b = min(int(num_envs), len(todo))
    env = MaritimeEnv(task_config(task, **task_overrides), num_envs=b, seed=seed, auto_reset=False, record=record)
    counted = set(todo)
    spare = iter(range(todo[-1] + 1, 2**62))  # indices past the set, for sims with nothing left to play
    queue = iter(todo)
    env.reset(np.arange(b), episodes=[next(queue) for _ in range(b)])
    env.records.clear()
    deployment = Deployment(env, factory(env), config)
    limit = int(math.ceil(env.config.time_limit_s / env.dt)) + 2  # decisions an episode can last
    age = np.zeros(b, np.int64)
    results: list[dict] = []
    while len(results) < len(todo):
        step = deployment.step()
        age += 1
        ended = [info for info in step.episodes if info["episode"] in counted]
        if on_step is not None:
            on_step(deployment, step, ended)
        records = env.records[-len(step.episodes):] if record and step.episodes else [None] * len(step.episodes)
        env.records.clear()
        for info, rec in zip(step.episodes, records):
            if info["episode"] in counted:
                metrics = {"task": task, **{k: v for k, v in info.items() if k != "env"}}
                if rec is not None:
                    rec.meta["metrics"] = metrics  # which sim played it is a scheduling detail
                results.append(metrics)
                if on_episode is not None:
                    on_episode(metrics, rec)
        if ended and progress is not None:
            progress(len(results), len(todo))
        done = np.array([info["env"] for info in step.episodes], dtype=np.int64)
        if len(done) and len(results) < len(todo):
            env.reset(done, episodes=[_next(queue, spare) for _ in done])
            age[done] = 0
        if (age > limit).any():
            raise RuntimeError(f"run_episodes: an episode of {task!r} ran past its time limit ({limit} decisions); "
                               f"this indicates a bug in the env's time limit")
    return sorted(results, key=lambda e: e["episode"])


def _next(queue, spare) -> int:
    """The next episode of the set not yet started, else a spare one."""
    k = next(queue, None)
    return next(spare) if k is None else k


__all__ = ["EpisodeHook", "StepHook", "episode_set", "run_episodes"]
