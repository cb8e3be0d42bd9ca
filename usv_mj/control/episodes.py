"""Batched evaluation of the baseline: run seeded episodes of a task and aggregate their metrics."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from usv_mj.colregs.compliance import wilson_interval
from usv_mj.control.baseline import BaselineController
from usv_mj.control.config import BaselineConfig


def run_episodes(task_name: str, episodes: int, seed: int, num_envs: int = 32, config: BaselineConfig | None = None,
                 controller: Callable | None = None, progress: Callable[[int, int], None] | None = None,
                 **task_overrides) -> list[dict]:
    """Run ``episodes`` episodes of a task with the baseline (or ``controller``), batched over ``num_envs`` sims.

    The episodes evaluated are fixed in advance, not by how fast they end: sim i's e-th episode counts iff
    ``e * num_envs + i < episodes`` (scenario ``generate(distribution, i * 100003 + e, seed)``), so slow
    outcomes (timeouts) are not under-represented. Sims that are done keep running until the last counted
    episode ends. Deterministic for a given (task, episodes, seed, num_envs, config).

    Args:
        task_name: One of :data:`usv_mj.tasks.ALL_TASKS`.
        episodes: How many episodes, >= 1.
        seed: Seed of the scenarios, domain randomisation, sensors and traffic.
        num_envs: B.
        config: Baseline parameters (default ``BaselineConfig()``).
        controller: Any callable ``controller(env) -> actions (B, 2)`` instead of the baseline.
        progress: Called as ``progress(done, episodes)`` whenever counted episodes end.
        **task_overrides: Fields of the :class:`~usv_mj.tasks.config.TaskConfig` to override.

    Returns:
        The metric dicts of :meth:`MaritimeEnv.step` (plus ``"task"``), in the order the episodes ended (ties
        by sim index).
    """
    from usv_mj.tasks.registry import task_config
    from usv_mj.tasks.core import MaritimeEnv

    if not (isinstance(episodes, int) and episodes >= 1):
        raise ValueError(f"run_episodes: episodes must be an integer >= 1, got {episodes!r}")
    if not (isinstance(num_envs, int) and num_envs >= 1):
        raise ValueError(f"run_episodes: num_envs must be an integer >= 1, got {num_envs!r}")
    num_envs = min(num_envs, episodes)
    env = MaritimeEnv(task_config(task_name, **task_overrides), num_envs=num_envs, seed=seed, auto_reset=True)
    policy = controller if controller is not None else BaselineController(config or BaselineConfig())
    results: list[dict] = []
    limit = int(math.ceil(env.config.time_limit_s / env.dt)) + 2
    rounds = -(-episodes // num_envs)
    for _ in range(rounds * limit):
        step = env.step(policy(env))
        for info in step.episodes:
            if info["episode"] * num_envs + info["env"] < episodes:
                results.append({"task": task_name, **info})
        if step.episodes and progress is not None:
            progress(len(results), episodes)
        if len(results) >= episodes:
            return results
    raise RuntimeError(f"run_episodes: only {len(results)} of {episodes} episodes ended within {rounds * limit} "
                       f"steps; this usually indicates a bug in the env's time limit")


def aggregate(episodes: Sequence[dict]) -> dict:
    """Summary of episode metric dicts: rates with 95 % Wilson intervals, pooled CCR, path length, distances.

    ``ccr`` pools the judged encounters of all episodes (passed / judged); ``mean_path_length`` is over the
    successful episodes (``mean_path_length_all`` over all); ``min_distance`` is the mean of the per-episode
    minimum distances (m: vessel centre distance or obstacle clearance, whichever is smaller).
    """
    n = len(episodes)
    out: dict = {"episodes": n}
    outcomes = [e["outcome"] for e in episodes]
    for name, outcome in (("success", "success"), ("collision", "collision"), ("timeout", "timeout"),
                          ("out_of_bounds", "out_of_bounds")):
        k = sum(o == outcome for o in outcomes)
        out[f"{name}_rate"] = k / n if n else math.nan
        out[f"{name}_ci95"] = list(wilson_interval(k, n))
    judged = sum(int(e["encounters_judged"]) for e in episodes)
    passed = sum(int(e["encounters_passed"]) for e in episodes)
    out["ccr"] = passed / judged if judged else math.nan
    out["ccr_ci95"] = list(wilson_interval(passed, judged))
    out["encounters_judged"] = judged
    lengths = [e["path_length"] for e in episodes if e["success"]]
    out["mean_path_length"] = float(np.mean(lengths)) if lengths else math.nan
    out["mean_path_length_all"] = float(np.mean([e["path_length"] for e in episodes])) if n else math.nan
    distances = [e["min_distance"] for e in episodes if math.isfinite(e["min_distance"])]
    out["min_distance"] = float(np.mean(distances)) if distances else math.nan
    out["mean_time_s"] = float(np.mean([e["time_s"] for e in episodes])) if n else math.nan
    return out


__all__ = ["aggregate", "run_episodes", "wilson_interval"]
