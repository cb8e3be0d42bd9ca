"""Behaviour archetypes of traffic vessels (paper §3.5.2, Table 4), batched over (B, V) sims and vessel slots.

Every traffic vessel has a route (a nominal course and speed), an :class:`Archetype` and an aggressiveness
probability (Table 4: Beta(2, 5), :func:`sample_aggressiveness`). Each control step
:meth:`TrafficBehavior.step` turns the states of all vessels into a desired course and speed per vessel, which
:class:`usv_mj.traffic.Autopilot` tracks. The states may be the true ones or the noisy, delayed observation.

* **compliant** (Rules 8, 13-17 towards the ego only): an :class:`~usv_mj.colregs.EncounterTracker` runs from
  each traffic vessel's point of view (own = traffic vessel, target = ego). When the encounter makes the vessel
  give way (head-on, Rule 14; crossing with the ego on its starboard side, Rule 15; overtaking, Rule 13) it
  alters course to starboard by the smallest angle in [``min_alteration_deg``, ``max_alteration_deg``] (in
  ``alteration_step_deg`` steps, so at least 30° by default: "large enough to be readily apparent", Rule 8(b))
  whose constant-velocity prediction passes the ego at ``passing_distance_m`` or more, port to port in a head-on
  and astern of the ego in a crossing (Rule 15: "avoid crossing ahead"). The alteration is re-checked every step
  and only ever grows (no succession of small alterations, Rule 8(b)); the vessel holds it, at its route speed,
  until the tracker finds the vessels past and clear (Rule 8(d)), then returns to its route course (no
  cross-track correction: it resumes the route's course on a parallel track). When stand-on (crossing with
  the ego to port, being overtaken; Rule 17(a)) it keeps its route course and speed; with
  ``stand_on_action_range_m`` > 0 it takes the action of Rule 17(b) (the largest starboard alteration, never
  to port, Rule 17(c)) once the ego is that close and still on a collision course.
* **aggressive**: at the start of every give-way encounter it violates with probability = aggressiveness
  (one draw per encounter from :mod:`usv_mj.sim.rng`, so a sim's draws do not depend on the batch size). A
  violating vessel, with ``violation="hold"``, holds its route course and speed (it fails Rules 8, 14-16:
  it behaves as if it were the stand-on vessel); with ``violation="toward"`` it turns towards the ego's
  bearing instead. Otherwise, and whenever it is stand-on, it behaves as compliant.
* **erratic**: ignores COLREGs; course and speed change at Poisson event times (mean interval
  ``erratic_mean_interval_s``, 30 s by default): the course offset from the route takes a random walk by
  ±U(15°, 60°) per event, and the speed is set to the route speed times 1 + U(-0.3, 0.3) (defaults; never
  above the top speed).
* **adversarial**: ignores COLREGs (never gives way, never slows for the ego) and, once a risk of collision with
  the ego arises, closes on it for a bounded time at its route speed, then resumes its route
  (:mod:`usv_mj.traffic.hostile`, which also runs the sudden swerve of :meth:`TrafficBehavior.swerve`).
* **pursuer**: the relentless stress-test intruder: steers onto a collision course with the ego for the whole
  episode, re-aimed every step at the intercept point of a constant-velocity prediction of the ego
  (:func:`intercept_course`) at its top (or route) speed. A faster pursuer cannot be escaped by any controller.

Traffic vessels do not give way to each other: COLREGs are played out with the ego only (each traffic
vessel's tracker sees just the ego), as the paper's scenarios concern the ego's encounters. The ego's own slot
is passed through (its current heading and surge speed) and masked out of :attr:`TrafficBehavior.traffic_mask`.
"""

from __future__ import annotations

import dataclasses
import enum

import numpy as np

from usv_mj.sim import rng
from usv_mj.colregs import ColregsConfig, Encounter, EncounterTracker, true_bearing
from usv_mj.geometry import ground_velocity, wrap_pi
from usv_mj.traffic.behavior_kernels import erratic_walk, finish_commands, give_way_alteration
from usv_mj.traffic.geometry import intercept_kernel
from usv_mj.traffic.hostile import HostileManoeuvres
from usv_mj.validation import check_choice, check_interval, check_range


class Archetype(enum.IntEnum):
    """Behaviour archetype of a traffic vessel; the values are the integer codes in arrays."""

    COMPLIANT = 0
    AGGRESSIVE = 1
    ERRATIC = 2
    ADVERSARIAL = 3
    PURSUER = 4


