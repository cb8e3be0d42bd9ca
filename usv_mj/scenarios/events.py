"""Edge-case event descriptors of a scenario (paper §5.6 and Table 11: the adversarial edge-case suite).

The generator only *describes* an event; the task layer interprets it while an episode runs. Each descriptor
is a frozen dataclass, validated on construction, that serialises to a flat JSON object with a ``"kind"`` key:

* :class:`SuddenSwerve` ``{"kind": "sudden_swerve", "vessel": i, "time_s": t, "speed": v}``: at ``t`` traffic
  vessel ``i`` turns onto a collision course with the ego (steering at the ego's position) at ``v`` m/s — the
  "high-speed vessel programmed to suddenly swerve towards our USV at the last moment" of §5.6.
* :class:`GhostVessel` ``{"kind": "ghost_vessel", "vessel": i, "appear_time_s": t, "occluder": k}``: traffic
  vessel ``i`` is hidden behind circle obstacle ``k`` of the map, so the ego's sensors must not see it before
  ``t`` (the first time the ego-vessel line of sight clears the occluder for good).
* :class:`CurrentSurge` ``{"kind": "current_surge", "time_s", "duration_s", "speed", "direction_deg"}``: a
  uniform current of ``speed`` m/s toward ``direction_deg`` (clockwise from north) replaces the scenario's
  current during ``[time_s, time_s + duration_s)``.
* :class:`SensorDropout` ``{"kind": "sensor_dropout", "time_s", "duration_s", "scope"}``: no new sensor readings
  (of ``"ego"``, ``"traffic"`` or ``"all"``) during ``[time_s, time_s + duration_s)``; the agent keeps the last one.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, ClassVar

from usv_mj.validation import check_range

DROPOUT_SCOPES = ("all", "ego", "traffic")


def _number(owner: str, name: str, value: Any, low: float, high: float, unit: str) -> float:
    """``value`` as a float in ``[low, high]``, or a ValueError naming ``owner.name`` and the range."""
    return float(check_range(owner, name, value, low, high, unit=unit))


def _index(owner: str, name: str, value: Any) -> int:
    """``value`` as an int >= 0, or a ValueError naming ``owner.name``."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        if not (isinstance(value, float) and value.is_integer() and value >= 0):
            raise ValueError(f"{owner}.{name} must be an integer index >= 0, got {value!r}")
    return int(value)


_MAX_TIME_S = 1e5


@dataclasses.dataclass(frozen=True)
class SuddenSwerve:
    """A traffic vessel that turns toward the ego at the last moment (paper §5.6, Fig. 14)."""

    kind: ClassVar[str] = "sudden_swerve"
    vessel: int
    """Index into :attr:`ScenarioSpec.traffic`."""
    time_s: float
    """Episode time of the swerve, s in [0, 1e5]."""
    speed: float
    """Speed after the swerve, m/s in [0, 50]."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "vessel", _index("SuddenSwerve", "vessel", self.vessel))
        object.__setattr__(self, "time_s", _number("SuddenSwerve", "time_s", self.time_s, 0.0, _MAX_TIME_S, "s"))
        object.__setattr__(self, "speed", _number("SuddenSwerve", "speed", self.speed, 0.0, 50.0, "m/s"))


@dataclasses.dataclass(frozen=True)
class GhostVessel:
    """A traffic vessel that appears late from behind an obstacle."""

    kind: ClassVar[str] = "ghost_vessel"
    vessel: int
    """Index into :attr:`ScenarioSpec.traffic`."""
    appear_time_s: float
    """Episode time from which the vessel may be sensed, s in [0, 1e5]."""
    occluder: int
    """Index into :attr:`MapSpec.circles` of the obstacle that hides it."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "vessel", _index("GhostVessel", "vessel", self.vessel))
        object.__setattr__(self, "appear_time_s",
                           _number("GhostVessel", "appear_time_s", self.appear_time_s, 0.0, _MAX_TIME_S, "s"))
        object.__setattr__(self, "occluder", _index("GhostVessel", "occluder", self.occluder))


