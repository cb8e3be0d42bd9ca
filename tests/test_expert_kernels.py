"""The baseline's compiled candidate evaluation (usv_mj.control.kernels) against its numpy reference
(tests/reference_expert.py, the former numpy implementation kept verbatim), on random candidates, targets,
encounters and charts, and on a real batched step of the port task."""

from __future__ import annotations

import numpy as np
import pytest

import reference_expert as reference
from usv_mj.control import BaselineConfig, BaselineController
from usv_mj.control.avoidance import (
    Rollout,
    rollout,
    safety_cost,
    severity,
    static_clearance,
    vessel_costs,
    vessel_geometry,
)
from usv_mj.control.guidance import ClearanceMap
from usv_mj.geometry import wrap_pi
from usv_mj.scenarios import generate
from usv_mj.tasks.core import MaritimeEnv
from usv_mj.tasks.registry import task_config

CONFIG = BaselineConfig()


def _inputs(seed: int, b: int = 6, k: int = 9, t: int = 5):
    rng = np.random.default_rng(seed)
    position = rng.uniform(200.0, 800.0, (b, 2))
    course, speed = rng.uniform(-np.pi, np.pi, b), rng.uniform(0.0, 8.0, b)
    cand_course = rng.uniform(-np.pi, np.pi, (b, k))
    cand_course[:, 0] = course  # no change at all
    cand_speed = rng.uniform(0.0, 8.0, (b, k))
    turn_rate, time_constant = rng.uniform(0.03, 0.3, b), rng.uniform(0.5, 4.0, b)
    turn_lag, drift = rng.uniform(0.0, 5.0, b), rng.normal(0.0, 0.3, (b, k, 2))
    targets = (position[:, None] + rng.normal(0.0, 150.0, (b, t, 2)), rng.normal(0.0, 4.0, (b, t, 2)),
               rng.uniform(-np.pi, np.pi, (b, t)), rng.random((b, t)) < 0.7)
    return (position, course, speed, cand_course, cand_speed, turn_rate, time_constant, turn_lag, drift), targets


