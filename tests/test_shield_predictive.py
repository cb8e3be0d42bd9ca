"""The predictive (look-ahead) barrier of the vessel shield: its integrals, predictions and rows against
independent references (quadrature, the simulated hull model, finite differences along trajectories)."""

from __future__ import annotations

import numpy as np
import pytest

from usv_mj.shield.affine import ego_hull, position_velocity, predict, propeller_thrust_exact, yaw_and_position_thrust
from usv_mj.shield.predictive import (
    BrakePath,
    FleePath,
    HoldPath,
    point_clearance,
    polygon_clearance,
    predictive_rows,
    sample_times,
    turn_integrals,
)
from usv_mj.vessels import get_vessel
from usv_mj.sim.world import World


def rotation(theta):
    return np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])


@pytest.mark.parametrize("r", [0.13, -0.2, 1e-4, 0.0])
def test_turn_integrals_match_quadrature(r):
    tau = 7.0
    t = np.linspace(0.0, tau, 20001)
    M = np.trapezoid(np.stack([rotation(r * x) for x in t]), t, axis=0)
    N = np.trapezoid(np.stack([x * rotation(r * x) for x in t]), t, axis=0)
    s1, c1, s2, c2 = turn_integrals(r, tau)
    np.testing.assert_allclose(M, [[s1, -c1], [c1, s1]], atol=1e-7)
    np.testing.assert_allclose(N, [[s2, -c2], [c2, s2]], atol=1e-6)


def test_turn_integrals_are_continuous_where_the_series_takes_over():
    lo, hi = np.array(turn_integrals(0.99999e-2 / 7.0, 7.0)), np.array(turn_integrals(1.00001e-2 / 7.0, 7.0))
    np.testing.assert_allclose(lo, hi, rtol=1e-4, atol=1e-9)


def test_flee_path_reaches_the_top_speed_along_the_bow():
    k, a = np.array([0.45]), np.array([3.9])
    # bow north, drifting east
    path = FleePath(np.zeros((1, 2)), np.array([[0.0, 2.0]]), np.zeros(1), np.zeros(1), k, a)
    np.testing.assert_allclose(path.velocity(np.array([[60.0]]))[0, 0], [a[0] / k[0], 0.0], atol=1e-9)
    # east drift decays: travelled 2 (1 - e^{-k t}) / k east
    np.testing.assert_allclose(path.at(np.array([[60.0]]))[0, 0, 1], 2.0 / k[0], rtol=1e-9)


@pytest.mark.parametrize("path_of", ["hold", "flee"])
def test_paths_are_the_integrals_of_their_velocities(path_of):
    p, V, r = np.array([[3.0, -2.0]]), np.array([[1.5, 2.5]]), np.array([0.09])
    path = HoldPath(p, V, r) if path_of == "hold" else FleePath(p, V, np.array([0.4]), r, np.array([0.45]),
                                                                np.array([3.9]))
    t = np.linspace(0.0, 12.0, 24001)
    vel = path.velocity(t[None])[0]
    np.testing.assert_allclose(path.velocity(np.zeros((1, 1)))[0, 0], V[0], atol=1e-12)
    np.testing.assert_allclose(path.at(np.array([[12.0]]))[0, 0], p[0] + np.trapezoid(vel, t, axis=0), atol=1e-6)


def test_brake_path_stops_where_the_surge_model_does():
    # u_dot = -k u - a from U: integrate numerically and compare the stopping distance and time.
    k, a, U, delay = np.array([0.45]), np.array([2.2]), 8.0, 0.5
    path = BrakePath(np.zeros((1, 2)), np.array([[U, 0.0]]), k, a, delay)
    dt, u, s, t = 1e-4, U, U * delay, delay
    while u > 0:
        u -= dt * (k[0] * u + a[0])
        s += dt * max(u, 0.0)
        t += dt
    assert path.t_stop[0] + delay == pytest.approx(t, abs=1e-3)
    np.testing.assert_allclose(path.at(np.array([[t + 5.0]]))[0, 0], [s, 0.0], atol=1e-3)
    np.testing.assert_allclose(path.velocity(np.array([[t + 1.0]])), 0.0)


def usv16(num):
    return ego_hull(World([get_vessel("usv16")], num_sims=num).hull)


