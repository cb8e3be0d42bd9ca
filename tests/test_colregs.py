"""Tests of usv_mj.colregs: CPA, bearings, encounter classification, persistence, compliance, CCR, CLI."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math

import numpy as np
import pytest

from usv_mj.colregs import (
    ColregsConfig,
    ComplianceRecorder,
    Encounter,
    EncounterTracker,
    Verdict,
    check_compliance,
    classify_encounter,
    colregs_compliance_rate,
    cpa,
    encounter_geometry,
    encounter_name,
    evaluate_compliance,
    is_closing,
    relative_bearing,
    target_range,
)
from usv_mj.frames import ned_velocity_from_speed_course

DT = 0.5  # s, sample interval of the scripted tracks


def track(p0, heading_deg, speed, duration=120.0):
    """Scripted constant-time-step track: heading_deg(t) (deg) and speed(t) (m/s), Euler-integrated positions."""
    t = np.arange(0.0, duration + DT / 2, DT)
    psi = np.deg2rad([heading_deg(x) for x in t])
    v = ned_velocity_from_speed_course(np.array([speed(x) for x in t]), psi)
    p = np.asarray(p0, float) + np.concatenate([np.zeros((1, 2)), np.cumsum(v[:-1] * DT, axis=0)])
    return t, p, psi, v


def ramp(t, t0, t1, a0, a1):
    """a0 before t0, a1 after t1, linear in between."""
    return a0 + (a1 - a0) * float(np.clip((t - t0) / (t1 - t0), 0.0, 1.0))


def judge(encounter, own, target):
    t, p, psi, v = own
    _, p_t, psi_t, _ = target
    return check_compliance(encounter, t, p, psi, v, p_t, psi_t)


# --------------------------------------------------------------------------------------------- geometry


class TestCpa:
    def test_crossing_hand_computed(self):
        # r = (300, 400) m, v_rel = (0, -5) - (4, 0) = (-4, -5) m/s
        # r.v = -1200 - 2000 = -3200, |v|^2 = 16 + 25 = 41  ->  tcpa = 3200 / 41 = 78.0488 s
        # dcpa = |r x v| / |v| = |300 * -5 - 400 * -4| / sqrt(41) = 100 / 6.40312 = 15.6174 m
        tcpa, dcpa = cpa([0.0, 0.0], [4.0, 0.0], [300.0, 400.0], [0.0, -5.0])
        assert tcpa == pytest.approx(3200.0 / 41.0)
        assert dcpa == pytest.approx(100.0 / math.sqrt(41.0))
        assert is_closing(tcpa)

    def test_zero_relative_speed_gives_inf_tcpa_and_current_range(self):
        # same velocity: no relative motion; range = |(300, 400)| = 500 m
        tcpa, dcpa = cpa([0.0, 0.0], [3.0, 1.0], [300.0, 400.0], [3.0, 1.0])
        assert np.isposinf(tcpa)
        assert dcpa == pytest.approx(500.0)
        assert not is_closing(tcpa)

    def test_opening_target_has_negative_tcpa_and_past_dcpa(self):
        # r = (-100, 30), v_rel = (-5, 0) - (5, 0) = (-10, 0): r.v = 1000, |v|^2 = 100 -> tcpa = -10 s
        # past CPA: r + v tcpa = (-100 + 100, 30) -> dcpa = 30 m (< current range 104.4 m)
        tcpa, dcpa = cpa([0.0, 0.0], [5.0, 0.0], [-100.0, 30.0], [-5.0, 0.0])
        assert tcpa == pytest.approx(-10.0)
        assert dcpa == pytest.approx(30.0)
        assert not is_closing(tcpa)

    def test_batched_equals_scalar_loop(self):
        rng = np.random.default_rng(0)
        b, n = 4, 5
        p_own, v_own = rng.uniform(-500, 500, (b, 1, 2)), rng.uniform(-8, 8, (b, 1, 2))
        p_tgt, v_tgt = rng.uniform(-500, 500, (b, n, 2)), rng.uniform(-8, 8, (b, n, 2))
        v_tgt[0, 0] = v_own[0, 0]  # one pair without relative motion
        tcpa, dcpa = cpa(p_own, v_own, p_tgt, v_tgt)
        assert tcpa.shape == dcpa.shape == (b, n)
        for i in range(b):
            for j in range(n):
                rn, re = p_tgt[i, j] - p_own[i, 0]
                vn, ve = v_tgt[i, j] - v_own[i, 0]
                vv = vn * vn + ve * ve
                if vv < 1e-12:
                    t_ref, d_ref = math.inf, math.hypot(rn, re)
                else:
                    t_ref = -(rn * vn + re * ve) / vv
                    d_ref = math.hypot(rn + vn * t_ref, re + ve * t_ref)
                assert tcpa[i, j] == pytest.approx(t_ref, rel=1e-12)
                assert dcpa[i, j] == pytest.approx(d_ref, rel=1e-9, abs=1e-9)


def test_relative_bearing_is_clockwise_from_bow_in_minus_pi_pi():
    own, east_heading = np.zeros((4, 2)), np.full(4, np.pi / 2)
    targets = np.array([[100.0, 0.0], [-100.0, 0.0], [0.0, 100.0], [0.0, -100.0]])  # N, S, E, W of own
    # heading east: north is on the port beam, south on the starboard beam, east ahead, west dead astern (-180)
    bearing = np.rad2deg(relative_bearing(own, east_heading, targets))
    np.testing.assert_allclose(bearing, [-90.0, 90.0, 0.0, -180.0], atol=1e-12)
    assert target_range([0.0, 0.0], [300.0, 400.0]) == pytest.approx(500.0)


# --------------------------------------------------------------------------------------------- encounters

# One own ship (north-bound at 5 m/s unless noted) against six hand-built targets, classified in one batch call.
SCENES = {
    # target 400 m dead ahead on the reciprocal course: tcpa = 400 / 10 = 40 s, dcpa = 0
    "head_on": ((0.0, 5.0), (400.0, 0.0), 180.0, 5.0, Encounter.HEAD_ON),
    # target NE, west-bound: r = (200, 200), v_rel = (-5, -5): tcpa = 2000 / 50 = 40 s, dcpa = 0; bearing +45
    "give_way": ((0.0, 5.0), (200.0, 200.0), 270.0, 5.0, Encounter.CROSSING_GIVE_WAY),
    # mirror image: target NW, east-bound, bearing -45
    "stand_on": ((0.0, 5.0), (200.0, -200.0), 90.0, 5.0, Encounter.CROSSING_STAND_ON),
    # own at 8 m/s coming up on a 3 m/s target 200 m ahead: tcpa = 200 / 5 = 40 s; own is dead astern of it
    "overtaking": ((0.0, 8.0), (200.0, 0.0), 0.0, 3.0, Encounter.OVERTAKING),
    # own at 3 m/s with an 8 m/s target 200 m astern: target bearing -180
    "overtaken": ((0.0, 3.0), (-200.0, 0.0), 0.0, 8.0, Encounter.OVERTAKEN),
    # reciprocal courses but 300 m abeam: dcpa = 300 m > 100 m, no risk of collision
    "passing_wide": ((0.0, 5.0), (400.0, 300.0), 180.0, 5.0, Encounter.NONE),
}


def test_every_encounter_type_on_hand_built_scenes():
    own_course = np.array([[s[0][0] for s in SCENES.values()]])
    own_speed = np.array([[s[0][1] for s in SCENES.values()]])
    p_tgt = np.array([[s[1] for s in SCENES.values()]])
    psi_tgt = np.deg2rad([[s[2] for s in SCENES.values()]])
    v_tgt = ned_velocity_from_speed_course(np.array([[s[3] for s in SCENES.values()]]), psi_tgt)
    psi_own = np.deg2rad(own_course)
    v_own = ned_velocity_from_speed_course(own_speed, psi_own)
    code = classify_encounter(np.zeros((1, 6, 2)), psi_own, v_own, p_tgt, psi_tgt, v_tgt)
    assert code.shape == (1, 6)
    assert [encounter_name(c) for c in code[0]] == [
        "head_on", "crossing_give_way", "crossing_stand_on", "overtaking", "overtaken", "none"]
    np.testing.assert_array_equal(code[0], [s[4] for s in SCENES.values()])


def _nearly_ahead(bearing_deg, config=None):
    """Target 300 m away at `bearing_deg` from a north-bound own ship, heading straight at it (alpha = 0).

    r = 300 (cos b, sin b), v_rel = -5 (cos b, sin b) - (5, 0): tcpa = 1500 (1 + cos b) / (25 (2 + 2 cos b)) = 30 s,
    dcpa = 1500 |sin b| / |v_rel| ~ 16 m at b = 6 deg: a risk of collision either side of the boundary.
    """
    b = np.deg2rad(bearing_deg)
    p_tgt = 300.0 * np.array([np.cos(b), np.sin(b)])
    psi_tgt = b + np.pi
    return int(classify_encounter([0.0, 0.0], 0.0, [5.0, 0.0], p_tgt, psi_tgt,
                                  ned_velocity_from_speed_course(5.0, psi_tgt), config))


def test_head_on_half_width_boundary():
    assert _nearly_ahead(5.9) == Encounter.HEAD_ON
    assert _nearly_ahead(-5.9) == Encounter.HEAD_ON
    assert _nearly_ahead(6.1) == Encounter.CROSSING_GIVE_WAY
    assert _nearly_ahead(-6.1) == Encounter.CROSSING_STAND_ON
    assert _nearly_ahead(6.1, ColregsConfig(head_on_half_width_deg=10.0)) == Encounter.HEAD_ON


def test_overtaking_sector_boundary_at_112_5_deg():
    # own seen 112.0 deg from the target's bow: still crossing; 113.0 deg: overtaking (Rule 13(b))
    beta = np.deg2rad(30.0)
    codes = encounter_geometry(beta, np.deg2rad([112.0, 113.0, -113.0]))
    np.testing.assert_array_equal(codes, [Encounter.CROSSING_GIVE_WAY, Encounter.OVERTAKING, Encounter.OVERTAKING])
    # the target seen 113 deg from own bow (abaft own beam): own is being overtaken
    assert encounter_geometry(np.deg2rad(113.0), np.deg2rad(-30.0)) == Encounter.OVERTAKEN


def test_no_encounter_without_risk():
    # head-on but 1000 m apart: tcpa = 100 s >= 60 s and range >= 500 m
    assert classify_encounter([0.0, 0.0], 0.0, [5.0, 0.0], [1000.0, 0.0], np.pi, [-5.0, 0.0]) == Encounter.NONE
    # opening: target astern running away (tcpa < 0)
    assert classify_encounter([0.0, 0.0], 0.0, [5.0, 0.0], [-50.0, 0.0], np.pi, [-5.0, 0.0]) == Encounter.NONE
    # no relative motion (tcpa = inf)
    assert classify_encounter([0.0, 0.0], 0.0, [5.0, 0.0], [50.0, 0.0], 0.0, [5.0, 0.0]) == Encounter.NONE


class TestEncounterTracker:
    @staticmethod
    def give_way_step(tracker, t, own_heading=0.0):
        """Give-way scene of SCENES at time t (s), constant velocities; returns (state, instantaneous code)."""
        p_own = np.array([[5.0 * t, 0.0]])
        p_tgt = np.array([[[200.0, 200.0 - 5.0 * t]]])
        v_own, v_tgt = np.array([[5.0, 0.0]]), np.array([[[0.0, -5.0]]])
        psi_tgt = np.array([[1.5 * np.pi]])
        state = tracker.update(p_own, np.array([own_heading]), v_own, p_tgt, psi_tgt, v_tgt)
        now = classify_encounter(p_own[:, None], np.array([[own_heading]]), v_own[:, None], p_tgt, psi_tgt, v_tgt)
        return int(state[0, 0]), int(now[0, 0])

    def test_latches_until_past_and_clear(self):
        # collision point at t = 40 s; afterwards range = |v_rel| |t - 40| = sqrt(50) |t - 40| m, which exceeds
        # the 150 m clear distance once |t - 40| > 150 / 7.071 = 21.21 s, i.e. first at t = 62 s (1 s steps)
        tracker = EncounterTracker(1, 1)
        history = {t: self.give_way_step(tracker, float(t)) for t in range(0, 70)}
        assert history[0] == (Encounter.CROSSING_GIVE_WAY, Encounter.CROSSING_GIVE_WAY)
        assert history[50] == (Encounter.CROSSING_GIVE_WAY, Encounter.NONE)  # past, but not yet clear
        assert history[61][0] == Encounter.CROSSING_GIVE_WAY  # range 148.5 m
        assert history[62][0] == Encounter.NONE  # range 155.6 m, opening: released
        assert tracker.range[0, 0] == pytest.approx(math.sqrt(50.0) * 29.0)

    def test_type_is_kept_when_the_geometry_changes(self):
        tracker = EncounterTracker(1, 1)
        assert self.give_way_step(tracker, 0.0)[0] == Encounter.CROSSING_GIVE_WAY
        # own heading swung to 90 deg: the target (true bearing 45) now reads 45 deg to port (stand-on)
        state, now = self.give_way_step(tracker, 5.0, own_heading=np.pi / 2)
        assert now == Encounter.CROSSING_STAND_ON
        assert state == Encounter.CROSSING_GIVE_WAY

    def test_invalid_slots_and_reset(self):
        tracker = EncounterTracker(2, 1)
        args = (np.zeros((2, 2)), np.zeros(2), np.array([[5.0, 0.0]] * 2), np.array([[[400.0, 0.0]]] * 2),
                np.full((2, 1), np.pi), np.array([[[-5.0, 0.0]]] * 2))
        np.testing.assert_array_equal(tracker.update(*args, valid=np.array([[True], [False]])),
                                      [[Encounter.HEAD_ON], [Encounter.NONE]])
        tracker.reset(np.array([True, False]))
        np.testing.assert_array_equal(tracker.state, [[Encounter.NONE], [Encounter.NONE]])


# --------------------------------------------------------------------------------------------- compliance

HEAD_ON_TARGET = track((600.0, 0.0), lambda t: 180.0, lambda t: 5.0)  # reciprocal course, 600 m ahead
GIVE_WAY_TARGET = track((300.0, 300.0), lambda t: 270.0, lambda t: 5.0)  # from starboard, collision at t = 60 s
STAND_ON_TARGET = track((300.0, -300.0), lambda t: 90.0, lambda t: 5.0)  # from port
OVERTAKEN_TARGET = track((200.0, 0.0), lambda t: 0.0, lambda t: 3.0)  # slower, 200 m ahead


class TestCompliance:
    def test_head_on_starboard_turn_passes_even_when_resuming_course_after_cpa(self):
        own = track((0.0, 0.0), lambda t: ramp(t, 10, 20, 0, 30) if t < 80 else ramp(t, 80, 90, 30, 0), lambda t: 5.0)
        result = judge("head_on", own, HEAD_ON_TARGET)
        assert result.passed, result.reason
        assert result.rule == "Rule 14"

    def test_head_on_port_turn_fails(self):
        result = judge("head_on", track((0.0, 0.0), lambda t: ramp(t, 10, 20, 0, -30), lambda t: 5.0), HEAD_ON_TARGET)
        assert not result.passed
        assert result.verdict == Verdict.PORT_TURN
        assert "30.0 deg to port" in result.reason

    def test_head_on_standing_on_fails(self):
        result = judge("head_on", track((0.0, 0.0), lambda t: 0.0, lambda t: 5.0), HEAD_ON_TARGET)
        assert result.verdict == Verdict.NO_STARBOARD_TURN

    def test_give_way_passing_astern_passes(self):
        # early starboard turn to 060 deg between t = 5 and 15 s: passes astern of the west-bound target
        result = judge("crossing_give_way", track((0.0, 0.0), lambda t: ramp(t, 5, 15, 0, 60), lambda t: 5.0),
                       GIVE_WAY_TARGET)
        assert result.passed, result.reason

    def test_give_way_early_speed_reduction_passes(self):
        result = judge("crossing_give_way", track((0.0, 0.0), lambda t: 0.0, lambda t: ramp(t, 0, 5, 5, 2.5)),
                       GIVE_WAY_TARGET)
        assert result.passed, result.reason

    def test_give_way_crossing_ahead_fails(self):
        # speeding up to 10 m/s: own reaches north = 300 m at about t = 31 s, while the target is still east of
        # own's track (east = 300 - 5 * 31 = 145 m): own crosses the target's heading line ahead of its bow
        result = judge("crossing_give_way", track((0.0, 0.0), lambda t: 0.0, lambda t: ramp(t, 0, 5, 5, 10)),
                       GIVE_WAY_TARGET)
        assert result.verdict == Verdict.CROSSED_AHEAD

    def test_give_way_late_action_fails(self):
        # the 15 deg alteration is reached at t = 47.5 s, about 8 s before the CPA (needs 20 s)
        result = judge("crossing_give_way", track((0.0, 0.0), lambda t: ramp(t, 45, 55, 0, 60), lambda t: 5.0),
                       GIVE_WAY_TARGET)
        assert result.verdict == Verdict.LATE_ACTION

    def test_stand_on(self):
        hold = judge("crossing_stand_on", track((0.0, 0.0), lambda t: 0.0, lambda t: 5.0), STAND_ON_TARGET)
        starboard = judge("crossing_stand_on", track((0.0, 0.0), lambda t: ramp(t, 10, 20, 0, 30), lambda t: 5.0),
                          STAND_ON_TARGET)
        port = judge("crossing_stand_on", track((0.0, 0.0), lambda t: ramp(t, 10, 20, 0, -30), lambda t: 5.0),
                     STAND_ON_TARGET)
        assert hold.passed and starboard.passed
        assert port.verdict == Verdict.PORT_TURN
        assert port.rule == "Rule 17"

    def test_overtaking_must_keep_clear(self):
        straight = judge("overtaking", track((0.0, 0.0), lambda t: 0.0, lambda t: 8.0), OVERTAKEN_TARGET)
        offset = judge("overtaking", track((0.0, 0.0), lambda t: ramp(t, 0, 5, 0, 30) if t < 25 else
                                           ramp(t, 25, 30, 30, 0), lambda t: 8.0), OVERTAKEN_TARGET)
        assert straight.verdict == Verdict.TOO_CLOSE
        assert offset.passed, offset.reason

    def test_none_is_not_applicable_and_names_are_checked(self):
        result = judge("none", track((0.0, 0.0), lambda t: 0.0, lambda t: 5.0), HEAD_ON_TARGET)
        assert result.verdict == Verdict.NOT_APPLICABLE and not result.passed
        with pytest.raises(ValueError, match="unknown encounter 'crossing'.*head_on"):
            judge("crossing", track((0.0, 0.0), lambda t: 0.0, lambda t: 5.0), HEAD_ON_TARGET)

    def test_batched_with_padding_equals_single(self):
        port = track((0.0, 0.0), lambda t: ramp(t, 10, 20, 0, -30), lambda t: 5.0)
        stbd = track((0.0, 0.0), lambda t: ramp(t, 10, 20, 0, 30), lambda t: 5.0)
        k = 200  # the second encounter ends at sample 200; the rest is padding holding garbage (finite)
        valid = np.ones((2, len(port[0])), bool)
        valid[1, k:] = False
        t, p, psi, v = (np.stack([a, b]) for a, b in zip(port, stbd))
        p[1, k:], psi[1, k:], v[1, k:] = 1e3, -2.0, 1e3
        p_t, psi_t = np.stack([HEAD_ON_TARGET[1]] * 2), np.stack([HEAD_ON_TARGET[2]] * 2)
        m = evaluate_compliance(np.array([Encounter.HEAD_ON] * 2), t, p, psi, v, p_t, psi_t, valid=valid)
        single = evaluate_compliance(Encounter.HEAD_ON, *(a[:k] for a in stbd), HEAD_ON_TARGET[1][:k],
                                     HEAD_ON_TARGET[2][:k])
        np.testing.assert_array_equal(m.verdict, [Verdict.PORT_TURN, Verdict.PASSED])
        for field in ("max_starboard_deg", "max_port_deg", "min_range", "action_lead_s"):
            assert getattr(m, field)[1] == pytest.approx(float(getattr(single, field)))


def test_recorder_judges_an_encounter_when_past_and_clear():
    # the give-way scene of GIVE_WAY_TARGET, own turning early to 060 deg, fed step by step through the tracker
    own = track((0.0, 0.0), lambda t: ramp(t, 5, 15, 0, 60), lambda t: 5.0)
    tracker, recorder = EncounterTracker(1, 1), ComplianceRecorder(1, 1)
    ended = []
    for k in range(len(own[0])):
        args = (own[1][k][None], own[2][k][None], own[3][k][None], GIVE_WAY_TARGET[1][k][None, None],
                GIVE_WAY_TARGET[2][k][None, None], GIVE_WAY_TARGET[3][k][None, None])
        state = tracker.update(*args)
        ended += recorder.record(own[0][k], state, *args[:3], args[3], args[4])
    ended += recorder.finish()
    assert len(ended) == 1 and ended[0].result.encounter == "crossing_give_way"
    assert ended[0].result.passed, ended[0].result.reason
    assert ended[0].start_time < ended[0].end_time < own[0][-1]  # released (past and clear) before the end
    assert recorder.records == ended
    assert recorder.compliance_rate()[0] == 1.0


def test_recorder_batches_envs_and_targets_and_finish_closes_open_encounters():
    # env 0: give-way target in slot 0 (own turns starboard early); env 1: head-on target in slot 1 (own turns
    # to port). The other slots hold a far, parallel vessel (never an encounter). 60 s only: the head-on pair
    # is still open at the end and is judged by finish().
    n = int(60.0 / DT) + 1
    own = [track((0.0, 0.0), lambda t: ramp(t, 5, 15, 0, 60), lambda t: 5.0),
           track((0.0, 0.0), lambda t: ramp(t, 10, 20, 0, -30), lambda t: 5.0)]
    far = track((0.0, 3000.0), lambda t: 0.0, lambda t: 5.0)
    targets = [[GIVE_WAY_TARGET, far], [far, HEAD_ON_TARGET]]
    tracker, recorder = EncounterTracker(2, 2), ComplianceRecorder(2, 2)
    for k in range(n):
        p_own, psi_own, v_own = (np.stack([o[i][k] for o in own]) for i in (1, 2, 3))
        p_t, psi_t, v_t = (np.array([[tg[i][k] for tg in row] for row in targets]) for i in (1, 2, 3))
        state = tracker.update(p_own, psi_own, v_own, p_t, psi_t, v_t)
        recorder.record(own[0][0][k], state, p_own, psi_own, v_own, p_t, psi_t)
    assert [(r.env, r.target) for r in recorder.records] == [(0, 0)]
    recorder.finish()
    (gw, ho) = recorder.records
    assert (gw.env, gw.target, gw.result.passed) == (0, 0, True)
    assert (ho.env, ho.target, ho.result.verdict) == (1, 1, Verdict.PORT_TURN)
    rate, low, high = recorder.compliance_rate()
    assert rate == 0.5 and 0.0 < low < 0.5 < high < 1.0


class TestComplianceRate:
    def test_wilson_interval_hand_computed(self):
        # k = 8, n = 10, z = 1.96: z^2 = 3.8415, denom = 1 + 0.38415 = 1.38415
        # centre = (0.8 + 3.8415 / 20) / 1.38415 = 0.99207 / 1.38415 = 0.71674
        # half = 1.96 sqrt(0.8 * 0.2 / 10 + 3.8415 / 400) / 1.38415 = 1.96 * 0.16001 / 1.38415 = 0.22658
        rate, low, high = colregs_compliance_rate(np.array([True] * 8 + [False] * 2))
        assert rate == pytest.approx(0.8)
        assert low == pytest.approx(0.4902, abs=5e-4)
        assert high == pytest.approx(0.9433, abs=5e-4)

    def test_all_passed_and_empty(self):
        # k = n = 10: centre = (1 + 0.19207) / 1.38415 = 0.86124, half = 1.96 * 0.098 / 1.38415 = 0.13876
        rate, low, high = colregs_compliance_rate(np.ones(10, bool))
        assert (rate, high) == (1.0, pytest.approx(1.0))
        assert low == pytest.approx(0.7225, abs=5e-4)
        rate, low, high = colregs_compliance_rate(np.array([], bool))
        assert math.isnan(rate) and (low, high) == (0.0, 1.0)


# --------------------------------------------------------------------------------------------- config


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("head_on_half_width_deg", 60.0, r"ColregsConfig\.head_on_half_width_deg must be .* in \(0, 45\] deg, got 60"),
        ("head_on_half_width_deg", float("nan"), r"head_on_half_width_deg .*got nan"),
        ("overtaking_sector_deg", 80.0, r"ColregsConfig\.overtaking_sector_deg .* \(90, 180\)"),
        ("dcpa_threshold_m", 0.0, r"ColregsConfig\.dcpa_threshold_m .* \(0, inf\)"),
        ("clear_distance_m", -1.0, r"ColregsConfig\.clear_distance_m"),
        ("min_speed_reduction", 1.5, r"ColregsConfig\.min_speed_reduction .* \(0, 1\]"),
        ("early_action_time_s", -1.0, r"ColregsConfig\.early_action_time_s .* \[0, inf\)"),
    ],
)
def test_config_validation(field, value, match):
    with pytest.raises(ValueError, match=match):
        ColregsConfig(**{field: value})


def test_config_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        ColregsConfig().dcpa_threshold_m = 1.0


# --------------------------------------------------------------------------------------------- CLI


def run_cli(argv, capsys):
    from usv_mj.cli import colregs as cli_colregs

    parser = argparse.ArgumentParser()
    cli_colregs.register(parser.add_subparsers())
    args = parser.parse_args(["colregs", *argv])
    assert args.func(args) == 0
    return capsys.readouterr().out


def test_cli_json(capsys):
    out = run_cli(["--own", "0", "0", "5", "0", "--target", "400", "0", "5", "180",
                   "--target", "300", "400", "5", "0", "--json"], capsys)
    head_on, parallel = json.loads(out)
    # reciprocal courses 400 m apart: tcpa = 400 / 10 = 40 s
    assert head_on == {"tcpa": pytest.approx(40.0), "dcpa": pytest.approx(0.0, abs=1e-9), "range": 400.0,
                       "relative_bearing_deg": 0.0, "encounter": "head_on"}
    # same course and speed: no relative motion, tcpa null, dcpa = range = 500 m, bearing atan2(400, 300)
    assert parallel["tcpa"] is None and parallel["encounter"] == "none"
    assert parallel["dcpa"] == parallel["range"] == pytest.approx(500.0)
    assert parallel["relative_bearing_deg"] == pytest.approx(math.degrees(math.atan2(400.0, 300.0)))


def test_cli_table(capsys):
    out = run_cli(["--own", "0", "0", "5", "0", "--target", "200", "200", "5", "270"], capsys)
    assert "crossing_give_way" in out and "tcpa [s]" in out


@pytest.mark.parametrize(
    ("own", "match"),
    [
        (["0", "0", "-1", "0"], r"--own speed must be a finite number in \[0, 100\] m/s, got -1"),
        (["0", "1e6", "5", "0"], r"--own east must be a finite number in \[-100000, 100000\] m, got 1000000\.0"),
        (["400", "0", "5", "0"], r"--target\[0\] is at the own ship's position \(range 0 m\)"),
    ],
)
def test_cli_rejects_bad_input(own, match, capsys):
    with pytest.raises(ValueError, match=match):
        run_cli(["--own", *own, "--target", "400", "0", "5", "180"], capsys)


def test_cli_is_registered():
    from usv_mj.cli import COMMANDS

    assert "usv_mj.cli.colregs" in COMMANDS
