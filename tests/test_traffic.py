"""Traffic vessels (usv_mj.traffic): autopilot settling, archetype behaviour in encounters with the ego, batching.

The encounter scenes run in one batched World (one scene per sim): the ego, a 16 m usv16, runs north from the
origin with the constant action [0, 0.6]; the traffic vessel, a 12 m workboat at 0.8 of its top speed, is driven
by a TrafficController. Physics at 0.05 s sub-steps keeps the suite fast (the autopilot test uses the default).
"""

from __future__ import annotations

import numpy as np
import pytest

from usv_mj.colregs import ColregsConfig, Encounter, relative_bearing
from usv_mj.sim.currents import CurrentConfig
from usv_mj.geometry import wrap_pi
from usv_mj.sim.model import PhysicsConfig
from usv_mj.traffic import (
    Archetype,
    Autopilot,
    AutopilotConfig,
    BehaviorConfig,
    TrafficBehavior,
    TrafficController,
    froude_time_scale,
    hull_max_speed,
    intercept_course,
    sample_aggressiveness,
)
from usv_mj.vessels import get_vessel
from usv_mj.sim.world import World, WorldConfig

# ------------------------------------------------------------------------------------------------------------
# Autopilot.

SETTLE_CLASSES = ("otter", "usv16", "workboat", "ferry")
STEP_DEG = 60.0
SPEED_FROM, SPEED_TO = 0.6, 0.8  # fractions of u_max
SETTLE_TIME = 6.0  # s for the Otter, times sqrt(L / 2 m) for the others (measured: 4.5 s to within 2 deg)
RUN_TIME = 8.0  # s, Froude-scaled likewise


def settling_run(num_sims: int, config: AutopilotConfig | None = None, world_config: WorldConfig | None = None,
                 classes=SETTLE_CLASSES):
    """The classes side by side (5 km apart), heading north at 0.6 u_max, commanded 60 deg and 0.8 u_max.

    Returns time (s) (steps,), unwrapped headings (deg), surge speeds (m/s) and courses over ground (deg), each
    (steps, B, V), and the vessel parameters.
    """
    vessels = [get_vessel(name) for name in classes]
    world = World(vessels, num_sims=num_sims, config=world_config)
    u_max = np.array([p.max_speed for p in vessels])
    eta = np.zeros((num_sims, len(vessels), 3))
    eta[..., 1] = 5000.0 * np.arange(len(vessels))
    nu = np.zeros_like(eta)
    nu[..., 0] = SPEED_FROM * u_max
    shaft = np.repeat((np.array([p.n_max for p in vessels]) * np.sqrt(SPEED_FROM))[:, None], 2, axis=1)
    world.reset(eta=eta, nu=nu, shaft_speed=np.broadcast_to(shaft, (num_sims, len(vessels), 2)))
    autopilot = Autopilot.from_world(world, config)
    steps = int(round(RUN_TIME * froude_time_scale(max(p.length for p in vessels)) / world.control_dt))
    heading, surge, course = [], [], []
    for _ in range(steps):
        action = autopilot(world.eta(), world.nu(), np.deg2rad(STEP_DEG), SPEED_TO * u_max)
        world.step(action=action)
        heading.append(np.rad2deg(world.heading_unwrapped()))
        surge.append(world.nu()[..., 0])
        v = world.ground_velocity()
        course.append(np.rad2deg(np.arctan2(v[..., 1], v[..., 0])))
    time = world.control_dt * np.arange(1, steps + 1)
    return time, np.array(heading), np.array(surge), np.array(course), vessels


@pytest.fixture(scope="module")
def settling():
    return settling_run(1), settling_run(3)


def test_autopilot_settles_a_60_degree_step_and_a_speed_change_for_every_traffic_class(settling):
    """A 60 deg heading step with a speed step 0.6 -> 0.8 u_max: overshoot < 10 deg (measured about 1.1 deg),
    within 2 deg of the target from SETTLE_TIME * sqrt(L / 2 m) on (measured 4.5 s * sqrt(L / 2 m)), and the
    surge speed within 3 % of the target from then on (measured 3.6 s * sqrt(L / 2 m)), for each class."""
    (time, heading, surge, _, vessels), _ = settling
    for j, params in enumerate(vessels):
        scale = float(froude_time_scale(params.length))
        settled = time >= SETTLE_TIME * scale
        error = heading[:, 0, j] - STEP_DEG
        assert error.max() < 10.0, f"{params.name}: overshoot {error.max():.2f} deg"
        assert np.abs(error[settled]).max() < 2.0, f"{params.name}: not within 2 deg after {SETTLE_TIME * scale} s"
        target = SPEED_TO * params.max_speed
        speed_error = np.abs(surge[settled, 0, j] - target) / target
        assert speed_error.max() < 0.03, f"{params.name}: speed error {speed_error.max():.3%}"
        assert heading[time < 0.5 * scale, 0, j].max() < STEP_DEG  # it really had to turn


