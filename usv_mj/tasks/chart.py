"""The chart of each sim for its traffic: the signed distance field, and traffic groundings.

**Field** (:func:`chart_field`, the :class:`~usv_mj.traffic.guard.ChartField` the traffic's course guard reads).
Cells of the scenario's planning resolution cover the map; each holds the signed distance (m, negative inside)
from its centre to the nearest circle, polygon or coast band. Computing it exactly at every centre would cost
one point-to-polygon test per cell and polygon, so it is built coarse to fine: first exactly at every
``COARSE``-th centre; a cell whose coarse neighbour q gives |d(q)| - |c - q| >= the exact range (the distance is
1-Lipschitz, so |d(c)| is at least that) keeps the bound d(q) - |c - q| (a lower bound of d(c), >= the range for
water cells); every other cell — those within about the exact range of an obstacle boundary — is computed
exactly (:func:`usv_mj.geometry.polygon_signed_distance`, each polygon skipped when its bounding circle is farther
than the best distance so far). The exact range is ``EXACT_CELLS`` cells (40 m on the 5 m grid of the 1 km map):
above every clearance the guard asks for. The last 64 fields are cached by map (a fixed scenario set builds each
once); a field of the 1 km map is 200 × 200 float32, 160 kB per sim.

**Groundings** (:func:`traffic_groundings`). A traffic vessel is aground when its hull rectangle overlaps a
circle or a polygon (:func:`~usv_mj.tasks.geometry.circle_clearance` or
:func:`~usv_mj.tasks.geometry.hull_polygon_clearance` below 0, the test of the ego's collisions). The exact test runs only for the vessels whose
field bound is below their half diagonal: none, while the guard does its job.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from usv_mj.geometry import polygon_signed_distance
from usv_mj.jit import njit
from usv_mj.tasks.geometry import bounding_circles, circle_clearance, hull_polygon_clearance, pad_polygons
from usv_mj.traffic.guard import ChartArrays, ChartField

#: Coarse pass: every this many cells per axis.
COARSE = 4
#: Cells are exact where the distance is within this many cells of 0.
EXACT_CELLS = 8


@functools.lru_cache(maxsize=64)
def chart_field(static_map, resolution: float) -> ChartField:
    """The :class:`ChartField` of a :class:`~usv_mj.scenarios.spec.MapSpec` on cells of ``resolution`` m."""
    h, w = static_map.size
    polygons = list(static_map.polygons) + list(static_map.coastlines)
    circles = np.asarray(static_map.circles, float).reshape(-1, 3)
    lo = [np.inf, np.inf]
    hi = [-np.inf, -np.inf]
    if len(circles):
        lo = np.minimum(lo, (circles[:, :2] - circles[:, 2:]).min(0))
        hi = np.maximum(hi, (circles[:, :2] + circles[:, 2:]).max(0))
    for polygon in polygons:
        lo, hi = np.minimum(lo, np.min(polygon, 0)), np.maximum(hi, np.max(polygon, 0))
    extent = (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
    shape = (max(1, math.ceil(h / resolution - 1e-9)), max(1, math.ceil(w / resolution - 1e-9)))
    values = np.full(shape, np.inf, np.float32)
    if len(circles) or polygons:
        vertices, counts = pad_polygons([polygons])
        centre, radius = bounding_circles(vertices, counts)
        out = np.empty(shape)
        _field(circles, vertices[0], counts[0], centre[0], radius[0], float(resolution), COARSE,
               EXACT_CELLS * float(resolution), out)
        values[:] = out
    values.setflags(write=False)
    return ChartField(values, (0.0, 0.0), float(resolution), extent)


@njit
def _distance(north, east, circles, vertices, counts, centre, radius):
    """Signed distance (m) from a point to the nearest obstacle: min over circles and polygons (exact outside)."""
    best = math.inf
    for i in range(circles.shape[0]):
        d_n, d_e = north - circles[i, 0], east - circles[i, 1]
        best = min(best, math.sqrt(d_n * d_n + d_e * d_e) - circles[i, 2])
    for p in range(counts.shape[0]):
        g_n, g_e = north - centre[p, 0], east - centre[p, 1]
        if counts[p] == 0 or math.sqrt(g_n * g_n + g_e * g_e) - radius[p] >= best:
            continue  # the polygon lies inside its bounding circle: it cannot be nearer
        best = min(best, polygon_signed_distance(north, east, vertices[p], counts[p])[0])
    return best


@njit
def _field(circles, vertices, counts, centre, radius, res, coarse, exact_range, out):
    """The field of :func:`chart_field` into ``out`` (rows, cols) (module docstring)."""
    rows, cols = out.shape
    coarse_rows, coarse_cols = (rows + coarse - 1) // coarse, (cols + coarse - 1) // coarse
    node = np.empty((coarse_rows, coarse_cols))
    half = coarse // 2
    for i in range(coarse_rows):
        for k in range(coarse_cols):
            r, c = min(i * coarse + half, rows - 1), min(k * coarse + half, cols - 1)
            node[i, k] = _distance((r + 0.5) * res, (c + 0.5) * res, circles, vertices, counts, centre, radius)
    for r in range(rows):
        i = r // coarse
        node_r = min(i * coarse + half, rows - 1)
        for c in range(cols):
            k = c // coarse
            node_c = min(k * coarse + half, cols - 1)
            offset = res * math.sqrt((r - node_r) ** 2 + (c - node_c) ** 2)
            d = node[i, k]
            if abs(d) - offset >= exact_range:
                out[r, c] = d - offset
            else:
                out[r, c] = _distance((r + 0.5) * res, (c + 0.5) * res, circles, vertices, counts, centre, radius)


def traffic_groundings(chart: ChartArrays, scene, eta: np.ndarray, live: np.ndarray) -> np.ndarray:
    """Which traffic vessels of ``live`` (B, V) have their hull on a circle or polygon of their sim's chart, (B, V).

    Args:
        chart: The sims' fields (those the traffic controller holds).
        scene: The :class:`~usv_mj.tasks.scene.SceneArrays` (hull sizes, circles, polygons).
        eta: True poses (m, m, rad), (B, V, 3).
    """
    near = chart.bounds(eta, live) < 0.5 * scene.diagonal
    if not near.any():
        return near
    sim, slot = np.nonzero(near)
    position, heading = eta[sim, slot, :2], eta[sim, slot, 2]
    length, beam = scene.length[sim, slot], scene.beam[sim, slot]
    circle = circle_clearance(position, heading, length, beam, scene.circles[sim], scene.circle_valid[sim])
    gap = circle.min(axis=1, initial=np.inf)
    if scene.polygons.shape[1]:
        polygon, _ = hull_polygon_clearance(position, heading, length, beam, scene.polygons[sim],
                                            scene.polygon_counts[sim])
        gap = np.minimum(gap, polygon.min(axis=1))
    hit = np.zeros_like(near)
    hit[sim, slot] = gap < 0.0
    return hit
