"""Analytic checks of the hydrodynamic model (Fossen 2021, Ch. 6) and of the core's use of it."""

import mujoco
import numpy as np
import pytest

from usv_mj.sim.currents import CurrentConfig
from usv_mj.sim.hydrodynamics import (
    HullArrays,
    body_acceleration,
    coriolis_added_mass,
    coriolis_rigid_body,
    crossflow_drag,
    hoerner_drag_coefficient,
)
from usv_mj.vessels import get_vessel
from usv_mj.sim.world import World, WorldConfig


def hull_of(name="otter", num_sims=1):
    return HullArrays.from_params([get_vessel(name)], num_sims)


def test_coriolis_rigid_body_is_the_angular_velocity_form():
    # Fossen 2021, Property 10.1 / eq. 3.63: C_RB depends on r only, so at r = 0 it is the zero matrix,
    # whatever u and v; it exerts no force or moment, also in a current (nu_r != nu).
    hull = hull_of()
    nu = np.array([[[2.0, 0.7, 0.0]]])
    assert not coriolis_rigid_body(nu, hull.mass, hull.x_g).any()
    # The linear-velocity form [[0,0,-m(x_g r+v)],[0,0,m u],[m(x_g r+v),-m u,0]] applied to nu_r would
    # give a yaw moment m (v u_r - u v_r) ~ m u v: here 55 * (0.7*2.5 - 2.0*0.2) = 74.25 N m.
    m = 55.0
    linear_form = np.array([[0, 0, -m * 0.7], [0, 0, m * 2.0], [m * 0.7, -m * 2.0, 0]])
    nu_r = np.array([2.5, 0.2, 0.0])
    assert (linear_form @ nu_r)[2] == pytest.approx(74.25)
    # In the full model at r = 0 with no thrust, a vessel moving with the current feels nothing.
    nu_c = np.array([[[2.0, 0.7, 0.0]]])
    accel = body_acceleration(nu, nu_c, np.zeros((1, 1, 3)), hull)
    np.testing.assert_allclose(accel, 0.0, atol=1e-14)


def test_coriolis_matrices_are_skew_symmetric():
    hull = hull_of()
    nu = np.array([[[1.3, -0.4, 0.25]]])
    for matrix in (coriolis_rigid_body(nu, hull.mass, hull.x_g), coriolis_added_mass(nu, hull)):
        np.testing.assert_allclose(matrix, -np.swapaxes(matrix, -1, -2))


def test_munk_moment():
    # C_A(nu_r) nu_r yaw component: (X_udot - Y_vdot) u_r v_r at r = 0 (Fossen 2021, eq. 6.51).
    hull = hull_of()
    nu_r = np.array([[[2.0, 0.3, 0.0]]])
    moment = (coriolis_added_mass(nu_r, hull) @ nu_r[..., None])[0, 0, 2, 0]
    assert moment == pytest.approx((-5.5 + 82.5) * 2.0 * 0.3)


def test_hoerner_and_crossflow_against_hand_computation():
    # Otter pontoon: B/2T = 0.25 / (2 * 0.134146) = 0.93182 -> between 0.8336 (0.8796) and 0.9880 (0.8284).
    cd = hoerner_drag_coefficient(0.25, 55 / 410)
    expected = 0.8796 + (0.93182 - 0.8336) / (0.9880 - 0.8336) * (0.8284 - 0.8796)
    assert cd == pytest.approx(expected, abs=1e-4)
    # Pure sway at v = 1 m/s: Y = -0.5 rho T Cd v|v| L * 21/20 (Fossen sums 21 stations with dx = L/20).
    hull = hull_of()
    tau = crossflow_drag(np.array([[[0.0, 1.0, 0.0]]]), hull)[0, 0]
    assert tau[1] == pytest.approx(-0.5 * 1026 * (55 / 410) * cd * 2.0 * 21 / 20, rel=1e-6)
    assert tau[2] == pytest.approx(0.0, abs=1e-9)  # symmetric stations: no moment


