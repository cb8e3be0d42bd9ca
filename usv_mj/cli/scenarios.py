"""``usv-mj scenarios``: generate Sea-Sense scenario datasets and look at them (paper §5.1, Table 4, Algorithm 5).

Examples::

    usv-mj scenarios list
    usv-mj scenarios generate --distribution mixed --count 1000 --seed 0 --out data/sea_sense --workers 2
    usv-mj scenarios show data/sea_sense/mixed_000007.json --out s7.png

A dataset folder holds one JSON file per scenario (``<distribution>_<index>.json``, readable with
:meth:`usv_mj.scenarios.ScenarioSpec.load`) and ``manifest.json``: the distribution and its full config, the
seed, the index range, counts per tier, encounter types and archetypes, rejections, timing and versions. Any
scenario can be rebuilt from ``(distribution, index, seed)`` with :func:`usv_mj.scenarios.generate`.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import multiprocessing
import sys
import time
from pathlib import Path

from usv_mj.runs import create_run_dir, versions, write_json
from usv_mj.scenarios import DISTRIBUTIONS, ScenarioSpec, describe, generate_with_stats, get_distribution

MANIFEST = "manifest.json"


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
    gen.add_argument("--distribution", default="mixed", help=f"one of: {', '.join(DISTRIBUTIONS)} (default: mixed)")
    gen.add_argument("--count", type=int, default=100, help="number of scenarios (default: 100)")
    gen.add_argument("--seed", type=int, default=0, help="dataset seed (default: 0)")
    gen.add_argument("--start-index", type=int, default=0, help="index of the first scenario (default: 0)")
    gen.add_argument("--out", help="output folder (default: runs/scenarios-<UTC time>)")
    gen.add_argument("--workers", type=int, default=1, help="worker processes (default: 1)")
    gen.set_defaults(func=run_generate)
    show = sub.add_parser("show", help="print a scenario and render it top-down (north up, east right)")
    show.add_argument("file", help="scenario JSON file")
    show.add_argument("--out", help="PNG to write (default: the scenario file with .png)")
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
    """Write the dataset with a progress bar on stderr; returns the exit code."""
    from tqdm import tqdm

    config = get_distribution(args.distribution)
    for name in ("count", "workers"):
        if getattr(args, name) < 1:
            raise ValueError(f"--{name} must be >= 1, got {getattr(args, name)}")
    for name in ("seed", "start_index"):
        if getattr(args, name) < 0:
            raise ValueError(f"--{name.replace('_', '-')} must be >= 0, got {getattr(args, name)}")
    out = create_run_dir(args.out, "scenarios")
    jobs = [(config.name, i, args.seed, str(out)) for i in range(args.start_index, args.start_index + args.count)]
    rows = []
    t0 = time.perf_counter()
    bar = tqdm(total=len(jobs), file=sys.stderr, unit="scenario", desc=f"{config.name} seed {args.seed}")
    if args.workers == 1:
        for job in jobs:
            rows.append(_one(job))
            bar.update()
    else:
        with multiprocessing.get_context("fork").Pool(args.workers) as pool:
            for row in pool.imap(_one, jobs, chunksize=4):
                rows.append(row)
                bar.update()
    bar.close()
    elapsed = time.perf_counter() - t0
    manifest = _manifest(config, args, rows, elapsed)
    write_json(out / MANIFEST, manifest)
    tiers = ", ".join(f"tier {t}: {n}" for t, n in manifest["counts_per_tier"].items())
    print(f"wrote {len(rows)} scenarios ({tiers}) to {out} in {elapsed:.1f} s "
          f"({manifest['scenarios_per_s']:.1f} scenarios/s)")
    return 0


def _manifest(config, args: argparse.Namespace, rows: list[dict], elapsed: float) -> dict:
    tiers = collections.Counter(r["tier"] for r in rows)
    rejections = collections.Counter()
    for r in rows:
        rejections.update(r["rejections"])
    return {
        "format": "usv-mj.scenario-dataset", "version": 1,
        "distribution": config.name, "description": config.description, "seed": args.seed,
        "start_index": args.start_index, "count": len(rows),
        "counts_per_tier": {str(t): tiers.get(t, 0) for t in (1, 2, 3)},
        "traffic_vessels": sum(r["traffic"] for r in rows),
        "encounters": dict(collections.Counter(e for r in rows for e in r["encounters"])),
        "behaviours": dict(collections.Counter(b for r in rows for b in r["behaviours"])),
        "events": dict(collections.Counter(e for r in rows for e in r["events"])),
        "rejections": dict(rejections), "time_s": round(elapsed, 3),
        "scenarios_per_s": len(rows) / elapsed if elapsed > 0 else None, "workers": args.workers,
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
