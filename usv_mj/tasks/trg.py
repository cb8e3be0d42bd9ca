"""Batched Tactical Relational Graph (TRG, paper §3.4.1) over the entities an ego vessel perceives.

Entity layout along the node axis ``N = 1 + V + S``: index 0 is the ego (always valid), then ``V`` traffic
vessel slots, then ``S`` static circular obstacles (centre, radius). Slots may be empty: ``valid`` (B, N)
says which hold an entity. Units and frames as in :mod:`usv_mj.colregs`: ``[north, east]`` m, m/s, headings
rad clockwise from north.

Edges (paper §3.4.1; thresholds are ours, in :class:`TRGConfig`), as bits of ``edge_kinds`` (B, N, N):

* ``COLLISION_RISK``: ``0 <= tcpa <= tcpa_threshold_s`` and ``dcpa <= dcpa_threshold_m`` between two
  entities, at least one of them moving: ego-vessel and vessel-vessel pairs, and moving entity-obstacle pairs,
  where the obstacle has zero velocity, ``tcpa`` is that of the obstacle centre and ``dcpa`` is measured to the
  obstacle surface (``dcpa - radius``, floored at 0).
* ``SITUATIONAL``: ego-vessel pairs whose COLREGs encounter (as seen from the ego) is not ``none``; the type is
  in ``encounter`` (B, N, N): ``encounter[b, 0, j]`` is the ego's code for vessel ``j`` and ``encounter[b, j, 0]``
  the converse code (the same situation seen from vessel ``j``: give-way <-> stand-on, overtaking <->
  overtaken). The codes come from a latched :class:`~usv_mj.colregs.EncounterTracker` if given, else from the
  instantaneous :func:`~usv_mj.colregs.classify_encounter`.
* ``PROXIMITY``: centre distance (or distance to an obstacle's surface) ``<= perception_radius_m``, for every
  pair except obstacle-obstacle (two fixed obstacles carry no tactical relation).
* ``SELF``: the self-loop of every valid entity.

``adjacency = edge_kinds != 0``: boolean, symmetric, with a self-loop on every valid entity (so the always-valid
ego row, like every valid row, has at least one edge) and **no edge at all, not even a self-loop, on invalid
entities**. Graph-gated attention (paper §3.4.2, bias 0 / -inf from the adjacency) would then have fully masked
rows for empty slots; :func:`attention_adjacency` adds self-loops to invalid entities, which keeps every softmax
row finite while no information flows between an empty slot and any other entity. Mask empty slots out of
pooling with ``valid``.

Compiled (:mod:`usv_mj.jit`): :func:`build_trg` is one kernel over every ``(sim, i, j)`` pair (CPA, surface gap,
edge rules, encounter codes), so a batch of ``B`` graphs of ``N`` nodes makes no ``(B, N, N)`` temporaries; each
sim's graph is computed from its own entities only, so sim ``k`` of a batch equals its one-sim graph bit for bit.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import math
from typing import NamedTuple

import numpy as np

from usv_mj.colregs import CONVERSE_ENCOUNTER, ColregsConfig, classify_encounter
from usv_mj.geometry import RELATIVE_SPEED_EPS, cpa_pair
from usv_mj.jit import njit
from usv_mj.validation import check_bool, check_range


class EdgeKind(enum.IntFlag):
    """Bits of the ``edge_kinds`` tensor."""

    SELF = 1
    COLLISION_RISK = 2
    SITUATIONAL = 4
    PROXIMITY = 8


#: The bits as plain ints, for the compiled kernel.
_SELF, _RISK, _SITUATIONAL, _PROXIMITY = (int(EdgeKind.SELF), int(EdgeKind.COLLISION_RISK), int(EdgeKind.SITUATIONAL),
                                          int(EdgeKind.PROXIMITY))

#: Order of the channels of :func:`edge_kind_channels`.
EDGE_KINDS: tuple[EdgeKind, ...] = (EdgeKind.SELF, EdgeKind.COLLISION_RISK, EdgeKind.SITUATIONAL, EdgeKind.PROXIMITY)


class EntityKind(enum.IntEnum):
    """Kind of each node."""

    EGO = 0
    VESSEL = 1
    OBSTACLE = 2


@dataclasses.dataclass(frozen=True)
class TRGConfig:
    """Edge thresholds of the TRG (paper §3.4.1 names the criteria but gives no values: these are ours)."""

    tcpa_threshold_s: float = 60.0
    """Collision-risk edges need ``0 <= tcpa`` at most this (s); the paper's 60 s spawning filter (Table 4)."""

    dcpa_threshold_m: float = 50.0
    """Collision-risk edges need ``dcpa`` (to the surface, for obstacles) at most this (m)."""

    perception_radius_m: float = 150.0
    """Proximity edges join entities at most this far apart (m, centre distance or distance to the surface);
    150 m is the paper's minimum start distance (Table 4), so a scene starts without proximity edges."""

    traffic_obstacle_edges: bool = True
    """Whether traffic vessels get collision-risk and proximity edges to static obstacles (the ego always does)."""

    colregs: ColregsConfig = dataclasses.field(default_factory=ColregsConfig)
    """Encounter classification used for situational edges when no latched codes are given."""

    def __post_init__(self) -> None:
        for name in ("tcpa_threshold_s", "dcpa_threshold_m", "perception_radius_m"):
            check_range("TRGConfig", name, getattr(self, name), 0, math.inf, low_open=True, high_open=True)
        check_bool("TRGConfig", "traffic_obstacle_edges", self.traffic_obstacle_edges)
        if not isinstance(self.colregs, ColregsConfig):
            raise ValueError(f"TRGConfig.colregs must be a ColregsConfig, got {type(self.colregs).__name__}")