def run_world(vessel="otter", shaft=(80.0, 80.0), seconds=30.0, current=None, num_sims=1):
    config = WorldConfig(current=current or CurrentConfig())
    world = World([get_vessel(vessel)], num_sims=num_sims, config=config)
    for _ in range(int(round(seconds / world.control_dt))):
        world.step(shaft_speed=np.tile(shaft, (num_sims, 1, 1)))
    return world


@pytest.mark.parametrize("vessel", ["otter", "ferry"])
def test_steady_surge_speed_closed_form(vessel):
    # Equal shaft speeds, no current: D u = 2 k n^2, so u = 2 k n^2 / X_u.
    p = get_vessel(vessel)
    n = 0.8 * p.n_max
    world = run_world(vessel, (n, n), seconds=60.0 * np.sqrt(p.length / 2))
    u, v, r = world.nu()[0, 0]
    assert u == pytest.approx(2 * p.k_forward * n**2 / p.d_surge, rel=1e-6)
    assert abs(v) < 1e-9 and abs(r) < 1e-9  # a symmetric allocation goes straight
    assert abs(world.eta()[0, 0, 1]) < 1e-9  # ... exactly north


def test_shaft_speed_reaches_63_percent_at_time_constant():
    p = get_vessel("heavy")  # T_n = 0.5 s = 5 control steps
    world = World([p])
    for _ in range(5):
        world.step(shaft_speed=np.array([[[100.0, -100.0]]]))
    np.testing.assert_allclose(world.shaft_speed()[0, 0], [100 * (1 - np.exp(-1)), -100 * (1 - np.exp(-1))],
                               rtol=1e-9)


def test_uniform_current_carries_stopped_vessel_at_current_velocity():
    current = CurrentConfig(speed=0.8, direction_deg=30.0)
    world = run_world(shaft=(0.0, 0.0), seconds=20.0, current=current)
    expected = 0.8 * np.array([np.cos(np.deg2rad(30)), np.sin(np.deg2rad(30))])
    # From rest the vessel is accelerated by the current; after 20 s it moves with the water.
    np.testing.assert_allclose(world.ground_velocity()[0, 0], expected, atol=1e-4)
    # Started at the current velocity, it moves with it exactly from the first step.
    world = World([get_vessel("otter")], config=WorldConfig(current=current))
    world.reset(nu=np.array([*(0.8 * np.array([np.cos(np.deg2rad(30)), np.sin(np.deg2rad(30))])), 0.0]))
    for _ in range(100):
        world.step(shaft_speed=np.zeros((1, 1, 2)))
    np.testing.assert_allclose(world.ground_velocity()[0, 0], expected, atol=1e-12)
    np.testing.assert_allclose(world.eta()[0, 0, :2], expected * 10.0, atol=1e-9)


def test_mujoco_mass_matrix_and_bias_match_the_analytic_planar_terms():
    # The core writes qfrc = M_mj a + c_mj analytically; check against MuJoCo's own mj_fullM and RNE.
    world = World([get_vessel("otter"), get_vessel("workboat")])
    model, data = world.model, mujoco.MjData(world.model)
    rng = np.random.default_rng(3)
    for _ in range(5):
        data.qpos[:] = rng.uniform(-3, 3, model.nq)
        data.qvel[:] = rng.uniform(-2, 2, model.nv)
        mujoco.mj_forward(model, data)
        full = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, full)
        for slot, p in enumerate(world.vessels):
            theta, theta_dot = data.qpos[3 * slot + 2], data.qvel[3 * slot + 2]
            m, mxg = p.mass, p.mass * p.x_g
            analytic = np.array([[m, 0, -mxg * np.sin(theta)], [0, m, mxg * np.cos(theta)],
                                 [-mxg * np.sin(theta), mxg * np.cos(theta), p.inertia_origin]])
            block = slice(3 * slot, 3 * slot + 3)
            np.testing.assert_allclose(full[block, block], analytic, rtol=1e-9, atol=1e-9)
            bias = [-mxg * np.cos(theta) * theta_dot**2, -mxg * np.sin(theta) * theta_dot**2, 0.0]
            np.testing.assert_allclose(data.qfrc_bias[block], bias, rtol=1e-9, atol=1e-9)
