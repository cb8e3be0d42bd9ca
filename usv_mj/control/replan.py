"""Local re-planning around the chart when an avoidance manoeuvre has pushed the ego off its Theta* route.

The task's waypoints come from Theta* on the inflated grid (paper §3.3), so the legs are clear of the chart; after
a large avoidance manoeuvre the straight line from the ego back to its current waypoint may not be (the classic
local minimum of reactive avoidance behind an obstacle). Every step the segment from each ego to its current
target waypoint is sampled on the :class:`~usv_mj.control.guidance.ClearanceMap` (vectorised over B); where it
is blocked, Theta* plans a detour from the ego to that waypoint on the scenario's own planning grid and the LOS
guidance follows the detour's legs until it reaches the waypoint. Planning is the only per-sim Python on the
step path and only runs for the sims whose way is blocked (rarely, and at most once per ``cooldown_s``).
"""

from __future__ import annotations

import numpy as np

from usv_mj.planning import PlanningError, theta_star

#: Detour waypoints kept per sim (a Theta* detour on a 200 x 200 grid has a handful).
MAX_DETOUR = 24
#: Samples of the straight way to the current waypoint (4 m apart on a 1 km leg).
SEGMENT_SAMPLES = 256


class Detours:
    """Per-sim detour legs (B, MAX_DETOUR, 2) leading to the task waypoint index ``target`` (B,), -1 if none.

    Args:
        num_envs: B.
        cooldown_s: Least time (s) between two plans of one sim.
    """

    def __init__(self, num_envs: int, cooldown_s: float = 5.0):
        self.points = np.zeros((num_envs, MAX_DETOUR, 2))
        self.origin = np.zeros((num_envs, 2))
        self.count = np.zeros(num_envs, np.int64)
        self.index = np.zeros(num_envs, np.int64)
        self.target = np.full(num_envs, -1, np.int64)
        self.wait = np.zeros(num_envs)
        self.cooldown_s = float(cooldown_s)
        self.plans = 0
        self._grids: dict[int, object] = {}

    def reset(self, rows: np.ndarray) -> None:
        """Drop the detours and cached grids of sims ``rows`` (new episodes)."""
        self.count[rows] = 0
        self.index[rows] = 0
        self.target[rows] = -1
        self.wait[rows] = 0.0
        for i in np.asarray(rows).reshape(-1):
            self._grids.pop(int(i), None)

    def active(self, waypoint: np.ndarray) -> np.ndarray:
        """Which sims follow a detour to their current task waypoint, (B,)."""
        return (self.target == waypoint) & (self.index < self.count)

    def leg(self, position: np.ndarray, waypoint: np.ndarray, leg_start: np.ndarray, leg_end: np.ndarray,
            radius: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The LOS leg (start, end) of every sim: the detour's current leg where one is active, else the task leg.

        Detour points are passed within ``radius`` (m, (B,)); the last one is the task waypoint itself.
        """
        rows = np.arange(len(position))
        active = self.active(waypoint)
        end = self.points[rows, np.minimum(self.index, MAX_DETOUR - 1)]
        reached = active & (np.linalg.norm(end - position, axis=-1) < radius) & (self.index < self.count - 1)
        self.index = self.index + reached
        active = self.active(waypoint)
        end = self.points[rows, np.minimum(self.index, MAX_DETOUR - 1)]
        start = np.where((self.index > 0)[:, None], self.points[rows, np.maximum(self.index - 1, 0)], self.origin)
        return (np.where(active[:, None], start, leg_start), np.where(active[:, None], end, leg_end), active)

    def update(self, env, position: np.ndarray, target: np.ndarray, goal: np.ndarray, waypoint: np.ndarray,
               clearance, blocked_below: np.ndarray, dt: float, force: np.ndarray | None = None) -> bool:
        """Plan detours to the task waypoints ``goal`` (B, 2) (index ``waypoint`` (B,)) for the sims whose straight
        way from ``position`` to the end of their current leg ``target`` (B, 2) is blocked; True if any was planned.

        ``blocked_below`` (m, (B,)): the way is blocked where the chart clearance drops below it; ``force`` (B,)
        marks sims whose LOS candidate was found blocked by the chart on the last step.
        """
        self.wait = np.maximum(self.wait - dt, 0.0)
        s = np.linspace(0.0, 1.0, SEGMENT_SAMPLES)  # the same for every sim: decisions do not depend on the batch
        points = position[:, None] + s[None, :, None] * (target - position)[:, None]
        blocked = (clearance(points) < blocked_below[:, None]).any(axis=1)
        if force is not None:
            blocked |= force
        need = blocked & (self.wait <= 0.0)
        planned = False
        for i in np.flatnonzero(need):
            self.wait[i] = self.cooldown_s
            path = self._plan(env, int(i), position[i], goal[i])
            if path is None:
                continue
            path = path[1:]  # the ego's own position is not a point to reach
            if len(path) > MAX_DETOUR:
                path = np.vstack([path[:MAX_DETOUR - 1], path[-1:]])
            self.points[i, :len(path)] = path
            self.count[i], self.index[i], self.target[i] = len(path), 0, waypoint[i]
            self.origin[i] = position[i]
            self.plans += 1
            planned = True
        return planned

    def _plan(self, env, i: int, start: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
        """Theta* from ``start`` to ``goal`` on sim ``i``'s planning grid, via the nearest free cells when either
        lies in the inflation; None when there is no path."""
        grid = self._grids.get(i)
        if grid is None:
            grid = self._grids[i] = env.scenarios[i].occupancy_grid()
        head, tail = _nearest_free(grid, start), _nearest_free(grid, goal)
        if head is None or tail is None:
            return None
        try:
            path = theta_star(grid, head[-1], tail[-1]).waypoints
        except (PlanningError, ValueError):
            return None
        return np.vstack([head[:-1], path, tail[:-1][::-1]])


def _nearest_free(grid, point: np.ndarray, max_cells: int = 12) -> np.ndarray | None:
    """``[point]`` if it is free on ``grid``, else ``[point, nearest free cell centre]`` (within ``max_cells``)."""
    h, w = grid.map_size
    p = np.clip(np.asarray(point, float), 1e-3, [h - 1e-3, w - 1e-3])
    if grid.is_free(p) and np.allclose(p, point):
        return p[None]
    row, col = grid.cell_of(p)
    r0, r1 = max(row - max_cells, 0), min(row + max_cells + 1, grid.shape[0])
    c0, c1 = max(col - max_cells, 0), min(col + max_cells + 1, grid.shape[1])
    free = np.argwhere(~grid.blocked[r0:r1, c0:c1]) + [r0, c0]
    if len(free) == 0:
        return None
    centres = grid.cell_centre(free)
    order = np.argsort(np.linalg.norm(centres - p, axis=-1))
    for k in order[:16]:
        if grid.is_free(centres[k]):
            return np.stack([np.asarray(point, float), centres[k]])
    return None
