"""Traffic routes on the chart (paper §3.3's grid and Theta*, per hull size).

Every traffic vessel gets a route on the chart (:func:`plan_route`), planned on the occupancy grid inflated for
its own hull (:func:`route_grid`, margin :func:`~usv_mj.traffic.guard.route_margin`) with the
ego's Theta* (paper §3.3): its designed track S → Q first, then on along the track to the map edge where that is
clear; otherwise Theta* from Q to the free edge cell of Q's free region nearest to where the track would have
left the map. A route that reaches the edge goes on one map size beyond it (the vessel leaves the chart). Where
Q's region touches no edge (a closed basin) the route ends at the farthest clear point of the track (a berth),
where the vessel stops. Spawn, every leg and the goal are thus in navigable water for the vessel's size.
"""

from __future__ import annotations

import math
import weakref

import numpy as np
from scipy import ndimage

from usv_mj.planning import OccupancyGrid, OccupancyGridConfig, PlanningError, prune_waypoints, theta_star

_ROUTE_GRIDS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # grid -> its derived grids and labels
#: Block sizes (cells) of the route search, coarsest first (:func:`_search`).
COARSE_FACTORS = (4, 2, 1)


def route_grid(grid: OccupancyGrid, margin: float) -> OccupancyGrid:
    """``grid`` inflated to ``margin`` m (cached per grid): a superset of the exact inflation, so its line of sight
    keeps ``margin`` from every obstacle; ``grid`` itself when its own margin is at least ``margin``.

    A cell whose square comes within ``margin`` of an obstacle point o has, on the way to o, a point within the
    grid's own margin m of o, whose cell is blocked; so its centre is within (margin - m) + sqrt(2) res of a blocked
    cell's centre (half a cell diagonal at each end). Blocking every such cell (one Euclidean distance transform)
    is conservative, and costs a millisecond instead of a new rasterisation.
    """
    extra = margin - grid.config.safety_margin
    if extra <= 0.0 or not grid.blocked.any():
        return grid
    cache = _ROUTE_GRIDS.setdefault(grid, {})
    if margin not in cache:
        res = grid.resolution
        reach = ndimage.distance_transform_edt(~grid.blocked) * res
        blocked = grid.blocked | (reach <= extra + math.sqrt(2.0) * res)
        blocked.setflags(write=False)
        cache[margin] = OccupancyGrid(blocked, grid.map_size, OccupancyGridConfig(res, margin), grid.circles,
                                      grid.polygons)
    return cache[margin]


def _regions(grid: OccupancyGrid) -> np.ndarray:
    """4-connected free regions of ``grid`` (Theta*'s moves never leave one), cached per grid."""
    cache = _ROUTE_GRIDS.setdefault(grid, {})
    if None not in cache:
        cache[None] = ndimage.label(~grid.blocked)[0]
    return cache[None]