class TRG(NamedTuple):
    """One batched TRG; ``N = 1 + V + S`` nodes (ego, vessels, obstacles)."""

    adjacency: np.ndarray  #: (B, N, N) bool, symmetric, ``edge_kinds != 0``
    edge_kinds: np.ndarray  #: (B, N, N) uint8 bitmask of :class:`EdgeKind`
    encounter: np.ndarray  #: (B, N, N) int8 encounter code on situational edges (row's point of view), else 0
    valid: np.ndarray  #: (B, N) bool
    kind: np.ndarray  #: (N,) int8 :class:`EntityKind` of each node
    tcpa: np.ndarray  #: (B, N, N) s, pairwise (obstacles: of the centre)
    dcpa: np.ndarray  #: (B, N, N) m, pairwise, to the obstacle surface where one side is an obstacle


def _empty(batch: int, count: int, *tail: int) -> np.ndarray:
    return np.zeros((batch, count, *tail))


def _f64(array) -> np.ndarray:
    return np.ascontiguousarray(array, np.float64)


def _batched(array, shape: tuple[int, ...], dtype) -> np.ndarray:
    """``array`` as a C-contiguous ``dtype`` array of ``shape``, broadcasting only where needed (it is slow)."""
    array = np.ascontiguousarray(array, dtype)
    return array if array.shape == shape else np.ascontiguousarray(np.broadcast_to(array, shape))


@functools.lru_cache(maxsize=64)
def _node_kinds(n_v: int, n_s: int) -> np.ndarray:
    return np.array([EntityKind.EGO] + [EntityKind.VESSEL] * n_v + [EntityKind.OBSTACLE] * n_s, np.int8)