def test_autopilot_in_a_batch_equals_the_single_world_in_every_sim(settling):
    (_, heading_1, surge_1, _, _), (_, heading_3, surge_3, _, _) = settling
    for sim in range(3):
        np.testing.assert_array_equal(heading_3[:, sim], heading_1[:, 0])
        np.testing.assert_array_equal(surge_3[:, sim], surge_1[:, 0])


def test_course_over_ground_mode_removes_the_crab_angle_of_a_cross_current():
    """In a 0.5 m/s current from the side the Otter's heading loop leaves its course over ground off by the crab
    angle; tracking the course over ground puts the course, not the heading, on the 60 deg target."""
    world_config = WorldConfig(current=CurrentConfig(speed=0.5, direction_deg=150.0))
    results = {}
    for cog in (False, True):
        time, heading, _, course, _ = settling_run(1, AutopilotConfig(track_course_over_ground=cog), world_config,
                                                   classes=("otter",))
        late = time > SETTLE_TIME
        results[cog] = (np.abs(heading[late, 0, 0] - STEP_DEG).max(), np.abs(course[late, 0, 0] - STEP_DEG).max())
    assert results[False][0] < 2.0 and results[False][1] > 8.0  # on heading, crabbing by about 11.5 deg
    assert results[True][1] < 2.0 and results[True][0] > 8.0  # on course over ground, heading into the current


def test_autopilot_integrators_do_not_wind_up_while_saturated():
    autopilot = Autopilot(length=[[2.0]], max_speed=[[3.0]], dt=0.1)
    eta, nu = np.zeros((1, 1, 3)), np.zeros((1, 1, 3))
    for _ in range(500):  # 90 deg off and at rest, commanded to full speed: both outputs saturate
        action = autopilot(eta, nu, np.deg2rad(90.0), 3.0)
    np.testing.assert_array_equal(action, [[[1.0, 1.0]]])
    assert autopilot.heading_integral[0, 0] == 0.0  # outside the integral zone
    assert autopilot.speed_integral[0, 0] == 0.0  # saturated in the error's direction
    eta[..., 2] = np.deg2rad(85.0)  # inside the zone, unsaturated: integrates 5 deg * 0.1 s per step
    nu[..., 0] = 2.9
    autopilot(eta, nu, np.deg2rad(90.0), 2.9)
    assert autopilot.heading_integral[0, 0] == pytest.approx(np.deg2rad(5.0) * 0.1)


def test_froude_scaling_of_the_gains():
    config = AutopilotConfig()
    autopilot = Autopilot(length=[[2.0, 32.0]], max_speed=[[3.0, 12.0]], config=config)
    assert froude_time_scale(32.0) == pytest.approx(4.0)
    np.testing.assert_allclose(autopilot.heading_kd, [[config.heading_kd, 4.0 * config.heading_kd]])
    np.testing.assert_allclose(autopilot.heading_ki, [[config.heading_ki, config.heading_ki / 4.0]])


# ------------------------------------------------------------------------------------------------------------
# Behaviour archetypes in encounters with the ego.

EGO, TRAFFIC = get_vessel("usv16"), get_vessel("workboat")
EGO_TAU, TRAFFIC_FRACTION = 0.6, 0.8
U_EGO, U_TRAFFIC = EGO_TAU * EGO.max_speed, TRAFFIC_FRACTION * TRAFFIC.max_speed  # 5.25 and 6.05 m/s
T_CROSS = 80.0  # s: when the ego reaches the crossing point (U_EGO * T_CROSS north of the origin)
N_CROSS = U_EGO * T_CROSS
LEAD = 10.0  # s: a crossing vessel arrives this much earlier (give-way scenes) or later (stand-on scene)
STEPS = 900
COLREGS = ColregsConfig(tcpa_threshold_s=120.0, detection_range_m=1000.0)  # pinned: the scenes start inside it
FAST = WorldConfig(physics=PhysicsConfig(timestep=0.05))
SEED = 3