def _coarse(grid: OccupancyGrid, factor: int) -> OccupancyGrid | None:
    """``grid`` with cells of ``factor`` × ``factor`` cells, each blocked where any of its cells is (cached per grid);
    None when the grid does not divide. A segment clear on it touches only free cells of ``grid``."""
    cache = _ROUTE_GRIDS.setdefault(grid, {})
    key = ("coarse", factor)
    if key not in cache:
        rows, cols = grid.shape
        cache[key] = None
        if factor == 1:
            cache[key] = grid
        elif rows % factor == 0 and cols % factor == 0:
            blocked = grid.blocked.reshape(rows // factor, factor, cols // factor, factor).any(axis=(1, 3))
            blocked.setflags(write=False)
            config = OccupancyGridConfig(grid.resolution * factor, grid.config.safety_margin)
            cache[key] = OccupancyGrid(blocked, grid.map_size, config, grid.circles, grid.polygons)
    return cache[key]


def _search(grid: OccupancyGrid, start: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
    """Theta* waypoints from ``start`` to ``goal`` on ``grid``, searched on the coarsest of 4 × 4, 2 × 2 and 1 × 1
    blocks (:func:`_coarse`) where both ends are free and connected (every clear coarse segment is clear on
    ``grid``, and a coarse search expands up to 16 times fewer cells); None when none connects them."""
    for factor in COARSE_FACTORS:
        coarse = _coarse(grid, factor)
        if coarse is None or not (coarse.is_free(start) and coarse.is_free(goal)):
            continue
        labels = _regions(coarse)
        if labels[tuple(coarse.cell_of(start))] != labels[tuple(coarse.cell_of(goal))]:
            continue
        try:
            return theta_star(coarse, start, goal).waypoints
        except (PlanningError, ValueError):
            continue
    return None


def _edge_exit(point: np.ndarray, unit: np.ndarray, size: tuple[float, float]) -> np.ndarray:
    """Where the ray from ``point`` (in the map) along ``unit`` leaves the map rectangle, [north, east] m."""
    t = min(((size[i] if unit[i] > 0 else 0.0) - point[i]) / unit[i] for i in (0, 1) if abs(unit[i]) > 1e-12)
    return np.clip(point + max(t, 0.0) * unit, 0.0, size)


def _edge_goal(grid: OccupancyGrid, point: np.ndarray, target: np.ndarray):
    """The free edge cell of ``point``'s region nearest to ``target``: its centre and outward normal, or None."""
    labels = _regions(grid)
    label = labels[tuple(grid.cell_of(point))]
    rows, cols = labels.shape
    edges = ((labels[0], (0, None), (-1.0, 0.0)), (labels[-1], (rows - 1, None), (1.0, 0.0)),
             (labels[:, 0], (None, 0), (0.0, -1.0)), (labels[:, -1], (None, cols - 1), (0.0, 1.0)))
    best = None
    for line, (row, col), normal in edges:
        index = np.flatnonzero(line == label) if label else np.zeros(0, int)
        if not index.size:
            continue
        cells = np.stack([np.full(index.size, row) if row is not None else index,
                          np.full(index.size, col) if col is not None else index], -1)
        centres = grid.cell_centre(cells)
        k = int(np.argmin(np.linalg.norm(centres - target, axis=1)))
        distance = float(np.linalg.norm(centres[k] - target))
        if best is None or distance < best[0]:
            best = (distance, centres[k], np.array(normal))
    return None if best is None else best[1:]


def _farthest_clear(grid: OccupancyGrid, point: np.ndarray, unit: np.ndarray, length: float) -> np.ndarray:
    """The farthest point (to 1/1000 of ``length``) of the segment from ``point`` along ``unit`` that it sees."""
    lo, hi = 0.0, length
    for _ in range(10):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if grid.line_of_sight(point, point + mid * unit) else (lo, mid)
    return point + lo * unit


def plan_route(grid: OccupancyGrid, start, heading: float, cpa_point) -> np.ndarray:
    """A traffic vessel's route (module docstring, "Routes"), [north, east] waypoints (n, 2) m from ``start``.

    Args:
        grid: The vessel's route grid (:func:`route_grid`).
        start: Its spawn point (m), free on ``grid``.
        heading: Its initial course (rad, clockwise from north).
        cpa_point: Its position at the designed CPA (m), on the track from ``start``.
    """
    start, cpa_point = np.asarray(start, float), np.asarray(cpa_point, float)
    unit = np.array([math.cos(heading), math.sin(heading)])
    beyond = max(grid.map_size)
    exit_point = _edge_exit(start, unit, grid.map_size)
    if grid.line_of_sight(start, exit_point):
        return np.array([start, exit_point + beyond * unit])
    on_track = bool(grid.in_map(cpa_point)) and grid.line_of_sight(start, cpa_point)
    via = cpa_point if on_track else start
    head = [start, cpa_point] if on_track else [start]
    goal = _edge_goal(grid, via, exit_point)
    if goal is not None:
        path = _search(grid, via, goal[0])
        if path is not None:
            route = np.concatenate([np.array(head[:-1]).reshape(-1, 2), path, (goal[0] + beyond * goal[1])[None]])
            return prune_waypoints(grid, route, use_line_of_sight=False)
    berth = _farthest_clear(grid, via, unit, float(np.linalg.norm(exit_point - via)))
    points = [*head, berth] if np.linalg.norm(berth - head[-1]) > 1e-6 else head
    return np.array(points if len(points) >= 2 else [start, start])
