"""Numpy reference of the baseline's candidate evaluation: the implementation of usv_mj.control.avoidance before
its compiled kernels (usv_mj.control.kernels), kept verbatim; the rollout's turn lag (the turn starts ``turn_lag``
late) is the one deliberate change. tests/test_expert_kernels.py checks the kernels against it.
"""

from __future__ import annotations

import numpy as np

from usv_mj.colregs import Encounter, cpa
from usv_mj.control.avoidance import Rollout, VesselGeometry, chart_samples
from usv_mj.control.config import BaselineConfig
from usv_mj.geometry import wrap_pi


def clearance_at(clearance, points: np.ndarray) -> np.ndarray:
    """ClearanceMap.__call__ as it was: bilinear clearance (m) at points (B, ..., 2) of a ClearanceMap."""
    self = clearance
    b = len(points)
    flat = points.reshape(b, -1, 2)
    rows, cols = self.field.shape[1:]
    u = (flat - self.origin[:, None]) / self.resolution[:, None, None]
    r0 = np.clip(np.floor(u[..., 0]), 0, rows - 2).astype(np.int64)
    c0 = np.clip(np.floor(u[..., 1]), 0, cols - 2).astype(np.int64)
    fr = np.clip(u[..., 0] - r0, 0.0, 1.0)
    fc = np.clip(u[..., 1] - c0, 0.0, 1.0)
    base = self.field.reshape(b, -1)
    index = r0 * cols + c0
    take = lambda k: np.take_along_axis(base, index + k, axis=1)  # noqa: E731
    value = ((1 - fr) * ((1 - fc) * take(0) + fc * take(1))
             + fr * ((1 - fc) * take(cols) + fc * take(cols + 1)))
    return value.reshape(points.shape[:-1])


def rollout(position: np.ndarray, course: np.ndarray, speed: np.ndarray, candidate_course: np.ndarray,
            candidate_speed: np.ndarray, turn_rate: np.ndarray, time_constant: np.ndarray, turn_lag: np.ndarray,
            drift: np.ndarray, config: BaselineConfig) -> Rollout:
    """Turn phase of candidates (B, K) from the ego's ``position`` (B, 2), course (rad) and speed (m/s) (B,).

    ``turn_rate`` (rad/s), ``time_constant`` (s) and ``turn_lag`` (s) are per sim, (B,), from the hull
    (:func:`usv_mj.control.dynamics.hull_figures`): the course turns at ``turn_rate`` from ``turn_lag`` on and the
    speed follows a first-order lag; ``drift`` (B, K, 2) m/s is the velocity the current adds to each candidate's
    over the ground (it builds up with the same time constant).
    """
    n = max(1, int(round(config.maneuver_time_s / config.rollout_dt_s)))
    dt = config.maneuver_time_s / n
    times = dt * np.arange(1, n + 1)
    middle = times - 0.5 * dt
    change = wrap_pi(candidate_course - course[:, None])[..., None]  # (B, K, 1)
    turning = np.maximum(middle - turn_lag[:, None, None], 0.0)
    turned = np.sign(change) * np.minimum(np.abs(change), turn_rate[:, None, None] * turning)
    chi = course[:, None, None] + turned  # (B, K, n)
    decay = np.exp(-middle / time_constant[:, None, None])
    u = candidate_speed[..., None] + (speed[:, None, None] - candidate_speed[..., None]) * decay
    velocity = u[..., None] * np.stack([np.cos(chi), np.sin(chi)], axis=-1) + drift[:, :, None] * (1 - decay[..., None])
    positions = position[:, None, None, :] + np.cumsum(dt * velocity, axis=2)
    direction = np.stack([np.cos(candidate_course), np.sin(candidate_course)], -1)
    end_velocity = candidate_speed[..., None] * direction + drift
    return Rollout(times, positions, end_velocity, positions[:, :, -1], direction)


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
    value = np.where(travelled <= limit[..., None], clearance_at(clearance, points), np.inf)  # (B, K, n + m)
    k = np.argmin(value, axis=-1)
    pick = lambda a: np.take_along_axis(a, k[..., None], axis=-1)[..., 0]  # noqa: E731
    return pick(value), pick(times)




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


