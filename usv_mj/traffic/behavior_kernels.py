"""Compiled kernels of :mod:`usv_mj.traffic.behaviors`: the give-way alteration search and the erratic walk.

Each kernel loops over the vessels in compiled code (conventions: :mod:`usv_mj.jit`); their behaviour is tested
on hand-built encounters in tests/test_traffic.py.
Positions [north, east] (m), velocities [v_north, v_east] (m/s), courses rad clockwise from north.
"""

from __future__ import annotations

import math

import numpy as np

from usv_mj.colregs import Encounter
from usv_mj.geometry import RELATIVE_SPEED_EPS, cpa_pair, wrap_angle
from usv_mj.jit import njit

_HEAD_ON, _CROSSING_GIVE_WAY = int(Encounter.HEAD_ON), int(Encounter.CROSSING_GIVE_WAY)


@njit
def give_way_alteration(eta, velocity, ego, encounter, course, speed, give_way, previous, candidates,
                        passing_distance, alteration):
    """Starboard alteration (rad) of every (sim, slot) into ``alteration`` (B, V): 0 where not ``give_way``.

    A give-way vessel takes the smallest candidate alteration a (``candidates`` (K,), ascending, rad) that passes
    the ego as the rules require, but never less than its ``previous`` one (Rule 8(b)). For the course
    χ = course + a at route speed, with the ego's velocity held, a candidate passes when the CPA is not ahead
    (tcpa <= 0 or no relative motion) or is at least ``passing_distance`` (m) away with the ego to port at the
    CPA in a head-on (port to port, Rule 14) and the vessel astern of the ego in a crossing give-way (Rule 15).
    Where none passes, the largest is taken.

    Args: poses ``eta`` (B, V, 3) (m, m, rad), velocities over ground ``velocity`` (B, V, 2) (m/s), the ego's
    slot ``ego``, encounter codes, route courses (rad), route speeds (m/s), ``give_way`` and ``previous`` (B, V).
    """
    last = candidates.shape[0] - 1
    cos_a, sin_a = np.cos(candidates), np.sin(candidates)
    for b in range(eta.shape[0]):
        for j in range(eta.shape[1]):
            if not give_way[b, j]:
                alteration[b, j] = 0.0
                continue
            r_n, r_e = eta[b, ego, 0] - eta[b, j, 0], eta[b, ego, 1] - eta[b, j, 1]  # own -> ego
            ego_n, ego_e = velocity[b, ego, 0], velocity[b, ego, 1]
            cos_c, sin_c = math.cos(course[b, j]), math.sin(course[b, j])
            first = last
            for k in range(last + 1):
                h_n = cos_c * cos_a[k] - sin_c * sin_a[k]  # [cos χ, sin χ] by the angle-sum identities
                h_e = sin_c * cos_a[k] + cos_c * sin_a[k]
                w_n, w_e = ego_n - speed[b, j] * h_n, ego_e - speed[b, j] * h_e  # relative velocity
                tcpa, dcpa = cpa_pair(r_n, r_e, w_n, w_e, RELATIVE_SPEED_EPS)
                if not (tcpa > 0.0 and tcpa < math.inf):  # the CPA is not ahead
                    first = k
                    break
                if dcpa < passing_distance:
                    continue
                c_n, c_e = r_n + w_n * tcpa, r_e + w_e * tcpa  # own -> ego at the CPA
                if encounter[b, j] == _HEAD_ON:
                    side = h_n * c_e - h_e * c_n < 0.0  # ego to port
                elif encounter[b, j] == _CROSSING_GIVE_WAY:
                    side = c_n * ego_n + c_e * ego_e >= 0.0  # astern of the ego
                else:
                    side = True
                if side:
                    first = k
                    break
            alteration[b, j] = max(previous[b, j], candidates[first])


@njit
def erratic_walk(draw, event_probability, low, high, speed_change, route_course, route_speed, max_speed,
                 course_offset, speed_factor, erratic, course, speed):
    """One step of the erratic random walk of every (sim, slot), in place; the erratic slots' commands out.

    ``draw`` (B, V, 4) holds uniforms in [0, 1): event (< ``event_probability``), sign, size of the course
    change in [``low``, ``high``] (rad), speed factor 1 + ``speed_change`` U(-1, 1). ``course_offset`` (rad)
    and ``speed_factor`` (B, V) change at events (in every slot); where ``erratic`` holds, ``course`` becomes
    ``route_course + course_offset`` (rad) and ``speed`` ``min(route_speed * speed_factor, max_speed)`` (m/s).
    """
    for b in range(draw.shape[0]):
        for j in range(draw.shape[1]):
            if draw[b, j, 0] < event_probability:
                sign = -1.0 if draw[b, j, 1] < 0.5 else 1.0
                offset = course_offset[b, j] + sign * (low + (high - low) * draw[b, j, 2])
                course_offset[b, j] = wrap_angle(offset)
                speed_factor[b, j] = 1.0 + speed_change * (2.0 * draw[b, j, 3] - 1.0)
            if erratic[b, j]:
                course[b, j] = route_course[b, j] + course_offset[b, j]
                speed[b, j] = min(route_speed[b, j] * speed_factor[b, j], max_speed[b, j])


@njit
def finish_commands(traffic_mask, eta, nu, max_speed, course, speed):
    """The commands handed to the autopilot, in place: course (rad) wrapped to [-pi, pi) and speed (m/s) capped
    at ``max_speed`` in the traffic slots; the ego slot's own heading ``eta[..., 2]`` and surge speed ``nu[..., 0]``.
    """
    for b in range(course.shape[0]):
        for j in range(course.shape[1]):
            if traffic_mask[b, j]:
                course[b, j] = wrap_angle(course[b, j])
                speed[b, j] = min(speed[b, j], max_speed[b, j])
            else:
                course[b, j], speed[b, j] = wrap_angle(eta[b, j, 2]), nu[b, j, 0]
