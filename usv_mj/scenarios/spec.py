"""Typed, validated, serialisable scenario specs (paper §5.1, Table 4, Algorithm 5).

A :class:`ScenarioSpec` is everything an episode needs to start: the static map, the ego vessel and its goal,
the Theta* reference path, the traffic vessels (with the encounter each was placed for), the current, the
weather, the sensor settings and the edge-case events, plus where it came from (distribution, index, seed,
tier) so that ``generate(distribution, index, seed)`` rebuilds it. Frames follow :mod:`usv_mj.frames`:
positions ``[north, east]`` in m from the map's south-west corner, headings in rad clockwise from north in
``[-pi, pi]``, speeds in m/s.

Every dataclass is frozen and validated on construction (a ValueError names the field, its value and the
allowed range). Sequences are normalised to tuples of Python floats, so a spec built from lists, numpy arrays
or JSON compares equal (``==``) to the original; ``save``/``load`` round-trip exactly (JSON floats are
written with ``repr`` precision).
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from usv_mj.sim.currents import CurrentConfig
from usv_mj.planning import OccupancyGrid, OccupancyGridConfig
from usv_mj.scenarios import validation as check
from usv_mj.scenarios.events import Event, event_from_dict, event_to_dict
from usv_mj.scenarios.raster import build_grid
from usv_mj.scenarios.validation import vessel_dimensions
from usv_mj.sim.sensors import SensorConfig
from usv_mj.vessels import VESSEL_NAMES
from usv_mj.sim.weather import WeatherConfig
from usv_mj.validation import check_choice

#: Value of the ``"format"`` key of a scenario file, and its version.
FORMAT = "usv-mj.scenario"
FORMAT_VERSION = 1
#: Traffic behaviour archetypes (docs/tasks.md, "Traffic").
BEHAVIOURS = ("compliant", "aggressive", "erratic", "adversarial", "pursuer")
#: Encounter types a traffic vessel is placed for (Table 4, ratio 4:4:2).
ENCOUNTER_TYPES = ("head_on", "crossing", "overtaking")
#: Difficulty tiers of §5.1.
TIERS = (1, 2, 3)
#: Largest map edge accepted, m.
MAX_MAP_SIZE = 1e5
#: Speeds are accepted up to this multiple of the vessel class's calm-water maximum speed.
SPEED_HEADROOM = 1.5

_set = check.set_field


@dataclasses.dataclass(frozen=True)
class MapSpec:
    """The static map (Table 4 "Environment"; Algorithm 5 step 1): extent, obstacles and coastlines.

    Coastlines are land polygons (the coast bands of a port map); planners and collision checks treat them like
    :attr:`polygons`, renderers draw them as land.
    """

    size: tuple[float, float] = (1000.0, 1000.0)
    """Extent ``(H, W)`` in m, each in (0, 1e5]: north in [0, H], east in [0, W]. Table 4: 1000 m × 1000 m."""
    circles: tuple[tuple[float, float, float], ...] = ()
    """Circular obstacles, rows ``(north, east, radius)`` in m, radius > 0."""
    polygons: tuple[tuple[tuple[float, float], ...], ...] = ()
    """Polygon obstacles, each >= 3 ``(north, east)`` vertices in m (closed implicitly)."""
    coastlines: tuple[tuple[tuple[float, float], ...], ...] = ()
    """Land polygons, each >= 3 ``(north, east)`` vertices in m."""
    channel_width: float | None = None
    """Narrowest coast-to-coast width of the navigable channel, m > 0 (port maps), else None."""

    def __post_init__(self) -> None:
        size = tuple(self.size) if isinstance(self.size, Sequence | np.ndarray) else ()
        if len(size) != 2:
            raise ValueError(f"MapSpec.size must be (H, W) in m, got {self.size!r}")
        _set(self, "size", tuple(check.number("MapSpec", "size", s, 1e-9, MAX_MAP_SIZE, "m") for s in size))
        circles = np.asarray(self.circles, dtype=float).reshape(-1, 3) if len(self.circles) else np.zeros((0, 3))
        for i, row in enumerate(circles):
            if not (np.isfinite(row).all() and row[2] > 0.0):
                raise ValueError(f"MapSpec.circles[{i}] = {row.tolist()} needs a finite centre and radius > 0 m")
        _set(self, "circles", tuple((float(n), float(e), float(r)) for n, e, r in circles))
        for name in ("polygons", "coastlines"):
            _set(self, name, tuple(check.polygon("MapSpec", name, i, p) for i, p in enumerate(getattr(self, name))))
        if self.channel_width is not None:
            width = check.number("MapSpec", "channel_width", self.channel_width, 1e-9, MAX_MAP_SIZE, "m")
            _set(self, "channel_width", width)

    def contains(self, point: Sequence[float]) -> bool:
        """Whether a ``[north, east]`` point (m) lies in the closed map rectangle."""
        h, w = self.size
        return 0.0 <= point[0] <= h and 0.0 <= point[1] <= w

    def occupancy_grid(self, config: OccupancyGridConfig | None = None) -> OccupancyGrid:
        """The inflated planning grid of this map (circles, polygons and coastlines), see :mod:`usv_mj.planning`;
        identical to ``OccupancyGrid.from_obstacles`` of all of them (:func:`~usv_mj.scenarios.raster.build_grid`)."""
        return build_grid(self.circles, self.polygons, self.coastlines, self.size, config)


@dataclasses.dataclass(frozen=True)
class EgoSpec:
    """The ego vessel at the start of an episode, and its goal (Table 4 "Ego Vessel")."""

    vessel: str
    """Vessel class, one of :data:`usv_mj.vessels.VESSEL_NAMES`."""
    start: tuple[float, float]
    """Start ``[north, east]`` in m, on a map edge for generated scenarios."""
    heading: float
    """Start heading, rad clockwise from north in [-pi, pi]."""
    speed: float
    """Start (and nominal cruise) speed, m/s in [0, 1.5 × the class's max speed]."""
    goal: tuple[float, float]
    """Goal ``[north, east]`` in m."""

    def __post_init__(self) -> None:
        check_choice("EgoSpec", "vessel", self.vessel, VESSEL_NAMES)
        _set(self, "start", check.point("EgoSpec", "start", self.start))
        _set(self, "goal", check.point("EgoSpec", "goal", self.goal))
        _set(self, "heading", check.heading("EgoSpec", self.heading))
        top = SPEED_HEADROOM * vessel_dimensions(self.vessel)[2]
        unit = f"m/s (1.5 × {self.vessel} max speed)"
        _set(self, "speed", check.number("EgoSpec", "speed", self.speed, 0.0, top, unit))


@dataclasses.dataclass(frozen=True)
class TrafficSpec:
    """One traffic vessel at the start of an episode (Table 4 "Dynamic Traffic"; Algorithm 5 step 3).

    ``intercept``, ``intercept_time_s`` and ``onset_time_s`` record the placement (see
    :mod:`usv_mj.scenarios.placement`): holding course and speed, the vessel reaches its closest point of
    approach to the ego (which follows the reference path at its nominal speed) at ``intercept_time_s``, with
    the ego at ``intercept``; at ``onset_time_s`` the encounter begins, with TCPA = intercept_time_s −
    onset_time_s < 60 s. They are all None for a hand-made vessel.
    """

    vessel: str
    """Vessel class, one of :data:`usv_mj.vessels.VESSEL_NAMES`."""
    position: tuple[float, float]
    """Initial ``[north, east]`` in m, inside the map."""
    heading: float
    """Initial heading = course, rad clockwise from north in [-pi, pi]."""
    speed: float
    """Speed, m/s in [0, 1.5 × the class's max speed]. Table 4: 5-20 kn."""
    behaviour: str = "compliant"
    """Behaviour archetype, one of :data:`BEHAVIOURS`."""
    aggressiveness: float = 0.0
    """Probability of violating COLREGs in an encounter, in [0, 1] (Table 4: Beta(2, 5))."""
    encounter: str = "crossing"
    """Encounter type it was placed for, one of :data:`ENCOUNTER_TYPES` (from the ego's view; "overtaking":
    the ego overtakes it)."""
    intercept: tuple[float, float] | None = None
    """Ego position at the designed CPA, ``[north, east]`` m, on the reference path."""
    intercept_time_s: float | None = None
    """Designed TCPA from the episode start, s >= 0."""
    onset_time_s: float | None = None
    """Encounter onset, s in [0, intercept_time_s]."""
    miss_distance: float = 0.0
    """Designed DCPA, m >= 0 (0: collision course)."""
    route: tuple[tuple[float, float], ...] = ()
    """Planned route: ``[north, east]`` waypoints in m, >= 2, the first at ``position``, planned on the chart
    (:func:`usv_mj.scenarios.routes.plan_route`). The vessel follows it (:mod:`usv_mj.traffic.route`) and stops
    at the last waypoint; a route that leaves the chart ends one map size beyond its edge. Empty (a hand-made
    vessel, or a file without routes): the vessel holds its course and speed."""

    def __post_init__(self) -> None:
        check_choice("TrafficSpec", "vessel", self.vessel, VESSEL_NAMES)
        _set(self, "position", check.point("TrafficSpec", "position", self.position))
        _set(self, "heading", check.heading("TrafficSpec", self.heading))
        top = SPEED_HEADROOM * vessel_dimensions(self.vessel)[2]
        _set(self, "speed", check.number("TrafficSpec", "speed", self.speed, 0.0, top,
                                    f"m/s (1.5 × {self.vessel} max speed)"))
        check_choice("TrafficSpec", "behaviour", self.behaviour, BEHAVIOURS)
        _set(self, "aggressiveness", check.number("TrafficSpec", "aggressiveness", self.aggressiveness, 0.0, 1.0))
        check_choice("TrafficSpec", "encounter", self.encounter, ENCOUNTER_TYPES)
        miss = check.number("TrafficSpec", "miss_distance", self.miss_distance, 0.0, MAX_MAP_SIZE, "m")
        _set(self, "miss_distance", miss)
        route = tuple(check.point("TrafficSpec", f"route[{i}]", p) for i, p in enumerate(self.route))
        if route and (len(route) < 2 or math.dist(route[0], self.position) > 1e-6):
            raise ValueError(f"TrafficSpec.route needs >= 2 waypoints, the first at position {self.position} m; got "
                             f"{len(route)} starting at {route[0]}")
        _set(self, "route", route)
        given = [x is not None for x in (self.intercept, self.intercept_time_s, self.onset_time_s)]
        if any(given) and not all(given):
            raise ValueError("TrafficSpec.intercept, intercept_time_s and onset_time_s must be given together or "
                             "not at all")
        if all(given):
            _set(self, "intercept", check.point("TrafficSpec", "intercept", self.intercept))
            t_cpa = check.number("TrafficSpec", "intercept_time_s", self.intercept_time_s, 0.0, 1e6, "s")
            _set(self, "intercept_time_s", t_cpa)
            _set(self, "onset_time_s", check.number("TrafficSpec", "onset_time_s", self.onset_time_s, 0.0, t_cpa,
                                               "s (at most intercept_time_s)"))

    @property
    def velocity(self) -> np.ndarray:
        """NED velocity ``[v_north, v_east]`` in m/s."""
        return self.speed * np.array([math.cos(self.heading), math.sin(self.heading)])

    def position_at(self, t: float | np.ndarray) -> np.ndarray:
        """``[north, east]`` (m) at time ``t`` (s) holding course and speed, shape ``(..., 2)``."""
        return np.asarray(self.position) + np.asarray(t, dtype=float)[..., None] * self.velocity


def _config_from_dict(cls: type, data: Any, owner: str) -> Any:
    """A config dataclass from its dict (lists become tuples), with a clear error for unknown keys."""
    if not isinstance(data, Mapping):
        raise ValueError(f"ScenarioSpec.{owner} must be a JSON object, got {data!r}")
    fields = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - fields)
    if unknown:
        raise ValueError(f"ScenarioSpec.{owner} has unknown fields {unknown}; allowed fields: {sorted(fields)}")
    return cls(**{k: _tuples(v) for k, v in data.items()})


