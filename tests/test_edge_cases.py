"""The edge-case suite measures what its names say: the sudden swerve holds its course until its swerve time and then
a collision heading without re-aiming; the adversarial closes for a bounded time and resumes its route; the pursuer
keeps homing; the scenarios carry the vessels the suites promise.

The behaviour tests fly the commanded course and speed kinematically (a vessel is where its commands take it:
unit-free of any autopilot or hull), so what they check is the behaviour layer alone; the references are
independent: the route course and speed given to the vessel, the closest-approach geometry of two straight tracks
(computed here, not by the code under test), and elapsed time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from usv_mj.scenarios import generate
from usv_mj.traffic import Archetype, BehaviorConfig, TrafficBehavior
from usv_mj.traffic.hostile import ACTIVE, DONE

DT = 0.1


def fly(archetype, traffic_pose, traffic_speed, ego_speed, steps, config=None, swerve_step=None, ego_turn=None,
        max_speed=8.0):
    """One ego (slot 0, from the origin heading north) and one traffic vessel flown exactly on their commands.

    ``ego_turn = (step, course)``: the ego changes course at that step. Returns per step the traffic course and
    speed commands (steps,), positions (steps, 2, 2) before each command, and the behaviour.
    """
    north, east, heading = traffic_pose
    behavior = TrafficBehavior([0, int(archetype)], [0.0, 1.0], [0.0, heading], [ego_speed, traffic_speed],
                               np.array([[ego_speed + 1.0, max_speed]]), config=config, control_dt=DT)
    eta = np.array([[[0.0, 0.0, 0.0], [north, east, heading]]])
    speed = np.array([[ego_speed, traffic_speed]])
    courses, speeds, positions = [], [], []
    for k in range(steps):
        if swerve_step is not None and k == swerve_step:
            behavior.swerve(np.array([[False, True]]), np.array([[0.0, traffic_speed]]))
        if ego_turn is not None and k == ego_turn[0]:
            eta[0, 0, 2] = ego_turn[1]
        nu = np.zeros((1, 2, 3))
        nu[..., 0] = speed
        course, command = behavior.step(eta, nu)
        positions.append(eta[0, :, :2].copy())
        courses.append(course[0, 1])
        speeds.append(command[0, 1])
        eta[0, 1, 2] = course[0, 1]
        speed[0, 1] = command[0, 1]
        for j in (0, 1):
            eta[0, j, :2] += DT * speed[0, j] * np.array([math.cos(eta[0, j, 2]), math.sin(eta[0, j, 2])])
    return np.array(courses), np.array(speeds), np.array(positions), behavior


def straight_dcpa(p_own, course, speed, p_ego, v_ego):
    """Closest approach (m) of two straight constant-speed tracks (the textbook CPA, written out here)."""
    r = np.asarray(p_ego) - np.asarray(p_own)
    w = np.asarray(v_ego) - speed * np.array([math.cos(course), math.sin(course)])
    t = max(0.0, -float(r @ w) / float(w @ w))
    return float(np.linalg.norm(r + w * t))


# A fast vessel on a near miss: head-on, 100 m to the ego's starboard side, closing at 3 + 8 = 11 m/s.
NEAR_MISS = (700.0, 100.0, math.pi)


def test_swerve_vessel_holds_its_course_before_the_swerve_and_a_collision_heading_after():
    swerve = 400  # t = 40 s: 700 - 11 * 40 = 260 m of closing left, 24 s before the CPA
    courses, speeds, positions, behavior = fly(Archetype.AGGRESSIVE, NEAR_MISS, 8.0, 3.0, 800, swerve_step=swerve)
    # Before the swerve: exactly its scenario track, course and speed (aggressiveness 1: it gives way to nothing).
    np.testing.assert_allclose(np.abs(courses[:swerve]), math.pi, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(speeds[:swerve], 8.0)
    assert straight_dcpa(positions[0, 1], math.pi, 8.0, positions[0, 0], [3.0, 0.0]) == pytest.approx(100.0)
    # At the swerve: a heading whose straight track meets the ego's straight track (a collision course).
    latched = courses[swerve]
    assert abs(abs(latched) - math.pi) > np.deg2rad(5.0)
    assert straight_dcpa(positions[swerve, 1], latched, 8.0, positions[swerve, 0], [3.0, 0.0]) < 1e-6
    # Held at its route speed until the closest approach has passed (the range opens), then the route again.
    release = swerve + int(np.argmax(np.abs(np.abs(courses[swerve:]) - math.pi) < 1e-12))
    np.testing.assert_array_equal(courses[swerve:release], latched)
    np.testing.assert_array_equal(speeds[swerve:release], 8.0)
    gap = np.linalg.norm(positions[:, 0] - positions[:, 1], axis=-1)
    assert np.all(np.diff(gap[swerve:release]) < 0.0) and gap[release] > gap[release - 1]
    assert release < swerve + 300  # before the 30 s hold bound
    assert gap.min() < 10.0  # the swerve is a real threat: held, it comes within a hull length
    np.testing.assert_allclose(np.abs(courses[release:]), math.pi, rtol=0, atol=1e-12)
    assert behavior.hostile.phase[0, 1] == DONE


def test_swerve_holds_its_heading_when_the_ego_turns_away():
    courses, _, _, _ = fly(Archetype.AGGRESSIVE, NEAR_MISS, 8.0, 3.0, 500, swerve_step=300,
                           ego_turn=(320, -0.5 * math.pi))
    np.testing.assert_array_equal(courses[300:500], courses[300])  # no re-aiming


def test_swerve_is_released_after_its_hold_time_at_the_latest():
    config = BehaviorConfig(swerve_hold_s=5.0)
    courses, _, _, _ = fly(Archetype.AGGRESSIVE, NEAR_MISS, 8.0, 3.0, 400, config=config, swerve_step=300)
    assert np.all(courses[300:350] == courses[300])  # 5 s = 50 steps
    assert np.allclose(np.abs(courses[350:]), math.pi)


# An adversarial vessel crossing from the ego's port side on a collision course: both reach (400, 0) at 80 s.
CROSSING = (400.0, -480.0, 0.5 * math.pi)


def test_adversarial_closes_for_a_bounded_time_then_resumes_its_route():
    config = BehaviorConfig(adversarial_close_s=30.0, adversarial_speed_factor=1.25)  # commits 20 s out
    courses, speeds, positions, behavior = fly(Archetype.ADVERSARIAL, CROSSING, 6.0, 5.0, 900, config=config,
                                               ego_turn=(100, -0.5 * math.pi))
    # Risk of collision from the start (DCPA 0 < 100 m, TCPA 80 s < 120 s): it closes on an intercept course,
    # speeding up to 7.5 m/s instead of giving way, and re-aims when the ego turns to port, towards its side.
    release = 1 + int(np.argmax(speeds[1:] == 6.0))
    np.testing.assert_array_equal(speeds[:release], 7.5)
    for k in (0, 50, 99):
        assert straight_dcpa(positions[k, 1], courses[k], 7.5, positions[k, 0], [5.0, 0.0]) < 1e-6
    assert abs(courses[101] - courses[99]) > np.deg2rad(10.0)
    # Within 20 s of the intercept it commits (the final approach is one straight heading), and it lets go once the
    # closest approach has passed or after 30 s (300 steps) at the latest: then its route course and speed for the
    # rest of the episode, never engaging again although the ego is still close.
    committed = 101 + int(np.argmax(np.abs(np.diff(courses[101:release])) < 1e-12))
    assert 101 <= committed < release <= 300
    np.testing.assert_allclose(courses[committed:release], courses[committed], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(courses[release:], 0.5 * math.pi)
    np.testing.assert_array_equal(speeds[release:], 6.0)
    assert behavior.hostile.phase[0, 1] == DONE


def test_adversarial_without_a_risk_of_collision_keeps_its_route():
    courses, _, _, behavior = fly(Archetype.ADVERSARIAL, (0.0, 400.0, 0.0), 6.0, 5.0, 300)
    np.testing.assert_array_equal(courses, 0.0)
    assert behavior.hostile.phase[0, 1] == 0


def test_pursuer_keeps_homing_until_it_catches_a_slower_ego():
    courses, speeds, positions, behavior = fly(Archetype.PURSUER, (0.0, 400.0, 0.0), 4.0, 5.0, 3000, max_speed=8.0,
                                               ego_turn=(1, -0.5 * math.pi))  # the ego runs west, away from it
    gap = np.linalg.norm(positions[:, 0] - positions[:, 1], axis=-1)
    np.testing.assert_array_equal(speeds, 8.0)  # its top speed, not its 4 m/s route
    caught = int(np.argmax(gap < 5.0))
    assert caught > 0 and np.all(np.diff(gap[:caught]) < 0.0)  # closing at every step until it is on the ego
    # Each command is a collision course against the ego's straight track (re-aimed every step).
    for k in (10, caught // 2, caught - 10):
        assert straight_dcpa(positions[k, 1], courses[k], 8.0, positions[k, 0], [0.0, -5.0]) < 1e-6
    assert behavior.hostile.phase[0, 1] not in (ACTIVE, DONE)  # no bounded manoeuvre: it never lets go


def test_pursuer_ignores_a_swerve_event():
    a, _, _, _ = fly(Archetype.PURSUER, NEAR_MISS, 8.0, 3.0, 400)
    b, _, _, _ = fly(Archetype.PURSUER, NEAR_MISS, 8.0, 3.0, 400, swerve_step=200)
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(adversarial_close_s=0.0), r"BehaviorConfig\.adversarial_close_s"),
    (dict(swerve_hold_s=-1.0), r"BehaviorConfig\.swerve_hold_s"),
    (dict(adversarial_speed_factor=5.0), r"BehaviorConfig\.adversarial_speed_factor"),
])
def test_hostile_config_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        BehaviorConfig(**kwargs)


def test_suites_carry_the_vessels_they_promise():
    swerve = generate("edge_cases", 0, 0)  # index % 4 == 0: the sudden swerve
    event = swerve.events[0]
    vessel = swerve.traffic[event.vessel]
    assert event.kind == "sudden_swerve" and vessel.behaviour == "aggressive" and vessel.aggressiveness == 1.0
    assert 80.0 <= vessel.miss_distance <= 150.0 and event.speed == pytest.approx(1.25 * vessel.speed)
    pursuit = generate("edge_cases_pursuit", 0, 0)
    assert pursuit.traffic[0].behaviour == "pursuer" and not pursuit.events
    assert 80.0 <= pursuit.traffic[0].miss_distance <= 150.0
    hostile = {t.behaviour for i in range(40) for t in generate("edge_cases_pursuit", i, 0).traffic}
    assert "pursuer" in hostile and "adversarial" not in hostile
    assert "pursuer" not in {t.behaviour for i in range(40) for t in generate("edge_cases", i, 0).traffic}
