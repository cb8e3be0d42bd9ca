"""``usv-mj colregs``: CPA, relative bearing and encounter type of targets seen from an own ship.

Example::

    usv-mj colregs --own 0 0 5 0 --target 1000 0 5 180 --json

Positions are ``N E`` in m, speeds in m/s, courses in degrees clockwise from north; each vessel's heading is
taken equal to its course. The encounter is the instantaneous classification of
:func:`usv_mj.colregs.classify_encounter` with :class:`~usv_mj.colregs.ColregsConfig` (defaults, or the
risk thresholds given as options).

JSON output: a list with one object per target, in the order given, with ``tcpa`` (s; negative when the target
is opening, ``null`` when there is no relative motion and so no CPA), ``dcpa`` (m), ``range`` (m),
``relative_bearing_deg`` (deg clockwise from own bow, in [-180, 180)) and ``encounter`` (``head_on``,
``crossing_give_way``, ``crossing_stand_on``, ``overtaking``, ``overtaken`` or ``none``).

Inputs are checked before anything is computed (exit status 2, one line): positions within
``±MAX_MAP_SIZE`` (100 km, the largest map of :mod:`usv_mj.scenarios`; beyond it a flat NED plane is no model
of the sea), speeds in ``[0, MAX_SPEED]`` m/s, courses in ``[-360, 360]`` deg, and no target at the own ship's
position (range 0: bearing and encounter are undefined). Every number printed is then finite, so the output is
strict JSON.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from usv_mj.cli import args as types
from usv_mj.colregs import ENCOUNTER_NAMES, ColregsConfig, classify_encounter, cpa, relative_bearing, target_range
from usv_mj.frames import ned_velocity_from_speed_course
from usv_mj.scenarios.spec import MAX_MAP_SIZE

#: Fastest speed over ground accepted (m/s, about 190 kn): above any surface vessel.
MAX_SPEED = 100.0

#: ``(field, low, high, unit)`` of the four numbers of ``--own`` and ``--target``.
_FIELDS = (("north", -MAX_MAP_SIZE, MAX_MAP_SIZE, "m"), ("east", -MAX_MAP_SIZE, MAX_MAP_SIZE, "m"),
           ("speed", 0.0, MAX_SPEED, "m/s"), ("course", -360.0, 360.0, "deg"))


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``colregs`` sub-command."""
    parser = subparsers.add_parser(
        "colregs",
        help="TCPA/DCPA, relative bearing and COLREGs encounter type of targets",
        description="For each target: TCPA (s), DCPA (m), range (m), relative bearing (deg, clockwise from the "
        "own bow) and encounter type, from the own ship's point of view. Headings equal courses.",
    )
    parser.add_argument("--own", nargs=4, type=types.finite, required=True, metavar=("N", "E", "SPEED", "COURSE"),
                        help="own ship: north (m), east (m), speed (m/s), course (deg clockwise from north)")
    parser.add_argument("--target", nargs=4, type=types.finite, action="append", required=True,
                        metavar=("N", "E", "SPEED", "COURSE"), help="a target vessel, same units; repeatable")
    defaults = ColregsConfig()
    parser.add_argument("--dcpa-threshold", type=types.finite, default=defaults.dcpa_threshold_m, metavar="M",
                        help="risk of collision needs DCPA below this (m, default %(default)s)")
    parser.add_argument("--tcpa-threshold", type=types.finite, default=defaults.tcpa_threshold_s, metavar="S",
                        help="risk of collision needs 0 <= TCPA below this (s, default %(default)s)")
    parser.add_argument("--detection-range", type=types.finite, default=defaults.detection_range_m, metavar="M",
                        help="targets farther than this are not classified (m, default %(default)s)")
    parser.add_argument("--head-on-half-width", type=types.finite, default=defaults.head_on_half_width_deg,
                        metavar="DEG", help="Rule 14 'nearly ahead' half-width (deg, default %(default)s)")
    parser.add_argument("--json", action="store_true", help="print a JSON list instead of a table")
    parser.set_defaults(func=run)


def check_vessel(values: list[float], name: str) -> np.ndarray:
    """Validate ``[north, east, speed, course]`` of one vessel; raise ``ValueError`` naming the bad field."""
    for (field, low, high, unit), value in zip(_FIELDS, values):
        if not (math.isfinite(value) and low <= value <= high):
            raise ValueError(f"{name} {field} must be a finite number in [{low:g}, {high:g}] {unit}, got {value!r}")
    return np.asarray(values, float)


def colregs_report(own: list[float], targets: list[list[float]], config: ColregsConfig | None = None) -> list[dict]:
    """One entry per target: ``tcpa`` (s or None), ``dcpa``, ``range`` (m), ``relative_bearing_deg``, ``encounter``."""
    own_arr = check_vessel(own, "--own")
    tgt = np.stack([check_vessel(t, f"--target[{i}]") for i, t in enumerate(targets)])
    p_own, p_tgt = own_arr[None, :2], tgt[:, :2]
    psi_own, psi_tgt = np.deg2rad(own_arr[None, 3]), np.deg2rad(tgt[:, 3])
    v_own = ned_velocity_from_speed_course(own_arr[None, 2], psi_own)
    v_tgt = ned_velocity_from_speed_course(tgt[:, 2], psi_tgt)
    tcpa, dcpa = cpa(p_own, v_own, p_tgt, v_tgt)
    rng = target_range(p_own, p_tgt)
    if (rng == 0.0).any():
        i = int(np.flatnonzero(rng == 0.0)[0])
        raise ValueError(f"--target[{i}] is at the own ship's position (range 0 m): its bearing and encounter are "
                         "undefined")
    bearing = np.rad2deg(relative_bearing(p_own, psi_own, p_tgt))
    code = classify_encounter(p_own, psi_own, v_own, p_tgt, psi_tgt, v_tgt, config)
    return [
        {
            "tcpa": float(tcpa[i]) if math.isfinite(tcpa[i]) else None,
            "dcpa": float(dcpa[i]),
            "range": float(rng[i]),
            "relative_bearing_deg": float(bearing[i]),
            "encounter": ENCOUNTER_NAMES[code[i]],
        }
        for i in range(len(targets))
    ]


def format_table(report: list[dict]) -> str:
    """A readable table of :func:`colregs_report`."""
    lines = [f"{'target':>6} {'tcpa [s]':>10} {'dcpa [m]':>10} {'range [m]':>10} {'bearing [deg]':>13}  encounter"]
    for i, row in enumerate(report):
        tcpa = "none" if row["tcpa"] is None else f"{row['tcpa']:.1f}"
        lines.append(f"{i:>6} {tcpa:>10} {row['dcpa']:>10.1f} {row['range']:>10.1f} "
                     f"{row['relative_bearing_deg']:>13.1f}  {row['encounter']}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Print the report of ``args.own`` against every ``args.target``."""
    config = ColregsConfig(dcpa_threshold_m=args.dcpa_threshold, tcpa_threshold_s=args.tcpa_threshold,
                           detection_range_m=args.detection_range, head_on_half_width_deg=args.head_on_half_width)
    report = colregs_report(args.own, args.target, config)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(format_table(report))
        print(f"risk of collision: dcpa < {config.dcpa_threshold_m:g} m, 0 <= tcpa < {config.tcpa_threshold_s:g} s, "
              f"range < {config.detection_range_m:g} m; head-on half-width {config.head_on_half_width_deg:g} deg")
    return 0
