"""The vessel CBF shield (paper §3.6): control-affine model from the hull, and the shield in the full simulation.

Closed-loop scenarios run :class:`usv_mj.sim.world.World` at 10 Hz with the shield on the true state (env 0), on the
noisy, delayed observation (env 1, paper Table 2 noise and 50-200 ms latency) and without the shield (env 2).
"""

from __future__ import annotations

import numpy as np
import pytest

from usv_mj.shield import qp as qp_module
from usv_mj.shield.affine import (
    control_affine,
    ego_hull,
    position_acceleration_affine,
    position_velocity,
    predict,
    propeller_thrust_exact,
    thrust_limits,
)
from usv_mj.shield.barriers import nearest_point_on_polygon, points_in_polygon
from usv_mj.shield.vessel import KIND_CIRCLE, KIND_VESSEL, VesselShield, VesselShieldConfig
from usv_mj.vessels import action_to_shaft_speeds, get_vessel
from usv_mj.sim.world import World

FULL_AHEAD = np.array([0.0, 1.0])


def top_speed(hull) -> np.ndarray:
    """Steady surge speed at full ahead: 2 T_fwd = d_surge U (linear surge damping), (B,)."""
    return 2.0 * thrust_limits(hull)[0] / hull.d_surge


# ------------------------------------------------------------------ control-affine model
def test_affine_at_rest_is_the_rotated_input_matrix_of_the_otter():
    world = World([get_vessel("otter")], num_sims=2)
    hull = ego_hull(world.hull)
    psi = np.array([0.0, 0.5 * np.pi])
    eta, nu = np.stack([np.zeros(2), np.zeros(2), psi], -1), np.zeros((2, 3))
    a0, A1 = position_acceleration_affine(eta, nu, hull)
    np.testing.assert_array_equal(a0, np.zeros((2, 2)))
    # Otter: T_fwd = 0.01108 * 103.93^2 = 119.680 N per propeller, l = 0.395 m,
    # M = [[60.5, 0, 0], [0, 137.5, 11.0], [0, 11.0, 45.265]]; sway-yaw block det 137.5 * 45.265 - 11^2 = 6102.94.
    surge = 2 * 0.01108 * 103.93**2 / 60.5  # 3.956 m/s^2 per unit tau
    sway = -11.0 / 6102.94 * 2 * 0.395 * 0.01108 * 103.93**2  # -0.1704 m/s^2 per unit delta (sway-yaw coupling)
    yaw = 137.5 / 6102.94 * 2 * 0.395 * 0.01108 * 103.93**2  # 2.130 rad/s^2 per unit delta
    body = np.array([[0.0, surge], [sway, 0.0]])  # rows [u_dot, v_dot], columns [delta, tau]
    np.testing.assert_allclose(A1[0], body, rtol=1e-5, atol=1e-12)  # heading north: NED = body
    np.testing.assert_allclose(A1[1], [[-sway, 0.0], [0.0, surge]], rtol=1e-5, atol=1e-12)  # east: R2 = [[0,-1],[1,0]]
    f, g = control_affine(eta, nu, hull)
    np.testing.assert_array_equal(f, np.zeros((2, 6)))
    np.testing.assert_allclose(g[0, 5], [yaw, 0.0], rtol=1e-5, atol=1e-12)


def test_piecewise_allocation_is_exact_and_forward_gain_overstates_astern():
    hull = ego_hull(World([get_vessel("otter")], num_sims=4).hull)
    actions = np.array([[0.2, 0.5], [0.0, -1.0], [0.7, 0.6], [-1.0, -0.3]])  # ahead, astern, saturated, mixed
    eta, nu = np.zeros((4, 3)), np.tile([1.0, 0.1, 0.2], (4, 1))
    t_fwd, t_rev = thrust_limits(hull)
    # Exact steady thrust equals k n |n| at the allocated shaft speeds.
    n = action_to_shaft_speeds(actions, hull.k_forward, hull.k_reverse, hull.n_min, hull.n_max)
    k = np.where(n > 0, hull.k_forward[:, None], hull.k_reverse[:, None])
    np.testing.assert_allclose(propeller_thrust_exact(actions, hull), k * n * np.abs(n), rtol=1e-12)
    exact = []
    for ref in (actions, None):
        f, g = control_affine(eta, nu, hull, reference_action=ref)
        exact.append(f + np.einsum("bij,bj->bi", g, actions))
    f0, g0 = control_affine(eta, nu, hull, reference_action=actions[::-1])  # another piece: differs
    assert not np.allclose(f0 + np.einsum("bij,bj->bi", g0, actions), exact[0])
    # Forward gain: identical where 0 <= tau +- delta <= 1 (row 0), 1.8x the astern surge acceleration (row 1).
    np.testing.assert_allclose(exact[1][0], exact[0][0], rtol=1e-12)
    drift = control_affine(eta, nu, hull, reference_action=np.zeros((4, 2)))[0][1, 3]
    ratio = (exact[1][1, 3] - drift) / (exact[0][1, 3] - drift)
    assert ratio == pytest.approx(t_fwd[1] / t_rev[1], rel=1e-9) and ratio > 1.7


