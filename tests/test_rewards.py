"""Reward terms and termination (paper Table 3) against hand-computed numbers and first-principles geometry.

Every expected value below is worked out by hand from the term's formula in :mod:`usv_mj.tasks.rewards` (the
formulas are ours; Table 3 gives only the weights, the constants C1, C2 and the collision penalty). The
termination tests drive the ego of a hand-built scenario into an obstacle, off the chart or onto its goal, and
check the step that ends the episode with geometry written here from scratch (a rectangle against a circle, two
rectangles by separating axes, a box, a radius), not with the task's own collision code.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from usv_mj.colregs import Encounter
from usv_mj.scenarios import EgoSpec, MapSpec, ScenarioSpec, TrafficSpec
from usv_mj.tasks import MaritimeEnv, task_config
from usv_mj.tasks.rewards import RewardConfig, colregs, progress, safety, smooth, total

CONFIG = RewardConfig()


def test_defaults_are_the_weights_and_constants_of_table_3():
    """Table 3: w1..w4 = 0.8, 2.0, 2.5, 0.1; C1 = 1.0; C2 = 0.01; collision -1000. The goal bonus (+100) and
    the distances are our choices (module docstring)."""
    c = CONFIG
    assert (c.w_progress, c.w_safety, c.w_colregs, c.w_smooth) == (0.8, 2.0, 2.5, 0.1)
    assert (c.c_progress, c.c_control, c.collision_penalty, c.goal_bonus) == (1.0, 0.01, -1000.0, 100.0)


def test_progress_is_the_closing_speed_over_the_top_speed():
    # 0.6 m closed in 0.1 s at a 6 m/s top speed: full progress; 0.3 m lost at 3 m/s: -1; 0.15 m at 6 m/s: 0.25.
    out = progress(np.array([100.0, 50.0, 20.0]), np.array([99.4, 50.3, 19.85]), np.array([6.0, 3.0, 6.0]), 0.1,
                   CONFIG)
    np.testing.assert_allclose(out, [1.0, -1.0, 0.25], rtol=1e-12)
    doubled = progress(np.array([100.0]), np.array([99.4]), np.array([6.0]), 0.1, RewardConfig(c_progress=2.0))
    np.testing.assert_allclose(doubled, [2.0], rtol=1e-12)


def test_safety_is_minus_the_worst_danger_between_d_warn_and_d_safe():
    # D_safe = 20 m, D_warn = 100 m: 60 m is half-way (-0.5); 10 m is inside D_safe (-1); beyond D_warn 0.
    clearance = np.array([[np.inf, 60.0, 150.0], [10.0, 200.0, np.inf], [np.inf, np.inf, np.inf],
                          [100.0, 84.0, 99.0]])
    np.testing.assert_allclose(safety(clearance, CONFIG), [-0.5, -1.0, 0.0, -0.2], rtol=1e-12)
    assert safety(np.zeros((3, 0)), CONFIG).tolist() == [0.0, 0.0, 0.0]


@pytest.mark.parametrize(("codes", "yaw_rate_deg", "ranges", "expected"), [
    ([Encounter.HEAD_ON], 1.5, [500.0], 0.5),  # give-way, starboard turn at half r_ref = 3 deg/s
    ([Encounter.CROSSING_GIVE_WAY], -1.5, [500.0], -0.5),  # give-way turning to port
    ([Encounter.HEAD_ON], 6.0, [500.0], 1.0),  # clipped at 1
    ([Encounter.CROSSING_STAND_ON], -1.5, [500.0], -0.5),  # stand-on turning to port
    ([Encounter.CROSSING_STAND_ON], 1.5, [500.0], 0.0),  # stand-on: a starboard turn is not penalised
    ([Encounter.OVERTAKING], 0.0, [60.0], -0.5),  # overtaking at 60 m: half-way into D_warn
    ([Encounter.OVERTAKING], 0.0, [150.0], 0.0),
    ([Encounter.HEAD_ON, Encounter.OVERTAKING], 1.5, [500.0, 60.0], 0.0),  # mean of +0.5 and -0.5
    ([Encounter.HEAD_ON, Encounter.NONE, Encounter.CROSSING_STAND_ON], -3.0, [500.0, 1.0, 500.0], -1.0),
    ([Encounter.NONE, Encounter.NONE], 3.0, [1.0, 1.0], 0.0),  # no encounter: 0
])
def test_colregs_term_by_encounter(codes, yaw_rate_deg, ranges, expected):
    out = colregs(np.array([codes], np.int8), np.array([math.radians(yaw_rate_deg)]), np.array([ranges]), CONFIG)
    assert out.shape == (1,)
    assert out[0] == pytest.approx(expected, abs=1e-12)


def test_smooth_penalises_change_and_effort():
    action = np.array([[1.0, 1.0], [0.5, 0.0], [0.2, -0.4]])
    previous = np.array([[-1.0, -1.0], [0.0, 0.0], [0.2, -0.4]])
    # -(|a - a'|^2 + C2 |a|^2) / 4: (8 + 0.02) / 4; (0.25 + 0.0025) / 4; (0 + 0.002) / 4.
    np.testing.assert_allclose(smooth(action, previous, CONFIG), [-2.005, -0.063125, -0.0005], rtol=1e-12)


def test_total_weights_the_terms_and_adds_collision_and_goal():
    terms = {"progress": np.full(3, 1.0), "safety": np.full(3, -0.5), "colregs": np.full(3, 0.5),
             "smooth": np.full(3, -0.1)}
    # 0.8 * 1 + 2.0 * (-0.5) + 2.5 * 0.5 + 0.1 * (-0.1) = 1.04
    out = total(terms, np.array([False, True, False]), np.array([False, False, True]), CONFIG)
    np.testing.assert_allclose(out, [1.04, 1.04 - 1000.0, 1.04 + 100.0], rtol=1e-12)


# ------------------------------------------------------------------------------------------------------------
# Termination through the task, on hand-built scenarios.

def run_until_done(spec: ScenarioSpec, action, steps: int = 600, **overrides):
    """Step one env of ``spec`` (no auto-reset, true state observed) until it ends; returns the env, the true
    ego poses (n + 1, 3) from the start and the last step's result."""
    config = task_config("open_ocean", **{"max_traffic": 1, "max_obstacles": 2, "observe_truth": True,
                                          "time_limit_s": 120.0, **overrides})
    env = MaritimeEnv(config, num_envs=1, seed=0, scenarios=[spec], auto_reset=False)
    poses = [env.world.eta()[0, 0].copy()]
    for _ in range(steps):
        result = env.step(np.array([action]))
        poses.append(env.world.eta()[0, 0].copy())
        if result.terminated[0] or result.truncated[0]:
            return env, np.array(poses), result
    raise AssertionError(f"the episode did not end in {steps} steps")


