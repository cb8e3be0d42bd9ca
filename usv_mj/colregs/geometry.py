"""Relative geometry between vessels: range, relative bearing and the closest point of approach.

All positions are NED ``[north, east]`` in metres, velocities ``[v_north, v_east]`` in m/s (see
:mod:`usv_mj.frames`), headings in rad clockwise from north. Every function broadcasts over leading batch
axes: own-ship arrays shaped ``(B, 1, 2)`` against targets shaped ``(B, N, 2)`` give ``(B, N)`` results.

Compiled (:mod:`usv_mj.jit`): the CPA of one pair, :func:`cpa_pair`, is a scalar kernel that the batched kernels
of the TRG and the task layer call per entity pair; :func:`cpa` runs it over the broadcast pairs in one loop.
"""

from __future__ import annotations

import math

import numpy as np

from usv_mj.frames import wrap_pi
from usv_mj.jit import njit

#: Relative speed (m/s) below which two vessels are treated as having no relative motion.
RELATIVE_SPEED_EPS = 1e-6


def target_range(p_own: np.ndarray, p_tgt: np.ndarray) -> np.ndarray:
    """Centre-to-centre distance (m) between own ship and target, shape ``(...)``."""
    return np.linalg.norm(np.asarray(p_tgt, float) - np.asarray(p_own, float), axis=-1)


def true_bearing(p_own: np.ndarray, p_tgt: np.ndarray) -> np.ndarray:
    """True bearing (rad, clockwise from north, in [-pi, pi)) of the target as seen from own ship.

    Coincident positions give bearing 0 (north), by ``arctan2(0, 0) = 0``.
    """
    d = np.asarray(p_tgt, float) - np.asarray(p_own, float)
    return wrap_pi(np.arctan2(d[..., 1], d[..., 0]))


def relative_bearing(p_own: np.ndarray, psi_own: np.ndarray, p_tgt: np.ndarray) -> np.ndarray:
    """Relative bearing (rad) of the target from own ship's bow, clockwise (starboard positive), in [-pi, pi).

    Args:
        p_own: Own position ``[north, east]`` (m), shape ``(..., 2)``.
        psi_own: Own heading (rad, clockwise from north), shape ``(...)``.
        p_tgt: Target position ``[north, east]`` (m), shape ``(..., 2)``.

    Returns:
        Relative bearing in rad; +pi/2 is abeam to starboard, -pi/2 abeam to port, -pi dead astern.
    """
    return wrap_pi(true_bearing(p_own, p_tgt) - np.asarray(psi_own, float))


def cpa(
    p_own: np.ndarray,
    v_own: np.ndarray,
    p_tgt: np.ndarray,
    v_tgt: np.ndarray,
    eps: float = RELATIVE_SPEED_EPS,
) -> tuple[np.ndarray, np.ndarray]:
    """Time and distance at the closest point of approach, assuming both vessels hold course and speed.

    With relative position ``r = p_tgt - p_own`` and relative velocity ``v = v_tgt - v_own``,
    ``tcpa = -(r . v) / |v|^2`` and ``dcpa = |r + v tcpa|``.

    Conventions:
        * **Opening targets** (range already increasing) get a **negative** ``tcpa``: the CPA lies in the
          past of the straight-line extrapolation, and ``dcpa`` is the distance at that past CPA (so it may be
          smaller than the current range). Use :func:`is_closing` to tell closing from opening.
        * **No relative motion** (``|v| < eps``): ``tcpa = +inf`` and ``dcpa`` = the current range.

    Args:
        p_own: Own position ``[north, east]`` (m), shape ``(..., 2)``.
        v_own: Own velocity over ground ``[v_north, v_east]`` (m/s), shape ``(..., 2)``.
        p_tgt: Target position (m), shape ``(..., 2)``, broadcast against ``p_own``.
        v_tgt: Target velocity (m/s), shape ``(..., 2)``.
        eps: Relative speed (m/s) below which the vessels are treated as relatively at rest.

    Returns:
        ``(tcpa, dcpa)`` in s and m, each shaped like the broadcast batch axes.
    """
    r = np.asarray(p_tgt, float) - np.asarray(p_own, float)
    v = np.asarray(v_tgt, float) - np.asarray(v_own, float)
    shape = r.shape
    if v.shape != shape:  # (np.broadcast_to is slow: only where needed)
        shape = np.broadcast(r, v).shape
        r, v = np.broadcast_to(r, shape), np.broadcast_to(v, shape)
    r, v = np.ascontiguousarray(r).reshape(-1, 2), np.ascontiguousarray(v).reshape(-1, 2)
    tcpa, dcpa = np.empty(len(r)), np.empty(len(r))
    _cpa_kernel(r, v, float(eps), tcpa, dcpa)
    return tcpa.reshape(shape[:-1]), dcpa.reshape(shape[:-1])


@njit
def cpa_pair(r_n: float, r_e: float, v_n: float, v_e: float, eps: float) -> tuple[float, float]:
    """``(tcpa, dcpa)`` (s, m) of one pair from its relative position (m) and velocity (m/s), as :func:`cpa`."""
    vv = v_n * v_n + v_e * v_e
    tcpa = -(r_n * v_n + r_e * v_e) / vv if vv >= eps * eps else math.inf
    t = tcpa if vv >= eps * eps else 0.0
    d_n, d_e = r_n + v_n * t, r_e + v_e * t
    return tcpa, math.sqrt(d_n * d_n + d_e * d_e)  # not hypot: 10x slower, and the metres never overflow


@njit
def _cpa_kernel(r, v, eps, tcpa, dcpa):
    """:func:`cpa_pair` over flat pairs: relative positions ``r`` and velocities ``v`` (n, 2) -> (n,) outputs."""
    for i in range(r.shape[0]):
        tcpa[i], dcpa[i] = cpa_pair(r[i, 0], r[i, 1], v[i, 0], v[i, 1], eps)


def is_closing(tcpa: np.ndarray) -> np.ndarray:
    """True where the CPA lies in the future (``0 < tcpa < inf``): the range is decreasing."""
    tcpa = np.asarray(tcpa, float)
    return (tcpa > 0.0) & np.isfinite(tcpa)
