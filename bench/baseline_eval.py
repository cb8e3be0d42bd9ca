"""Benchmark: success, collision and COLREGs compliance of the classical baseline (LOS + COLREGs velocity obstacles).

For each task, ``--episodes`` seeded episodes are run with :class:`usv_mj.control.BaselineController`, batched over
``--num-envs`` sims (episode k is seeded by (task, seed, k) alone, so the episode set depends neither on the batch
nor on how fast episodes end; see :func:`usv_mj.control.run_episodes`). Each result row is
:func:`usv_mj.control.aggregate` (rates with 95 % Wilson intervals, pooled CCR) plus the wall time and the
throughput in env steps per second (env and controller together).

Run ``python bench/baseline_eval.py --tasks open_ocean port --episodes 100 --seed 0`` from the repository root; it
prints one JSON object ``{"results": [...], "meta": {...}}``. ``--out`` also writes it, and ``--episodes-out``
writes every episode's metric dict (JSON lines).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from usv_mj.control import BaselineConfig, BaselineController, aggregate, run_episodes  # noqa: E402
from usv_mj.runs import to_jsonable, versions  # noqa: E402
from usv_mj.tasks import ALL_TASKS  # noqa: E402


class _Counting:
    """Wraps the controller to count env steps (calls)."""

    def __init__(self, controller: BaselineController):
        self.controller, self.steps = controller, 0

    def __call__(self, env):
        self.steps += env.num_envs
        return self.controller(env)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", nargs="+", default=["open_ocean", "port"], choices=list(ALL_TASKS))
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--num-envs", type=int, default=50)
    parser.add_argument("--out", type=Path, default=None, help="also write the JSON here")
    parser.add_argument("--episodes-out", type=Path, default=None, help="write every episode (JSON lines)")
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")
    args = parser.parse_args(argv)

    results, rows = [], []
    for task in args.tasks:
        controller = _Counting(BaselineController(BaselineConfig()))
        last = [0.0]

        def progress(done: int, total: int, task=task, t0=time.perf_counter()) -> None:
            if not args.quiet and (time.perf_counter() - last[0] > 10.0 or done == total):
                last[0] = time.perf_counter()
                print(f"[{task}] {done}/{total} episodes, {time.perf_counter() - t0:.0f} s", file=sys.stderr)

        t0 = time.perf_counter()
        episodes = run_episodes(task, args.episodes, args.seed, lambda env, c=controller: c, num_envs=args.num_envs,
                                progress=progress)
        wall = time.perf_counter() - t0
        replans = controller.controller.detours.plans
        row = {"task": task, **aggregate(episodes), "seed": args.seed, "num_envs": min(args.num_envs, args.episodes),
               "wall_s": wall, "env_steps": controller.steps, "env_steps_per_s": controller.steps / wall,
               "replans": replans}
        results.append(row)
        rows += episodes
    report = {"results": results,
              "meta": {**versions(), "cpu_count": os.cpu_count(), "argv": sys.argv[1:] if argv is None else argv,
                       "config": "BaselineConfig() defaults"}}
    text = json.dumps(to_jsonable(report), indent=1, allow_nan=True)
    print(text)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")
    if args.episodes_out is not None:
        args.episodes_out.parent.mkdir(parents=True, exist_ok=True)
        with args.episodes_out.open("w") as handle:
            for row in rows:
                handle.write(json.dumps(to_jsonable({k: v for k, v in row.items() if k != "domain"})) + "\n")
    return report


if __name__ == "__main__":
    main()
