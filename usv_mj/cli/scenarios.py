"""``usv-mj scenarios``: generate Sea-Sense scenario datasets and look at them (paper §5.1, Table 4, Algorithm 5).

Examples::

    usv-mj scenarios list
    usv-mj scenarios generate --distribution mixed --count 1000 --seed 0 --out data/sea_sense --workers 2
    usv-mj scenarios show data/sea_sense/mixed_000007.json --out s7.png

A dataset folder holds one JSON file per scenario (``<distribution>_<index>.json``, readable with
:meth:`usv_mj.scenarios.ScenarioSpec.load`) and ``manifest.json``: the distribution and its full config, the
seed, the index range, counts per tier, encounter types and archetypes, rejections, timing and versions. Any
scenario can be rebuilt from ``(distribution, index, seed)`` with :func:`usv_mj.scenarios.generate`.

The folder is a run folder (:class:`usv_mj.runs.Run`, ``run.json``): each scenario file is written as it is
generated and its manifest row logged at once; on SIGINT or SIGTERM the manifest of the scenarios kept is written
(``"complete": false``) and ``--resume DIR`` generates only the missing ones, ending with the same files and
manifest rows as an uninterrupted run.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import multiprocessing
import sys
from pathlib import Path

from usv_mj.cli import args as types
from usv_mj.runs import SCRATCH, Run, command_arguments, guard, ignore_interrupts, protected, versions, write_json
from usv_mj.scenarios import DISTRIBUTIONS, ScenarioSpec, describe, generate_with_stats, get_distribution

MANIFEST = "manifest.json"
ROWS = f"{SCRATCH}/scenarios.jsonl"
"""The manifest rows of the scenarios written so far (the run's log until it is complete)."""
MAX_WORKERS = 256
DEFAULTS = {"distribution": "mixed", "count": 100, "seed": 0, "start_index": 0}
"""The arguments that define a dataset, and their defaults (saved in ``run.json``, restored by ``--resume``)."""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``scenarios`` sub-command (``list``, ``generate``, ``show``) to the ``usv-mj`` parser."""
    parser = subparsers.add_parser(
        "scenarios", help="generate and show Sea-Sense scenarios (Table 4, Algorithm 5)",
        description="Procedural scenarios of the paper's Sea-Sense dataset (§5.1, Table 4, Algorithm 5).")
    sub = parser.add_subparsers(dest="action", metavar="ACTION")
    sub.required = True
    listing = sub.add_parser("list", help="list the scenario distributions")
    listing.set_defaults(func=run_list)
    gen = sub.add_parser("generate", help="write a dataset: one JSON per scenario plus manifest.json")
    gen.add_argument("--distribution", help=f"one of: {', '.join(DISTRIBUTIONS)} (default: mixed)")
    gen.add_argument("--count", type=types.integer(1, types.MAX_SCENARIO_COUNT),
                     help="number of scenarios (default: 100)")
    gen.add_argument("--seed", type=types.seed, help="dataset seed (default: 0)")
    gen.add_argument("--start-index", type=types.integer(0, 2**40), help="index of the first scenario (default: 0)")
    gen.add_argument("--out", type=types.output_dir, help="output folder (default: runs/scenarios-<UTC time>)")
    gen.add_argument("--overwrite", action="store_true",
                     help="replace the earlier dataset in --out (a non-empty --out is refused without it)")
    gen.add_argument("--resume", type=types.input_dir, metavar="DIR",
                     help="continue the interrupted dataset in DIR with its saved arguments")
    gen.add_argument("--workers", type=types.integer(1, MAX_WORKERS), default=1, help="worker processes (default: 1)")
    gen.set_defaults(func=run_generate)
    show = sub.add_parser("show", help="print a scenario and render it top-down (north up, east right)")
    show.add_argument("file", type=types.input_file, help="scenario JSON file")
    show.add_argument("--out", type=types.output_file(*types.IMAGE_SUFFIXES),
                      help="picture to write, .png, .pdf or .svg (default: the scenario file with .png)")
    show.set_defaults(func=run_show)


def run_list(args: argparse.Namespace) -> int:
    """Print the registered distributions."""
    for name, config in DISTRIBUTIONS.items():
        print(f"{name:<20} {config.description}")
    return 0


def _one(job: tuple[str, int, int, str]) -> dict:
    """Generate and save one scenario; its manifest row."""
    distribution, index, seed, out = job
    spec, stats = generate_with_stats(distribution, index, seed)
    name = f"{distribution}_{index:06d}.json"
    spec.save(Path(out) / name)
    return {"index": index, "file": name, "tier": spec.tier, "traffic": len(spec.traffic),
            "obstacles": len(spec.static_map.circles) + len(spec.static_map.polygons),
            "coastlines": len(spec.static_map.coastlines), "events": [e.kind for e in spec.events],
            "encounters": [v.encounter for v in spec.traffic], "behaviours": [v.behaviour for v in spec.traffic],
            "attempts": stats.attempts, "rejections": stats.rejections, "time_s": round(stats.time_s, 4)}


def run_generate(args: argparse.Namespace) -> int:
    """Write the dataset (a progress bar on stderr when it is a terminal); returns the exit code."""
    state: dict = {"run": None, "rows": [], "count": 0}

    def work() -> int:
        with protected():  # an interrupt from here on finds the run folder in the state
            run, arguments, config = _prepare(args)
            state.update(run=run, count=arguments["count"], config=config, arguments=arguments)
        rows = state["rows"] = _kept(run, arguments)
        _generate(run, config, arguments, rows, args.workers)
        manifest = _manifest(config, arguments, args.workers, rows, run.elapsed(), complete=True)
        write_json(run.path / MANIFEST, manifest)
        run.complete()
        tiers = ", ".join(f"tier {t}: {n}" for t, n in manifest["counts_per_tier"].items())
        print(f"wrote {len(rows)} scenarios ({tiers}) to {run.path} in {manifest['time_s']:.1f} s "
              f"({manifest['scenarios_per_s']:.1f} scenarios/s)")
        return 0

    def on_interrupt() -> None:
        run, rows = state["run"], sorted(state["rows"], key=lambda r: r["index"])
        write_json(run.path / MANIFEST, _manifest(state["config"], state["arguments"], args.workers, rows,
                                                  run.elapsed(), complete=False))

    return guard(lambda: state["run"], work, lambda: f"{len(state['rows'])} of {state['count']} scenarios",
                 "scenarios generate", on_interrupt=on_interrupt)


def _prepare(args: argparse.Namespace):
    """Resolve and validate the arguments, then create (or reopen) the dataset folder."""
    run, arguments = command_arguments(args, "scenarios generate", DEFAULTS, what="dataset")
    config = get_distribution(arguments["distribution"])
    if run is None:
        run = Run.start(args.out, "scenarios generate", arguments, overwrite=args.overwrite)
    else:
        run.mark_running()
    return run, arguments, config


def _kept(run: Run, arguments: dict) -> list[dict]:
    """The rows of the scenarios already written whose files are there (a missing file is generated again)."""
    first, last = arguments["start_index"], arguments["start_index"] + arguments["count"]
    rows = {r["index"]: r for r in run.rows(ROWS) if first <= r["index"] < last and (run.path / r["file"]).exists()}
    return [rows[k] for k in sorted(rows)]


def _generate(run: Run, config, arguments: dict, rows: list[dict], workers: int) -> None:
    """Generate every scenario of the range that ``rows`` lacks, logging each row as its file is written."""
    from tqdm import tqdm

    done = {r["index"] for r in rows}
    first = arguments["start_index"]
    jobs = [(config.name, i, arguments["seed"], str(run.path)) for i in range(first, first + arguments["count"])
            if i not in done]
    with tqdm(total=arguments["count"], initial=len(rows), file=sys.stderr, unit="scenario",
              desc=f"{config.name} seed {arguments['seed']}", disable=None) as bar:  # a bar on a terminal only

        def keep(row: dict) -> None:
            with protected():
                run.append(ROWS, row)
                rows.append(row)
            bar.update()

        if workers == 1:
            for job in jobs:
                keep(_one(job))
        else:
            with multiprocessing.get_context("fork").Pool(workers, initializer=ignore_interrupts) as pool:
                for row in pool.imap(_one, jobs, chunksize=4):
                    keep(row)
    rows.sort(key=lambda r: r["index"])


def _manifest(config, arguments: dict, workers: int, rows: list[dict], elapsed: float, complete: bool) -> dict:
    tiers = collections.Counter(r["tier"] for r in rows)
    rejections = collections.Counter()
    for r in rows:
        rejections.update(r["rejections"])
    return {
        "format": "usv-mj.scenario-dataset", "version": 1,
        "distribution": config.name, "description": config.description, "seed": arguments["seed"],
        "start_index": arguments["start_index"], "count": len(rows), "complete": complete,
        "counts_per_tier": {str(t): tiers.get(t, 0) for t in (1, 2, 3)},
        "traffic_vessels": sum(r["traffic"] for r in rows),
        "encounters": dict(collections.Counter(e for r in rows for e in r["encounters"])),
        "behaviours": dict(collections.Counter(b for r in rows for b in r["behaviours"])),
        "events": dict(collections.Counter(e for r in rows for e in r["events"])),
        "rejections": dict(rejections), "time_s": round(elapsed, 3),
        "scenarios_per_s": len(rows) / elapsed if elapsed > 0 else None, "workers": workers,
        "regenerate": "usv_mj.scenarios.generate(distribution, index, seed)",
        "distribution_config": dataclasses.asdict(config), "versions": versions(),
        "files": [{k: r[k] for k in ("index", "file", "tier", "traffic", "obstacles", "coastlines", "events")}
                  for r in rows],
    }


def run_show(args: argparse.Namespace) -> int:
    """Print a summary of a scenario file and write its top-down PNG."""
    from usv_mj.scenarios.plot import plot_scenario

    path = Path(args.file)
    if not path.is_file():
        raise FileNotFoundError(f"no scenario file {path}")
    spec = ScenarioSpec.load(path)
    print(describe(spec))
    png = plot_scenario(spec, args.out or path.with_suffix(".png"))
    print(f"picture written to {png}")
    return 0
