"""Tests of the batched Tactical Relational Graph (usv_mj.tasks.trg, paper §3.4.1) on hand-built scenes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from usv_mj.colregs import Encounter
from usv_mj.tasks.trg import (
    EDGE_KINDS,
    TRGConfig,
    EdgeKind,
    EntityKind,
    attention_adjacency,
    build_trg,
    edge_kind_channels,
)

RISK, SIT, PROX, SELF = EdgeKind.COLLISION_RISK, EdgeKind.SITUATIONAL, EdgeKind.PROXIMITY, EdgeKind.SELF


def vessels(*rows):
    """(north, east, course_deg, speed) rows -> positions (1, V, 2), headings (1, V), velocities (1, V, 2)."""
    rows = np.array(rows, float)
    psi = np.deg2rad(rows[:, 2])
    v = rows[:, 3:4] * np.stack([np.cos(psi), np.sin(psi)], -1)
    return rows[None, :, :2], psi[None], v[None]


def scene(vessel_rows, valid=None, obstacles=None, **kwargs):
    """Ego at the origin heading north at 5 m/s against the given vessels and obstacles (centre N, E, radius)."""
    p, psi, v = vessels(*vessel_rows)
    obstacle_kwargs = {}
    if obstacles is not None:
        obstacles = np.array(obstacles, float)[None]
        obstacle_kwargs = dict(obstacle_center=obstacles[..., :2], obstacle_radius=obstacles[..., 2])
    return build_trg(np.zeros((1, 2)), np.zeros(1), np.array([[5.0, 0.0]]), p, psi, v,
                     None if valid is None else np.array([valid]), **obstacle_kwargs, **kwargs)


def test_collision_course_vessel_gets_risk_and_situational_edges_distant_vessel_none():
    # vessel 1: head-on 300 m ahead at 5 m/s: tcpa = 300 / 10 = 30 s <= 60, dcpa = 0 <= 50
    # vessel 2: 2000 m east, north-bound like the ego: no relative motion, far beyond the 150 m radius
    g = scene([(300.0, 0.0, 180.0, 5.0), (0.0, 2000.0, 0.0, 5.0)])
    assert g.tcpa[0, 0, 1] == pytest.approx(30.0)
    assert g.edge_kinds[0, 0, 1] == RISK | SIT
    assert g.encounter[0, 0, 1] == g.encounter[0, 1, 0] == Encounter.HEAD_ON
    assert not g.adjacency[0, 0, 2] and not g.adjacency[0, 1, 2]
    np.testing.assert_array_equal(g.kind, [EntityKind.EGO, EntityKind.VESSEL, EntityKind.VESSEL])


def test_symmetry_self_loops_and_invalid_entity_has_no_edge():
    # vessel 2 sits 10 m from the ego on a collision course but its slot is invalid: it must be ignored
    g = scene([(200.0, 200.0, 270.0, 5.0), (10.0, 0.0, 180.0, 5.0), (100.0, 0.0, 90.0, 2.0)],
              valid=[True, False, True])
    np.testing.assert_array_equal(g.adjacency, np.swapaxes(g.adjacency, 1, 2))
    np.testing.assert_array_equal(g.edge_kinds, np.swapaxes(g.edge_kinds, 1, 2))
    np.testing.assert_array_equal(np.diagonal(g.edge_kinds[0]), [SELF, SELF, 0, SELF])
    assert not g.adjacency[0, 2].any() and not g.adjacency[0, :, 2].any()
    np.testing.assert_array_equal(g.valid[0], [True, True, False, True])
    assert (g.adjacency[0][g.valid[0]].sum(-1) >= 1).all()


def test_situational_edges_carry_the_converse_code():
    # vessel from starboard (bearing 45 deg), west-bound: the ego gives way, the vessel stands on
    g = scene([(200.0, 200.0, 270.0, 5.0)])
    assert g.edge_kinds[0, 0, 1] & SIT
    assert g.encounter[0, 0, 1] == Encounter.CROSSING_GIVE_WAY
    assert g.encounter[0, 1, 0] == Encounter.CROSSING_STAND_ON


def test_latched_encounter_codes_override_the_instantaneous_classification():
    # the vessel is far and opening (no instantaneous encounter), but the tracker still holds overtaking
    g = scene([(-400.0, 0.0, 180.0, 5.0)], encounter=np.array([[Encounter.OVERTAKING]]))
    assert g.edge_kinds[0, 0, 1] == SIT
    assert g.encounter[0, 1, 0] == Encounter.OVERTAKEN


def test_vessel_vessel_edges_are_risk_and_proximity_but_never_situational():
    # two traffic vessels 1000 m east of the ego, 100 m apart and head-on: tcpa = 100 / 20 = 5 s, dcpa = 0
    g = scene([(0.0, 1000.0, 0.0, 10.0), (100.0, 1000.0, 180.0, 10.0)])
    assert g.edge_kinds[0, 1, 2] == RISK | PROX
    assert g.encounter[0, 1, 2] == 0
    assert not g.adjacency[0, 0, 1:].any()


def test_static_obstacles_use_surface_distance_and_zero_velocity():
    obstacles = [
        (250.0, 30.0, 20.0),  # on the ego's path: tcpa = 250 / 5 = 50 s, dcpa = 30 - 20 = 10 m -> risk
        (250.0, 200.0, 20.0),  # off the path: dcpa = 200 - 20 = 180 m; gap = 320.2 - 20 = 300 m -> nothing
        (0.0, 160.0, 20.0),  # abeam: centre 160 m > 150 m, but surface 140 m <= 150 m -> proximity
        (0.0, 190.0, 20.0),  # 30 m from the previous obstacle: obstacle-obstacle pairs never get edges
    ]
    g = scene([(0.0, 150.0, 0.0, 5.0)], obstacles=obstacles)  # vessel 1 sits 10 m from obstacle 4's surface
    ego = g.edge_kinds[0, 0]
    assert ego[2] == RISK and g.dcpa[0, 0, 2] == pytest.approx(10.0)
    assert ego[3] == 0
    assert ego[4] == PROX
    assert g.edge_kinds[0, 4, 5] == 0
    assert g.edge_kinds[0, 1, 4] & PROX  # traffic-obstacle edges are on by default
    assert g.valid.shape == (1, 6)
    g_off = scene([(0.0, 150.0, 0.0, 5.0)], obstacles=obstacles, config=TRGConfig(traffic_obstacle_edges=False))
    assert not g_off.adjacency[0, 1, 2:].any()
    assert g_off.edge_kinds[0, 0, 4] == PROX


def test_batched_equals_per_environment_loop():
    rng = np.random.default_rng(1)
    b, n_v, n_s = 5, 4, 3
    ego_p, ego_psi = rng.uniform(-100, 100, (b, 2)), rng.uniform(-np.pi, np.pi, b)
    ego_v = 5.0 * np.stack([np.cos(ego_psi), np.sin(ego_psi)], -1)
    ves_p, ves_psi = rng.uniform(-300, 300, (b, n_v, 2)), rng.uniform(-np.pi, np.pi, (b, n_v))
    ves_v = rng.uniform(0, 8, (b, n_v, 1)) * np.stack([np.cos(ves_psi), np.sin(ves_psi)], -1)
    ves_ok = rng.random((b, n_v)) > 0.3
    obs_c, obs_r = rng.uniform(-300, 300, (b, n_s, 2)), rng.uniform(10, 50, (b, n_s))
    obs_ok = rng.random((b, n_s)) > 0.3
    ves_p[~ves_ok] = np.nan  # empty slots may hold NaN
    args = (ego_p, ego_psi, ego_v, ves_p, ves_psi, ves_v, ves_ok, obs_c, obs_r, obs_ok)
    g = build_trg(*args)
    assert g.adjacency.shape == g.edge_kinds.shape == g.encounter.shape == (b, 8, 8)
    assert g.adjacency.any(axis=(1, 2)).all()
    for i in range(b):
        gi = build_trg(*(a[i:i + 1] for a in args))
        np.testing.assert_array_equal(gi.edge_kinds[0], g.edge_kinds[i])
        np.testing.assert_array_equal(gi.encounter[0], g.encounter[i])


def test_edge_kind_channels_and_attention_adjacency():
    g = scene([(300.0, 0.0, 180.0, 5.0), (10.0, 0.0, 180.0, 5.0)], valid=[True, False])
    channels = edge_kind_channels(g.edge_kinds)
    assert channels.shape == (1, 3, 3, len(EDGE_KINDS))
    np.testing.assert_array_equal(channels[0, 0, 1], [0.0, 1.0, 1.0, 0.0])  # [self, risk, situational, proximity]
    attend = attention_adjacency(g)
    assert attend.any(-1).all()  # no fully masked softmax row
    np.testing.assert_array_equal(attend[0, 2], [False, False, True])  # the empty slot only sees itself
    assert not attend[0, :2, 2].any()


def test_no_vessels_no_obstacles():
    g = build_trg(np.zeros((2, 2)), np.zeros(2), np.zeros((2, 2)))
    np.testing.assert_array_equal(g.edge_kinds, np.full((2, 1, 1), SELF))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(perception_radius_m=0.0), r"TRGConfig\.perception_radius_m must be a finite number in \(0, inf\)"),
        (dict(tcpa_threshold_s=float("inf")), r"TRGConfig\.tcpa_threshold_s .*got inf"),
        (dict(dcpa_threshold_m=-5.0), r"TRGConfig\.dcpa_threshold_m"),
        (dict(traffic_obstacle_edges=1), r"TRGConfig\.traffic_obstacle_edges must be a bool"),
        (dict(colregs={}), r"TRGConfig\.colregs must be a ColregsConfig, got dict"),
    ],
)
def test_config_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        TRGConfig(**kwargs)


def test_config_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        TRGConfig().perception_radius_m = 1.0
