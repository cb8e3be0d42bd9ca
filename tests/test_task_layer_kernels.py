"""The compiled task layer against its former numpy code (tests/reference_task_*.py), on random inputs.

Covered: the encounter tracker (latching, release, invalid slots, no relative motion, an own ship per pair),
the traffic autopilot, behaviours and geometry, the observation, the COLREGs reward term, the compliance
recorder and whole task steps. Discrete results (codes, verdicts, decisions) must agree exactly; numbers to
round-off (the kernels use sqrt(x² + y²) where numpy used hypot, and sum in another order).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

import reference_task_env as ref_env
import reference_task_layer as ref

from usv_mj.colregs import ColregsConfig, ComplianceRecorder, EncounterTracker
from usv_mj.tasks import MaritimeEnv, rewards, task_config
from usv_mj.tasks.ego_state import advance_waypoints, vessel_ranges
from usv_mj.tasks.observations import encode
from usv_mj.traffic import (
    Autopilot,
    AutopilotConfig,
    BehaviorConfig,
    TrafficBehavior,
    ground_velocity,
    intercept_course,
)
from usv_mj.tasks.trg import attention_adjacency

RTOL, ATOL = 1e-12, 1e-9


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


def assert_same_tracker(new, old):
    np.testing.assert_array_equal(new.state, old.state)
    for name in ("tcpa", "dcpa", "range"):
        np.testing.assert_allclose(getattr(new, name), getattr(old, name), rtol=RTOL, atol=ATOL)


# ------------------------------------------------------------------------------------------------------------
# Encounter tracker.

def test_tracker_matches_the_reference_through_latching_and_release():
    rng = np.random.default_rng(0)
    new, old = EncounterTracker(64, 6), ref.ReferenceEncounterTracker(64, 6)
    seen = set()
    for step, args in enumerate(moving_targets(rng, 64, 6, 400)):
        valid = rng.random((64, 6)) < 0.95  # slots drop out now and then: reset to NONE
        state = new.update(*args, valid=valid)
        np.testing.assert_array_equal(state, old.update(*args, valid=valid))
        assert_same_tracker(new, old)
        seen |= set(np.unique(state).tolist())
        if step == 200:
            mask = np.arange(64) % 3 == 0
            new.reset(mask), old.reset(mask)
    assert seen == set(range(6))  # every encounter type latched at some point
    assert np.isinf(new.tcpa[:, 0]).all()  # no relative motion


def test_tracker_without_valid_mask_and_with_broadcast_targets():
    rng = np.random.default_rng(1)
    new, old = EncounterTracker(16, 4), ref.ReferenceEncounterTracker(16, 4)
    for p_own, psi_own, v_own, p_tgt, psi_tgt, v_tgt in moving_targets(rng, 16, 4, 100):
        args = (p_own, psi_own, v_own, p_tgt[:, :1], psi_tgt[:, :1], v_tgt)  # one target position for all
        np.testing.assert_array_equal(new.update(*args), old.update(*args))
        assert_same_tracker(new, old)


def test_tracker_with_an_own_ship_per_pair_equals_one_env_per_pair():
    """Each traffic vessel against the ego, (B, V) pairs, as the former (B V, 1) layout of the behaviour."""
    rng = np.random.default_rng(2)
    b, v = 32, 5
    new, old = EncounterTracker(b, v), ref.ReferenceEncounterTracker(b * v, 1)
    for p_own, psi_own, v_own, p_tgt, psi_tgt, v_tgt in moving_targets(rng, b, v, 300):
        # own = the targets (every slot), target = the "own" ship of each env (the ego)
        state = new.update(p_tgt, psi_tgt, v_tgt, p_own[:, None], psi_own[:, None], v_own[:, None])
        flat = old.update(p_tgt.reshape(-1, 2), psi_tgt.reshape(-1), v_tgt.reshape(-1, 2),
                          np.repeat(p_own, v, 0)[:, None], np.repeat(psi_own, v, 0)[:, None],
                          np.repeat(v_own, v, 0)[:, None])
        np.testing.assert_array_equal(state, flat.reshape(b, v))
        np.testing.assert_allclose(new.dcpa, old.dcpa.reshape(b, v), rtol=RTOL, atol=ATOL)


# ------------------------------------------------------------------------------------------------------------
# Traffic: geometry, autopilot, behaviours.

def test_ground_velocity_and_intercept_course_match_the_reference():
    rng = np.random.default_rng(3)
    eta, nu = rng.normal(size=(7, 5, 3)) * [100.0, 100.0, 3.0], rng.normal(size=(7, 5, 3))
    np.testing.assert_array_equal(ground_velocity(eta, nu), ref.ground_velocity(eta, nu))
    p_own, p_tgt = rng.uniform(-500, 500, (200, 2)), rng.uniform(-500, 500, (200, 2))
    v_tgt, speed = rng.uniform(-8, 8, (200, 2)), rng.uniform(0, 8, 200)
    speed[:20] = np.hypot(*v_tgt[:20].T)  # |v_tgt| = U: the linear case
    speed[20:30] = 0.0  # floored at 1e-6 m/s
    p_tgt[30:35] = p_own[30:35]  # zero range
    for args in ((p_own, speed, p_tgt, v_tgt, 120.0), (p_own, 5.0, p_tgt, v_tgt, 30.0),
                 (np.zeros(2), 10.0, np.array([0.0, 100.0]), np.array([6.0, 0.0]), 120.0)):
        np.testing.assert_allclose(intercept_course(*args), ref.intercept_course(*args), rtol=RTOL, atol=1e-12)


@pytest.mark.parametrize("config", [AutopilotConfig(), AutopilotConfig(track_course_over_ground=True)])
def test_autopilot_matches_the_reference_over_many_steps(config):
    rng = np.random.default_rng(4)
    shape = (16, 6)
    length, max_speed = rng.uniform(2, 60, shape), rng.uniform(2, 10, shape)
    new, old = Autopilot(length, max_speed, config), ref.ReferenceAutopilot(length, max_speed, config)
    for _ in range(200):
        eta = np.concatenate([rng.uniform(-100, 100, (*shape, 2)), rng.uniform(-4, 4, (*shape, 1))], -1)
        nu = rng.normal(size=(*shape, 3)) * [3.0, 0.5, 0.1]
        course, speed = rng.uniform(-4, 4, shape), rng.uniform(-2, 12, shape)  # speeds beyond [0, u_max]
        course[0] = eta[0, :, 2] + 0.05  # within the integral zone
        active = rng.random(shape) < 0.8
        np.testing.assert_allclose(new(eta, nu, course, speed, active), old(eta, nu, course, speed, active),
                                   rtol=RTOL, atol=1e-12)
        np.testing.assert_allclose(new.heading_integral, old.heading_integral, rtol=RTOL, atol=1e-12)
        np.testing.assert_allclose(new.speed_integral, old.speed_integral, rtol=RTOL, atol=1e-12)
    assert (new.heading_integral != 0).any() and (new.speed_integral != 0).any()


def behavior_pair(config, num_sims=24, num_vessels=6, seed=5):
    rng = np.random.default_rng(seed)
    shape = (num_sims, num_vessels)
    kwargs = {"archetype": rng.integers(0, 4, shape), "aggressiveness": rng.uniform(0, 1, shape),
              "course": rng.uniform(-np.pi, np.pi, shape), "speed": rng.uniform(0, 6, shape),
              "max_speed": rng.uniform(4, 8, shape), "config": config, "seed": seed, "control_dt": 0.5}
    kwargs["speed"][:, 1] = 0.0  # zero speed: no relative motion against a resting ego
    return TrafficBehavior(**kwargs), ref.ReferenceTrafficBehavior(**kwargs), rng


@pytest.mark.parametrize("config", [
    BehaviorConfig(erratic_mean_interval_s=5.0),
    BehaviorConfig(violation="toward", stand_on_action_range_m=400.0, adversarial_speed="nominal"),
])
def test_behavior_matches_the_reference_on_random_traffic(config):
    """Vessels follow their commands kinematically; every archetype, encounter and alteration appears."""
    new, old, rng = behavior_pair(config)
    b, v = new.shape
    eta = np.concatenate([rng.uniform(-600, 600, (b, v, 2)), rng.uniform(-np.pi, np.pi, (b, v, 1))], -1)
    nu = np.zeros((b, v, 3))
    nu[:, 0, 0], nu[:, 1:, 0] = rng.uniform(0, 4, b), new.speed[:, 1:]
    nu[:5, 0, 0] = 0.0  # a resting ego
    seen_codes, altered = set(), False
    for step in range(300):
        course, speed = new.step(eta, nu)
        course_ref, speed_ref = old.step(eta, nu)
        np.testing.assert_allclose(course, course_ref, rtol=RTOL, atol=1e-12)
        np.testing.assert_allclose(speed, speed_ref, rtol=RTOL, atol=1e-12)
        for name in ("encounter", "violating"):
            np.testing.assert_array_equal(getattr(new, name), getattr(old, name))
        for name in ("alteration", "course_offset", "speed_factor"):
            np.testing.assert_allclose(getattr(new, name), getattr(old, name), rtol=RTOL, atol=1e-12)
        np.testing.assert_allclose(new.range_to_ego, old.range_to_ego, rtol=RTOL)
        seen_codes |= set(np.unique(new.encounter).tolist())
        altered |= bool((new.alteration > 0).any())
        heading = course.copy()
        eta = eta + 0.5 * np.stack([speed * np.cos(heading), speed * np.sin(heading), np.zeros_like(speed)], -1)
        eta[..., 2], nu[..., 0] = heading, speed
        if step == 150:
            new.reset([0, 3]), old.reset([0, 3])
    assert len(seen_codes) >= 5 and altered


def test_behavior_takes_known_ground_velocities():
    new, _, rng = behavior_pair(BehaviorConfig())
    b, v = new.shape
    eta = np.concatenate([rng.uniform(-600, 600, (b, v, 2)), rng.uniform(-np.pi, np.pi, (b, v, 1))], -1)
    nu = rng.normal(size=(b, v, 3))
    twin, _, _ = behavior_pair(BehaviorConfig())
    for _ in range(20):
        expected = twin.step(eta, nu)
        np.testing.assert_array_equal(new.step(eta, nu, ground_velocity(eta, nu)), expected)
    with pytest.raises(ValueError, match="velocity must have shape"):
        new.step(eta, nu, np.zeros((b, v, 3)))


# ------------------------------------------------------------------------------------------------------------
# Task layer: reward term, recorder, observation, whole steps.

def test_colregs_reward_matches_the_reference():
    rng = np.random.default_rng(6)
    config = rewards.RewardConfig()
    for _ in range(50):
        code = rng.integers(0, 6, (64, 12)).astype(np.int8)
        code[:8] = 0  # no encounter: 0
        yaw_rate, ranges = rng.normal(0, 0.1, 64), rng.uniform(0, 300, (64, 12))
        np.testing.assert_allclose(rewards.colregs(code, yaw_rate, ranges, config),
                                   ref_env.colregs(code, yaw_rate, ranges, config), rtol=1e-12, atol=1e-15)


def test_waypoints_advance_like_the_former_step():
    """advance_waypoints against the former lines of MaritimeEnv.step (ReferenceMaritimeEnv.step)."""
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

        def former(p, k):  # MaritimeEnv._waypoint_distance with the waypoint index k
            return np.linalg.norm(waypoints[np.arange(b), k] - p, axis=-1)

        old_length += np.linalg.norm(position - previous, axis=-1)
        advance = (former(position, old_index) < radius) & (old_index < num_waypoints - 1)
        old_index = old_index + advance
        old_before = np.where(advance, former(previous, old_index), old_distance)
        old_distance = former(position, old_index)
        old_goal = (old_index == num_waypoints - 1) & (old_distance < radius)
        np.testing.assert_array_equal(index, old_index)
        np.testing.assert_array_equal(goal, old_goal)
        for new, old in ((before, old_before), (distance, old_distance), (path_length, old_length)):
            np.testing.assert_array_equal(new, old)
        goals += goal.sum()
    assert goals > 0 and (index == num_waypoints - 1).all()


def test_vessel_ranges_equal_the_former_norm():
    eta = np.random.default_rng(11).normal(size=(9, 5, 3)) * 500.0
    np.testing.assert_array_equal(vessel_ranges(eta), np.linalg.norm(eta[:, 1:, :2] - eta[:, :1, :2], axis=-1))


def test_recorder_judges_like_the_reference():
    rng = np.random.default_rng(7)
    config = ColregsConfig()
    tracker = EncounterTracker(24, 4, config)
    new, old = ComplianceRecorder(24, 4, config), ref_env.ReferenceComplianceRecorder(24, 4, config)
    for step, (p_own, psi_own, v_own, p_tgt, psi_tgt, v_tgt) in enumerate(moving_targets(rng, 24, 4, 300)):
        code = tracker.update(p_own, psi_own, v_own, p_tgt, psi_tgt, v_tgt)
        args = (step * 1.0, code, p_own, psi_own, v_own, p_tgt, psi_tgt)
        assert new.record(*args) == old.record(*args)
    assert new.finish() == old.finish()
    assert len(new.records) > 10 and new.records == old.records


@pytest.fixture(scope="module")
def busy():
    from env import busy_scenarios

    return busy_scenarios(4), task_config("port", max_traffic=12, max_obstacles=10, time_limit_s=40.0)


@pytest.mark.parametrize("scene", ["busy", "edge_case"])
def test_task_steps_match_the_reference(busy, scene):
    """Traffic, trackers, waypoints, clearances, rewards and observations of whole steps, with auto-resets;
    the edge cases add sudden swerves (adversarial intercepts), ghost vessels, sensor dropouts, current surges."""
    scenarios, config = busy if scene == "busy" else (None, task_config("edge_case", time_limit_s=40.0))
    new = MaritimeEnv(config, num_envs=6, seed=1, scenarios=scenarios)
    old = ref_env.ReferenceMaritimeEnv(config, num_envs=6, seed=1, scenarios=scenarios)
    assert isinstance(old.traffic.behavior, ref.ReferenceTrafficBehavior)
    rng = np.random.default_rng(8)
    for _ in range(420):  # past the 40 s time limit: every sim resets once
        action = np.clip(np.array([0.0, 0.6]) + rng.normal(0.0, 0.4, (6, 2)), -1.0, 1.0)
        a, b = new.step(action), old.step(action)
        for key in a.observation:
            np.testing.assert_allclose(a.observation[key], b.observation[key], rtol=1e-6, atol=1e-6, err_msg=key)
        np.testing.assert_allclose(a.reward, b.reward, rtol=1e-12, atol=1e-12)
        for key in a.terms:
            np.testing.assert_allclose(a.terms[key], b.terms[key], rtol=1e-12, atol=1e-12, err_msg=key)
        np.testing.assert_array_equal(a.terminated, b.terminated)
        np.testing.assert_array_equal(a.truncated, b.truncated)
        assert [e["outcome"] for e in a.episodes] == [e["outcome"] for e in b.episodes]
        assert [e["encounters_judged"] for e in a.episodes] == [e["encounters_judged"] for e in b.episodes]
        for tracker in ("ego_tracker", "true_tracker"):
            np.testing.assert_array_equal(getattr(new, tracker).state, getattr(old, tracker).state)
        np.testing.assert_array_equal(new.traffic.behavior.encounter, old.traffic.behavior.encounter)
    assert new.episode.min() >= 1  # the auto-resets happened
    assert (new.ego_tracker.state != 0).any()


def test_encode_matches_the_reference_with_invalid_slots(busy):
    scenarios, config = busy
    env = MaritimeEnv(config, num_envs=4, seed=2, scenarios=scenarios)
    for _ in range(30):
        env.step(np.tile([0.1, 0.7], (4, 1)))
    perception, trg, code = env.perception, env.trg, env.ego_tracker.state
    assert not trg.valid.all()
    adjacency = attention_adjacency(trg)
    a, b = encode(perception, trg, adjacency, env, code), ref_env.encode(perception, trg, adjacency, env, code)
    assert a.keys() == b.keys()
    for key in a:
        assert a[key].dtype == b[key].dtype and a[key].shape == b[key].shape
        np.testing.assert_allclose(a[key], b[key], rtol=1e-6, atol=1e-7, err_msg=key)


def test_a_sim_steps_alike_alone_and_in_a_batch(busy):
    scenarios, config = busy
    batch = MaritimeEnv(config, num_envs=3, seed=4, scenarios=scenarios)
    alone = MaritimeEnv(config, num_envs=1, seed=4, scenarios=scenarios, sim_ids=[2])
    rng = np.random.default_rng(9)
    for _ in range(60):
        action = rng.uniform(-1, 1, (3, 2))
        a, b = batch.step(action), alone.step(action[2:])
        for key in a.observation:
            np.testing.assert_array_equal(a.observation[key][2], b.observation[key][0], err_msg=key)
        np.testing.assert_array_equal(a.reward[2], b.reward[0])