# name: (traffic [north, east, heading], archetype, aggressiveness)
SCENES = {
    "head_on": ((N_CROSS + U_TRAFFIC * T_CROSS, 0.0, np.pi), Archetype.COMPLIANT, 0.0),
    # From the west heading east, arriving LEAD s before the ego: the ego is on its starboard side (Rule 15) and,
    # holding course, it would cross ahead of the ego about 40 m off.
    "give_way": ((N_CROSS, -U_TRAFFIC * (T_CROSS - LEAD), 0.5 * np.pi), Archetype.COMPLIANT, 0.0),
    # From the east heading west: the ego is on its port side (Rule 17); the ego crosses ahead about 40 m off.
    "stand_on": ((N_CROSS, U_TRAFFIC * (T_CROSS + LEAD), -0.5 * np.pi), Archetype.COMPLIANT, 0.0),
    "aggressive_1": ((N_CROSS, -U_TRAFFIC * (T_CROSS - LEAD), 0.5 * np.pi), Archetype.AGGRESSIVE, 1.0),
    "aggressive_0": ((N_CROSS, -U_TRAFFIC * (T_CROSS - LEAD), 0.5 * np.pi), Archetype.AGGRESSIVE, 0.0),
    "pursuer": ((0.0, 400.0, 0.0), Archetype.PURSUER, 0.0),  # route parallel to the ego, 400 m east
    "erratic": ((0.0, 400.0, 0.0), Archetype.ERRATIC, 0.0),
}
NAMES = list(SCENES)


def run_scenes(sim_ids, steps=STEPS):
    """The scenes ``sim_ids`` (indices into SCENES) as one batch; poses (steps, B, 2, 3) and encounters (steps, B)."""
    num = len(sim_ids)
    world = World([EGO, TRAFFIC], num_sims=num, config=FAST, seed=SEED, sim_ids=sim_ids)
    scenes = [SCENES[NAMES[i]] for i in sim_ids]
    eta, nu, shaft = np.zeros((num, 2, 3)), np.zeros((num, 2, 3)), np.zeros((num, 2, 2))
    eta[:, 1] = [scene[0] for scene in scenes]
    nu[:, 0, 0], nu[:, 1, 0] = U_EGO, U_TRAFFIC
    shaft[:, 0], shaft[:, 1] = EGO.n_max * np.sqrt(EGO_TAU), TRAFFIC.n_max * np.sqrt(TRAFFIC_FRACTION)
    world.reset(eta=eta, nu=nu, shaft_speed=shaft)
    controller = TrafficController.from_world(
        world, archetype=[[0, scene[1]] for scene in scenes], aggressiveness=[[0.0, scene[2]] for scene in scenes],
        course=eta[..., 2], speed=[0.0, U_TRAFFIC], behavior_config=BehaviorConfig(colregs=COLREGS))
    ego_action = np.zeros((num, 2, 2))
    ego_action[:, 0] = [0.0, EGO_TAU]
    poses, encounters = [], []
    for _ in range(steps):
        action, mask = controller(world.eta(), world.nu())
        world.step(action=np.where(mask[..., None], action, ego_action))
        poses.append(world.eta())
        encounters.append(controller.behavior.encounter[:, 1].copy())
    return np.array(poses), np.array(encounters)


@pytest.fixture(scope="module")
def scenes():
    poses, encounters = run_scenes(list(range(len(NAMES))))
    return {name: (poses[:, i], encounters[:, i]) for i, name in enumerate(NAMES)}


def separation(pose):
    return np.linalg.norm(pose[:, 1, :2] - pose[:, 0, :2], axis=-1)


def alteration_deg(pose, route_deg):
    """Heading change of the traffic vessel from its route (deg, positive to starboard), per step."""
    return np.rad2deg(wrap_pi(pose[:, 1, 2] - np.deg2rad(route_deg)))


