"""Was a collision avoidable at all? A reachability check over the ego's backup manoeuvres (pursuit stress test).

A relentless pursuer (:attr:`~usv_mj.traffic.Archetype.PURSUER`: re-aimed at the ego at its top speed all
episode) that is faster than the ego cannot be escaped by any controller, so a collision rate against pursuers
measures speed as much as safety. :func:`avoidability` tells the two apart per scenario: it replays the scenario
with only its hostile vessels (their own policy, the same physics, map, obstacles and current events) and lets the
ego fly each of a set of open-loop and simple feedback backup manoeuvres at its actuator limits from t = 0:

* ``hold``: full speed on the start heading (heading autopilot of :class:`~usv_mj.traffic.Autopilot`);
* ``flee``: full speed on the bearing away from the nearest hostile vessel, re-evaluated every step;
* ``port``, ``starboard``: full rudder (differential thrust ``delta = -1 / +1``) at full ahead, a turning circle;
* ``astern``: full astern (``tau = -1``), the crash stop;
* ``orbit_port``, ``orbit_starboard``: full speed around the largest circle on the chart (radius
  ``orbit_fraction`` of half the map's smaller side, about the map's centre), anticlockwise or clockwise, steered
  by the circle's guidance field (course = tangent + ``atan((rho - R) / L)`` towards it, L = ``orbit_lookahead_m``):
  one way a faster ego outlasts a slower pursuer without leaving the chart;
* ``evade``: full speed on the best of the headings (every ``evade_step_deg``) within ``evade_turn_deg`` of the
  current one (a bounded turn keeps the hull at speed), re-chosen every step by a one-step look-ahead:
  the own ship straight on the heading for ``evade_lookahead_s``, each hostile vessel straight at its speed
  towards that point; the heading whose predicted position stays ``evade_margin_m`` inside the chart and is
  farthest from the nearest hostile vessel's predicted position; ``evade_sharp``: the same over every heading
  (+- 180 deg: sharper turns, at the cost of the speed a hull loses in them).

A backup *escapes* when it lasts the horizon (by default the task's time limit, i.e. the whole episode) without a
collision (with a hostile vessel, an obstacle or land) and without leaving the map (the task's out-of-bounds
rule), or reaches the goal. The scenario is **avoidable** when one of them escapes. The backups sample the ego's
reachable set at its actuator limits (the construction of backup-set safety, Gurriet et al. 2020, "Scalable
safety-critical control of robotic systems", IEEE Access): "avoidable" is a proof (a manoeuvre exists),
"unavoidable" means none of the sampled manoeuvres escapes. A scenario without hostile vessels is avoidable.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from usv_mj.colregs.compliance import wilson_interval
from usv_mj.scenarios import ScenarioSpec, generate
from usv_mj.scenarios.events import event_vessel
from usv_mj.tasks import task_config
from usv_mj.tasks.core import MaritimeEnv
from usv_mj.traffic import Autopilot, hull_max_speed
from usv_mj.validation import check_range

BACKUPS = ("hold", "flee", "port", "starboard", "astern", "orbit_port", "orbit_starboard", "evade", "evade_sharp")
_STEERED = ("hold", "flee", "orbit_port", "orbit_starboard", "evade", "evade_sharp")
#: Constant actions [delta, tau] of the open-loop backups.
_CONSTANT = {"port": (-1.0, 1.0), "starboard": (1.0, 1.0), "astern": (0.0, -1.0)}
_ESCAPED = ("timeout", "success")


@dataclasses.dataclass(frozen=True)
class AvoidabilityConfig:
    """Settings of :func:`avoidability`, validated on construction."""

    backups: tuple[str, ...] = BACKUPS
    """Backup manoeuvres to try (module docstring), a non-empty subset of :data:`BACKUPS`."""
    hostile: tuple[str, ...] = ("pursuer",)
    """Traffic behaviours that count as hostile and are kept in the replay."""
    horizon_s: float | None = None
    """How long a backup must last (s); None: the task's time limit. Allowed (0, 1e5]."""
    orbit_fraction: float = 0.9
    """Radius of the orbit backups over half the map's smaller side. Allowed (0, 1]."""
    orbit_lookahead_m: float = 50.0
    """Length scale L of the orbit guidance (m). Allowed (0, 1e4]."""
    evade_step_deg: float = 10.0
    """Spacing of the evade backups' candidate headings (deg). Allowed (0, 90]."""
    evade_turn_deg: float = 60.0
    """Widest turn the evade backup considers per step (deg). Allowed (0, 180]."""
    evade_lookahead_s: float = 20.0
    """Look-ahead of the evade backup (s). Allowed (0, 600]."""
    evade_margin_m: float = 50.0
    """Distance the evade backup's predicted position keeps inside the chart (m). Allowed [0, 1e4]."""
    batch: int = 40
    """Scenarios replayed together (times ``len(backups)`` sims). Allowed [1, 1000]."""

    def __post_init__(self) -> None:
        if not self.backups or len(set(self.backups)) != len(self.backups) or set(self.backups) - set(BACKUPS):
            raise ValueError(f"AvoidabilityConfig.backups must be distinct names from {BACKUPS}, got {self.backups!r}")
        if not self.hostile:
            raise ValueError("AvoidabilityConfig.hostile must name at least one behaviour")
        if self.horizon_s is not None and not (isinstance(self.horizon_s, int | float) and 0 < self.horizon_s <= 1e5):
            raise ValueError(f"AvoidabilityConfig.horizon_s must be None or in (0, 1e5] s, got {self.horizon_s!r}")
        check_range("AvoidabilityConfig", "orbit_fraction", self.orbit_fraction, 0, 1, low_open=True)
        check_range("AvoidabilityConfig", "orbit_lookahead_m", self.orbit_lookahead_m, 0, 1e4, low_open=True, unit="m")
        check_range("AvoidabilityConfig", "evade_step_deg", self.evade_step_deg, 0, 90, low_open=True, unit="deg")
        check_range("AvoidabilityConfig", "evade_turn_deg", self.evade_turn_deg, 0, 180, low_open=True, unit="deg")
        check_range("AvoidabilityConfig", "evade_lookahead_s", self.evade_lookahead_s, 0, 600, low_open=True, unit="s")
        check_range("AvoidabilityConfig", "evade_margin_m", self.evade_margin_m, 0, 1e4, unit="m")
        if not (isinstance(self.batch, int) and 1 <= self.batch <= 1000):
            raise ValueError(f"AvoidabilityConfig.batch must be an integer in [1, 1000], got {self.batch!r}")


