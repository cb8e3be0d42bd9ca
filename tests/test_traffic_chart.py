"""Traffic on the chart: the clearance field, the course guard, LOS route following, planned routes, groundings.

References: the signed distance is checked against a brute-force numpy version written here (every segment and
circle, ``matplotlib.path`` for inside), route following against hand-computed LOS geometry, planned routes
against the exact obstacle geometry (``OccupancyGrid.distance_to_obstacles``), and roll-outs against the exact
hull clearances the ego's collision test uses.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.path import Path

from usv_mj.planning import OccupancyGridConfig
from usv_mj.scenarios import DISTRIBUTIONS, EgoSpec, MapSpec, ScenarioSpec, TrafficSpec, generate
from usv_mj.scenarios.routes import plan_route, route_grid
from usv_mj.scenarios.raster import build_grid
from usv_mj.tasks import MaritimeEnv, task_config
from usv_mj.tasks.chart import EXACT_CELLS, chart_field
from usv_mj.tasks.config import BUILTIN_TASKS
from usv_mj.tasks.geometry import circle_clearance, hull_polygon_clearance
from usv_mj.traffic.guard import ChartArrays, CourseGuard, GuardConfig, route_margin
from usv_mj.traffic.route import RouteConfig, Routes
from usv_mj.vessels import get_vessel

ISLAND = ((400.0, 400.0), (400.0, 600.0), (600.0, 600.0), (600.0, 400.0))
MAP = MapSpec(size=(1000.0, 1000.0), circles=((200.0, 800.0, 30.0),), polygons=(ISLAND,))


def reference_signed_distance(points: np.ndarray, static_map: MapSpec) -> np.ndarray:
    """Brute force: min over circles (|p - c| - r) and polygons (distance to every edge, negative inside)."""
    best = np.full(len(points), np.inf)
    for n, e, r in static_map.circles:
        best = np.minimum(best, np.hypot(points[:, 0] - n, points[:, 1] - e) - r)
    for polygon in static_map.polygons + static_map.coastlines:
        a = np.asarray(polygon)
        b = np.roll(a, -1, axis=0)
        ab, ap = b - a, points[:, None] - a[None]
        t = np.clip((ap * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
        d = np.linalg.norm(ap - t[..., None] * ab, axis=-1).min(1)
        best = np.minimum(best, np.where(Path(a).contains_points(points), -d, d))
    return best


def chart_arrays(*maps, resolution=5.0) -> ChartArrays:
    chart = ChartArrays(len(maps))
    chart.set(np.arange(len(maps)), [chart_field(m, resolution) for m in maps])
    return chart


# --- the clearance field ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("distribution, index", [("fleet_b", 0), ("fleet_b", 3), ("mixed", 1), ("task_heavy", 2)])
def test_field_is_exact_near_the_chart_and_a_lower_bound_everywhere(distribution, index):
    scenario = generate(distribution, index, 0)
    res = scenario.planner.resolution
    field = chart_field(scenario.static_map, res)
    rows, cols = np.meshgrid(np.arange(field.values.shape[0]), np.arange(field.values.shape[1]), indexing="ij")
    centres = (np.stack([rows, cols], -1).reshape(-1, 2) + 0.5) * res
    exact = reference_signed_distance(centres, scenario.static_map)
    values = field.values.reshape(-1).astype(float)
    near = np.abs(exact) < EXACT_CELLS * res
    assert near.any() and np.allclose(values[near], exact[near], atol=1e-3)
    assert (values <= exact + 1e-3).all()
    far_water, far_land = ~near & (exact > 0.0), ~near & (exact < 0.0)
    assert (values[far_water] >= EXACT_CELLS * res - 1e-3).all() and (values[far_land] < 0.0).all()


def test_clearance_bound_never_exceeds_the_distance_and_is_tight_near_obstacles():
    rng = np.random.default_rng(0)
    points = rng.uniform(-300.0, 1300.0, (4000, 2))  # inside and outside the map
    chart = chart_arrays(MAP)
    bound = chart.bounds(points[None], np.ones((1, len(points)), bool))[0]
    exact = reference_signed_distance(points, MAP)
    assert (bound <= np.maximum(exact, 0.0) + 1e-3).all()  # a lower bound of the clearance (0 inside)
    near = np.abs(exact) < EXACT_CELLS * 5.0 - 10.0
    inside_map = ((points >= 0.0) & (points <= 1000.0)).all(1)
    # exact(centre) >= exact(p) - |p - centre|, and |p - centre| <= res / sqrt(2) in p's cell
    assert (exact[near & inside_map] - bound[near & inside_map] <= math.sqrt(2.0) * 5.0 + 1e-3).all()
    outside = ~inside_map & ((points < -100.0) | (points > 1100.0)).any(1)  # beyond every obstacle's box
    assert (bound[outside] >= 100.0 - 1e-9).all()


def test_chart_without_obstacles_is_infinitely_clear():
    chart = chart_arrays(MapSpec())
    assert np.isinf(chart.bounds(np.array([[[10.0, 20.0]]]), np.ones((1, 1), bool))).all()


# --- the course guard -------------------------------------------------------------------------------------------
def guard(position, heading, course, speed=5.0, routed=False, route_course=0.0, length=12.0, beam=6.48,
          drift=None):
    chart = chart_arrays(MAP)
    eta = np.array([[[*position, heading]]])
    course, speed = np.array([[course]]), np.array([[speed]])
    guard = CourseGuard((1, 1))
    guard(chart, eta, np.ones((1, 1), bool), np.array([[length]]), np.array([[beam]]), course, speed,
          np.array([[route_course]]), np.array([[routed]]), np.zeros(1, np.int64),
          None if drift is None else np.array([[drift]], float))
    return course[0, 0], speed[0, 0], guard.turned[0, 0]


def test_guard_keeps_a_clear_course_bit_for_bit():
    course, speed, turned = guard((100.0, 100.0), 0.3, 0.3)
    assert (course, speed, turned) == (0.3, 5.0, False)
    course, speed, turned = guard((500.0, 300.0), 0.0, 0.0)  # along the island's west side, 100 m off
    assert (course, speed, turned) == (0.0, 5.0, False)


def turn_then_straight(position, heading, course, radius, straight, step=1.0) -> np.ndarray:
    """Points of a turn of ``radius`` from ``heading`` onto ``course``, then ``straight`` m on (numpy reference)."""
    turn = math.remainder(course - heading, 2 * math.pi)
    angles = heading + np.sign(turn) * np.arange(0.0, abs(turn) * radius, step) / radius
    d_angle = np.diff(np.append(angles, heading + turn))
    headings = angles + 0.5 * d_angle
    moves = (radius * np.abs(d_angle))[:, None] * np.stack([np.cos(headings), np.sin(headings)], -1)
    arc = np.asarray(position) + np.cumsum(moves, axis=0)
    start = arc[-1] if len(arc) else np.asarray(position)
    line = start + np.arange(step, straight + step, step)[:, None] * np.array([math.cos(course), math.sin(course)])
    return np.concatenate([arc, line])


def test_guard_turns_a_course_at_the_island_onto_one_that_clears_it():
    course, speed, turned = guard((500.0, 330.0), math.pi / 2, math.pi / 2)  # due east, the island 70 m ahead
    assert turned and speed == 5.0
    assert abs(math.remainder(course - math.pi / 2, 2 * math.pi)) >= math.radians(10.0)
    config = GuardConfig()
    path = turn_then_straight((500.0, 330.0), math.pi / 2, course, config.turn_radius_lengths * 12.0,
                              max(config.min_lengths * 12.0, 5.0 * config.horizon_s))
    assert (reference_signed_distance(path, MAP) > 0.5 * math.hypot(12.0, 6.48)).all()
    blocked = turn_then_straight((500.0, 330.0), math.pi / 2, math.pi / 2, 24.0, 75.0)
    assert (reference_signed_distance(blocked, MAP) < 0.0).any()  # the wanted course did run aground


def test_guard_sails_its_look_ahead_through_the_current():
    """60 m off the island's west face, heading north at 5 m/s: clear in still water; a 4 m/s set to the east
    carries the 75 m look-ahead (15 s) 60 m onto the island (numpy reference: turn, straight, plus drift · s / U),
    so the guard turns, onto a course whose drifted path clears the island by the hull's half diagonal."""
    position, config = (450.0, 340.0), GuardConfig()
    assert guard(position, 0.0, 0.0) == (0.0, 5.0, False)
    course, speed, turned = guard(position, 0.0, 0.0, drift=(0.0, 4.0))
    radius, straight = config.turn_radius_lengths * 12.0, max(config.min_lengths * 12.0, 5.0 * config.horizon_s)

    def drifted(path_course):
        path = turn_then_straight(position, 0.0, path_course, radius, straight)
        sailed = np.linalg.norm(np.diff(np.vstack([position, path]), axis=0), axis=1).cumsum()
        return path + sailed[:, None] / 5.0 * np.array([0.0, 4.0])

    assert (reference_signed_distance(drifted(0.0), MAP) < 0.5 * math.hypot(12.0, 6.48)).any()
    assert turned and speed == 5.0
    assert (reference_signed_distance(drifted(course), MAP) > 0.5 * math.hypot(12.0, 6.48)).all()


