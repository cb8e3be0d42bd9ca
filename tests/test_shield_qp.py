"""CBF shield solver layer (paper §3.6): HOCBF rows, the ProxSuite QP with its fallbacks, the batched shield.

References are independent of ProxSuite: CLARABEL through CVXPY (SLSQP if CVXPY is missing), closed-form
projections, finite differences of the barrier along simulated trajectories.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from usv_mj.shield.barriers import (
    barrier_value,
    hocbf_constraints,
    nearest_point_on_polygon,
    points_in_polygon,
    relative_state,
)
from usv_mj.shield import STATUSES, BatchedShield, CBFShield, ShieldConfig

BOX = (-np.ones(2), np.ones(2))


def reference_qp(u_rl, G, b, lo, hi, weight=None):
    """min (u - u_rl)^T W (u - u_rl) s.t. G u <= b, lo <= u <= hi, without ProxSuite."""
    w = np.ones_like(u_rl) if weight is None else weight
    try:
        import cvxpy as cp
    except ImportError:  # pragma: no cover - cvxpy is a test extra
        from scipy.optimize import minimize

        cons = [{"type": "ineq", "fun": lambda u: b - G @ u, "jac": lambda u: -G}]
        res = minimize(lambda u: np.sum(w * (u - u_rl) ** 2), np.clip(u_rl, lo, hi), jac=lambda u: 2 * w * (u - u_rl),
                       bounds=list(zip(lo, hi)), constraints=cons, method="SLSQP", options={"ftol": 1e-14})
        return res.x
    u = cp.Variable(u_rl.size)
    cp.Problem(cp.Minimize(cp.sum(cp.multiply(w, cp.square(u - u_rl)))), [G @ u <= b, u >= lo, u <= hi]).solve(
        solver="CLARABEL", tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    return u.value


def random_qp(rng, K, violate=True):
    """Unit-normal rows around the origin with positive bounds (0 is strictly feasible), proposal outside."""
    ang = rng.uniform(0, 2 * np.pi, K)
    G = np.stack([np.cos(ang), np.sin(ang)], -1) * rng.uniform(0.5, 2.0, (K, 1))
    b = rng.uniform(0.05, 0.8, K)
    r = rng.uniform(0.9, 1.6) if violate else 0.0
    th = rng.uniform(0, 2 * np.pi)
    return G, b, r * np.array([np.cos(th), np.sin(th)])


# ------------------------------------------------------------------ QP against references
@pytest.mark.parametrize("K", [1, 3, 10, 25])
@pytest.mark.parametrize("weighted", [False, True])
def test_qp_matches_reference(K, weighted):
    rng = np.random.default_rng(K + 100 * weighted)
    weight = np.array([1.0, 4.0]) if weighted else None
    shield = CBFShield(*BOX, weight=weight)
    for _ in range(6):
        G, b, u_rl = random_qp(rng, K)
        u, rec = shield.filter(u_rl, G, b)
        np.testing.assert_allclose(u, reference_qp(u_rl, G, b, *BOX, weight), atol=2e-6)
        assert rec.status in STATUSES and not rec.relaxed and not rec.emergency
        assert rec.max_violation <= 1e-6
        assert rec.delta_norm == pytest.approx(np.linalg.norm(u - u_rl))


def test_single_halfspace_closed_form():
    # a.u <= beta with W = diag(w): u* = u_rl - W^-1 a (a.u_rl - beta) / (a^T W^-1 a), inside the box here.
    a, beta, u_rl, w = np.array([1.0, 2.0]), 0.5, np.array([0.6, 0.4]), np.array([1.0, 3.0])
    expected = u_rl - (a / w) * (a @ u_rl - beta) / (a @ (a / w))
    u, rec = CBFShield(*BOX, weight=w).filter(u_rl, a[None], np.array([beta]))
    np.testing.assert_allclose(u, expected, atol=1e-7)
    assert rec.status == "solved_warm" and rec.active == (0,) and rec.modified


def test_passthrough_is_bit_identical():
    shield = CBFShield(*BOX)
    u_rl = np.array([0.123456789012345, -0.3])
    G, b = np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([0.5, 0.5])
    u, rec = shield.filter(u_rl, G, b)
    assert u.tobytes() == u_rl.tobytes() and u is not u_rl
    assert (rec.status, rec.active, rec.modified, rec.delta_norm, rec.n_working) == ("passthrough", (), False, 0.0, 0)
    u, rec = shield.filter(u_rl, np.zeros((0, 2)), np.zeros(0))  # no obstacles at all
    assert u.tobytes() == u_rl.tobytes() and rec.status == "passthrough"
    assert shield.counters["passthrough"] == 2 and len(shield.log) == 2


def test_clipped_proposal_needs_no_qp():
    u, rec = CBFShield(*BOX).filter(np.array([3.0, 0.2]), np.array([[0.0, 1.0]]), np.array([0.5]))
    np.testing.assert_array_equal(u, [1.0, 0.2])
    assert rec.status == "clipped" and rec.modified and rec.n_working == 0


# ------------------------------------------------------------------ fallbacks
def test_infeasible_rows_take_the_slack_path():
    shield = CBFShield(*BOX)
    # u0 <= -0.5 and u0 >= 0.5 contradict: the symmetric relaxed optimum is u0 = 0.
    u, rec = shield.filter(np.array([0.2, 0.3]), np.array([[1.0, 0.0], [-1.0, 0.0]]), np.array([-0.5, -0.5]))
    assert rec.status == "relaxed" and rec.relaxed and not rec.emergency
    np.testing.assert_allclose(u, [0.0, 0.3], atol=1e-4)
    assert rec.max_violation == pytest.approx(0.5, abs=1e-4) and set(rec.active) == {0, 1}
    # The box is a hard limit: u0 <= -2 cannot be met, the shield brakes at the limit.
    u, rec = shield.filter(np.array([0.5, 0.0]), np.array([[1.0, 0.0]]), np.array([-2.0]))
    assert rec.relaxed and u[0] == pytest.approx(-1.0, abs=1e-6)
    assert shield.counters["relaxed"] == 2


def reference_relaxed(u_rl, G, b, lo, hi, rho):
    """min ||u - u_rl||^2 + sum rho (s^2 / 2 + s), G u - s <= b, s >= 0, box: the relaxed QP over all rows."""
    import cvxpy as cp

    u, s = cp.Variable(2), cp.Variable(len(b))
    cp.Problem(cp.Minimize(cp.sum_squares(u - u_rl) + rho * (cp.sum_squares(s) / 2 + cp.sum(s))),
               [G @ u - s <= b, s >= 0, u >= lo, u <= hi]).solve(solver="CLARABEL", tol_gap_abs=1e-12,
                                                                 tol_gap_rel=1e-12, tol_feas=1e-12)
    return u.value


def test_relaxed_constraint_generation_equals_the_full_relaxation():
    # 25 rows of which a few contradict: slacks only on the working set, rows joining as the answer violates them,
    # must give the optimum of the relaxed QP with a slack on every row; and the infeasibility report of the
    # unrelaxed QP goes straight to it (no cold re-solve).
    pytest.importorskip("cvxpy")
    rng = np.random.default_rng(7)
    shield = CBFShield(*BOX, ShieldConfig(slack_penalty=1e4))
    for trial in range(5):
        G, b, u_rl = random_qp(rng, 22)
        ang = rng.uniform(0, 2 * np.pi)
        d = np.array([np.cos(ang), np.sin(ang)])
        G = np.vstack([G, d, -d, [0.0, 1.0]])  # d.u <= -0.3 and d.u >= 0.4 contradict
        b = np.concatenate([b, [-0.3, -0.4, 0.9]])
        u, rec = shield.filter(u_rl, G, b)
        assert rec.status == "relaxed" and rec.n_working < len(b)
        full, k = shield._solve_relaxed(u_rl, G, b, set(range(len(b))))  # slacks on every row, same solver
        assert k == len(b)
        np.testing.assert_allclose(u, full, atol=1e-9)
        # Against CLARABEL: ProxSuite's relaxed answers are off by up to ~2e-4 (seen; its tolerances apply to the
        # equilibrated problem, and the 1e4 slack weights scale it strongly): harmless for a command in [-1, 1].
        np.testing.assert_allclose(u, reference_relaxed(u_rl, G, b, *BOX, 1e4), atol=1e-3)
    # Each infeasible QP went straight from the warm attempt to the relaxation (no cold re-solve), on ProxSuite's
    # infeasibility report or, as it mostly ends there, at its iteration cap.
    c = shield.counters
    assert c["relaxed"] == 5 and c["cold_resolve"] == 0 and c["infeasible_reported"] + c["max_iter_reached"] == 5


def test_emergency_when_the_relaxed_qp_fails(monkeypatch):
    shield = CBFShield(*BOX)
    monkeypatch.setattr(shield, "_solve_relaxed", lambda *a: None)
    u, rec = shield.filter(np.array([0.5, 0.0]), np.array([[1.0, 0.0]]), np.array([-2.0]),
                           emergency_action=np.array([-5.0, 0.0]))
    np.testing.assert_array_equal(u, [-1.0, 0.0])  # the given manoeuvre, clipped
    assert rec.status == "emergency" and rec.emergency and rec.reason == "relaxed QP failed"


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_proposal_never_gives_nan(bad):
    shield = CBFShield(*BOX)
    G, b = np.array([[1.0, 0.0]]), np.array([-0.5])  # u0 <= -0.5, violated by the zero fallback
    u, rec = shield.filter(np.array([bad, 0.3]), G, b)
    assert np.isfinite(u).all() and u[0] == pytest.approx(-0.5, abs=1e-6) and u[1] == pytest.approx(0.0, abs=1e-6)
    assert rec.nan_proposal and rec.modified and shield.counters["nan_proposal"] == 1
    u, rec = shield.filter(np.full(2, np.nan), np.zeros((0, 2)), np.zeros(0), fallback=np.array([0.2, 9.0]))
    np.testing.assert_array_equal(u, [0.2, 1.0])  # fallback clipped to the box
    assert shield.counters["nan_proposal"] == 2 and rec.status == "passthrough" and rec.modified


def test_non_finite_rows_hand_over():
    shield = CBFShield(*BOX)
    for G, b in [(np.array([[np.nan, 0.0]]), np.array([0.0])), (np.array([[1.0, 0.0]]), np.array([np.nan])),
                 (np.array([[1.0, 0.0]]), np.array([-np.inf]))]:
        u, rec = shield.filter(np.array([0.5, 0.5]), G, b, emergency_action=np.array([0.0, -1.0]))
        assert rec.emergency and np.array_equal(u, [0.0, -1.0])
    u, rec = shield.filter(np.array([0.5, 0.5]), np.array([[1.0, 0.0]]), np.array([np.inf]))  # +inf: no limit
    assert rec.status == "passthrough"


def test_warm_start_across_jumps_stays_correct():
    rng = np.random.default_rng(7)
    shield = CBFShield(*BOX)
    G0, b0, _ = random_qp(rng, 25)
    for i in range(40):
        G, b = G0 + 0.01 * np.sin(0.1 * i), b0 + 0.02 * np.cos(0.1 * i)
        u_rl = 1.3 * np.array([np.cos(0.05 * i), np.sin(0.05 * i)]) * (-1.0 if i % 10 == 9 else 1.0)  # jumps
        u, rec = shield.filter(u_rl, G, b)
        np.testing.assert_allclose(u, reference_qp(u_rl, G, b, *BOX), atol=2e-6)
        assert rec.status in ("solved_warm", "solved_cold")


def test_wrong_warm_answer_is_caught_and_solved_cold(monkeypatch):
    # ProxSuite 0.8.0 can report PROXQP_SOLVED for a feasible but non-optimal point; emulate one.
    real_run = CBFShield._run
    calls = []

    def lying_run(entry, H, g, C, u, lo, hi, cold):
        out = real_run(entry, H, g, C, u, lo, hi, cold)
        calls.append(cold)
        return (np.zeros(2), np.zeros(C.shape[0] + 2)) if not cold else out  # 0 is feasible, not optimal

    shield = CBFShield(*BOX)
    monkeypatch.setattr(CBFShield, "_run", staticmethod(lying_run))
    G, b, u_rl = np.array([[1.0, 1.0]]), np.array([0.5]), np.array([0.9, 0.1])
    u, rec = shield.filter(u_rl, G, b)
    np.testing.assert_allclose(u, [0.65, -0.15], atol=1e-7)  # projection onto u0 + u1 = 0.5
    assert rec.status == "solved_cold" and calls == [False, True] and shield.counters["cold_resolve"] == 1


# ------------------------------------------------------------------ HOCBF rows
def test_hocbf_rows_match_finite_differences():
    # Double integrator p_ddot = u: psi_2 = h_ddot + (k1 + k2) h_dot + k1 k2 h must equal b - G u.
    k1, k2, d, dt = 0.7, 1.3, 5.0, 1e-4
    p, v, u = np.array([12.0, -7.0]), np.array([-2.0, 1.5]), np.array([0.3, -0.8])
    A1, a0 = np.eye(2), np.zeros(2)
    G, b = hocbf_constraints(p, v, a0, A1, d, k1, k2, normalize=False)
    hs = [barrier_value(p + v * t + 0.5 * u * t * t, d) for t in (-dt, 0.0, dt)]
    h_dot, h_ddot = (hs[2] - hs[0]) / (2 * dt), (hs[2] - 2 * hs[1] + hs[0]) / dt**2
    assert b - G @ u == pytest.approx(h_ddot + (k1 + k2) * h_dot + k1 * k2 * hs[1], rel=1e-6)
    np.testing.assert_allclose(G, -2 * p)  # pushing towards the obstacle (u along -p) tightens the row
    Gn, bn = hocbf_constraints(p, v, a0, A1, d, k1, k2)
    np.testing.assert_allclose(np.r_[Gn, bn] * 2 * np.linalg.norm(p), np.r_[G, b])


def test_flat_rows_are_exact_for_a_straight_edge():
    # Wall north = 0 (an edge of a big polygon); the true barrier is (north)^2 - d^2.
    k1, k2, d, dt = 0.5, 0.5, 3.0, 1e-4
    wall = np.array([[0.0, -1e3], [0.0, 1e3], [-1e3, 1e3], [-1e3, -1e3]])
    x, v, u = np.array([4.0, 2.0]), np.array([-1.0, 3.0]), np.array([0.2, 0.1])

    def h_true(t):
        return (x[0] + v[0] * t + 0.5 * u[0] * t * t) ** 2 - d**2

    hs = [h_true(t) for t in (-dt, 0.0, dt)]
    psi2 = (hs[2] - 2 * hs[1] + hs[0]) / dt**2 + (k1 + k2) * (hs[2] - hs[0]) / (2 * dt) + k1 * k2 * hs[1]
    p, p_dot = relative_state(x, v, nearest_point_on_polygon(x, wall))
    G, b = hocbf_constraints(p, p_dot, np.zeros(2), np.eye(2), d, k1, k2, flat=True, normalize=False)
    assert b - G @ u == pytest.approx(psi2, rel=1e-6)
    G, b = hocbf_constraints(p, p_dot, np.zeros(2), np.eye(2), d, k1, k2, normalize=False)
    assert b - G @ u > psi2 + 1.0  # the point formula over-estimates h_ddot by 2 v_tangential^2 = 18


def test_polygon_helpers_are_vectorized():
    square = np.array([[0.0, 0.0], [0.0, 10.0], [10.0, 10.0], [10.0, 0.0]])
    pts = np.array([[[-3.0, 5.0], [12.0, 13.0]], [[5.0, 5.0], [4.0, 1.0]]])  # (2, 2, 2)
    near = nearest_point_on_polygon(pts, square)
    np.testing.assert_allclose(near, [[[0.0, 5.0], [10.0, 10.0]], [[0.0, 5.0], [4.0, 0.0]]])
    np.testing.assert_array_equal(points_in_polygon(pts, square), [[False, False], [True, True]])


def simulate(obstacle_pos, obstacle_vel, x0, v0, u_rl, shield, d_safe, k, steps=1500, dt=0.01):
    """Euler double integrator with the shield in the loop; returns the minimum obstacle distance."""
    x, v, ob, d_min = x0.astype(float), v0.astype(float), obstacle_pos.astype(float), np.inf
    for _ in range(steps):
        u = u_rl
        if shield is not None:
            p, p_dot = relative_state(x, v, ob, obstacle_vel)
            G, b = hocbf_constraints(p[None], p_dot[None], np.zeros((1, 2)), np.eye(2)[None], d_safe, k, k)
            u, rec = shield.filter(u_rl, G, b)
            assert not rec.relaxed and not rec.emergency
        x, v, ob = x + dt * v, v + dt * u, ob + dt * obstacle_vel
        d_min = min(d_min, float(np.linalg.norm(x - ob)))
    return d_min


@pytest.mark.parametrize("case", ["static_circle", "moving_vessel"])
def test_shield_keeps_a_double_integrator_out_of_d_safe(case):
    d_safe, k = 10.0, 0.5  # circle radius folded into d_safe
    x0 = np.array([-40.0, 0.0])  # [north, east] m
    if case == "static_circle":  # full throttle north, straight at a buoy 40 m ahead, at 4 m/s
        ob, ob_v, v0, u_rl = np.zeros(2), np.zeros(2), np.array([4.0, 0.0]), np.array([1.0, 0.0])
    else:  # a vessel from the west at 3 m/s, both reach the origin at t = 13.3 s; own ship holds 3 m/s north
        ob, ob_v, v0, u_rl = np.array([0.0, -40.0]), np.array([0.0, 3.0]), np.array([3.0, 0.0]), np.zeros(2)
    assert simulate(ob, ob_v, x0, v0, u_rl, None, d_safe, k) < 1.0  # unshielded: collision
    shield = CBFShield(*BOX, ShieldConfig(k1=k, k2=k, d_safe=d_safe))
    assert simulate(ob, ob_v, x0, v0, u_rl, shield, d_safe, k) >= d_safe
    assert shield.counters["solved_warm"] + shield.counters["solved_cold"] > 0


# ------------------------------------------------------------------ config and shapes
@pytest.mark.parametrize("kwargs, match", [
    ({"k1": 0.0}, r"ShieldConfig\.k1 must be a finite number in \(0, 100\]"),
    ({"k2": -1.0}, r"ShieldConfig\.k2 must be"),
    ({"d_safe": math.inf}, r"ShieldConfig\.d_safe must be a finite number"),
    ({"slack_penalty": 0.5}, r"ShieldConfig\.slack_penalty must be a finite number in \[1, 1e\+12\]"),
    ({"max_constraints": 0}, r"ShieldConfig\.max_constraints must be an integer in \[1, 4096\]"),
    ({"max_iter": 10.5}, r"ShieldConfig\.max_iter must be an integer"),
    ({"mu_in": 2.0}, r"ShieldConfig\.mu_in must be"),
    ({"backend": "sparse"}, r"ShieldConfig\.backend must be one of \['automatic', 'primal_dual_ldlt', 'primal_ldlt'\]"),
    ({"eps_abs": 1e-4}, r"ShieldConfig\.eps_abs \(0\.0001\) must not exceed feas_tol"),
])
def test_config_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ShieldConfig(**kwargs)


def test_shape_and_bound_errors():
    with pytest.raises(ValueError, match="need finite u_min <= u_max"):
        CBFShield(np.ones(2), -np.ones(2))
    with pytest.raises(ValueError, match="weight must be finite and > 0"):
        CBFShield(*BOX, weight=np.array([1.0, 0.0]))
    shield = CBFShield(*BOX, ShieldConfig(max_constraints=2))
    with pytest.raises(ValueError, match="K <= max_constraints=2"):
        shield.filter(np.zeros(2), np.zeros((3, 2)), np.zeros(3))
    with pytest.raises(ValueError, match=r"expected u_rl \(2,\)"):
        shield.filter(np.zeros(3), np.zeros((1, 2)), np.zeros(1))


# ------------------------------------------------------------------ batched
def test_batched_equals_unbatched_per_env():
    rng = np.random.default_rng(3)
    B, K, steps = 12, 6, 15
    batched = BatchedShield(B, *BOX)
    singles = [CBFShield(*BOX) for _ in range(B)]
    G0 = rng.normal(size=(B, K, 2))
    b0 = rng.uniform(0.05, 0.8, (B, K))
    for t in range(steps):
        G, b = G0 + 0.02 * t, b0 + 0.01 * np.sin(t)
        u_rl = rng.uniform(-1.6, 1.6, (B, 2))
        u_rl[0] = 0.0  # passthrough
        u_rl[1] = [5.0, 0.0] if t % 2 else [np.nan, 0.0]
        b[2, :2], G[2, :2] = -0.5, [[1.0, 0.0], [-1.0, 0.0]]  # infeasible: relaxed
        u, info = batched.filter(u_rl, G, b)
        for i in range(B):
            ui, rec = singles[i].filter(u_rl[i], G[i], b[i])
            assert u[i].tobytes() == ui.tobytes(), (t, i, info.status[i], rec.status)
            assert info.status[i] == rec.status and info.nan_proposal[i] == rec.nan_proposal
            assert info.delta_norm[i] == pytest.approx(rec.delta_norm)
        assert np.isfinite(u).all()
    for key in (*STATUSES, "nan_proposal"):
        assert batched.counters[key] == sum(single.counters[key] for single in singles), key
    assert batched.counters["relaxed"] >= steps and batched.counters["passthrough"] >= steps


def test_batched_pipeline_shapes_from_config():
    # Own ships (B, 1, 2) against K obstacles (B, K, 2) -> rows (B, K, m) -> BatchedShield.
    rng = np.random.default_rng(5)
    B, K = 4, 3
    cfg = ShieldConfig(k1=0.4, k2=0.6, d_safe=20.0)
    own, vel = rng.uniform(-50, 50, (B, 1, 2)), rng.uniform(-3, 3, (B, 1, 2))
    obstacles = rng.uniform(-100, 100, (B, K, 2))
    p, p_dot = relative_state(own, vel, obstacles)
    A1 = np.broadcast_to(np.diag([0.5, 2.0]), (B, 1, 2, 2))  # e.g. sway and surge authority (m/s^2 per unit u)
    G, b = cfg.barrier_rows(p, p_dot, np.zeros((B, 1, 2)), A1, d_safe=cfg.d_safe + rng.uniform(0, 5, (B, K)))
    assert G.shape == (B, K, 2) and b.shape == (B, K)
    u, info = BatchedShield(B, *BOX, cfg).filter(rng.uniform(-1, 1, (B, 2)), G, b)
    assert u.shape == (B, 2) and np.isfinite(u).all() and info.status.shape == (B,)
    assert np.all(np.einsum("bkm,bm->bk", G, u) - b <= 1e-6) or info.relaxed.any()
