"""Inflated occupancy grid of the static map, and grid line of sight (paper §3.3).

The map is a rectangle in nautical coordinates with its origin at the south-west corner: ``north`` in
``[0, H]`` and ``east`` in ``[0, W]``, metres. Cell ``(row, col)`` covers the square
``north ∈ [row·res, (row+1)·res]``, ``east ∈ [col·res, (col+1)·res]``, so row grows northward and col eastward.

Inflation is exact and conservative: a cell is *blocked* when **any point of its square** lies within
``safety_margin`` of an obstacle (a circle or a polygon). Together with the supercover line of sight below
(every cell a segment touches must be free, corners included), any path whose segments pass
:meth:`OccupancyGrid.line_of_sight` keeps at least ``safety_margin`` from every obstacle — no
discretisation error. The price: a channel stays open only if it is wider than ``2·margin`` plus one to
two cells, depending on how it lies on the grid.

Rasterization is vectorized with numpy (box-to-disk distances for circles; corner distances,
``matplotlib.path`` point-in-polygon and an edge supercover for polygons); there is no Python loop over cells.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Iterable, Sequence

import numpy as np

from usv_mj.geometry import polygon_region_distance
from usv_mj.validation import check_range

#: Touching tolerance in cells: a segment this close to a cell's square counts as touching it.
_EPS = 1e-9

#: Most cells a grid may have: 2000 × 2000, e.g. the paper's 1 km map at 0.5 m or 10 km at 5 m. The planners
#: keep about 250 bytes of Python lists per cell (cost, parent, positions, line-of-sight tables), so this bounds
#: a plan to about 1 GB of memory and a minute; a finer grid is refused rather than exhausting memory.
MAX_GRID_CELLS = 4_000_000


@dataclasses.dataclass(frozen=True)
class OccupancyGridConfig:
    """How the static map is discretised and inflated.

    Raises:
        ValueError: on construction, naming the field, its value and the allowed range.
    """

    resolution: float = 5.0
    """Cell edge length in m, > 0. 5 m gives a 200 × 200 grid on the paper's 1000 m × 1000 m map (Table 4)."""

    safety_margin: float = 10.0
    """Clearance in m, >= 0, by which every obstacle is inflated; the planned path keeps at least this far."""

    def __post_init__(self) -> None:
        check_range("OccupancyGridConfig", "resolution", self.resolution, 0, math.inf, low_open=True, unit="m")
        check_range("OccupancyGridConfig", "safety_margin", self.safety_margin, 0, math.inf, unit="m")


def _as_circles(circles: Iterable[Sequence[float]] | np.ndarray) -> np.ndarray:
    """Circles as a float array (k, 3) of rows ``[north, east, radius]`` in m, validated."""
    arr = np.asarray(circles if isinstance(circles, np.ndarray) else list(circles), dtype=float)
    arr = arr.reshape(0, 3) if arr.size == 0 else arr
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"circles must be rows [north, east, radius] in m, got an array of shape {arr.shape}")
    bad = ~(np.isfinite(arr).all(axis=1) & (arr[:, 2] > 0.0))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(f"circle {i} = {arr[i].tolist()} needs a finite centre and a radius > 0 m")
    return arr