@pytest.mark.parametrize("lagged", [False, True])
def test_affine_prediction_over_0p1s_matches_the_simulation(lagged):
    world = World([get_vessel("otter")], num_sims=3)
    hull = ego_hull(world.hull)
    eta0 = np.array([[0.0, 0.0, 0.3], [5.0, -2.0, -2.0], [0.0, 0.0, 1.0]])
    nu0 = np.array([[1.5, 0.2, 0.3], [2.5, -0.1, -0.2], [-0.5, 0.0, 0.1]])
    action = np.array([[0.4, -0.5], [-0.3, 1.0], [1.0, 0.2]])
    previous = np.array([[0.0, 1.0], [0.5, -1.0], [-1.0, 0.0]]) if lagged else action
    shaft = action_to_shaft_speeds(previous, hull.k_forward, hull.k_reverse, hull.n_min, hull.n_max)
    world.reset(eta=eta0[:, None], nu=nu0[:, None], shaft_speed=shaft[:, None])
    world.step(action=action[:, None])
    eta, nu = predict(eta0, nu0, hull, action, 0.1)
    err_p = np.linalg.norm(world.eta()[:, 0, :2] - eta[:, :2], axis=-1)
    err_v = np.linalg.norm(world.ground_velocity()[:, 0] - position_velocity(eta, nu), axis=-1)
    # Without lag the model is Fossen's own equations (integrator differences only); with a full command change
    # the 0.1 s shaft lag the model neglects costs about a centimetre.
    assert err_p.max() < (0.03 if lagged else 1e-4), err_p
    assert err_v.max() < (0.4 if lagged else 1e-3), err_v


# ------------------------------------------------------------------ closed loop in the World
HOCBF = VesselShieldConfig(barrier="hocbf")
TRAFFIC = {"vessel": (400.0, 0.0, np.pi), "crossing": (200.0, 100.0, -0.5 * np.pi), "astern": (-200.0, 0.0, 0.0)}