def weighted(terms: dict, config: RewardConfig = CONFIG) -> float:
    return float(config.w_progress * terms["progress"][0] + config.w_safety * terms["safety"][0]
                 + config.w_colregs * terms["colregs"][0] + config.w_smooth * terms["smooth"][0])


def rectangle_circle_gap(pose: np.ndarray, length: float, beam: float, circle: tuple) -> float:
    """Distance from the hull rectangle (centred on the body origin, x forward) to a circle's surface (m);
    negative when they overlap (the closest rectangle point is the centre clamped in the body frame)."""
    north, east, psi = pose
    dn, de = circle[0] - north, circle[1] - east
    x, y = math.cos(psi) * dn + math.sin(psi) * de, -math.sin(psi) * dn + math.cos(psi) * de
    cx, cy = min(max(x, -length / 2), length / 2), min(max(y, -beam / 2), beam / 2)
    return math.hypot(x - cx, y - cy) - circle[2]


def test_running_into_an_obstacle_ends_the_episode_with_the_collision_penalty():
    circle = (620.0, 300.0, 20.0)
    ego = EgoSpec(vessel="usv16", start=(500.0, 300.0), heading=0.0, speed=6.0, goal=(950.0, 300.0))
    spec = ScenarioSpec(static_map=MapSpec(circles=(circle,)), ego=ego, reference_path=((500.0, 300.0),
                                                                                        (950.0, 300.0)))
    env, poses, result = run_until_done(spec, [0.0, 1.0])
    length, beam = env.scene.length[0, 0], env.scene.beam[0, 0]
    assert rectangle_circle_gap(poses[-1], length, beam, circle) < 0.0  # the hull overlaps the circle now ...
    assert rectangle_circle_gap(poses[-2], length, beam, circle) > 0.0  # ... and did not a step earlier
    assert result.terminated[0] and not result.truncated[0]
    assert result.episodes[0]["outcome"] == "collision"
    assert result.reward[0] == pytest.approx(weighted(result.terms) - 1000.0, abs=1e-9)
    assert result.terms["safety"][0] == -1.0  # inside D_safe of the obstacle surface


