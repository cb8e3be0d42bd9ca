"""Batched hull-footprint geometry of the task layer: clearances and collisions of hull rectangles.

A hull footprint is its oriented rectangle (length L along the heading, beam B across), centred on the body
origin. Static obstacles are circles (north, east, radius) and polygons (land, coastlines) padded into
arrays of shape (B, P, K, 2) with a vertex count per polygon. All positions [north, east] m, headings rad
clockwise from north. A *clearance* is a hull's signed gap (m, negative when overlapping); the point-to-polygon
distances it is built from are primitives of :mod:`usv_mj.geometry`.

Compiled (:mod:`usv_mj.jit`): the hull-to-polygon clearance (:func:`hull_polygon_clearance`) and the
hull-to-circle clearance (:func:`circle_clearance`) are kernels over every (sim, obstacle), since a vectorised
form needs ``(B, Q, P, K)`` temporaries each step. The polygon kernel loops over each polygon's real edges only,
so padding costs nothing. Each sim is computed from its own data only, so sim ``k`` of a batch equals its
one-sim result bit for bit. The footprint helpers and the separating-axis test (rare: only hulls already within
reach) stay numpy.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from usv_mj.geometry import is_nearer, ray_crosses, segment_point
from usv_mj.jit import njit


def _f64(array) -> np.ndarray:
    return np.ascontiguousarray(array, np.float64)


def _per_sim(value, batch: int) -> np.ndarray:
    """A per-sim float64 array (batch,), broadcasting a scalar only where needed (np.broadcast_to is slow)."""
    value = _f64(value)
    return value if value.shape == (batch,) else _f64(np.broadcast_to(value, (batch,)))


def footprint_corners(position: np.ndarray, heading: np.ndarray, length: np.ndarray, beam: np.ndarray) -> np.ndarray:
    """The four corners (..., 4, 2) of hull rectangles (bow-starboard, bow-port, stern-port, stern-starboard)."""
    half = np.stack([0.5 * np.asarray(length), 0.5 * np.asarray(beam)], axis=-1)  # (..., 2)
    signs = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]], dtype=float)
    local = signs * half[..., None, :]  # (..., 4, 2) [ahead, starboard]
    c, s = np.cos(heading)[..., None], np.sin(heading)[..., None]
    north = c * local[..., 0] - s * local[..., 1]
    east = s * local[..., 0] + c * local[..., 1]
    return np.asarray(position)[..., None, :] + np.stack([north, east], axis=-1)


def circle_clearance(position, heading, length, beam, circles, valid) -> np.ndarray:
    """Distance (m) from each hull rectangle (B,) to each circle's surface (B, C); negative when overlapping.

    Exact: the circle centre is expressed in the body frame (:func:`usv_mj.geometry.ned_to_body`) and clamped
    to the rectangle.
    Invalid circles get +inf.
    """
    b, heading, circles = len(position), np.asarray(heading, np.float64), _f64(circles)
    valid = np.ascontiguousarray(valid, bool)
    if valid.shape != circles.shape[:2]:
        valid = np.ascontiguousarray(np.broadcast_to(valid, circles.shape[:2]))
    clearance = np.empty(circles.shape[:2])
    _circle_clearance_kernel(_f64(position), np.cos(heading), np.sin(heading), _per_sim(length, b),
                             _per_sim(beam, b), circles, valid, clearance)
    return clearance


@njit
def _circle_clearance_kernel(position, cos, sin, length, beam, circles, valid, clearance):
    """:func:`circle_clearance` of every (sim, circle)."""
    for b in range(circles.shape[0]):
        c, s, half_l, half_b = cos[b], sin[b], 0.5 * length[b], 0.5 * beam[b]
        for j in range(circles.shape[1]):
            north, east = circles[b, j, 0] - position[b, 0], circles[b, j, 1] - position[b, 1]
            ahead, starboard = c * north + s * east, (-s) * north + c * east
            out_l = ahead - (-half_l if ahead < -half_l else (half_l if ahead > half_l else ahead))
            out_b = starboard - (-half_b if starboard < -half_b else (half_b if starboard > half_b else starboard))
            gap = math.sqrt(out_l * out_l + out_b * out_b) - circles[b, j, 2]
            clearance[b, j] = gap if valid[b, j] else math.inf


def hulls_overlap(pos_a, head_a, len_a, beam_a, pos_b, head_b, len_b, beam_b) -> np.ndarray:
    """Whether hull rectangles overlap (separating-axis test), broadcasting over leading axes."""
    corners_a = footprint_corners(pos_a, head_a, len_a, beam_a)
    corners_b = footprint_corners(pos_b, head_b, len_b, beam_b)
    axes = []
    for heading in (head_a, head_b):
        c, s = np.cos(heading), np.sin(heading)
        axes += [np.stack([c, s], axis=-1), np.stack([-s, c], axis=-1)]
    separated = np.zeros(np.broadcast_shapes(corners_a.shape[:-2], corners_b.shape[:-2]), dtype=bool)
    for axis in axes:
        pa = (corners_a * axis[..., None, :]).sum(-1)
        pb = (corners_b * axis[..., None, :]).sum(-1)
        separated |= (pa.max(-1) < pb.min(-1)) | (pb.max(-1) < pa.min(-1))
    return ~separated


def pad_polygons(polygon_sets: Sequence[Sequence[Sequence[Sequence[float]]]], max_polygons: int | None = None,
                 max_vertices: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Pad per-sim polygon lists into (B, P, K, 2) vertices and (B, P) vertex counts (0 = empty slot).

    A padded polygon repeats its last vertex, so its padded edges have zero length.
    """
    num = max((len(s) for s in polygon_sets), default=0) if max_polygons is None else max_polygons
    verts = max(3, max((len(p) for s in polygon_sets for p in s), default=3)) if max_vertices is None else max_vertices
    vertices = np.zeros((len(polygon_sets), num, verts, 2))
    counts = np.zeros((len(polygon_sets), num), dtype=np.int64)
    for b, polygons in enumerate(polygon_sets):
        if len(polygons) > num:
            raise ValueError(f"sim {b} has {len(polygons)} polygons, more than the {num} slots")
        for p, polygon in enumerate(polygons):
            points = np.asarray(polygon, dtype=float)
            if len(points) > verts:
                raise ValueError(f"sim {b} polygon {p} has {len(points)} vertices, more than {verts}")
            vertices[b, p, :len(points)] = points
            vertices[b, p, len(points):] = points[-1]
            counts[b, p] = len(points)
    return vertices, counts