def _tuples(value: Any) -> Any:
    return tuple(_tuples(v) for v in value) if isinstance(value, list | tuple) else value


def _build(cls: type, data: Any, where: str) -> Any:
    if not isinstance(data, Mapping):
        raise ValueError(f"{where} must be a JSON object, got {data!r}")
    try:
        return cls(**data)
    except TypeError as error:  # unknown or missing keys
        raise ValueError(f"{where}: {error}; fields of {cls.__name__}: "
                         f"{[f.name for f in dataclasses.fields(cls)]}") from None
    except ValueError as error:
        raise ValueError(f"{where}: {error}") from None


@dataclasses.dataclass(frozen=True)
class ScenarioSpec:
    """One Sea-Sense scenario (paper §5.1, Table 4, Algorithm 5), replayable from ``(distribution, index, seed)``.

    Raises:
        ValueError: on construction, naming the field and the allowed range, e.g. an ego start outside the map,
            a reference path that does not run from the ego start to its goal, a traffic vessel outside the map,
            or an event that names a vessel or an occluder that does not exist.
    """

    static_map: MapSpec
    """Extent, obstacles, coastlines."""
    ego: EgoSpec
    """Ego vessel, start and goal."""
    reference_path: tuple[tuple[float, float], ...]
    """Theta* waypoints ``[north, east]`` m (paper §3.3), >= 2, from ``ego.start`` to ``ego.goal``."""
    traffic: tuple[TrafficSpec, ...] = ()
    """Traffic vessels."""
    current: CurrentConfig = CurrentConfig()
    """Ocean current (Table 4: speed Rayleigh on 0-1.5 m/s, direction uniform)."""
    weather: WeatherConfig = WeatherConfig()
    """Sea state and wind."""
    sensors: SensorConfig = SensorConfig()
    """Sensor noise and latency (Table 2; raised in tier 3)."""
    planner: OccupancyGridConfig = OccupancyGridConfig()
    """Grid resolution and safety margin the reference path was planned with."""
    tier: int = 1
    """Difficulty tier of §5.1: 1 open water, 2 constrained waters, 3 chaos."""
    distribution: str = "custom"
    """Name of the distribution that generated it (see :data:`usv_mj.scenarios.DISTRIBUTIONS`)."""
    index: int = 0
    """Index of the scenario in its distribution's sequence, >= 0."""
    seed: int = 0
    """Dataset seed, >= 0."""
    events: tuple[Event, ...] = ()
    """Edge-case events (see :mod:`usv_mj.scenarios.events`)."""

    def __post_init__(self) -> None:
        for name, cls in (("static_map", MapSpec), ("ego", EgoSpec), ("current", CurrentConfig),
                          ("weather", WeatherConfig), ("sensors", SensorConfig), ("planner", OccupancyGridConfig)):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"ScenarioSpec.{name} must be a {cls.__name__}, got {type(getattr(self, name))}")
        _set(self, "tier", check.integer("ScenarioSpec", "tier", self.tier, 1, 3))
        _set(self, "index", check.integer("ScenarioSpec", "index", self.index, 0))
        _set(self, "seed", check.integer("ScenarioSpec", "seed", self.seed, 0))
        if not isinstance(self.distribution, str) or not self.distribution:
            raise ValueError(f"ScenarioSpec.distribution must be a non-empty string, got {self.distribution!r}")
        m, (h, w) = self.static_map, self.static_map.size
        box = f"(north in [0, {h:g}] m, east in [0, {w:g}] m)"
        for name, point in (("ego.start", self.ego.start), ("ego.goal", self.ego.goal)):
            if not m.contains(point):
                raise ValueError(f"ScenarioSpec.{name} [{point[0]:.1f}, {point[1]:.1f}] m is outside the map {box}")
        path = tuple(check.point("ScenarioSpec", f"reference_path[{i}]", p) for i, p in enumerate(self.reference_path))
        if len(path) < 2:
            raise ValueError(f"ScenarioSpec.reference_path needs >= 2 waypoints, got {len(path)}")
        for name, end, point in (("first", path[0], self.ego.start), ("last", path[-1], self.ego.goal)):
            if math.dist(end, point) > 1e-6:
                raise ValueError(f"ScenarioSpec.reference_path {name} waypoint {end} must equal ego."
                                 f"{'start' if name == 'first' else 'goal'} {point}")
        for i, p in enumerate(path):
            if not m.contains(p):
                raise ValueError(f"ScenarioSpec.reference_path[{i}] {p} m is outside the map {box}")
        _set(self, "reference_path", path)
        traffic = tuple(self.traffic)
        for i, vessel in enumerate(traffic):
            if not isinstance(vessel, TrafficSpec):
                raise ValueError(f"ScenarioSpec.traffic[{i}] must be a TrafficSpec, got {type(vessel)}")
            if not m.contains(vessel.position):
                raise ValueError(f"ScenarioSpec.traffic[{i}].position {vessel.position} m is outside the map {box}")
        _set(self, "traffic", traffic)
        events = tuple(self.events)
        for i, event in enumerate(events):
            vessel = getattr(event, "vessel", None)
            if vessel is not None and vessel >= len(traffic):
                raise ValueError(f"ScenarioSpec.events[{i}] ({event.kind}) names vessel {vessel}, but the scenario "
                                 f"has {len(traffic)} traffic vessels (indices 0..{len(traffic) - 1})")
            occluder = getattr(event, "occluder", None)
            if occluder is not None and occluder >= len(m.circles):
                raise ValueError(f"ScenarioSpec.events[{i}] ({event.kind}) names occluder circle {occluder}, but the "
                                 f"map has {len(m.circles)} circles")
        _set(self, "events", events)

    # --- geometry helpers -------------------------------------------------------------------------------------

    def occupancy_grid(self) -> OccupancyGrid:
        """The grid the reference path was planned on (``static_map`` with ``planner``)."""
        return self.static_map.occupancy_grid(self.planner)

    def ego_nominal_state(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Ego ``[north, east]`` (m) and velocity (m/s) at time ``t`` (s) when it follows the reference path at
        ``ego.speed`` (the placement model of :mod:`usv_mj.scenarios.placement`); at a waypoint the outgoing leg
        is used, and after the goal the ego rests there."""
        wp = np.asarray(self.reference_path)
        legs = np.diff(wp, axis=0)
        lengths = np.linalg.norm(legs, axis=1)
        s = self.ego.speed * float(t)
        cum = np.concatenate([[0.0], np.cumsum(lengths)])
        if s >= cum[-1]:
            return wp[-1].copy(), np.zeros(2)
        k = int(np.searchsorted(cum, s, side="right") - 1)
        u = legs[k] / lengths[k]
        return wp[k] + (s - cum[k]) * u, self.ego.speed * u

    # --- serialisation ----------------------------------------------------------------------------------------

    def to_dict(self) -> dict:
        """A JSON-ready dict (``"format"``/``"version"`` keys, then every field; tuples become lists)."""
        out = {"format": FORMAT, "version": FORMAT_VERSION}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == "events":
                out["events"] = [event_to_dict(e) for e in value]
            elif f.name == "traffic":
                out["traffic"] = [_listify(dataclasses.asdict(v)) for v in value]
            elif dataclasses.is_dataclass(value):
                out[f.name] = _listify(dataclasses.asdict(value))
            else:
                out[f.name] = _listify(value)
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ScenarioSpec:
        """Rebuild a spec from :meth:`to_dict` output; ValueError naming the bad key for malformed input."""
        if not isinstance(data, Mapping):
            raise ValueError(f"a scenario must be a JSON object, got {type(data).__name__}")
        if data.get("format") != FORMAT:
            raise ValueError(f"not a scenario file: 'format' is {data.get('format')!r}, expected {FORMAT!r}")
        if data.get("version") != FORMAT_VERSION:
            raise ValueError(f"scenario format version {data.get('version')!r} is not supported (this is version "
                             f"{FORMAT_VERSION})")
        fields = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(data) - set(fields) - {"format", "version"})
        if unknown:
            raise ValueError(f"scenario has unknown keys {unknown}; allowed keys: {fields}")
        missing = [k for k in ("static_map", "ego", "reference_path") if k not in data]
        if missing:
            raise ValueError(f"scenario is missing keys {missing}")
        kwargs: dict[str, Any] = {
            "static_map": _build(MapSpec, data["static_map"], "ScenarioSpec.static_map"),
            "ego": _build(EgoSpec, data["ego"], "ScenarioSpec.ego"),
            "reference_path": data["reference_path"],
            "traffic": tuple(_build(TrafficSpec, v, f"ScenarioSpec.traffic[{i}]")
                             for i, v in enumerate(data.get("traffic", ()))),
            "events": tuple(event_from_dict(e) for e in data.get("events", ())),
        }
        for name, config_cls in (("current", CurrentConfig), ("weather", WeatherConfig), ("sensors", SensorConfig),
                                 ("planner", OccupancyGridConfig)):
            if name in data:
                kwargs[name] = _config_from_dict(config_cls, data[name], name)
        for name in ("tier", "distribution", "index", "seed"):
            if name in data:
                kwargs[name] = data[name]
        return cls(**kwargs)

    def save(self, path: str | Path) -> Path:
        """Write the spec as JSON to ``path`` (parent folders created); returns the path.

        One top-level key per line, and one traffic vessel or event per line: readable and compact (~11 kB for a
        scenario with ten vessels).
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)

        def dump(value: Any) -> str:
            return json.dumps(value, allow_nan=False)

        lines = []
        for key, value in self.to_dict().items():
            if key in ("traffic", "events") and value:
                value = "[\n  " + ",\n  ".join(dump(v) for v in value) + "\n ]"
            else:
                value = dump(value)
            lines.append(f" {dump(key)}: {value}")
        path.write_text("{\n" + ",\n".join(lines) + "\n}\n")
        return path

    @classmethod
    def load(cls, path: str | Path) -> ScenarioSpec:
        """Read a spec written by :meth:`save`."""
        path = Path(path)
        try:
            data = json.loads(path.read_text())
        except json.JSONDecodeError as error:
            raise ValueError(f"{path} is not valid JSON: {error}") from None
        try:
            return cls.from_dict(data)
        except ValueError as error:
            raise ValueError(f"{path}: {error}") from None


def _listify(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _listify(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_listify(v) for v in value]
    return value


def load_scenario(path: str | Path) -> ScenarioSpec:
    """Read a scenario JSON file (same as :meth:`ScenarioSpec.load`)."""
    return ScenarioSpec.load(path)
