"""Traffic placement by intercept and back-propagation, and the kinematic sanity check (Algorithm 5 steps 3-4).

**Placement model.** The ego follows the reference path at its nominal speed ``v_e`` (0.7 × max speed), so it
reaches arc length ``s`` at ``T = s / v_e``. For one traffic vessel of speed ``v_t`` and encounter type ``k``:

1. Draw the lead time ``tau`` (the TCPA at encounter onset) from the tier's range (below 60 s, Table 4) and the
   course offset ``d`` from the ego's course by type: head-on ``pi + U(-5°, 5°)``; crossing ``±U(60°, 130°)``
   (sign 50/50: from starboard, give-way, or from port, stand-on); overtaking ``U(-10°, 10°)`` with the vessel
   slower than ``0.75 v_e`` (the ego overtakes it: a faster vessel overtaking the ego would have to start
   behind the ego's start, which lies on the map edge).
2. For every candidate intercept arc length ``s`` on a 5 m grid (scaled) along the path, with the intercept
   ``I = P(s)`` on leg ``j`` of course ``c_e``: require that the onset point ``s - v_e tau`` lies on the same leg
   (so the ego moves in a straight line from onset to CPA) and is >= 0. The vessel steers ``c_t = c_e + d``;
   with ``u_t`` its unit course and ``v_rel = v_t u_t - v_e u_e``, it must be at ``Q = I + m n_rel`` at time
   ``T`` (``n_rel`` ⟂ ``v_rel``; ``m`` is the designed miss distance, 0 for a collision course), so it starts
   at ``S = Q - v_t T u_t``. Holding course and speed, the relative position at onset ``T - tau`` is
   ``(Q - I) - tau v_rel``, whence exactly **TCPA = tau < 60 s and DCPA = m** at onset (checked in the tests with
   :func:`usv_mj.colregs.cpa`).
3. Keep candidates whose start is inside the map (by a vessel length), >= ``min_start_distance`` (Table 4:
   150 m) from the ego start, in a free cell of the vessel's own route grid
   (:func:`~usv_mj.scenarios.routes.route_grid`) and at least a vessel length from every obstacle
   (:class:`Clearance`), clear of every vessel already placed for the 1 s of the sanity check, and whose straight
   track ``S → Q`` has line of sight on the route grid (it keeps the vessel's route margin from land); take the
   first such candidate in a random order (a uniform pick among them). The costly tests run on chunks of 16
   candidates of that order, so an open-water map rarely needs more than one chunk;
   after 8 failed sight-line tests the try gives up.

The generator (:func:`usv_mj.scenarios.generator.generate`) keeps each vessel's encounter type and makes up to
:data:`MAX_ATTEMPTS` tries: the first 6 keep the drawn speed (Table 4) and shrink the lead-time range linearly to
its low end (a shorter lead needs a shorter back-propagation, which fits a small map), the last 2 redraw the
speed; a vessel that still does not fit is dropped. In open water nearly every vessel fits; in a port channel a
crossing vessel rarely does (its start would be on land), so dropped crossings tilt the realised ratio there
(``bench/scenarios.py`` reports it per distribution).

Every placed vessel then gets a route on the chart (:mod:`usv_mj.scenarios.routes`).

**Sanity check** (Algorithm 5 step 4). Kinematic, not a MuJoCo rollout: every vessel (ego included) moves at
constant velocity for 10 control steps of 0.1 s; the scenario is rejected if any pair comes closer than the sum
of their half-lengths, or any vessel comes within half its length of an obstacle.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from usv_mj.geometry import point_segment_distance, wrap_pi
from usv_mj.planning import OccupancyGrid
from usv_mj.scenarios.routes import route_grid
from usv_mj.traffic.guard import route_margin

MAX_ATTEMPTS = 8
#: Candidates per batch of the costly tests, and sight-line tests per try.
CHUNK, MAX_SIGHT_CHECKS = 16, 8
#: Overtaken vessels are slower than this fraction of the ego's nominal speed.
OVERTAKING_SPEED_FRACTION = 0.75
SANITY_STEPS, SANITY_DT = 10, 0.1
HEAD_ON_HALF_SPREAD = math.radians(5.0)
CROSSING_RANGE = (math.radians(60.0), math.radians(130.0))
OVERTAKING_HALF_SPREAD = math.radians(10.0)


class PathGeometry:
    """Arc-length parametrisation of a polyline of ``[north, east]`` waypoints (m)."""

    def __init__(self, waypoints: np.ndarray):
        self.waypoints = np.asarray(waypoints, float)
        legs = np.diff(self.waypoints, axis=0)
        self.lengths = np.linalg.norm(legs, axis=1)
        self.units = legs / np.maximum(self.lengths, 1e-12)[:, None]
        self.headings = np.arctan2(self.units[:, 1], self.units[:, 0])
        self.cum = np.concatenate([[0.0], np.cumsum(self.lengths)])
        self.length = float(self.cum[-1])

    def leg(self, s: np.ndarray) -> np.ndarray:
        """Leg index holding arc length ``s`` (right-continuous at waypoints)."""
        return np.clip(np.searchsorted(self.cum, s, side="right") - 1, 0, len(self.lengths) - 1)

    def point(self, s: np.ndarray) -> np.ndarray:
        """``[north, east]`` at arc length ``s`` (m), shape ``(..., 2)``."""
        s = np.clip(np.asarray(s, float), 0.0, self.length)
        j = self.leg(s)
        return self.waypoints[j] + (s - self.cum[j])[..., None] * self.units[j]

    @functools.lru_cache(maxsize=4)
    def candidates(self, step: float) -> tuple[np.ndarray, ...]:
        """Candidate intercepts every ``step`` m: arc length, leg start, point, leg unit vector and course."""
        s = np.arange(step, self.length - step, step)
        j = self.leg(s)
        return s, self.cum[j], self.point(s), self.units[j], self.headings[j]


@dataclasses.dataclass(frozen=True)
class Placement:
    """One placed traffic vessel (see the module docstring for the symbols)."""

    encounter: str
    speed: float
    position: np.ndarray
    heading: float
    intercept: np.ndarray
    intercept_time_s: float
    onset_time_s: float
    miss_distance: float


class Fleet:
    """The vessels placed so far, for the pairwise 1 s clearance test: positions, velocities, half-lengths."""

    def __init__(self) -> None:
        self.positions, self.velocities, self.half_lengths = np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0)

    def add(self, position: np.ndarray, velocity: np.ndarray, half_length: float) -> None:
        self.positions = np.vstack([self.positions, np.asarray(position, float)[None]])
        self.velocities = np.vstack([self.velocities, np.asarray(velocity, float)[None]])
        self.half_lengths = np.append(self.half_lengths, float(half_length))

    def clear_of(self, starts: np.ndarray, velocities: np.ndarray, half_length: float) -> np.ndarray:
        """Which candidates (starts and velocities, each (C, 2)) stay clear of every vessel for the sanity window.

        Relative motion is linear, so the closest approach within ``[0, T]`` is at the clipped relative TCPA.
        """
        if not len(self.positions):
            return np.ones(len(starts), bool)
        rel0 = starts[:, None, :] - self.positions[None]  # (C, P, 2)
        rel_v = velocities[:, None, :] - self.velocities[None]
        vv = np.maximum((rel_v * rel_v).sum(-1), 1e-12)
        t = np.clip(-(rel0 * rel_v).sum(-1) / vv, 0.0, SANITY_STEPS * SANITY_DT)
        gap = np.linalg.norm(rel0 + rel_v * t[..., None], axis=-1)
        return (gap > self.half_lengths[None] + half_length).all(axis=1)


class Clearance:
    """Fast obstacle clearance of candidate starts: exact distance (m) for points in free grid cells, 0 otherwise.

    A point in a free cell of the inflated grid is farther than the safety margin from every obstacle, hence
    outside every polygon, so its distance is the smallest distance to a circle or to any polygon edge — one
    vectorized call over all edges. Points in blocked cells count as touching (0): traffic must start in free
    water of the ego's planning grid.
    """

    def __init__(self, grid: OccupancyGrid):
        self.grid = grid
        self.circles = grid.circles
        edges = [(p, np.roll(p, -1, axis=0)) for p in grid.polygons]
        self.edge_a = np.concatenate([a for a, _ in edges]) if edges else np.zeros((0, 2))
        self.edge_b = np.concatenate([b for _, b in edges]) if edges else np.zeros((0, 2))

    def free(self, points: np.ndarray) -> np.ndarray:
        """Whether each ``[north, east]`` point (m, (P, 2)) lies in a free cell (one look-up each)."""
        cells = self.grid.cell_of(np.asarray(points, float).reshape(-1, 2))
        return ~self.grid.blocked[cells[:, 0], cells[:, 1]]

    def __call__(self, points: np.ndarray) -> np.ndarray:
        points = np.asarray(points, float).reshape(-1, 2)
        out = np.where(self.free(points), np.inf, 0.0)
        free = np.flatnonzero(out > 0.0)
        if free.size and len(self.circles):
            d = np.linalg.norm(points[free, None, :] - self.circles[None, :, :2], axis=-1) - self.circles[None, :, 2]
            out[free] = np.minimum(out[free], d.min(axis=1))
        if free.size and len(self.edge_a):
            out[free] = np.minimum(out[free], point_segment_distance(points[free], self.edge_a, self.edge_b).min(1))
        return out


def course_offset(rng: np.random.Generator, encounter: str) -> float:
    """Traffic course minus ego course (rad) for an encounter type (step 1 of the module docstring)."""
    if encounter == "head_on":
        return math.pi + rng.uniform(-HEAD_ON_HALF_SPREAD, HEAD_ON_HALF_SPREAD)
    if encounter == "crossing":
        return (1.0 if rng.random() < 0.5 else -1.0) * rng.uniform(*CROSSING_RANGE)
    return rng.uniform(-OVERTAKING_HALF_SPREAD, OVERTAKING_HALF_SPREAD)


def place_vessel(
    rng: np.random.Generator,
    path: PathGeometry,
    grid: OccupancyGrid,
    clearance: Clearance,
    fleet: Fleet,
    *,
    encounter: str,
    speed: float,
    ego_speed: float,
    lead_time: float,
    length: float,
    min_start_distance: float,
    step: float,
    offset: float | None = None,
    miss_distance: float = 0.0,
) -> Placement | None:
    """One placement try (steps 1-3 of the module docstring); None if no candidate intercept works.

    Args:
        speed: traffic speed, m/s.
        ego_speed: the ego's nominal speed, m/s.
        lead_time: TCPA at encounter onset, s.
        length: the traffic vessel's length, m.
        min_start_distance: smallest distance to the ego start, m.
        step: spacing of candidate intercepts along the path, m.
        offset: course offset (rad); drawn for ``encounter`` when None.
        miss_distance: designed DCPA, m.
    """
    d = course_offset(rng, encounter) if offset is None else offset
    s, leg_start, intercept, u_e, ego_course = path.candidates(step)
    s_on = s - ego_speed * lead_time
    ok = (s_on >= leg_start + 1e-3) & (s_on >= 0.0)
    if not ok.any():
        return None
    s, intercept, u_e, course = s[ok], intercept[ok], u_e[ok], ego_course[ok] + d
    u_t = np.stack([np.cos(course), np.sin(course)], -1)
    v_rel = speed * u_t - ego_speed * u_e
    n_rel = np.stack([-v_rel[:, 1], v_rel[:, 0]], -1) / np.maximum(np.linalg.norm(v_rel, axis=1), 1e-9)[:, None]
    q = intercept + miss_distance * n_rel
    t_cpa = s / ego_speed
    start = q - (speed * t_cpa)[:, None] * u_t
    h, w = grid.map_size
    inside = ((start[:, 0] >= length) & (start[:, 0] <= h - length) & (start[:, 1] >= length)
              & (start[:, 1] <= w - length))
    far = np.linalg.norm(start - path.waypoints[0], axis=1) >= min_start_distance
    keep = inside & far
    own = route_grid(grid, route_margin(length, grid.resolution))
    cells = own.cell_of(start[keep])
    keep[keep] = ~own.blocked[cells[:, 0], cells[:, 1]]
    order = rng.permutation(np.flatnonzero(keep))
    sight_checks = 0
    for chunk in np.array_split(order, max(1, -(-order.size // CHUNK))):
        if chunk.size == 0:
            break
        ok = clearance(start[chunk]) >= length
        ok &= fleet.clear_of(start[chunk], speed * u_t[chunk], 0.5 * length)
        for i in chunk[ok]:
            if own.line_of_sight(start[i], q[i]):
                return Placement(encounter, float(speed), start[i], float(wrap_pi(course[i])), intercept[i],
                                 float(t_cpa[i]), float(t_cpa[i] - lead_time), float(miss_distance))
            sight_checks += 1
            if sight_checks >= MAX_SIGHT_CHECKS:
                return None
    return None


def sanity_check(positions: np.ndarray, velocities: np.ndarray, lengths: np.ndarray, grid: OccupancyGrid) -> bool:
    """Algorithm 5 step 4, kinematic: True when no immediate collision (see the module docstring).

    Args:
        positions: ``[north, east]`` of every vessel (ego first), (V, 2) m.
        velocities: NED velocities, (V, 2) m/s.
        lengths: hull lengths, (V,) m.
        grid: the static map (its exact obstacle geometry is used).
    """
    t = np.arange(SANITY_STEPS + 1) * SANITY_DT
    traj = positions[None] + t[:, None, None] * velocities[None]  # (K, V, 2)
    half = 0.5 * np.asarray(lengths, float)
    if (grid.distance_to_obstacles(traj) < half[None]).any():
        return False
    if len(positions) < 2:
        return True
    gap = np.linalg.norm(traj[:, :, None, :] - traj[:, None, :, :], axis=-1)  # (K, V, V)
    limit = half[:, None] + half[None, :]
    np.fill_diagonal(limit, -1.0)
    return not (gap < limit[None]).any()

