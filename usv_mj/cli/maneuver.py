"""``usv-mj maneuver``: standard manoeuvring trials for any bundled vessel (see usv_mj.sim.maneuvers)."""

from __future__ import annotations

import argparse
import json
import time

from usv_mj.cli import args as types
from usv_mj.sim.maneuvers import TRIALS, TrialSpec, run_trial, write_trajectory_csv
from usv_mj.runs import create_run_dir, to_jsonable, versions, write_json
from usv_mj.vessels import VESSEL_NAMES, get_vessel


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "maneuver", help="run manoeuvring trials (speed, turning, zigzag, drift, or all)",
        description="Standard manoeuvring trials from rest, nautical outputs (north/east m, heading deg "
                    "clockwise from north, v and r positive to starboard). TRIAL 'all' runs every trial for "
                    "every vessel (or those given with --vessel) and writes a run folder with report.json, "
                    "trajectory CSVs and plots.")
    parser.add_argument("trial", choices=[*TRIALS, "all"])
    parser.add_argument("--vessel", action="append", choices=VESSEL_NAMES,
                        help="vessel class (repeat for several; default otter, or every vessel for 'all')")
    command = parser.add_mutually_exclusive_group()
    command.add_argument("--shaft-speeds", nargs=2, type=types.finite, metavar=("N1", "N2"),
                         help="port and starboard shaft speeds in rad/s, within the vessel's range (zigzag: NH NL)")
    command.add_argument("--action", nargs=2, type=types.number(-1.0, 1.0), metavar=("DELTA", "TAU"),
                         help="normalised action [delta, tau] in [-1, 1] instead of shaft speeds")
    parser.add_argument("--angle", type=types.finite, default=10.0, help="zig-zag heading change A in deg (default 10)")
    parser.add_argument("--current-speed", type=types.number(0.0, 5.0, unit="m/s"),
                        help="current speed in m/s, [0, 5] (default: 0.5 for drift, 0 otherwise; 0 is still water)")
    parser.add_argument("--current-direction", type=types.finite, default=90.0,
                        help="direction the current flows toward, deg clockwise from north (default 90)")
    parser.add_argument("--duration", type=types.finite, help="trial duration in s (default: per trial, Froude-scaled)")
    parser.add_argument("--json", action="store_true", help="print one JSON object (a list for several vessels)")
    parser.add_argument("--trajectory", type=types.output_file(), help="write the trajectory CSV here (single vessel)")
    parser.add_argument("--plot", type=types.output_file(*types.IMAGE_SUFFIXES),
                        help="write the trial plot (.png, .pdf or .svg) here")
    parser.add_argument("--out", type=types.output_dir,
                        help="run folder (default runs/maneuver-<timestamp> for 'all')")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    names = args.vessel or (list(VESSEL_NAMES) if args.trial == "all" else ["otter"])
    vessels = [get_vessel(name) for name in names]
    options = dict(shaft_speeds=tuple(args.shaft_speeds) if args.shaft_speeds else None,
                   action=tuple(args.action) if args.action else None, angle_deg=args.angle,
                   current_speed=args.current_speed, current_direction_deg=args.current_direction,
                   duration=args.duration)
    if args.trial == "all":
        if args.trajectory or args.plot:
            raise ValueError("--trajectory and --plot are for one trial; 'all' writes every CSV and plot into --out")
        return _run_all(args, vessels, options)
    if args.trajectory and len(vessels) != 1:
        raise ValueError("--trajectory needs a single --vessel")
    plot_path = args.plot or (types.output_file(*types.IMAGE_SUFFIXES)(str(args.trajectory.with_suffix(".png")))
                              if args.trajectory else None)
    spec = TrialSpec(args.trial, **options)
    results = run_trial(spec, vessels)
    if args.trajectory:
        write_trajectory_csv(args.trajectory, results[0].trajectory)
    if args.out:
        folder = create_run_dir(args.out, "maneuver")
        for result in results:
            write_trajectory_csv(folder / f"{result.vessel}_{spec.trial}.csv", result.trajectory)
        write_json(folder / "report.json", [r.report() for r in results])
        plot_path = plot_path or folder / f"{spec.trial}.png"
    if plot_path:
        from eval.plots import plot_trial

        plot_trial(results, plot_path)
    reports = [r.report() for r in results]
    if args.json:
        print(json.dumps(to_jsonable(reports[0] if len(reports) == 1 else reports)))
    else:
        for report in reports:
            print(_format(report))
    return 0


def _run_all(args, vessels, options) -> int:
    from eval.plots import plot_trial

    folder = create_run_dir(args.out, "maneuver")
    write_json(folder / "config.json", {"command": "maneuver all", "vessels": [v.name for v in vessels],
                                        "options": options, "vessel_params": [v.to_dict() for v in vessels],
                                        "seed": 0, "versions": versions()})
    report = {}
    for trial in TRIALS:
        started = time.perf_counter()
        results = run_trial(TrialSpec(trial, **options), vessels)
        for result in results:
            write_trajectory_csv(folder / f"{result.vessel}_{trial}.csv", result.trajectory)
            report.setdefault(result.vessel, {})[trial] = result.report()
        plot_trial(results, folder / f"{trial}.png")
        if not args.json:
            print(f"[{trial}] {len(results)} vessels in {time.perf_counter() - started:.1f} s")
            for result in results:
                print("   " + _format(result.report()))
    write_json(folder / "report.json", report)
    (folder / "summary.md").write_text(summary_table(report))
    if args.json:
        print(json.dumps(to_jsonable(report)))
    else:
        print(f"run folder: {folder} (report.json, summary.md, <vessel>_<trial>.csv, <trial>.png)")
    return 0


def _format(report: dict) -> str:
    skip = {"trial", "vessel", "current_direction_deg"}
    values = ", ".join(f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v}" for k, v in report.items()
                       if k not in skip)
    return f"{report['vessel']:>9} {report['trial']}: {values}"


SUMMARY_COLUMNS = [("speed", "u", "speed u (m/s)"), ("speed", "t63", "t63 (s)"), ("speed", "t90", "t90 (s)"),
                   ("turning", "r_deg_s", "turn r (deg/s)"), ("turning", "radius", "radius (m)"),
                   ("turning", "advance", "advance (m)"), ("turning", "tactical_diameter", "tactical diam. (m)"),
                   ("zigzag", "first_overshoot_deg", "1st overshoot (deg)"),
                   ("zigzag", "second_overshoot_deg", "2nd overshoot (deg)"),
                   ("drift", "ground_speed", "drift speed (m/s)"), ("drift", "course_deg", "drift course (deg)")]


def summary_table(report: dict) -> str:
    """A Markdown table of the key figures of every vessel (rows) and trial (columns)."""
    header = "| vessel | " + " | ".join(label for _, _, label in SUMMARY_COLUMNS) + " |"
    lines = [header, "|" + "---|" * (len(SUMMARY_COLUMNS) + 1)]
    for vessel, trials in report.items():
        cells = []
        for trial, key, _ in SUMMARY_COLUMNS:
            value = trials.get(trial, {}).get(key)
            cells.append("—" if value is None else f"{value:.3g}" if abs(value) < 100 else f"{value:.0f}")
        lines.append(f"| {vessel} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
