"""``usv-mj simulate`` and ``usv-mj evaluate``: seeded episodes of a task through the deployment loop.

``simulate`` runs a controller on a task and writes per-episode metrics and a top-down plot; ``evaluate``
runs a suite (the edge cases of paper §5.9 / Table 11, or any task) with the shield on or off and reports the
safety figures, with videos of the worst episodes.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from usv_mj.control.controllers import CONTROLLERS, make_controller
from usv_mj.control.deployment import DeploymentConfig, run_deployment
from usv_mj.runs import create_run_dir, to_jsonable, versions, write_json
from usv_mj.shield.config import BARRIERS, VesselShieldConfig
from usv_mj.tasks import ALL_TASKS, task_config

SUITES = {"edge_cases": "edge_case"}


def _common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--controller", default="baseline", choices=sorted(CONTROLLERS))
    parser.add_argument("--episodes", type=int, default=20, help="number of seeded episodes (default 20)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--num-envs", type=int, default=16, help="sims stepped together (default 16)")
    parser.add_argument("--time-limit", type=float, help="episode time limit in s (default: the task's)")
    parser.add_argument("--out", type=Path, help="run folder (default runs/<command>-<timestamp>)")
    parser.add_argument("--json", action="store_true", help="print the aggregate as one JSON object")


def register(subparsers) -> None:
    sim = subparsers.add_parser("simulate", help="run a controller on a task: per-episode metrics and plots",
                                description="Run seeded episodes of a task with a controller (Algorithm 2 loop, "
                                            "shield optional) and write a run folder.")
    sim.add_argument("--task", required=True, choices=list(ALL_TASKS))
    sim.add_argument("--shield", choices=("on", "off"), default="off")
    sim.add_argument("--record", action="store_true", help="save every episode as .npz (for usv-mj render)")
    _common(sim)
    sim.set_defaults(func=simulate)
    ev = subparsers.add_parser("evaluate", help="safety evaluation of a suite with the shield on or off",
                               description="Edge-case evaluation (paper §5.9, Table 11): collision rate, minimum "
                                           "distances, shield interventions, infeasibility, mission outcomes; videos "
                                           "of the worst episodes.")
    ev.add_argument("--suite", required=True, choices=sorted(SUITES) + list(ALL_TASKS))
    ev.add_argument("--shield", choices=("on", "off"), default="on")
    ev.add_argument("--barrier", choices=BARRIERS, default="predictive",
                    help="shield barrier: predictive look-ahead (default) or the position HOCBF")
    ev.add_argument("--videos", type=int, default=3, help="videos of the K worst episodes (default 3; 0: none)")
    _common(ev)
    ev.set_defaults(func=evaluate)


def _run(args, task: str, shield: bool, record: bool, job: str):
    if args.episodes < 1:
        raise ValueError(f"--episodes = {args.episodes} must be >= 1")
    folder = create_run_dir(args.out, job)
    overrides = {} if args.time_limit is None else {"time_limit_s": args.time_limit}
    config = task_config(task, **overrides)
    write_json(folder / "config.json", {"command": job, "task": task, "controller": args.controller,
                                        "shield": shield, "barrier": getattr(args, "barrier", "predictive"),
                                        "episodes": args.episodes, "seed": args.seed,
                                        "num_envs": args.num_envs, "task_config": _describe(config),
                                        "versions": versions()})
    from tqdm import tqdm

    bar = tqdm(total=args.episodes, desc=f"{job} {task}", unit="ep", disable=None)

    def progress(done, total):
        bar.update(done - bar.n)

    started = time.perf_counter()
    shield_config = VesselShieldConfig(barrier=getattr(args, "barrier", "predictive"))
    episodes, records = run_deployment(task, args.episodes, args.seed, make_controller(args.controller),
                                       num_envs=args.num_envs,
                                       config=DeploymentConfig(shield=shield, shield_config=shield_config),
                                       record=record, progress=progress, **overrides)
    bar.close()
    with (folder / "episodes.jsonl").open("w") as handle:
        for info in episodes:
            handle.write(json.dumps(to_jsonable(info)) + "\n")
    return folder, episodes, records, time.perf_counter() - started


def _describe(config) -> dict:
    import dataclasses

    return to_jsonable(dataclasses.asdict(config))


def simulate(args) -> int:
    from eval.plots import plot_episodes
    from usv_mj.control import aggregate

    folder, episodes, records, seconds = _run(args, args.task, args.shield == "on", True, "simulate")
    summary = aggregate(episodes)
    report = {"episodes": summary["episodes"], "success_rate": summary["success_rate"],
              "collision_rate": summary["collision_rate"], "ccr": summary["ccr"],
              "mean_path_length": summary["mean_path_length"], "min_distance": summary["min_distance"],
              "details": summary, "seconds": seconds}
    write_json(folder / "summary.json", report)
    plot_episodes(records[:8], folder / "trajectories.png")
    if args.record:
        (folder / "episodes").mkdir(exist_ok=True)
        for record in records:
            m = record.meta["metrics"]
            record.save(folder / "episodes" / f"env{m['env']:03d}_ep{m['episode']:03d}.npz")
    if args.json:
        print(json.dumps(to_jsonable({k: v for k, v in report.items() if k != "details"})))
    else:
        print(f"{args.task}: {report['episodes']} episodes in {seconds:.0f} s, success {report['success_rate']:.2f}, "
              f"collision {report['collision_rate']:.2f}, CCR {report['ccr']:.2f}\nrun folder: {folder}")
    return 0


def evaluate(args) -> int:
    from eval.render import RenderOptions, render_episode

    task = SUITES.get(args.suite, args.suite)
    folder, episodes, records, seconds = _run(args, task, args.shield == "on", args.videos > 0, "evaluate")
    distances = np.array([e["min_distance"] for e in episodes])
    decisions = sum(e.get("decisions", 0.0) for e in episodes)
    outcomes: dict[str, int] = {}
    for e in episodes:
        outcomes[e["outcome"]] = outcomes.get(e["outcome"], 0) + 1
    report = {
        "episodes": len(episodes), "collision_rate": float(np.mean([e["collision"] for e in episodes])),
        "min_distance_mean": (float(np.mean(distances[np.isfinite(distances)])) if np.isfinite(distances).any()
                              else math.nan),
        "min_distance_median": float(np.median(distances)), "min_distance_p05": float(np.percentile(distances, 5)),
        "min_distance_min": float(distances.min()), "intervention_rate":
            sum(e.get("shield_interventions", 0.0) for e in episodes) / decisions if decisions else 0.0,
        "infeasible_count": int(sum(e.get("shield_infeasible", 0.0) for e in episodes)), "outcomes": outcomes,
        "shield": args.shield, "suite": args.suite, "seconds": seconds,
    }
    write_json(folder / "summary.json", report)
    if args.videos > 0 and records:
        worst = np.argsort([r.meta["metrics"]["min_distance"] for r in records])[:args.videos]
        for rank, k in enumerate(worst):
            m = records[k].meta["metrics"]
            stem = folder / f"worst{rank}_env{m['env']:03d}_ep{m['episode']:03d}"
            records[k].save(stem.with_suffix(".npz"))
            render_episode(records[k], stem.with_suffix(".mp4"), RenderOptions())
    if args.json:
        print(json.dumps(to_jsonable({k: v for k, v in report.items() if k not in ("shield", "suite", "seconds")})))
    else:
        print(f"{args.suite} (shield {args.shield}): {report['episodes']} episodes, collision rate "
              f"{report['collision_rate']:.3f}, min distance mean {report['min_distance_mean']:.1f} m / median "
              f"{report['min_distance_median']:.1f} m / p05 {report['min_distance_p05']:.1f} m / min "
              f"{report['min_distance_min']:.1f} m, interventions {report['intervention_rate']:.3f}, "
              f"infeasible {report['infeasible_count']}, outcomes {outcomes}\nrun folder: {folder}")
    return 0
