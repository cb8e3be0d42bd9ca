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
asks for action); overtaking (Rule 13) keeps at least ``overtaking_distance_m``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from usv_mj.colregs import Encounter, cpa
from usv_mj.control.config import BaselineConfig
from usv_mj.frames import wrap_pi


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
            candidate_speed: np.ndarray, turn_rate: np.ndarray, time_constant: np.ndarray, drift: np.ndarray,
            config: BaselineConfig) -> Rollout:
    """Turn phase of candidates (B, K) from the ego's ``position`` (B, 2), course (rad) and speed (m/s) (B,).

    ``turn_rate`` (rad/s) and ``time_constant`` (s) are per sim, (B,); ``drift`` (B, K, 2) m/s is the velocity
    the current adds to each candidate's over the ground (it builds up with the same time constant).
    """
    n = max(1, int(round(config.maneuver_time_s / config.rollout_dt_s)))
    dt = config.maneuver_time_s / n
    times = dt * np.arange(1, n + 1)
    middle = times - 0.5 * dt
    change = wrap_pi(candidate_course - course[:, None])[..., None]  # (B, K, 1)
    turned = np.sign(change) * np.minimum(np.abs(change), turn_rate[:, None, None] * middle)
    chi = course[:, None, None] + turned  # (B, K, n)
    decay = np.exp(-middle / time_constant[:, None, None])
    u = candidate_speed[..., None] + (speed[:, None, None] - candidate_speed[..., None]) * decay
    velocity = u[..., None] * np.stack([np.cos(chi), np.sin(chi)], axis=-1) + drift[:, :, None] * (1 - decay[..., None])
    positions = position[:, None, None, :] + np.cumsum(dt * velocity, axis=2)
    direction = np.stack([np.cos(candidate_course), np.sin(candidate_course)], -1)
    end_velocity = candidate_speed[..., None] * direction + drift
    return Rollout(times, positions, end_velocity, positions[:, :, -1], direction)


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

    Only the valid targets are computed (the slots are compacted to the largest valid count of the batch);
    invalid ones get an infinite distance.

    Args:
        track: :func:`rollout` of the candidates.
        position: Ego ``[north, east]`` now (m), (B, 2).
        target_position, target_velocity: Targets now (m, m/s), (B, T, 2).
        target_heading: Targets' headings (rad), (B, T).
        valid: Which targets are perceived, (B, T) bool.
        horizon: Prediction horizon (s).
    """
    b, k, t = *track.end_position.shape[:2], valid.shape[1]
    width = int(valid.sum(axis=1).max(initial=0))
    order = np.argsort(~valid, axis=1, kind="stable")[:, :width]  # valid slots first
    take = lambda a: np.take_along_axis(a, order if a.ndim == 2 else order[..., None], axis=1)  # noqa: E731
    compact = _vessel_geometry(track, position, take(target_position), take(target_velocity),
                               take(target_heading), horizon)
    out = VesselGeometry(np.full((b, k, t), np.inf), np.full((b, k, t), horizon), np.zeros((b, k, t), bool),
                         np.zeros((b, k, t), bool))
    index = np.broadcast_to(order[:, None], (b, k, width))
    for name in ("min_distance", "min_time", "target_to_starboard", "crossed_ahead"):
        np.put_along_axis(getattr(out, name), index, getattr(compact, name), axis=2)
    return out


def _vessel_geometry(track: Rollout, position: np.ndarray, target_position: np.ndarray,
                     target_velocity: np.ndarray, target_heading: np.ndarray, horizon: float) -> VesselGeometry:
    """:func:`vessel_geometry` for every target slot given."""
    t_m, times = track.times[-1], track.times
    # Turn phase, sampled: own - target offsets by component (B, K, T, n); hypot beats a norm over a size-2 axis.
    own_n, own_e = track.positions[..., 0][:, :, None], track.positions[..., 1][:, :, None]
    tn, te = target_position[..., 0][:, None, :, None], target_position[..., 1][:, None, :, None]
    wn, we = target_velocity[..., 0][:, None, :, None], target_velocity[..., 1][:, None, :, None]
    dn, de = own_n - (tn + wn * times), own_e - (te + we * times)
    sampled = np.hypot(dn, de)
    k = np.argmin(sampled, axis=-1)
    near = np.take_along_axis(sampled, k[..., None], axis=-1)[..., 0]
    # After the turn: analytic CPA from the end of the turn, clipped to [0, horizon - t_m].
    p_end, v_end = track.end_position[:, :, None], track.end_velocity[:, :, None]  # (B, K, 1, 2)
    q_end = (target_position + target_velocity * t_m)[:, None]  # (B, 1, T, 2)
    w = target_velocity[:, None]
    tcpa, _ = cpa(p_end, v_end, q_end, w)
    tau = np.clip(np.where(np.isfinite(tcpa), tcpa, horizon), 0.0, max(horizon - t_m, 0.0))
    rel, rel_v = q_end - p_end, w - v_end
    pass_n, pass_e = rel[..., 0] + rel_v[..., 0] * tau, rel[..., 1] + rel_v[..., 1] * tau  # target - own at CPA
    later = np.hypot(pass_n, pass_e)
    use_later = later < near
    min_distance = np.where(use_later, later, near)
    min_time = np.where(use_later, t_m + tau, times[k])
    starboard = track.direction[..., 0][:, :, None] * pass_e - track.direction[..., 1][:, :, None] * pass_n > 0.0
    # Crossing the target's heading line ahead of its bow: sampled in the turn phase (from now), analytic after.
    hn, he = np.cos(target_heading)[:, None, :, None], np.sin(target_heading)[:, None, :, None]
    lateral, along = hn * de - he * dn, hn * dn + he * de
    now_n, now_e = position[:, None, None, 0:1] - tn, position[:, None, None, 1:2] - te  # (B, 1, T, 1)
    lateral0, along0 = hn * now_e - he * now_n, hn * now_n + he * now_e
    flips = ((np.sign(lateral[..., :1]) != np.sign(lateral0)) & (along[..., :1] + along0 > 0)).any(axis=-1) | (
        (np.sign(lateral[..., 1:]) != np.sign(lateral[..., :-1])) & (along[..., 1:] + along[..., :-1] > 0)).any(-1)
    hn, he = hn[..., 0], he[..., 0]
    d0n, d0e = -rel[..., 0], -rel[..., 1]  # own - target at t_m
    rate = hn * -rel_v[..., 1] + he * rel_v[..., 0]  # z of h x (v_end - w)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(np.abs(rate) > 1e-9, -(hn * d0e - he * d0n) / np.where(np.abs(rate) > 1e-9, rate, 1.0), -1.0)
    along_s = hn * (d0n - rel_v[..., 0] * s) + he * (d0e - rel_v[..., 1] * s)
    later_cross = (s > 0.0) & (s < horizon - t_m) & (along_s > 0.0)
    return VesselGeometry(min_distance, min_time, starboard, flips | later_cross)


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
    t_m = track.times[-1]
    speed = np.linalg.norm(track.end_velocity, axis=-1)
    heading = track.direction
    distance = np.maximum(speed * max(config.static_horizon_s - t_m, 0.0), reach[:, None])  # (B, K)
    m = chart_samples(config)
    d = distance[..., None] * (np.arange(1, m + 1) / m)  # (B, K, m)
    straight = track.end_position[:, :, None] + heading[:, :, None] * d[..., None]
    if track.follow is not None:
        straight[:, track.follow[0]] = track.follow[1]
    points = np.concatenate([track.positions, straight], axis=2)
    times = np.concatenate([np.broadcast_to(track.times, (*d.shape[:2], len(track.times))),
                            t_m + d / np.maximum(speed, floor_speed[:, None])[..., None]], axis=-1)
    times = np.minimum(times, (1.0 - 1e-9) * config.static_horizon_s)  # all of the reach counts
    steps = np.linalg.norm(np.diff(track.positions, axis=2, prepend=track.positions[:, :, :1]), axis=-1)
    arc = np.cumsum(steps, axis=-1)  # (B, K, n), from the first sample (ignoring the first step's length)
    travelled = np.concatenate([arc, arc[..., -1:] + d], axis=-1)
    value = np.where(travelled <= limit[..., None], clearance(points), np.inf)  # (B, K, n + m)
    k = np.argmin(value, axis=-1)
    pick = lambda a: np.take_along_axis(a, k[..., None], axis=-1)[..., 0]  # noqa: E731
    return pick(value), pick(times)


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


def safety_cost(vessel: np.ndarray, chart: np.ndarray, config: BaselineConfig) -> np.ndarray:
    """w_collision times the worst violation grade of a candidate, (B, K), from the vessel grades (B, K, T) and
    the chart grade (B, K) (weighted by ``chart_factor``), plus ``multiple_factor`` of the others: many
    predicted conflicts with vessels that may still give way must not outweigh one certain grounding."""
    chart = config.chart_factor * chart
    worst = np.maximum(vessel.max(axis=-1, initial=0.0), chart)
    total = vessel.sum(axis=-1) + chart
    return config.w_collision * (worst + config.multiple_factor * (total - worst))


def colregs_cost(code: np.ndarray, alteration: np.ndarray, speed_ratio: np.ndarray, geometry: VesselGeometry,
                 acted: np.ndarray, late: np.ndarray, hopeless: np.ndarray, config: BaselineConfig) -> np.ndarray:
    """COLREGs preference cost (B, K, T) of every candidate against every target in an encounter.

    The stand-on duty to hold course and speed is one per sim, not per target: see :func:`hold_cost`.

    Args:
        code: Latched :class:`~usv_mj.colregs.Encounter` codes of the targets still ahead of their CPA, (B, T)
            (``NONE`` elsewhere).
        alteration: Candidate course minus the ego's course at each encounter's onset (rad), (B, K, T).
        speed_ratio: Candidate speed over the speed at the onset, (B, K, T).
        geometry: :func:`vessel_geometry` of the candidates.
        acted: Whether the ego has already taken its apparent action in a give-way or head-on encounter, (B, T).
        late: Whether a give-way turn could no longer be completed early enough before the CPA (Rule 16), so
            that only a speed reduction still counts as early action, (B, T).
        hopeless: Whether not even that is early enough any more (no apparent-action preference then), (B, T).
    """
    code, acted = code[:, None], acted[:, None]
    port = (alteration < -np.deg2rad(config.port_tolerance_deg)).astype(float)
    no_turn = (alteration < np.deg2rad(config.min_alteration_deg)) & ~acted
    no_action = ((no_turn | late[:, None]) & ~acted & ~hopeless[:, None]
                 & (speed_ratio > config.apparent_speed_fraction))
    head_on = (code == Encounter.HEAD_ON) * (port + no_turn + geometry.target_to_starboard)
    give_way = (code == Encounter.CROSSING_GIVE_WAY) * (geometry.crossed_ahead + no_action + 0.5 * port * ~acted)
    stand_on = ((code == Encounter.CROSSING_STAND_ON) | (code == Encounter.OVERTAKEN)) * port
    return config.w_colregs * (head_on + give_way + stand_on)


def hold_cost(hold: np.ndarray, change: np.ndarray, speed_ratio: np.ndarray, config: BaselineConfig) -> np.ndarray:
    """Rule 17(a)(i): while ``hold`` (B,), candidates that change course (``change``, rad, (B, K)) by more than
    ``stand_on_hold_deg`` or slow below 0.8 of the held speed (``speed_ratio``, (B, K)) cost w_colregs."""
    changed = (np.abs(change) > np.deg2rad(config.stand_on_hold_deg)) | (speed_ratio < 0.8)
    return config.w_colregs * (hold[:, None] & changed)