@dataclasses.dataclass(frozen=True)
class Avoidability:
    """The verdict on one scenario."""

    avoidable: bool
    hostile: int
    """Number of hostile vessels."""
    outcomes: dict[str, str]
    """Outcome of each backup ("timeout" or "success": escaped; "collision", "out_of_bounds"); empty without
    hostile vessels."""

    @property
    def escapes(self) -> tuple[str, ...]:
        return tuple(name for name, outcome in self.outcomes.items() if outcome in _ESCAPED)


def hostile_only(scenario: ScenarioSpec, hostile: Sequence[str]) -> ScenarioSpec | None:
    """The scenario with only its hostile traffic (events on other vessels dropped, the rest re-indexed), or None."""
    keep = [i for i, vessel in enumerate(scenario.traffic) if vessel.behaviour in hostile]
    if not keep:
        return None
    index = {old: new for new, old in enumerate(keep)}
    events = []
    for event in scenario.events:
        vessel = event_vessel(event)
        if vessel is None:
            events.append(event)
        elif vessel in index:
            events.append(dataclasses.replace(event, vessel=index[vessel]))
    return dataclasses.replace(scenario, traffic=tuple(scenario.traffic[i] for i in keep), events=tuple(events))


def avoidability(scenarios: Sequence[ScenarioSpec], task: str, config: AvoidabilityConfig | None = None,
                 seed: int = 0) -> list[Avoidability]:
    """The verdict on each scenario of ``task`` (module docstring), in order."""
    config = config or AvoidabilityConfig()
    reduced = [hostile_only(s, config.hostile) for s in scenarios]
    results: list[Avoidability | None] = [None if r is not None else Avoidability(True, 0, {}) for r in reduced]
    todo = [k for k, r in enumerate(reduced) if r is not None]
    for start in range(0, len(todo), config.batch):
        chunk = todo[start:start + config.batch]
        outcomes = _replay([reduced[k] for k in chunk], task, config, seed)
        for k, outcome in zip(chunk, outcomes):
            escaped = any(o in _ESCAPED for o in outcome.values())
            results[k] = Avoidability(escaped, len(reduced[k].traffic), outcome)
    return results  # type: ignore[return-value]


