"""Metrics over a set of episodes: the one place where episode metric dicts are turned into figures.

The inputs are the metric dicts of :meth:`MaritimeEnv.step` (one per finished episode, as
:func:`usv_mj.control.episodes.run_episodes` returns them). Both summaries are independent of the order of the
episodes: they are sorted by episode index first, so a run interrupted and resumed (whose episodes end in another
order) gives bit-identical figures.

* :func:`aggregate`: mission figures (rates of each outcome with 95 % Wilson intervals, pooled CCR, path length,
  time), the baseline tables' row.
* :func:`safety`: the safety figures of the edge-case evaluation (paper §5.9, Table 11): collision rate with its
  Wilson interval, minimum-distance statistics, shield intervention rate and infeasible decisions, outcomes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from usv_mj.colregs.compliance import wilson_interval

OUTCOME_RATES = ("success", "collision", "timeout", "out_of_bounds")
"""Outcomes whose rate :func:`aggregate` reports (``<name>_rate`` and ``<name>_ci95``)."""


def _ordered(episodes: Sequence[dict]) -> list[dict]:
    return sorted(episodes, key=lambda e: e.get("episode", 0))


def _mean(values) -> float:
    return float(np.mean(values)) if len(values) else math.nan


def aggregate(episodes: Sequence[dict]) -> dict:
    """Summary of episode metric dicts: rates with 95 % Wilson intervals, pooled CCR, path length, distances.

    ``ccr`` pools the judged encounters of all episodes (passed / judged); ``mean_path_length`` (m) is over the
    successful episodes (``mean_path_length_all`` over all); ``min_distance`` (m) is the mean of the per-episode
    minimum distances (vessel centre distance or obstacle clearance, whichever is smaller); ``mean_time_s`` (s).
    """
    episodes = _ordered(episodes)
    n = len(episodes)
    out: dict = {"episodes": n}
    outcomes = [e["outcome"] for e in episodes]
    for name in OUTCOME_RATES:
        k = sum(o == name for o in outcomes)
        out[f"{name}_rate"] = k / n if n else math.nan
        out[f"{name}_ci95"] = list(wilson_interval(k, n))
    judged = sum(int(e["encounters_judged"]) for e in episodes)
    passed = sum(int(e["encounters_passed"]) for e in episodes)
    out["ccr"] = passed / judged if judged else math.nan
    out["ccr_ci95"] = list(wilson_interval(passed, judged))
    out["encounters_judged"] = judged
    out["mean_path_length"] = _mean([e["path_length"] for e in episodes if e["success"]])
    out["mean_path_length_all"] = _mean([e["path_length"] for e in episodes])
    out["min_distance"] = _mean([e["min_distance"] for e in episodes if math.isfinite(e["min_distance"])])
    out["mean_time_s"] = _mean([e["time_s"] for e in episodes])
    return out


def safety(episodes: Sequence[dict]) -> dict:
    """The safety figures of a set of episodes (Table 11).

    ``collision_rate`` with ``collision_ci95`` (95 % Wilson); minimum distance (m) mean (over finite values),
    median, 5th percentile and minimum; ``intervention_rate``: decisions the shield changed over all decisions
    (0 without a shield); ``infeasible_count``: decisions whose QP was relaxed or fell back to the emergency
    action; ``emergency_steps``: Algorithm 2's risk emergencies; ``outcomes``: episodes per outcome.
    """
    episodes = _ordered(episodes)
    if not episodes:
        raise ValueError("metrics.safety needs at least one episode")
    distances = np.array([e["min_distance"] for e in episodes], dtype=float)
    finite = distances[np.isfinite(distances)]
    collisions = sum(bool(e["collision"]) for e in episodes)
    decisions = sum(e.get("decisions", 0.0) for e in episodes)
    outcomes: dict[str, int] = {}
    for e in episodes:
        outcomes[e["outcome"]] = outcomes.get(e["outcome"], 0) + 1
    return {
        "episodes": len(episodes), "collision_rate": collisions / len(episodes),
        "collision_ci95": list(wilson_interval(collisions, len(episodes))),
        "min_distance_mean": float(finite.mean()) if finite.size else math.nan,
        "min_distance_median": float(np.median(distances)), "min_distance_p05": float(np.percentile(distances, 5)),
        "min_distance_min": float(distances.min()),
        "intervention_rate": sum(e.get("shield_interventions", 0.0) for e in episodes) / decisions if decisions
        else 0.0,
        "infeasible_count": int(sum(e.get("shield_infeasible", 0.0) for e in episodes)),
        "emergency_steps": int(sum(e.get("emergency_steps", 0.0) for e in episodes)),
        "decisions": int(decisions), "outcomes": outcomes,
    }


__all__ = ["OUTCOME_RATES", "aggregate", "safety", "wilson_interval"]