def _as_polygons(polygons: Iterable[Sequence[Sequence[float]]]) -> tuple[np.ndarray, ...]:
    """Polygons as a tuple of float arrays (m_i, 2) of ``[north, east]`` vertices in m, validated."""
    out = []
    for i, poly in enumerate(polygons):
        arr = np.asarray(poly, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 3 or not np.isfinite(arr).all():
            raise ValueError(
                f"polygon {i} must be at least 3 finite [north, east] vertices in m, got shape {arr.shape}"
            )
        out.append(arr)
    return tuple(out)


def supercover_cells(a: Sequence[float], b: Sequence[float]) -> np.ndarray:
    """Every cell whose closed square the segment a→b touches, vectorized (separating-axis test).

    Args:
        a, b: end points in cell units (float ``[row, col]`` = ``[north/res, east/res]``).

    Returns:
        Integer ``[row, col]`` cells, shape (K, 2), possibly outside the grid. Touching an edge or a corner
        counts (to within ``_EPS`` cells), as in :func:`line_of_sight_cells`, which it cross-checks.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    rows = np.arange(math.ceil(lo[0] - _EPS) - 1, math.floor(hi[0] + _EPS) + 1)
    cols = np.arange(math.ceil(lo[1] - _EPS) - 1, math.floor(hi[1] + _EPS) + 1)
    rr, cc = np.meshgrid(rows, cols, indexing="ij")
    normal = np.array([-(b[1] - a[1]), b[0] - a[0]])  # perpendicular to the segment
    centre_offset = (rr + 0.5 - a[0]) * normal[0] + (cc + 0.5 - a[1]) * normal[1]
    half_extent = 0.5 * (abs(normal[0]) + abs(normal[1]))
    touch = np.abs(centre_offset) <= half_extent + _EPS * max(float(np.hypot(*normal)), 1.0)
    return np.stack([rr[touch], cc[touch]], axis=-1).astype(np.int64)


@dataclasses.dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """A static map rasterized and inflated for the global planner (paper §3.3).

    Build it with :meth:`from_obstacles`. ``blocked[row, col]`` is True where a cell's square comes within
    ``config.safety_margin`` of an obstacle. The obstacle geometry is kept (``circles``, ``polygons``) for
    distance queries and plots.
    """

    blocked: np.ndarray
    """Inflated occupancy, bool (n_rows, n_cols); row ↔ north, col ↔ east. Read-only."""
    map_size: tuple[float, float]
    """Map extent ``(H, W)`` in m: north ∈ [0, H], east ∈ [0, W]."""
    config: OccupancyGridConfig
    circles: np.ndarray
    """Circle obstacles, rows ``[north, east, radius]`` in m, shape (k, 3)."""
    polygons: tuple[np.ndarray, ...]
    """Polygon obstacles, each (m_i, 2) ``[north, east]`` vertices in m."""

    def __post_init__(self) -> None:
        expected = _grid_shape(self.map_size, self.config.resolution)
        if self.blocked.dtype != bool or self.blocked.shape != expected:
            raise ValueError(
                f"OccupancyGrid.blocked must be a bool array of shape {expected} for map_size {self.map_size} m at "
                f"{self.config.resolution:g} m cells, got {self.blocked.dtype} {self.blocked.shape}"
            )

    @classmethod
    def from_obstacles(
        cls,
        circles: Iterable[Sequence[float]] | np.ndarray = (),
        polygons: Iterable[Sequence[Sequence[float]]] = (),
        map_size: tuple[float, float] = (1000.0, 1000.0),
        config: OccupancyGridConfig | None = None,
    ) -> OccupancyGrid:
        """Rasterize circles and polygons into an inflated grid.

        Args:
            circles: rows ``[north, east, radius]`` in m.
            polygons: each a sequence of at least 3 ``[north, east]`` vertices in m (closed implicitly).
            map_size: ``(H, W)`` in m; each must be a whole number of cells at ``config.resolution``.
            config: resolution and safety margin; defaults to :class:`OccupancyGridConfig()`.

        Raises:
            ValueError: for malformed obstacles, or a map size that is not a positive whole number of cells.
        """
        config = config or OccupancyGridConfig()
        circles_arr, polys = _as_circles(circles), _as_polygons(polygons)
        shape = _grid_shape(map_size, config.resolution)
        blocked = np.zeros(shape, dtype=bool)
        res, margin = config.resolution, config.safety_margin
        for north, east, radius in circles_arr:
            _stamp_disk(blocked, north, east, radius + margin, res)
        for vertices in polys:
            _stamp_polygon(blocked, vertices, margin, res)
        blocked.setflags(write=False)
        circles_arr.setflags(write=False)
        return cls(blocked, (float(map_size[0]), float(map_size[1])), config, circles_arr, polys)

    @property
    def resolution(self) -> float:
        """Cell edge length in m."""
        return self.config.resolution

    @property
    def shape(self) -> tuple[int, int]:
        """``(n_rows, n_cols)``."""
        return self.blocked.shape

    def in_map(self, points: np.ndarray) -> np.ndarray:
        """Whether ``[north, east]`` points (m, shape (..., 2)) lie in the closed map rectangle."""
        p = np.asarray(points, dtype=float)
        h, w = self.map_size
        return (p[..., 0] >= 0.0) & (p[..., 0] <= h) & (p[..., 1] >= 0.0) & (p[..., 1] <= w)

    def cell_of(self, points: np.ndarray) -> np.ndarray:
        """Integer ``[row, col]`` of the cell holding each ``[north, east]`` point (m), shape (..., 2).

        Points on the north or east map edge belong to the last row/column; points outside are clamped.
        """
        idx = np.floor(np.asarray(points, dtype=float) / self.resolution).astype(np.int64)
        return np.minimum(np.maximum(idx, 0), np.array(self.shape) - 1)

    def cell_centre(self, cells: np.ndarray) -> np.ndarray:
        """``[north, east]`` in m of the centres of integer ``[row, col]`` cells, shape (..., 2)."""
        return (np.asarray(cells, dtype=float) + 0.5) * self.resolution

    def is_free(self, point: Sequence[float]) -> bool:
        """Whether a ``[north, east]`` point (m) is in the map and every cell whose closed square holds it is free.

        A point on a cell edge or corner belongs to 2 or 4 cells, like a segment end in :meth:`line_of_sight`.
        """
        return self.line_of_sight(point, point)

    def distance_to_obstacles(self, points: np.ndarray) -> np.ndarray:
        """Euclidean distance in m from ``[north, east]`` points (..., 2) to the nearest obstacle (0 inside).

        ``inf`` where the map has no obstacles. Uses the exact geometry, not the grid.
        """
        p = np.asarray(points, dtype=float)
        flat = p.reshape(-1, 2)
        best = np.full(flat.shape[0], np.inf)
        if self.circles.size:
            d = np.linalg.norm(flat[:, None, :] - self.circles[None, :, :2], axis=-1) - self.circles[None, :, 2]
            best = np.minimum(best, np.maximum(d, 0.0).min(axis=1))
        for vertices in self.polygons:
            best = np.minimum(best, polygon_region_distance(flat, vertices))
        return best.reshape(p.shape[:-1])

    def line_of_sight(self, a: Sequence[float], b: Sequence[float]) -> bool:
        """Supercover line of sight between two ``[north, east]`` points in m (paper §3.3, Nash et al. 2007).

        True when both points are in the map and every cell whose closed square the segment touches is free:
        a segment that clips a cell corner, runs along a cell edge or passes exactly through a grid corner
        counts as touching those cells. With the inflation rule of :meth:`from_obstacles`, a clear segment
        keeps at least ``safety_margin`` from every obstacle.
        """
        if not (bool(self.in_map(a)) and bool(self.in_map(b))):
            return False
        res = self.resolution
        return line_of_sight_cells(self.los_tables, self.shape, a[0] / res, a[1] / res, b[0] / res, b[1] / res)

    @functools.cached_property
    def los_tables(self) -> tuple[list[int], list[int], list[int]]:
        """Counting tables for :func:`line_of_sight_cells`, as flat Python lists (built once per grid).

        ``(area, rows, cols)``: the summed-area table of ``blocked`` (shape (n_rows+2, n_cols+2), so a box
        count is 4 look-ups), and the row-wise and column-wise running counts (each row n+2 long), so a run of
        cells in one row or column is 2 look-ups. The extra last entry on each axis is a virtual free cell
        past the edge, which lets a segment lying on the map boundary need no clamping.
        """
        b = self.blocked.astype(np.int64)
        n_rows, n_cols = b.shape
        area = np.zeros((n_rows + 2, n_cols + 2), np.int64)
        area[1:-1, 1:-1] = b.cumsum(axis=0).cumsum(axis=1)
        area[-1], area[:, -1] = area[-2], area[:, -2]
        rows = np.zeros((n_rows, n_cols + 2), np.int64)
        cols = np.zeros((n_cols, n_rows + 2), np.int64)
        rows[:, 1:-1], cols[:, 1:-1] = b.cumsum(axis=1), b.T.cumsum(axis=1)
        rows[:, -1], cols[:, -1] = rows[:, -2], cols[:, -2]
        return area.ravel().tolist(), rows.ravel().tolist(), cols.ravel().tolist()


#: Segments whose bounding box spans at most this many cells on each axis are walked, not split.
_LEAF_CELLS = 8


def line_of_sight_cells(
    tables: tuple[list[int], list[int], list[int]], shape: tuple[int, int], r0: float, c0: float, r1: float, c1: float
) -> bool:
    """Supercover line of sight in cell units: are all cells whose closed squares the segment touches free?

    Two exact steps, in pure Python: if the cells under the segment's bounding box hold no blocked cell
    (summed-area table, O(1)) the answer is yes; otherwise a short segment is walked along its shorter axis,
    one run of cells per row (or column) band ``[k, k+1]``, where it spans a minor interval ``[lo, hi]`` and
    touches cells ``ceil(lo) - 1 .. floor(hi)``; a long one is split at its midpoint (the touched set of a
    segment is the union of its halves'). Touching within ``_EPS`` cells counts, so a segment through a grid
    corner checks both cells beside it: no squeezing between diagonal neighbours.

    Args:
        tables: :attr:`OccupancyGrid.los_tables`.
        shape: ``(n_rows, n_cols)``.
        r0, c0, r1, c1: end points in cell units (``north/res``, ``east/res``), within ``[0, n]``.

    Returns:
        True when every touched cell is free.
    """
    area, rows, cols = tables
    n_rows, n_cols = shape
    width, eps = n_cols + 2, _EPS
    stack = [(r0, c0, r1, c1)]
    while stack:
        r0, c0, r1, c1 = stack.pop()
        lo_r, hi_r = (r0, r1) if r0 <= r1 else (r1, r0)
        lo_c, hi_c = (c0, c1) if c0 <= c1 else (c1, c0)
        i0, i1, j0, j1 = int(lo_r - eps), int(hi_r + eps) + 1, int(lo_c - eps), int(hi_c + eps) + 1
        if area[i1 * width + j1] - area[i0 * width + j1] - area[i1 * width + j0] + area[i0 * width + j0] == 0:
            continue
        if i1 - i0 <= _LEAF_CELLS and j1 - j0 <= _LEAF_CELLS:
            if hi_r - lo_r <= hi_c - lo_c:
                clear = _runs_clear(rows, n_rows, n_cols, r0, c0, r1, c1)
            else:
                clear = _runs_clear(cols, n_cols, n_rows, c0, r0, c1, r1)
            if not clear:
                return False
            continue
        rm, cm = 0.5 * (r0 + r1), 0.5 * (c0 + c1)
        stack.append((rm, cm, r1, c1))
        stack.append((r0, c0, rm, cm))
    return True


def _runs_clear(prefix: list[int], n_major: int, n_minor: int, a0: float, b0: float, a1: float, b1: float) -> bool:
    """Core of :func:`line_of_sight_cells`: walk major index ``a``, check the run of minor cells in each band.

    Coordinates are >= 0, so ``int`` is ``floor`` and ``int(lo - eps)`` is ``ceil(lo - eps) - 1``, the lowest
    cell whose closed square reaches ``lo`` (the low neighbour too when ``lo`` is on a grid line). ``prefix`` rows (see
    :attr:`OccupancyGrid.los_tables`) carry one extra entry, so a run may end one cell beyond the grid edge (a
    segment on the map boundary) without a clamp.
    """
    if a0 > a1:
        a0, b0, a1, b1 = a1, b1, a0, b0
    eps = _EPS
    stride = n_minor + 2
    k = math.ceil(a0 - eps) - 1
    if k < 0:
        k = 0
    k_last = int(a1 + eps)
    if k_last > n_major - 1:
        k_last = n_major - 1
    da = a1 - a0
    if da == 0.0:  # along the minor axis: the same run in the one or two bands it touches
        lo, hi = (b0, b1) if b0 <= b1 else (b1, b0)
        j_lo, j_hi = int(lo - eps), int(hi + eps) + 1
        return all(prefix[kk * stride + j_hi] == prefix[kk * stride + j_lo] for kk in range(k, k_last + 1))
    slope = (b1 - b0) / da
    rising = slope >= 0.0
    b_enter = b0
    b_exit = b0 + (k + 1 - a0) * slope
    while True:
        if k == k_last:
            b_exit = b1
        if rising:
            j_lo, j_hi = int(b_enter - eps), int(b_exit + eps) + 1
        else:
            j_lo, j_hi = int(b_exit - eps), int(b_enter + eps) + 1
        base = k * stride
        if prefix[base + j_hi] != prefix[base + j_lo]:
            return False
        if k == k_last:
            return True
        k += 1
        b_enter = b_exit
        b_exit += slope


def _grid_shape(map_size: tuple[float, float], resolution: float) -> tuple[int, int]:
    """``(n_rows, n_cols)`` for a map ``(H, W)`` in m; ValueError unless it is a whole number of cells, at most
    :data:`MAX_GRID_CELLS` of them."""
    if len(map_size) != 2:
        raise ValueError(f"map_size must be (H, W) in m, got {map_size!r}")
    counts = []
    for name, size in zip(("H (north extent)", "W (east extent)"), map_size):
        n = size / resolution
        if math.isfinite(size) and size > 0.0 and not n <= MAX_GRID_CELLS:  # also n = inf: checked before round()
            counts.append(n)
            continue
        if not (math.isfinite(size) and size > 0.0) or abs(n - round(n)) > 1e-6 * max(1.0, n) or round(n) < 1:
            raise ValueError(
                f"map_size {name} = {size!r} m must be a positive whole number of cells of resolution "
                f"{resolution} m (got {n:.4g} cells); pick a resolution that divides the map size"
            )
        counts.append(int(round(n)))
    if not counts[0] * counts[1] <= MAX_GRID_CELLS:
        raise ValueError(
            f"map_size {map_size[0]:g} × {map_size[1]:g} m at {resolution:g} m cells is {counts[0] * counts[1]:.4g} "
            f"cells, more than the limit of {MAX_GRID_CELLS:,}; use a coarser resolution or a smaller map"
        )
    return counts[0], counts[1]


def _window(lo: float, hi: float, res: float, n: int) -> slice:
    """Cells whose squares may meet the interval [lo, hi] m along one axis, as a slice clipped to [0, n)."""
    start = min(max(0, math.floor(lo / res) - 1), n)
    return slice(start, max(start, min(n, math.ceil(hi / res) + 1)))  # empty, never negative, when off the map


def _box_gap(coord: float, idx: np.ndarray, res: float) -> np.ndarray:
    """Distance in m along one axis from a coordinate to each cell interval ``[idx·res, (idx+1)·res]``."""
    return np.maximum(np.abs(coord - (idx + 0.5) * res) - 0.5 * res, 0.0)


def _stamp_disk(blocked: np.ndarray, north: float, east: float, radius: float, res: float) -> None:
    """Block every cell whose square meets the closed disk (north, east, radius), in place (exact)."""
    rows = _window(north - radius, north + radius, res, blocked.shape[0])
    cols = _window(east - radius, east + radius, res, blocked.shape[1])
    dn = _box_gap(north, np.arange(rows.start, rows.stop), res)[:, None]
    de = _box_gap(east, np.arange(cols.start, cols.stop), res)[None, :]
    blocked[rows, cols] |= dn * dn + de * de <= radius * radius


def _stamp_polygon(blocked: np.ndarray, vertices: np.ndarray, margin: float, res: float) -> None:
    """Block every cell whose square comes within ``margin`` m of the polygon region, in place (exact).

    A square meets the inflated polygon iff (a) one of its corners is within ``margin`` of the polygon,
    (b) it is within ``margin`` of a polygon vertex, or (c) a polygon edge passes through it — the closest
    points of two disjoint polygons lie on a vertex of one of them.
    """
    n_rows, n_cols = blocked.shape
    rows = _window(vertices[:, 0].min() - margin, vertices[:, 0].max() + margin, res, n_rows)
    cols = _window(vertices[:, 1].min() - margin, vertices[:, 1].max() + margin, res, n_cols)
    corner_n = np.arange(rows.start, rows.stop + 1) * res
    corner_e = np.arange(cols.start, cols.stop + 1) * res
    cn, ce = np.meshgrid(corner_n, corner_e, indexing="ij")
    near = (polygon_region_distance(np.stack([cn.ravel(), ce.ravel()], -1), vertices) <= margin).reshape(cn.shape)
    blocked[rows, cols] |= near[:-1, :-1] | near[1:, :-1] | near[:-1, 1:] | near[1:, 1:]  # (a)
    for north, east in vertices:  # (b): a loop over vertices, each stamp vectorized
        _stamp_disk(blocked, north, east, margin, res)
    for a, b in zip(vertices, np.roll(vertices, -1, axis=0)):  # (c)
        cells = supercover_cells(a / res, b / res)
        ok = (cells[:, 0] >= 0) & (cells[:, 0] < n_rows) & (cells[:, 1] >= 0) & (cells[:, 1] < n_cols)
        blocked[cells[ok, 0], cells[ok, 1]] = True
