"""Benchmark: Theta* vs grid A* on seeded random maps (paper §3.3; Table 4 map generation).

Maps are 1000 m × 1000 m at 5 m cells (200 × 200) with 0, 10 and 30 circles whose radii are drawn from
N(20, 10) m clipped to [10, 50] m (paper Table 4); the start lies on a random map edge and the goal on the
opposite edge at least 800 m away. Each plan is run once to warm up (building the grid's line-of-sight tables,
a per-map cost reported as ``raster_ms_median``), then timed ``--repeats`` times; the per-map time is the
median of those, and each row reports medians over seeds. ``length_ratio`` is the median over seeds of
Theta* length / A* length.

Run ``python bench/planner.py`` from the repository root; it prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from usv_mj.planning import OccupancyGrid, OccupancyGridConfig, PlanningError, astar, theta_star  # noqa: E402

MAP_SIZE = 1000.0


def random_map(rng: np.random.Generator, n_circles: int, margin: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Start, goal (``[north, east]`` m) on opposite edges, >= 800 m apart, and circles clear of both."""
    while True:
        along = rng.uniform(20.0, MAP_SIZE - 20.0, 2)
        if rng.random() < 0.5:  # south edge -> north edge
            start, goal = np.array([20.0, along[0]]), np.array([MAP_SIZE - 20.0, along[1]])
        else:  # west edge -> east edge
            start, goal = np.array([along[0], 20.0]), np.array([along[1], MAP_SIZE - 20.0])
        if rng.random() < 0.5:
            start, goal = goal, start
        if np.linalg.norm(goal - start) > 800.0:
            break
    circles = np.zeros((0, 3))
    while len(circles) < n_circles:
        c = np.r_[rng.uniform(0.0, MAP_SIZE, 2), np.clip(rng.normal(20.0, 10.0), 10.0, 50.0)]
        if min(np.linalg.norm(c[:2] - start), np.linalg.norm(c[:2] - goal)) > c[2] + margin + 20.0:
            circles = np.vstack([circles, c])
    return start, goal, circles


def time_plan(plan, grid: OccupancyGrid, start: np.ndarray, goal: np.ndarray, repeats: int):
    """Warm up once, then the median wall time (ms) of ``repeats`` plans, and the last result."""
    result = plan(grid, start, goal)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = plan(grid, start, goal)
        times.append(1e3 * (time.perf_counter() - t0))
    return float(np.median(times)), result


def bench_row(n_circles: int, seeds: int, repeats: int, config: OccupancyGridConfig) -> dict:
    """One result row: medians over ``seeds`` maps with ``n_circles`` circles."""
    cols = {k: [] for k in ("raster", "theta_ms", "astar_ms", "theta_len", "astar_len", "ratio", "theta_exp",
                            "astar_exp", "theta_wps", "astar_wps")}
    unreachable = 0
    for seed in range(seeds):
        start, goal, circles = random_map(np.random.default_rng([n_circles, seed]), n_circles, config.safety_margin)
        t0 = time.perf_counter()
        grid = OccupancyGrid.from_obstacles(circles, [], (MAP_SIZE, MAP_SIZE), config)
        _ = grid.los_tables
        cols["raster"].append(1e3 * (time.perf_counter() - t0))
        try:
            theta_ms, theta = time_plan(theta_star, grid, start, goal, repeats)
            astar_ms, base = time_plan(astar, grid, start, goal, repeats)
        except PlanningError:
            unreachable += 1
            continue
        for key, value in (("theta_ms", theta_ms), ("astar_ms", astar_ms), ("theta_len", theta.path_length),
                           ("astar_len", base.path_length), ("ratio", theta.path_length / base.path_length),
                           ("theta_exp", theta.expanded), ("astar_exp", base.expanded),
                           ("theta_wps", len(theta.waypoints)), ("astar_wps", len(base.waypoints))):
            cols[key].append(value)
    med = {k: (round(float(np.median(v)), 4) if v else None) for k, v in cols.items()}
    return {
        "obstacles": n_circles,
        "theta_star_ms_median": med["theta_ms"],
        "astar_ms_median": med["astar_ms"],
        "theta_star_length_m": med["theta_len"],
        "astar_length_m": med["astar_len"],
        "length_ratio": med["ratio"],
        "theta_star_ms_max": round(max(cols["theta_ms"]), 4) if cols["theta_ms"] else None,
        "theta_star_expanded_median": med["theta_exp"],
        "astar_expanded_median": med["astar_exp"],
        "theta_star_waypoints_median": med["theta_wps"],
        "astar_waypoints_median": med["astar_wps"],
        "raster_ms_median": med["raster"],
        "maps": seeds,
        "unreachable": unreachable,
    }


def meta(config: OccupancyGridConfig, args: argparse.Namespace) -> dict:
    """What produced the numbers: commit, interpreter, numpy, machine, settings."""
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True,
                                cwd=Path(__file__).resolve().parents[1]).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = None
    return {
        "commit": commit,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "machine": f"{platform.machine()} {platform.processor() or platform.platform()}, {os.cpu_count()} CPUs",
        "map_size_m": MAP_SIZE,
        "resolution_m": config.resolution,
        "safety_margin_m": config.safety_margin,
        "seeds": args.seeds,
        "repeats": args.repeats,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--obstacles", type=int, nargs="+", default=[0, 10, 30], help="circle counts")
    parser.add_argument("--seeds", type=int, default=7, help="maps per obstacle count")
    parser.add_argument("--repeats", type=int, default=3, help="timed plans per map")
    parser.add_argument("--resolution", type=float, default=5.0, help="cell size [m]")
    parser.add_argument("--margin", type=float, default=10.0, help="safety margin [m]")
    args = parser.parse_args(argv)
    config = OccupancyGridConfig(resolution=args.resolution, safety_margin=args.margin)
    results = [bench_row(k, args.seeds, args.repeats, config) for k in args.obstacles]
    print(json.dumps({"results": results, "meta": meta(config, args)}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
