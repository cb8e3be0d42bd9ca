"""The compiled task layer against independent references written here from first principles.

Covered: the encounter tracker's CPA against the closed form, ground velocity against R(psi) nu, the intercept
course against its defining equation, waypoint advance against the step rule written out, the observation of a
hand-built scene against body-frame geometry computed by hand, every observation element changing over an
episode, and a sim stepping bit-identically alone and in a batch *through* auto-resets (mujoco.batch's
``test_lockstep`` pattern).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from usv_mj.colregs import Encounter, EncounterTracker
from usv_mj.geometry import ground_velocity
from usv_mj.scenarios import EgoSpec, MapSpec, ScenarioSpec, TrafficSpec
from usv_mj.tasks import MaritimeEnv, task_config
from usv_mj.tasks.ego_state import advance_waypoints, vessel_ranges
from usv_mj.traffic import BehaviorConfig, TrafficBehavior, intercept_course
from usv_mj.vessels import get_vessel


def moving_targets(rng, num_envs, num_targets, steps, dt=1.0):
    """Own ships and targets on straight tracks, most aimed near a point of the own track (so encounters latch,
    hold and release); target 0 moves with the own ship (no relative motion)."""
    p_own = rng.uniform(-300.0, 300.0, (num_envs, 2))
    v_own = rng.uniform(-6.0, 6.0, (num_envs, 2))
    p_tgt = p_own[:, None] + rng.uniform(-900.0, 900.0, (num_envs, num_targets, 2))
    meet = rng.uniform(60.0, 200.0, (num_envs, num_targets, 1))  # s
    aim = p_own[:, None] + v_own[:, None] * meet + rng.normal(0.0, 60.0, (num_envs, num_targets, 2))
    v_tgt = np.where(rng.random((num_envs, num_targets, 1)) < 0.8, (aim - p_tgt) / meet,
                     rng.uniform(-6.0, 6.0, (num_envs, num_targets, 2)))
    v_tgt[:, 0] = v_own  # no relative motion: tcpa = inf
    psi_own, psi_tgt = np.arctan2(v_own[:, 1], v_own[:, 0]), np.arctan2(v_tgt[..., 1], v_tgt[..., 0])
    for _ in range(steps):
        yield p_own, psi_own, v_own, p_tgt, psi_tgt, v_tgt
        p_own, p_tgt = p_own + v_own * dt, p_tgt + v_tgt * dt


# ------------------------------------------------------------------------------------------------------------
# Encounter tracker, ground velocity, intercept course.

def test_tracker_cpa_equals_the_closed_form_on_straight_tracks():
    """tcpa = -(r . w) / |w|^2, dcpa = |r + w tcpa|, range = |r| (r, w relative position and velocity); with no
    relative motion tcpa = inf and dcpa = range. Every encounter type latches at some point of the run."""
    rng = np.random.default_rng(0)
    tracker = EncounterTracker(64, 6)
    seen = set()
    for p_own, psi_own, v_own, p_tgt, psi_tgt, v_tgt in moving_targets(rng, 64, 6, 300):
        state = tracker.update(p_own, psi_own, v_own, p_tgt, psi_tgt, v_tgt)
        r, w = p_tgt - p_own[:, None], v_tgt - v_own[:, None]
        ww = (w**2).sum(-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            tcpa = np.where(ww > 0, -(r * w).sum(-1) / ww, np.inf)
        dcpa = np.linalg.norm(r + w * np.where(np.isfinite(tcpa), tcpa, 0.0)[..., None], axis=-1)
        np.testing.assert_allclose(tracker.range, np.hypot(r[..., 0], r[..., 1]), rtol=1e-12)
        np.testing.assert_allclose(tracker.tcpa[:, 1:], tcpa[:, 1:], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(tracker.dcpa, dcpa, rtol=1e-9, atol=1e-6)
        assert np.isinf(tracker.tcpa[:, 0]).all()
        seen |= set(np.unique(state).tolist())
    assert seen == {int(e) for e in Encounter}


def test_tracker_with_an_own_ship_per_pair_equals_one_env_per_pair():
    """Each traffic vessel against the ego, (B, V) pairs, equals B V trackers of one pair each."""
    rng = np.random.default_rng(2)
    b, v = 32, 5
    paired, flat = EncounterTracker(b, v), EncounterTracker(b * v, 1)
    for p_own, psi_own, v_own, p_tgt, psi_tgt, v_tgt in moving_targets(rng, b, v, 300):
        # own = the targets (every slot), target = the "own" ship of each env (the ego)
        state = paired.update(p_tgt, psi_tgt, v_tgt, p_own[:, None], psi_own[:, None], v_own[:, None])
        single = flat.update(p_tgt.reshape(-1, 2), psi_tgt.reshape(-1), v_tgt.reshape(-1, 2),
                             np.repeat(p_own, v, 0)[:, None], np.repeat(psi_own, v, 0)[:, None],
                             np.repeat(v_own, v, 0)[:, None])
        np.testing.assert_array_equal(state, single.reshape(b, v))
        np.testing.assert_array_equal(paired.dcpa, flat.dcpa.reshape(b, v))


def test_ground_velocity_is_the_body_velocity_rotated_by_the_heading():
    """Fossen (2021) eq. 2.40 in 3 DOF: [n_dot, e_dot] = R(psi) [u, v]."""
    rng = np.random.default_rng(3)
    eta, nu = rng.normal(size=(7, 5, 3)) * [100.0, 100.0, 3.0], rng.normal(size=(7, 5, 3))
    c, s = np.cos(eta[..., 2]), np.sin(eta[..., 2])
    expected = np.stack([c * nu[..., 0] - s * nu[..., 1], s * nu[..., 0] + c * nu[..., 1]], -1)
    np.testing.assert_allclose(ground_velocity(eta, nu), expected, rtol=1e-12, atol=1e-12)


def test_intercept_course_meets_the_target_where_an_intercept_exists():
    """The course c and the root t satisfy p_own + U t (cos c, sin c) = p_tgt + v_tgt t: with U faster than the
    target an intercept always exists, and the target's position at the intercept lies on the course line at
    distance U t."""
    rng = np.random.default_rng(4)
    p_own, p_tgt = rng.uniform(-500, 500, (200, 2)), rng.uniform(-500, 500, (200, 2))
    v_tgt = rng.uniform(-4, 4, (200, 2))
    speed = np.hypot(*v_tgt.T) + rng.uniform(0.5, 4.0, 200)
    course = intercept_course(p_own, speed, p_tgt, v_tgt, 1e6)
    r = p_tgt - p_own
    a, b, c = (v_tgt**2).sum(1) - speed**2, 2 * (r * v_tgt).sum(1), (r**2).sum(1)
    t = (-b - np.sqrt(b * b - 4 * a * c)) / (2 * a)  # a < 0: the one positive root
    meet = p_tgt + v_tgt * t[:, None]
    heading = np.stack([np.cos(course), np.sin(course)], -1)
    np.testing.assert_allclose(p_own + speed[:, None] * t[:, None] * heading, meet, rtol=1e-9, atol=1e-6)


def test_behavior_takes_known_ground_velocities():
    def behavior():
        rng = np.random.default_rng(5)
        shape = (24, 6)
        return TrafficBehavior(archetype=rng.integers(0, 4, shape), aggressiveness=rng.uniform(0, 1, shape),
                               course=rng.uniform(-np.pi, np.pi, shape), speed=rng.uniform(0, 6, shape),
                               max_speed=rng.uniform(4, 8, shape), config=BehaviorConfig(), seed=5,
                               control_dt=0.5), rng

    given, rng = behavior()
    derived, _ = behavior()
    b, v = given.shape
    eta = np.concatenate([rng.uniform(-600, 600, (b, v, 2)), rng.uniform(-np.pi, np.pi, (b, v, 1))], -1)
    nu = rng.normal(size=(b, v, 3))
    for _ in range(20):
        expected = derived.step(eta, nu)
        np.testing.assert_array_equal(given.step(eta, nu, ground_velocity(eta, nu)), expected)
    with pytest.raises(ValueError, match="velocity must have shape"):
        given.step(eta, nu, np.zeros((b, v, 3)))


# ------------------------------------------------------------------------------------------------------------
# Waypoints and ranges.

def test_waypoints_advance_by_the_step_rule():
    """advance_waypoints against the rule written out: move to the next waypoint when within the radius of the
    current one (not past the last); the progress distance before the step is measured to the new target;
    the goal is the last waypoint within the radius; the path length sums the step lengths."""
    rng = np.random.default_rng(10)
    b, m, radius = 32, 5, 40.0
    waypoints = np.cumsum(rng.uniform(20.0, 120.0, (b, m, 2)), axis=1)
    num_waypoints = rng.integers(1, m + 1, b)
    index, path_length = np.zeros(b, np.int64), np.zeros(b)
    position = np.zeros((b, 2))
    distance = np.linalg.norm(waypoints[np.arange(b), index] - position, axis=-1)
    old_index, old_distance, old_length = index.copy(), distance.copy(), path_length.copy()
    goals = 0
    for _ in range(150):
        target = waypoints[np.arange(b), index]
        step = target - position
        previous, position = position, position + 15.0 * step / np.maximum(np.linalg.norm(step, axis=-1), 1.0)[:, None]
        before, goal = advance_waypoints(position, previous, waypoints, num_waypoints, index, distance, path_length,
                                         radius)

        def to_waypoint(p, k):
            return np.linalg.norm(waypoints[np.arange(b), k] - p, axis=-1)

        old_length += np.linalg.norm(position - previous, axis=-1)
        advance = (to_waypoint(position, old_index) < radius) & (old_index < num_waypoints - 1)
        old_index = old_index + advance
        old_before = np.where(advance, to_waypoint(previous, old_index), old_distance)
        old_distance = to_waypoint(position, old_index)
        old_goal = (old_index == num_waypoints - 1) & (old_distance < radius)
        np.testing.assert_array_equal(index, old_index)
        np.testing.assert_array_equal(goal, old_goal)
        for new, old in ((before, old_before), (distance, old_distance), (path_length, old_length)):
            np.testing.assert_array_equal(new, old)
        goals += goal.sum()
    assert goals > 0 and (index == num_waypoints - 1).all()


def test_vessel_ranges_are_centre_distances_to_the_ego():
    eta = np.random.default_rng(11).normal(size=(9, 5, 3)) * 500.0
    expected = np.hypot(eta[:, 1:, 0] - eta[:, :1, 0], eta[:, 1:, 1] - eta[:, :1, 1])
    np.testing.assert_allclose(vessel_ranges(eta), expected, rtol=1e-15)


# ------------------------------------------------------------------------------------------------------------
# The observation of a hand-built scene.

CIRCLE = (300.0, 450.0, 25.0)


def scene_spec() -> ScenarioSpec:
    """The ego heading 0.3 rad, a workboat coming south across its bow, one circle, a three-waypoint path."""
    ego = EgoSpec(vessel="usv16", start=(300.0, 300.0), heading=0.3, speed=5.0, goal=(900.0, 500.0))
    vessel = TrafficSpec(vessel="workboat", position=(650.0, 420.0), heading=math.pi, speed=4.0)
    return ScenarioSpec(static_map=MapSpec(circles=(CIRCLE,)), ego=ego, traffic=(vessel,),
                        reference_path=((300.0, 300.0), (360.0, 320.0), (900.0, 500.0)))


def scene_env() -> MaritimeEnv:
    config = task_config("open_ocean", max_traffic=1, max_obstacles=1, observe_truth=True, time_limit_s=60.0)
    return MaritimeEnv(config, num_envs=1, seed=0, scenarios=[scene_spec()], auto_reset=False)


def body(vector: np.ndarray, psi: float) -> np.ndarray:
    """An NED vector in the body frame [ahead, starboard]: R(psi)^T v."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([c * vector[0] + s * vector[1], -s * vector[0] + c * vector[1]])


