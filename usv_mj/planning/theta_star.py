"""Theta* any-angle global planner and its grid A* baseline (paper §3.3; Nash et al. 2007).

Both searches run on the 8-connected graph of free cells of an :class:`~usv_mj.planning.grid.OccupancyGrid`.
A node sits at its cell centre, except the start and goal nodes, which sit at the exact start and goal
points, so a plan begins and ends where it was asked to. A diagonal move needs both cells beside it free
(no corner cutting), which makes every A* edge pass the supercover line of sight too.

Theta* (Nash, Daniel, Koenig & Felner, "Theta*: Any-Angle Path Planning on Grids", AAAI 2007) differs from
A* in one rule, the one the paper states in §3.3: when expanding ``p`` towards a neighbour ``s``, if
``parent(p)`` sees ``s`` then ``g(s) = g(parent(p)) + c(parent(p), s)`` with ``parent(s) = parent(p)``
(path 2), otherwise the A* update ``g(s) = g(p) + c(p, s)``, ``parent(s) = p`` (path 1). Path 2 is never longer
than path 1 (triangle inequality), so checking line of sight first is the paper's "take the cheaper of the two".
Theta* measures edges and its heuristic with Euclidean length (Nash et al. 2007). A* uses octile length for
both: it is exact for its grid moves (1 or √2 cells), differs only on the first and last move (to the exact
start and goal points), and makes the heuristic consistent and tight, so A* expands far fewer cells than with
a Euclidean heuristic. Reported lengths are always Euclidean.

Plain Python with :mod:`heapq`; on a 200 × 200 grid (1000 m at 5 m) with 30 circles a plan takes tens of
milliseconds (``bench/planner.py``).
"""

from __future__ import annotations

import dataclasses
import heapq
import math
import time
from collections.abc import Sequence

import numpy as np

from usv_mj.planning.grid import OccupancyGrid, line_of_sight_cells

#: Collinearity tolerance (m) of :func:`prune_waypoints`: a waypoint this close to the chord is dropped.
COLLINEAR_TOL_M = 0.01

_NEIGHBOURS = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))


class PlanningError(ValueError):
    """No collision-free path exists on the inflated grid between a valid start and goal."""


@dataclasses.dataclass(frozen=True, eq=False)
class PlanResult:
    """A global plan and what it cost to find."""

    waypoints: np.ndarray
    """``[north, east]`` waypoints in m, shape (M, 2), start first and goal last, after pre-culling."""
    raw_waypoints: np.ndarray
    """The search's own path (parent chain), ``[north, east]`` in m, before pre-culling."""
    path_length: float
    """Length of the polyline through ``waypoints``, m."""
    expanded: int
    """Nodes expanded (closed) by the search."""
    time_s: float
    """Wall time of the search and pre-culling, s."""
    algorithm: str
    """``"theta"`` or ``"astar"``."""


def path_length(waypoints: np.ndarray) -> float:
    """Length in m of the polyline through ``[north, east]`` waypoints (M, 2)."""
    w = np.asarray(waypoints, dtype=float)
    return float(np.linalg.norm(np.diff(w, axis=0), axis=1).sum()) if len(w) > 1 else 0.0


def theta_star(grid: OccupancyGrid, start: Sequence[float], goal: Sequence[float], *, prune: bool = True) -> PlanResult:
    """Plan an any-angle path with Theta* (Nash et al. 2007; paper §3.3, Algorithm 2 ``W ← Theta*(M, S, G)``).

    Args:
        grid: the inflated occupancy grid of the static map.
        start: ``[north, east]`` in m.
        goal: ``[north, east]`` in m.
        prune: apply waypoint pre-culling (:func:`prune_waypoints`, collinear and line of sight; paper §4.2).

    Returns:
        The plan; every segment of ``waypoints`` passes :meth:`OccupancyGrid.line_of_sight`, so it keeps at
        least ``grid.config.safety_margin`` from every obstacle.

    Raises:
        ValueError: start or goal malformed, outside the map or in a blocked cell.
        PlanningError: the goal cannot be reached on the inflated grid.
    """
    return _plan(grid, start, goal, any_angle=True, collinear=prune, use_line_of_sight=prune)


