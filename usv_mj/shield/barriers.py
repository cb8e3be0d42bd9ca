"""Higher-order control barrier functions for position constraints (paper §3.6.2).

The paper's safety function is the squared distance, ``h(x) = ||p||^2 - D_safe^2`` with ``p`` the position of
the own ship relative to an obstacle point. Position has relative degree 2 with respect to forces and rudder
(``u`` first appears in ``h_ddot``), so the first-order condition of §3.6.2 (``L_g h = 0``) cannot constrain
``u``. We use the higher-order CBF of Xiao & Belta (2019, "Control barrier functions for systems with high
relative degree", IEEE CDC), which with linear class-K functions is the exponential CBF of Nguyen & Sreenath
(2016, "Exponential control barrier functions for enforcing high relative-degree safety-critical
constraints", ACC):

    psi_0 = h
    psi_1 = h_dot + k1 * h                    (k1 > 0, 1/s)
    psi_2 = psi_1_dot + k2 * psi_1 >= 0       (k2 > 0, 1/s)

With ``p_ddot = a0 + A1 @ u`` (relative acceleration in control-affine form, supplied by the vessel model):

    h_dot  = 2 p.p_dot
    h_ddot = 2 p_dot.p_dot + 2 p.(a0 + A1 u)
    psi_2  = h_ddot + (k1 + k2) h_dot + k1 k2 h >= 0

which is linear in ``u``. Written as ``G u <= b`` (the QP form of :mod:`usv_mj.shield.qp`):

    G = -2 p^T A1
    b = 2 ||p_dot||^2 + 2 p.a0 + 2 (k1 + k2) p.p_dot + k1 k2 (||p||^2 - D_safe^2)

By default each row is divided by ``2 ||p||`` (a positive scale, so the feasible set is unchanged): ``G``
becomes ``-p_hat^T A1`` and ``b`` an acceleration in m/s^2 along the line of sight, which keeps rows of near
and far obstacles equally conditioned and gives the QP tolerances and the slack penalty a physical unit.

Forward invariance holds for ``{h >= 0} ∩ {psi_1 >= 0}`` (Xiao & Belta, Thm. 4): if the shield starts with
``psi_1 < 0`` (closing fast near the boundary) the constraint drives ``psi_1`` back to positive but ``h`` may
still dip below zero; larger ``k1`` makes ``psi_1 >= 0`` hold earlier, smaller gains make the shield act
earlier and more gently. Actuator bounds can make the row infeasible: the QP then relaxes it (flagged).

Obstacles (positions ``[north, east]`` m, velocities m/s, see :mod:`usv_mj.frames`; any consistent planar
frame works, the barrier is Euclidean):

* static circle: ``p = own - centre``, ``p_dot = own velocity``, the circle's radius folded into ``d_safe``;
* moving vessel: ``p = own - target``, ``p_dot = own - target velocity`` (as observed); the target's
  acceleration is assumed zero, so ``a0, A1`` are the own ship's;
* polygon: the obstacle point is :func:`nearest_point_on_polygon`; pass ``flat=True`` (see
  :func:`hocbf_constraints`), and treat points inside (:func:`points_in_polygon`) as violated.
"""

from __future__ import annotations

import numpy as np

from usv_mj.geometry import polygon_signed_distances

_EPS = 1e-9


