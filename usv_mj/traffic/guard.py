"""The chart look-ahead of traffic vessels: clearance bounds from a signed distance field, and the course guard.

**Clearance field.** :class:`ChartField` holds, for one sim's chart, a grid of square cells of ``resolution`` m
whose cell (r, c) covers north in [o_n + r res, o_n + (r+1) res], east likewise from o_e; ``values[r, c]`` is the
signed distance d (m, negative inside) from the cell's centre to the nearest obstacle (circle, polygon, coast band),
exact where |d| is below the field's exact range and a lower bound of it elsewhere
(:func:`usv_mj.tasks.chart.chart_field` builds it). The signed distance to a set is 1-Lipschitz, so for any point p
and any cell centre q, d(p) >= values(q) - |p - q|; and since every obstacle lies inside the box ``extent``, the
clearance max(d(p), 0) >= dist(p, extent). :func:`clearance_bound` is the larger of the two with q the centre of
p's cell (of the nearest cell, off the grid): a lower bound on the clearance (m; <= 0: possibly inside an
obstacle) that never over-estimates it and, near the obstacles, is within 2 |p - q| <= sqrt(2) res of it.

**Course guard** (:class:`CourseGuard`). A traffic vessel keeps clear of the chart with its own look-ahead: the
desired course χ is *clear* when the path the vessel would sail to follow it — a turn of radius ``turn_radius``
(in hull lengths L) from its present heading onto χ, then D = max(k_L L, U T) straight on (U the desired speed,
T ``horizon_s``) — keeps a clearance bound of at least r = f · h + res / 4 (h the hull's half diagonal, so a hull
centred on the path cannot touch the obstacle; res / 4 covers the gaps between probes half a cell apart). The
path is probed by sphere tracing (:func:`_clear_run`), so open water costs one or two look-ups. Otherwise the
vessel gives up the behaviour's course for its route: it takes the clear course nearest to the route's LOS course
χ_r (:mod:`usv_mj.traffic.route`; χ for a vessel without a route), trying χ_r ± k Δχ (starboard first at each k,
up to 180°). A greedy search around χ would lead a vessel whose behaviour keeps pointing at the shore (an erratic
walk, a pursuit across an island) into pockets it cannot turn out of; the route is water planned for its hull.
When no course is clear (land already within reach of every turn), the course whose path stays clear the
longest, or, when none stays clear for two hull lengths, the one whose first two hull lengths keep the largest
clearance bound (the most open way out), at ``fallback_speed`` × U, but never below ``steerage_factor`` times
the drift speed |w| (nor above U).

**Current.** The paths are sailed through moving water: with the water's velocity over ground w at the vessel
(current and wave drift) and the desired speed U, the point s metres along the path through the water lies at
p(s) + w s / U over ground (constant w over the look-ahead: the velocity over ground is the velocity through the
water plus the current's, Fossen 2021, §10.3). A slow vessel in a strong set (0.5-1 m/s on a 1-2 m/s hull)
would otherwise hold a course that is clear in still water while the current carries it onto the bank, and
halving its speed in the fallback would only hand it over to the current.

The guard changes no course that is clear, so behaviours keep violating COLREGs towards other vessels as they
please: it only refuses to run aground.

Routes are planned (:mod:`usv_mj.scenarios.routes`) on the occupancy grid inflated by :func:`route_margin`,
which exceeds r by enough that a vessel on its route finds its route course clear.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from usv_mj.geometry import wrap_angle
from usv_mj.jit import njit, njit_inline
from usv_mj.validation import check_range

#: Probes per grid cell along a look-ahead.
PROBES_PER_CELL = 2


@dataclasses.dataclass(frozen=True)
class GuardConfig:
    """The traffic course guard (module docstring)."""

    horizon_s: float = 15.0
    """Look-ahead time T (s): the look-ahead distance is the desired speed times this. Allowed (0, 300]."""
    min_lengths: float = 4.0
    """Shortest look-ahead, in hull lengths. Allowed [0, 50]."""
    clearance_factor: float = 1.0
    """Required clearance of every probe, in hull half diagonals (1: the hull cannot touch). Allowed [1, 10]."""
    step_deg: float = 10.0
    """Course step Δχ of the search for a clear course (deg). Allowed (0, 90]."""
    fallback_speed: float = 0.5
    """Speed, as a fraction of the desired one, when no course is clear. Allowed [0, 1]."""
    steerage_factor: float = 2.0
    """When the guard slows a vessel (no clear course), its speed through the water stays at least this many
    times the drift of the water (current and wave drift), and never above the desired speed: a vessel slowed
    below the current's speed is set onto the land it turned from. Allowed [0, 10]."""
    period_steps: int = 5
    """A vessel's course is re-evaluated every this many control steps and its correction held in between
    (:class:`CourseGuard`). Allowed [1, 100]."""
    turn_radius_lengths: float = 2.0
    """Turning radius of the look-ahead path, in hull lengths: the turning trials of docs/physics.md give 3.7 L
    for every Froude-scaled hull at δ = 0.3 (2.9 L for ``heavy``); the autopilot turns at its full |δ| = 1 for a
    heading error above 14°, tighter. Allowed [0, 20]."""

    def __post_init__(self) -> None:
        check_range("GuardConfig", "horizon_s", self.horizon_s, 0, 300, low_open=True, unit="s")
        check_range("GuardConfig", "min_lengths", self.min_lengths, 0, 50)
        check_range("GuardConfig", "clearance_factor", self.clearance_factor, 1, 10)
        check_range("GuardConfig", "step_deg", self.step_deg, 0, 90, low_open=True, unit="deg")
        check_range("GuardConfig", "fallback_speed", self.fallback_speed, 0, 1)
        check_range("GuardConfig", "turn_radius_lengths", self.turn_radius_lengths, 0, 20)
        check_range("GuardConfig", "period_steps", self.period_steps, 1, 100, integer=True)
        check_range("GuardConfig", "steerage_factor", self.steerage_factor, 0, 10)