# The codes as plain ints: numpy compares arrays with IntEnum members through a slow object path.
_COMPLIANT, _AGGRESSIVE, _ERRATIC, _ADVERSARIAL, _PURSUER = (int(a) for a in Archetype)
_NONE = int(Encounter.NONE)
#: Lower-case names indexed by code: ``ARCHETYPE_NAMES[2] == "erratic"``.
ARCHETYPE_NAMES: tuple[str, ...] = tuple(a.name.lower() for a in Archetype)
#: Encounter codes (own = traffic vessel) in which the traffic vessel must keep out of the way of the ego.
GIVE_WAY: tuple[int, ...] = (int(Encounter.HEAD_ON), int(Encounter.CROSSING_GIVE_WAY), int(Encounter.OVERTAKING))
#: Encounter codes in which the traffic vessel is the stand-on vessel (Rule 17).
STAND_ON: tuple[int, ...] = (int(Encounter.CROSSING_STAND_ON), int(Encounter.OVERTAKEN))
VIOLATIONS = ("hold", "toward")
PURSUER_SPEEDS = ("max", "nominal")


@dataclasses.dataclass(frozen=True)
class BehaviorConfig:
    """Parameters of the archetypes (module docstring), validated on construction."""

    colregs: ColregsConfig = dataclasses.field(default_factory=ColregsConfig)
    """Encounter detection and release of the traffic vessels' trackers (Rule 7 risk, past and clear)."""
    min_alteration_deg: float = 30.0
    """Smallest starboard alteration of a give-way vessel (deg, Rule 8(b)). Allowed (0, 90]."""
    max_alteration_deg: float = 90.0
    """Largest starboard alteration (deg). Allowed [min_alteration_deg, 150]."""
    alteration_step_deg: float = 5.0
    """Resolution of the alteration search (deg). Allowed (0, 30]."""
    passing_distance_m: float = 100.0
    """Predicted CPA distance a give-way alteration must open (m); the default equals the colregs DCPA threshold,
    so the altered track no longer carries a risk of collision (Rule 7). Allowed (0, 10000]."""
    violation: str = "hold"
    """What a violating aggressive vessel does: "hold" (course and speed) or "toward" (turn to the ego)."""
    stand_on_action_range_m: float = 0.0
    """Range (m) below which a stand-on vessel still on a collision course takes Rule 17(b) action; 0 never.
    Allowed [0, 10000]."""
    erratic_mean_interval_s: float = 30.0
    """Mean time between an erratic vessel's course and speed changes (s, Poisson events). Allowed (0, 3600]."""
    erratic_course_change_deg: tuple[float, float] = (15.0, 60.0)
    """Range of the size of an erratic course change (deg), drawn uniformly, sign random. 0 <= low <= high <= 180."""
    erratic_speed_change: float = 0.3
    """An erratic speed is the route speed times 1 + U(-this, this). Allowed [0, 1)."""
    adversarial_close_s: float = 60.0
    """Longest closing of an adversarial vessel (s); it ends earlier once the closest approach has passed. The
    default is the 60 s TCPA spawning threshold of Table 4: hostile for at most one encounter. Allowed (0, 3600]."""
    adversarial_commit_s: float = 20.0
    """An adversarial vessel re-aims at the ego while its intercept is more than this ahead (s) and holds its
    heading from then on (the final approach is straight). Allowed [0, 3600]."""
    adversarial_speed_factor: float = 1.0
    """An adversarial vessel closes at its route speed times this (> 1: it speeds up instead of slowing down),
    capped at its top speed. Allowed [0.1, 3]."""
    swerve_hold_s: float = 30.0
    """Longest time a swerving vessel holds its collision heading (s); it ends earlier once the closest approach
    has passed. Allowed (0, 3600]."""
    pursuer_speed: str = "max"
    """Speed of a pursuer: "max" (its top speed) or "nominal" (its route speed)."""
    intercept_max_lead_s: float = 120.0
    """Longest prediction horizon of an intercept course (s; pursuer, adversarial, swerve); also its fallback when
    no intercept exists. Allowed (0, 3600]."""

    def __post_init__(self) -> None:
        if not isinstance(self.colregs, ColregsConfig):
            raise ValueError(f"BehaviorConfig.colregs must be a ColregsConfig, got {type(self.colregs).__name__}")
        check_range("BehaviorConfig", "min_alteration_deg", self.min_alteration_deg, 0, 90, low_open=True,
                    unit="deg")
        check_range("BehaviorConfig", "max_alteration_deg", self.max_alteration_deg, self.min_alteration_deg, 150,
                    unit="deg")
        check_range("BehaviorConfig", "alteration_step_deg", self.alteration_step_deg, 0, 30, low_open=True,
                    unit="deg")
        check_range("BehaviorConfig", "passing_distance_m", self.passing_distance_m, 0, 1e4, low_open=True,
                    unit="m")
        check_range("BehaviorConfig", "stand_on_action_range_m", self.stand_on_action_range_m, 0, 1e4, unit="m")
        check_range("BehaviorConfig", "erratic_mean_interval_s", self.erratic_mean_interval_s, 0, 3600,
                    low_open=True, unit="s")
        check_range("BehaviorConfig", "erratic_speed_change", self.erratic_speed_change, 0, 1, high_open=True)
        for name in ("adversarial_close_s", "swerve_hold_s", "intercept_max_lead_s"):
            check_range("BehaviorConfig", name, getattr(self, name), 0, 3600, low_open=True, unit="s")
        check_range("BehaviorConfig", "adversarial_speed_factor", self.adversarial_speed_factor, 0.1, 3.0)
        check_range("BehaviorConfig", "adversarial_commit_s", self.adversarial_commit_s, 0, 3600, unit="s")
        check_interval("BehaviorConfig", "erratic_course_change_deg", self.erratic_course_change_deg, 0.0, 180.0,
                       unit="deg")
        for name, allowed in (("violation", VIOLATIONS), ("pursuer_speed", PURSUER_SPEEDS)):
            check_choice("BehaviorConfig", name, getattr(self, name), allowed)

    @property
    def alterations(self) -> np.ndarray:
        """Candidate starboard alterations (rad), ascending, ``max_alteration_deg`` included."""
        count = int(np.floor((self.max_alteration_deg - self.min_alteration_deg) / self.alteration_step_deg + 1e-9))
        degrees = self.min_alteration_deg + self.alteration_step_deg * np.arange(count + 1)
        return np.deg2rad(np.unique(np.append(degrees, self.max_alteration_deg)))