def test_compliant_head_on_turns_to_starboard_and_passes_port_to_port(scenes):
    pose, encounter = scenes["head_on"]
    assert encounter[0] == Encounter.HEAD_ON
    change = alteration_deg(pose, 180.0)
    assert change.max() > 25.0  # a readily apparent alteration (Rule 8(b)): 30 deg commanded
    assert change[encounter != Encounter.NONE].min() > -0.5  # never to port during the encounter (Rule 14)
    distance = separation(pose)
    k = int(np.argmin(distance))
    assert distance[k] > 150.0  # a collision would be under 14 m (half lengths 8 m + 6 m)
    assert relative_bearing(pose[k, 1, :2], pose[k, 1, 2], pose[k, 0, :2]) < 0.0  # the ego passes on its port side
    assert encounter[-1] == Encounter.NONE and abs(change[-1]) < 3.0  # past and clear, back on its route


def test_compliant_give_way_vessel_turns_to_starboard_and_passes_astern_of_the_ego(scenes):
    pose, encounter = scenes["give_way"]
    assert encounter[0] == Encounter.CROSSING_GIVE_WAY
    change = alteration_deg(pose, 90.0)
    assert change.max() > 25.0 and change[encounter != Encounter.NONE].min() > -0.5
    # Where the traffic vessel crosses the ego's track (east = 0) the ego is already further north.
    k = int(np.argmax(pose[:, 1, 1] - pose[:, 0, 1] > 0.0))
    assert k > 0 and pose[k, 1, 0] < pose[k, 0, 0] - 50.0
    assert separation(pose).min() > 80.0
    assert encounter[-1] == Encounter.NONE and abs(change[-1]) < 3.0


def test_compliant_stand_on_vessel_holds_course_and_speed(scenes):
    pose, encounter = scenes["stand_on"]
    assert encounter[0] == Encounter.CROSSING_STAND_ON
    assert np.abs(alteration_deg(pose, -90.0)).max() < 1.0  # Rule 17(a)(i): keeps her course
    assert separation(pose).min() < 100.0  # it really was a close-quarters situation


def test_aggressive_vessel_with_aggressiveness_one_holds_course_in_a_give_way_crossing(scenes):
    pose, encounter = scenes["aggressive_1"]
    assert encounter[0] == Encounter.CROSSING_GIVE_WAY
    assert np.abs(alteration_deg(pose, 90.0)).max() < 1.0  # violates Rules 15 and 16
    # It crosses ahead of the ego (violating Rule 15's "avoid crossing ahead").
    k = int(np.argmax(pose[:, 1, 1] - pose[:, 0, 1] > 0.0))
    assert pose[k, 1, 0] > pose[k, 0, 0]


def test_aggressive_vessel_with_aggressiveness_zero_behaves_compliant(scenes):
    np.testing.assert_array_equal(scenes["aggressive_0"][0], scenes["give_way"][0])


def test_pursuer_closes_on_the_ego_far_faster_than_its_route(scenes):
    pose, _ = scenes["pursuer"]
    distance = separation(pose)
    time = 0.1 * np.arange(1, STEPS + 1)
    # Its route (north at 6.05 m/s, 400 m east of the ego at 5.25 m/s) never comes closer than 400 m.
    route_distance = np.hypot(400.0, (U_TRAFFIC - U_EGO) * time)
    assert route_distance.min() >= 400.0
    assert distance.min() < 25.0
    k = int(np.argmax(distance < 100.0))
    assert 0 < k and time[k] < 80.0


def test_erratic_vessel_changes_course_in_the_world(scenes):
    pose, _ = scenes["erratic"]
    change = np.abs(alteration_deg(pose, 0.0))
    assert change.max() > 10.0


@pytest.mark.parametrize("sim", [NAMES.index("give_way"), NAMES.index("erratic")])
def test_batched_scenes_equal_a_single_world_per_sim(scenes, sim):
    """Sim k of the batch, rerun alone with sim_ids=[k], is bit-identical (physics, trackers, random draws)."""
    steps = 300  # the give-way alteration and the erratic vessel's first change (at 26.5 s) happen in these
    poses, encounters = run_scenes([sim], steps)
    pose, encounter = scenes[NAMES[sim]]
    np.testing.assert_array_equal(poses[:, 0], pose[:steps])
    np.testing.assert_array_equal(encounters[:, 0], encounter[:steps])