def relative_state(own_pos: np.ndarray, own_vel: np.ndarray, obs_pos: np.ndarray,
                   obs_vel: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Relative position and velocity of the own ship with respect to obstacles.

    Args:
        own_pos: Own position ``[north, east]`` (m), shape ``(..., 2)``, e.g. ``(B, 1, 2)``.
        own_vel: Own velocity ``[v_north, v_east]`` (m/s), broadcastable to ``own_pos``.
        obs_pos: Obstacle points (m), e.g. ``(B, K, 2)``.
        obs_vel: Obstacle velocities (m/s) as observed; ``None`` for static obstacles.

    Returns:
        ``(p, p_dot)``, broadcast to a common shape ``(..., 2)``.
    """
    p = np.asarray(own_pos, dtype=float) - np.asarray(obs_pos, dtype=float)
    p_dot = np.asarray(own_vel, dtype=float)
    if obs_vel is not None:
        p_dot = p_dot - np.asarray(obs_vel, dtype=float)
    p, p_dot = np.broadcast_arrays(p, p_dot)
    return p, p_dot


def barrier_value(p: np.ndarray, d_safe: np.ndarray | float) -> np.ndarray:
    """``h = ||p||^2 - d_safe^2`` (m^2), shape ``p.shape[:-1]``; negative inside the safety distance."""
    p = np.asarray(p, dtype=float)
    return np.einsum("...i,...i->...", p, p) - np.square(d_safe)


def hocbf_constraints(p: np.ndarray, p_dot: np.ndarray, a0: np.ndarray, A1: np.ndarray,
                      d_safe: np.ndarray | float, k1: float, k2: float, *, flat: np.ndarray | bool = False,
                      normalize: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """HOCBF rows ``G u <= b`` for ``h = ||p||^2 - d_safe^2`` (Xiao & Belta 2019; paper §3.6.2).

    All arguments broadcast over leading axes, typically ``(B, K)`` constraints for ``B`` envs; see the module
    docstring for the derivation.

    Args:
        p: Relative position own - obstacle (m), ``(..., 2)``.
        p_dot: Relative velocity (m/s), ``(..., 2)``.
        a0: Drift of the relative acceleration, ``p_ddot = a0 + A1 @ u`` (m/s^2), ``(..., 2)``.
        A1: Input matrix of the relative acceleration (m/s^2 per unit of ``u``), ``(..., 2, m)``.
        d_safe: Safety distance (m), scalar or ``(...)``; fold a circle's radius in here.
        k1: Gain of ``psi_1 = h_dot + k1 h`` (1/s), > 0.
        k2: Gain of ``psi_1_dot + k2 psi_1 >= 0`` (1/s), > 0.
        flat: Where true, the obstacle point is the nearest point on a straight edge and ``h_ddot`` uses the
            line-of-sight component ``2 (p_hat.p_dot)^2`` instead of ``2 ||p_dot||^2``. That is exact for a
            straight edge (the Hessian of the squared distance to a line is ``2 n n^T``, not ``2 I``) and
            conservative at a vertex; the point formula would over-estimate ``h_ddot`` by the tangential
            speed squared near an edge, which is unsafe.
        normalize: Divide each row by ``2 ||p||`` (feasible set unchanged, ``b`` in m/s^2).

    Returns:
        ``(G, b)``: rows ``(..., m)`` and bounds ``(...)``; the constraint is ``G @ u <= b``.

    Raises:
        ValueError: On non-positive gains or wrong trailing shapes.
    """
    if not (np.isfinite(k1) and k1 > 0 and np.isfinite(k2) and k2 > 0):
        raise ValueError(f"hocbf_constraints: k1 and k2 must be finite and > 0 (1/s), got k1={k1!r}, k2={k2!r}")
    p, p_dot, a0 = (np.asarray(x, dtype=float) for x in (p, p_dot, a0))
    A1 = np.asarray(A1, dtype=float)
    if p.shape[-1] != 2 or p_dot.shape[-1] != 2 or a0.shape[-1] != 2 or A1.ndim < 2 or A1.shape[-2] != 2:
        raise ValueError(f"hocbf_constraints: expected p, p_dot, a0 (..., 2) and A1 (..., 2, m), got "
                         f"{p.shape}, {p_dot.shape}, {a0.shape}, {A1.shape}")
    pp = np.einsum("...i,...i->...", p, p)
    h = pp - np.square(d_safe)
    h_dot = 2.0 * np.einsum("...i,...i->...", p, p_dot)
    vv = np.einsum("...i,...i->...", p_dot, p_dot)
    if np.any(flat):
        radial = np.einsum("...i,...i->...", p, p_dot) ** 2 / np.maximum(pp, _EPS)
        vv = np.where(flat, radial, vv)
    rows = -2.0 * np.einsum("...i,...ij->...j", p, A1)
    bounds = 2.0 * vv + 2.0 * np.einsum("...i,...i->...", p, a0) + (k1 + k2) * h_dot + k1 * k2 * h
    if normalize:
        scale = 1.0 / np.maximum(2.0 * np.sqrt(pp), _EPS)
        rows = rows * scale[..., None]
        bounds = bounds * scale
    return rows, bounds


def nearest_point_on_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Nearest point on a polygon's boundary to each query point.

    Args:
        points: Query points (m), ``(..., 2)``.
        polygon: Vertices (m), ``(V, 2)`` with ``V >= 2``, in order; the closing edge ``V-1 -> 0`` is implied
            (a repeated first vertex is harmless). Convex or not.

    Returns:
        Nearest boundary points, ``(..., 2)``. For a point inside the polygon this is still the nearest
        boundary point; use :func:`points_in_polygon` to tell inside from outside.
    """
    pts = np.asarray(points, dtype=float)
    poly = np.asarray(polygon, dtype=float)
    if poly.ndim != 2 or poly.shape[1] != 2 or poly.shape[0] < 2 or pts.shape[-1] != 2:
        raise ValueError(f"nearest_point_on_polygon: expected points (..., 2) and polygon (V>=2, 2), got "
                         f"{pts.shape} and {poly.shape}")
    _, nearest = _signed_distances(pts, poly)
    return nearest


def points_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Even-odd (ray casting) inside test, ``(...)`` booleans; points on the boundary may go either way."""
    signed, _ = _signed_distances(np.asarray(points, dtype=float), np.asarray(polygon, dtype=float))
    return np.signbit(signed)


def _signed_distances(points: np.ndarray, polygon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`usv_mj.geometry.polygon_signed_distances` of points ``(..., 2)`` to one polygon ``(V, 2)``: the
    signed distances ``(...)`` (negative inside) and nearest boundary points ``(..., 2)``."""
    signed, nearest = polygon_signed_distances(points.reshape(1, -1, 2), polygon[None, None],
                                               np.full((1, 1), len(polygon)))
    return signed[0, :, 0].reshape(points.shape[:-1]), nearest[0, :, 0].reshape(points.shape)
