"""The compiled physics kernels against the numpy code they replaced (tests/reference_hydrodynamics.py).

Random states over every vessel class, with zero velocities, large drift angles and fast turns, currents
(shear, eddies, slow variation) and wind. The kernels sum the 21 cross-flow strips in order where numpy
summed pairwise, so results agree to round-off: within 1e-12 of the sum of the magnitudes of the terms
that make each result (the bound of any summation order), which is rtol 1e-12 unless terms cancel.
The random draws are bit-identical.
"""

import types

import numpy as np
import pytest
import reference_hydrodynamics as ref

from usv_mj.geometry import wrap_pi
from usv_mj.sim import hydrodynamics, rng
from usv_mj.sim.currents import CurrentConfig, CurrentField
from usv_mj.sim.hydrodynamics import HullArrays
from usv_mj.sim.sensors import SensorConfig, Sensors
from usv_mj.vessels import VESSEL_NAMES, get_vessel
from usv_mj.sim.weather import Weather, WeatherConfig
from usv_mj.sim.world import World, WorldConfig

RTOL = 1e-12
NUM_SIMS = 64


def mixed_hull(num_sims=NUM_SIMS, seed=0):
    """Hulls of every class in every slot order, with randomised scales (B, V = len(VESSEL_NAMES))."""
    g = np.random.default_rng(seed)
    table = [[get_vessel(VESSEL_NAMES[(b + j) % len(VESSEL_NAMES)]) for j in range(len(VESSEL_NAMES))]
             for b in range(num_sims)]
    shape = (num_sims, len(VESSEL_NAMES))
    scales = {name: g.uniform(0.7, 1.3, shape) for name in ("mass", "inertia", "added_mass", "damping")}
    return HullArrays.from_params(table, num_sims, scales)


def random_state(hull, seed=1):
    """Body and current velocities (m/s, rad/s) and forces: random, plus rows at rest, in pure sway
    (drift angle 90 deg), in a fast turn, and moving with the current."""
    g = np.random.default_rng(seed)
    shape = hull.mass.shape
    scale = np.sqrt(hull.length)  # speeds grow with the hull
    u, v = g.normal(size=shape) * 2.0 * scale, g.normal(size=shape) * scale
    r = g.normal(size=shape) * 0.5 / scale
    u_c, v_c = g.normal(size=shape) * 0.5, g.normal(size=shape) * 0.5
    tau = g.normal(size=(3, *shape)) * hull.mass * 0.5
    u[0] = v[0] = r[0] = u_c[0] = v_c[0] = tau[:, 0] = 0.0  # at rest
    u[1], r[1] = 0.0, 0.0  # pure sway: drift angle 90 deg
    u[2], v[2] = 0.1, 0.0  # turning on the spot
    u_c[3], v_c[3], r[3] = u[3], v[3], 0.0  # drifting with the current
    return u, v, r, u_c, v_c, tau


def assert_round_off(actual, expected, magnitude):
    """|actual - expected| <= RTOL * (|expected| + magnitude), magnitude the sum of |terms| of each result."""
    actual, expected = np.asarray(actual), np.asarray(expected)
    bound = RTOL * (np.abs(expected) + magnitude)
    excess = np.abs(actual - expected) - bound
    assert (excess <= 0).all(), f"worst excess {excess.max():.3g} at {np.unravel_index(excess.argmax(), excess.shape)}"


def strip_magnitudes(v_r, r, hull):
    """Sum over stations of |strip| and of |strip * x|: the scale of Y_h's and N_h's round-off."""
    v_local = v_r[..., None] + hull.stations * r[..., None]
    strip = np.abs(hull.strip_gain * v_local * v_local)
    return strip.sum(-1), (strip * np.abs(hull.stations)).sum(-1)


