"""The manoeuvring trials and the ``usv-mj maneuver`` command, end to end."""

import csv
import json

import numpy as np
import pytest

from usv_mj.cli import main
from usv_mj.sim.maneuvers import TrialSpec, run_trial
from usv_mj.sim.model import PhysicsConfig
from usv_mj.vessels import get_vessel

KEYS = {
    "speed": {"u", "t63", "t90"},
    "turning": {"u", "v", "r_deg_s", "radius", "advance", "tactical_diameter"},
    "zigzag": {"first_overshoot_deg", "second_overshoot_deg", "t_first_execute", "t_second_execute"},
    "drift": {"ground_speed", "course_deg"},
}


@pytest.mark.parametrize("trial", list(KEYS))
def test_cli_trial_json_keys(trial, capsys):
    assert main(["maneuver", trial, "--vessel", "otter", "--json", "--duration", "40"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert KEYS[trial] <= set(report)


def test_speed_trial_against_closed_form_and_first_order_rise(capsys):
    # Equal shafts at 90 rad/s: u_ss = 2 k n^2 / X_u = 2 * 0.01108 * 8100 / 77.554 = 2.3144 m/s.
    main(["maneuver", "speed", "--vessel", "otter", "--shaft-speeds", "90", "90", "--json"])
    report = json.loads(capsys.readouterr().out)
    assert report["u"] == pytest.approx(2 * 0.01108 * 90**2 / 77.554, rel=1e-4)
    # Surge time constant M11 / X_u = 60.5 / 77.554 = 0.78 s plus the 0.1 s shaft lag: t63 near 0.9 s.
    assert 0.78 < report["t63"] < 1.1 and report["t90"] > report["t63"]


def test_turning_circle_geometry_is_consistent():
    (result,) = run_trial(TrialSpec("turning", shaft_speeds=(100.0, 40.0)), [get_vessel("otter")])
    m = result.metrics
    assert m["r_deg_s"] > 0 and m["v"] < 0  # port shaft faster: turn to starboard, drift outward (port)
    # Steady-state circle: the track's east extent equals the tactical diameter, about 2 x radius.
    tr = result.trajectory
    tail = slice(len(tr["t"]) // 2, None)
    diameter = np.ptp(tr["east"][tail])
    assert diameter == pytest.approx(2 * m["radius"], rel=0.02)
    assert m["tactical_diameter"] == pytest.approx(diameter, rel=0.1)


def test_heavy_overshoots_more_than_otter():
    results = run_trial(TrialSpec("zigzag", angle_deg=10.0), [get_vessel("otter"), get_vessel("heavy")])
    otter, heavy = (r.metrics for r in results)
    assert heavy["first_overshoot_deg"] > 2 * otter["first_overshoot_deg"] > 0
    assert heavy["t_first_execute"] > otter["t_first_execute"]


def test_zigzag_overshoot_does_not_depend_on_the_decision_rate():
    # The switch happens where the heading crosses +-A (ITTC 7.5-04-02-01 §2.2.2), not at a decision step:
    # the tasks' 10 Hz (0.02 s sub-steps) and a 100 Hz decision rate (0.01 s sub-steps) give the same
    # overshoots. Deciding at the 10 Hz step instead made the Otter's first overshoot 5.0 deg against 3.7 deg.
    vessels = [get_vessel("otter"), get_vessel("heavy")]
    rates = [PhysicsConfig(timestep=0.02, control_timestep=0.1), PhysicsConfig(timestep=0.01, control_timestep=0.01)]
    ten_hz, hundred_hz = (run_trial(TrialSpec("zigzag", physics=physics), vessels) for physics in rates)
    for slow, fast in zip(ten_hz, hundred_hz):
        for key in ("first_overshoot_deg", "second_overshoot_deg"):
            assert slow.metrics[key] == pytest.approx(fast.metrics[key], abs=0.05), (slow.vessel, key)
        assert slow.metrics["t_first_execute"] == pytest.approx(fast.metrics["t_first_execute"], abs=0.005)
    # The trajectory is sampled at the decision period; the heading change there reaches +A at the execute.
    assert np.diff(ten_hz[0].trajectory["t"][:3]) == pytest.approx([0.1, 0.1])
    assert np.diff(hundred_hz[0].trajectory["t"][:3]) == pytest.approx([0.01, 0.01])


def test_zigzag_overshoot_is_froude_invariant():
    # Independent reference: the usv16 is the Otter Froude-scaled by 8, so its zig-zag is the Otter's in time
    # scaled by sqrt(8) and its overshoot angles are the Otter's (the sub-step, 0.02 s for both, is not scaled).
    otter, usv16 = run_trial(TrialSpec("zigzag"), [get_vessel("otter"), get_vessel("usv16")])
    for key in ("first_overshoot_deg", "second_overshoot_deg"):
        assert usv16.metrics[key] == pytest.approx(otter.metrics[key], abs=0.05), key
    assert usv16.metrics["t_first_execute"] == pytest.approx(np.sqrt(8) * otter.metrics["t_first_execute"], rel=0.01)


def test_drift_follows_the_current(capsys):
    main(["maneuver", "drift", "--vessel", "workboat", "--current-speed", "1.2", "--current-direction", "135",
          "--json"])
    report = json.loads(capsys.readouterr().out)
    assert report["ground_speed"] == pytest.approx(1.2, abs=1e-3)
    assert report["course_deg"] == pytest.approx(135.0, abs=0.1)


def test_trajectory_csv_and_plot(tmp_path, capsys):
    path = tmp_path / "turn.csv"
    assert main(["maneuver", "turning", "--vessel", "otter", "--action", "0.3", "0.7", "--trajectory", str(path),
                 "--duration", "20"]) == 0
    with path.open() as handle:
        rows = list(csv.DictReader(handle))
    assert list(rows[0]) == ["t", "north", "east", "heading_deg", "u", "v", "r_deg_s", "n1", "n2"]
    assert float(rows[-1]["t"]) == pytest.approx(20.0)
    assert float(rows[-1]["heading_deg"]) > 90  # clockwise from north: a starboard turn increases it
    assert path.with_suffix(".png").stat().st_size > 10_000


def test_all_writes_a_run_folder(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["maneuver", "all", "--vessel", "otter", "--vessel", "heavy", "--duration", "30", "--out",
                 str(out)]) == 0
    report = json.loads((out / "report.json").read_text())
    assert set(report) == {"otter", "heavy"} and set(report["otter"]) == set(KEYS)
    config = json.loads((out / "config.json").read_text())
    assert config["versions"]["mujoco"] == "4.0.1" and config["seed"] == 0
    assert {p.name for p in out.glob("*.png")} == {"speed.png", "turning.png", "zigzag.png", "drift.png"}
    assert "| otter |" in (out / "summary.md").read_text()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["maneuver", "speed", "--action", "2", "0"], "action"),
        (["maneuver", "zigzag", "--angle", "120"], "angle_deg = 120.0 must be in"),
        (["maneuver", "drift", "--current-speed", "-1"], "--current-speed: must be a finite number in [0, 5] m/s"),
        (["maneuver", "speed", "--duration", "nan"], "duration"),
    ],
)
def test_bad_options_give_one_clear_error(argv, message, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err
