"""Benchmark: the environment alone against the environment with the baseline expert in the loop (one label per
env step for imitation learning).

For each B, ``mixed`` task sims (seed 0) step ``--steps`` control steps with a constant ego action (env alone) and
then with the :class:`usv_mj.control.BaselineController`'s action every step (env + expert), in the same run;
rates are env steps per second (sims x steps / s), medians over ``--repeats`` timed runs after a warm-up
(:func:`timing.median_rate`). Prints one JSON object ``{"results": [{"B", "expert_env_steps_per_s",
"env_steps_per_s", "expert_share"}], "meta": {...}}``.
Run: python bench/expert.py [--sizes 64 256] [--steps 30] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from timing import median_rate  # noqa: E402
from usv_mj.control import BaselineController  # noqa: E402
from usv_mj.runs import versions  # noqa: E402
from usv_mj.tasks import MaritimeEnv, task_config  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="mixed")
    parser.add_argument("--sizes", type=int, nargs="+", default=[64, 256])
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    results = []
    for b in args.sizes:
        env = MaritimeEnv(task_config(args.task), num_envs=b, seed=0)
        expert = BaselineController()
        action = np.tile([0.0, 0.6], (b, 1))

        def env_alone():
            for _ in range(args.steps):
                env.step(action)

        def with_expert():
            for _ in range(args.steps):
                env.step(expert(env))

        env_rate = median_rate(env_alone, args.steps * b, args.repeats)
        expert_rate = median_rate(with_expert, args.steps * b, args.repeats)
        results.append({"B": b, "expert_env_steps_per_s": round(expert_rate, 1), "env_steps_per_s": round(env_rate, 1),
                        "expert_share": round(1.0 - expert_rate / env_rate, 3)})
    print(json.dumps({"results": results, "task": args.task, "steps": args.steps,
                      "meta": {**versions(), "cpus": os.cpu_count()}}))


if __name__ == "__main__":
    main()
