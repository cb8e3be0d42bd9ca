"""Benchmark: Sea-Sense scenario generation rate per distribution (paper §5.1, Table 4, Algorithm 5).

For each distribution, ``--count`` scenarios (indices 0..count-1 of dataset ``--seed``) are generated one after
another in this process, after one warm-up scenario outside the timed region (imports, vessel caches). Each row:

* ``scenarios_per_s``: count / wall time; ``cpu_ms_per_scenario``: process CPU time per scenario (insensitive to
  other jobs on the machine); ``ms_per_scenario_median`` from the per-scenario wall times;
* ``rejections_per_scenario``: discarded map attempts (channel too narrow, no Theta* path, too few vessels
  placed, edge case not constructible, sanity check) per accepted scenario, with ``rejections`` by reason;
* ``plan_ms_per_scenario``: Theta* time per scenario (0 for straight lines, see the generator);
* ``placed_fraction``: traffic vessels placed / drawn; ``encounter_share``: realised head-on/crossing/overtaking
  shares (Table 4 asks for 0.4/0.4/0.2); ``traffic_mean``.

``meta`` records the versions, the machine (CPU count, load average before and after, which says how much the
numbers were disturbed by other work) and the projection for the paper's 50 000 scenarios of the ``mixed``
distribution: ``projected_50k_s`` single-process from the wall rate, ``projected_50k_cpu_s`` from the CPU time
(the single-process time on an idle machine) and, with ``--workers N`` > 1, measured with N processes (what
``usv-mj scenarios generate --workers N`` does).

Run ``python bench/scenarios.py [--count 100] [--workers 2]`` from the repository root; it prints one JSON object.
"""

from __future__ import annotations

import argparse
import collections
import json
import multiprocessing
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from usv_mj.runs import versions  # noqa: E402
from usv_mj.scenarios import DISTRIBUTIONS, generate, generate_with_stats  # noqa: E402

DATASET_SIZE = 50_000


def bench_distribution(name: str, count: int, seed: int) -> dict:
    """One result row (see the module docstring)."""
    generate(name, count + 1, seed)  # warm-up, outside the timed region
    times, rejections, encounters = [], collections.Counter(), collections.Counter()
    drawn = placed = traffic = 0
    plan_s = 0.0
    t0, c0 = time.perf_counter(), time.process_time()
    for i in range(count):
        spec, stats = generate_with_stats(name, i, seed)
        times.append(stats.time_s)
        rejections.update(stats.rejections)
        drawn, placed = drawn + stats.vessels_requested, placed + stats.vessels_placed
        plan_s += stats.plan_time_s
        traffic += len(spec.traffic)
        encounters.update(v.encounter for v in spec.traffic)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    total = max(1, sum(encounters.values()))
    return {
        "distribution": name,
        "count": count,
        "scenarios_per_s": round(count / wall, 2),
        "cpu_ms_per_scenario": round(1e3 * cpu / count, 1),
        "ms_per_scenario_median": round(1e3 * float(np.median(times)), 1),
        "rejections_per_scenario": round(sum(rejections.values()) / count, 3),
        "rejections": dict(rejections),
        "plan_ms_per_scenario": round(1e3 * plan_s / count, 1),
        "placed_fraction": round(placed / drawn, 3) if drawn else None,
        "traffic_mean": round(traffic / count, 2),
        "encounter_share": {k: round(encounters[k] / total, 3) for k in ("head_on", "crossing", "overtaking")},
    }


def _one(job: tuple[str, int, int]) -> int:
    return len(generate(*job).traffic)


def parallel_rate(name: str, count: int, seed: int, workers: int) -> float:
    """Scenarios per second with ``workers`` processes (fork, chunks of 4, as the CLI does)."""
    with multiprocessing.get_context("fork").Pool(workers) as pool:
        pool.map(_one, [(name, count + 1 + w, seed) for w in range(workers)])  # warm-up
        t0 = time.perf_counter()
        pool.map(_one, [(name, i, seed) for i in range(count)], chunksize=4)
        return count / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=100, help="scenarios per distribution (default: 100)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--distributions", nargs="+", default=list(DISTRIBUTIONS), choices=list(DISTRIBUTIONS))
    parser.add_argument("--workers", type=int, default=2, help="processes for the parallel mixed run (1: skip)")
    args = parser.parse_args()
    load_before = os.getloadavg()
    results = [bench_distribution(name, args.count, args.seed) for name in args.distributions]
    meta = {"versions": versions(), "cpu_count": os.cpu_count(), "seed": args.seed,
            "load_average_before": [round(x, 2) for x in load_before]}
    mixed = next((r for r in results if r["distribution"] == "mixed"), None)
    if mixed is not None:
        meta["projected_50k_s"] = round(DATASET_SIZE / mixed["scenarios_per_s"], 0)
        meta["projected_50k_cpu_s"] = round(DATASET_SIZE * mixed["cpu_ms_per_scenario"] / 1e3, 0)
        if args.workers > 1:
            rate = parallel_rate("mixed", args.count, args.seed, args.workers)
            meta[f"mixed_scenarios_per_s_{args.workers}_workers"] = round(rate, 2)
            meta[f"projected_50k_s_{args.workers}_workers"] = round(DATASET_SIZE / rate, 0)
    meta["load_average_after"] = [round(x, 2) for x in os.getloadavg()]
    print(json.dumps({"results": results, "meta": meta}, indent=1))


if __name__ == "__main__":
    main()