def rectangles_overlap(a: np.ndarray, size_a: tuple, b: np.ndarray, size_b: tuple) -> bool:
    """Separating-axis test of two hull rectangles (poses [north, east, psi], sizes (length, beam)): they overlap
    unless their projections on one of the four edge normals are disjoint."""
    def corners(pose, size):
        c, s = math.cos(pose[2]), math.sin(pose[2])
        half = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * [size[0] / 2, size[1] / 2]
        return pose[:2] + half @ np.array([[c, s], [-s, c]])  # body [ahead, starboard] -> NED

    ca, cb = corners(a, size_a), corners(b, size_b)
    for psi in (a[2], b[2]):
        for axis in (np.array([math.cos(psi), math.sin(psi)]), np.array([-math.sin(psi), math.cos(psi)])):
            pa, pb = ca @ axis, cb @ axis
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True


def test_running_into_a_vessel_ends_the_episode_with_the_collision_penalty():
    """A workboat lying stopped across the ego's track; the hulls' first overlap ends the episode."""
    ego = EgoSpec(vessel="usv16", start=(500.0, 300.0), heading=0.0, speed=6.0, goal=(950.0, 300.0))
    vessel = TrafficSpec(vessel="workboat", position=(580.0, 302.0), heading=0.5 * math.pi, speed=0.0)
    spec = ScenarioSpec(static_map=MapSpec(), ego=ego, traffic=(vessel,),
                        reference_path=((500.0, 300.0), (950.0, 300.0)))
    config = task_config("open_ocean", max_traffic=1, max_obstacles=1, observe_truth=True, time_limit_s=60.0)
    env = MaritimeEnv(config, num_envs=1, seed=0, scenarios=[spec], auto_reset=False)
    sizes = [(env.scene.length[0, k], env.scene.beam[0, k]) for k in (0, 1)]
    previous = env.world.eta()[0].copy()
    for _ in range(300):
        result = env.step(np.array([[0.0, 1.0]]))
        eta = env.world.eta()[0].copy()
        if result.terminated[0]:
            break
        previous = eta
    assert rectangles_overlap(eta[0], sizes[0], eta[1], sizes[1])
    assert not rectangles_overlap(previous[0], sizes[0], previous[1], sizes[1])
    assert result.episodes[0]["outcome"] == "collision"
    assert result.reward[0] == pytest.approx(weighted(result.terms) - 1000.0, abs=1e-9)


def test_leaving_the_chart_by_more_than_100_m_ends_the_episode_without_a_penalty():
    ego = EgoSpec(vessel="usv16", start=(960.0, 500.0), heading=0.0, speed=6.0, goal=(100.0, 500.0))
    spec = ScenarioSpec(static_map=MapSpec(), ego=ego, reference_path=((960.0, 500.0), (100.0, 500.0)))
    env, poses, result = run_until_done(spec, [0.0, 1.0])  # full ahead, away from the goal, north off the map
    assert poses[-1][0] > 1100.0 >= poses[-2][0]  # 1000 m map + 100 m margin
    assert result.terminated[0] and result.episodes[0]["outcome"] == "out_of_bounds"
    assert result.reward[0] == pytest.approx(weighted(result.terms), abs=1e-9)
    assert result.terms["progress"][0] < 0.0  # sailing away from the waypoint


def test_reaching_the_goal_ends_the_episode_with_the_goal_bonus():
    ego = EgoSpec(vessel="usv16", start=(500.0, 500.0), heading=0.0, speed=6.0, goal=(600.0, 500.0))
    spec = ScenarioSpec(static_map=MapSpec(), ego=ego, reference_path=((500.0, 500.0), (600.0, 500.0)))
    env, poses, result = run_until_done(spec, [0.0, 0.5])
    radius = env.config.waypoint_radius_m
    assert math.dist(poses[-1][:2], (600.0, 500.0)) < radius <= math.dist(poses[-2][:2], (600.0, 500.0))
    assert result.terminated[0] and result.episodes[0]["outcome"] == "success"
    assert result.reward[0] == pytest.approx(weighted(result.terms) + 100.0, abs=1e-9)
    assert result.terms["progress"][0] > 0.0


def test_the_time_limit_truncates_without_terminating():
    ego = EgoSpec(vessel="usv16", start=(500.0, 500.0), heading=0.0, speed=0.0, goal=(900.0, 500.0))
    spec = ScenarioSpec(static_map=MapSpec(), ego=ego, reference_path=((500.0, 500.0), (900.0, 500.0)))
    env, poses, result = run_until_done(spec, [0.0, 0.0], time_limit_s=2.0)
    assert len(poses) - 1 == 20  # 2 s at the 0.1 s decision step
    assert result.truncated[0] and not result.terminated[0]
    assert result.episodes[0]["outcome"] == "timeout"
    assert result.reward[0] == pytest.approx(weighted(result.terms), abs=1e-9)