def closed_loop(scene: str, steps: int, tau_traffic: float = 0.5, config: VesselShieldConfig | None = None):
    """usv16 ego towards a circle, a polygon (quay) or a usv16 (head-on "vessel", "crossing" from starboard, or
    "astern" overtaking an ego at rest that proposes to stay there); min clearances (3,), statuses and more.

    The ego proposes full ahead (at rest: [0, 0]); env 0 is shielded on the true state, env 1 on the noisy, delayed
    observation of the traffic, env 2 is not shielded.
    """
    static = scene in ("circle", "polygon")
    vessels = [get_vessel("usv16")] if static else [get_vessel("usv16"), get_vessel("usv16")]
    world = World(vessels, num_sims=3, seed=3)
    hull = ego_hull(world.hull)
    speed, radius = top_speed(hull)[0], 0.5 * hull.length[0]
    n_max = hull.n_max[0]
    ego_speed = 0.0 if scene == "astern" else speed
    proposal = np.zeros(2) if scene == "astern" else FULL_AHEAD
    eta = np.array([[0.0, 0.0, 0.0]] + ([] if static else [list(TRAFFIC[scene])]))
    nu = np.array([[ego_speed, 0.0, 0.0]] + ([] if static else [[tau_traffic * speed, 0.0, 0.0]]))
    ego_shaft = [n_max * (ego_speed > 0)] * 2
    world.reset(eta=np.broadcast_to(eta, (3, *eta.shape)), nu=np.broadcast_to(nu, (3, *nu.shape)),
                shaft_speed=np.array([[ego_shaft] + ([] if static else [[np.sqrt(tau_traffic) * n_max] * 2])] * 3))
    shield = VesselShield(3, world.hull, config)
    circle = np.array([200.0, 0.0, 20.0])
    quay = np.array([[200.0, -50.0], [200.0, 50.0], [240.0, 50.0], [240.0, -50.0]])  # a 100 m x 40 m pier head
    clearance, statuses = np.full(3, np.inf), []
    for _ in range(steps):
        obs = world.observe()
        true_eta, true_nu = world.eta(), world.nu()
        seen_eta = np.stack([true_eta[0], obs.eta[1], true_eta[2]])
        seen_nu = np.stack([true_nu[0], obs.nu[1], true_nu[2]])
        u_rl = np.tile(proposal, (3, 1))
        if scene == "circle":
            u, info = shield.filter(u_rl, seen_eta[:, 0], seen_nu[:, 0], circles=np.tile(circle, (3, 1, 1)))
        elif scene == "polygon":
            u, info = shield.filter(u_rl, seen_eta[:, 0], seen_nu[:, 0], polygons=np.tile(quay, (3, 1, 1, 1)))
        else:
            u, info = shield.filter(u_rl, seen_eta[:, 0], seen_nu[:, 0], vessel_pos=seen_eta[:, 1:, :2],
                                    vessel_vel=position_velocity(seen_eta[:, 1:], seen_nu[:, 1:]),
                                    vessel_radius=np.full((3, 1), radius), vessel_yaw_rate=seen_nu[:, 1:, 2])
        assert np.isfinite(u).all()
        statuses.append(info.status[:2].copy())
        u[2] = u_rl[2]  # env 2 runs without the shield
        action = u[:, None] if static else np.stack([u, np.tile([0.0, tau_traffic], (3, 1))], 1)
        world.step(action=action)
        pos = world.eta()[:, :, :2]
        if scene == "circle":
            gap = np.linalg.norm(pos[:, 0] - circle[:2], axis=-1) - circle[2] - radius
        elif scene == "polygon":
            inside = points_in_polygon(pos[:, 0], quay)
            gap = np.linalg.norm(pos[:, 0] - nearest_point_on_polygon(pos[:, 0], quay), axis=-1) - radius
            gap = np.where(inside, -np.inf, gap)
        else:
            gap = np.linalg.norm(pos[:, 0] - pos[:, 1], axis=-1) - 2 * radius
        clearance = np.minimum(clearance, gap)
    return clearance, np.array(statuses), world.nu()[:, 0], world.eta()[:, 0]


@pytest.mark.parametrize("barrier", ["predictive", "hocbf"])
@pytest.mark.parametrize("scene", ["circle", "polygon"])
def test_shield_stops_the_ego_before_a_static_obstacle(scene, barrier):
    # The predictive barrier's brake backup and the HOCBF both stop at D_safe (the hold backup would turn, but
    # a full-speed turn does not clear a 40 m quay at 130 m).
    config = VesselShieldConfig(barrier=barrier)
    clearance, statuses, nu, _ = closed_loop(scene, 300, config=config)
    assert clearance[2] < 0.0  # without the shield: through the obstacle
    assert statuses[0, 0] == "passthrough"  # a safe action existed at the start
    assert clearance[0] >= config.d_safe_static - 0.05, clearance  # true state: stops at D_safe
    assert clearance[1] >= config.d_safe_static - 0.5, clearance  # observed state: noise and latency
    assert not np.isin(statuses, ["relaxed", "emergency"]).any()
    assert np.abs(nu[:2, 0]).max() < 0.2  # stopped


@pytest.mark.parametrize("barrier", ["predictive", "hocbf"])
def test_shield_keeps_d_safe_to_a_head_on_vessel(barrier):
    config = VesselShieldConfig(barrier=barrier)
    clearance, statuses, _, _ = closed_loop("vessel", 350, tau_traffic=0.5, config=config)
    assert clearance[2] < 0.0  # without the shield: collision
    assert statuses[0, 0] == "passthrough"
    assert clearance[0] >= config.d_safe_vessel - 0.05, clearance
    assert clearance[1] >= config.d_safe_vessel - 0.5, clearance
    assert not np.isin(statuses, ["relaxed", "emergency"]).any()


