"""Per-encounter COLREGs compliance of the own ship (Rules 8, 13-17) and the compliance rate (CCR).

An encounter is judged on its recorded track: samples ``t`` (s) of own position, heading and velocity and of
the target's position and heading, from the step the encounter was first classified to the step it was
released (see :class:`~usv_mj.colregs.encounter.EncounterTracker`). Course changes are measured from own
heading at the first sample (starboard positive, unwrapped over time) and only up to the sample of minimum
range (the actual CPA): resuming the route afterwards is not judged. The checks, by encounter type:

* ``head_on`` (Rule 14): no port alteration beyond ``course_tolerance_deg`` and a starboard alteration of
  at least ``min_course_change_deg`` before the CPA.
* ``crossing_give_way`` (Rules 15, 16, 8(b)): never crosses the target's heading line ahead of its bow, and an
  apparent action (starboard alteration >= ``min_course_change_deg`` or speed reduced by at least
  ``min_speed_reduction``) reached at least ``early_action_time_s`` before the CPA. Port alterations are
  not counted as action.
* ``crossing_stand_on`` (Rule 17(a)(i), (c)): course held within ``course_tolerance_deg`` or altered to
  starboard only; speed changes are allowed (Rule 17(a)(ii)).
* ``overtaken`` (Rule 17 via Rule 13): the stand-on check above.
* ``overtaking`` (Rule 13): keeps out of the way, i.e. the range never drops below
  ``overtaking_min_distance_m``.

``none`` is not applicable (``verdict == NOT_APPLICABLE``, ``passed`` False): leave such rows out of the CCR.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from typing import NamedTuple

import numpy as np

from usv_mj.colregs.config import ColregsConfig
from usv_mj.colregs.encounter import Encounter, encounter_name

#: Two-sided 95 % standard normal quantile.
Z_95 = 1.959963984540054


class Verdict(enum.IntEnum):
    """Outcome of a compliance check; every value but ``PASSED`` is a reason for failure or exclusion."""

    PASSED = 0
    NOT_APPLICABLE = 1  # no encounter, or no valid sample
    PORT_TURN = 2  # Rules 14, 17(c): altered course to port beyond the tolerance
    NO_STARBOARD_TURN = 3  # Rule 14: no apparent starboard alteration before the CPA
    CROSSED_AHEAD = 4  # Rule 15: crossed ahead of the stand-on vessel
    NO_APPARENT_ACTION = 5  # Rules 8(b), 16: no substantial course or speed change before the CPA
    LATE_ACTION = 6  # Rule 16: the apparent action came less than early_action_time_s before the CPA
    TOO_CLOSE = 7  # Rule 13: the overtaking vessel came within overtaking_min_distance_m


#: COLREGs rule(s) judged for each encounter code.
RULES_BY_ENCOUNTER = ("-", "Rule 14", "Rules 15/16", "Rule 17", "Rule 13", "Rule 17")


class ComplianceArrays(NamedTuple):
    """Batched result of :func:`evaluate_compliance`; every field has the batch shape ``(...)``."""

    passed: np.ndarray  #: bool, ``verdict == PASSED``
    verdict: np.ndarray  #: int8 codes of :class:`Verdict`
    applicable: np.ndarray  #: bool, encounter is not ``none`` and has a valid sample
    max_starboard_deg: np.ndarray  #: largest starboard alteration before the CPA (deg)
    max_port_deg: np.ndarray  #: largest port alteration before the CPA (deg, positive)
    max_speed_reduction: np.ndarray  #: largest speed reduction before the CPA (fraction)
    action_lead_s: np.ndarray  #: time from the first apparent action to the CPA (s), nan if none
    min_range: np.ndarray  #: smallest range over the encounter (m)
    crossed_ahead: np.ndarray  #: bool, own ship crossed the target's heading line ahead of its bow


@dataclasses.dataclass(frozen=True)
class ComplianceResult:
    """Compliance of one encounter, with a human-readable reason."""

    encounter: str
    passed: bool
    verdict: Verdict
    rule: str
    reason: str


def _take(a: np.ndarray, k: np.ndarray) -> np.ndarray:
    """``a[..., k]`` per batch element."""
    return np.take_along_axis(a, k[..., None], axis=-1)[..., 0]


def _crossed_ahead(own_position, target_position, target_heading, valid):
    """Whether own ship crosses the target's heading line ahead of the target's bow, shape ``(...)``."""
    d = own_position - target_position
    c, s = np.cos(target_heading), np.sin(target_heading)
    along = d[..., 0] * c + d[..., 1] * s  # ahead of the target's bow: > 0
    lateral = -d[..., 0] * s + d[..., 1] * c  # to the target's starboard: > 0
    y0, y1, x0, x1 = lateral[..., :-1], lateral[..., 1:], along[..., :-1], along[..., 1:]
    both = valid[..., :-1] & valid[..., 1:]
    cross = both & ((y0 < 0.0) != (y1 < 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.where(cross, y0 / np.where(cross, y0 - y1, 1.0), 0.0)
    x_at_cross = x0 + (x1 - x0) * frac
    return np.any(cross & (x_at_cross > 0.0), axis=-1)


def evaluate_compliance(
    encounter: np.ndarray,
    t: np.ndarray,
    own_position: np.ndarray,
    own_heading: np.ndarray,
    own_velocity: np.ndarray,
    target_position: np.ndarray,
    target_heading: np.ndarray,
    valid: np.ndarray | None = None,
    config: ColregsConfig | None = None,
) -> ComplianceArrays:
    """Batched compliance check of encounters over their recorded tracks (see the module docstring).

    Args:
        encounter: :class:`~usv_mj.colregs.encounter.Encounter` codes, shape ``(...)``.
        t: Sample times (s), shape ``(T,)`` or ``(..., T)``.
        own_position: Own ``[north, east]`` (m), shape ``(..., T, 2)``.
        own_heading: Own heading (rad, clockwise from north), shape ``(..., T)``.
        own_velocity: Own velocity over ground (m/s), shape ``(..., T, 2)``.
        target_position: Target ``[north, east]`` (m), shape ``(..., T, 2)``.
        target_heading: Target heading (rad), shape ``(..., T)``.
        valid: Which samples belong to the encounter, shape ``(..., T)``; valid samples must be contiguous
            (padding at either end may hold any finite values). All valid if omitted.
        config: Thresholds; defaults to ``ColregsConfig()``.

    Returns:
        :class:`ComplianceArrays` over the batch shape ``(...)``.
    """
    config = config or ColregsConfig()
    encounter = np.asarray(encounter)
    own_position, own_velocity = np.asarray(own_position, float), np.asarray(own_velocity, float)
    target_position = np.asarray(target_position, float)
    batch_t = np.broadcast_shapes(encounter.shape + (1,), own_position.shape[:-1], target_position.shape[:-1])
    own_heading = np.broadcast_to(np.asarray(own_heading, float), batch_t)
    target_heading = np.broadcast_to(np.asarray(target_heading, float), batch_t)
    t = np.broadcast_to(np.asarray(t, float), batch_t)
    valid = np.ones(batch_t, bool) if valid is None else np.broadcast_to(np.asarray(valid, bool), batch_t)
    n_steps = batch_t[-1]
    step = np.arange(n_steps)

    rng = np.where(valid, np.linalg.norm(target_position - own_position, axis=-1), np.inf)
    k_cpa = np.argmin(rng, axis=-1)
    k_start = np.argmax(valid, axis=-1)
    window = valid & (step <= k_cpa[..., None])

    psi0 = _take(own_heading, k_start)
    course_change = np.unwrap(np.where(valid, own_heading, psi0[..., None]), axis=-1)
    course_change = np.rad2deg(course_change - _take(course_change, k_start)[..., None])
    max_starboard = np.max(np.where(window, course_change, -np.inf), axis=-1)
    max_port = np.max(np.where(window, -course_change, -np.inf), axis=-1)

    speed = np.linalg.norm(own_velocity, axis=-1) * np.ones(batch_t)
    speed0 = _take(speed, k_start)[..., None]
    with np.errstate(invalid="ignore", divide="ignore"):
        reduction = np.where(speed0 > 1e-9, 1.0 - speed / np.where(speed0 > 1e-9, speed0, 1.0), 0.0)
    max_reduction = np.max(np.where(window, reduction, -np.inf), axis=-1)
    action = window & ((course_change >= config.min_course_change_deg)
                       | (reduction >= config.min_speed_reduction))
    has_action = np.any(action, axis=-1)
    lead = np.where(has_action, _take(t, k_cpa) - _take(t, np.argmax(action, axis=-1)), np.nan)
    crossed = _crossed_ahead(own_position, target_position, target_heading, valid)
    min_range = np.min(rng, axis=-1)

    port_turn = max_port > config.course_tolerance_deg
    stand_on = np.where(port_turn, Verdict.PORT_TURN, Verdict.PASSED)
    head_on = np.select([port_turn, max_starboard < config.min_course_change_deg],
                        [Verdict.PORT_TURN, Verdict.NO_STARBOARD_TURN], Verdict.PASSED)
    give_way = np.select([crossed, ~has_action, lead < config.early_action_time_s],
                         [Verdict.CROSSED_AHEAD, Verdict.NO_APPARENT_ACTION, Verdict.LATE_ACTION], Verdict.PASSED)
    overtaking = np.where(min_range < config.overtaking_min_distance_m, Verdict.TOO_CLOSE, Verdict.PASSED)
    applicable = (encounter != Encounter.NONE) & np.any(valid, axis=-1)
    verdict = np.select(
        [~applicable, encounter == Encounter.HEAD_ON, encounter == Encounter.CROSSING_GIVE_WAY,
         (encounter == Encounter.CROSSING_STAND_ON) | (encounter == Encounter.OVERTAKEN),
         encounter == Encounter.OVERTAKING],
        [Verdict.NOT_APPLICABLE, head_on, give_way, stand_on, overtaking],
        Verdict.NOT_APPLICABLE,
    ).astype(np.int8)
    return ComplianceArrays(verdict == Verdict.PASSED, verdict, applicable, max_starboard, max_port,
                            max_reduction, lead, min_range, crossed)


def verdict_reason(code: int, verdict: Verdict, m: ComplianceArrays, config: ColregsConfig) -> str:
    """One sentence explaining a verdict with the measured values."""
    stbd, port = float(m.max_starboard_deg), float(m.max_port_deg)
    if verdict == Verdict.NOT_APPLICABLE:
        return "no encounter or no valid sample: not judged"
    if verdict == Verdict.PORT_TURN:
        return f"altered course {port:.1f} deg to port before the CPA (tolerance {config.course_tolerance_deg:g} deg)"
    if verdict == Verdict.NO_STARBOARD_TURN:
        return (f"largest starboard alteration before the CPA was {stbd:.1f} deg "
                f"(needs >= {config.min_course_change_deg:g} deg)")
    if verdict == Verdict.CROSSED_AHEAD:
        return "crossed ahead of the stand-on vessel"
    if verdict == Verdict.NO_APPARENT_ACTION:
        return (f"no apparent action before the CPA: starboard alteration {stbd:.1f} deg "
                f"(needs >= {config.min_course_change_deg:g}), speed reduction {float(m.max_speed_reduction):.0%} "
                f"(needs >= {config.min_speed_reduction:.0%})")
    if verdict == Verdict.LATE_ACTION:
        return (f"apparent action only {float(m.action_lead_s):.1f} s before the CPA "
                f"(needs >= {config.early_action_time_s:g} s)")
    if verdict == Verdict.TOO_CLOSE:
        return (f"came within {float(m.min_range):.1f} m of the overtaken vessel "
                f"(needs >= {config.overtaking_min_distance_m:g} m)")
    if code == Encounter.OVERTAKING:
        return f"kept clear, minimum range {float(m.min_range):.1f} m"
    if code == Encounter.CROSSING_GIVE_WAY:
        return f"passed astern with apparent action {float(m.action_lead_s):.1f} s before the CPA"
    return f"compliant: starboard {max(stbd, 0.0) + 0.0:.1f} deg, port {max(port, 0.0) + 0.0:.1f} deg before the CPA"


def check_compliance(
    encounter: int | str,
    t: np.ndarray,
    own_position: np.ndarray,
    own_heading: np.ndarray,
    own_velocity: np.ndarray,
    target_position: np.ndarray,
    target_heading: np.ndarray,
    config: ColregsConfig | None = None,
) -> ComplianceResult:
    """Compliance of one encounter over its track, with the reason (Rules 13-17; see the module docstring).

    Args:
        encounter: Encounter code or name (``"head_on"``, ...).
        t: Sample times (s), shape ``(T,)``.
        own_position, own_heading, own_velocity: Own track, shapes ``(T, 2)`` (m), ``(T,)`` (rad), ``(T, 2)`` (m/s).
        target_position, target_heading: Target track, shapes ``(T, 2)`` (m) and ``(T,)`` (rad).
        config: Thresholds; defaults to ``ColregsConfig()``.
    """
    config = config or ColregsConfig()
    if isinstance(encounter, str):
        try:
            encounter = Encounter[encounter.upper()]
        except KeyError:
            raise ValueError(f"unknown encounter {encounter!r}; expected one of "
                             f"{[e.name.lower() for e in Encounter]}") from None
    code = int(encounter)
    encounter_name(code)  # validates the code
    m = evaluate_compliance(code, t, own_position, own_heading, own_velocity, target_position, target_heading,
                            config=config)
    verdict = Verdict(int(m.verdict))
    return ComplianceResult(encounter_name(code), verdict == Verdict.PASSED, verdict, RULES_BY_ENCOUNTER[code],
                            verdict_reason(code, verdict, m, config))


def wilson_interval(successes: int, trials: int) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial rate (Wilson 1927); the whole (0, 1) for no trials.

    ``(centre -/+ half)`` with ``centre = (p + z^2 / 2n) / (1 + z^2 / n)`` and
    ``half = z sqrt(p (1 - p) / n + z^2 / 4n^2) / (1 + z^2 / n)``, ``z = 1.96``.
    """
    if trials == 0:
        return 0.0, 1.0
    p, z2 = successes / trials, Z_95 * Z_95
    denom = 1.0 + z2 / trials
    centre = (p + z2 / (2 * trials)) / denom
    half = Z_95 * math.sqrt(p * (1.0 - p) / trials + z2 / (4 * trials * trials)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def colregs_compliance_rate(passed: np.ndarray) -> tuple[float, float, float]:
    """COLREGs compliance rate (CCR) with its 95 % Wilson score interval.

    ``rate = k / n`` and ``(centre -/+ half) `` with ``centre = (p + z^2 / 2n) / (1 + z^2 / n)`` and
    ``half = z sqrt(p (1 - p) / n + z^2 / 4n^2) / (1 + z^2 / n)``, ``z = 1.96`` (Wilson 1927). Unlike the
    normal interval it stays inside [0, 1] and is not degenerate at ``k = 0`` or ``k = n``.

    Args:
        passed: One bool per judged encounter, any shape (flattened).

    Returns:
        ``(rate, low, high)``; for ``n = 0`` the rate is ``nan`` and the interval is the whole ``(0.0, 1.0)``.
    """
    passed = np.asarray(passed, bool).ravel()
    n = passed.size
    if n == 0:
        return math.nan, 0.0, 1.0
    low, high = wilson_interval(int(passed.sum()), n)
    return float(passed.sum()) / n, low, high
