"""Vessel geometry the traffic behaviours need: velocity over ground and the collision-course intercept.

Conventions of :mod:`usv_mj.frames`: positions [north, east] (m), velocities [v_north, v_east] (m/s), courses in
rad clockwise from north; every function broadcasts over leading batch axes.
"""

from __future__ import annotations

import numpy as np


def ground_velocity(eta: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Velocity over ground [v_north, v_east] (m/s) from eta (..., 3) and body nu (..., 3) (eta_dot = R(ψ) nu)."""
    c, s = np.cos(eta[..., 2]), np.sin(eta[..., 2])
    u, v = nu[..., 0], nu[..., 1]
    return np.stack([c * u - s * v, s * u + c * v], axis=-1)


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
    r = np.asarray(p_tgt, float) - np.asarray(p_own, float)
    v = np.asarray(v_tgt, float)
    speed = np.maximum(np.asarray(speed, float), 1e-6)
    a = np.einsum("...i,...i->...", v, v) - speed**2
    b = 2.0 * np.einsum("...i,...i->...", r, v)
    c = np.einsum("...i,...i->...", r, r)
    disc = b * b - 4.0 * a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    quadratic = np.abs(a) > 1e-9
    safe_a = np.where(quadratic, a, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        roots = np.stack([(-b - root) / (2.0 * safe_a), (-b + root) / (2.0 * safe_a),
                          np.where(b < 0.0, -c / np.where(b < 0.0, b, -1.0), np.inf)], axis=-1)
    valid = np.stack([quadratic & (disc >= 0.0)] * 2 + [~quadratic], axis=-1) & (roots > 0.0)
    t = np.min(np.where(valid, roots, np.inf), axis=-1)
    t = np.where(np.isfinite(t), t, np.sqrt(c) / speed)
    aim = r + v * np.minimum(t, max_lead_s)[..., None]
    return np.arctan2(aim[..., 1], aim[..., 0])
