"""Vessel parameter sets: the Otter's published numbers, Froude scaling and validation errors."""

import math

import numpy as np
import pytest

from usv_mj.vessels import VESSEL_NAMES, action_to_shaft_speeds, froude_scaled, get_vessel, propeller_thrust


def test_otter_matches_fossen_model():
    # Fossen's otter.py (Python Vehicle Simulator, hull only): M and D as published.
    otter = get_vessel("otter")
    np.testing.assert_allclose(otter.mass_matrix, [[60.5, 0, 0], [0, 137.5, 11.0], [0, 11.0, 45.265]], atol=1e-9)
    np.testing.assert_allclose(otter.damping_matrix.diagonal(), [77.554, 137.5, 45.265], atol=1e-3)
    assert otter.d_yaw_quadratic == pytest.approx(10 * 45.265)
    # Draft from displacement: 55 / (2 * 1025 * 0.4 * 2.0 * 0.25) = 0.13415 m.
    assert otter.draft == pytest.approx(55 / 410, rel=1e-12)
    # 6 knots top speed by construction of X_u: 2 k n_max^2 / X_u = 2*0.01108*103.93^2/77.554 = 3.0864 m/s.
    assert otter.max_speed == pytest.approx(6 * 0.5144, rel=1e-3)


@pytest.mark.parametrize("name", ["usv16", "workboat", "ferry"])
def test_froude_scaled_classes_keep_the_froude_number(name):
    vessel, otter = get_vessel(name), get_vessel("otter")
    lam = vessel.length / otter.length
    # Equal Froude number U / sqrt(g L): top speed scales with sqrt(lambda).
    assert vessel.max_speed == pytest.approx(otter.max_speed * math.sqrt(lam), rel=1e-9)
    assert vessel.draft == pytest.approx(otter.draft * lam, rel=1e-9)
    assert vessel.shaft_time_constant == pytest.approx(0.1 * math.sqrt(lam))


def test_traffic_classes_span_table4_speeds():
    knots = {name: get_vessel(name).max_speed / 0.5144 for name in VESSEL_NAMES}
    assert max(knots.values()) >= 20.0  # Table 4: traffic at 5-20 kn must be physical
    assert 14.0 < knots["workboat"] < 16.0 and 16.0 < knots["usv16"] < 18.0


def test_heavy_is_sluggish_otter():
    heavy, otter = get_vessel("heavy"), get_vessel("otter")
    np.testing.assert_allclose(heavy.mass_matrix, 3 * otter.mass_matrix)
    assert heavy.shaft_time_constant == 0.5 and heavy.d_surge == otter.d_surge


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"mass": 0.0}, r"VesselParams\.mass must be a finite number in \(0, inf\), got 0\.0"),
        ({"mass": -1.0}, r"VesselParams\.mass .*got -1\.0"),
        ({"d_sway": -5.0}, r"VesselParams\.d_sway must be a finite number in \[0, inf\), got -5\.0"),
        ({"shaft_time_constant": -0.1}, r"VesselParams\.shaft_time_constant .*\(0, inf\)"),
        ({"x_udot": float("nan")}, r"VesselParams\.x_udot must be a finite number .*got nan"),
        ({"x_udot": 3.0}, r"VesselParams\.x_udot must be a finite number in \(-inf, 0\], got 3\.0"),
        ({"y_rdot": 200.0}, r"mass_matrix of 'otter' is not symmetric positive definite"),
        ({"x_g": 5.0}, r"VesselParams\.x_g must be a finite number in \(-\d+(\.\d+)?, \d+(\.\d+)?\) m, got 5\.0"),
        ({"n_min": 10.0}, r"VesselParams\.n_min .*\(-inf, 0\), got 10\.0"),
        ({"hulls": 3}, r"VesselParams\.hulls must be one of \(1, 2\), got 3"),
        ({"block_coefficient": 1.2}, r"VesselParams\.block_coefficient .*\(0, 1\], got 1\.2"),
    ],
)
def test_invalid_parameters_name_the_field(change, message):
    with pytest.raises(ValueError, match=message):
        get_vessel("otter").replace(**change)


def test_unknown_vessel_lists_available():
    with pytest.raises(ValueError, match="unknown vessel 'titanic'; available vessels: otter, heavy"):
        get_vessel("titanic")


def test_froude_scale_rejects_nonpositive():
    with pytest.raises(ValueError, match="scale"):
        froude_scaled(get_vessel("otter"), 0.0, "x", "y")


def test_action_allocation():
    otter = get_vessel("otter")
    args = (otter.k_forward, otter.k_reverse, otter.n_min, otter.n_max)
    # Full ahead: both shafts at n_max; full astern: both at n_min.
    np.testing.assert_allclose(action_to_shaft_speeds([0.0, 1.0], *args), [otter.n_max, otter.n_max])
    np.testing.assert_allclose(action_to_shaft_speeds([0.0, -1.0], *args), [otter.n_min, otter.n_min])
    # Thrust is linear in tau: tau = 0.25 gives a quarter of the maximum thrust on each propeller.
    n = action_to_shaft_speeds([0.0, 0.25], *args)
    np.testing.assert_allclose(propeller_thrust(n, otter.k_forward, otter.k_reverse), 0.25 * otter.thrust_max)
    # delta > 0: port shaft faster (turn to starboard); symmetric in sign.
    n_sb, n_port = action_to_shaft_speeds([[0.4, 0.5], [-0.4, 0.5]], *args)
    assert n_sb[0] > n_sb[1]
    np.testing.assert_allclose(n_sb, n_port[::-1])
    with pytest.raises(ValueError, match="NaN"):
        action_to_shaft_speeds([np.nan, 0.0], *args)