def _replay(scenarios: list[ScenarioSpec], task: str, config: AvoidabilityConfig, seed: int) -> list[dict]:
    """Every backup against every scenario, one sim each (sim ``k * n_backups + j``: scenario k, backup j)."""
    backups, nb = config.backups, len(config.backups)
    overrides = {"max_traffic": max(len(s.traffic) for s in scenarios)}
    if config.horizon_s is not None:
        overrides["time_limit_s"] = float(config.horizon_s)
    sims = [s for s in scenarios for _ in backups]
    env = MaritimeEnv(task_config(task, **overrides), num_envs=len(sims), seed=seed, scenarios=sims,
                      auto_reset=False)
    autopilot = Autopilot.from_world(env.world)
    mask = np.zeros((env.num_envs, env.num_vessels), bool)
    mask[:, 0] = True
    names = np.array(backups * len(scenarios))
    constant = np.array([_CONSTANT.get(name, (0.0, 0.0)) for name in names])
    steered, flee = np.isin(names, _STEERED), names == "flee"
    orbit = np.where(names == "orbit_port", -1.0, np.where(names == "orbit_starboard", 1.0, 0.0))
    centre = 0.5 * env.scene.map_size
    radius = config.orbit_fraction * centre.min(axis=1)
    start_heading = env.world.eta()[:, 0, 2].copy()
    top = hull_max_speed(env.world.hull)
    outcome = [""] * env.num_envs
    while not all(outcome):
        eta, nu = env.world.eta(), env.world.nu()
        action = constant.copy()
        if steered.any():
            course = np.repeat(start_heading[:, None], env.num_vessels, 1)
            if flee.any():
                offset = eta[:, :1, :2] - eta[:, 1:, :2]  # from each hostile vessel to the ego
                distance = np.where(env.scene.active[:, 1:], np.linalg.norm(offset, axis=-1), np.inf)
                away = offset[np.arange(env.num_envs), np.argmin(distance, axis=1)]
                course[:, 0] = np.where(flee, np.arctan2(away[:, 1], away[:, 0]), course[:, 0])
            if orbit.any():  # clockwise (+1) or anticlockwise (-1) seen from above, north up
                rel = eta[:, 0, :2] - centre
                bearing, rho = np.arctan2(rel[:, 1], rel[:, 0]), np.linalg.norm(rel, axis=-1)
                chi = bearing + orbit * (0.5 * np.pi + np.arctan((rho - radius) / config.orbit_lookahead_m))
                course[:, 0] = np.where(orbit != 0.0, chi, course[:, 0])
            for name, turn in (("evade", config.evade_turn_deg), ("evade_sharp", 180.0)):
                if (names == name).any():
                    chi = _evade_course(eta, env.world.ground_velocity(), env.scene, top[:, 0], turn, config)
                    course[:, 0] = np.where(names == name, chi, course[:, 0])
            command = autopilot(eta, nu, course, top, active=mask)[:, 0]
            action = np.where(steered[:, None], command, action)
        result = env.step(action)
        for info in result.episodes:
            outcome[info["env"]] = outcome[info["env"]] or info["outcome"]
    return [{b: outcome[k * nb + j] for j, b in enumerate(backups)} for k in range(len(scenarios))]


