"""Compiled kernels of the baseline's candidate evaluation (:mod:`usv_mj.control.avoidance`), one loop over
(sim, candidate, target) each, with no temporaries (:mod:`usv_mj.jit` conventions); the loop over sims runs on
every core (:data:`usv_mj.jit.njit_parallel`, bit-identical to a serial loop).

* :func:`rollout_kernel`: the turn phase of every candidate (course turning at the hull's rate after its turn
  lag, speed following a first-order lag, drift with the current).
* :func:`vessel_geometry_kernel`: per candidate and target, the closest approach sampled along the turn phase
  and analytic (CPA) after it, the passing side and whether the ego crosses ahead of the target's bow.
* :func:`static_clearance_kernel`: the smallest chart clearance along each candidate's track (turn phase, then
  straight or following its guidance), read from each sim's clearance raster by bilinear interpolation.

Each has an independent numpy reference (the former numpy implementation, kept in tests/reference_expert.py)
that tests/test_expert_kernels.py checks it against.
"""

from __future__ import annotations

import math

from usv_mj.colregs.encounter import Encounter
from usv_mj.geometry import RELATIVE_SPEED_EPS, cpa_pair, wrap_angle
import numba

from usv_mj.jit import njit, njit_parallel


@njit_parallel
def rollout_kernel(position, course, speed, cand_course, cand_speed, turn_rate, time_constant, turn_lag, drift,
                   times, positions, end_velocity, direction):
    """Turn phase of candidates (B, K) sampled at ``times`` (n,) s (equally spaced, the first at dt).

    Inputs: ego ``position`` (B, 2) m, ``course`` (rad) and ``speed`` (m/s) (B,); candidates ``cand_course``,
    ``cand_speed`` (B, K); per-sim ``turn_rate`` (rad/s), ``time_constant`` (s), ``turn_lag`` (s) (B,); ``drift``
    (B, K, 2) m/s. Outputs: ``positions`` (B, K, n, 2) m, ``end_velocity`` and ``direction`` (B, K, 2).
    """
    n = times.shape[0]
    dt = times[0]
    for b in numba.prange(cand_course.shape[0]):
        for k in range(cand_course.shape[1]):
            change = wrap_angle(cand_course[b, k] - course[b])
            sign = 1.0 if change > 0.0 else (-1.0 if change < 0.0 else 0.0)
            p_n, p_e = position[b, 0], position[b, 1]
            for i in range(n):
                middle = times[i] - 0.5 * dt
                turned = sign * min(abs(change), turn_rate[b] * max(middle - turn_lag[b], 0.0))
                chi = course[b] + turned
                decay = math.exp(-middle / time_constant[b])
                u = cand_speed[b, k] + (speed[b] - cand_speed[b, k]) * decay
                p_n += dt * (u * math.cos(chi) + drift[b, k, 0] * (1.0 - decay))
                p_e += dt * (u * math.sin(chi) + drift[b, k, 1] * (1.0 - decay))
                positions[b, k, i, 0], positions[b, k, i, 1] = p_n, p_e
            c, s = math.cos(cand_course[b, k]), math.sin(cand_course[b, k])
            direction[b, k, 0], direction[b, k, 1] = c, s
            end_velocity[b, k, 0] = cand_speed[b, k] * c + drift[b, k, 0]
            end_velocity[b, k, 1] = cand_speed[b, k] * s + drift[b, k, 1]


