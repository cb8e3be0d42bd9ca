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
"""

from __future__ import annotations

import dataclasses
import enum
import math
from typing import NamedTuple

import numpy as np

from usv_mj.colregs import CONVERSE_ENCOUNTER, ColregsConfig, Encounter, classify_encounter, cpa
from usv_mj.colregs.config import check_range


class EdgeKind(enum.IntFlag):
    """Bits of the ``edge_kinds`` tensor."""

    SELF = 1
    COLLISION_RISK = 2
    SITUATIONAL = 4
    PROXIMITY = 8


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
        if not isinstance(self.traffic_obstacle_edges, bool):
            raise ValueError(f"TRGConfig.traffic_obstacle_edges must be a bool, got {self.traffic_obstacle_edges!r}")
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
    ego_position = np.asarray(ego_position, float)
    batch = ego_position.shape[0]
    if vessel_position is None:
        vessel_position, vessel_heading, vessel_velocity = _empty(batch, 0, 2), _empty(batch, 0), _empty(batch, 0, 2)
    if obstacle_center is None:
        obstacle_center, obstacle_radius = _empty(batch, 0, 2), _empty(batch, 0)
    vessel_position, obstacle_center = np.asarray(vessel_position, float), np.asarray(obstacle_center, float)
    n_v, n_s = vessel_position.shape[1], obstacle_center.shape[1]
    n = 1 + n_v + n_s
    vessel_valid = np.ones((batch, n_v), bool) if vessel_valid is None else np.asarray(vessel_valid, bool)
    obstacle_valid = np.ones((batch, n_s), bool) if obstacle_valid is None else np.asarray(obstacle_valid, bool)

    kind = np.array([EntityKind.EGO] + [EntityKind.VESSEL] * n_v + [EntityKind.OBSTACLE] * n_s, np.int8)
    valid = np.concatenate([np.ones((batch, 1), bool), vessel_valid, obstacle_valid], axis=1)
    position = np.concatenate([ego_position[:, None], vessel_position, obstacle_center], axis=1)
    velocity = np.concatenate([np.asarray(ego_velocity, float)[:, None], np.asarray(vessel_velocity, float),
                               np.zeros((batch, n_s, 2))], axis=1)
    radius = np.concatenate([np.zeros((batch, 1 + n_v)), np.asarray(obstacle_radius, float)], axis=1)
    # Empty slots may hold NaN or garbage: give them harmless values so no comparison warns.
    position = np.where(valid[..., None], position, 0.0)
    velocity = np.where(valid[..., None], velocity, 0.0)
    radius = np.where(valid, radius, 0.0)

    tcpa, dcpa = cpa(position[:, :, None], velocity[:, :, None], position[:, None], velocity[:, None])
    surface = radius[:, :, None] + radius[:, None, :]  # only one side of a judged pair has a radius
    dcpa = np.maximum(dcpa - surface, 0.0)
    d_north = position[:, None, :, 0] - position[:, :, None, 0]
    d_east = position[:, None, :, 1] - position[:, :, None, 1]
    gap = np.maximum(np.hypot(d_north, d_east) - surface, 0.0)

    static = kind == EntityKind.OBSTACLE
    vessel = kind == EntityKind.VESSEL
    pair_ok = ~(static[:, None] & static[None, :])
    if not config.traffic_obstacle_edges:
        pair_ok &= ~((vessel[:, None] & static[None, :]) | (static[:, None] & vessel[None, :]))
    off_diag = ~np.eye(n, dtype=bool)
    pair = valid[:, :, None] & valid[:, None, :] & (pair_ok & off_diag)

    risk = pair & (tcpa >= 0.0) & (tcpa <= config.tcpa_threshold_s) & (dcpa <= config.dcpa_threshold_m)
    proximity = pair & (gap <= config.perception_radius_m)

    if encounter is None:
        encounter = classify_encounter(ego_position[:, None], np.asarray(ego_heading, float)[:, None],
                                       np.asarray(ego_velocity, float)[:, None], position[:, 1:1 + n_v],
                                       np.asarray(vessel_heading, float), velocity[:, 1:1 + n_v], config.colregs)
    code = np.where(vessel_valid, np.asarray(encounter, np.int8), Encounter.NONE).astype(np.int8)
    encounters = np.zeros((batch, n, n), np.int8)
    encounters[:, 0, 1:1 + n_v] = code
    encounters[:, 1:1 + n_v, 0] = CONVERSE_ENCOUNTER[code]
    situational = encounters != Encounter.NONE

    kinds = (np.eye(n, dtype=bool) & valid[:, :, None]) * np.uint8(EdgeKind.SELF)
    kinds = kinds | risk * np.uint8(EdgeKind.COLLISION_RISK)
    kinds = kinds | situational * np.uint8(EdgeKind.SITUATIONAL)
    kinds = (kinds | proximity * np.uint8(EdgeKind.PROXIMITY)).astype(np.uint8)
    return TRG(kinds != 0, kinds, encounters, valid, kind, tcpa, dcpa)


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