def test_guard_turns_a_blocked_vessel_back_onto_its_route():
    course, _, turned = guard((500.0, 330.0), math.pi / 2, math.pi / 2, routed=True, route_course=0.0)
    assert turned and course == 0.0  # the route's course is clear: taken as it is


# --- route following --------------------------------------------------------------------------------------------
def test_los_course_cross_track_correction_and_leg_switching_hand_computed():
    routes = Routes((1, 2), RouteConfig(lookahead_lengths=3.0, acceptance_lengths=2.0, arrival_lengths=3.0))
    routes.set([0], [[None, [(0.0, 0.0), (100.0, 0.0), (100.0, 100.0)]]])
    length = np.array([[10.0, 10.0]])
    eta = np.array([[[0.0, 0.0, 0.0], [50.0, 15.0, 0.0]]])  # 15 m to starboard (east) of the northbound leg
    routes.guide(eta, length)
    assert routes.course[0, 1] == 0.0 and routes.leg[0, 1] == 1
    assert routes.los_course[0, 1] == pytest.approx(-math.atan(15.0 / 30.0))
    assert routes.speed_scale[0, 1] == 1.0 and routes.count[0, 0] == 0
    eta[0, 1, :2] = (81.0, -3.0)  # within 2 L of the corner along the leg: the last leg, heading east
    routes.guide(eta, length)
    assert routes.leg[0, 1] == 2 and routes.course[0, 1] == pytest.approx(math.pi / 2)
    assert routes.los_course[0, 1] == pytest.approx(math.pi / 2 - math.atan((81.0 - 100.0) * -1.0 / 30.0))
    assert routes.speed_scale[0, 1] == pytest.approx(1.0)
    eta[0, 1, :2] = (100.0, 85.0)  # 15 m before the end, within 3 L: slowing down
    routes.guide(eta, length)
    assert routes.speed_scale[0, 1] == pytest.approx(0.5)
    eta[0, 1, :2] = (103.0, 104.0)  # past the end: head back for it
    routes.guide(eta, length)
    assert routes.los_course[0, 1] == pytest.approx(math.atan2(-4.0, -3.0))
    assert routes.speed_scale[0, 1] == pytest.approx(5.0 / 30.0)