def test_observation_of_a_hand_built_scene_is_its_geometry():
    """The ego, task and entity features of the observation against the module docstring's definitions,
    computed here from the true state (observe_truth: no noise) after a few steps."""
    env = scene_env()
    for _ in range(5):
        observation = env.step(np.array([[0.2, 0.6]])).observation
    eta, nu = env.world.eta()[0], env.world.nu()[0]
    top_speed = get_vessel("usv16").max_speed
    ego_velocity = np.array([math.cos(eta[0, 2]) * nu[0, 0] - math.sin(eta[0, 2]) * nu[0, 1],
                             math.sin(eta[0, 2]) * nu[0, 0] + math.cos(eta[0, 2]) * nu[0, 1]])
    psi = eta[0, 2]
    shaft = env.world.shaft_speed()[0, 0] / get_vessel("usv16").n_max
    expected_ego = [nu[0, 0] / top_speed, nu[0, 1] / top_speed, nu[0, 2] / math.radians(10.0), math.sin(psi),
                    math.cos(psi), shaft[0], shaft[1], 0.2, 0.6]
    np.testing.assert_allclose(observation["ego"][0], expected_ego, rtol=1e-5, atol=1e-6)

    # Task: the waypoints are the path after the start; the ego, 30 m out, still heads for the first of two.
    waypoint, previous, goal = np.array([360.0, 320.0]), np.array([300.0, 300.0]), np.array([900.0, 500.0])
    offset, leg = waypoint - eta[0, :2], waypoint - previous
    bearing = math.atan2(offset[1], offset[0]) - psi
    cross = (leg[0] * (eta[0, 1] - previous[1]) - leg[1] * (eta[0, 0] - previous[0])) / np.linalg.norm(leg)
    expected_task = [np.linalg.norm(offset) / 1000.0, math.sin(bearing), math.cos(bearing), cross / 100.0, 0.0,
                     np.linalg.norm(goal - eta[0, :2]) / 1000.0]
    np.testing.assert_allclose(observation["task"][0], expected_task, rtol=1e-5, atol=1e-6)

    # Entities: ego, the workboat, the circle. Relative position and velocity in the body frame.
    vessel_velocity = np.array([math.cos(eta[1, 2]) * nu[1, 0] - math.sin(eta[1, 2]) * nu[1, 1],
                                math.sin(eta[1, 2]) * nu[1, 0] + math.cos(eta[1, 2]) * nu[1, 1]])
    entities = observation["entities"][0]
    assert observation["entity_mask"][0].tolist() == [True, True, True]
    for k, (position, velocity, size, radius) in enumerate([
            (eta[1, :2], vessel_velocity, get_vessel("workboat").length, 0.0),
            (np.array(CIRCLE[:2]), np.zeros(2), 2 * CIRCLE[2], CIRCLE[2])], start=1):
        r, w = position - eta[0, :2], velocity - ego_velocity
        tcpa = -(r @ w) / (w @ w)
        dcpa = max(np.linalg.norm(r + w * tcpa) - radius, 0.0)
        kind = [0.0, 1.0, 0.0] if k == 1 else [0.0, 0.0, 1.0]
        expected = [*body(r, psi) / 1000.0, *body(w, psi) / top_speed, size / 100.0, *kind,
                    min(max(tcpa / 120.0, -1.0), 1.0) if tcpa > 0 else 1.0, min(dcpa / 1000.0, 1.0)]
        np.testing.assert_allclose(entities[k, :10], expected, rtol=1e-5, atol=1e-6, err_msg=f"token {k}")
    np.testing.assert_allclose(entities[0, :10], [0, 0, 0, 0, 16.0 / 100.0, 1, 0, 0, 0, 0], atol=1e-6)
    assert entities[1, 10:].sum() == 1.0 and entities[2, 10:].sum() == 0.0  # one encounter code, vessels only


