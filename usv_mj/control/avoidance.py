"""COLREGs-constrained velocity-obstacle evaluation of candidate (course, speed) pairs, batched over B sims.

A candidate velocity of the ego lies in the velocity obstacle of a vessel when, both holding their velocities,
the closest point of approach comes nearer than a safety distance within a horizon (Fiorini & Shiller 1998,
"Motion planning in dynamic environments using velocity obstacles", IJRR 17(7); the CPA form of Kuwata et al.
2014, "Safe maritime autonomous navigation with COLREGS, using velocity obstacles", IEEE JOE 39(1)). Two changes
make it fit a 16 m hull that turns at about 6 deg/s:

* **Turn phase.** Each candidate is rolled out for ``maneuver_time_s``: the course turns towards the candidate
  course at a constant rate and the speed follows a first-order lag (sampled every ``rollout_dt_s``); the
  distances to every vessel (extrapolated at constant velocity) are sampled along it. From the end of the turn
  the CPA is analytic (:func:`usv_mj.colregs.cpa`), clipped to the horizon. Slow candidates drift sideways with
  the estimated current. The LOS candidate instead keeps following its guidance (:func:`follow_guidance`), so
  that its prediction bends with the path.
* **Chart.** The same track, extended straight to ``static_horizon_s`` but at least ``static_reach_lengths``
  ahead (a stopped vessel must still leave room to get under way), is checked against each sim's
  :class:`~usv_mj.control.guidance.ClearanceMap`. Safety is the worst violation, not the sum
  (:func:`safety_cost`): many predicted conflicts with vessels that may still give way must not outweigh one
  certain grounding.

COLREGs enter as preferences (costs) per target, from the ego's latched encounter (Kuwata et al. §III-B):
head-on (Rule 14) and crossing give-way (Rules 15, 16) need a starboard alteration of ``min_alteration_deg`` from
the course at the onset (a give-way vessel may slow down instead), no port alteration, a port-to-port pass
(head-on) and no crossing ahead of the target (give-way); crossing stand-on and being overtaken (Rule 17) hold
course and speed, never alter to port, and leave the risk to the give-way vessel until the held course would
bring any vessel within the safety distance in ``stand_on_danger_s`` (Rule 17(b), or another vessel's encounter
asks for action); overtaking (Rule 13) keeps at least ``overtaking_factor`` times the compliance check's distance (at most d_safe plus a turning radius).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from usv_mj.colregs import Encounter
from usv_mj.control.config import BaselineConfig
from usv_mj.control.kernels import (
    rollout_kernel,
    static_clearance_kernel,
    vessel_cost_kernel,
    vessel_geometry_kernel,
)
from usv_mj.geometry import wrap_pi


@dataclasses.dataclass
class Rollout:
    """The turn phase of each candidate: sample times (n,) s, positions (B, K, n, 2) m, the velocity over ground
    (B, K, 2) m/s and position (B, K, 2) at its end, and the unit vector of the candidate course (B, K, 2)."""

    times: np.ndarray
    positions: np.ndarray
    end_velocity: np.ndarray
    end_position: np.ndarray
    direction: np.ndarray
    follow: tuple[int, np.ndarray] | None = None
    """(candidate index, (B, m, 2) positions): that candidate keeps following its guidance after the turn phase
    (:func:`follow_guidance`) instead of holding its course."""


def rollout(position: np.ndarray, course: np.ndarray, speed: np.ndarray, candidate_course: np.ndarray,
            candidate_speed: np.ndarray, turn_rate: np.ndarray, time_constant: np.ndarray, turn_lag: np.ndarray,
            drift: np.ndarray, config: BaselineConfig) -> Rollout:
    """Turn phase of candidates (B, K) from the ego's ``position`` (B, 2), course (rad) and speed (m/s) (B,).

    ``turn_rate`` (rad/s), ``time_constant`` (s) and ``turn_lag`` (s) are per sim, (B,), from the hull
    (:func:`usv_mj.control.dynamics.hull_figures`): the course turns at ``turn_rate`` from ``turn_lag`` on and the
    speed follows a first-order lag; ``drift`` (B, K, 2) m/s is the velocity the current adds to each candidate's
    over the ground (it builds up with the same time constant).
    """
    times = rollout_times(config)
    b, k = candidate_course.shape
    positions, end_velocity, direction = np.empty((b, k, len(times), 2)), np.empty((b, k, 2)), np.empty((b, k, 2))
    rollout_kernel(*_contiguous(position, course, speed, candidate_course, candidate_speed, turn_rate, time_constant,
                                turn_lag, drift), times, positions, end_velocity, direction)
    return Rollout(times, positions, end_velocity, positions[:, :, -1], direction)


def rollout_times(config: BaselineConfig) -> np.ndarray:
    """Sample times (s) of the turn phase: ``maneuver_time_s`` in steps of about ``rollout_dt_s``, from dt."""
    n = max(1, int(round(config.maneuver_time_s / config.rollout_dt_s)))
    return config.maneuver_time_s / n * np.arange(1, n + 1)


def _contiguous(*arrays: np.ndarray) -> list[np.ndarray]:
    """C-contiguous float64 copies (where needed) of kernel inputs."""
    return [np.ascontiguousarray(a, dtype=float) for a in arrays]


def chart_samples(config: BaselineConfig) -> int:
    """Samples of the straight part of the chart check (:func:`static_clearance`)."""
    rest = max(config.static_horizon_s - config.maneuver_time_s, 0.0)
    return max(2, int(np.ceil(rest / config.static_sample_s)))


def follow_guidance(track: Rollout, index: int, position: np.ndarray, course: np.ndarray, speed: np.ndarray,
                    target_speed: np.ndarray, guidance, turn_rate: np.ndarray, time_constant: np.ndarray,
                    reach: np.ndarray, config: BaselineConfig) -> Rollout:
    """``track`` with candidate ``index`` replaced by a vessel that follows ``guidance(position) -> course`` (rad,
    (B,)) at ``target_speed`` (m/s, (B,)): the course is re-evaluated at every sample and approached at
    ``turn_rate``, so that the LOS candidate's prediction follows the path round its bends instead of running
    straight on. Continues past the turn phase for the chart check as far as :func:`static_clearance` looks
    (``reach`` m at least, (B,)). A short loop over the time samples, vectorised over B.
    """
    times = track.times
    dt = times[0]
    p, chi, u = position.copy(), course.copy(), speed.copy()
    samples = []
    for _ in range(len(times)):
        chi = chi + np.clip(wrap_pi(guidance(p) - chi), -turn_rate * dt, turn_rate * dt)
        u = target_speed + (u - target_speed) * np.exp(-dt / time_constant)
        p = p + dt * u[:, None] * np.stack([np.cos(chi), np.sin(chi)], axis=-1)
        samples.append(p)
    end_chi, end_u, end_p = chi.copy(), u.copy(), p.copy()
    m = chart_samples(config)
    step = np.maximum(u * max(config.static_horizon_s - times[-1], 0.0), reach) / m  # (B,) m per sample
    ahead = []
    for _ in range(m):
        turn = turn_rate * step / np.maximum(u, 1e-3)
        chi = chi + np.clip(wrap_pi(guidance(p) - chi), -turn, turn)
        p = p + step[:, None] * np.stack([np.cos(chi), np.sin(chi)], axis=-1)
        ahead.append(p)
    positions, direction = track.positions.copy(), track.direction.copy()
    end_velocity, end_position = track.end_velocity.copy(), track.end_position.copy()
    positions[:, index] = np.stack(samples, axis=1)
    direction[:, index] = np.stack([np.cos(end_chi), np.sin(end_chi)], axis=-1)
    end_velocity[:, index] = end_u[:, None] * direction[:, index]
    end_position[:, index] = end_p
    return Rollout(times, positions, end_velocity, end_position, direction, (index, np.stack(ahead, axis=1)))


@dataclasses.dataclass
class VesselGeometry:
    """Predicted encounter of each candidate (B, K) with each target (B, T): arrays (B, K, T)."""

    min_distance: np.ndarray
    """Smallest centre distance (m) over the horizon (excluding now)."""
    min_time: np.ndarray
    """When it occurs (s from now)."""
    target_to_starboard: np.ndarray
    """bool: at the CPA after the turn the target lies to starboard of the candidate's track."""
    crossed_ahead: np.ndarray
    """bool: the ego crosses the target's heading line ahead of its bow within the horizon."""


