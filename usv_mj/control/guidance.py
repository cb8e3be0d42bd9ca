"""Path following and chart clearance for the baseline controller, batched over B sims.

* :func:`los_course`: lookahead-based line-of-sight guidance along the current waypoint leg (Fossen, *Handbook of
  Marine Craft Hydrodynamics and Motion Control*, 2nd ed. 2021, §12.4.2). With the leg from p_k-1 to p_k of
  path-tangential angle π_p and the along- and cross-track errors (s, e) of the vessel,

      χ_d = π_p - atan(e / Δ),

  i.e. the course towards the point Δ ahead of the vessel's projection onto the leg (e > 0 to starboard of the
  leg). We aim at that point itself and clip it to the leg's end: near (or past) the waypoint χ_d turns into pure
  pursuit of the waypoint, so the vessel never runs on along the extended leg when it misses the switching
  circle. Waypoint switching (the circle of acceptance) is the task's.
* :class:`ClearanceMap`: each sim's signed distance (m) from the static chart (circles, polygons, coast bands and
  a wall just outside the map), rasterised once per episode on the scenario's planning grid
  (:func:`usv_mj.scenarios.raster.build_grid` without inflation) and read with bilinear interpolation, so that
  candidate tracks of every sim are checked in one gather.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from usv_mj.control.kernels import clearance_kernel
from usv_mj.planning import OccupancyGridConfig
from usv_mj.scenarios.raster import build_grid


def los_course(position: np.ndarray, leg_start: np.ndarray, leg_end: np.ndarray,
               lookahead: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lookahead-based LOS course (rad, clockwise from north) and cross-track error (m, > 0 to starboard).

    Args:
        position: Vessel ``[north, east]`` (m), (B, 2).
        leg_start, leg_end: The current leg p_k-1 -> p_k (m), (B, 2).
        lookahead: Δ (m), (B,) or scalar, > 0.
    """
    leg = leg_end - leg_start
    length = np.linalg.norm(leg, axis=-1)
    tangent = leg / np.maximum(length, 1e-9)[:, None]
    offset = position - leg_start
    along = np.einsum("bi,bi->b", offset, tangent)
    cross = tangent[:, 0] * offset[:, 1] - tangent[:, 1] * offset[:, 0]
    aim = leg_start + np.minimum(along + lookahead, length)[:, None] * tangent
    aim = np.where((length > 1e-9)[:, None], aim, leg_end)
    d = aim - position
    return np.arctan2(d[:, 1], d[:, 0]), cross


class ClearanceMap:
    """Signed clearance (m, negative inside an obstacle) of the static chart of each of B sims.

    Args:
        num_envs: B.

    Attributes:
        field: (B, R, C) float32 clearance at cell centres; origin (B, 2) the ``[north, east]`` of cell (0, 0)'s
            centre, resolution (B,) the cell edge (m). Rows grow north, columns east.
    """

    def __init__(self, num_envs: int):
        self.field = np.full((num_envs, 1, 1), 1e6, np.float32)
        self.origin = np.zeros((num_envs, 2))
        self.resolution = np.ones(num_envs)

    def set(self, i: int, scenario, wall_margin: float) -> None:
        """Rasterise sim ``i``'s chart from a :class:`~usv_mj.scenarios.ScenarioSpec` (once per episode)."""
        m = scenario.static_map
        res = float(scenario.planner.resolution)
        grid = build_grid(m.circles, m.polygons, m.coastlines, m.size, OccupancyGridConfig(resolution=res,
                                                                                          safety_margin=0.0))
        pad = int(np.ceil(wall_margin / res)) + 2
        blocked = np.pad(grid.blocked, pad, constant_values=False)
        rows, cols = blocked.shape
        north = (np.arange(rows) - pad + 0.5) * res
        east = (np.arange(cols) - pad + 0.5) * res
        h, w = m.size
        outside = ((north < -wall_margin) | (north > h + wall_margin))[:, None] | (
            (east < -wall_margin) | (east > w + wall_margin))[None, :]
        blocked |= outside
        # Cell-centre distances to the nearest blocked (free cells) or free (blocked cells) centre, less half a
        # cell: a free centre is at least res / 2 from the obstacle that blocks its neighbour.
        free = ndimage.distance_transform_edt(~blocked) if blocked.any() else np.full(blocked.shape, 1e6)
        inside = ndimage.distance_transform_edt(blocked) if blocked.any() else np.zeros(blocked.shape)
        signed = np.where(blocked, -(inside * res - 0.5 * res), free * res - 0.5 * res).astype(np.float32)
        if signed.shape[0] > self.field.shape[1] or signed.shape[1] > self.field.shape[2]:
            shape = (max(signed.shape[0], self.field.shape[1]), max(signed.shape[1], self.field.shape[2]))
            grown = np.full((len(self.field), *shape), -1e6, np.float32)
            grown[:, :self.field.shape[1], :self.field.shape[2]] = self.field
            self.field = grown
        self.field[i] = -1e6  # beyond this sim's own raster: blocked (the wall encloses the map anyway)
        self.field[i, :rows, :cols] = signed
        self.origin[i] = [(-pad + 0.5) * res, (-pad + 0.5) * res]
        self.resolution[i] = res

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """Clearance (m) at ``[north, east]`` points (B, ..., 2), bilinear between cell centres, shape (B, ...)."""
        b = len(points)
        flat = np.ascontiguousarray(points, dtype=float).reshape(b, -1, 2)
        out = np.empty(flat.shape[:2])
        clearance_kernel(self.field, self.origin, self.resolution, flat, out)
        return out.reshape(points.shape[:-1])