@dataclasses.dataclass(frozen=True)
class CurrentSurge:
    """A strong current that switches on for a while."""

    kind: ClassVar[str] = "current_surge"
    time_s: float
    """Onset, s in [0, 1e5]."""
    duration_s: float
    """Duration, s in (0, 1e5]."""
    speed: float
    """Surge current speed, m/s in [0, 5] (the range of :class:`~usv_mj.sim.currents.CurrentConfig`)."""
    direction_deg: float
    """Direction the surge flows toward, deg clockwise from north in [0, 360)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "time_s", _number("CurrentSurge", "time_s", self.time_s, 0.0, _MAX_TIME_S, "s"))
        duration = _number("CurrentSurge", "duration_s", self.duration_s, 0.0, _MAX_TIME_S, "s")
        if duration == 0.0:
            raise ValueError("CurrentSurge.duration_s must be > 0 s, got 0.0")
        object.__setattr__(self, "duration_s", duration)
        object.__setattr__(self, "speed", _number("CurrentSurge", "speed", self.speed, 0.0, 5.0, "m/s"))
        direction = _number("CurrentSurge", "direction_deg", self.direction_deg, 0.0, 360.0, "deg")
        object.__setattr__(self, "direction_deg", direction % 360.0)


@dataclasses.dataclass(frozen=True)
class SensorDropout:
    """A sensor outage: no fresh readings for a while."""

    kind: ClassVar[str] = "sensor_dropout"
    time_s: float
    """Onset, s in [0, 1e5]."""
    duration_s: float
    """Duration, s in (0, 1e5]."""
    scope: str = "all"
    """Whose readings drop out: ``"all"``, ``"ego"`` (own navigation sensors) or ``"traffic"`` (targets)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "time_s", _number("SensorDropout", "time_s", self.time_s, 0.0, _MAX_TIME_S, "s"))
        duration = _number("SensorDropout", "duration_s", self.duration_s, 0.0, _MAX_TIME_S, "s")
        if duration == 0.0:
            raise ValueError("SensorDropout.duration_s must be > 0 s, got 0.0")
        object.__setattr__(self, "duration_s", duration)
        if self.scope not in DROPOUT_SCOPES:
            raise ValueError(f"SensorDropout.scope must be one of {', '.join(DROPOUT_SCOPES)}, got {self.scope!r}")


Event = SuddenSwerve | GhostVessel | CurrentSurge | SensorDropout

#: Event classes by their ``kind``.
EVENT_KINDS: Mapping[str, type] = {cls.kind: cls for cls in (SuddenSwerve, GhostVessel, CurrentSurge, SensorDropout)}


def event_to_dict(event: Event) -> dict:
    """A JSON-ready dict ``{"kind": ..., <fields>}``."""
    return {"kind": event.kind, **dataclasses.asdict(event)}


def event_from_dict(data: Mapping[str, Any]) -> Event:
    """Build an event from its dict, with a clear error for an unknown kind or unknown fields."""
    if not isinstance(data, Mapping) or "kind" not in data:
        raise ValueError(f"an event must be a JSON object with a 'kind' key, got {data!r}")
    kind = data["kind"]
    cls = EVENT_KINDS.get(kind)
    if cls is None:
        raise ValueError(f"unknown event kind {kind!r}; available kinds: {', '.join(EVENT_KINDS)}")
    fields = {f.name for f in dataclasses.fields(cls)}
    extra = sorted(set(data) - fields - {"kind"})
    if extra:
        raise ValueError(f"event {kind!r} has unknown fields {extra}; allowed fields: {sorted(fields)}")
    missing = sorted(f.name for f in dataclasses.fields(cls)
                     if f.name not in data and f.default is dataclasses.MISSING)
    if missing:
        raise ValueError(f"event {kind!r} is missing fields {missing}")
    return cls(**{k: v for k, v in data.items() if k != "kind"})


def event_vessel(event: Event) -> int | None:
    """The traffic index an event refers to, or None."""
    return getattr(event, "vessel", None)