def vessel_geometry(track: Rollout, position: np.ndarray, target_position: np.ndarray,
                    target_velocity: np.ndarray, target_heading: np.ndarray, valid: np.ndarray,
                    horizon: float) -> VesselGeometry:
    """Distances, times and passing sides of every candidate against every target (constant velocities).

    One compiled loop (:func:`usv_mj.control.kernels.vessel_geometry_kernel`); invalid targets get an infinite
    distance at the horizon.

    Args:
        track: :func:`rollout` of the candidates.
        position: Ego ``[north, east]`` now (m), (B, 2).
        target_position, target_velocity: Targets now (m, m/s), (B, T, 2).
        target_heading: Targets' headings (rad), (B, T).
        valid: Which targets are perceived, (B, T) bool.
        horizon: Prediction horizon (s).
    """
    b, k, t = *track.end_position.shape[:2], valid.shape[1]
    out = VesselGeometry(np.empty((b, k, t)), np.empty((b, k, t)), np.empty((b, k, t), bool),
                         np.empty((b, k, t), bool))
    vessel_geometry_kernel(*_contiguous(track.positions, track.times, track.end_position, track.end_velocity,
                                        track.direction, position, target_position, target_velocity,
                                        target_heading), np.ascontiguousarray(valid, bool), float(horizon),
                           out.min_distance, out.min_time, out.target_to_starboard, out.crossed_ahead)
    return out