def force_magnitudes(u, v, r, u_c, v_c, tau, hull):
    """The sum of |terms| of each of u_dot, v_dot, r_dot in acceleration_components."""
    u_r, v_r = u - u_c, v - v_c
    m, mxg = hull.mass, np.abs(hull.mass * hull.x_g)
    y_mag, n_mag = strip_magnitudes(v_r, r, hull)
    c13 = np.abs(hull.y_vdot * v_r) + np.abs(hull.y_rdot * r)
    c23 = np.abs(hull.x_udot * u_r)
    a, ar, au, av = np.abs, np.abs(r), np.abs(u_r), np.abs(v_r)
    f_x = a(tau[0]) + m * ar * av + mxg * ar * ar + c13 * ar + a(hull.d_surge * u_r)
    f_y = a(tau[1]) + m * ar * au + c23 * ar + a(hull.d_sway * v_r) + y_mag
    f_n = (a(tau[2]) + mxg * ar * au + c13 * au + c23 * av + a(hull.d_yaw * r) + a(hull.d_yaw_quadratic) * ar * ar
           + n_mag)
    inv = np.abs(hull.mass_matrix_inv)
    return (inv[..., 0, 0] * f_x + ar * a(v_c), inv[..., 1, 1] * f_y + inv[..., 1, 2] * f_n + ar * a(u_c),
            inv[..., 2, 1] * f_y + inv[..., 2, 2] * f_n)


def test_crossflow_matches_reference():
    hull = mixed_hull()
    u, v, r, u_c, v_c, _ = random_state(hull)
    v_r = v - v_c
    y_mag, n_mag = strip_magnitudes(v_r, r, hull)
    actual, expected = hydrodynamics.crossflow_components(v_r, r, hull), ref.crossflow_components(v_r, r, hull)
    assert_round_off(actual[0], expected[0], y_mag)
    assert_round_off(actual[1], expected[1], n_mag)
    assert (actual[0][0] == 0.0).all() and (actual[1][0] == 0.0).all()  # at rest: no drag


def test_propulsion_matches_reference_bit_for_bit():
    hull = mixed_hull()
    shaft = np.random.default_rng(2).normal(size=(*hull.mass.shape, 2)) * 40.0  # forward and reverse
    shaft[0] = 0.0
    for actual, expected in zip(hydrodynamics.propulsion_components(shaft, hull),
                                ref.propulsion_components(shaft, hull)):
        np.testing.assert_array_equal(actual, expected)


def test_acceleration_matches_reference():
    hull = mixed_hull()
    u, v, r, u_c, v_c, tau = random_state(hull)
    actual = hydrodynamics.acceleration_components(u, v, r, u_c, v_c, *tau, hull)
    expected = ref.acceleration_components(u, v, r, u_c, v_c, *tau, hull)
    for a, e, magnitude in zip(actual, expected, force_magnitudes(u, v, r, u_c, v_c, tau, hull)):
        assert_round_off(a, e, magnitude)
    # Broadcasting, as the shield uses it: scalar forces and a single sim.
    one = HullArrays.from_params([get_vessel("ferry")], 1)
    args = (np.array([[3.0]]), np.array([[-1.0]]), np.array([[0.05]]), 0.2, -0.3, 1e5, 0.0, -2e4)
    for a, e in zip(hydrodynamics.acceleration_components(*args, one), ref.acceleration_components(*args, one)):
        np.testing.assert_allclose(a, e, rtol=RTOL, atol=1e-15)


def rich_field(num_sims=NUM_SIMS):
    config = CurrentConfig(speed=0.6, direction_deg=130.0, shear=0.003, speed_std=0.2, direction_std_deg=20.0,
                           eddies=((40.0, -25.0, 30.0, 0.5), (-60.0, 10.0, 80.0, -0.3)), time_constant=20.0)
    field = CurrentField(config, num_sims, seed=4)
    for _ in range(5):
        field.advance(1.0)
    return field


