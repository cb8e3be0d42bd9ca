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
    num = max(1, max((len(s) for s in polygon_sets), default=0)) if max_polygons is None else max_polygons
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


def polygon_distance(points: np.ndarray, vertices: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance (m, negative inside) and nearest boundary point of points (B, Q, 2) to polygons.

    Args:
      points: (B, Q, 2).
      vertices: (B, P, K, 2) padded vertices; counts: (B, P) vertex counts (0: empty slot).

    Returns:
      distance (B, Q, P) with +inf for empty slots, and nearest points (B, Q, P, 2).
    """
    start = vertices
    index = np.arange(vertices.shape[2])
    following = np.where(index[None, None, :] + 1 < counts[..., None], index + 1, 0)  # closing edge back to 0
    end = np.take_along_axis(vertices, following[..., None], axis=2)
    seg = end - start  # (B, P, K, 2)
    rel = points[:, :, None, None, :] - start[:, None]  # (B, Q, P, K, 2)
    length2 = (seg**2).sum(-1)[:, None]
    t = np.clip((rel * seg[:, None]).sum(-1) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
    nearest = start[:, None] + t[..., None] * seg[:, None]
    dist = np.linalg.norm(points[:, :, None, None, :] - nearest, axis=-1)
    real = (index[None, None, :] < counts[..., None])[:, None]  # (B, 1, P, K)
    dist = np.where(real, dist, np.inf)
    k = dist.argmin(axis=-1)
    best = np.take_along_axis(dist, k[..., None], axis=-1)[..., 0]
    point = np.take_along_axis(nearest, k[..., None, None], axis=-2)[..., 0, :]
    # Inside test by ray casting along +east, over the real edges only.
    y, x = points[..., 0][:, :, None, None], points[..., 1][:, :, None, None]
    y0, x0 = start[..., 0][:, None], start[..., 1][:, None]
    y1, x1 = end[..., 0][:, None], end[..., 1][:, None]
    straddle = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    crossings = (straddle & (x < x_cross) & real).sum(-1)
    inside = (crossings % 2) == 1
    return np.where(inside, -best, best), point


def polygon_clearance(position, heading, length, beam, vertices, counts) -> tuple[np.ndarray, np.ndarray]:
    """Clearance (m) of hull rectangles (B,) to polygons (B, P): the smallest signed distance of the hull's centre
    and corners to each polygon, less nothing more (corners lie on the hull). Also the nearest boundary point
    to the hull centre (B, P, 2)."""
    corners = footprint_corners(position, heading, length, beam)  # (B, 4, 2)
    probes = np.concatenate([position[:, None, :], corners], axis=1)  # (B, 5, 2)
    distance, nearest = polygon_distance(probes, vertices, counts)
    return distance.min(axis=1), nearest[:, 0]