def test_route_validation():
    with pytest.raises(ValueError, match="route"):
        Routes((1, 1)).set([0], [[[(0.0, 0.0)]]])
    with pytest.raises(ValueError, match="route"):
        TrafficSpec(vessel="workboat", position=(1.0, 2.0), heading=0.0, speed=3.0, route=((0.0, 0.0), (5.0, 5.0)))
    with pytest.raises(ValueError, match="lookahead_lengths"):
        RouteConfig(lookahead_lengths=0.0)
    with pytest.raises(ValueError, match="clearance_factor"):
        GuardConfig(clearance_factor=0.5)


class CourseSpy:
    """An autopilot stand-in that records the courses it is handed."""

    def __init__(self, autopilot):
        self.autopilot, self.courses = autopilot, []

    def __getattr__(self, name):
        return getattr(self.autopilot, name)

    def __call__(self, eta, nu, course, speed, active=None):
        self.courses.append(np.array(course))
        return self.autopilot(eta, nu, course, speed, active=active)


def test_controller_steers_a_vessel_that_follows_its_route_by_los_and_leaves_a_deviating_one_alone():
    from usv_mj.sim.world import World
    from usv_mj.traffic import Archetype, TrafficController

    world = World([get_vessel("usv16"), get_vessel("workboat"), get_vessel("workboat")])
    eta = np.array([[[0.0, 0.0, 0.0], [500.0, 15.0, 0.0], [500.0, 215.0, 0.0]]])
    world.reset(eta=eta)
    archetype = np.array([0, int(Archetype.COMPLIANT), int(Archetype.ERRATIC)])
    controller = TrafficController.from_world(world, archetype, 0.0, 0.0, 3.0)
    controller.reset(world=world, routes=[[None, [(0.0, 0.0), (2000.0, 0.0)], [(0.0, 200.0), (2000.0, 200.0)]]],
                     archetype=archetype, aggressiveness=np.zeros(3), course=np.zeros(3), speed=np.full(3, 3.0))
    controller.behavior.course_offset[0, 2] = 0.5  # the erratic walk has turned it 0.5 rad off its route
    spy = controller.autopilot = CourseSpy(controller.autopilot)
    controller(world.eta(), world.nu())
    lookahead = RouteConfig().lookahead_lengths * 12.0
    assert spy.courses[0][0, 1] == pytest.approx(-math.atan(15.0 / lookahead))  # back onto the route, to port
    assert spy.courses[0][0, 2] == pytest.approx(0.5)  # the behaviour's own course, untouched
    assert controller.behavior.course[0, 1:].tolist() == [0.0, 0.0]  # the route course fed to the behaviour