def test_no_observation_element_is_constant_over_an_episode():
    """Over one episode of the hand-built scene with varying commands, every element of ``ego`` and ``task``
    and every moving feature (relative position, velocity, tcpa, dcpa) of the vessel and obstacle tokens
    changes. Constant by definition, and not checked: the ego token's features relative to itself, sizes and
    kind one-hots, and ``z_dyn`` (the episode's dynamics)."""
    env = scene_env()
    observations = [env.reset()]
    for k in range(200):
        t = 0.1 * k
        action = np.array([[0.3 * math.sin(2 * math.pi * t / 6.0), 0.6 + 0.3 * math.sin(2 * math.pi * t / 5.0)]])
        result = env.step(action)
        if result.terminated[0] or result.truncated[0]:
            break
        observations.append({key: value.copy() for key, value in result.observation.items()})
    assert len(observations) > 100
    stacked = {key: np.stack([o[key][0] for o in observations]) for key in ("ego", "task", "entities")}
    for key in ("ego", "task"):
        constant = np.flatnonzero(np.ptp(stacked[key], axis=0) == 0.0)
        assert constant.size == 0, f"{key} elements {constant.tolist()} are constant over the episode"
    moving = [0, 1, 2, 3, 8, 9]  # relative position, relative velocity, tcpa, dcpa
    for token in (1, 2):
        constant = [f for f in moving if np.ptp(stacked["entities"][:, token, f]) == 0.0]
        assert not constant, f"token {token} features {constant} are constant over the episode"