def static_clearance(track: Rollout, clearance, floor_speed: np.ndarray, reach: np.ndarray, limit: np.ndarray,
                     config: BaselineConfig) -> tuple[np.ndarray, np.ndarray]:
    """Smallest chart clearance (m) along each candidate's track and when it occurs (s), each (B, K).

    The turn phase is followed by the straight track on the candidate course, as far as the candidate speed
    carries it by ``static_horizon_s`` but at least ``reach`` (m, (B,)): a slow or stopped candidate still has
    to get under way on its course later, so it must leave room ahead. Its sample times assume at least
    ``floor_speed`` (m/s, (B,)), capped just below the horizon; a candidate that follows its guidance
    (``track.follow``) keeps following it instead. Samples farther along the track than ``limit`` (m, (B, K)) are
    not checked (a candidate that heads for its waypoint turns there onto the next, clear leg). ``clearance`` is a
    :class:`~usv_mj.control.guidance.ClearanceMap`.
    """
    b, k = track.end_position.shape[:2]
    m = chart_samples(config)
    index, follow = (-1, np.zeros((b, m, 2))) if track.follow is None else track.follow
    value, when = np.empty((b, k)), np.empty((b, k))
    static_clearance_kernel(*_contiguous(track.positions, track.times, track.end_position, track.end_velocity,
                                         track.direction), int(index),
                            *_contiguous(follow, floor_speed, reach, np.broadcast_to(limit, (b, k))),
                            clearance.field, *_contiguous(clearance.origin, clearance.resolution),
                            float(config.static_horizon_s), m, value, when)
    return value, when


def severity(distance: np.ndarray, time: np.ndarray, hard: np.ndarray, comfort: np.ndarray,
             horizon: np.ndarray, config: BaselineConfig) -> tuple[np.ndarray, np.ndarray]:
    """Grades of predicted closest approaches (all arguments broadcast together).

    Returns:
        ``(violation, proximity)``: the violation grade 1 + depth + imminence in [1, 3] inside ``hard`` before
        the horizon (0 elsewhere), and the proximity cost w_proximity falling linearly from ``hard`` to
        ``comfort``.
    """
    before = time < horizon
    inside = (distance < hard) & before
    depth = np.clip((hard - distance) / np.maximum(hard, 1e-9), 0.0, 1.0)
    soon = np.clip((horizon - time) / np.maximum(horizon, 1e-9), 0.0, 1.0)
    soft = np.clip((comfort - distance) / np.maximum(comfort - hard, 1e-9), 0.0, 1.0) * before
    return np.where(inside, 1.0 + depth + soon, 0.0), np.where(inside, 0.0, config.w_proximity * soft)