def build_trg(
    ego_position: np.ndarray,
    ego_heading: np.ndarray,
    ego_velocity: np.ndarray,
    vessel_position: np.ndarray | None = None,
    vessel_heading: np.ndarray | None = None,
    vessel_velocity: np.ndarray | None = None,
    vessel_valid: np.ndarray | None = None,
    obstacle_center: np.ndarray | None = None,
    obstacle_radius: np.ndarray | None = None,
    obstacle_valid: np.ndarray | None = None,
    encounter: np.ndarray | None = None,
    config: TRGConfig | None = None,
) -> TRG:
    """Build the TRG of a batch of ego vessels (paper §3.4.1; edge rules in the module docstring).

    Args:
        ego_position: Ego ``[north, east]`` (m), shape ``(B, 2)``.
        ego_heading: Ego heading (rad), shape ``(B,)``.
        ego_velocity: Ego velocity over ground (m/s), shape ``(B, 2)``.
        vessel_position: Traffic positions (m), ``(B, V, 2)``; omitted means ``V = 0``.
        vessel_heading: Traffic headings (rad), ``(B, V)``.
        vessel_velocity: Traffic velocities (m/s), ``(B, V, 2)``.
        vessel_valid: Which vessel slots are filled, ``(B, V)``; all if omitted.
        obstacle_center: Obstacle centres (m), ``(B, S, 2)``; omitted means ``S = 0``.
        obstacle_radius: Obstacle radii (m), ``(B, S)``.
        obstacle_valid: Which obstacle slots are filled, ``(B, S)``; all if omitted.
        encounter: Latched ego-vessel encounter codes ``(B, V)`` (e.g. ``EncounterTracker.state``); classified
            instantaneously with ``config.colregs`` if omitted.
        config: Thresholds; defaults to ``TRGConfig()``.

    Returns:
        The :class:`TRG`.
    """
    config = config or TRGConfig()
    ego_position = _f64(ego_position)
    batch = ego_position.shape[0]
    if vessel_position is None:
        vessel_position, vessel_heading, vessel_velocity = _empty(batch, 0, 2), _empty(batch, 0), _empty(batch, 0, 2)
    if obstacle_center is None:
        obstacle_center, obstacle_radius = _empty(batch, 0, 2), _empty(batch, 0)
    vessel_position, obstacle_center = _f64(vessel_position), _f64(obstacle_center)
    n_v, n_s = vessel_position.shape[1], obstacle_center.shape[1]
    n = 1 + n_v + n_s
    vessel_valid = np.ones((batch, n_v), bool) if vessel_valid is None else _batched(vessel_valid, (batch, n_v), bool)
    obstacle_valid = (np.ones((batch, n_s), bool) if obstacle_valid is None
                      else _batched(obstacle_valid, (batch, n_s), bool))
    ego_velocity, vessel_velocity = _f64(ego_velocity), _f64(vessel_velocity)
    obstacle_radius = _batched(obstacle_radius, (batch, n_s), np.float64)

    if encounter is None:  # empty slots may hold NaN or garbage: classify them at the origin, at rest
        encounter = classify_encounter(ego_position[:, None], np.asarray(ego_heading, float)[:, None],
                                       ego_velocity[:, None], np.where(vessel_valid[..., None], vessel_position, 0.0),
                                       np.asarray(vessel_heading, float),
                                       np.where(vessel_valid[..., None], vessel_velocity, 0.0), config.colregs)
    code = _batched(encounter, (batch, n_v), np.int8)

    valid = np.empty((batch, n), bool)
    adjacency, kinds = np.empty((batch, n, n), bool), np.empty((batch, n, n), np.uint8)
    encounters, tcpa, dcpa = np.empty((batch, n, n), np.int8), np.empty((batch, n, n)), np.empty((batch, n, n))
    _trg_kernel(ego_position, ego_velocity, vessel_position, vessel_velocity, vessel_valid, obstacle_center,
                obstacle_radius, obstacle_valid, code, CONVERSE_ENCOUNTER, config.tcpa_threshold_s,
                config.dcpa_threshold_m, config.perception_radius_m, config.traffic_obstacle_edges, RELATIVE_SPEED_EPS,
                valid, adjacency, kinds, encounters, tcpa, dcpa)
    return TRG(adjacency, kinds, encounters, valid, _node_kinds(n_v, n_s).copy(), tcpa, dcpa)