def test_controller_leaves_the_ego_slot_to_the_caller():
    world = World([EGO, TRAFFIC], num_sims=2, config=FAST)
    world.reset(eta=[[0.0, 0.0, 0.0], [500.0, 0.0, np.pi]])
    controller = TrafficController.from_world(world, [0, 0], [0.0, 0.0], [0.0, np.pi], [0.0, 5.0])
    action, mask = controller(world.eta(), world.nu())
    np.testing.assert_array_equal(mask, [[False, True]] * 2)
    np.testing.assert_array_equal(action[:, 0], 0.0)
    assert (action[:, 1, 1] > 0.5).all()  # full ahead from rest toward 5 m/s


# ------------------------------------------------------------------------------------------------------------
# Behaviour without physics: erratic draws, aggressive draws, Rule 17(b), geometry helpers.

def static_behavior(archetype, num_sims=1, seed=0, sim_ids=None, aggressiveness=0.0, config=None):
    """Ego at the origin heading north at 5 m/s; the traffic vessel 500 m east heading north at 4 m/s."""
    behavior = TrafficBehavior([0, archetype], [0.0, aggressiveness], [0.0, 0.0], [0.0, 4.0],
                               np.full((num_sims, 2), 8.0), config=config, seed=seed, sim_ids=sim_ids)
    eta = np.zeros((num_sims, 2, 3))
    eta[:, 1, 1] = 500.0
    nu = np.zeros((num_sims, 2, 3))
    nu[:, :, 0] = [5.0, 4.0]
    return behavior, eta, nu


ERRATIC = BehaviorConfig(erratic_mean_interval_s=5.0)


def erratic_commands(seed, num_sims=1, sim_ids=None, steps=500):
    behavior, eta, nu = static_behavior(Archetype.ERRATIC, num_sims, seed, sim_ids, config=ERRATIC)
    out = [behavior.step(eta, nu) for _ in range(steps)]
    return np.array([c for c, _ in out]), np.array([s for _, s in out])


def test_erratic_changes_are_poisson_events_reproducible_per_seed_and_sim():
    course, speed = erratic_commands(seed=7, num_sims=3)
    changes = np.abs(np.rad2deg(wrap_pi(np.diff(course[:, :, 1], axis=0))))
    events = changes > 1e-9
    # 50 s at a mean interval of 5 s: about 10 events per sim; each change 15-60 deg, speed within +-30 %.
    assert 3 <= events.sum(axis=0).min() and events.sum(axis=0).max() <= 25
    assert changes[events].min() >= 15.0 - 1e-9 and changes[events].max() <= 60.0 + 1e-9
    assert 0.7 * 4.0 - 1e-9 <= speed[:, :, 1].min() and speed[:, :, 1].max() <= 1.3 * 4.0 + 1e-9
    assert not np.array_equal(course[:, 0, 1], course[:, 1, 1])  # sims differ
    again, _ = erratic_commands(seed=7, num_sims=1, sim_ids=[2])
    np.testing.assert_array_equal(again[:, 0], course[:, 2])  # same seed, same sim: same draws at any batch size
    other, _ = erratic_commands(seed=8, num_sims=3)
    assert not np.array_equal(other[:, :, 1], course[:, :, 1])


def test_aggressive_violations_are_drawn_once_per_encounter_with_the_given_probability():
    num = 2000
    behavior, eta, nu = static_behavior(Archetype.AGGRESSIVE, num, seed=1, aggressiveness=0.3)
    eta[:, 1] = [300.0, -300.0, 0.5 * np.pi]  # from the west, heading east: the ego on its starboard bow
    nu[:, 1, 0] = 5.0
    behavior.set_route(course=[0.0, 0.5 * np.pi], speed=[0.0, 5.0])
    behavior.step(eta, nu)
    assert (behavior.encounter[:, 1] == Encounter.CROSSING_GIVE_WAY).all()
    violating = behavior.violating[:, 1].copy()
    assert abs(violating.mean() - 0.3) < 0.04
    for _ in range(5):  # held for the whole encounter, not redrawn
        behavior.step(eta, nu)
        np.testing.assert_array_equal(behavior.violating[:, 1], violating)
    course, _ = behavior.step(eta, nu)
    assert np.allclose(course[violating, 1], 0.5 * np.pi)  # holds its route course
    assert (wrap_pi(course[~violating, 1] - 0.5 * np.pi) >= np.deg2rad(30.0) - 1e-9).all()  # alters to starboard