# --- planned routes, geometrically, 100 scenarios of every distribution with a chart ----------------------------
CHARTED = [name for name in DISTRIBUTIONS if name != "crossing"]


def test_every_distribution_but_crossing_has_a_chart():
    assert all(not (s.static_map.circles or s.static_map.polygons) for s in (generate("crossing", i, 0)
                                                                              for i in range(5)))
    assert set(CHARTED) >= {"mixed", "fleet_a", "fleet_b", "fleet_c", "task_heavy", "edge_cases"}


@pytest.mark.slow  # 700 scenarios: about 50 s of CPU
@pytest.mark.parametrize("distribution", CHARTED)
def test_planned_routes_keep_their_hull_margin_from_the_chart_in_100_scenarios(distribution):
    """Spawn, every leg and the goal of every route, sampled every half cell, against the exact obstacles."""
    routed = 0
    for index in range(100):
        scenario = generate(distribution, index, 0)
        grid = scenario.occupancy_grid()
        for vessel in scenario.traffic:
            route = np.asarray(vessel.route)
            assert len(route) >= 2 and np.allclose(route[0], vessel.position)
            length = get_vessel(vessel.vessel).length
            points = np.concatenate([a + np.linspace(0.0, 1.0, 2 + int(np.linalg.norm(b - a) / grid.resolution))[:, None]
                                     * (b - a) for a, b in zip(route[:-1], route[1:])])
            points = points[grid.in_map(points)]
            clearance = grid.distance_to_obstacles(points)
            assert clearance.min() >= route_margin(length, grid.resolution) - 1e-6, (index, vessel)
            routed += 1
    assert routed > 100


def test_route_planning_is_deterministic_and_plans_round_an_island():
    scenario = generate("fleet_b", 7, 0)
    assert scenario == generate("fleet_b", 7, 0)
    grid = build_grid((), (ISLAND,), (), (1000.0, 1000.0), OccupancyGridConfig(5.0, 16.0))
    own = route_grid(grid, route_margin(12.0, 5.0))
    route = plan_route(own, (500.0, 100.0), math.pi / 2, (500.0, 200.0))  # due east, at the island
    assert np.allclose(route[:2], [(500.0, 100.0), (500.0, 200.0)]) and len(route) > 3
    assert route[-1][1] > 1000.0  # out of the chart beyond the east edge
    inside = route[grid.in_map(route)]
    assert (grid.distance_to_obstacles(inside) >= route_margin(12.0, 5.0) - 1e-6).all()


# --- roll-outs and the grounding event --------------------------------------------------------------------------
def hull_on_chart(env: MaritimeEnv) -> np.ndarray:
    """Exact: which active traffic hulls overlap a circle or polygon (the ego's collision test), (B, V)."""
    scene, eta = env.scene, env.world.eta()
    out = np.zeros(scene.active.shape, bool)
    for j in range(1, env.num_vessels):
        pose = eta[:, j]
        gap = circle_clearance(pose[:, :2], pose[:, 2], scene.length[:, j], scene.beam[:, j], scene.circles,
                               scene.circle_valid).min(1, initial=np.inf)
        if scene.polygons.shape[1]:
            land, _ = hull_polygon_clearance(pose[:, :2], pose[:, 2], scene.length[:, j], scene.beam[:, j],
                                             scene.polygons, scene.polygon_counts)
            gap = np.minimum(gap, land.min(1))
        out[:, j] = scene.active[:, j] & (gap < 0.0)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("distribution", ["fleet_b", "task_heavy", "mixed"])
def test_short_rollouts_keep_every_traffic_hull_off_the_chart(distribution):
    """8 scenarios of each of the most charted distributions for 60 s: no hull on land or an obstacle, ever."""
    task = next(t.name for t in BUILTIN_TASKS if t.distribution == distribution)
    scenarios = [generate(distribution, i, 1) for i in range(8)]
    env = MaritimeEnv(task_config(task), num_envs=8, seed=1, scenarios=scenarios, auto_reset=False)
    for _ in range(600):
        env.step(np.tile([0.0, 0.0], (8, 1)))  # the ego drifts; the traffic runs its routes and behaviours
        assert not hull_on_chart(env).any()
    assert not any(env.traffic_events)