def sample_aggressiveness(seed: int, sim_ids, num_vessels: int, episode=0, a: int = 2, b: int = 5) -> np.ndarray:
    """Aggressiveness probabilities ~ Beta(a, b) (Table 4: Beta(2, 5)), (len(sim_ids), num_vessels).

    Exact for integer a, b: the a-th smallest of a + b - 1 uniforms is Beta(a, b) distributed (order
    statistics); the uniforms come from :mod:`usv_mj.sim.rng`, so a sim's draws do not depend on the batch.
    """
    if not (isinstance(a, int) and isinstance(b, int) and a >= 1 and b >= 1):
        raise ValueError(f"sample_aggressiveness: a = {a!r} and b = {b!r} must be positive integers")
    key = rng.stream_key(seed, "traffic.aggressiveness")
    u = rng.uniform(key, np.asarray(sim_ids), episode, (num_vessels, a + b - 1))
    return np.sort(u, axis=-1)[..., a - 1]


def _is_any(codes: np.ndarray, options: tuple[int, ...]) -> np.ndarray:
    """``np.isin`` for a handful of small integer codes, without its sorting overhead."""
    result = codes == options[0]
    for option in options[1:]:
        result |= codes == option
    return result


def _batch(name: str, value, shape: tuple[int, int], dtype=float) -> np.ndarray:
    array = np.asarray(value)
    try:
        array = np.broadcast_to(array, shape)
    except ValueError:
        raise ValueError(f"TrafficBehavior: {name} has shape {array.shape}, expected (B, V) = {shape} "
                         f"or (V,) = {shape[1:]}") from None
    if not np.isfinite(array.astype(float)).all():
        raise ValueError(f"TrafficBehavior: {name} contains NaN or inf")
    return array.astype(dtype)