def old_current(field):
    """The attributes the reference reads, from a live CurrentField."""
    eddies = field._eddies
    return types.SimpleNamespace(speed=field.speed, direction=field.direction, config=field.config,
                                 _eddy_centre=eddies[:, :2], _eddy_radius=eddies[:, 2], _eddy_speed=eddies[:, 3])


def test_current_field_matches_reference():
    field = rich_field()
    g = np.random.default_rng(5)
    north, east = g.uniform(-150.0, 150.0, (2, NUM_SIMS, 7))
    north[:, 0], east[:, 0] = 40.0, -25.0  # an eddy's centre
    actual = field.velocity_components(north, east)
    expected = ref.current_velocity_components(old_current(field), north, east)
    for a, e in zip(actual, expected):
        np.testing.assert_allclose(a, e, rtol=RTOL, atol=1e-15)
    uniform = CurrentField(CurrentConfig(speed=0.4, direction_deg=200.0), 3)
    for a, e in zip(uniform.velocity_components(north[:3], east[:3]),
                    ref.current_velocity_components(old_current(uniform), north[:3], east[:3])):
        np.testing.assert_array_equal(a, e)


def test_wind_matches_reference_bit_for_bit():
    hull = mixed_hull()
    weather = Weather(WeatherConfig(sea_state=5, wind_from_deg=290.0), NUM_SIMS, seed=6)
    for _ in range(3):
        weather.advance(0.1)
    u, v, *_ = random_state(hull)
    psi = np.random.default_rng(7).uniform(-np.pi, np.pi, u.shape)
    c, s = np.cos(psi), np.sin(psi)
    for a, e in zip(weather.wind_components(u, v, c, s, hull), ref.wind_components(weather, u, v, c, s, hull)):
        np.testing.assert_array_equal(a, e)


def test_random_draws_are_bit_identical():
    key = rng.stream_key(3, "sensors")
    sims = np.array([0, 1, 97, 255, 10**9, 2**40])
    for counter in (0, 12, np.array([0, 1, 2, 3, 4, 2**33])):
        for shape in ((), (2,), (13, 6)):
            np.testing.assert_array_equal(rng.uniform(key, sims, counter, shape),
                                          ref.uniform(key, sims, counter, shape))
            np.testing.assert_array_equal(rng.normal(key, sims, counter, shape), ref.normal(key, sims, counter, shape))
    lanes = np.array([0, 5, 17, 77])
    part = np.empty((len(sims), len(lanes)))
    rng.normal_into(key, sims, 7, (13, 6), lanes, part)
    np.testing.assert_array_equal(part, ref.normal(key, sims, 7, (13, 6)).reshape(len(sims), -1)[:, lanes])


