"""Scenarios laid out as padded per-sim arrays: the static part of a batched episode.

Each sim of a batch runs its own :class:`~usv_mj.scenarios.ScenarioSpec`. The task layer needs them as arrays
of one shape for the whole batch: waypoints (B, M, 2), circles (B, C, 3), polygons (B, P, K, 2) and traffic
routes (B, V) for V = 1 + max_traffic vessel slots (slot 0 the ego). Unused traffic slots are *parked*: far
outside every map, at rest, masked out of perception, rewards and collisions.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from usv_mj.colregs import Encounter
from usv_mj.scenarios import ScenarioSpec
from usv_mj.scenarios.events import CurrentSurge, GhostVessel, SensorDropout, SuddenSwerve
from usv_mj.tasks.geometry import bounding_circles, pad_polygons
from usv_mj.traffic import ARCHETYPE_NAMES
from usv_mj.vessels import get_vessel

PARK_NORTH, PARK_EAST, PARK_SPACING = -1.0e5, -1.0e5, 1.0e3  # m


@dataclasses.dataclass
class SceneArrays:
    """Padded arrays of the scenarios of n sims (n rows)."""

    vessels: list[list]
    """VesselParams per sim and slot (n rows of V)."""
    start_eta: np.ndarray  # (n, V, 3)
    start_nu: np.ndarray  # (n, V, 3)
    active: np.ndarray  # (n, V) bool: slot holds a vessel of the scenario (the ego always)
    archetype: np.ndarray  # (n, V) int
    aggressiveness: np.ndarray  # (n, V)
    course: np.ndarray  # (n, V) rad
    speed: np.ndarray  # (n, V) m/s
    length: np.ndarray  # (n, V) m
    beam: np.ndarray  # (n, V) m
    diagonal: np.ndarray  # (n, V) m: hull diagonal hypot(length, beam), for the cheap collision pre-test
    map_size: np.ndarray  # (n, 2) m: the static map's extent [north, east]
    waypoints: np.ndarray  # (n, M, 2)
    num_waypoints: np.ndarray  # (n,)
    circles: np.ndarray  # (n, C, 3)
    circle_valid: np.ndarray  # (n, C)
    polygons: np.ndarray  # (n, P, K, 2)
    polygon_counts: np.ndarray  # (n, P)
    polygon_centre: np.ndarray  # (n, P, 2) bounding circles
    polygon_radius: np.ndarray  # (n, P) (-1 for empty slots)
    swerve_time: np.ndarray  # (n, V) s, inf if none
    swerve_speed: np.ndarray  # (n, V) m/s
    appear_time: np.ndarray  # (n, V) s: hidden from the sensors before this (0 if always visible)
    surge: np.ndarray  # (n, 4): start s, end s, speed m/s, direction deg (start inf if none)
    dropout: np.ndarray  # (n, 3): start s, end s, scope code 0 all / 1 ego / 2 traffic (start inf if none)
    truncated_traffic: np.ndarray  # (n,) vessels of the scenario beyond max_traffic


def scene_arrays(scenarios: Sequence[ScenarioSpec], max_traffic: int, sizes: dict[str, int]) -> SceneArrays:
    """Lay out scenarios for V = 1 + max_traffic slots; ``sizes`` fixes the padded sizes (M, C, P, K)."""
    n, v = len(scenarios), 1 + max_traffic
    out = SceneArrays(
        vessels=[], start_eta=np.zeros((n, v, 3)), start_nu=np.zeros((n, v, 3)), active=np.zeros((n, v), bool),
        archetype=np.zeros((n, v), np.int64), aggressiveness=np.zeros((n, v)), course=np.zeros((n, v)),
        speed=np.zeros((n, v)), length=np.ones((n, v)), beam=np.ones((n, v)), diagonal=np.ones((n, v)),
        map_size=np.zeros((n, 2)),
        waypoints=np.zeros((n, sizes["M"], 2)), num_waypoints=np.zeros(n, np.int64),
        circles=np.zeros((n, sizes["C"], 3)), circle_valid=np.zeros((n, sizes["C"]), bool),
        polygons=np.zeros((n, sizes["P"], sizes["K"], 2)), polygon_counts=np.zeros((n, sizes["P"]), np.int64),
        polygon_centre=np.zeros((n, sizes["P"], 2)), polygon_radius=np.zeros((n, sizes["P"])),
        swerve_time=np.full((n, v), np.inf), swerve_speed=np.zeros((n, v)), appear_time=np.zeros((n, v)),
        surge=np.array([[np.inf, np.inf, 0.0, 0.0]] * n), dropout=np.array([[np.inf, np.inf, 0.0]] * n),
        truncated_traffic=np.zeros(n, np.int64))
    parked = get_vessel("workboat")
    archetypes = {name: code for code, name in enumerate(ARCHETYPE_NAMES)}
    for b, scenario in enumerate(scenarios):
        ego = get_vessel(scenario.ego.vessel)
        row = [ego] + [parked] * max_traffic
        out.start_eta[b, 0] = [*scenario.ego.start, scenario.ego.heading]
        out.start_nu[b, 0, 0] = scenario.ego.speed
        out.active[b, 0] = True
        out.speed[b, 0], out.course[b, 0] = scenario.ego.speed, scenario.ego.heading
        traffic = scenario.traffic[:max_traffic]
        out.truncated_traffic[b] = len(scenario.traffic) - len(traffic)
        for j, vessel in enumerate(traffic, start=1):
            row[j] = get_vessel(vessel.vessel)
            out.start_eta[b, j] = [*vessel.position, vessel.heading]
            out.start_nu[b, j, 0] = vessel.speed
            out.active[b, j] = True
            out.archetype[b, j] = archetypes[vessel.behaviour]
            out.aggressiveness[b, j] = vessel.aggressiveness
            out.course[b, j], out.speed[b, j] = vessel.heading, vessel.speed
        for j in range(len(traffic) + 1, v):
            out.start_eta[b, j] = [PARK_NORTH - PARK_SPACING * j, PARK_EAST, 0.0]
        out.vessels.append(row)
        out.length[b] = [p.length for p in row]
        out.beam[b] = [p.beam for p in row]
        out.map_size[b] = scenario.static_map.size
        path = np.asarray(scenario.reference_path)[1:]  # the start is not a waypoint to reach
        if len(path) > sizes["M"]:
            raise ValueError(f"scenario {scenario.index} has {len(path)} waypoints, more than {sizes['M']}")
        out.waypoints[b, :len(path)] = path
        out.waypoints[b, len(path):] = path[-1]
        out.num_waypoints[b] = len(path)
        circles = np.asarray(scenario.static_map.circles, float).reshape(-1, 3)
        if len(circles) > sizes["C"]:
            raise ValueError(f"scenario {scenario.index} has {len(circles)} circles, more than {sizes['C']}")
        out.circles[b, :len(circles)] = circles
        out.circle_valid[b, :len(circles)] = True
        for event in scenario.events:
            _apply_event(out, b, event, max_traffic)
    out.diagonal = np.hypot(out.length, out.beam)
    polygons = [list(s.static_map.polygons) + list(s.static_map.coastlines) for s in scenarios]
    out.polygons, out.polygon_counts = pad_polygons(polygons, sizes["P"], sizes["K"])
    out.polygon_centre, out.polygon_radius = bounding_circles(out.polygons, out.polygon_counts)
    return out


def assign_rows(target: SceneArrays, ids: np.ndarray, source: SceneArrays) -> None:
    """Copy the n rows of ``source`` into rows ``ids`` (n,) of ``target`` (sims starting new episodes)."""
    for field in dataclasses.fields(target):
        if field.name == "vessels":
            for k, i in enumerate(ids):
                target.vessels[i] = source.vessels[k]
        else:
            getattr(target, field.name)[ids] = getattr(source, field.name)


def _apply_event(out: SceneArrays, b: int, event, max_traffic: int) -> None:
    if isinstance(event, SuddenSwerve | GhostVessel) and event.vessel >= max_traffic:
        return  # the vessel did not fit in the slots
    if isinstance(event, SuddenSwerve):
        out.swerve_time[b, event.vessel + 1] = event.time_s
        out.swerve_speed[b, event.vessel + 1] = event.speed
    elif isinstance(event, GhostVessel):
        out.appear_time[b, event.vessel + 1] = event.appear_time_s
    elif isinstance(event, CurrentSurge):
        out.surge[b] = [event.time_s, event.time_s + event.duration_s, event.speed, event.direction_deg]
    elif isinstance(event, SensorDropout):
        out.dropout[b] = [event.time_s, event.time_s + event.duration_s, ("all", "ego", "traffic").index(event.scope)]


def padded_sizes(scenarios: Sequence[ScenarioSpec]) -> dict[str, int]:
    """The padded sizes that fit these scenarios: waypoints M, circles C, polygons P, vertices per polygon K.

    They only ever grow (the caller keeps the maximum), so the arrays are rebuilt only when a new scenario needs
    more room; open-water batches carry no polygon padding at all.
    """
    def most(values, floor):
        return max([floor, *values])

    polygons = [list(s.static_map.polygons) + list(s.static_map.coastlines) for s in scenarios]
    return {"M": most([len(s.reference_path) for s in scenarios], 2), "C": most([len(s.static_map.circles)
                                                                                  for s in scenarios], 1),
            "P": most([len(p) for p in polygons], 0), "K": most([len(q) for p in polygons for q in p], 3)}


ENCOUNTER_COUNT = len(Encounter)