class TrafficBehavior:
    """Batched desired course and speed of every traffic vessel (module docstring).

    Args:
        archetype: :class:`Archetype` codes, (B, V) or (V,); the ego slot's entry is ignored.
        aggressiveness: Probability in [0, 1] that an aggressive vessel violates a give-way encounter, (B, V).
        course: Route course of each vessel (rad, clockwise from north), (B, V).
        speed: Route speed (m/s), (B, V), >= 0.
        max_speed: Top speed u_max (m/s), (B, V) (:func:`usv_mj.traffic.hull_max_speed`); its shape fixes (B, V).
        config: Archetype parameters; defaults to ``BehaviorConfig()``.
        seed: Seed of the aggressive and erratic draws.
        sim_ids: Global index of each sim for the random draws (default 0..B-1), like ``World(sim_ids=...)``.
        control_dt: Interval between calls of :meth:`step` (s).
        ego_index: The ego's vessel slot.

    Attributes:
        encounter: Latched encounter code of each traffic vessel with the ego, from its own view, (B, V) int8;
            tracked while any vessel of the batch is compliant or aggressive (the others do not need it).
        alteration: Starboard alteration in force (rad), (B, V).
        violating: Whether an aggressive vessel violates its current encounter, (B, V).
        course_offset, speed_factor: An erratic vessel's offset from its route course (rad) and speed factor.
    """

    def __init__(self, archetype, aggressiveness, course, speed, max_speed, config: BehaviorConfig | None = None,
                 seed: int = 0, sim_ids=None, control_dt: float = 0.1, ego_index: int = 0):
        max_speed = np.asarray(max_speed, float)
        if max_speed.ndim != 2 or not (np.isfinite(max_speed).all() and (max_speed > 0).all()):
            raise ValueError(f"TrafficBehavior: max_speed must be a (B, V) array of finite values > 0, got shape "
                             f"{max_speed.shape}")
        self.shape = shape = max_speed.shape
        num_sims, num_vessels = shape
        if not (isinstance(ego_index, int | np.integer) and 0 <= ego_index < num_vessels):
            raise ValueError(f"TrafficBehavior: ego_index = {ego_index!r} must be a vessel slot in [0, {num_vessels})")
        check_range("TrafficBehavior", "control_dt", control_dt, 0, 10, low_open=True, unit="s")
        self.config = config or BehaviorConfig()
        self.control_dt, self.ego_index, self.seed = float(control_dt), int(ego_index), seed
        self.sim_ids = np.arange(num_sims) if sim_ids is None else np.asarray(sim_ids, dtype=np.int64)
        if self.sim_ids.shape != (num_sims,) or (self.sim_ids < 0).any():
            raise ValueError(f"TrafficBehavior: sim_ids must be {num_sims} non-negative integers, got {sim_ids!r}")
        self._aggressive_key = rng.stream_key(seed, "traffic.aggressive")
        self._erratic_key = rng.stream_key(seed, "traffic.erratic")
        self.traffic_mask = np.ones(shape, bool)
        """Which slots are traffic (all but the ego), (B, V)."""
        self.traffic_mask[:, self.ego_index] = False
        self.max_speed = max_speed.copy()
        self.archetype = np.zeros(shape, np.int8)
        self.aggressiveness, self.course, self.speed = np.zeros(shape), np.zeros(shape), np.zeros(shape)
        self.encounter = np.zeros(shape, np.int8)
        self.alteration, self.course_offset = np.zeros(shape), np.zeros(shape)
        self.violating, self.speed_factor = np.zeros(shape, bool), np.ones(shape)
        self.episode = np.zeros(num_sims, np.int64)
        self._steps = np.zeros(num_sims, np.int64)
        self._tracker = EncounterTracker(num_sims, num_vessels, self.config.colregs)  # own: each slot, target: ego
        self.hostile = HostileManoeuvres(shape, self.config, self.control_dt, self.ego_index)
        """The adversarial closings and sudden swerves (:mod:`usv_mj.traffic.hostile`)."""
        self.set_route(archetype=archetype, aggressiveness=aggressiveness, course=course, speed=speed)

    def set_route(self, ids=None, archetype=None, aggressiveness=None, course=None, speed=None,
                  max_speed=None) -> None:
        """Set the archetypes, aggressiveness, route course and speed or top speed of sims ``ids`` (default all).

        Each argument is an (n, V) or (V,) array, or None to keep the current values. New archetypes also
        clear the sims' encounters (the trackers start afresh).
        """
        rows = np.arange(self.shape[0]) if ids is None else np.asarray(ids, dtype=np.int64).reshape(-1)
        shape = (len(rows), self.shape[1])
        if archetype is not None:
            codes = _batch("archetype", archetype, shape, np.int64)
            if not np.isin(codes, [int(a) for a in Archetype]).all():
                raise ValueError(f"TrafficBehavior: archetype codes must be in {dict(enumerate(ARCHETYPE_NAMES))}, "
                                 f"got {np.unique(codes).tolist()}")
            self.archetype[rows] = codes
            self._forget_encounters(rows)
        for name, value, low, high in (("aggressiveness", aggressiveness, 0.0, 1.0), ("speed", speed, 0.0, np.inf),
                                       ("max_speed", max_speed, 1e-9, np.inf), ("course", course, -np.inf, np.inf)):
            if value is None:
                continue
            array = _batch(name, value, shape)
            if (array < low).any() or (array > high).any():
                raise ValueError(f"TrafficBehavior: {name} must be in [{low:g}, {high:g}], got range "
                                 f"[{array.min():g}, {array.max():g}]")
            getattr(self, name)[rows] = wrap_pi(array) if name == "course" else array

    def reset(self, ids=None, **route) -> None:
        """Start a new episode in sims ``ids`` (default all): forget encounters and erratic state.

        Keyword arguments go to :meth:`set_route`. The episode counter advances, so the random draws of the
        new episode differ from the last one's (and depend only on seed, sim id, episode and step).
        """
        rows = np.arange(self.shape[0]) if ids is None else np.asarray(ids, dtype=np.int64).reshape(-1)
        self.set_route(rows, **route)
        self.episode[rows] += 1
        self._steps[rows] = 0
        self.course_offset[rows], self.speed_factor[rows] = 0.0, 1.0
        self._forget_encounters(rows)
        self.hostile.reset(rows)

    def swerve(self, mask, speed) -> None:
        """Sudden swerve (:class:`~usv_mj.scenarios.events.SuddenSwerve`) of the slots ``mask`` (B, V) at ``speed``
        (m/s, (B, V)): from the next :meth:`step` on, the collision heading of that moment, held for at most
        ``config.swerve_hold_s`` or until the closest approach has passed; then the route again."""
        self.hostile.swerve(np.asarray(mask, bool) & self.traffic_mask, speed)

    def _forget_encounters(self, rows: np.ndarray) -> None:
        """Clear the encounters, alterations and violations of sims ``rows`` (new episode or new archetypes)."""
        self.encounter[rows], self.alteration[rows], self.violating[rows] = 0, 0.0, False
        env_mask = np.zeros(self.shape[0], bool)
        env_mask[rows] = True
        self._tracker.reset(env_mask)

    @property
    def range_to_ego(self) -> np.ndarray:
        """Range (m) of each vessel to the ego at the last :meth:`step`, (B, V) (inf for the ego slot)."""
        return np.where(self.traffic_mask, self._tracker.range, np.inf)

    def _counter(self) -> np.ndarray:
        return (self.episode.astype(np.uint64) << np.uint64(32)) + self._steps.astype(np.uint64)

    def step(self, eta: np.ndarray, nu: np.ndarray, velocity: np.ndarray | None = None
             ) -> tuple[np.ndarray, np.ndarray]:
        """One control step: desired course (rad) and speed (m/s) of every vessel, each (B, V).

        Args:
            eta: Poses [north, east, ψ] of all vessels (m, m, rad), (B, V, 3), true or observed.
            nu: Body velocities [u, v, r] (FRD), (B, V, 3).
            velocity: Their velocities over ground [v_north, v_east] (m/s), (B, V, 2), where already known (e.g.
                ``World.ground_velocity()`` for the true state); by default :func:`ground_velocity` of eta and nu.
        """
        eta, nu = np.ascontiguousarray(eta, float), np.asarray(nu, float)
        if eta.shape != (*self.shape, 3) or nu.shape != (*self.shape, 3):
            raise ValueError(f"TrafficBehavior.step: eta and nu must have shape {(*self.shape, 3)}, got "
                             f"{eta.shape} and {nu.shape}")
        velocity = ground_velocity(eta, nu) if velocity is None else np.ascontiguousarray(velocity, float)
        if velocity.shape != (*self.shape, 2):
            raise ValueError(f"TrafficBehavior.step: velocity must have shape {(*self.shape, 2)}, got "
                             f"{velocity.shape}")
        archetype = np.where(self.traffic_mask, self.archetype, -1)  # the ego's entry is ignored
        course, speed = self.course.copy(), self.speed.copy()
        if ((archetype == _COMPLIANT) | (archetype == _AGGRESSIVE)).any():
            encounter = self._update_encounters(eta, velocity)
            course, speed = self._compliant(eta, velocity, encounter)
        erratic = archetype == _ERRATIC
        if erratic.any():
            self._erratic(erratic, course, speed)
        pursuer = archetype == _PURSUER
        if pursuer.any():  # intercept_course, computed for the pursuer slots only
            pursuit = self.max_speed if self.config.pursuer_speed == "max" else self.speed
            ego = self.ego_index
            intercept_kernel(eta, pursuit, np.ascontiguousarray(eta[:, ego, :2]),
                             np.ascontiguousarray(velocity[:, ego]), float(self.config.intercept_max_lead_s),
                             pursuer, course)
            np.copyto(speed, pursuit, where=pursuer)
        self.hostile.apply(archetype == _ADVERSARIAL, pursuer, eta, velocity, self.speed, self.max_speed, course,
                           speed)
        self._steps += 1
        finish_commands(self.traffic_mask, eta, np.ascontiguousarray(nu), self.max_speed, course, speed)
        return course, speed

    def _update_encounters(self, eta, velocity) -> np.ndarray:
        """Advance the trackers (own = each vessel, target = the ego) and the aggressive draws; the new codes."""
        ego, previous = self.ego_index, self.encounter
        target = slice(ego, ego + 1)  # (B, 1, ...): the ego, against every slot
        encounter = self._tracker.update(eta[..., :2], eta[..., 2], velocity, eta[:, target, :2], eta[:, target, 2],
                                         velocity[:, target], valid=self.traffic_mask)
        give_way = _is_any(encounter, GIVE_WAY)
        started = give_way & (previous == _NONE)
        aggressive = self.archetype == _AGGRESSIVE
        if (started & aggressive).any():
            draw = rng.uniform(self._aggressive_key, self.sim_ids, self._counter(), (self.shape[1],))
            self.violating = np.where(started, aggressive & (draw < self.aggressiveness), self.violating)
        self.violating &= give_way
        self.encounter = encounter
        return encounter

    def _compliant(self, eta, velocity, encounter) -> tuple[np.ndarray, np.ndarray]:
        """Course and speed of the compliant (and aggressive) archetypes (module docstring).

        A give-way vessel alters to starboard by the smallest candidate of ``config.alterations`` whose
        constant-velocity CPA passes the ego as the rules require, never less than before
        (:func:`~usv_mj.traffic.behavior_kernels.give_way_alteration`).
        """
        config = self.config
        give_way = _is_any(encounter, GIVE_WAY) & ~self.violating
        alteration = np.empty(self.shape)
        give_way_alteration(eta, velocity, self.ego_index, encounter, self.course, self.speed, give_way,
                            self.alteration, self._alterations(), float(config.passing_distance_m), alteration)
        if config.stand_on_action_range_m > 0.0:
            tracker = self._tracker
            late = (_is_any(encounter, STAND_ON) & (tracker.range < config.stand_on_action_range_m)
                    & (tracker.dcpa < config.passing_distance_m) & (tracker.tcpa > 0.0))
            held = _is_any(encounter, STAND_ON) & (self.alteration > 0.0)  # Rule 17(b) action, once taken
            alteration = np.where(late | held, np.deg2rad(config.max_alteration_deg), alteration)
        self.alteration = alteration
        course = self.course + alteration
        if config.violation == "toward":
            ego = self.ego_index
            course = np.where(self.violating, true_bearing(eta[..., :2], eta[:, ego:ego + 1, :2]), course)
        return course, self.speed.copy()

    def _alterations(self) -> np.ndarray:
        """``config.alterations`` (rad), computed once per config."""
        if getattr(self, "_alterations_of", None) is not self.config:
            self._alterations_of, self._alteration_candidates = self.config, self.config.alterations
        return self._alteration_candidates

    def _erratic(self, erratic: np.ndarray, course: np.ndarray, speed: np.ndarray) -> None:
        """Advance the erratic random walk one step; write the erratic slots' course and speed (B, V) in place."""
        config = self.config
        draw = rng.uniform(self._erratic_key, self.sim_ids, self._counter(), (self.shape[1], 4))
        erratic_walk(draw, float(-np.expm1(-self.control_dt / config.erratic_mean_interval_s)),
                     *np.deg2rad(config.erratic_course_change_deg), float(config.erratic_speed_change), self.course,
                     self.speed, self.max_speed, self.course_offset, self.speed_factor, erratic, course, speed)