@pytest.mark.parametrize("windy", [False, True])
def test_generalized_acceleration_matches_reference(windy):
    """The fused kernel of the sub-step (kinematics, current, wind, propulsion, Fossen) against the old numpy."""
    config = WorldConfig(weather=WeatherConfig(sea_state=4 if windy else 0, wind_from_deg=60.0))
    vessels = [get_vessel(name) for name in VESSEL_NAMES]
    world = World(vessels, num_sims=NUM_SIMS, config=config, seed=8)
    world.current = rich_field()
    world.assign_vessels(np.arange(NUM_SIMS), mixed_hull_table())
    g = np.random.default_rng(9)
    shape = (NUM_SIMS, len(vessels))
    state = np.stack([g.uniform(-100, 100, shape), g.uniform(-100, 100, shape), g.uniform(-20, 20, shape),
                      g.normal(size=shape) * 3, g.normal(size=shape) * 3, g.normal(size=shape) * 0.3])
    state[3:, 0] = 0.0  # at rest
    shaft = np.ascontiguousarray(g.normal(size=(2, *shape)) * 30.0)
    trig = np.empty((2, *shape))
    world._generalized_acceleration(state, shaft, trig)
    old_world = types.SimpleNamespace(current=old_current(world.current), weather=world.weather, hull=world.hull,
                                      _drift=world._drift, _windy=world._windy)
    expected = ref.generalized_acceleration(old_world, *state, np.moveaxis(shaft, 0, -1))
    # The round-off scale: the magnitudes of nu_dot's terms (acceleration_components), rotated to the joints.
    hull, (c, s) = world.hull, (np.sin(state[2]), np.cos(state[2]))
    u, v, r = c * state[4] + s * state[3], -s * state[4] + c * state[3], -state[5]
    water = np.stack(ref.current_velocity_components(old_world.current, state[1], state[0]))
    water = water + world._drift[:, None, None]
    u_c, v_c = c * water[0] + s * water[1], -s * water[0] + c * water[1]
    tau_x, tau_n = ref.propulsion_components(np.moveaxis(shaft, 0, -1), hull)
    tau = np.stack([tau_x, np.zeros_like(tau_x), tau_n])
    if windy:
        tau = tau + np.abs(np.stack(ref.wind_components(world.weather, u, v, c, s, hull)))
    mag_u, mag_v, mag_r = force_magnitudes(u, v, r, u_c, v_c, tau, hull)
    turn = np.abs(r) * (np.abs(u) + np.abs(v))
    for actual, e, magnitude in zip(world._accel, expected, (mag_u + mag_v + turn, mag_u + mag_v + turn, mag_r)):
        assert_round_off(actual, e, magnitude)
    np.testing.assert_array_equal(trig, [np.sin(state[2]), np.cos(state[2])])


def mixed_hull_table(num_sims=NUM_SIMS):
    return [[get_vessel(VESSEL_NAMES[(b + j) % len(VESSEL_NAMES)]) for j in range(len(VESSEL_NAMES))]
            for b in range(num_sims)]


def test_sensor_reading_matches_reference():
    config = SensorConfig(sigma_velocity=0.05, sigma_yaw_rate_deg=0.0)
    sensors = Sensors(config, np.arange(NUM_SIMS) * 3, 4, 0.1, seed=10)
    g = np.random.default_rng(11)
    sensors.reset(np.arange(NUM_SIMS), g.normal(size=(NUM_SIMS, 4, 3)), g.normal(size=(NUM_SIMS, 4, 3)))
    for step in range(7):
        sensors.record(g.normal(size=(NUM_SIMS, 4, 3)) * 50, g.normal(size=(NUM_SIMS, 4, 3)))
        if step == 3:
            sensors.reset(np.arange(0, NUM_SIMS, 5), g.normal(size=(13, 4, 3)), g.normal(size=(13, 4, 3)))
    old = types.SimpleNamespace(**{k: getattr(sensors, k) for k in ("latency", "dt", "_step", "depth", "_rows",
                                                                    "config", "_key", "_sims", "noise_scale")})
    old._draws = sensors._draws.copy()
    history = sensors._history[(sensors._head - np.arange(sensors.depth)) % sensors.depth]  # newest first
    advance = np.arange(NUM_SIMS) % 3 != 0
    eta, nu = ref.sensor_read(old, history, advance)
    reading = sensors.read(advance)
    np.testing.assert_array_equal(reading.eta, eta)
    np.testing.assert_array_equal(reading.nu, nu)
    np.testing.assert_array_equal(sensors._draws, old._draws)


def test_wrap_in_the_sensor_kernel_is_geometry_wrap_pi():
    config = SensorConfig(sigma_position=0.0, sigma_heading_deg=0.0, latency=(0.0, 0.0))
    sensors = Sensors(config, 1, 1, 0.1)
    angles = np.concatenate([np.linspace(-40.0, 40.0, 2001), np.pi * np.arange(-9, 10), [np.nextafter(np.pi, 0)]])
    for angle in angles:
        sensors.record(np.array([[[0.0, 0.0, angle]]]), np.zeros((1, 1, 3)))
        assert sensors.read().eta[0, 0, 2] == wrap_pi(angle)
