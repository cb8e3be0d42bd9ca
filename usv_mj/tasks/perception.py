"""What the ego perceives at one control step: its own state, the vessels and the nearest obstacles.

Built from the sensor reading (noisy, delayed; or the truth with ``observe_truth``), with the scenario's
perception effects applied: vessels beyond the perception range or hidden (a ghost vessel before it appears)
are invalid, and during a sensor dropout the last reading is held.

Compiled (:mod:`usv_mj.jit`): :func:`nearest_obstacles` is one kernel per step (surface distance to every circle
and nearby polygon, then a stable partial sort per sim), each sim from its own data only.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from usv_mj.geometry import ground_velocity, polygon_signed_distance
from usv_mj.jit import njit


@dataclasses.dataclass
class Perception:
    ego_eta: np.ndarray  # (B, 3) [north, east, psi]
    ego_nu: np.ndarray  # (B, 3) [u, v, r]
    vessel_eta: np.ndarray  # (B, T, 3) traffic slots only (T = V - 1)
    vessel_nu: np.ndarray  # (B, T, 3)
    vessel_valid: np.ndarray  # (B, T) bool
    obstacle_centre: np.ndarray  # (B, S, 2): nearest circles (centre) and polygon points (boundary point)
    obstacle_radius: np.ndarray  # (B, S) m (0 for polygon points)
    obstacle_valid: np.ndarray  # (B, S) bool

    @property
    def ego_velocity(self) -> np.ndarray:
        """Ego velocity over ground NED (m/s), (B, 2)."""
        return ground_velocity(self.ego_eta, self.ego_nu)

    @property
    def vessel_velocity(self) -> np.ndarray:
        """Traffic velocities over ground NED (m/s), (B, T, 2)."""
        return ground_velocity(self.vessel_eta, self.vessel_nu)


def nearest_obstacles(position: np.ndarray, scene, slots: int, max_range: float):
    """The ``slots`` nearest obstacle entities to ``position`` (B, 2) by surface distance, within ``max_range``.

    Circles enter with their centre and radius; each polygon near enough (bounding-circle test) with its
    boundary point nearest to ``position`` and radius 0. Returns centres (B, S, 2), radii (B, S), valid (B, S)
    and surface distances (B, S).
    """
    b = len(position)
    if slots == 0:
        return np.zeros((b, 0, 2)), np.zeros((b, 0)), np.zeros((b, 0), bool), np.zeros((b, 0))
    f64 = functools.partial(np.ascontiguousarray, dtype=np.float64)
    out = np.empty((b, slots, 2)), np.empty((b, slots)), np.empty((b, slots), bool), np.empty((b, slots))
    _nearest_kernel(f64(position), f64(scene.circles), np.ascontiguousarray(scene.circle_valid, bool),
                    f64(scene.polygons), np.ascontiguousarray(scene.polygon_counts, np.int64),
                    f64(scene.polygon_centre), f64(scene.polygon_radius), float(max_range), *out)
    return out


@njit
def _after(a: float, b: float) -> bool:
    """Whether key ``a`` sorts strictly after ``b`` (ascending, NaN last, as numpy sorts)."""
    return a > b or (a != a and b == b)


@njit
def _nearest_kernel(position, circles, circle_valid, polygons, counts, polygon_centre, polygon_radius, max_range,
                    centre, radius, valid, gap):
    """Candidates in the order circles, polygons, then empty padding (so there are at least S); each sim keeps
    the S smallest gaps by insertion, stable like ``np.argsort(kind="stable")``."""
    n_c, n_p, slots = circles.shape[1], polygons.shape[1], gap.shape[1]
    for b in range(position.shape[0]):
        p_n, p_e, filled = position[b, 0], position[b, 1], 0
        for m in range(max(n_c + n_p, slots)):
            c_n, c_e, r, g = 0.0, 0.0, 0.0, math.inf  # empty padding
            if m < n_c:
                c_n, c_e, r = circles[b, m, 0], circles[b, m, 1], circles[b, m, 2]
                d_n, d_e = c_n - p_n, c_e - p_e
                g = math.sqrt(d_n * d_n + d_e * d_e) - r if circle_valid[b, m] else math.inf
            elif m < n_c + n_p:
                k = m - n_c
                d_n, d_e = polygon_centre[b, k, 0] - p_n, polygon_centre[b, k, 1] - p_e
                if counts[b, k] > 0 and math.sqrt(d_n * d_n + d_e * d_e) - polygon_radius[b, k] <= max_range:
                    g, c_n, c_e = polygon_signed_distance(p_n, p_e, polygons[b, k], counts[b, k])
            at = filled
            while at > 0 and _after(gap[b, at - 1], g):
                at -= 1
            if at == slots:
                continue
            for i in range(min(filled, slots - 1), at, -1):  # shift the tail down, dropping the last when full
                gap[b, i], radius[b, i] = gap[b, i - 1], radius[b, i - 1]
                centre[b, i, 0], centre[b, i, 1] = centre[b, i - 1, 0], centre[b, i - 1, 1]
            gap[b, at], radius[b, at], centre[b, at, 0], centre[b, at, 1] = g, r, c_n, c_e
            filled = min(filled + 1, slots)
        for i in range(slots):
            valid[b, i] = math.isfinite(gap[b, i]) and gap[b, i] <= max_range