def test_overtaking_vessel_keeps_clear_to_starboard_and_violating_toward_turns_to_the_ego():
    behavior, eta, nu = static_behavior(Archetype.COMPLIANT, num_sims=2)
    eta[:, 1] = [-300.0, 0.0, 0.0]  # dead astern of the ego on the same course, 3 m/s faster
    nu[:, 1, 0] = 8.0
    behavior.set_route(course=[0.0, 0.0], speed=[0.0, 8.0])
    behavior.set_route(ids=[1], archetype=[0, Archetype.AGGRESSIVE], aggressiveness=[0.0, 1.0])
    course, speed = behavior.step(eta, nu)
    np.testing.assert_array_equal(behavior.encounter[:, 1], Encounter.OVERTAKING)
    assert np.rad2deg(course[0, 1]) >= 30.0 - 1e-9 and speed[0, 1] == 8.0  # Rule 13: keeps out of the way
    assert course[1, 1] == 0.0  # the violator holds on, straight at the ego's stern
    toward = BehaviorConfig(violation="toward")
    behavior, eta, nu = static_behavior(Archetype.AGGRESSIVE, aggressiveness=1.0, config=toward)
    eta[:, 1] = [300.0, -300.0, 0.5 * np.pi]  # give-way crossing from the west, as above
    nu[:, 1, 0] = 5.0
    behavior.set_route(course=[0.0, 0.5 * np.pi], speed=[0.0, 5.0])
    course, _ = behavior.step(eta, nu)
    assert behavior.violating[0, 1]
    assert np.rad2deg(course[0, 1]) == pytest.approx(135.0)  # the ego's bearing from (300, -300)


def test_stand_on_vessel_takes_rule_17b_action_only_when_configured():
    for action_range, expected in ((0.0, 0.0), (600.0, 90.0)):
        config = BehaviorConfig(stand_on_action_range_m=action_range)
        behavior, eta, nu = static_behavior(Archetype.COMPLIANT, config=config)
        eta[:, 1] = [300.0, 300.0, -0.5 * np.pi]  # from the east heading west: the ego on its port bow
        nu[:, 1, 0] = 5.0
        behavior.set_route(course=[0.0, -0.5 * np.pi], speed=[0.0, 5.0])
        course, _ = behavior.step(eta, nu)
        assert behavior.encounter[0, 1] == Encounter.CROSSING_STAND_ON
        assert np.rad2deg(wrap_pi(course[0, 1] + 0.5 * np.pi)) == pytest.approx(expected)


def test_intercept_course_hand_computed():
    # Own at the origin at 10 m/s; target 100 m east running north at 6 m/s: |(6t, 100)| = 10 t gives t = 12.5 s,
    # aim point (75, 100), course atan2(100, 75) = 53.13 deg.
    course = intercept_course(np.zeros(2), 10.0, np.array([0.0, 100.0]), np.array([6.0, 0.0]), 120.0)
    assert np.rad2deg(course) == pytest.approx(53.130102, abs=1e-6)
    # A faster target running away has no intercept: lead pursuit over range / speed = 10 s.
    course = intercept_course(np.zeros(2), 10.0, np.array([0.0, 100.0]), np.array([0.0, 20.0]), 120.0)
    assert np.rad2deg(course) == pytest.approx(90.0)
    course = intercept_course(np.zeros(2), 10.0, np.array([0.0, 100.0]), np.array([20.0, 0.0]), 120.0)
    assert np.rad2deg(course) == pytest.approx(np.rad2deg(np.arctan2(100.0, 200.0)))


def test_aggressiveness_follows_beta_2_5_and_depends_only_on_the_sim():
    draws = sample_aggressiveness(0, np.arange(4000), 5)
    assert draws.shape == (4000, 5) and 0.0 <= draws.min() and draws.max() <= 1.0
    assert draws.mean() == pytest.approx(2.0 / 7.0, abs=0.01)  # Beta(2, 5) mean
    assert draws.var() == pytest.approx(10.0 / (49.0 * 8.0), abs=0.003)  # a b / ((a + b)^2 (a + b + 1))
    np.testing.assert_array_equal(sample_aggressiveness(0, [17], 5)[0], draws[17])


def test_hull_max_speed_matches_the_vessel_classes():
    world = World([get_vessel(name) for name in SETTLE_CLASSES])
    np.testing.assert_allclose(hull_max_speed(world.hull)[0], [get_vessel(n).max_speed for n in SETTLE_CLASSES])