@pytest.mark.parametrize("backup", ["hold", "brake", "flee"])
def test_rows_are_the_time_derivative_of_the_predicted_clearance(backup):
    # The row's h_dot under the hull model equals the finite difference of h along the model's own trajectory.
    hull = usv16(3)
    eta = np.array([[0.0, 0.0, 0.3], [10.0, 5.0, -1.0], [0.0, 0.0, 2.0]])
    nu = np.array([[6.0, 0.2, 0.05], [3.0, -0.1, -0.08], [8.0, 0.0, 0.0]])
    action = np.array([[0.3, 0.5], [-0.5, 0.8], [0.2, -0.6]])
    obs = np.array([[[150.0, 60.0]], [[80.0, -90.0]], [[-100.0, 200.0]]])
    ov = np.array([[[-3.0, 0.5]], [[1.0, 2.0]], [[0.0, -4.0]]])
    obs_r = np.array([[0.02], [-0.05], [0.0]])
    taus = sample_times(0.5, 15.0, 0.5)
    inv = hull.mass_matrix_inv[:, 0, 0]
    k, a = hull.d_surge * inv, 2.0 * hull.k_reverse * hull.n_min**2 * inv
    a_fwd = 2.0 * hull.k_forward * hull.n_max**2 * inv

    def value(e, n_, t):
        V = position_velocity(e, n_)
        path = {"hold": lambda: HoldPath(e[:, :2], V, n_[:, 2]), "brake": lambda: BrakePath(e[:, :2], V, k, a, 0.5),
                "flee": lambda: FleePath(e[:, :2], V, e[:, 2], n_[:, 2], k, a_fwd)}[backup]()
        # the obstacle moved on its arc for t s: shift it (constant-turn prediction is time-shift invariant)
        s1, c1, _, _ = turn_integrals(obs_r, t)
        pos = obs + np.stack([s1 * ov[..., 0] - c1 * ov[..., 1], c1 * ov[..., 0] + s1 * ov[..., 1]], -1)
        vel = np.stack([np.cos(obs_r * t) * ov[..., 0] - np.sin(obs_r * t) * ov[..., 1],
                        np.sin(obs_r * t) * ov[..., 0] + np.cos(obs_r * t) * ov[..., 1]], -1)
        return path, point_clearance(path, pos, vel, taus, obs_r, margin_accel=0.2, refine=False), V

    path, (h, tau, d, vel_at), V = value(eta, nu, 0.0)
    n = d / np.linalg.norm(d, axis=-1, keepdims=True)
    jvn, q, drift = path.jacobian_terms(tau, n)
    a0, P, rho0, rho1 = yaw_and_position_thrust(eta, nu, hull)
    G, b = predictive_rows(jvn, q, drift, n, tau, h, V, vel_at, a0, P, rho0, rho1, gamma=0.0)
    h_dot = (b - np.einsum("bki,bi->bk", G, propeller_thrust_exact(action, hull))) * tau
    dt = 1e-3  # central differences: predict() integrates backwards for a negative horizon
    h_pm = [value(*predict(eta, nu, hull, action, s * dt), s * dt)[1][0] for s in (1.0, -1.0)]
    np.testing.assert_allclose(h_dot, (h_pm[0] - h_pm[1]) / (2 * dt), rtol=1e-4, atol=1e-4)


def test_polygon_clearance_sees_the_predicted_entry():
    # Heading east at 5 m/s towards a square 40 m ahead: the hold prediction enters it, the brake one stops short.
    square = np.array([[[[-20.0, 40.0], [20.0, 40.0], [20.0, 80.0], [-20.0, 80.0]]]])
    vmask = np.ones((1, 1, 4), bool)
    taus = sample_times(0.5, 15.0, 0.5)
    p, V = np.zeros((1, 2)), np.array([[0.0, 5.0]])
    dist, tau, n, nearest, usable = polygon_clearance(HoldPath(p, V, np.zeros(1)), square, vmask, taus)
    # deepest at the centre (20 m inside, all four edges equally near), n a unit vector along an edge normal
    assert usable.all() and dist[0, 0] == pytest.approx(-20.0) and tau[0, 0] == pytest.approx(12.0)
    assert np.abs(n[0, 0]).max() == pytest.approx(1.0) and np.linalg.norm(n[0, 0]) == pytest.approx(1.0)
    dist_b, *_ = polygon_clearance(BrakePath(p, V, np.array([0.45]), np.array([2.2]), 0.5), square, vmask, taus)
    assert 30.0 < dist_b[0, 0] < 40.0