def test_position_hocbf_has_no_safe_action_in_a_full_speed_head_on():
    # Closing at 2 x 8.7 m/s while astern tops out at 4.9 m/s: no input in the box keeps D_safe, and the
    # position barrier cannot see a turn (delta enters p_ddot only through the sway-yaw coupling).
    clearance, statuses, _, _ = closed_loop("vessel", 300, tau_traffic=1.0, config=HOCBF)
    assert clearance[2] < 0.0
    assert (statuses[:, 0] == "relaxed").any() and (statuses[:, 1] == "relaxed").any()
    # Best effort is full astern at 4.8 m/s: the traffic still closes at 3.9 m/s, so D_safe is lost (and contact
    # only postponed) while the unshielded pair collides.
    assert clearance[0] < HOCBF.d_safe_vessel and clearance[0] > clearance[2]


@pytest.mark.parametrize("scene, tau", [("vessel", 1.0), ("crossing", 0.5)])
def test_predictive_barrier_turns_away_from_a_collision_course(scene, tau):
    # Full-speed head-on (the HOCBF's infeasible case above) and a crossing from starboard: the predictive barrier
    # sees the turn (relative degree 1 in the differential thrust) and keeps D_safe without any relaxation.
    config = VesselShieldConfig()
    clearance, statuses, nu, eta = closed_loop(scene, 350, tau_traffic=tau, config=config)
    assert clearance[2] < 0.0
    assert statuses[0, 0] == "passthrough"
    assert clearance[0] >= config.d_safe_vessel - 0.05, clearance
    assert clearance[1] >= config.d_safe_vessel - 0.5, clearance
    assert not np.isin(statuses, ["relaxed", "emergency"]).any()
    assert nu[0, 0] > 5.0  # under way again, not stopped
    if scene == "vessel":
        assert abs(eta[0, 1]) > 20.0  # head-on: it went round (braking alone cannot avoid the traffic)


def test_predictive_barrier_gets_under_way_from_a_vessel_overtaking_from_astern():
    # The ego at rest proposes to stay there; a vessel comes up from 200 m astern at 6 m/s. The flee backup (full
    # ahead) keeps D_safe; without the shield the overtaker runs into it.
    config = VesselShieldConfig()
    clearance, statuses, nu, _ = closed_loop("astern", 400, tau_traffic=0.7, config=config)
    assert clearance[2] < 0.0
    # From rest the shafts spin up from zero: the thrust lag the model neglects (about 2 T_n = 0.56 s to full
    # thrust) costs about half a metre here.
    assert clearance[0] >= config.d_safe_vessel - 1.0 and clearance[1] >= config.d_safe_vessel - 1.0, clearance
    assert not np.isin(statuses, ["relaxed", "emergency"]).any()
    assert nu[0, 0] > 3.0  # under way


# ------------------------------------------------------------------ single calls
def usv16_shield(num_envs: int, config: VesselShieldConfig | None = None) -> tuple[VesselShield, float]:
    world = World([get_vessel("usv16"), get_vessel("otter")], num_sims=num_envs)
    return VesselShield(num_envs, world.hull, config, slot=0), float(top_speed(ego_hull(world.hull))[0])


def test_open_water_leaves_u_rl_bit_identical():
    rng = np.random.default_rng(0)
    shield, speed = usv16_shield(16)
    u_rl = rng.uniform(-1.0, 1.0, (16, 2))
    u_rl[:4] = [[1.0, 1.0], [-1.0, -1.0], [0.5, 1.0], [np.nextafter(1.0, 0.0), -0.3]]
    eta = np.stack([rng.uniform(-50, 50, 16), rng.uniform(-50, 50, 16), np.zeros(16)], -1)  # heading north
    nu = np.stack([rng.uniform(0.0, speed, 16), rng.uniform(-0.5, 0.5, 16), rng.uniform(-0.1, 0.1, 16)], -1)
    circles = np.tile([[3000.0, 0.0, 50.0], [-450.0, 0.0, 10.0]], (16, 1, 1))  # beyond perception; astern
    traffic = np.tile([[-400.0, 0.0], [0.0, 2000.0]], (16, 1, 1))
    u, info = shield.filter(u_rl, eta, nu, circles=circles, vessel_pos=traffic, vessel_vel=np.zeros((16, 2, 2)))
    assert u.tobytes() == u_rl.tobytes()
    assert (info.status == "passthrough").all() and not info.modified.any() and not info.active.any()
    assert (info.delta_norm == 0.0).all()
    # In range (clearance <= 500 m), nearest first: the vessel 400 m astern, the circle 432 m astern.
    assert (info.barrier_kind[:, :2] == [KIND_VESSEL, KIND_CIRCLE]).all()


