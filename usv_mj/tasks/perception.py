"""What the ego perceives at one control step: its own state, the vessels and the nearest obstacles.

Built from the sensor reading (noisy, delayed; or the truth with ``observe_truth``), with the scenario's
perception effects applied: vessels beyond the perception range or hidden (a ghost vessel before it appears)
are invalid, and during a sensor dropout the last reading is held.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from usv_mj.tasks.geometry import polygon_distance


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


def ground_velocity(eta: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """NED velocity from pose and body velocity: R(psi) [u, v] (Fossen eq. 2.x), (..., 2)."""
    c, s = np.cos(eta[..., 2]), np.sin(eta[..., 2])
    return np.stack([c * nu[..., 0] - s * nu[..., 1], s * nu[..., 0] + c * nu[..., 1]], axis=-1)


def nearest_obstacles(position: np.ndarray, scene, slots: int, max_range: float):
    """The ``slots`` nearest obstacle entities to ``position`` (B, 2) by surface distance, within ``max_range``.

    Circles enter with their centre and radius; each polygon near enough (bounding-circle test) with its
    boundary point nearest to ``position`` and radius 0. Returns centres (B, S, 2), radii (B, S), valid (B, S)
    and surface distances (B, S).
    """
    b = len(position)
    if slots == 0:
        return np.zeros((b, 0, 2)), np.zeros((b, 0)), np.zeros((b, 0), bool), np.zeros((b, 0))
    circles = scene.circles
    centre_dist = np.linalg.norm(circles[..., :2] - position[:, None], axis=-1) - circles[..., 2]
    circle_gap = np.where(scene.circle_valid, centre_dist, np.inf)
    if scene.polygons.shape[1]:
        reach = np.linalg.norm(scene.polygon_centre - position[:, None], axis=-1) - scene.polygon_radius
        poly_gap, poly_point = polygon_distance(position[:, None], scene.polygons, scene.polygon_counts,
                                                candidate=reach <= max_range)
        poly_gap, poly_point = poly_gap[:, 0], poly_point[:, 0]
    else:
        poly_gap, poly_point = np.zeros((b, 0)), np.zeros((b, 0, 2))
    centres = np.concatenate([circles[..., :2], poly_point], axis=1)
    radii = np.concatenate([circles[..., 2], np.zeros(poly_gap.shape)], axis=1)
    gaps = np.concatenate([circle_gap, poly_gap], axis=1)
    if gaps.shape[1] < slots:  # fewer candidates than slots: pad with empty ones
        pad = slots - gaps.shape[1]
        centres = np.concatenate([centres, np.zeros((b, pad, 2))], 1)
        radii = np.concatenate([radii, np.zeros((b, pad))], 1)
        gaps = np.concatenate([gaps, np.full((b, pad), np.inf)], 1)
    order = np.argsort(gaps, axis=1, kind="stable")[:, :slots]
    gap = np.take_along_axis(gaps, order, axis=1)
    valid = np.isfinite(gap) & (gap <= max_range)
    return (np.take_along_axis(centres, order[..., None], axis=1), np.take_along_axis(radii, order, axis=1), valid,
            gap)
