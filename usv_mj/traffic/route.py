"""Route following of traffic vessels: line-of-sight (LOS) guidance along planned waypoints, batched over (B, V).

A route is a polyline w_0 .. w_{n-1} of [north, east] waypoints (m) from the vessel's start, planned on the chart
(:func:`usv_mj.scenarios.routes.plan_route`). Each control step :meth:`Routes.guide` gives every routed vessel

* the **route course** χ_p of its active leg w_{k-1} -> w_k (rad, clockwise from north): what the behaviours
  treat as the vessel's nominal course (:attr:`usv_mj.traffic.behaviors.TrafficBehavior.course`); and
* the **LOS course** χ_d = χ_p - atan(e / Δ) (Fossen 2021, "Handbook of Marine Craft Hydrodynamics and Motion
  Control", 2nd ed., §12.4.2, lookahead-based steering), with e the cross-track error (m, positive to starboard
  of the leg) and Δ = ``lookahead_lengths`` hull lengths: it steers the vessel back onto its route after it has
  been pushed off (current, wind, a give-way alteration it has finished).

The leg switches to the next one once the along-track distance to w_k is below ``acceptance_lengths`` hull
lengths (Fossen's circle of acceptance, measured along the leg so that a vessel far off track still switches).
On its last leg a vessel slows to U · min(1, |w_{n-1} - p| / (``arrival_lengths`` L)) and, once past the last
waypoint, heads for it: it stops there and holds the point against the current. A route that leaves the chart
ends one map size beyond its edge.

**Handing control back.** :class:`usv_mj.traffic.TrafficController` feeds the route course to the behaviour
each step. A behaviour that follows its route commands exactly that course (a compliant vessel not giving way, an
aggressive vessel holding on, a hostile manoeuvre that has ended); there the controller replaces it by the LOS
course and applies the arrival slow-down. Any other command (a give-way alteration, an erratic offset, a
closing or swerve) is the behaviour's own and passes unchanged. So a behaviour resumes its route by commanding
the route course again, and the vessel then returns onto its track.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from usv_mj.jit import njit
from usv_mj.validation import check_range


@dataclasses.dataclass(frozen=True)
class RouteConfig:
    """LOS route following (module docstring); distances in hull lengths L."""

    lookahead_lengths: float = 3.0
    """LOS look-ahead distance Δ (L). Allowed (0, 50]."""
    acceptance_lengths: float = 2.0
    """Switch to the next leg this far (L, along track) before its waypoint. Allowed [0, 50]."""
    arrival_lengths: float = 3.0
    """Slow down linearly within this distance (L) of the last waypoint. Allowed (0, 50]."""

    def __post_init__(self) -> None:
        check_range("RouteConfig", "lookahead_lengths", self.lookahead_lengths, 0, 50, low_open=True)
        check_range("RouteConfig", "acceptance_lengths", self.acceptance_lengths, 0, 50)
        check_range("RouteConfig", "arrival_lengths", self.arrival_lengths, 0, 50, low_open=True)


class Routes:
    """The routes of (B, V) vessel slots, padded to (B, V, R, 2), and each slot's active leg.

    Attributes:
        waypoints: [north, east] (m), (B, V, R, 2); count: waypoints of each route (0: no route), (B, V).
        leg: Index of the waypoint each routed vessel is heading for (1 .. count-1), (B, V).
        course, los_course: The route course and the LOS course (rad) of the last :meth:`guide`, (B, V).
        speed_scale: The arrival slow-down factor of the last :meth:`guide`, (B, V).
    """

    def __init__(self, shape: tuple[int, int], config: RouteConfig | None = None):
        self.config = config or RouteConfig()
        self.waypoints = np.zeros((*shape, 2, 2))
        self.count, self.leg = np.zeros(shape, np.int64), np.ones(shape, np.int64)
        self.course, self.los_course, self.speed_scale = np.zeros(shape), np.zeros(shape), np.ones(shape)

    @property
    def routed(self) -> np.ndarray:
        """Which slots have a route (at least two waypoints), (B, V) bool."""
        return self.count >= 2

    def set(self, ids, routes) -> None:
        """New routes for the sims ``ids``: ``routes[k][j]`` is slot j's waypoints ((n, 2) m, n >= 2) in sim
        ``ids[k]``, or None / empty for no route (the vessel holds its course); slots past ``len(routes[k])`` get
        none."""
        ids = np.asarray(ids, np.int64).reshape(-1)
        longest = max([len(r) for sim in routes for r in sim if r is not None] + [2])
        if longest > self.waypoints.shape[2]:  # rare: grow the padding
            grown = np.zeros((*self.count.shape, longest, 2))
            grown[:, :, :self.waypoints.shape[2]] = self.waypoints
            self.waypoints = grown
        self.count[ids], self.leg[ids] = 0, 1
        for i, sim in zip(ids, routes):
            for j, route in enumerate(sim):
                if route is None or len(route) == 0:
                    continue
                points = np.asarray(route, float).reshape(-1, 2)
                if len(points) < 2 or not np.isfinite(points).all():
                    raise ValueError(f"Routes.set: the route of sim {i} slot {j} needs >= 2 finite [north, east] "
                                     f"waypoints (m), got {points.tolist()!r}")
                self.waypoints[i, j, :len(points)] = points
                self.waypoints[i, j, len(points):] = points[-1]
                self.count[i, j] = len(points)

    def guide(self, eta: np.ndarray, length: np.ndarray) -> None:
        """Advance the legs and compute :attr:`course`, :attr:`los_course` and :attr:`speed_scale` from the poses
        ``eta`` (B, V, 3) (m, m, rad) and hull lengths (m, (B, V)); slots without a route keep course 0, scale 1."""
        c = self.config
        _guide(self.waypoints, self.count, self.leg, np.ascontiguousarray(eta), np.ascontiguousarray(length, float),
               c.lookahead_lengths, c.acceptance_lengths, c.arrival_lengths, self.course, self.los_course,
               self.speed_scale)


@njit
def _guide(waypoints, count, leg, eta, length, lookahead, acceptance, arrival, course, los_course, speed_scale):
    """:meth:`Routes.guide` of every (sim, slot)."""
    for b in range(count.shape[0]):
        for j in range(count.shape[1]):
            n = count[b, j]
            if n < 2:
                course[b, j], los_course[b, j], speed_scale[b, j] = 0.0, 0.0, 1.0
                continue
            north, east, size = eta[b, j, 0], eta[b, j, 1], length[b, j]
            k = min(max(leg[b, j], 1), n - 1)
            while True:
                a_n, a_e = waypoints[b, j, k - 1, 0], waypoints[b, j, k - 1, 1]
                d_n, d_e = waypoints[b, j, k, 0] - a_n, waypoints[b, j, k, 1] - a_e
                span = math.sqrt(d_n * d_n + d_e * d_e)
                along = ((north - a_n) * d_n + (east - a_e) * d_e) / span if span > 0.0 else 0.0
                if k < n - 1 and along >= span - acceptance * size:
                    k += 1
                    continue
                break
            leg[b, j] = k
            chi = math.atan2(d_e, d_n)
            to_n, to_e = waypoints[b, j, k, 0] - north, waypoints[b, j, k, 1] - east
            course[b, j] = chi
            if k == n - 1 and along >= span:  # past the last waypoint: hold it
                los_course[b, j] = math.atan2(to_e, to_n)
            else:
                cross = -(north - a_n) * math.sin(chi) + (east - a_e) * math.cos(chi)  # > 0: starboard of the leg
                los_course[b, j] = chi - math.atan(cross / (lookahead * size))
            speed_scale[b, j] = min(1.0, math.sqrt(to_n * to_n + to_e * to_e) / (arrival * size)) if k == n - 1 else 1.0