def astar(grid: OccupancyGrid, start: Sequence[float], goal: Sequence[float], *, prune: bool = False) -> PlanResult:
    """Plan an 8-connected grid path with A* (Hart, Nilsson & Raphael 1968), the baseline of paper §3.3.

    Grid moves cost 1 or √2 cells; the heuristic and the first and last moves (to the exact start and goal)
    use octile length (see the module docstring); ``path_length`` is Euclidean. Collinear waypoints along
    straight runs are always merged (this does not change the length); ``prune=True`` also skips waypoints by
    line of sight, which makes it "A* with post-smoothing" rather than the paper's baseline.

    Args:
        grid: the inflated occupancy grid of the static map.
        start: ``[north, east]`` in m.
        goal: ``[north, east]`` in m.
        prune: also apply line-of-sight pre-culling.

    Raises:
        ValueError: start or goal malformed, outside the map or in a blocked cell.
        PlanningError: the goal cannot be reached on the inflated grid.
    """
    return _plan(grid, start, goal, any_angle=False, collinear=True, use_line_of_sight=prune)


def prune_waypoints(
    grid: OccupancyGrid,
    waypoints: np.ndarray,
    *,
    use_line_of_sight: bool = True,
    collinear_tol_m: float = COLLINEAR_TOL_M,
) -> np.ndarray:
    """Waypoint pre-culling (paper §4.2, "remove waypoints that are too far or occluded").

    Our reading, applied in this order; the first and last waypoints are always kept, and a waypoint is only
    ever removed when the grid line of sight between its kept neighbours is clear, so pruning never makes a
    path unsafe and never makes it longer:

    1. Collinear: drop a waypoint that lies within ``collinear_tol_m`` of the chord between the previous kept
       waypoint and the next one.
    2. Line of sight (string pulling): from each kept waypoint, jump to the farthest later waypoint reached
       by scanning forward while the line of sight stays clear.

    Args:
        grid: the grid the path was planned on.
        waypoints: ``[north, east]`` in m, shape (M, 2).
        use_line_of_sight: apply rule 2.
        collinear_tol_m: rule 1 tolerance in m (>= 0).

    Returns:
        The kept waypoints, shape (M', 2), M' <= M.
    """
    if collinear_tol_m < 0.0:
        raise ValueError(f"collinear_tol_m must be >= 0 m, got {collinear_tol_m!r}")
    w = np.asarray(waypoints, dtype=float)
    if len(w) <= 2:
        return w.copy()
    kept = [w[0]]
    for k in range(1, len(w) - 1):
        a, b, c = kept[-1], w[k], w[k + 1]
        if not (_chord_distance(a, b, c) <= collinear_tol_m and grid.line_of_sight(a, c)):
            kept.append(b)
    kept.append(w[-1])
    if not use_line_of_sight:
        return np.array(kept)
    pulled, i = [kept[0]], 0
    while i < len(kept) - 1:
        j = i + 1
        while j + 1 < len(kept) and grid.line_of_sight(kept[i], kept[j + 1]):
            j += 1
        pulled.append(kept[j])
        i = j
    return np.array(pulled)