# ------------------------------------------------------------------------------------------------------------
# Lockstep.

def test_a_sim_steps_alike_alone_and_in_a_batch_through_auto_resets():
    """Sim 2 of a B = 3 env and a B = 1 env with sim_ids=[2] play the same episodes bit for bit, across the
    auto-resets of a 4 s time limit (new scenarios, traffic, domain draws and sensor streams each episode)."""
    config = task_config("port", time_limit_s=4.0)
    batch = MaritimeEnv(config, num_envs=3, seed=4)
    alone = MaritimeEnv(config, num_envs=1, seed=4, sim_ids=[2])
    rng = np.random.default_rng(9)
    resets = 0
    for _ in range(100):
        action = rng.uniform(-1, 1, (3, 2))
        a, b = batch.step(action), alone.step(action[2:])
        for key in a.observation:
            np.testing.assert_array_equal(a.observation[key][2], b.observation[key][0], err_msg=key)
        for key in a.terms:
            np.testing.assert_array_equal(a.terms[key][2], b.terms[key][0], err_msg=key)
        np.testing.assert_array_equal(a.reward[2], b.reward[0])
        np.testing.assert_array_equal(a.terminated[2], b.terminated[0])
        np.testing.assert_array_equal(a.truncated[2], b.truncated[0])
        np.testing.assert_array_equal(batch.world.eta()[2], alone.world.eta()[0])
        if b.terminated[0] or b.truncated[0]:
            resets += 1
            for key in a.final_observation:
                np.testing.assert_array_equal(a.final_observation[key][2], b.final_observation[key][0])
            assert batch.scenarios[2] == alone.scenarios[0]
    assert resets >= 2 and alone.episode[0] == resets