@njit_parallel
def vessel_geometry_kernel(positions, times, end_position, end_velocity, direction, position, target_position,
                           target_velocity, target_heading, valid, horizon, min_distance, min_time, starboard,
                           crossed):
    """:func:`usv_mj.control.avoidance.vessel_geometry` of every candidate (B, K) and target (B, T).

    Targets hold their velocity. The closest approach is the smaller of the sampled one along the turn phase
    (``positions`` (B, K, n, 2) at ``times`` (n,)) and the analytic CPA after it (from ``end_position`` with
    ``end_velocity``, clipped to the horizon); ``starboard``: at the CPA after the turn the target lies to
    starboard of the candidate course ``direction``; ``crossed``: the ego crosses the target's heading line ahead
    of its bow, sampled in the turn phase (from now) and analytic after it. Invalid targets get an infinite
    distance at the horizon and False flags. Outputs are (B, K, T).
    """
    n = times.shape[0]
    t_m = times[n - 1]
    rest = max(horizon - t_m, 0.0)
    for b in numba.prange(positions.shape[0]):
        for j in range(target_position.shape[1]):
            if not valid[b, j]:
                for k in range(positions.shape[1]):
                    min_distance[b, k, j], min_time[b, k, j] = math.inf, horizon
                    starboard[b, k, j] = crossed[b, k, j] = False
                continue
            tn, te = target_position[b, j, 0], target_position[b, j, 1]
            wn, we = target_velocity[b, j, 0], target_velocity[b, j, 1]
            hn, he = math.cos(target_heading[b, j]), math.sin(target_heading[b, j])
            now_n, now_e = position[b, 0] - tn, position[b, 1] - te
            lateral_prev, along_prev = hn * now_e - he * now_n, hn * now_n + he * now_e
            q_n, q_e = tn + wn * t_m, te + we * t_m
            for k in range(positions.shape[1]):
                # Turn phase, sampled; the crossing of the target's heading line between samples.
                near, near_time, flips = math.inf, 0.0, False
                lat0, al0 = lateral_prev, along_prev
                for i in range(n):
                    dn = positions[b, k, i, 0] - (tn + wn * times[i])
                    de = positions[b, k, i, 1] - (te + we * times[i])
                    d = math.sqrt(dn * dn + de * de)
                    if d < near:
                        near, near_time = d, times[i]
                    lateral, along = hn * de - he * dn, hn * dn + he * de
                    if _sign(lateral) != _sign(lat0) and along + al0 > 0.0:
                        flips = True
                    lat0, al0 = lateral, along
                # After the turn: CPA from the end of the turn, clipped to [0, horizon - t_m].
                rel_n, rel_e = q_n - end_position[b, k, 0], q_e - end_position[b, k, 1]
                rv_n, rv_e = wn - end_velocity[b, k, 0], we - end_velocity[b, k, 1]
                tcpa, _ = cpa_pair(rel_n, rel_e, rv_n, rv_e, RELATIVE_SPEED_EPS)
                tau = min(max(tcpa if math.isfinite(tcpa) else horizon, 0.0), rest)
                pass_n, pass_e = rel_n + rv_n * tau, rel_e + rv_e * tau  # target - own at the CPA
                later = math.sqrt(pass_n * pass_n + pass_e * pass_e)
                if later < near:
                    min_distance[b, k, j], min_time[b, k, j] = later, t_m + tau
                else:
                    min_distance[b, k, j], min_time[b, k, j] = near, near_time
                starboard[b, k, j] = direction[b, k, 0] * pass_e - direction[b, k, 1] * pass_n > 0.0
                rate = hn * -rv_e + he * rv_n  # z of h x (v_end - w)
                s = -(hn * -rel_e - he * -rel_n) / rate if abs(rate) > 1e-9 else -1.0
                along_s = hn * (-rel_n - rv_n * s) + he * (-rel_e - rv_e * s)
                crossed[b, k, j] = flips or (0.0 < s < horizon - t_m and along_s > 0.0)


@njit
def _sign(x):
    """np.sign of one value: -1, 0 or 1."""
    return 1 if x > 0.0 else (-1 if x < 0.0 else 0)


@njit
def _clearance(field, origin, resolution, b, p_n, p_e):
    """Bilinear clearance (m) of sim ``b``'s raster at ``[p_n, p_e]`` (:class:`~usv_mj.control.guidance.ClearanceMap`)."""
    rows, cols = field.shape[1], field.shape[2]
    u_r, u_c = (p_n - origin[b, 0]) / resolution[b], (p_e - origin[b, 1]) / resolution[b]
    r0 = int(min(max(math.floor(u_r), 0.0), rows - 2.0))
    c0 = int(min(max(math.floor(u_c), 0.0), cols - 2.0))
    fr, fc = min(max(u_r - r0, 0.0), 1.0), min(max(u_c - c0, 0.0), 1.0)
    f00, f01 = float(field[b, r0, c0]), float(field[b, r0, c0 + 1])
    f10, f11 = float(field[b, r0 + 1, c0]), float(field[b, r0 + 1, c0 + 1])
    return (1.0 - fr) * ((1.0 - fc) * f00 + fc * f01) + fr * ((1.0 - fc) * f10 + fc * f11)


@njit
def clearance_kernel(field, origin, resolution, points, out):
    """Clearance (m) of each sim's raster at ``points`` (B, N, 2) into ``out`` (B, N)."""
    for b in range(points.shape[0]):
        for i in range(points.shape[1]):
            out[b, i] = _clearance(field, origin, resolution, b, points[b, i, 0], points[b, i, 1])