@njit
def _trg_kernel(ego_p, ego_v, vessel_p, vessel_v, vessel_ok, obstacle_p, obstacle_r, obstacle_ok, code, converse,
                tcpa_max, dcpa_max, proximity_max, traffic_obstacle_edges, eps,
                valid, adjacency, kinds, encounters, tcpa, dcpa):
    """Every pair of every sim (rules in the module docstring); writes the (B, N) and (B, N, N) outputs.

    Empty slots are read as an entity at rest at the origin with radius 0 (they may hold NaN or garbage). Rows
    of moving entities (ego, vessels) take the full CPA against every entity; obstacle rows copy their
    entries against movers from those (the pair quantities are symmetric bit for bit: ``r`` and ``v`` only
    change sign) and, between two obstacles at rest, take ``tcpa = inf`` and ``dcpa`` = the surface gap, as
    :func:`cpa_pair` gives for zero relative velocity.
    """
    batch, n_v, n_s = vessel_p.shape[0], vessel_p.shape[1], obstacle_p.shape[1]
    m, n = 1 + n_v, 1 + n_v + n_s  # movers [0, m), obstacles [m, n)
    p_n, p_e, v_n, v_e, radius = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    ok = np.zeros(n, np.bool_)
    group = np.zeros(n, np.int64)  # 0 ego, 1 vessel, 2 obstacle
    group[1:m], group[m:] = 1, 2
    no_pair = 4 if traffic_obstacle_edges else 3  # group sums from which a pair gets no risk or proximity edge
    for b in range(batch):
        ok[0] = True
        p_n[0], p_e[0], v_n[0], v_e[0] = ego_p[b, 0], ego_p[b, 1], ego_v[b, 0], ego_v[b, 1]
        for k in range(n_v):
            filled = ok[1 + k] = vessel_ok[b, k]
            p_n[1 + k], p_e[1 + k] = (vessel_p[b, k, 0], vessel_p[b, k, 1]) if filled else (0.0, 0.0)
            v_n[1 + k], v_e[1 + k] = (vessel_v[b, k, 0], vessel_v[b, k, 1]) if filled else (0.0, 0.0)
        for k in range(n_s):
            filled = ok[m + k] = obstacle_ok[b, k]
            p_n[m + k], p_e[m + k] = (obstacle_p[b, k, 0], obstacle_p[b, k, 1]) if filled else (0.0, 0.0)
            radius[m + k] = obstacle_r[b, k] if filled else 0.0
        valid[b] = ok
        for i in range(m):  # branch-free over j, so it vectorises
            for j in range(n):
                r_n, r_e = p_n[j] - p_n[i], p_e[j] - p_e[i]
                t, d = cpa_pair(r_n, r_e, v_n[j] - v_n[i], v_e[j] - v_e[i], eps)
                surface = radius[i] + radius[j]  # only one side of a judged pair has a radius
                d -= surface
                d = 0.0 if d < 0.0 else d
                gap = math.sqrt(r_n * r_n + r_e * r_e) - surface
                pair = (i != j) & ok[i] & ok[j] & (group[i] + group[j] < no_pair)
                bits = _SELF if (i == j) & ok[i] else 0
                bits |= _RISK if pair & (t >= 0.0) & (t <= tcpa_max) & (d <= dcpa_max) else 0
                bits |= _PROXIMITY if pair & (gap <= proximity_max) else 0  # gap floored at 0: the same test
                tcpa[b, i, j], dcpa[b, i, j], kinds[b, i, j] = t, d, bits
        for i in range(m, n):
            for j in range(m):
                tcpa[b, i, j], dcpa[b, i, j], kinds[b, i, j] = tcpa[b, j, i], dcpa[b, j, i], kinds[b, j, i]
            for j in range(m, n):
                r_n, r_e = p_n[j] - p_n[i], p_e[j] - p_e[i]
                d = math.sqrt(r_n * r_n + r_e * r_e) - (radius[i] + radius[j])
                tcpa[b, i, j], dcpa[b, i, j] = math.inf, (0.0 if d < 0.0 else d)
                kinds[b, i, j] = _SELF if (i == j) & ok[i] else 0
        encounters[b] = 0
        for k in range(n_v):
            c = code[b, k] if ok[1 + k] else 0
            encounters[b, 0, 1 + k], encounters[b, 1 + k, 0] = c, converse[c]
            if c != 0:
                kinds[b, 0, 1 + k] |= _SITUATIONAL
                kinds[b, 1 + k, 0] |= _SITUATIONAL
        for i in range(n):
            for j in range(n):
                adjacency[b, i, j] = kinds[b, i, j] != 0


def edge_kind_channels(edge_kinds: np.ndarray) -> np.ndarray:
    """One channel per :data:`EDGE_KINDS` entry: ``(..., N, N)`` bitmask -> ``(..., N, N, 4)`` float32 in {0, 1}."""
    bits = np.array([int(k) for k in EDGE_KINDS], np.uint8)
    return ((np.asarray(edge_kinds, np.uint8)[..., None] & bits) != 0).astype(np.float32)


def attention_adjacency(trg: TRG) -> np.ndarray:
    """The adjacency with self-loops added on invalid entities, for graph-gated attention (paper §3.4.2).

    Every row then has at least one allowed key (no all ``-inf`` softmax row), and empty slots stay isolated:
    they attend only to themselves and nothing attends to them.
    """
    n = trg.adjacency.shape[-1]
    return trg.adjacency | np.eye(n, dtype=bool)
