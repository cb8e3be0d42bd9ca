"""Benchmark: the batched core (forces + step + sensors) against raw mujoco.batch and a naive loop.

One "step" is one control step of one sim (0.1 s of simulated time = 5 physics sub-steps of 0.02 s
at the defaults). For each B:

* core_steps_per_s: World.step (Fossen forces recomputed twice per sub-step, MuJoCo Batch stepping)
  followed by World.observe (noisy, delayed sensor reading), Otter, standard domain randomisation.
* raw_steps_per_s: mujoco.batch.Batch.step(nstep=substeps) of the same compiled model, no Python forces.
* naive_steps_per_s: a Python loop over sims, each its own B = 1 World (the same physics, no batching);
  timed over min(B, 32) sims since its cost per sim-step does not depend on B.

Medians over --repeats timed runs after a warm-up. Prints one JSON object.
Run: python bench/physics.py [--sizes 1 64 256 1024] [--steps 40] [--repeats 5]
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

from usv_mj.sim.randomization import RandomizationConfig  # noqa: E402
from timing import median_rate  # noqa: E402
from usv_mj.runs import versions  # noqa: E402
from usv_mj.vessels import get_vessel  # noqa: E402
from usv_mj.sim.world import World, WorldConfig  # noqa: E402

CONFIG = WorldConfig(randomization=RandomizationConfig.standard())


def bench_size(num_sims: int, steps: int, repeats: int) -> dict:
    vessels = [get_vessel("otter")]
    world = World(vessels, num_sims=num_sims, config=CONFIG)
    action = np.tile([0.3, 0.8], (num_sims, 1, 1))

    def core():
        for _ in range(steps):
            world.step(action=action)
            world.observe()

    raw_batch = mujoco.batch.Batch(world.model, nsim=num_sims, nthread=min(num_sims, os.cpu_count() or 1))

    def raw():
        for _ in range(steps):
            raw_batch.step(nstep=world.substeps)

    naive_sims = min(num_sims, 32)
    singles = [World(vessels, num_sims=1, config=CONFIG, sim_ids=[i]) for i in range(naive_sims)]
    naive_steps = max(2, steps // 4)

    def naive():
        for _ in range(naive_steps):
            for single in singles:
                single.step(action=action[:1])
                single.observe()

    core_rate = median_rate(core, steps * num_sims, repeats)
    raw_rate = median_rate(raw, steps * num_sims, repeats)
    naive_rate = median_rate(naive, naive_steps * naive_sims, repeats)
    return {"B": num_sims, "core_steps_per_s": round(core_rate, 1), "raw_steps_per_s": round(raw_rate, 1),
            "naive_steps_per_s": round(naive_rate, 1), "raw_over_core": round(raw_rate / core_rate, 3),
            "core_over_naive": round(core_rate / naive_rate, 2)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 256, 1024])
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    results = [bench_size(b, args.steps, args.repeats) for b in args.sizes]
    world = World([get_vessel("otter")])
    print(json.dumps({"results": results, "control_timestep_s": world.control_dt, "physics_timestep_s": world.dt,
                      "substeps_per_control_step": world.substeps, "meta": {**versions(), "cpus": os.cpu_count()}}))


if __name__ == "__main__":
    main()