def vessel_costs(geometry: VesselGeometry, valid: np.ndarray, hard: np.ndarray, comfort: np.ndarray,
                 horizon: np.ndarray, code: np.ndarray, candidate_course: np.ndarray, candidate_speed: np.ndarray,
                 reference_course: np.ndarray, reference_speed: np.ndarray, acted: np.ndarray, late: np.ndarray,
                 hopeless: np.ndarray, config: BaselineConfig) -> tuple[np.ndarray, ...]:
    """Costs of every candidate (B, K) against all perceived targets, in one compiled loop
    (:func:`usv_mj.control.kernels.vessel_cost_kernel`).

    Per target the violation grade and the proximity cost are :func:`severity`'s (hard distance ``hard``, comfort
    distance ``comfort`` (m) and ``horizon`` (s), each (B, T)). COLREGs preferences (per target, w_colregs each,
    Kuwata et al. §III-B): head-on (Rule 14) a port alteration, no starboard alteration of ``min_alteration_deg``
    from the course at the onset (``reference_course``) and a starboard-to-starboard pass; crossing give-way (Rules
    15, 16) crossing ahead of the target or (one cost for either or both) no apparent action (no such turn, or the turn comes too late, ``late``,
    and no slowing to ``apparent_speed_fraction`` of ``reference_speed``) unless ``acted`` already or ``hopeless``,
    and half a cost for a port alteration before acting; stand-on and overtaken (Rule 17) a port alteration. The
    stand-on duty to hold course and speed is one per sim: :func:`hold_cost`.

    Args:
        geometry: :func:`vessel_geometry` of the candidates; ``valid`` (B, T) the perceived targets.
        code: Latched :class:`~usv_mj.colregs.Encounter` codes of the targets still ahead of their CPA (B, T).
        candidate_course, candidate_speed: The candidates (rad, m/s), (B, K).
        reference_course, reference_speed: The ego's course and speed at each encounter's onset, (B, T).
        acted, late, hopeless: (B, T) bool, see above.

    Returns:
        ``(worst, total, proximity, colregs)``, each (B, K): the worst and the summed violation grades, the summed
        proximity cost and the summed COLREGs cost.
    """
    b, k = candidate_course.shape
    out = [np.empty((b, k)) for _ in range(4)]
    params = np.array([config.w_proximity, config.w_colregs, np.deg2rad(config.port_tolerance_deg),
                       np.deg2rad(config.min_alteration_deg), config.apparent_speed_fraction])
    flags = [np.ascontiguousarray(a, bool) for a in (geometry.target_to_starboard, geometry.crossed_ahead, valid)]
    vessel_cost_kernel(*_contiguous(geometry.min_distance, geometry.min_time), *flags,
                       *_contiguous(hard, comfort, horizon), np.ascontiguousarray(code, np.int64),
                       *_contiguous(candidate_course, candidate_speed, reference_course, reference_speed),
                       *[np.ascontiguousarray(a, bool) for a in (acted, late, hopeless)], params, *out)
    return tuple(out)


def safety_cost(worst: np.ndarray, total: np.ndarray, chart: np.ndarray, config: BaselineConfig) -> np.ndarray:
    """w_collision times the worst violation grade of a candidate, (B, K), from the worst and summed vessel grades
    (B, K) and the chart grade (B, K) (weighted by ``chart_factor``), plus ``multiple_factor`` of the others: many
    predicted conflicts with vessels that may still give way must not outweigh one certain grounding."""
    chart = config.chart_factor * chart
    high = np.maximum(worst, chart)
    return config.w_collision * (high + config.multiple_factor * (total + chart - high))


def hold_cost(hold: np.ndarray, change: np.ndarray, speed_ratio: np.ndarray, config: BaselineConfig) -> np.ndarray:
    """Rule 17(a)(i): while ``hold`` (B,), candidates that change course (``change``, rad, (B, K)) by more than
    ``stand_on_hold_deg`` or slow below 0.8 of the held speed (``speed_ratio``, (B, K)) cost w_colregs."""
    changed = (np.abs(change) > np.deg2rad(config.stand_on_hold_deg)) | (speed_ratio < 0.8)
    return config.w_colregs * (hold[:, None] & changed)