class WaypointEgo:
    """An ego that needs no learning: the traffic autopilot on its own hull, towards the next waypoint."""

    def __init__(self, env: MaritimeEnv):
        from usv_mj.traffic import Autopilot, hull_max_speed
        self.env, hull = env, env.world.hull
        self.autopilot = Autopilot(hull.length[:, :1], hull_max_speed(hull)[:, :1], dt=env.dt)
        self.speed = np.array([s.ego.speed for s in env.scenarios])[:, None]
        self.index = np.zeros(env.num_envs, np.int64)

    def __call__(self) -> np.ndarray:
        env, scene = self.env, self.env.scene
        eta, nu, rows = env.world.eta()[:, :1], env.world.nu()[:, :1], np.arange(env.num_envs)
        gap = np.linalg.norm(scene.waypoints[rows, self.index] - eta[:, 0, :2], axis=-1)
        reached = gap < env.config.waypoint_radius_m
        self.index = np.minimum(self.index + reached, scene.num_waypoints - 1)
        target = scene.waypoints[rows, self.index]
        course = np.arctan2(target[:, 1] - eta[:, 0, 1], target[:, 0] - eta[:, 0, 0])[:, None]
        return self.autopilot(eta, nu, course, self.speed)[:, 0]


#: Groundings of bench/traffic_chart.py (seed 0, the waypoint ego) before the guard's look-ahead was carried by
#: the current: (distribution, scenario, vessel slot, time of grounding s). Each a slow vessel set onto the chart
#: by a current of 0.7-1.1 m/s while the guard, planning in still water, held it on a course it thought clear.
GROUNDED = [("mixed", 92, 7, 38.2), ("fleet_b", 47, 4, 55.4)]


@pytest.mark.parametrize("distribution, index, slot, t_ground", GROUNDED)
def test_a_vessel_that_ran_aground_in_a_current_keeps_off_the_chart(distribution, index, slot, t_ground):
    """Replays the scenario (the sim id of the bench's batch, the same traffic draws) until 5 s past the old
    grounding: the vessel's hull never overlaps the chart (the exact clearances of the ego's collision test)."""
    scenario = generate(distribution, index, 0)
    assert scenario.current.speed > 0.5  # the cause: a current
    task = next(t.name for t in BUILTIN_TASKS if t.distribution == distribution)
    env = MaritimeEnv(task_config(task), num_envs=1, seed=0, scenarios=[scenario], auto_reset=False,
                      sim_ids=[index])
    ego = WaypointEgo(env)
    for _ in range(int(round((t_ground + 5.0) / env.dt))):
        env.step(ego())
        assert not hull_on_chart(env)[0, slot]
    assert not [e for e in env.traffic_events[0] if e["vessel"] == slot]


def test_a_traffic_vessel_on_an_obstacle_is_a_grounding_event_and_stops():
    traffic = (TrafficSpec(vessel="workboat", position=(200.0, 790.0), heading=0.0, speed=3.0),  # on the circle
               TrafficSpec(vessel="workboat", position=(100.0, 100.0), heading=0.0, speed=3.0))
    scenario = ScenarioSpec(static_map=MAP, ego=EgoSpec(vessel="usv16", start=(20.0, 20.0), heading=0.0, speed=3.0,
                                                         goal=(980.0, 20.0)),
                            reference_path=((20.0, 20.0), (980.0, 20.0)), traffic=traffic)
    env = MaritimeEnv(task_config("port", max_traffic=2, time_limit_s=3.0), num_envs=1, scenarios=[scenario],
                      auto_reset=False, record=True)
    result = env.step(np.zeros((1, 2)))
    assert env.traffic_events[0] == [{"kind": "traffic_grounding", "t": pytest.approx(0.1), "vessel": 1,
                                      "position": pytest.approx(env.world.eta()[0, 1, :2].tolist())}]
    assert env.traffic.stopped[0].tolist() == [False, True, False]
    action, _ = env.traffic(env.world.eta(), env.world.nu())
    assert (action[0, 1] == 0.0).all() and (action[0, 2] != 0.0).any()
    while not (result.terminated | result.truncated).any():
        result = env.step(np.zeros((1, 2)))
    assert result.episodes[0]["traffic_groundings"] == 1
    assert env.records[0].meta["events"][0]["kind"] == "traffic_grounding"