def route_margin(length: float, resolution: float) -> float:
    """Inflation (m) of the grid a traffic route of a hull of ``length`` m is planned on (cells of ``resolution``
    m): the hull length (the rule of the ego's plan), and at least the guard's clearance of a hull no wider than
    long (half diagonal <= L / sqrt(2), plus res / 4) plus 1.25 cells, so that along a planned route the clearance
    bound (typically about res / 2, at worst sqrt(2) res below the exact clearance) clears the guard."""
    return max(float(length), float(length) / math.sqrt(2.0) + 1.5 * resolution)


@dataclasses.dataclass(frozen=True, eq=False)
class ChartField:
    """The signed distance field of one sim's chart (module docstring); build with
    :func:`usv_mj.tasks.chart.chart_field`."""

    values: np.ndarray
    """Signed distance (m) at the cell centres, float32 (rows, cols); row <-> north, col <-> east."""
    origin: tuple[float, float]
    """[north, east] (m) of the south-west corner of cell (0, 0)."""
    resolution: float
    """Cell edge (m)."""
    extent: tuple[float, float, float, float]
    """Box (north_min, east_min, north_max, east_max) (m) holding every obstacle; empty (inf, inf, -inf, -inf)
    for a chart without obstacles."""


class ChartArrays:
    """The :class:`ChartField` of each of B sims, padded into one (B, rows, cols) float32 array for the kernels."""

    def __init__(self, num_sims: int):
        self.values = np.full((num_sims, 1, 1), np.inf, np.float32)
        self.shape = np.ones((num_sims, 2), np.int64)
        self.origin, self.resolution = np.zeros((num_sims, 2)), np.ones(num_sims)
        self.extent = np.tile([np.inf, np.inf, -np.inf, -np.inf], (num_sims, 1))

    def set(self, ids, fields) -> None:
        """Put ``fields`` (one :class:`ChartField` per sim of ``ids``) into the rows ``ids``."""
        ids = np.asarray(ids, np.int64).reshape(-1)
        rows = max(f.values.shape[0] for f in fields)
        cols = max(f.values.shape[1] for f in fields)
        if rows > self.values.shape[1] or cols > self.values.shape[2]:  # rare: grow the padding
            grown = np.full((len(self.values), max(rows, self.values.shape[1]), max(cols, self.values.shape[2])),
                            np.inf, np.float32)
            grown[:, :self.values.shape[1], :self.values.shape[2]] = self.values
            self.values = grown
        for i, field in zip(ids, fields):
            r, c = field.values.shape
            self.values[i, :r, :c] = field.values
            self.shape[i] = r, c
            self.origin[i], self.resolution[i], self.extent[i] = field.origin, field.resolution, field.extent

    def bounds(self, eta: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """:func:`clearance_bound` (m) of the positions ``eta[..., :2]`` (B, V, >= 2) where ``mask`` (B, V); +inf
        elsewhere."""
        out = np.empty(mask.shape)
        _bounds(self.values, self.origin, self.resolution, self.shape, self.extent, np.ascontiguousarray(eta),
                np.ascontiguousarray(mask, bool), out)
        return out


@njit_inline
def clearance_bound(values, origin, resolution, shape, extent, b, north, east):
    """Lower bound (m) on the clearance of [north, east] from sim ``b``'s chart (module docstring)."""
    box_n = max(extent[b, 0] - north, 0.0, north - extent[b, 2])
    box_e = max(extent[b, 1] - east, 0.0, east - extent[b, 3])
    box = math.sqrt(box_n * box_n + box_e * box_e)
    if not math.isfinite(box):  # no obstacles
        return math.inf
    res = resolution[b]
    row = min(max(math.floor((north - origin[b, 0]) / res), 0), shape[b, 0] - 1)
    col = min(max(math.floor((east - origin[b, 1]) / res), 0), shape[b, 1] - 1)
    d_n, d_e = north - (origin[b, 0] + (row + 0.5) * res), east - (origin[b, 1] + (col + 0.5) * res)
    return max(values[b, row, col] - math.sqrt(d_n * d_n + d_e * d_e), box)


@njit
def _bounds(values, origin, resolution, shape, extent, eta, mask, out):
    for b in range(mask.shape[0]):
        for j in range(mask.shape[1]):
            out[b, j] = clearance_bound(values, origin, resolution, shape, extent, b, eta[b, j, 0],
                                        eta[b, j, 1]) if mask[b, j] else math.inf


@njit_inline
def _clear_run(values, origin, resolution, shape, extent, b, north, east, heading, course, radius, straight,
               spacing, need, drift_n, drift_e, speed):
    """How far (m, along the path through the water) the look-ahead path from [north, east] stays clear
    (clearance bound >= ``need``): a turn of ``radius`` m from ``heading`` onto ``course`` (rad), then
    ``straight`` m along it, sailed at ``speed`` m/s through water that drifts at [``drift_n``, ``drift_e``] m/s
    (the point s metres on lies s / speed seconds of drift downstream); inf when all of it is. The vessel's own
    position is not probed.

    Sphere tracing: a probe with bound c >= ``need`` clears the next c - need metres of ground track (the bound is
    a lower bound on a 1-Lipschitz distance), i.e. (c - need) / (1 + |drift| / speed) metres of path, so the next
    probe is that far on, at least ``spacing`` m.
    """
    turn = wrap_angle(course - heading)
    side = 1.0 if turn >= 0.0 else -1.0
    arc = radius * abs(turn)
    centre_n, centre_e = north - side * radius * math.sin(heading), east + side * radius * math.cos(heading)
    end_n = centre_n + side * radius * math.sin(heading + side * arc / radius) if arc > 0.0 else north
    end_e = centre_e - side * radius * math.cos(heading + side * arc / radius) if arc > 0.0 else east
    c, s_ = math.cos(course), math.sin(course)
    total, at = arc + straight, spacing
    per_n, per_e = drift_n / speed, drift_e / speed  # drift (m) per metre sailed
    stretch = 1.0 + math.sqrt(per_n * per_n + per_e * per_e)
    while at <= total + 1e-9:
        if at < arc:
            angle = heading + side * at / radius
            p_n, p_e = centre_n + side * radius * math.sin(angle), centre_e - side * radius * math.cos(angle)
        else:
            p_n, p_e = end_n + (at - arc) * c, end_e + (at - arc) * s_
        bound = clearance_bound(values, origin, resolution, shape, extent, b, p_n + at * per_n, p_e + at * per_e)
        if bound < need:
            return at
        at += max((bound - need) / stretch, spacing)
    return math.inf


@njit_inline
def _path_lowest(values, origin, resolution, shape, extent, b, north, east, heading, course, radius, total,
                 spacing, drift_n, drift_e, speed):
    """Smallest clearance bound (m) of probes every ``spacing`` m along the first ``total`` m of the look-ahead
    path of :func:`_clear_run`, drift included (no sphere tracing: every probe counts)."""
    turn = wrap_angle(course - heading)
    side = 1.0 if turn >= 0.0 else -1.0
    arc = radius * abs(turn)
    centre_n, centre_e = north - side * radius * math.sin(heading), east + side * radius * math.cos(heading)
    lowest, at = math.inf, spacing
    while at <= total + 1e-9:
        if at < arc:
            angle = heading + side * at / radius
            p_n, p_e = centre_n + side * radius * math.sin(angle), centre_e - side * radius * math.cos(angle)
        else:
            end = heading + side * arc / radius
            end_n = centre_n + side * radius * math.sin(end) if arc > 0.0 else north
            end_e = centre_e - side * radius * math.cos(end) if arc > 0.0 else east
            p_n, p_e = end_n + (at - arc) * math.cos(course), end_e + (at - arc) * math.sin(course)
        lowest = min(lowest, clearance_bound(values, origin, resolution, shape, extent, b,
                                             p_n + at * drift_n / speed, p_e + at * drift_e / speed))
        at += spacing
    return lowest


@njit
def _guard(values, origin, resolution, shape, extent, eta, mask, length, half_diagonal, params, route_course,
           routed, phase, period, drift, course, speed, turned, held_course, held_factor):
    """:meth:`CourseGuard.__call__` of every (sim, slot) where ``mask``: course (rad) and speed (m/s), (B, V), in
    place; the slots with (phase + slot) % period == 0 are evaluated, the others keep their held correction."""
    horizon, min_lengths, factor, step, fallback, turn_lengths, steerage = (params[0], params[1], params[2],
                                                                            params[3], params[4], params[5],
                                                                            params[6])
    for b in range(mask.shape[0]):
        spacing = resolution[b] / PROBES_PER_CELL
        for j in range(mask.shape[1]):
            if not mask[b, j] or not speed[b, j] > 0.0 or not math.isfinite(extent[b, 0]):
                turned[b, j] = False
                continue
            drift_n, drift_e = drift[b, j, 0], drift[b, j, 1]
            # a slowed vessel keeps steerage way against the drift: at least ``steerage`` times its speed
            floor = min(speed[b, j], steerage * math.sqrt(drift_n * drift_n + drift_e * drift_e))
            if (phase[b] + j) % period != 0:
                if turned[b, j]:
                    course[b, j] = held_course[b, j]
                    speed[b, j] = max(held_factor[b, j] * speed[b, j], floor)
                continue
            turned[b, j], held_factor[b, j] = False, 1.0
            north, east, heading, size = eta[b, j, 0], eta[b, j, 1], eta[b, j, 2], length[b, j]
            straight = max(min_lengths * size, speed[b, j] * horizon)
            radius = turn_lengths * size
            need = factor * half_diagonal[b, j] + 0.5 * spacing
            wanted = course[b, j]
            u = speed[b, j]
            run = _clear_run(values, origin, resolution, shape, extent, b, north, east, heading, wanted, radius,
                             straight, spacing, need, drift_n, drift_e, u)
            if run == math.inf:
                continue
            best, best_course, found, k = run, wanted, False, 0
            centre = route_course[b, j] if routed[b, j] else wanted  # the route is known clear water
            while True:  # turns 0, +1, -1, +2, -2, ... steps from the centre: starboard (clockwise, +) first
                turn = 0.0 if k == 0 else (1.0 if k % 2 == 1 else -1.0) * ((k + 1) // 2) * step
                if abs(turn) > math.pi + 1e-9:
                    break
                k += 1
                if turn == 0.0 and not routed[b, j]:
                    continue  # the wanted course, probed above
                run = _clear_run(values, origin, resolution, shape, extent, b, north, east, heading, centre + turn,
                                 radius, straight, spacing, need, drift_n, drift_e, u)
                if run == math.inf:
                    course[b, j], found, turned[b, j], held_course[b, j] = centre + turn, True, True, centre + turn
                    break
                if run > best:
                    best, best_course = run, centre + turn
            if not found:
                if best < 2.0 * size:  # every path fails within two lengths: the most open turn nearby
                    most = -math.inf
                    for i in range(k):
                        turn = 0.0 if i == 0 else (1.0 if i % 2 == 1 else -1.0) * ((i + 1) // 2) * step
                        lowest = _path_lowest(values, origin, resolution, shape, extent, b, north, east, heading,
                                              centre + turn, radius, 2.0 * size, spacing, drift_n, drift_e,
                                              max(fallback * u, floor))
                        if lowest > most:
                            most, best_course = lowest, centre + turn
                course[b, j], speed[b, j], turned[b, j] = best_course, max(fallback * u, floor), True
                held_course[b, j], held_factor[b, j] = best_course, fallback


class CourseGuard:
    """The course guard (module docstring) of (B, V) vessel slots, with its held corrections.

    A slot is re-evaluated every ``config.period_steps`` control steps, interleaved over the slots (slot j of a
    sim at its steps with (step + j) % period == 0), and holds its last correction (course and speed factor) in
    between: the look-ahead is seconds long, the period a fraction of a second.

    Attributes:
        turned: Slots whose correction is in force, (B, V) bool; held_course (rad), held_factor: the correction.
    """

    def __init__(self, shape: tuple[int, int], config: GuardConfig | None = None):
        self.config = config or GuardConfig()
        c = self.config
        self._params = np.array([c.horizon_s, c.min_lengths, c.clearance_factor, math.radians(c.step_deg),
                                 c.fallback_speed, c.turn_radius_lengths, c.steerage_factor])
        self.turned = np.zeros(shape, bool)
        self.held_course, self.held_factor = np.zeros(shape), np.ones(shape)

    def reset(self, rows) -> None:
        """Forget the corrections of sims ``rows``."""
        self.turned[rows], self.held_course[rows], self.held_factor[rows] = False, 0.0, 1.0

    def __call__(self, chart: ChartArrays, eta: np.ndarray, mask: np.ndarray, length: np.ndarray,
                 beam: np.ndarray, course: np.ndarray, speed: np.ndarray, route_course: np.ndarray,
                 routed: np.ndarray, phase: np.ndarray, drift: np.ndarray | None = None) -> None:
        """Guard the slots ``mask`` (B, V): ``course`` (rad) and ``speed`` (m/s), C-contiguous float64 (B, V), are
        changed in place.

        Args:
            chart: The sims' clearance fields.
            eta: Poses [north, east, ψ] (m, m, rad), (B, V, 3).
            length, beam: Hull dimensions (m), (B, V).
            route_course, routed: The LOS course back onto each vessel's route (rad) and which vessels have one
                (B, V): the search for a clear course starts there.
            phase: Each sim's control steps since its reset, (B,) int.
            drift: Velocity of the water over ground [v_north, v_east] (m/s) at each vessel, (B, V, 2) (current
                and wave drift; None: still water): the look-ahead paths are sailed through it.
        """
        drift = np.zeros((*mask.shape, 2)) if drift is None else np.ascontiguousarray(drift, float)
        _guard(chart.values, chart.origin, chart.resolution, chart.shape, chart.extent, np.ascontiguousarray(eta),
               np.ascontiguousarray(mask, bool), np.ascontiguousarray(length, float), 0.5 * np.hypot(length, beam),
               self._params, np.ascontiguousarray(route_course, float), np.ascontiguousarray(routed, bool),
               np.ascontiguousarray(phase, np.int64), int(self.config.period_steps), drift, course, speed, self.turned,
               self.held_course, self.held_factor)
