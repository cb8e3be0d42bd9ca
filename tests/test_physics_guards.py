"""Nothing in the physics API is silently wrong: blown-up states raise, out-of-range inputs are refused.

References: the catalogue's own shaft ranges and Fossen's steady surge speed u_max = 2 k_forward n_max^2 / X_u
(written out here, not taken from the code under test); MuJoCo's warning text; a vessel at rest in still water,
which must stay where it is.
"""

from __future__ import annotations

import json
import logging

import numpy as np
import pytest

from usv_mj.cli import main
from usv_mj.sim.maneuvers import TrialSpec, run_trial
from usv_mj.sim.model import PhysicsConfig
from usv_mj.sim.world import PhysicsError, World
from usv_mj.vessels import get_vessel

OTTER = get_vessel("otter")
TOP_SPEED = 2.0 * OTTER.k_forward * OTTER.n_max**2 / OTTER.d_surge  # Fossen's steady surge balance, m/s


def two_vessel_world(num_sims=3):
    world = World([OTTER, OTTER], num_sims=num_sims)
    eta = np.zeros((num_sims, 2, 3))
    eta[:, 1, 1] = 50.0  # 50 m apart: no contact
    world.reset(eta=eta)
    return world, eta


@pytest.mark.parametrize(("field", "value", "message"), [
    ("nu", [1e6, 0.0, 0.0], rf"nu u of sim 1, vessel 1 is 1e\+06; it must be within \[-{10 * TOP_SPEED:.6g}, "
                            rf"{10 * TOP_SPEED:.6g}\] m/s"),
    ("nu", [0.0, 0.0, np.inf], r"nu r of sim 1, vessel 1 is inf"),
    ("eta", [1e300, 0.0, 0.0], r"eta north of sim 1, vessel 1 is 1e\+300; it must be within \[-1e\+06, 1e\+06\] m"),
    ("eta", [0.0, 0.0, 1e9], r"eta psi of sim 1, vessel 1 is 1e\+09; it must be within \[-10000, 10000\] rad"),
    ("shaft_speed", [1e9, 0.0], rf"shaft_speed port of sim 1, vessel 1 is 1e\+09; it must be within "
                                rf"\[{OTTER.n_min:g}, {OTTER.n_max:g}\] rad/s"),
])
def test_reset_refuses_states_outside_physical_ranges(field, value, message):
    world, eta = two_vessel_world()
    state = {"eta": eta.copy(), "nu": np.zeros((3, 2, 3)), "shaft_speed": np.zeros((3, 2, 2))}
    state[field][1, 1] = value
    before = world.eta().copy()
    with pytest.raises(ValueError, match="World.reset: " + message):
        world.reset(**state)
    np.testing.assert_array_equal(world.eta(), before)  # refused before anything was written


def test_reset_limits_are_configurable_and_validated():
    with pytest.raises(ValueError, match=r"PhysicsConfig\.position_limit"):
        PhysicsConfig(position_limit=0.0)
    with pytest.raises(ValueError, match=r"PhysicsConfig\.speed_limit_factor"):
        PhysicsConfig(speed_limit_factor=0.5)


def test_a_state_that_blows_up_raises_instead_of_teleporting(tmp_path, monkeypatch, caplog):
    """A thrust gain of 1e30 in sim 1's vessel 1 sends MuJoCo's qacc past 1e10: MuJoCo warns and resets that sim to
    the origin. The step must raise, name the sim and vessel, and leave no MUJOCO_LOG.TXT in the working folder."""
    monkeypatch.chdir(tmp_path)
    world, eta = two_vessel_world()
    world.step(action=np.zeros((3, 2, 2)))
    world.hull.k_forward[1, 1] = 1e30
    with caplog.at_level(logging.WARNING, logger="usv_mj.sim"), pytest.raises(
            PhysicsError, match=r"sim 1, vessel 1: MuJoCo warned 'Nan, Inf or huge value in QACC at DOF 3"):
        world.step(action=np.tile([0.0, 1.0], (3, 2, 1)))
    assert "MuJoCo: Nan, Inf or huge value in QACC" in caplog.text
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    # The warning counters are the sim's until its reset: stepping on raises again, a reset clears them.
    with pytest.raises(PhysicsError, match="sim 1, vessel 1"):
        world.step(action=np.zeros((3, 2, 2)))
    world.hull.k_forward[1, 1] = OTTER.k_forward
    world.reset(eta=eta)
    world.step(action=np.zeros((3, 2, 2)))
    np.testing.assert_allclose(world.eta()[:, 1, 1], 50.0)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"action": np.zeros(2)}, r"action must have shape \(B, V, 2\) = \(3, 2, 2\), got \(2,\)"),
    ({"action": np.zeros((3, 1, 2))}, r"action must have shape \(B, V, 2\) = \(3, 2, 2\), got \(3, 1, 2\)"),
    ({"shaft_speed": np.zeros((3, 2))}, r"shaft_speed must have shape \(B, V, 2\) = \(3, 2, 2\), got \(3, 2\)"),
    ({"action": np.full((3, 2, 2), 1.5)}, r"action\[0, 0, 0\] = 1.5 is outside \[-1, 1\]"),
    ({"action": np.full((3, 2, 2), np.nan)}, r"action\[0, 0, 0\] = nan is outside \[-1, 1\]"),
    ({"shaft_speed": np.full((3, 2, 2), 1e9)},
     rf"shaft_speed\[0, 0, 0\] = 1e\+09 rad/s is outside the class's range \[{OTTER.n_min:g}, {OTTER.n_max:g}\]"),
])
def test_step_refuses_wrong_shapes_and_out_of_range_commands(kwargs, message):
    world, _ = two_vessel_world()
    with pytest.raises(ValueError, match="World.step: " + message):
        world.step(**kwargs)
    assert (world.time == 0).all() and (world.shaft_command() == 0).all()  # nothing was applied


def test_step_accepts_the_range_limits_exactly():
    world, _ = two_vessel_world(1)
    world.step(shaft_speed=np.array([[[OTTER.n_max, OTTER.n_min], [OTTER.n_min, OTTER.n_max]]]))
    np.testing.assert_array_equal(world.shaft_command()[0, 0], [OTTER.n_max, OTTER.n_min])
    world.step(action=np.array([[[1.0, -1.0], [-1.0, 1.0]]]))


def test_maneuver_refuses_shaft_speeds_outside_the_range():
    with pytest.raises(ValueError, match=rf"shaft_speeds = \(1e\+09, 0\) rad/s must lie within otter's shaft range "
                                         rf"\[{OTTER.n_min:g}, {OTTER.n_max:g}\] rad/s"):
        run_trial(TrialSpec("speed", shaft_speeds=(1e9, 0.0), duration=2.0), [OTTER])


def test_maneuver_cli_refuses_shaft_speeds_outside_the_range(capsys):
    assert main(["maneuver", "speed", "--shaft-speeds", "1e9", "0", "--duration", "2"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "must lie within otter's shaft range" in err


def test_an_explicit_zero_current_is_respected_by_the_drift_trial(capsys):
    assert main(["maneuver", "drift", "--current-speed", "0", "--duration", "5", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["current_speed"] == 0.0
    assert report["ground_speed"] == pytest.approx(0.0, abs=1e-12)  # at rest in still water it stays at rest
    default = run_trial(TrialSpec("drift", duration=5.0), [OTTER])[0].report()
    assert default["current_speed"] == 0.5 and default["ground_speed"] > 0.1
