"""The planning grid of a scenario map, polygons rasterized fast and exactly (same cells as ``from_obstacles``).

:meth:`OccupancyGrid.from_obstacles` stamps a polygon with several numpy passes per vertex and per edge, plus a
distance test of every grid corner in its bounding box against every edge: ~1.5 ms for a small star-shaped
island and 0.1-0.2 s for a coast band covering half of a 1 km map. The same set of cells — every cell whose
closed square comes within the safety margin of the closed polygon region — is the union of

* the cells whose square is within the margin of the polygon's boundary, and
* the cells whose centre lies inside the polygon (their squares meet the region),

because a square that meets the region either crosses the boundary (distance 0) or lies inside it, and a square
outside the region is nearest to it on the boundary. The distance between a square and a boundary edge is 0
when they intersect (separating axes: the edge's bounding box overlaps the square and the square's corners are
not all strictly on one side of its line), and otherwise the least of the edge's end points to the square and
the square's corners to the edge (disjoint convex polygons have a vertex among their closest points). All edges
of all polygons, split into pieces of at most 6 cells (which leaves their union unchanged), go in one batch; the
result is checked cell for cell against ``from_obstacles`` in the tests (~10 ms instead of ~55 ms per map on
average over ``mixed``, ``fleet_b`` and ``task_heavy``). Circles go through ``from_obstacles`` (already cheap);
the returned grid keeps the full geometry for exact distance queries.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.path import Path

from usv_mj.planning import OccupancyGrid, OccupancyGridConfig

#: Edges are split into pieces of at most this many cells, so the batched windows stay small.
SEGMENT_CELLS = 6


def _box_point(x0: np.ndarray, y0: np.ndarray, res: float, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """Distance from points to the squares ``[x0, x0 + res] × [y0, y0 + res]`` (broadcast)."""
    dx = np.maximum(np.maximum(x0 - px, px - (x0 + res)), 0.0)
    dy = np.maximum(np.maximum(y0 - py, py - (y0 + res)), 0.0)
    return np.hypot(dx, dy)


def near_edges(a: np.ndarray, b: np.ndarray, shape: tuple[int, int], res: float, margin: float) -> np.ndarray:
    """Cells whose closed square is within ``margin`` (m) of any segment ``a[k] → b[k]`` (each (K, 2) m), exact.

    Each segment gets the window of cells its margin box can touch, padded to a common size, and all segments
    are evaluated in one broadcast.
    """
    n = np.array(shape)
    mask = np.zeros(shape, bool)
    if len(a) == 0:
        return mask
    lo, hi = np.minimum(a, b) - margin, np.maximum(a, b) + margin
    start = np.clip(np.floor(lo / res).astype(int) - 1, 0, n)
    stop = np.clip(np.ceil(hi / res).astype(int) + 1, 0, n)
    span = np.maximum(stop - start, 0).max(axis=0)
    ii = start[:, 0, None] + np.arange(span[0])[None]  # (K, Ni)
    jj = start[:, 1, None] + np.arange(span[1])[None]  # (K, Nj)
    x0, y0 = (ii * res)[:, :, None], (jj * res)[:, None, :]
    ax, ay = a[:, 0, None, None], a[:, 1, None, None]
    bx, by = b[:, 0, None, None], b[:, 1, None, None]
    d = np.minimum(_box_point(x0, y0, res, ax, ay), _box_point(x0, y0, res, bx, by))
    abx, aby = bx - ax, by - ay
    denom = np.maximum(abx * abx + aby * aby, 1e-300)
    lowest, highest = np.inf, -np.inf
    for cx, cy in ((x0, y0), (x0, y0 + res), (x0 + res, y0), (x0 + res, y0 + res)):
        t = np.clip(((cx - ax) * abx + (cy - ay) * aby) / denom, 0.0, 1.0)
        d = np.minimum(d, np.hypot(cx - ax - t * abx, cy - ay - t * aby))
        side = np.sign(abx * (cy - ay) - aby * (cx - ax))
        lowest, highest = np.minimum(lowest, side), np.maximum(highest, side)
    overlap = ((x0 <= np.maximum(ax, bx)) & (x0 + res >= np.minimum(ax, bx)) & (y0 <= np.maximum(ay, by))
               & (y0 + res >= np.minimum(ay, by)))
    d = np.where((lowest <= 0.0) & (highest >= 0.0) & overlap, 0.0, d)
    hit = (d <= margin) & (ii < stop[:, 0, None])[:, :, None] & (jj < stop[:, 1, None])[:, None, :]
    k, i, j = np.nonzero(hit)
    mask[ii[k, i], jj[k, j]] = True
    return mask


def _subdivide(a: np.ndarray, b: np.ndarray, longest: float) -> tuple[np.ndarray, np.ndarray]:
    """Split segments ``a[k] → b[k]`` into equal pieces no longer than ``longest`` (the union is unchanged)."""
    pieces = np.maximum(np.ceil(np.linalg.norm(b - a, axis=1) / longest).astype(int), 1)
    k = np.repeat(np.arange(len(a)), pieces)
    offset = np.arange(len(k)) - np.repeat(np.cumsum(pieces) - pieces, pieces)
    f0, f1 = (offset / pieces[k])[:, None], ((offset + 1) / pieces[k])[:, None]
    d = b[k] - a[k]
    return a[k] + f0 * d, a[k] + f1 * d


def polygon_mask(polygons: Sequence[np.ndarray], shape: tuple[int, int], config: OccupancyGridConfig) -> np.ndarray:
    """Cells within ``config.safety_margin`` of any closed polygon region (``[north, east]`` vertices, m)."""
    res = config.resolution
    polys = [np.asarray(p, float) for p in polygons]
    if not polys:
        return np.zeros(shape, bool)
    a, b = _subdivide(np.concatenate(polys), np.concatenate([np.roll(p, -1, axis=0) for p in polys]),
                      SEGMENT_CELLS * res)
    mask = near_edges(a, b, shape, res, config.safety_margin)
    for p in polys:  # cells whose centre is inside
        lo = np.clip(np.floor(p.min(axis=0) / res).astype(int), 0, shape)
        hi = np.clip(np.ceil(p.max(axis=0) / res).astype(int), 0, shape)
        if (hi <= lo).any():
            continue
        rows, cols = np.arange(lo[0], hi[0]), np.arange(lo[1], hi[1])
        centres = np.stack(np.meshgrid((rows + 0.5) * res, (cols + 0.5) * res, indexing="ij"), -1).reshape(-1, 2)
        inside = Path(p).contains_points(centres).reshape(len(rows), len(cols))
        mask[lo[0]:hi[0], lo[1]:hi[1]] |= inside
    return mask


def build_grid(
    circles: Sequence[Sequence[float]],
    polygons: Sequence[Sequence[Sequence[float]]],
    coastlines: Sequence[Sequence[Sequence[float]]],
    size: tuple[float, float],
    config: OccupancyGridConfig | None = None,
) -> OccupancyGrid:
    """The inflated grid of circles, polygons and coastlines: the same cells as
    ``OccupancyGrid.from_obstacles(circles, polygons + coastlines, size, config)``, in a fraction of the time."""
    config = config or OccupancyGridConfig()
    size = (float(size[0]), float(size[1]))
    base = OccupancyGrid.from_obstacles(circles, (), size, config)
    full = tuple(np.asarray(p, float) for p in list(polygons) + list(coastlines))
    if not full:
        return base
    blocked = base.blocked | polygon_mask(full, base.shape, config)
    blocked.setflags(write=False)
    return OccupancyGrid(blocked, size, config, base.circles, full)