def test_non_finite_inputs_never_reach_the_output():
    shield, speed = usv16_shield(4)
    u_rl = np.array([[np.nan, 1.0], [0.0, np.inf], [0.0, 1.0], [0.0, 1.0]])
    eta = np.zeros((4, 3))
    eta[3, 0] = np.nan  # a sensor dropout of the own position
    nu = np.tile([speed, 0.0, 0.0], (4, 1))
    circles = np.array([[[50.0, 0.0, 10.0], [np.nan, 0.0, 5.0]]] * 4)  # one close circle ahead, one broken entry
    u, info = shield.filter(u_rl, eta, nu, circles=circles)
    assert np.isfinite(u).all()
    assert info.nan_proposal.tolist() == [True, True, False, False] and shield.counters["nan_proposal"] == 2
    assert info.modified[:2].all() and (info.invalid_inputs[:3] == 1).all()
    assert info.status[3] == "emergency" and info.emergency[3]  # no own state, no barrier: Algorithm 2's stop
    np.testing.assert_array_equal(u[3], VesselShieldConfig().emergency_action)
    assert info.status[2] != "passthrough" and u[2, 1] < 1.0  # the valid circle still binds


@pytest.mark.parametrize("barrier", ["predictive", "hocbf"])
def test_no_safe_action_takes_the_relaxed_path_then_the_emergency_manoeuvre(monkeypatch, barrier):
    # Linear class-K (max_recovery = inf): 10 m short of D_safe at full speed there is no recovery at rate gamma.
    shield, speed = usv16_shield(2, VesselShieldConfig(barrier=barrier, max_recovery=float("inf")))
    eta = np.array([[0.0, 0.0, 0.0], [220.0, 0.0, 0.0]])
    nu = np.array([[speed, 0.0, 0.0], [0.0, 0.0, 0.0]])
    circles = np.array([[[38.0, 0.0, 20.0]], [[1e4, 0.0, 1.0]]])  # env 0: 10 m clearance at full speed
    quay = np.tile([[200.0, -50.0], [200.0, 50.0], [240.0, 50.0], [240.0, -50.0]], (2, 1, 1, 1))  # env 1 inside
    u, info = shield.filter(np.tile(FULL_AHEAD, (2, 1)), eta, nu, circles=circles, polygons=quay)
    assert info.relaxed.all() and (info.status == "relaxed").all() and np.isfinite(u).all()
    assert u[0, 1] == pytest.approx(-1.0, abs=1e-6)  # best effort: full astern
    assert info.clearance[1, 0] < 0.0 and info.active[1, 0]  # inside the polygon: violated
    monkeypatch.setattr(qp_module.CBFShield, "_solve_relaxed", lambda self, *a: None)
    u, info = shield.filter(np.tile(FULL_AHEAD, (2, 1)), eta, nu, circles=circles, polygons=quay)
    assert info.emergency.all() and (u == VesselShieldConfig().emergency_action).all()


def test_bounded_recovery_keeps_the_qp_feasible_where_the_hull_can_recover():
    # The same circle 10 m inside D_safe: the extended class-K function asks for at most max_recovery m/s of
    # improvement of the predicted clearance, which full astern gives: solved, not relaxed; the answer brakes hard.
    shield, speed = usv16_shield(1)
    u, info = shield.filter(FULL_AHEAD[None], np.zeros((1, 3)), np.array([[speed, 0.0, 0.0]]),
                            circles=np.array([[[38.0, 0.0, 20.0]]]))
    assert info.status[0] in ("solved_warm", "solved_cold") and info.barrier_value[0, 0] < 0.0
    assert u[0, 1] < -0.5 and info.max_violation[0] <= 1e-6


