"""The collision-course intercept of the traffic behaviours (the pursuer and the hostile archetypes).

Conventions of :mod:`usv_mj.frames`: positions [north, east] (m), velocities [v_north, v_east] (m/s), courses in
rad clockwise from north; every function broadcasts over leading batch axes. Velocity over ground, the angle wrap
and the CPA are primitives of :mod:`usv_mj.geometry`.
"""

from __future__ import annotations

import math

import numpy as np

from usv_mj.jit import njit


def intercept_course(p_own: np.ndarray, speed: np.ndarray, p_tgt: np.ndarray, v_tgt: np.ndarray,
                     max_lead_s: float) -> np.ndarray:
    """Course (rad, clockwise from north) onto a collision course with a constant-velocity target.

    The intercept time t is the smallest positive root of |p_tgt + v_tgt t - p_own| = U t, i.e.
    (|v_tgt|² - U²) t² + 2 (r · v_tgt) t + |r|² = 0 with r = p_tgt - p_own. Without one (a target faster than
    U and running away) the lead is the range over U (lead pursuit); either is capped at ``max_lead_s``.

    Args:
        p_own: Own positions [north, east] (m), (..., 2).
        speed: Own speed U (m/s), (...).
        p_tgt: Target positions (m), (..., 2).
        v_tgt: Target velocities over ground (m/s), (..., 2).
        max_lead_s: Longest prediction horizon (s).
    """
    p_own, p_tgt, v_tgt = (np.asarray(a, float) for a in (p_own, p_tgt, v_tgt))
    speed = np.asarray(speed, float)
    shape = np.broadcast_shapes(p_own.shape[:-1], speed.shape, p_tgt.shape[:-1], v_tgt.shape[:-1])
    n = math.prod(shape)
    p_own, p_tgt, v_tgt = (np.ascontiguousarray(np.broadcast_to(a, (*shape, 2))).reshape(n, 2)
                           for a in (p_own, p_tgt, v_tgt))
    course = np.empty((n, 1))
    intercept_kernel(p_own[:, None], np.ascontiguousarray(np.broadcast_to(speed, shape)).reshape(n, 1), p_tgt, v_tgt,
                     float(max_lead_s), np.ones((n, 1), bool), course)
    return course.reshape(shape)


@njit
def intercept_kernel(p_own, speed, p_tgt, v_tgt, max_lead_s, mask, course):
    """:func:`intercept_course` of own vessels (B, V) against one target per row, where ``mask`` (B, V) holds.

    ``p_own`` is (B, V, 2 or more) (m; e.g. the poses eta), ``speed`` (B, V) (m/s), ``p_tgt`` and ``v_tgt``
    (B, 2) (m, m/s); the courses (rad) go into ``course`` (B, V), whose other entries are left as they are.
    """
    for b in range(mask.shape[0]):
        for j in range(mask.shape[1]):
            if mask[b, j]:
                course[b, j] = _intercept(p_tgt[b, 0] - p_own[b, j, 0], p_tgt[b, 1] - p_own[b, j, 1], v_tgt[b, 0],
                                          v_tgt[b, 1], max(speed[b, j], 1e-6), max_lead_s)


@njit
def _intercept(r_n, r_e, v_n, v_e, u, max_lead_s):
    """Intercept course (rad) for the relative position r (m), target velocity v (m/s) and own speed u (m/s)."""
    a = (v_n * v_n + v_e * v_e) - u * u
    b = 2.0 * (r_n * v_n + r_e * v_e)
    c = r_n * r_n + r_e * r_e
    disc = b * b - 4.0 * a * c
    t = math.inf
    if abs(a) > 1e-9:  # quadratic: the smaller positive root
        if disc >= 0.0:
            root = math.sqrt(disc)
            for candidate in ((-b - root) / (2.0 * a), (-b + root) / (2.0 * a)):
                if candidate > 0.0:
                    t = min(t, candidate)
    elif b < 0.0:  # |v_tgt| = u: linear
        linear = -c / b
        if linear > 0.0:
            t = linear
    if not math.isfinite(t):  # no intercept: lead pursuit
        t = math.sqrt(c) / u
    lead = min(t, max_lead_s)
    return math.atan2(r_e + v_e * lead, r_n + v_n * lead)
