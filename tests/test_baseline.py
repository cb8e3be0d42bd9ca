"""The classical baseline (usv_mj.control): LOS guidance, COLREGs velocity obstacles and batching.

Four hand-built scenarios on an open 1 km map (usv16 ego heading north at its 6.1 m/s cruise speed, still calm
water) run together in one batched env, once per module: empty water, a head-on workboat, a workboat crossing from
starboard (the ego gives way) and a circle on the reference path. Both traffic vessels are "aggressive" with
aggressiveness 1: they never give way, so the ego alone must keep clear.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from usv_mj.colregs import Verdict
from usv_mj.control import BaselineConfig, BaselineController, los_course
from usv_mj.geometry import wrap_pi
from usv_mj.scenarios import EgoSpec, MapSpec, ScenarioSpec, TrafficSpec
from usv_mj.tasks.registry import task_config
from usv_mj.tasks.core import MaritimeEnv

START, GOAL = (100.0, 500.0), (440.0, 500.0)
EGO_SPEED = 6.1  # m/s, 0.7 x the usv16's top speed


def _scenario(traffic=(), circles=(), index=0) -> ScenarioSpec:
    ego = EgoSpec(vessel="usv16", start=START, heading=0.0, speed=EGO_SPEED, goal=GOAL)
    return ScenarioSpec(static_map=MapSpec(size=(1000.0, 1000.0), circles=circles), ego=ego,
                        reference_path=(START, GOAL), traffic=tuple(traffic), index=index)


def _holding(position, heading, speed) -> TrafficSpec:
    return TrafficSpec(vessel="workboat", position=position, heading=heading, speed=speed, behaviour="aggressive",
                       aggressiveness=1.0, encounter="crossing")


# Head-on: 5 m/s southbound on the ego's track, CPA after about 300 / 11.1 = 27 s.
HEAD_ON = _scenario([_holding((400.0, 500.0), math.pi, 5.0)], index=1)
# Crossing from starboard, westbound at 5 m/s: both reach (290, 500) after 190 / 6.1 = 31 s.
CROSSING = _scenario([_holding((290.0, 500.0 + 5.0 * 31.0), -0.5 * math.pi, 5.0)], index=2)
# A circle of 20 m radius across the straight reference path.
CIRCLE = _scenario(circles=((270.0, 500.0, 20.0),), index=3)
SCENARIOS = [_scenario(), HEAD_ON, CROSSING, CIRCLE]


@pytest.fixture(scope="module")
def runs():
    """First episode of each hand-built scenario: true ego and target tracks, metrics, compliance records."""
    env = MaritimeEnv(task_config("open_ocean", time_limit_s=120.0), num_envs=len(SCENARIOS), seed=0,
                      scenarios=SCENARIOS)
    controller = BaselineController()
    ego, target, info = [], [], [None] * len(SCENARIOS)
    while any(i is None for i in info):
        eta = env.world.eta()
        ego.append(eta[:, 0].copy())
        target.append(eta[:, 1].copy())
        for episode in env.step(controller(env)).episodes:
            if info[episode["env"]] is None:
                info[episode["env"]] = episode
    records = [[r for r in env.compliance.records if r.env == i and r.start_time < info[i]["time_s"]]
               for i in range(len(SCENARIOS))]
    return np.array(ego), np.array(target), info, records


def _until_end(track, info):
    return track[: int(round(info["time_s"] / 0.1))]


def test_reaches_the_goal_in_empty_water(runs):
    ego, _, info, _ = runs
    assert info[0]["outcome"] == "success"
    # 340 m at 6.1 m/s is 56 s; LOS keeps the track straight: the path is at most 2 % longer.
    assert info[0]["time_s"] < 70.0
    assert info[0]["path_length"] < 1.02 * 340.0
    assert np.abs(_until_end(ego[:, 0], info[0])[:, 1] - 500.0).max() < 5.0


def test_head_on_alters_to_starboard_and_passes_port_to_port(runs):
    ego, target, info, records = runs
    assert info[1]["outcome"] == "success"
    own, other = _until_end(ego[:, 1], info[1]), _until_end(target[:, 1], info[1])
    gap = np.linalg.norm(other[:, :2] - own[:, :2], axis=-1)
    k = int(np.argmin(gap))
    assert gap[k] > 40.0
    heading_change = np.rad2deg(wrap_pi(own[:k, 2] - own[0, 2]))
    assert heading_change.max() > 15.0 and heading_change.min() > -5.0  # starboard, never to port
    bearing = np.arctan2(*(other[k, :2] - own[k, :2])[::-1]) - own[k, 2]
    assert wrap_pi(bearing) < 0.0  # the target passes on the ego's port side
    judged = [r for r in records[1] if r.result.verdict != Verdict.NOT_APPLICABLE]
    assert judged and all(r.result.passed for r in judged), [r.result.reason for r in judged]


def test_gives_way_astern_of_a_crossing_vessel(runs):
    ego, target, info, records = runs
    assert info[2]["outcome"] == "success"
    own, other = _until_end(ego[:, 2], info[2]), _until_end(target[:, 2], info[2])
    # When the ego crosses the target's (westbound) track line, the target is already to its west: astern.
    k = int(np.argmax(own[:, 0] >= other[:, 0]))
    assert own[k, 0] >= other[k, 0] and other[k, 1] < own[k, 1] - 20.0
    assert np.linalg.norm(other[:, :2] - own[:, :2], axis=-1).min() > 40.0
    judged = [r for r in records[2] if r.result.verdict != Verdict.NOT_APPLICABLE]
    assert [r.result.encounter for r in judged] == ["crossing_give_way"]
    assert judged[0].result.passed, judged[0].result.reason


def test_avoids_a_circle_on_its_path(runs):
    ego, _, info, _ = runs
    assert info[3]["outcome"] == "success"
    track = _until_end(ego[:, 3], info[3])
    clearance = np.linalg.norm(track[:, :2] - [270.0, 500.0], axis=-1) - 20.0
    assert clearance.min() > 8.0  # the hull (half-length 8 m) never touches it


def test_batched_decisions_equal_single_env_decisions():
    config, steps = task_config("port"), 120
    env = MaritimeEnv(config, num_envs=2, seed=3)
    controller = BaselineController()
    batched = []
    for _ in range(steps):
        action = controller(env)
        batched.append(action)
        env.step(action)
    batched = np.array(batched)
    for i in range(2):
        single_env = MaritimeEnv(config, num_envs=1, seed=3, sim_ids=[i])
        single = BaselineController()
        actions = []
        for _ in range(steps):
            action = single(single_env)
            actions.append(action[0])
            single_env.step(action)
        np.testing.assert_array_equal(np.array(actions), batched[:, i])


def test_los_course_hand_computed():
    start, end = np.array([[0.0, 0.0]]), np.array([[100.0, 0.0]])  # a northbound leg
    # 10 m to starboard (east) of the leg with Δ = 10 m: aim at (10, 0), course atan2(-10, 10) = -45 deg.
    course, cross = los_course(np.array([[0.0, 10.0]]), start, end, 10.0)
    assert np.rad2deg(course[0]) == pytest.approx(-45.0) and cross[0] == pytest.approx(10.0)
    # Past the end of the leg the aim is the waypoint itself: from (120, 0), due south.
    course, _ = los_course(np.array([[120.0, 0.0]]), start, end, 10.0)
    assert abs(np.rad2deg(course[0])) == pytest.approx(180.0)


def test_pose_filter_attenuates_white_heading_noise_as_a_first_order_filter():
    """A stationary hull (ν = 0) measured with white heading noise of std σ: the filter is then the first-order
    recursion x_k = x_{k-1} + g (z_k - x_{k-1}), g = 1 - exp(-dt / T), whose stationary std is σ sqrt(g / (2 - g))
    (the reference, analytic); with T = 0 the measurement passes unchanged."""
    from types import SimpleNamespace

    rng = np.random.default_rng(0)
    sigma, dt, steps = np.deg2rad(5.0), 0.1, 4000
    for constant in (1.0, 0.0):
        controller = BaselineController(BaselineConfig(pose_filter_time_constant_s=constant))
        controller.eta, controller.nu = np.zeros((1, 3)), np.zeros((1, 3))
        headings = []
        for k in range(steps):
            measured = np.array([[0.0, 0.0, sigma * rng.standard_normal()]])
            env = SimpleNamespace(dt=dt, perception=SimpleNamespace(ego_eta=measured, ego_nu=np.zeros((1, 3))))
            eta, _ = controller._filter(env, np.array([k == 0]))
            headings.append(eta[0, 2])
            if constant == 0.0:
                assert eta[0, 2] == pytest.approx(measured[0, 2])
        g = 1.0 - math.exp(-dt / constant) if constant else 1.0
        assert np.std(headings[200:]) == pytest.approx(sigma * math.sqrt(g / (2.0 - g)), rel=0.15)


@pytest.mark.parametrize("field, value, pattern", [
    ("pose_filter_time_constant_s", -1.0, r"BaselineConfig.pose_filter_time_constant_s"),
    ("velocity_filter_time_constant_s", 61.0, r"BaselineConfig.velocity_filter_time_constant_s"),
    ("horizon_s", -1.0, r"BaselineConfig.horizon_s must be a finite number in \(0, 600\]"),
    ("course_offsets_deg", (10.0, 20.0), "must contain 0"),
    ("rollout_dt_s", 30.0, "BaselineConfig.rollout_dt_s"),
])
def test_config_is_validated(field, value, pattern):
    with pytest.raises(ValueError, match=pattern):
        BaselineConfig(**{field: value})