@njit_parallel
def static_clearance_kernel(positions, times, end_position, end_velocity, direction, follow_index, follow,
                            floor_speed, reach, limit, field, origin, resolution, static_horizon, samples,
                            value, when):
    """:func:`usv_mj.control.avoidance.static_clearance`: smallest clearance (m) along each candidate's track and
    its time (s), into ``value`` and ``when`` (B, K).

    The turn phase (``positions`` (B, K, n, 2) at ``times``) is followed by ``samples`` points of the straight
    track on the candidate ``direction``, as far as its speed carries it by ``static_horizon`` but at least
    ``reach`` (B,) m; candidate ``follow_index`` (-1: none) follows its guidance instead (``follow`` (B, samples,
    2)). Sample times assume at least ``floor_speed`` (B,) m/s, capped just below the horizon; samples farther
    along the track than ``limit`` (B, K) m are skipped (infinite clearance).
    """
    n = times.shape[0]
    t_m = times[n - 1]
    cap = (1.0 - 1e-9) * static_horizon
    for b in numba.prange(positions.shape[0]):
        for k in range(positions.shape[1]):
            best, best_time = math.inf, min(times[0], cap)  # nothing checked: as numpy's argmin, the first sample
            arc = 0.0
            for i in range(n):
                if i > 0:
                    dn = positions[b, k, i, 0] - positions[b, k, i - 1, 0]
                    de = positions[b, k, i, 1] - positions[b, k, i - 1, 1]
                    arc += math.sqrt(dn * dn + de * de)
                if arc <= limit[b, k]:
                    c = _clearance(field, origin, resolution, b, positions[b, k, i, 0], positions[b, k, i, 1])
                    if c < best:
                        best, best_time = c, min(times[i], cap)
            speed = math.sqrt(end_velocity[b, k, 0] ** 2 + end_velocity[b, k, 1] ** 2)
            distance = max(speed * max(static_horizon - t_m, 0.0), reach[b])
            pace = max(speed, floor_speed[b])
            for i in range(samples):
                d = distance * ((i + 1.0) / samples)
                if arc + d > limit[b, k]:
                    continue
                if k == follow_index:
                    p_n, p_e = follow[b, i, 0], follow[b, i, 1]
                else:
                    p_n = end_position[b, k, 0] + direction[b, k, 0] * d
                    p_e = end_position[b, k, 1] + direction[b, k, 1] * d
                c = _clearance(field, origin, resolution, b, p_n, p_e)
                if c < best:
                    best, best_time = c, min(t_m + d / pace, cap)
            value[b, k], when[b, k] = best, best_time


_HEAD_ON, _GIVE_WAY = int(Encounter.HEAD_ON), int(Encounter.CROSSING_GIVE_WAY)
_STAND_ON, _OVERTAKEN = int(Encounter.CROSSING_STAND_ON), int(Encounter.OVERTAKEN)


@njit_parallel
def vessel_cost_kernel(min_distance, min_time, starboard, crossed, valid, hard, comfort, horizon, code, cand_course,
                       cand_speed, reference_course, reference_speed, acted, late, hopeless, params, worst, total,
                       proximity, colregs):
    """Per candidate (B, K), summed over the targets (B, T): the worst and summed violation grades, the proximity
    cost and the COLREGs preference cost (:func:`usv_mj.control.avoidance.vessel_costs`; grades as
    :func:`~usv_mj.control.avoidance.severity`).

    ``hard``, ``comfort`` (m) and ``horizon`` (s) are (B, T); ``code`` the latched encounters still ahead of their
    CPA (B, T); ``params`` = [w_proximity, w_colregs, port tolerance (rad), minimum alteration (rad), apparent
    speed fraction].
    """
    w_proximity, w_colregs, port_tolerance, min_alteration, apparent = params
    for b in numba.prange(min_distance.shape[0]):
        for k in range(min_distance.shape[1]):
            high, grades, near, rules = 0.0, 0.0, 0.0, 0.0
            for j in range(min_distance.shape[2]):
                if valid[b, j]:
                    d, t, h, c, end = (min_distance[b, k, j], min_time[b, k, j], hard[b, j], comfort[b, j],
                                       horizon[b, j])
                    if t < end and d < h:
                        grade = (1.0 + min(max((h - d) / max(h, 1e-9), 0.0), 1.0)
                                 + min(max((end - t) / max(end, 1e-9), 0.0), 1.0))
                        high, grades = max(high, grade), grades + grade
                    elif t < end:
                        near += w_proximity * min(max((c - d) / max(c - h, 1e-9), 0.0), 1.0)
                e = code[b, j]
                if e == _HEAD_ON or e == _GIVE_WAY or e == _STAND_ON or e == _OVERTAKEN:
                    alteration = wrap_angle(cand_course[b, k] - reference_course[b, j])
                    port = 1.0 if alteration < -port_tolerance else 0.0
                    if e == _HEAD_ON or e == _GIVE_WAY:
                        no_turn = alteration < min_alteration and not acted[b, j]
                        if e == _HEAD_ON:
                            rules += port + no_turn + starboard[b, k, j]
                        else:
                            ratio = cand_speed[b, k] / max(reference_speed[b, j], 1e-6)
                            no_action = ((no_turn or late[b, j]) and not acted[b, j] and not hopeless[b, j]
                                         and ratio > apparent)
                            # One cost for crossing ahead or taking no action (either or both), as before.
                            rules += (crossed[b, k, j] or no_action) + (0.0 if acted[b, j] else 0.5 * port)
                    else:
                        rules += port
            worst[b, k], total[b, k], proximity[b, k], colregs[b, k] = high, grades, near, w_colregs * rules