def _chord_distance(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    """Distance in m from point b to the segment a→c."""
    ac, ab = c - a, b - a
    denom = float(ac @ ac)
    t = 0.0 if denom == 0.0 else min(max(float(ab @ ac) / denom, 0.0), 1.0)
    return float(np.linalg.norm(ab - t * ac))


def _validate_endpoint(grid: OccupancyGrid, name: str, point: Sequence[float]) -> np.ndarray:
    """The point as a float array (2,), or ValueError naming it, its position and the likely fix."""
    p = np.asarray(point, dtype=float)
    if p.shape != (2,) or not np.isfinite(p).all():
        raise ValueError(f"{name} must be a finite [north, east] pair in m, got {point!r}")
    h, w = grid.map_size
    if not bool(grid.in_map(p)):
        raise ValueError(
            f"{name} [{p[0]:.1f}, {p[1]:.1f}] m is outside the map (north in [0, {h:g}] m, east in [0, {w:g}] m)"
        )
    if not grid.is_free(p):
        row, col = grid.cell_of(p)
        where = f"{name} [{p[0]:.1f}, {p[1]:.1f}] m lies in blocked cell (row {row}, col {col}) of the inflated grid"
        dist = float(grid.distance_to_obstacles(p))
        if dist == 0.0:
            raise ValueError(f"{where}: it is inside an obstacle; move the {name}")
        raise ValueError(
            f"{where}: the nearest obstacle is {dist:.1f} m away and obstacles are inflated by safety_margin="
            f"{grid.config.safety_margin:g} m (cells of {grid.resolution:g} m); move the {name} or use a smaller "
            f"safety margin"
        )
    return p


def _plan(
    grid: OccupancyGrid,
    start: Sequence[float],
    goal: Sequence[float],
    *,
    any_angle: bool,
    collinear: bool,
    use_line_of_sight: bool,
) -> PlanResult:
    """Validate, search, reconstruct and pre-cull (collinear, then optionally line of sight); shared by both."""
    t0 = time.perf_counter()
    s, g = _validate_endpoint(grid, "start", start), _validate_endpoint(grid, "goal", goal)
    res = grid.resolution
    chain, expanded = _search(grid, s / res, g / res, any_angle)
    if chain is None:
        raise PlanningError(
            f"goal [{g[0]:.1f}, {g[1]:.1f}] m is unreachable from start [{s[0]:.1f}, {s[1]:.1f}] m on the inflated "
            f"grid ({expanded} cells expanded): obstacles inflated by safety_margin={grid.config.safety_margin:g} m "
            f"close every passage; try a smaller safety margin or a finer resolution"
        )
    raw = np.array(chain) * res
    raw[0], raw[-1] = s, g  # exact end points (undo the float round trip through cell units)
    wps = prune_waypoints(grid, raw, use_line_of_sight=use_line_of_sight) if collinear else raw
    return PlanResult(
        waypoints=wps,
        raw_waypoints=raw,
        path_length=path_length(wps),
        expanded=expanded,
        time_s=time.perf_counter() - t0,
        algorithm="theta" if any_angle else "astar",
    )


def _search(
    grid: OccupancyGrid, start: np.ndarray, goal: np.ndarray, any_angle: bool
) -> tuple[list[tuple[float, float]] | None, int]:
    """Theta* (``any_angle``) or A* over free cells, in cell units.

    Nodes are flat indices into the grid padded with one blocked cell on every side (no bounds checks).
    Beyond Nash et al.'s pseudo-code, a neighbour is skipped without a line-of-sight check when
    ``g(parent(p)) + c(parent(p), s) >= g(s)``: since ``g(p) = g(parent(p)) + c(parent(p), p)``, neither path
    can then improve ``s`` (triangle inequality), so the result is unchanged and most checks are saved. The
    open list is ordered by f rounded to 1e-6 cells, then by smaller h, so near-equal f values (sums of 1 and
    √2) tie and the tie goes towards the goal; without this, A*'s octile ties make it expand whole regions.

    Args:
        grid: the occupancy grid.
        start: start ``[row, col]`` position in cell units (``north/res``, ``east/res``), free.
        goal: goal position in cell units, free.
        any_angle: Theta*'s path-2 update when True, plain A* otherwise.

    Returns:
        The parent chain as positions in cell units, start first (None if unreachable), and the expansions.
    """
    n_rows, n_cols = grid.shape
    width = n_cols + 2
    blocked = np.pad(grid.blocked, 1, constant_values=True).ravel().tolist()
    tables, shape = grid.los_tables, grid.shape
    (s_row, s_col), (g_row, g_col) = grid.cell_of(start * grid.resolution), grid.cell_of(goal * grid.resolution)
    s_node, g_node = (int(s_row) + 1) * width + int(s_col) + 1, (int(g_row) + 1) * width + int(g_col) + 1
    s_pos, g_pos = (float(start[0]), float(start[1])), (float(goal[0]), float(goal[1]))
    if s_node == g_node:
        return [s_pos, g_pos], 0
    pos_r = (np.repeat(np.arange(n_rows + 2), width) - 0.5).tolist()  # cell centres, unpadded cell units
    pos_c = (np.tile(np.arange(width), n_rows + 2) - 0.5).tolist()
    pos_r[s_node], pos_c[s_node] = s_pos
    pos_r[g_node], pos_c[g_node] = g_pos
    # Edge length between positions: Euclidean for Theta*, octile for A* (both exact, 1 or √2, between centres).
    dist = math.hypot if any_angle else _octile
    gr, gc = g_pos
    size = len(blocked)
    cost, parent = [math.inf] * size, [-1] * size
    closed = bytearray(blocked)  # blocked cells are never opened
    # (offset, side cell offsets of a diagonal move or 0, length in cells): 8-connected, no corner cutting.
    moves = [(dr * width + dc, dr * width if dr and dc else 0, dc, math.hypot(dr, dc)) for dr, dc in _NEIGHBOURS]
    hypot, los, push, pop = math.hypot, line_of_sight_cells, heapq.heappush, heapq.heappop
    cost[s_node], parent[s_node] = 0.0, s_node
    heap = [(0.0, 0.0, s_node)]  # (f rounded to 1e-6 cells so near-ties tie, h, node): ties go to the goal
    expanded = 0
    while heap:
        p = pop(heap)[2]
        if closed[p]:
            continue
        if p == g_node:
            return _chain(parent, p, pos_r, pos_c), expanded
        closed[p] = 1
        expanded += 1
        pp = parent[p]
        pr, pc, gp = pos_r[p], pos_c[p], cost[p]
        ppr, ppc, gpp = pos_r[pp], pos_c[pp], cost[pp]
        theta_update = any_angle and pp != p
        from_start = p == s_node
        for move, side_r, side_c, length in moves:
            s = p + move
            if closed[s] or (side_r and (blocked[p + side_r] or blocked[p + side_c])):
                continue
            sr, sc = pos_r[s], pos_c[s]
            if theta_update:
                via_pp = gpp + hypot(sr - ppr, sc - ppc)
                if via_pp >= cost[s]:
                    continue  # neither path can improve s: skip the line-of-sight check
                if los(tables, shape, ppr, ppc, sr, sc):
                    cost[s], parent[s] = via_pp, pp  # path 2 (Nash et al. 2007)
                    h = hypot(sr - gr, sc - gc)
                    push(heap, (round(via_pp + h, 6), h, s))
                    continue
            exact_end = from_start or s == g_node
            new = gp + (dist(sr - pr, sc - pc) if exact_end else length)  # path 1, the A* update
            if new >= cost[s]:
                continue
            if exact_end and not los(tables, shape, pr, pc, sr, sc):
                continue  # an exact end point on a cell edge may touch a blocked cell beside the move
            cost[s], parent[s] = new, p
            h = dist(sr - gr, sc - gc)
            push(heap, (round(new + h, 6), h, s))
    return None, expanded


_DIAGONAL_SAVING = math.sqrt(2.0) - 2.0


def _octile(dr: float, dc: float) -> float:
    """Octile length of a displacement (cell units): the shortest 8-connected grid distance, A*'s metric."""
    dr, dc = abs(dr), abs(dc)
    return dr + dc + _DIAGONAL_SAVING * (dr if dr < dc else dc)


def _chain(parent: list[int], node: int, pos_r: list[float], pos_c: list[float]) -> list[tuple[float, float]]:
    """Positions (cell units) along the parent pointers from the start to ``node``."""
    out = [(pos_r[node], pos_c[node])]
    while parent[node] != node:
        node = parent[node]
        out.append((pos_r[node], pos_c[node]))
    return out[::-1]
