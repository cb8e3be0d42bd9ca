"""``usv-mj plan``: a global path on a static map with Theta* or grid A* (paper §3.3).

Example::

    usv-mj plan --start 50 50 --goal 950 950 --circle 500 500 100 --json --plot plan.png

Coordinates are nautical, ``[north, east]`` in metres from the map's south-west corner.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from usv_mj.cli import args as types
from usv_mj.planning import OccupancyGrid, OccupancyGridConfig, PlanResult, astar, theta_star
from usv_mj.planning.grid import MAX_GRID_CELLS

_ALGORITHMS = {"theta": theta_star, "astar": astar}
_TITLES = {"theta": "Theta*", "astar": "A*"}


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``plan`` sub-command to the ``usv-mj`` parser."""
    parser = subparsers.add_parser(
        "plan",
        help="plan a global path around static obstacles (Theta* or A*)",
        description="Plan a collision-free global path on an inflated occupancy grid (paper §3.3). "
        "Coordinates are [north, east] in metres from the map's south-west corner.",
    )
    parser.add_argument("--start", nargs=2, type=types.finite, required=True, metavar=("N", "E"), help="start [m]")
    parser.add_argument("--goal", nargs=2, type=types.finite, required=True, metavar=("N", "E"), help="goal [m]")
    parser.add_argument(
        "--circle", nargs=3, type=types.finite, action="append", default=[], metavar=("N", "E", "R"),
        help="circular obstacle: centre north, east and radius [m]; repeat for more",
    )
    parser.add_argument(
        "--polygon", nargs="+", type=types.finite, action="append", default=[], metavar="N E",
        help="polygon obstacle as N1 E1 N2 E2 N3 E3 ... [m] (at least 3 vertices); repeat for more",
    )
    parser.add_argument(
        "--map-size", nargs=2, type=types.finite, default=(1000.0, 1000.0), metavar=("H", "W"),
        help=f"map extent north and east [m] (default: 1000 1000); at most {MAX_GRID_CELLS:,} grid cells",
    )
    defaults = OccupancyGridConfig()
    parser.add_argument(
        "--resolution", type=types.finite, default=defaults.resolution,
        help=f"grid cell size [m] (default: {defaults.resolution:g})",
    )
    parser.add_argument(
        "--margin", type=types.finite, default=defaults.safety_margin,
        help=f"safety margin by which obstacles are inflated [m] (default: {defaults.safety_margin:g})",
    )
    parser.add_argument("--algorithm", choices=sorted(_ALGORITHMS), default="theta", help="default: theta")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    parser.add_argument("--plot", metavar="FILE", type=types.output_file(*types.IMAGE_SUFFIXES),
                        help="write a top-down picture (.png, .pdf or .svg; north up, east right)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Build the grid, plan, print the result and optionally plot it; returns the exit code."""
    polygons = []
    for i, flat in enumerate(args.polygon):
        if len(flat) < 6 or len(flat) % 2:
            raise ValueError(f"--polygon {i} needs an even count of at least 6 numbers (N E pairs), got {len(flat)}")
        polygons.append(np.reshape(flat, (-1, 2)))
    config = OccupancyGridConfig(resolution=args.resolution, safety_margin=args.margin)
    grid = OccupancyGrid.from_obstacles(args.circle, polygons, tuple(args.map_size), config)
    result = _ALGORITHMS[args.algorithm](grid, args.start, args.goal)
    if args.json:
        print(json.dumps(to_json(result, grid)))
    else:
        print(_table(result))
    if args.plot:
        plot(grid, result, args.plot)
        if not args.json:
            print(f"plot written to {args.plot}")
    return 0


def to_json(result: PlanResult, grid: OccupancyGrid) -> dict:
    """The plan as a JSON-ready dict: ``waypoints`` ([north, east] m), ``path_length`` (m), ``expanded``, …"""
    return {
        "algorithm": result.algorithm,
        "waypoints": np.round(result.waypoints, 3).tolist(),
        "path_length": round(result.path_length, 3),
        "expanded": result.expanded,
        "time_ms": round(1e3 * result.time_s, 3),
        "map_size": list(grid.map_size),
        "resolution": grid.resolution,
        "safety_margin": grid.config.safety_margin,
    }


def _table(result: PlanResult) -> str:
    lines = [
        f"{_TITLES[result.algorithm]}: {len(result.waypoints)} waypoints, {result.path_length:.1f} m, "
        f"{result.expanded} cells expanded, {1e3 * result.time_s:.1f} ms",
        f"{'#':>3}  {'north [m]':>10}  {'east [m]':>10}",
    ]
    lines += [f"{i:>3}  {n:>10.1f}  {e:>10.1f}" for i, (n, e) in enumerate(result.waypoints)]
    return "\n".join(lines)


def plot(grid: OccupancyGrid, result: PlanResult, path: str) -> None:
    """Write a top-down PNG: inflated grid (grey), obstacles (dark), the path; north up, east right."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, Polygon

    h, w = grid.map_size
    fig = Figure(figsize=(6.0, 6.0 * h / w + 0.4), dpi=120, layout="constrained")
    ax = fig.add_subplot()
    ax.imshow(grid.blocked, origin="lower", extent=(0.0, w, 0.0, h), cmap="Greys", vmin=0, vmax=2.5,
              interpolation="nearest")
    for north, east, radius in grid.circles:
        ax.add_patch(Circle((east, north), radius, color="0.25"))
    for vertices in grid.polygons:
        ax.add_patch(Polygon(vertices[:, ::-1], closed=True, color="0.25"))
    wp = result.waypoints
    ax.plot(wp[:, 1], wp[:, 0], "-o", color="tab:red", ms=3, lw=1.5,
            label=f"{_TITLES[result.algorithm]} {result.path_length:.0f} m")
    ax.plot(*wp[0, ::-1], "s", color="tab:green", label="start")
    ax.plot(*wp[-1, ::-1], "*", color="tab:blue", ms=10, label="goal")
    ax.set(xlim=(0.0, w), ylim=(0.0, h), xlabel="east [m]", ylabel="north [m]", aspect="equal",
           title=f"inflated grid: {grid.resolution:g} m cells, margin {grid.config.safety_margin:g} m")
    ax.legend(loc="lower right", fontsize="small")
    fig.savefig(path)

