"""``usv-mj simulate`` and ``usv-mj evaluate``: seeded episodes of a task through the deployment loop.

``simulate`` runs a controller on a task and writes per-episode metrics and a top-down plot; ``evaluate``
runs a suite (the edge cases of paper §5.9 / Table 11, or any task) with the shield on or off and reports the
safety figures, with videos of the worst episodes.

The run folder (:class:`usv_mj.runs.Run`) holds ``run.json`` (the arguments and the status: running, interrupted,
complete), ``config.json`` (the task config, versions), ``episodes.jsonl`` (one metrics line per episode, written
the moment it ends, with its recording), ``summary.json`` and the plots or videos. Episode k is seeded by
(task, seed, k) alone (:func:`usv_mj.control.episodes.run_episodes`), so ``--num-envs`` changes only the speed, and
``--resume DIR`` after an interrupt runs only the episodes DIR lacks and ends with the same episodes and summary as
an uninterrupted run.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from usv_mj.cli import args as types
from usv_mj.control.controllers import CONTROLLER_METAVAR, controller_argument, make_controller
from usv_mj.control.deployment import DeploymentConfig
from usv_mj.control.episodes import run_episodes
from usv_mj.control.metrics import aggregate, safety
from usv_mj.runs import Run, command_arguments, guard, protected, to_jsonable, versions, write_json
from usv_mj.shield.vessel_config import BARRIERS, VesselShieldConfig
from usv_mj.tasks import ALL_TASKS, task_config

SUITES = {"edge_cases": "edge_case", "edge_cases_pursuit": "edge_case_pursuit"}
AVOIDABILITY = ("edge_case_pursuit",)
"""Tasks whose summary splits the collision rate into avoidable and unavoidable episodes
(:func:`usv_mj.control.reachability.episode_avoidability`)."""

EPISODES = "episodes.jsonl"
PLOTTED = 8
"""``simulate`` draws episodes 0..PLOTTED-1 in ``trajectories.png``."""
MAX_EPISODES, MAX_ENVS, MAX_VIDEOS = 1_000_000, 4096, 100

DEFAULTS = {
    "simulate": {"task": None, "controller": "baseline", "shield": "off", "episodes": 20, "seed": 0,
                 "time_limit": None, "record": False},
    "evaluate": {"suite": None, "controller": "baseline", "shield": "on", "barrier": "predictive", "episodes": 20,
                 "seed": 0, "time_limit": None, "videos": 3},
}
"""The run-defining arguments of each command and their defaults (the one place for them): saved in ``run.json``
and restored by ``--resume``. ``--num-envs`` is not among them: it changes only the speed."""

EVALUATE_JSON = ("episodes", "collision_rate", "min_distance_mean", "min_distance_median", "min_distance_p05",
                 "min_distance_min", "intervention_rate", "infeasible_count", "outcomes", "avoidability")
"""The figures ``evaluate --json`` prints (``summary.json`` has all of :func:`usv_mj.control.metrics.safety`)."""


def _common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--controller", type=controller_argument, metavar=CONTROLLER_METAVAR,
                        help="controller (default baseline); policy:PATH runs a checkpoint of usv-mj train")
    parser.add_argument("--episodes", type=types.integer(1, MAX_EPISODES),
                        help="number of seeded episodes (default 20)")
    parser.add_argument("--seed", type=types.seed, help="seed of the episodes (default 0)")
    parser.add_argument("--num-envs", type=types.integer(1, MAX_ENVS), default=16,
                        help="sims stepped together (default 16); changes only the speed, never the episodes")
    parser.add_argument("--time-limit", type=types.number(0.0, 1e6, low_open=True, high_open=True, unit="s"),
                        help="episode time limit in s (default: the task's)")
    parser.add_argument("--out", type=types.output_dir, help="run folder (default runs/<command>-<timestamp>)")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace the earlier run in --out (a non-empty --out is refused without it)")
    parser.add_argument("--resume", type=types.input_dir, metavar="DIR",
                        help="continue the interrupted run in DIR with its saved arguments")
    parser.add_argument("--json", action="store_true", help="print the aggregate as one JSON object")


def register(subparsers) -> None:
    sim = subparsers.add_parser("simulate", help="run a controller on a task: per-episode metrics and plots",
                                description="Run seeded episodes of a task with a controller (Algorithm 2 loop, "
                                            "shield optional) and write a run folder.")
    sim.add_argument("--task", choices=list(ALL_TASKS), help="the task (required unless --resume)")
    sim.add_argument("--shield", choices=("on", "off"), help="CBF shield (default off)")
    sim.add_argument("--record", action="store_true", default=None,
                     help="save every episode as .npz (for usv-mj render)")
    _common(sim)
    sim.set_defaults(func=simulate)
    ev = subparsers.add_parser("evaluate", help="safety evaluation of a suite with the shield on or off",
                               description="Edge-case evaluation (paper §5.9, Table 11): collision rate, minimum "
                                           "distances, shield interventions, infeasibility, mission outcomes; videos "
                                           "of the worst episodes.")
    ev.add_argument("--suite", choices=sorted(SUITES) + list(ALL_TASKS), help="the suite (required unless --resume)")
    ev.add_argument("--shield", choices=("on", "off"), help="CBF shield (default on)")
    ev.add_argument("--barrier", choices=BARRIERS,
                    help="shield barrier: predictive look-ahead (default) or the position HOCBF")
    ev.add_argument("--videos", type=types.integer(0, MAX_VIDEOS),
                    help="videos of the K worst episodes (default 3; 0: none)")
    _common(ev)
    ev.set_defaults(func=evaluate)


class _Recordings:
    """Which finished episodes' recordings a run keeps on disk, so that a resumed run still has what its final
    outputs need: every episode with ``simulate --record`` (``episodes/``), episodes 0..7 for simulate's plot and,
    for evaluate, the current K worst by (minimum distance, index) for the videos (the run's scratch folder)."""

    def __init__(self, run: Run, job: str, arguments: dict):
        self.run = run
        self.every = job == "simulate" and bool(arguments["record"])
        self.first = PLOTTED if job == "simulate" else 0
        self.worst = arguments["videos"] if job == "evaluate" else 0
        self.needed = self.every or self.first > 0 or self.worst > 0

    def path(self, k: int) -> Path:
        folder = self.run.path / "episodes" if self.every else self.run.scratch
        folder.mkdir(exist_ok=True)
        return folder / f"episode_{k:06d}.npz"

    def worst_of(self, rows: list[dict]) -> list[int]:
        ranked = sorted(rows, key=lambda e: (e["min_distance"], e["episode"]))
        return [e["episode"] for e in ranked[:self.worst]]

    def wanted(self, rows: list[dict]) -> set[int]:
        keep = {e["episode"] for e in rows if self.every or e["episode"] < self.first}
        return keep | set(self.worst_of(rows))

    def usable(self, rows: list[dict]) -> list[dict]:
        """The kept rows whose recordings are on disk where needed (a row without its recording, which only a hard
        kill can leave, is run again; dropping it can make another row one of the K worst, hence the loop)."""
        while True:
            wanted = self.wanted(rows)
            keep = [e for e in rows if e["episode"] not in wanted or self.path(e["episode"]).exists()]
            if len(keep) == len(rows):
                return rows
            rows = keep

    def add(self, row: dict, record, rows: list[dict]) -> None:
        """Save ``row``'s recording if the outputs need it (``rows`` includes ``row``); drop those no longer needed."""
        wanted = self.wanted(rows)
        if row["episode"] in wanted:
            path = self.path(row["episode"])
            temporary = path.with_name(f".tmp_{path.name}")
            record.save(temporary)
            temporary.replace(path)
        if self.worst and not self.every:
            for stale in self.run.scratch.glob("episode_*.npz"):
                if int(stale.stem.split("_")[1]) not in wanted:
                    stale.unlink()

    def load(self, k: int):
        from usv_mj.tasks.episode import EpisodeRecord

        return EpisodeRecord.load(self.path(k))


def _prepare(args, job: str):
    """Resolve and validate every argument, then create (or reopen) the run folder: nothing is made before."""
    run, arguments = command_arguments(args, job, DEFAULTS[job])
    key = "task" if job == "simulate" else "suite"
    if arguments[key] is None:
        raise ValueError(f"--{key} is required (or --resume DIR)")
    task = arguments["task"] if job == "simulate" else SUITES.get(arguments["suite"], arguments["suite"])
    overrides = {} if arguments["time_limit"] is None else {"time_limit_s": arguments["time_limit"]}
    config = task_config(task, **overrides)
    make_controller(arguments["controller"])
    deployment = DeploymentConfig(shield=arguments["shield"] == "on",
                                  shield_config=VesselShieldConfig(barrier=arguments.get("barrier", "predictive")))
    if run is None:
        run = Run.start(args.out, job, arguments, overwrite=args.overwrite)
        write_json(run.path / "config.json", {"command": job, **arguments, "task": task,
                                              "task_config": to_jsonable(_asdict(config)), "versions": versions()})
    else:
        run.mark_running()
    return run, arguments, task, overrides, deployment


def _asdict(config) -> dict:
    import dataclasses

    return dataclasses.asdict(config)


def _episodes(args, job: str, state: dict) -> tuple[Run, dict, list[dict], _Recordings]:
    """Every episode of the run: those kept in the folder, then the rest, each written as it ends."""
    from tqdm import tqdm

    with protected():  # an interrupt from here on finds the run folder in the state
        run, arguments, task, overrides, deployment = _prepare(args, job)
        state["run"], state["total"] = run, arguments["episodes"]
    recordings = _Recordings(run, job, arguments)
    rows = recordings.usable([e for e in run.rows(EPISODES) if e["episode"] < arguments["episodes"]])
    run.rewrite(EPISODES, rows)
    state["kept"] = len(rows)
    done = {e["episode"] for e in rows}
    todo = [k for k in range(arguments["episodes"]) if k not in done]
    with tqdm(total=arguments["episodes"], initial=len(rows), desc=f"{job} {task}", unit="ep", disable=None) as bar:

        def on_episode(metrics: dict, record) -> None:
            with protected():
                rows.append(metrics)
                run.append(EPISODES, metrics, files=(lambda: recordings.add(metrics, record, rows))
                           if recordings.needed else None)
                state["kept"] = len(rows)
            bar.update()

        if todo:
            run_episodes(task, todo, arguments["seed"], make_controller(arguments["controller"]),
                         num_envs=args.num_envs, config=deployment, record=recordings.needed,
                         on_episode=on_episode, **overrides)
    rows.sort(key=lambda e: e["episode"])
    run.rewrite(EPISODES, rows)
    return run, arguments, rows, recordings


def _execute(args, job: str, finish) -> int:
    state = {"run": None, "kept": 0, "total": 0}

    def work() -> int:
        run, arguments, episodes, recordings = _episodes(args, job, state)
        return finish(args, run, arguments, episodes, recordings)

    return guard(lambda: state["run"], work, lambda: f"{state['kept']} of {state['total']} episodes", job)


def simulate(args) -> int:
    return _execute(args, "simulate", _finish_simulate)


def evaluate(args) -> int:
    return _execute(args, "evaluate", _finish_evaluate)


def _finish_simulate(args, run: Run, arguments: dict, episodes: list[dict], recordings: _Recordings) -> int:
    from eval.plots import plot_episodes

    summary = aggregate(episodes)
    report = {"episodes": summary["episodes"], "success_rate": summary["success_rate"],
              "collision_rate": summary["collision_rate"], "ccr": summary["ccr"],
              "mean_path_length": summary["mean_path_length"], "min_distance": summary["min_distance"],
              "details": summary, "seconds": run.elapsed()}
    write_json(run.path / "summary.json", report)
    plot_episodes([recordings.load(k) for k in range(min(PLOTTED, len(episodes)))], run.path / "trajectories.png")
    run.complete()
    if args.json:
        print(json.dumps(to_jsonable({k: v for k, v in report.items() if k != "details"})))
    else:
        print(f"{arguments['task']}: {report['episodes']} episodes in {report['seconds']:.0f} s, success "
              f"{report['success_rate']:.2f}, collision {report['collision_rate']:.2f}, CCR {report['ccr']:.2f}\n"
              f"run folder: {run.path}")
    return 0


def _finish_evaluate(args, run: Run, arguments: dict, episodes: list[dict], recordings: _Recordings) -> int:
    from eval.render import RenderOptions, render_episode

    report = {**safety(episodes), "shield": arguments["shield"], "suite": arguments["suite"],
              "seconds": run.elapsed()}
    task = SUITES.get(arguments["suite"], arguments["suite"])
    if task in AVOIDABILITY:
        from usv_mj.control.reachability import AvoidabilityConfig, episode_avoidability

        horizon = AvoidabilityConfig(horizon_s=arguments["time_limit"])  # the episodes' own time limit
        report["avoidability"] = episode_avoidability(episodes, task, horizon)
        report["avoidability_episodes"] = report["avoidability"].pop("episodes")
    write_json(run.path / "summary.json", report)
    for rank, k in enumerate(recordings.worst_of(episodes)):
        record = recordings.load(k)
        stem = run.path / f"worst{rank}_episode{k:06d}"
        record.save(stem.with_suffix(".npz"))
        render_episode(record, stem.with_suffix(".mp4"), RenderOptions())
    run.complete()
    if args.json:
        print(json.dumps(to_jsonable({k: report[k] for k in EVALUATE_JSON if k in report})))
    else:
        print(f"{arguments['suite']} (shield {arguments['shield']}): {report['episodes']} episodes, collision rate "
              f"{report['collision_rate']:.3f}, min distance mean {report['min_distance_mean']:.1f} m / median "
              f"{report['min_distance_median']:.1f} m / p05 {report['min_distance_p05']:.1f} m / min "
              f"{report['min_distance_min']:.1f} m, interventions {report['intervention_rate']:.3f}, "
              f"infeasible {report['infeasible_count']}, outcomes {report['outcomes']}\nrun folder: {run.path}")
        if "avoidability" in report:
            split = report["avoidability"]
            print(f"collisions avoidable / unavoidable: {split['collisions_avoidable']} of "
                  f"{split['avoidable_episodes']} / {split['collisions_unavoidable']} of "
                  f"{split['unavoidable_episodes']} episodes")
    return 0
