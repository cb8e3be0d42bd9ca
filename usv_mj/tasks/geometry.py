"""Batched planar geometry of the task layer: hull footprints, clearances and collisions.

A hull footprint is its oriented rectangle (length L along the heading, beam B across), centred on the body
origin. Static obstacles are circles (north, east, radius) and polygons (land, coastlines) padded into
arrays of shape (B, P, K, 2) with a vertex count per polygon. All positions [north, east] m, headings rad
clockwise from north.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def to_body(offset: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """[ahead, starboard] components (m) of NED offsets (..., 2) in the body frame of ``heading`` (...,)."""
    c, s = np.cos(heading)[..., None], np.sin(heading)[..., None]
    north, east = offset[..., 0:1], offset[..., 1:2]
    return np.concatenate([c * north + s * east, -s * north + c * east], axis=-1)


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

    Exact: the circle centre is expressed in the body frame and clamped to the rectangle.
    """
    offset = to_body(circles[..., :2] - position[:, None, :], heading[:, None])  # (B, C, 2)
    half = np.stack([0.5 * length, 0.5 * beam], axis=-1)[:, None, :]
    nearest = np.clip(offset, -half, half)
    clearance = np.linalg.norm(offset - nearest, axis=-1) - circles[..., 2]
    return np.where(valid, clearance, np.inf)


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


def polygon_distance(points: np.ndarray, vertices: np.ndarray, counts: np.ndarray,
                     candidate: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance (m, negative inside) and nearest boundary point of points (B, Q, 2) to polygons.

    Args:
      points: (B, Q, 2).
      vertices: (B, P, K, 2) padded vertices; counts: (B, P) vertex counts (0: empty slot).
      candidate: (B, P) which (sim, polygon) pairs to compute (default: every non-empty slot); the others
        get +inf, so a caller can skip polygons that a bounding-circle test already puts out of reach.

    Returns:
      distance (B, Q, P) and nearest points (B, Q, P, 2) (zeros where not computed).
    """
    b, q = points.shape[:2]
    p = vertices.shape[1]
    distance = np.full((b, q, p), np.inf)
    nearest_out = np.zeros((b, q, p, 2))
    pairs = (counts > 0) if candidate is None else (np.asarray(candidate, bool) & (counts > 0))
    sim, poly = np.nonzero(pairs)
    if len(sim) == 0:
        return distance, nearest_out
    start, count, pts = vertices[sim, poly], counts[sim, poly], points[sim]  # (n, K, 2), (n,), (n, Q, 2)
    index = np.arange(start.shape[1])
    following = np.where(index[None, :] + 1 < count[:, None], index + 1, 0)  # the closing edge goes back to 0
    end = np.take_along_axis(start, following[..., None], axis=1)
    seg = end - start
    rel = pts[:, :, None, :] - start[:, None]  # (n, Q, K, 2)
    length2 = (seg**2).sum(-1)[:, None]
    t = np.clip((rel * seg[:, None]).sum(-1) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
    nearest = start[:, None] + t[..., None] * seg[:, None]
    diff = pts[:, :, None, :] - nearest
    dist = np.sqrt((diff**2).sum(-1))
    real = (index[None, :] < count[:, None])[:, None]  # (n, 1, K)
    dist = np.where(real, dist, np.inf)
    k = dist.argmin(axis=-1)
    best = np.take_along_axis(dist, k[..., None], axis=-1)[..., 0]
    point = np.take_along_axis(nearest, k[..., None, None], axis=-2)[..., 0, :]
    # Inside test by ray casting along +east, over the real edges only.
    y, x = pts[..., 0][..., None], pts[..., 1][..., None]
    y0, x0, y1, x1 = start[:, None, :, 0], start[:, None, :, 1], end[:, None, :, 0], end[:, None, :, 1]
    straddle = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    inside = ((straddle & (x < x_cross) & real).sum(-1) % 2) == 1
    distance[sim, :, poly] = np.where(inside, -best, best)
    nearest_out[sim, :, poly] = point
    return distance, nearest_out


def polygon_clearance(position, heading, length, beam, vertices, counts, bounds=None,
                      reach: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Clearance (m) of hull rectangles (B,) to polygons (B, P): the smallest signed distance of the hull's
    centre and corners to each polygon (a hull corner inside the polygon gives a negative clearance), and the
    boundary point nearest to the hull centre (B, P, 2).

    ``bounds`` (bounding circles, :func:`bounding_circles`) skip polygons farther than ``reach`` + half the hull
    length: they get +inf (an exact clearance is only needed near them).
    """
    if vertices.shape[1] == 0:
        return np.zeros((len(position), 0)), np.zeros((len(position), 0, 2))
    candidate = None
    if bounds is not None:
        centre, radius = bounds
        gap = np.linalg.norm(centre - position[:, None], axis=-1) - radius
        candidate = gap <= reach + 0.5 * np.asarray(length)[:, None]
    corners = footprint_corners(position, heading, length, beam)  # (B, 4, 2)
    probes = np.concatenate([position[:, None, :], corners], axis=1)  # (B, 5, 2)
    distance, nearest = polygon_distance(probes, vertices, counts, candidate)
    return distance.min(axis=1), nearest[:, 0]