def bounding_circles(vertices: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre (B, P, 2) and radius (B, P) of a circle enclosing each padded polygon (radius -1 for empty slots)."""
    real = np.arange(vertices.shape[2])[None, None, :] < counts[..., None]
    first = vertices[:, :, :1]  # padded slots repeat real vertices (or zeros), so masking with the first is safe
    lo = np.where(real[..., None], vertices, first).min(axis=2)
    hi = np.where(real[..., None], vertices, first).max(axis=2)
    centre = np.where((counts > 0)[..., None], 0.5 * (lo + hi), 0.0)
    radius = np.where(real, np.linalg.norm(vertices - centre[:, :, None], axis=-1), 0.0).max(axis=2)
    return centre, np.where(counts > 0, radius, -1.0)


def hull_polygon_clearance(position, heading, length, beam, vertices, counts, bounds=None,
                           reach: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Clearance (m) of hull rectangles (B,) to polygons (B, P): the smallest signed distance of the hull's
    centre and corners to each polygon (a hull corner inside the polygon gives a negative clearance), and the
    boundary point nearest to the hull centre (B, P, 2).

    ``bounds`` (bounding circles, :func:`bounding_circles`) skip polygons farther than ``reach`` + half the hull
    length: they get +inf (an exact clearance is only needed near them).
    """
    b, p = len(position), vertices.shape[1]
    if p == 0:
        return np.zeros((b, 0)), np.zeros((b, 0, 2))
    heading = np.asarray(heading, np.float64)
    bounded = bounds is not None
    centre, radius = (_f64(bounds[0]), _f64(bounds[1])) if bounded else (np.zeros((b, p, 2)), np.zeros((b, p)))
    clearance, nearest = np.empty((b, p)), np.empty((b, p, 2))
    _polygon_clearance_kernel(_f64(position), np.cos(heading), np.sin(heading), _per_sim(length, b),
                              _per_sim(beam, b), _f64(vertices), np.ascontiguousarray(counts, np.int64), bounded,
                              centre, radius, float(reach), clearance, nearest)
    return clearance, nearest


@njit
def _polygon_clearance_kernel(position, cos, sin, length, beam, vertices, counts, bounded, centre, radius, reach,
                              clearance, nearest):
    """Per (sim, polygon): the bounding-circle test (if ``bounded``), then
    :func:`usv_mj.geometry.polygon_signed_distance` of the hull centre and its four corners (as
    :func:`footprint_corners`) in one pass over the edges; writes the smallest signed distance (``np.min``
    semantics: NaN propagates) and the centre's nearest point."""
    signs = ((0.0, 0.0), (1.0, 1.0), (1.0, -1.0), (-1.0, -1.0), (-1.0, 1.0))  # centre, then the corners
    probe_n, probe_e, best, near_n, near_e = np.empty(5), np.empty(5), np.empty(5), np.empty(5), np.empty(5)
    crossings = np.empty(5, np.int64)
    for b in range(position.shape[0]):
        p_n, p_e, c, s = position[b, 0], position[b, 1], cos[b], sin[b]
        half_l, half_b = 0.5 * length[b], 0.5 * beam[b]
        probe_n[0], probe_e[0] = p_n, p_e
        for i in range(1, 5):
            ahead, starboard = signs[i][0] * half_l, signs[i][1] * half_b
            probe_n[i], probe_e[i] = p_n + (c * ahead - s * starboard), p_e + (s * ahead + c * starboard)
        for j in range(vertices.shape[1]):
            g_n, g_e, count = centre[b, j, 0] - p_n, centre[b, j, 1] - p_e, counts[b, j]
            if count == 0 or (bounded and not math.sqrt(g_n * g_n + g_e * g_e) - radius[b, j] <= reach + half_l):
                clearance[b, j], nearest[b, j, 0], nearest[b, j, 1] = math.inf, 0.0, 0.0
                continue
            crossings[:] = 0
            for k in range(count):
                n0, e0 = vertices[b, j, k, 0], vertices[b, j, k, 1]
                following = k + 1 if k + 1 < count else 0
                n1, e1 = vertices[b, j, following, 0], vertices[b, j, following, 1]
                seg_n, seg_e = n1 - n0, e1 - e0
                length2 = seg_n * seg_n + seg_e * seg_e
                for i in range(5):
                    d2, q_n, q_e = segment_point(probe_n[i], probe_e[i], n0, e0, seg_n, seg_e, length2)
                    if is_nearer(d2, best[i], k == 0):
                        best[i], near_n[i], near_e[i] = d2, q_n, q_e
                    if ray_crosses(probe_n[i], probe_e[i], n0, e0, n1, e1):
                        crossings[i] += 1
            lowest = 0.0
            for i in range(5):
                root = math.sqrt(best[i])
                signed = -root if crossings[i] % 2 == 1 else root
                lowest = signed if (i == 0 or signed < lowest or signed != signed) else lowest
            clearance[b, j], nearest[b, j, 0], nearest[b, j, 1] = lowest, near_n[0], near_e[0]