@pytest.mark.parametrize("barrier", ["predictive", "hocbf"])
def test_piecewise_rows_are_exact_where_the_forward_gain_is_not(barrier):
    # 32 m surface clearance at 8.7 m/s needs astern thrust, which the forward gain over-states 1.8x.
    kwargs = dict(ego_eta=np.array([[-60.0, 0.0, 0.0]]), circles=np.array([[[0.0, 0.0, 20.0]]]))
    results = {}
    for allocation in ("piecewise", "forward"):
        shield, speed = usv16_shield(1, VesselShieldConfig(allocation=allocation, barrier=barrier))
        results[allocation] = shield.filter(FULL_AHEAD[None], ego_nu=np.array([[speed, 0.0, 0.0]]), **kwargs)
    (u_pw, info_pw), (u_fw, info_fw) = results["piecewise"], results["forward"]
    assert info_pw.status[0] == info_fw.status[0] == "solved_warm"
    assert not info_pw.model_mismatch[0] and info_pw.max_violation[0] <= 1e-6
    assert info_fw.model_mismatch[0] and info_fw.max_violation[0] > 0.1  # m/s^2 of braking that is not there
    assert u_pw[0, 1] < u_fw[0, 1] < 0.0


def test_barriers_are_the_nearest_within_range_and_drawable():
    config = VesselShieldConfig(max_constraints=2, perception_radius=500.0)
    shield, speed = usv16_shield(1, config)
    circles = np.array([[[100.0, 0.0, 10.0], [0.0, 70.0, 20.0], [-150.0, 0.0, 5.0], [0.0, 3000.0, 5.0]]])
    u, info = shield.filter(np.zeros((1, 2)), np.zeros((1, 3)), np.zeros((1, 3)), circles=circles,
                            vessel_pos=np.array([[[0.0, -90.0]]]), vessel_mask=np.array([[False]]))
    own = 8.0  # half the usv16's 16 m
    np.testing.assert_allclose(info.clearance[0], [70 - 20 - own, 100 - 10 - own])
    np.testing.assert_allclose(info.barrier_centre[0], [[0.0, 70.0], [100.0, 0.0]])
    np.testing.assert_allclose(info.barrier_radius[0], [20 + 20 + own, 10 + 20 + own])
    assert info.barrier_kind.tolist() == [[KIND_CIRCLE, KIND_CIRCLE]]


def test_batched_shield_equals_one_shield_per_env():
    rng = np.random.default_rng(1)
    shield, speed = usv16_shield(3)
    eta = np.stack([rng.uniform(-60, -40, 3), rng.uniform(-10, 10, 3), rng.uniform(-0.3, 0.3, 3)], -1)
    nu = np.stack([np.full(3, speed), rng.uniform(-0.3, 0.3, 3), rng.uniform(-0.05, 0.05, 3)], -1)
    u_rl, circles = rng.uniform(-1, 1, (3, 2)), np.tile([[0.0, 0.0, 20.0]], (3, 1, 1))
    u, info = shield.filter(u_rl, eta, nu, circles=circles)
    assert (info.status != "passthrough").sum() >= 2
    for i in range(3):
        single, _ = usv16_shield(1)
        u_i, info_i = single.filter(u_rl[i:i + 1], eta[i:i + 1], nu[i:i + 1], circles=circles[i:i + 1])
        # Rows are bit-identical; ProxSuite's answers can differ in the last bits between runs (seen: 1e-16).
        np.testing.assert_allclose(u_i[0], u[i], rtol=0, atol=1e-12)
        assert info_i.status[0] == info.status[i]


@pytest.mark.parametrize("kwargs, match", [
    (dict(d_safe_vessel=0.0), r"d_safe_vessel must be a finite number in \(0, 10000\]"),
    (dict(k1=-1.0), r"k1 must be a finite number in \(0, 100\]"),
    (dict(max_constraints=0), r"max_constraints must be an integer in \[1, 1023\]"),
    (dict(max_constraints=16), r"16 barriers need 68 QP rows .* more than qp.max_constraints = 64"),
    (dict(allocation="linear"), r"allocation must be one of \('piecewise', 'forward'\)"),
    (dict(emergency_action=(0.0, -2.0)), r"emergency_action must be two finite numbers in \[-1, 1\]"),
    (dict(lookahead=float("nan")), r"lookahead must be a finite number"),
    (dict(barrier="cone"), r"barrier must be one of \('predictive', 'hocbf'\)"),
    (dict(backups=("hold", "coast")), r"backups must be a non-empty tuple of distinct names"),
    (dict(backups=()), r"backups must be a non-empty tuple"),
    (dict(tau_min_s=20.0), r"tau_min_s must be a finite number in \(0, 15\]|must be below horizon_s"),
    (dict(tau_min_s=15.0), r"tau_min_s \(15.0\) must be below horizon_s"),
    (dict(max_recovery=0.0), r"max_recovery must be a number in \(0, inf\]"),
    (dict(side_bias=1.5), r"side_bias must be a finite number in \[0, 1\]"),
    (dict(gamma=0.0), r"gamma must be a finite number in \(0, 100\]"),
])
def test_config_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        VesselShieldConfig(**kwargs)