def _chart(b: int, seed: int) -> ClearanceMap:
    clearance = ClearanceMap(b)
    for i in range(b):
        clearance.set(i, generate("fleet_b", seed * 100 + i, 0), CONFIG.wall_margin_m)
    return clearance


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rollout_matches_reference(seed):
    args, _ = _inputs(seed)
    got, want = rollout(*args, CONFIG), reference.rollout(*args, CONFIG)
    np.testing.assert_array_equal(got.times, want.times)
    for name in ("positions", "end_velocity", "end_position", "direction"):
        np.testing.assert_allclose(getattr(got, name), getattr(want, name), rtol=1e-12, atol=1e-9, err_msg=name)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_vessel_geometry_matches_reference(seed):
    args, (target_position, target_velocity, target_heading, valid) = _inputs(seed)
    track = reference.rollout(*args, CONFIG)
    got = vessel_geometry(track, args[0], target_position, target_velocity, target_heading, valid, CONFIG.horizon_s)
    want = reference.vessel_geometry(track, args[0], target_position, target_velocity, target_heading, valid,
                                     CONFIG.horizon_s)
    # The reference fills invalid slots as it likes (it computes up to the largest valid count); they are masked.
    seen = np.broadcast_to(valid[:, None], got.min_distance.shape)
    np.testing.assert_allclose(got.min_distance[seen], want.min_distance[seen], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(got.min_time[seen], want.min_time[seen], rtol=1e-12, atol=1e-9)
    np.testing.assert_array_equal(got.target_to_starboard[seen], want.target_to_starboard[seen])
    np.testing.assert_array_equal(got.crossed_ahead[seen], want.crossed_ahead[seen])
    assert np.isinf(got.min_distance[~seen]).all() and (got.min_time[~seen] == CONFIG.horizon_s).all()


@pytest.mark.parametrize("follow", [False, True])
def test_static_clearance_matches_reference(follow):
    args, _ = _inputs(3)
    b, k = args[3].shape
    track = reference.rollout(*args, CONFIG)
    if follow:  # candidate 2 follows a guidance that bends its track
        m = reference.chart_samples(CONFIG)
        ahead = track.end_position[:, 2, None] + np.cumsum(np.full((b, m, 2), 12.0), axis=1)
        track = Rollout(track.times, track.positions, track.end_velocity, track.end_position, track.direction,
                        (2, ahead))
    clearance = _chart(b, seed=3)
    rng = np.random.default_rng(4)
    floor, reach = rng.uniform(0.5, 4.0, b), rng.uniform(0.0, 80.0, b)
    limit = np.where(rng.random((b, k)) < 0.5, np.inf, rng.uniform(0.0, 300.0, (b, k)))
    got = static_clearance(track, clearance, floor, reach, limit, CONFIG)
    want = reference.static_clearance(track, clearance, floor, reach, limit, CONFIG)
    for g, w in zip(got, want):
        np.testing.assert_allclose(g, w, rtol=1e-12, atol=1e-9)
    points = track.positions.reshape(b, -1, 2)
    np.testing.assert_allclose(clearance(points), reference.clearance_at(clearance, points), rtol=1e-12, atol=1e-9)


def test_kernels_match_reference_on_a_port_step():
    """A real decision of the controller: its candidates, targets and chart after 40 steps of 4 port sims."""
    env = MaritimeEnv(task_config("port"), num_envs=4, seed=5)
    controller = BaselineController()
    for _ in range(40):
        env.step(controller(env))
    cand_course, cand_speed, _ = controller._candidates
    p = env.perception
    speed = np.linalg.norm(p.ego_velocity, axis=-1)
    args = (p.ego_eta[:, :2], p.ego_eta[:, 2], speed, cand_course, cand_speed, controller.turn_rate,
            controller.speed_time_constant, controller.turn_lag, np.zeros((*cand_course.shape, 2)))
    track = reference.rollout(*args, CONFIG)
    got = vessel_geometry(rollout(*args, CONFIG), p.ego_eta[:, :2], p.vessel_eta[..., :2], p.vessel_velocity,
                          p.vessel_eta[..., 2], p.vessel_valid, CONFIG.horizon_s)
    want = reference.vessel_geometry(track, p.ego_eta[:, :2], p.vessel_eta[..., :2], p.vessel_velocity,
                                     p.vessel_eta[..., 2], p.vessel_valid, CONFIG.horizon_s)
    seen = np.broadcast_to(p.vessel_valid[:, None], got.min_distance.shape)
    assert seen.any()
    np.testing.assert_allclose(got.min_distance[seen], want.min_distance[seen], rtol=1e-10)
    np.testing.assert_array_equal(got.crossed_ahead[seen], want.crossed_ahead[seen])
    reach, floor = np.full(4, 80.0), np.full(4, 3.0)
    got = static_clearance(track, controller.clearance, floor, reach, np.full(cand_course.shape, np.inf), CONFIG)
    want = reference.static_clearance(track, controller.clearance, floor, reach, np.full(cand_course.shape, np.inf),
                                      CONFIG)
    np.testing.assert_allclose(got[0], want[0], rtol=1e-10, atol=1e-9)


@pytest.mark.parametrize("seed", [0, 1])
def test_vessel_costs_match_reference(seed):
    args, (target_position, target_velocity, target_heading, valid) = _inputs(seed, t=6)
    b, k, t = *args[3].shape, valid.shape[1]
    track = reference.rollout(*args, CONFIG)
    geometry = reference.vessel_geometry(track, args[0], target_position, target_velocity, target_heading, valid,
                                         CONFIG.horizon_s)
    rng = np.random.default_rng(seed + 10)
    code = np.where(valid, rng.integers(0, 6, (b, t)), 0)
    hard = rng.uniform(10.0, 150.0, (b, t))
    comfort, horizon = 2.0 * hard, rng.choice([45.0, 90.0], (b, t))
    reference_course, reference_speed = rng.uniform(-np.pi, np.pi, (b, t)), rng.uniform(0.0, 8.0, (b, t))
    acted, late, hopeless = (rng.random((b, t)) < 0.3 for _ in range(3))
    chart = np.where(rng.random((b, k)) < 0.3, rng.uniform(1.0, 3.0, (b, k)), 0.0)
    worst, total, near, rules = vessel_costs(geometry, valid, hard, comfort, horizon, code, args[3], args[4],
                                             reference_course, reference_speed, acted, late, hopeless, CONFIG)
    # The reference: per-target grades and preferences (B, K, T), masked and reduced over the targets.
    risk, proximity = severity(geometry.min_distance, geometry.min_time, hard[:, None], comfort[:, None],
                               horizon[:, None], CONFIG)
    risk, proximity = np.where(valid[:, None], risk, 0.0), np.where(valid[:, None], proximity, 0.0)
    alteration = wrap_pi(args[3][..., None] - reference_course[:, None])
    ratio = args[4][..., None] / np.maximum(reference_speed[:, None], 1e-6)
    want_rules = reference.colregs_cost(code, alteration, ratio, geometry, acted, late, hopeless, CONFIG)
    assert (risk > 0).any() and (want_rules > 0).any()  # the draw exercises both
    np.testing.assert_allclose(worst, risk.max(axis=-1, initial=0.0), rtol=1e-12)
    np.testing.assert_allclose(total, risk.sum(axis=-1), rtol=1e-12)
    np.testing.assert_allclose(near, proximity.sum(axis=-1), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(rules, want_rules.sum(axis=-1), rtol=1e-12)
    np.testing.assert_allclose(safety_cost(worst, total, chart, CONFIG), reference.safety_cost(risk, chart, CONFIG),
                               rtol=1e-12)
