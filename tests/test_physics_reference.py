"""The MuJoCo core against an independent integration of the same Fossen equations (scipy DOP853).

Reference: tests/reference_fossen.py, written separately with full matrices as in Fossen (2021).
Criterion: position error <= 0.1 m after 120 s at the default 0.01 s sub-step.
"""

import numpy as np
import pytest

from reference_fossen import integrate
from usv_mj.sim.currents import CurrentConfig
from usv_mj.vessels import get_vessel
from usv_mj.sim.world import World, WorldConfig

# Open-loop schedule: (start time s, port shaft rad/s, starboard shaft rad/s); reverse thrust included.
SCHEDULE = [(0.0, 80.0, 80.0), (30.0, 100.0, 40.0), (60.0, 30.0, 100.0), (90.0, -60.0, 95.0)]


def command(t):
    for start, n1, n2 in reversed(SCHEDULE):
        if t >= start - 1e-9:
            return n1, n2
    raise AssertionError


def simulate_mujoco(vessel, current=None, duration=120.0):
    config = WorldConfig(current=current or CurrentConfig())
    world = World([vessel], num_sims=1, config=config)
    steps = int(round(duration / world.control_dt))
    for k in range(steps):
        world.step(shaft_speed=np.array([[command(k * world.control_dt)]]))
    return world.eta()[0, 0], world.nu()[0, 0]


@pytest.mark.parametrize("vessel_name", ["otter", "heavy"])
@pytest.mark.parametrize("current", [None, CurrentConfig(speed=0.6, direction_deg=120.0)],
                         ids=["still", "current"])
def test_matches_independent_fossen_integration(vessel_name, current):
    vessel = get_vessel(vessel_name)
    ned = (0.0, 0.0) if current is None else (0.6 * np.cos(np.deg2rad(120)), 0.6 * np.sin(np.deg2rad(120)))
    _, states = integrate(vessel, command, 120.0, current_ned=ned, times=np.array([120.0]),
                          breakpoints=[s[0] for s in SCHEDULE])
    reference = states[-1]
    eta, nu = simulate_mujoco(vessel, current)
    # The manoeuvre is not trivial: the vessel has travelled far and turned.
    assert np.hypot(reference[0], reference[1]) > 50.0
    position_error = np.hypot(eta[0] - reference[0], eta[1] - reference[1])
    assert position_error <= 0.1, f"position error {position_error:.4f} m after 120 s"
    heading_error = np.angle(np.exp(1j * (eta[2] - reference[2])))
    assert abs(heading_error) < np.deg2rad(0.2)
    np.testing.assert_allclose(nu, reference[3:6], atol=5e-3)


def test_substep_is_second_order():
    # Halving the sub-step divides the error by ~4 (second order); a first-order Euler step would give ~2.
    from usv_mj.sim.model import PhysicsConfig

    vessel = get_vessel("otter")
    _, states = integrate(vessel, command, 60.0, times=np.array([60.0]), breakpoints=[s[0] for s in SCHEDULE])
    errors = []
    for dt in (0.05, 0.025):
        world = World([vessel], config=WorldConfig(physics=PhysicsConfig(timestep=dt)))
        for k in range(600):
            world.step(shaft_speed=np.array([[command(k * 0.1)]]))
        eta = world.eta()[0, 0]
        errors.append(np.hypot(eta[0] - states[-1][0], eta[1] - states[-1][1]))
    assert errors[0] / errors[1] > 3.2, errors