# ------------------------------------------------------------------------------------------------------------
# Validation.

@pytest.mark.parametrize("kwargs, message", [
    (dict(heading_kp=0.0), r"AutopilotConfig\.heading_kp must be a finite number in \(0, 20\]"),
    (dict(heading_kd=-1.0), r"AutopilotConfig\.heading_kd must be a finite number in \[0, 20\] s"),
    (dict(integral_zone_deg=0.0), r"AutopilotConfig\.integral_zone_deg"),
    (dict(speed_ki=float("nan")), r"AutopilotConfig\.speed_ki"),
    (dict(cog_min_speed_fraction=2.0), r"AutopilotConfig\.cog_min_speed_fraction .*\[0, 1\]"),
    (dict(track_course_over_ground=1), r"AutopilotConfig\.track_course_over_ground must be a bool"),
])
def test_autopilot_config_validation(kwargs, message):
    with pytest.raises(ValueError, match=message):
        AutopilotConfig(**kwargs)


@pytest.mark.parametrize("kwargs, message", [
    (dict(min_alteration_deg=0.0), r"BehaviorConfig\.min_alteration_deg must be a finite number in \(0, 90\]"),
    (dict(min_alteration_deg=60.0, max_alteration_deg=45.0), r"BehaviorConfig\.max_alteration_deg .*\[60, 150\]"),
    (dict(passing_distance_m=-5.0), r"BehaviorConfig\.passing_distance_m"),
    (dict(violation="ram"), r"BehaviorConfig\.violation must be one of \('hold', 'toward'\), got 'ram'"),
    (dict(pursuer_speed="warp"), r"BehaviorConfig\.pursuer_speed"),
    (dict(erratic_mean_interval_s=0.0), r"BehaviorConfig\.erratic_mean_interval_s"),
    (dict(erratic_course_change_deg=(60.0, 15.0)), r"erratic_course_change_deg .* 0 <= low <= high <= 180"),
    (dict(erratic_speed_change=1.0), r"BehaviorConfig\.erratic_speed_change .*\[0, 1\)"),
    (dict(colregs={}), r"BehaviorConfig\.colregs must be a ColregsConfig"),
])
def test_behavior_config_validation(kwargs, message):
    with pytest.raises(ValueError, match=message):
        BehaviorConfig(**kwargs)


@pytest.mark.parametrize("kwargs, message", [
    (dict(archetype=[0, 7]), r"archetype codes must be in .*'compliant'.*got \[0, 7\]"),
    (dict(aggressiveness=[0.0, 1.5]), r"aggressiveness must be in \[0, 1\]"),
    (dict(speed=[0.0, -1.0]), r"speed must be in \[0, inf\]"),
    (dict(course=[0.0, 0.0, 0.0]), r"course has shape \(3,\), expected \(B, V\) = \(2, 2\)"),
    (dict(max_speed=np.ones(2)), r"max_speed must be a \(B, V\) array"),
    (dict(ego_index=2), r"ego_index = 2 must be a vessel slot in \[0, 2\)"),
    (dict(sim_ids=[0]), r"sim_ids must be 2 non-negative integers"),
])
def test_traffic_behavior_input_validation(kwargs, message):
    arguments = dict(archetype=[0, 0], aggressiveness=[0.0, 0.0], course=[0.0, 0.0], speed=[0.0, 1.0],
                     max_speed=np.ones((2, 2)))
    arguments.update(kwargs)
    with pytest.raises(ValueError, match=message):
        TrafficBehavior(**arguments)


def test_controller_and_autopilot_shape_errors():
    behavior = TrafficBehavior([0, 0], [0.0, 0.0], [0.0, 0.0], [0.0, 1.0], np.ones((2, 2)))
    with pytest.raises(ValueError, match=r"behaviour shape \(2, 2\) and autopilot shape \(1, 2\) differ"):
        TrafficController(behavior, Autopilot(np.ones((1, 2)), np.ones((1, 2))))
    with pytest.raises(ValueError, match=r"eta and nu must have shape \(2, 2, 3\)"):
        behavior.step(np.zeros((2, 3, 3)), np.zeros((2, 3, 3)))
    with pytest.raises(ValueError, match=r"Autopilot: max_speed must be > 0 everywhere"):
        Autopilot(np.ones((1, 2)), np.zeros((1, 2)))
