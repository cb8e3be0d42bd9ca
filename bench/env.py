"""Benchmark: the full task step (physics, traffic, sensors, TRG, reward) against raw physics of the same scene.

Scenes: port scenarios (fleet B) with at least 12 traffic vessels and 10 static obstacles, 12 traffic slots and
10 obstacle slots. For each B the environment steps with a constant ego action; ``raw`` steps
``mujoco.batch.Batch`` of the same compiled model (13 vessel bodies) by the same 5 physics sub-steps with no Python.
Medians over --repeats timed runs after a warm-up. Prints one JSON object.
Run: python bench/env.py [--sizes 1 64 256] [--steps 30] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import mujoco.batch
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from timing import median_rate  # noqa: E402
from usv_mj.runs import versions  # noqa: E402
from usv_mj.scenarios import generate  # noqa: E402
from usv_mj.tasks import MaritimeEnv, task_config  # noqa: E402


def busy_scenarios(count: int = 8):
    """Port scenarios with >= 12 traffic vessels and >= 10 obstacles (circles + polygons)."""
    found, index = [], 0
    while len(found) < count:
        scenario = generate("fleet_b", index, 0)
        index += 1
        obstacles = len(scenario.static_map.circles) + len(scenario.static_map.polygons)
        if len(scenario.traffic) >= 12 and obstacles >= 10:
            found.append(scenario)
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 256])
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    scenarios = busy_scenarios()
    config = task_config("port", max_traffic=12, max_obstacles=10, time_limit_s=1e5)
    results = []
    for b in args.sizes:
        env = MaritimeEnv(config, num_envs=b, seed=0, scenarios=scenarios)
        action = np.tile([0.0, 0.6], (b, 1))

        def full():
            for _ in range(args.steps):
                env.step(action)

        raw_batch = mujoco.batch.Batch(env.world.model, nsim=b, nthread=min(b, os.cpu_count() or 1))
        raw_batch.bind("qpos")[:] = env.world.batch.bind("qpos")  # the same scene: vessels where the task put them
        raw_batch.bind("qvel")[:] = env.world.batch.bind("qvel")

        def raw():
            for _ in range(args.steps):
                raw_batch.step(nstep=env.world.substeps)

        env_rate = median_rate(full, args.steps * b, args.repeats)
        raw_rate = median_rate(raw, args.steps * b, args.repeats)
        results.append({"B": b, "env_steps_per_s": round(env_rate, 1), "raw_physics_steps_per_s": round(raw_rate, 1),
                        "raw_over_env": round(raw_rate / env_rate, 2)})
    print(json.dumps({"results": results, "traffic_slots": 12, "obstacle_slots": 10,
                      "substeps_per_control_step": env.world.substeps,
                      "meta": {**versions(), "cpus": os.cpu_count()}}))


if __name__ == "__main__":
    main()