def _evade_course(eta: np.ndarray, velocity: np.ndarray, scene, top: np.ndarray, max_turn_deg: float,
                  config: AvoidabilityConfig) -> np.ndarray:
    """The evade backup's course (rad) of every sim (module docstring), turning at most ``max_turn_deg``, (B,)."""
    count = int(np.ceil(max_turn_deg / config.evade_step_deg - 1e-9))
    turn = np.deg2rad(np.linspace(-max_turn_deg, max_turn_deg, 2 * count + 1))
    headings = eta[:, 0, 2:3] + turn  # (B, K): within evade_turn_deg of the current heading
    T = config.evade_lookahead_s
    own = eta[:, None, 0, :2] + (top * T)[:, None, None] * np.stack([np.cos(headings), np.sin(headings)], -1)
    hostile = eta[:, None, 1:, :2]  # (B, 1, V-1, 2) against (B, K, 1, 2)
    toward = own[:, :, None] - hostile
    gap = np.linalg.norm(toward, axis=-1)
    reach = np.linalg.norm(velocity[:, None, 1:], axis=-1) * T
    clearance = np.where(scene.active[:, None, 1:], np.maximum(gap - reach, 0.0), np.inf).min(axis=-1)  # (B, K)
    margin = config.evade_margin_m
    on_chart = ((own >= margin) & (own <= scene.map_size[:, None] - margin)).all(-1)
    score = np.where(on_chart, clearance, -np.inf)
    score = np.where(on_chart.any(1, keepdims=True), score, clearance)
    return np.take_along_axis(headings, np.argmax(score, axis=1)[:, None], axis=1)[:, 0]


def episode_avoidability(episodes: Sequence[dict], task: str, config: AvoidabilityConfig | None = None) -> dict:
    """:func:`avoidability_summary` of finished episodes (metrics rows of :class:`~usv_mj.tasks.core.MaritimeEnv`:
    each names its scenario by ``distribution``, ``scenario_index`` and ``scenario_seed``), with each episode's
    verdict under ``"episodes"``."""
    scenarios = [generate(e["distribution"], e["scenario_index"], e["scenario_seed"]) for e in episodes]
    verdicts = avoidability(scenarios, task, config)
    summary = avoidability_summary([e["collision"] for e in episodes], verdicts)
    summary["episodes"] = [{"episode": e.get("episode"), "avoidable": v.avoidable, "hostile": v.hostile,
                            "escapes": list(v.escapes)} for e, v in zip(episodes, verdicts)]
    return summary


def avoidability_summary(collided: Sequence[bool], verdicts: Sequence[Avoidability]) -> dict:
    """Collision rate split into avoidable and unavoidable episodes, with 95 % Wilson intervals.

    Args:
        collided: Whether each episode ended in a collision.
        verdicts: :func:`avoidability` of each episode's scenario.
    """
    if len(collided) != len(verdicts):
        raise ValueError(f"avoidability_summary: {len(collided)} episodes but {len(verdicts)} verdicts")
    collided, avoidable = np.asarray(collided, bool), np.array([v.avoidable for v in verdicts], bool)
    out = {"avoidable_episodes": int(avoidable.sum()), "unavoidable_episodes": int((~avoidable).sum())}
    for name, subset in (("avoidable", avoidable), ("unavoidable", ~avoidable)):
        n, hits = int(subset.sum()), int((collided & subset).sum())
        out[f"collisions_{name}"] = hits
        out[f"collision_rate_{name}"] = hits / n if n else None
        out[f"collision_rate_{name}_ci95"] = list(wilson_interval(hits, n))
    return out
