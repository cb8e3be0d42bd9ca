"""Per-step bookkeeping of the ego: its progress along the reference path and its distances to the vessels.

Each sim follows its waypoints (B, M, 2) in order; the current one is reached within ``waypoint_radius_m`` and
the next one becomes current (the last stays current: reaching it is the goal). Each function is one compiled
kernel over the batch (conventions: :mod:`usv_mj.jit`). Positions [north, east] in m.
"""

from __future__ import annotations

import math

import numpy as np

from usv_mj.jit import njit


def advance_waypoints(position: np.ndarray, previous: np.ndarray, waypoints: np.ndarray, num_waypoints: np.ndarray,
                      index: np.ndarray, distance: np.ndarray, path_length: np.ndarray,
                      radius: float) -> tuple[np.ndarray, np.ndarray]:
    """One step of every sim's waypoint bookkeeping; ``index``, ``distance`` and ``path_length`` in place.

    Args:
        position: The ego's position after the step (m), (B, 2).
        previous: Its position before the step (m), (B, 2).
        waypoints: The waypoints (m), (B, M, 2), with counts ``num_waypoints`` (B,).
        index: The current waypoint (B,) int64; advances when the ego is within ``radius`` (m) of it and it is
            not the last.
        distance: The distance (m) to the current waypoint before the step (B,); becomes the one after it.
        path_length: The distance sailed (m) (B,), increased by |position - previous|.

    Returns:
        The distance (m) to the current waypoint before the step (from ``previous`` to the new waypoint
        where it advanced), (B,), and whether the goal (the last waypoint) is reached, (B,) bool.
    """
    before, goal = np.empty(len(index)), np.empty(len(index), bool)
    _advance(position, previous, waypoints, num_waypoints, index, distance, path_length, float(radius), before, goal)
    return before, goal


@njit
def _length(north: float, east: float) -> float:
    return math.sqrt(north * north + east * east)


@njit
def _advance(position, previous, waypoints, num_waypoints, index, distance, path_length, radius, before, goal):
    """:func:`advance_waypoints` of every sim; ``before`` (B,) and ``goal`` (B,) are written."""
    for b in range(index.shape[0]):
        north, east = position[b, 0], position[b, 1]
        path_length[b] += _length(north - previous[b, 0], east - previous[b, 1])
        k, last = index[b], num_waypoints[b] - 1
        before[b] = distance[b]
        if _length(waypoints[b, k, 0] - north, waypoints[b, k, 1] - east) < radius and k < last:
            k += 1
            index[b] = k
            before[b] = _length(waypoints[b, k, 0] - previous[b, 0], waypoints[b, k, 1] - previous[b, 1])
        distance[b] = _length(waypoints[b, k, 0] - north, waypoints[b, k, 1] - east)
        goal[b] = k == last and distance[b] < radius


def vessel_ranges(eta: np.ndarray) -> np.ndarray:
    """Centre distances (m) from the ego (slot 0) to the other vessels, (B, V - 1), from poses eta (B, V, 3)."""
    ranges = np.empty((eta.shape[0], eta.shape[1] - 1))
    _ranges(eta, ranges)
    return ranges


@njit
def _ranges(eta, ranges):
    for b in range(eta.shape[0]):
        for j in range(ranges.shape[1]):
            ranges[b, j] = _length(eta[b, j + 1, 0] - eta[b, 0, 0], eta[b, j + 1, 1] - eta[b, 0, 1])