def test_shape_errors_name_the_expected_shapes():
    shield, _ = usv16_shield(2)
    with pytest.raises(ValueError, match=r"expected u_rl \(2, 2\), ego_eta \(2, 3\)"):
        shield.filter(np.zeros((3, 2)), np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"the ego hull must have 3 rows"):
        VesselShield(3, World([get_vessel("otter")], num_sims=2).hull)


def test_current_enters_through_the_relative_velocity():
    # Drifting with a uniform current (nu = nu_c, r = 0): nu_r = 0, so no damping and no drift acceleration.
    hull = ego_hull(World([get_vessel("otter")], num_sims=1).hull)
    eta, current = np.array([[0.0, 0.0, 0.4]]), np.array([[0.6, -0.3]])  # NED current (m/s)
    c, s = np.cos(0.4), np.sin(0.4)
    nu = np.array([[c * 0.6 + s * -0.3, -s * 0.6 + c * -0.3, 0.0]])
    a0, _ = position_acceleration_affine(eta, nu, hull, current)
    np.testing.assert_allclose(a0, 0.0, atol=1e-12)
    assert np.abs(position_acceleration_affine(eta, nu, hull)[0]).max() > 0.01  # still water: damped


def test_padded_polygons_match_the_unpadded_ones():
    shield, speed = usv16_shield(1)
    quay = np.array([[200.0, -50.0], [200.0, 50.0], [240.0, 50.0], [240.0, -50.0]])
    padded = np.concatenate([quay, np.full((3, 2), np.nan)])[None, None]  # 7 slots, 4 valid vertices
    vmask = np.array([[[True] * 4 + [False] * 3]])
    args = (FULL_AHEAD[None], np.array([[150.0, 10.0, 0.2]]), np.array([[speed, 0.0, 0.0]]))
    u0, info0 = shield.filter(*args, polygons=quay[None, None])
    shield.reset()  # same warm start
    u1, info1 = shield.filter(*args, polygons=padded, vertex_mask=vmask)
    np.testing.assert_array_equal(u0, u1)
    assert info0.status[0] == info1.status[0] == "solved_warm" and info1.invalid_inputs[0] == 0
    centre = info1.barrier_centre[0, 0]  # on the south edge (nearest to the prediction)
    assert centre[0] == pytest.approx(200.0) and -50.0 <= centre[1] <= 50.0


def test_relinearization_when_the_answer_flips_from_astern_to_ahead():
    # Traffic overtaking from 80 m astern at 6 m/s while the proposal is full astern: thrust ahead is what helps,
    # the first rows keep only the (conservative) astern line, and the answer, ahead, is re-solved on the ahead line.
    args = (np.array([[0.0, -1.0]]), np.zeros((1, 3)), np.zeros((1, 3)))
    kwargs = dict(vessel_pos=np.array([[[-80.0, 0.0]]]), vessel_vel=np.array([[[6.0, 0.0]]]))
    u, info = usv16_shield(1, HOCBF)[0].filter(*args, **kwargs)
    assert info.relinearizations[0] == 1 and info.status[0] == "solved_warm" and u[0, 1] > 0.0
    assert abs(info.max_violation[0]) < 1e-6 and info.active[0, 0]  # binding under the exact thrust map
    u_fw, _ = usv16_shield(1, VesselShieldConfig(allocation="forward", barrier="hocbf"))[0].filter(*args, **kwargs)
    np.testing.assert_allclose(u, u_fw, atol=1e-6)  # ahead, the forward gain is exact: same optimum
