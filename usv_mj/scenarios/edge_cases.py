"""The edge-case suite (paper §5.6, Table 11): four constructions, each encoded as an event descriptor.

Every construction works on a :class:`Draft` (the scenario being built). The two vessel events place their
vessel first, as ``traffic[0]``, before the regular traffic; the other two are added after the traffic.

* **sudden_swerve**: a fast vessel (16-20 kn, scaled; head-on or crossing 50/50) placed on a *near miss*:
  its designed DCPA is 80-150 m (scaled), so it does not look threatening. It is ``aggressive`` with
  aggressiveness 1 (it gives way to nothing: it holds its course and speed) until, 8-14 s before its CPA (event
  ``time_s``), it turns onto the collision course of that moment at 1.25 times its route speed (capped at its top
  speed; :data:`SWERVE_LEAD_S`, :data:`SWERVE_SPEED_FACTOR`) and holds that heading until
  the closest approach has passed (at most ``BehaviorConfig.swerve_hold_s``), then resumes its route
  (:mod:`usv_mj.traffic.hostile`).
* **pursuer** (the ``edge_cases_pursuit`` stress test): the same fast near-miss vessel, but a ``pursuer`` that
  homes on the ego at its top speed from t = 0 for the whole episode (no event).
* **ghost_vessel**: a crossing vessel (8-15 kn) on a collision course, hidden behind an extra circle obstacle.
  At ``t_h`` = CPA − U(10, 16) s the occluder's centre is put on the ego-vessel sight line at 55-75 % of the way
  to the vessel, with the largest radius (<= 50 m, >= 10 m, scaled) that keeps it clear of the reference path by
  the planner margin plus two cells and of the vessel's track by half its length plus 5 m. ``appear_time_s`` is
  the first time (on a 0.25 s grid) after which the sight line (ego centre to vessel centre) stays clear of
  the occluder until the CPA; it must leave at least 3 s before the CPA.
* **current_surge**: a cross current (path course ± 90°) of U(1.5, 2.5) m/s (scaled) for U(10, 30) s, starting
  at 20-60 % of the ego's nominal passage time.
* **sensor_dropout**: all readings drop for U(2, 6) s, starting during a random traffic vessel's encounter
  (between its onset and halfway to its CPA).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from usv_mj.geometry import point_segment_distance, wrap_360
from usv_mj.planning import OccupancyGrid
from usv_mj.scenarios.distributions import KNOT, traffic_class
from usv_mj.scenarios.events import CurrentSurge, Event, GhostVessel, SensorDropout, SuddenSwerve
from usv_mj.scenarios.placement import MAX_ATTEMPTS, Clearance, Fleet, PathGeometry, Placement, place_vessel
from usv_mj.scenarios.raster import build_grid
from usv_mj.scenarios.validation import vessel_dimensions


@dataclasses.dataclass
class DraftVessel:
    placement: Placement
    vessel: str
    behaviour: str
    aggressiveness: float


@dataclasses.dataclass
class Draft:
    """A scenario under construction (lengths in m, speeds in m/s)."""

    rng: np.random.Generator
    path: PathGeometry
    grid: OccupancyGrid
    fleet: Fleet
    ego_speed: float
    scale: float
    speed_scale: float
    min_start_distance: float
    step: float
    lead_time_s: tuple[float, float]
    traffic_classes: tuple[str, ...]
    circles: list[tuple[float, float, float]]
    polygons: list[np.ndarray]
    coastlines: list[np.ndarray]
    clearance: Clearance | None = None
    vessels: list[DraftVessel] = dataclasses.field(default_factory=list)
    events: list[Event] = dataclasses.field(default_factory=list)

    def __post_init__(self) -> None:
        self.clearance = Clearance(self.grid)

    def add_vessel(self, placement: Placement, behaviour: str, aggressiveness: float) -> int:
        name = traffic_class(placement.speed, self.traffic_classes)
        course = np.array([math.cos(placement.heading), math.sin(placement.heading)])
        self.fleet.add(placement.position, placement.speed * course, 0.5 * vessel_dimensions(name)[0])
        self.vessels.append(DraftVessel(placement, name, behaviour, float(aggressiveness)))
        return len(self.vessels) - 1

    def try_place(self, encounter: str, speed: float, lead_time: float, miss_distance: float = 0.0):
        length = vessel_dimensions(traffic_class(speed, self.traffic_classes))[0]
        return place_vessel(self.rng, self.path, self.grid, self.clearance, self.fleet, encounter=encounter,
                            speed=speed, ego_speed=self.ego_speed, lead_time=lead_time, length=length,
                            min_start_distance=self.min_start_distance, step=self.step, miss_distance=miss_distance)


#: Range of the time (s) before the designed CPA at which the sudden-swerve vessel swerves: late enough to be "the
#: last moment", early enough that its 80-150 m miss distance can still be closed at its speed.
SWERVE_LEAD_S = (8.0, 14.0)
#: Speed after the swerve over the route speed (it opens the throttle as it turns; capped at its top speed).
SWERVE_SPEED_FACTOR = 1.25


def _near_miss(draft: Draft) -> tuple[Placement, float] | None:
    """A fast (16-20 kn, scaled) head-on or crossing vessel on a track that misses the ego by 80-150 m (scaled)."""
    rng = draft.rng
    for _ in range(MAX_ATTEMPTS):
        speed = rng.uniform(16.0, 20.0) * KNOT * draft.speed_scale
        encounter = "head_on" if rng.random() < 0.5 else "crossing"
        lead = rng.uniform(max(30.0, draft.lead_time_s[0]), 55.0)
        placement = draft.try_place(encounter, speed, lead, rng.uniform(80.0, 150.0) * draft.scale)
        if placement is not None:
            return placement, speed
    return None


def sudden_swerve(draft: Draft) -> bool:
    found = _near_miss(draft)
    if found is None:
        return False
    placement, speed = found
    vessel = draft.add_vessel(placement, "aggressive", 1.0)  # never gives way: holds its track until the swerve
    lead = draft.rng.uniform(*SWERVE_LEAD_S)
    draft.events.append(SuddenSwerve(vessel=vessel, time_s=placement.intercept_time_s - lead,
                                     speed=SWERVE_SPEED_FACTOR * speed))
    return True


def pursuer(draft: Draft) -> bool:
    found = _near_miss(draft)
    if found is None:
        return False
    draft.add_vessel(found[0], "pursuer", 1.0)
    return True


def _occlusion(draft: Draft, p: Placement, centre: np.ndarray, radius: float, times: np.ndarray) -> np.ndarray:
    """Whether the ego-to-vessel sight line passes through the occluder at each time (s)."""
    ego = draft.path.point(draft.ego_speed * times)
    course = np.array([math.cos(p.heading), math.sin(p.heading)])
    vessel = p.position + (p.speed * times)[:, None] * course
    d = point_segment_distance(centre[None], ego, vessel)[0]
    return d < radius


def ghost_vessel(draft: Draft) -> bool:
    rng, scale = draft.rng, draft.scale
    res, margin = draft.grid.resolution, draft.grid.config.safety_margin
    for _ in range(MAX_ATTEMPTS):
        speed = rng.uniform(8.0, 15.0) * KNOT * draft.speed_scale
        placement = draft.try_place("crossing", speed, rng.uniform(max(30.0, draft.lead_time_s[0]), 55.0))
        if placement is None:
            continue
        t_cpa = placement.intercept_time_s
        t_h = t_cpa - rng.uniform(10.0, 16.0)
        course = np.array([math.cos(placement.heading), math.sin(placement.heading)])
        ego_h = draft.path.point(draft.ego_speed * t_h)
        vessel_h = placement.position + speed * t_h * course
        centre = ego_h + rng.uniform(0.55, 0.75) * (vessel_h - ego_h)
        legs = draft.path.waypoints
        to_path = point_segment_distance(centre[None], legs[:-1], legs[1:]).min() - margin - 2.0 * res
        track_end = placement.position + speed * (t_cpa + 30.0) * course
        to_track = point_segment_distance(centre[None], placement.position[None], track_end[None])[0, 0]
        length = vessel_dimensions(traffic_class(speed, draft.traffic_classes))[0]
        radius = min(50.0 * scale, to_path, to_track - 0.5 * length - 5.0 * scale)
        if radius < 10.0 * scale or not draft.grid.in_map(centre):
            continue
        times = np.arange(0.0, t_cpa + 1e-9, 0.25)
        hidden = _occlusion(draft, placement, centre, radius, times)
        late = np.flatnonzero(hidden)
        if late.size == 0:
            continue
        appear = times[late[-1]] + 0.25
        if appear > t_cpa - 3.0 or not _occlusion(draft, placement, centre, radius, np.array([t_h - 3.0]))[0]:
            continue
        circles = [*draft.circles, (float(centre[0]), float(centre[1]), float(radius))]
        grid = build_grid(circles, draft.polygons, draft.coastlines, draft.grid.map_size, draft.grid.config)
        wp = draft.path.waypoints
        if not all(grid.line_of_sight(a, b) for a, b in zip(wp[:-1], wp[1:])):
            continue
        if grid.distance_to_obstacles(placement.position) < length:
            continue
        draft.circles, draft.grid, draft.clearance = circles, grid, Clearance(grid)
        vessel = draft.add_vessel(placement, "compliant", rng.beta(2.0, 5.0))
        draft.events.append(GhostVessel(vessel=vessel, appear_time_s=float(appear), occluder=len(circles) - 1))
        return True
    return False


def current_surge(draft: Draft) -> bool:
    rng = draft.rng
    passage = draft.path.length / draft.ego_speed
    t = rng.uniform(0.2, 0.6) * passage
    heading = draft.path.headings[draft.path.leg(draft.ego_speed * t)]
    direction = float(wrap_360(math.degrees(heading) + (90.0 if rng.random() < 0.5 else -90.0)))
    draft.events.append(CurrentSurge(time_s=t, duration_s=rng.uniform(10.0, 30.0),
                                     speed=rng.uniform(1.5, 2.5) * draft.speed_scale, direction_deg=direction))
    return True


def sensor_dropout(draft: Draft) -> bool:
    rng = draft.rng
    if not draft.vessels:
        return False
    p = draft.vessels[int(rng.integers(len(draft.vessels)))].placement
    t = p.onset_time_s + rng.uniform(0.0, 0.5) * (p.intercept_time_s - p.onset_time_s)
    draft.events.append(SensorDropout(time_s=t, duration_s=rng.uniform(2.0, 6.0), scope="all"))
    return True


#: Constructions placed before the regular traffic (they create ``traffic[0]``) and after it.
BEFORE_TRAFFIC = {"sudden_swerve": sudden_swerve, "pursuer": pursuer, "ghost_vessel": ghost_vessel}
AFTER_TRAFFIC = {"current_surge": current_surge, "sensor_dropout": sensor_dropout}
