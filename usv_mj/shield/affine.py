"""Control-affine abstraction of a vessel class for the CBF shield (paper §3.6.1), derived from its hull.

State ``x = [north, east, psi, u, v, r]`` (NED pose, FRD body velocity over ground; m, rad, m/s, rad/s), input
``u = [delta, tau]`` in ``[-1, 1]^2`` (the paper's action, :mod:`usv_mj.vessels.allocation`):

    x_dot = f(x) + g(x) u,
    f(x) = [R(psi) nu ;  M^-1 (tau_0 - C_RB(nu_r) nu_r - C_A(nu_r) nu_r - D nu_r - d_nl(nu_r) + tau_cf) + nu_c_dot]
    g(x) = [0 ;  M^-1 B_u]

with every term of Fossen's 3-DOF model in relative velocity ``nu_r = nu - nu_c`` (Fossen 2021, eq. 6.111 and
Property 8.1; the very :func:`usv_mj.sim.hydrodynamics.acceleration_components` the simulator integrates): rigid-body
Coriolis in the angular-velocity form (eq. 3.63), added-mass Coriolis with the Munk moment (eq. 6.51), linear and
quadratic damping, strip-theory cross-flow drag (eq. 6.130). The current enters through ``nu_r`` when an
observed or estimated current is given, else it is zero. Wind is an unknown disturbance and left out.

**Allocation.** Thrust of one propeller is piecewise linear in its fraction ``f`` (``f_port = tau + delta``,
``f_stbd = tau - delta``, clipped to ``[-1, 1]``): ``T = T_fwd f`` for ``0 <= f <= 1`` with
``T_fwd = k_forward n_max^2``, ``T = T_rev f`` for ``-1 <= f < 0`` with ``T_rev = k_reverse n_min^2`` (the Otter's
``T_rev / T_fwd = 0.56``), constant beyond ``|f| = 1``. Body force ``[X, 0, N] = [T_p + T_s, 0, l (T_p - T_s)]``
is therefore affine in ``u`` on each *piece* (a pair of propeller intervals). Two choices:

* ``reference_action=None`` (the *forward-region gain*): ``tau_0 = 0``, ``B_u = [[0, 2 T_fwd], [0, 0],
  [2 l T_fwd, 0]]``; exact whenever ``0 <= tau +- delta <= 1``. It over-states astern thrust by
  ``T_fwd / T_rev`` (1.8x for every bundled class) and the effect of saturated inputs.
* ``reference_action=a_ref`` (*per-state piecewise*): the Jacobian of the exact map on the piece that contains
  ``a_ref`` (slope ``T_fwd``, ``T_rev`` or 0 per propeller) and an offset ``tau_0`` that makes the model exact at
  ``a_ref`` and hence on its whole piece (what :func:`predict` integrates).

A single linearisation extrapolates optimistically off its piece (a convex thrust map lies above its tangents),
so :class:`usv_mj.shield.vessel.VesselShield` does not use either for its rows: it takes the thrust-level model
(:func:`position_acceleration_thrust`) and writes rows that are exact or conservative on every piece.

**Shaft lag neglected.** The simulator's thrust follows the commanded shaft speed through a first-order lag
``T_n`` (0.1 s Otter, 0.28 s usv16, 0.5 s heavy), so strictly the input has relative degree 3 in position; here
thrust responds instantly. ``bench/affine_error.py`` measures the effect (errors with the shaft starting at a
previous, different command against starting at the held command).

Position: ``p_dot = R2(psi) [u, v]`` and, differentiated, ``p_ddot = R2(psi) ([u_dot, v_dot] + r [-v, u])``,
affine in ``u`` through ``[u_dot, v_dot]`` (:func:`position_acceleration_affine`). ``delta`` reaches
``p_ddot`` only through the sway-yaw coupling ``(M^-1)_{23}`` (``m x_g - Y_rdot``): position has relative degree
2 in ``tau`` but the heading command acts on the path only one derivative later. A look-ahead point
``p + l_a [cos psi, sin psi]`` puts ``r_dot`` (hence ``delta``) into its acceleration.

All functions broadcast over leading batch axes: ``eta``/``nu`` ``(..., 3)`` with hull arrays of shape ``(...)``
(:func:`ego_hull` slices one vessel slot of a world's ``(B, V)`` hull to ``(B,)``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from usv_mj.geometry import ground_velocity
from usv_mj.sim.hydrodynamics import HullArrays, acceleration_components

STATE_NAMES = ("north", "east", "psi", "u", "v", "r")
_INIT_FIELDS = tuple(f.name for f in dataclasses.fields(HullArrays) if f.init)


def ego_hull(hull: HullArrays, slot: int = 0) -> HullArrays:
    """The hull arrays of vessel slot ``slot`` of a ``(B, V)`` :class:`HullArrays`, as ``(B,)`` arrays (a copy)."""
    if hull.mass.ndim != 2:
        raise ValueError(f"ego_hull: expected (B, V) hull arrays, got shape {hull.mass.shape}")
    if not 0 <= slot < hull.mass.shape[1]:
        raise ValueError(f"ego_hull: slot {slot!r} out of range; the hull has {hull.mass.shape[1]} vessel slots")
    return HullArrays(**{name: np.array(getattr(hull, name)[:, slot], dtype=float) for name in _INIT_FIELDS})


def thrust_limits(hull: HullArrays) -> tuple[np.ndarray, np.ndarray]:
    """``(T_fwd, T_rev)``: thrust (N) of one propeller per unit fraction ahead (``k_forward n_max^2``) and astern."""
    return hull.k_forward * hull.n_max**2, hull.k_reverse * hull.n_min**2


def propeller_thrust_exact(action: np.ndarray, hull: HullArrays) -> np.ndarray:
    """Steady thrust ``[T_port, T_stbd]`` (N), ``(..., 2)``, of actions ``[delta, tau]`` under the allocation.

    Equal to ``k n |n|`` at the shaft speeds of :func:`usv_mj.vessels.action_to_shaft_speeds`.
    """
    a = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
    f = np.clip(np.stack([a[..., 1] + a[..., 0], a[..., 1] - a[..., 0]], axis=-1), -1.0, 1.0)
    t_fwd, t_rev = thrust_limits(hull)
    return np.where(f >= 0.0, t_fwd[..., None], t_rev[..., None]) * f


def allocation_piece(action: np.ndarray) -> np.ndarray:
    """Piece of each fraction ``f = tau +- delta``, ``(..., 2)``: 0 ``f < -1``, 1 astern, 2 ahead, 3 ``f > 1``."""
    a = np.asarray(action, dtype=float)
    f = np.stack([a[..., 1] + a[..., 0], a[..., 1] - a[..., 0]], axis=-1)
    return np.where(f > 1.0, 3, np.where(f >= 0.0, 2, np.where(f >= -1.0, 1, 0))).astype(np.int8)


def thrust_affine(hull: HullArrays, reference_action: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Propeller thrusts ``T = t0 + T_u @ u`` (N): ``t0 (..., 2)``, ``T_u (..., 2, 2)`` (rows port/stbd).

    Forward-region gain without ``reference_action``; else the exact map's piece at ``reference_action``
    (``(..., 2)``, clipped to the box first), see the module docstring.
    """
    t_fwd, t_rev = thrust_limits(hull)
    dfdu = np.array([[1.0, 1.0], [-1.0, 1.0]])  # d[f_port, f_stbd] / d[delta, tau]
    if reference_action is None:
        slope = np.stack([t_fwd, t_fwd], axis=-1)
        return np.zeros(slope.shape), slope[..., None] * dfdu
    a = np.clip(np.asarray(reference_action, dtype=float), -1.0, 1.0)
    f = np.stack([a[..., 1] + a[..., 0], a[..., 1] - a[..., 0]], axis=-1)
    slope = np.where(np.abs(f) > 1.0, 0.0, np.where(f >= 0.0, t_fwd[..., None], t_rev[..., None]))
    t0 = propeller_thrust_exact(a, hull) - slope * f
    return t0, slope[..., None] * dfdu


def thrust_mixing(hull: HullArrays) -> np.ndarray:
    """``[X, Y, N] = mix @ [T_port, T_stbd]``: ``mix = [[1, 1], [0, 0], [l, -l]]``, ``(..., 3, 2)``."""
    lever = np.asarray(hull.prop_offset, dtype=float)
    mix = np.zeros(lever.shape + (3, 2))
    mix[..., 0, :] = 1.0
    mix[..., 2, 0], mix[..., 2, 1] = lever, -lever
    return mix


def body_force_affine(hull: HullArrays, reference_action: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Propulsion ``[X, Y, N] = tau_0 + B_u @ u`` (N, N, N·m): ``tau_0 (..., 3)``, ``B_u (..., 3, 2)``."""
    t0, t_u = thrust_affine(hull, reference_action)
    mix = thrust_mixing(hull)
    return np.einsum("...ij,...j->...i", mix, t0), mix @ t_u


def _body_current(psi: np.ndarray, current: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    if current is None:
        zero = np.zeros_like(psi)
        return zero, zero
    current = np.asarray(current, dtype=float)
    c, s = np.cos(psi), np.sin(psi)
    return c * current[..., 0] + s * current[..., 1], -s * current[..., 0] + c * current[..., 1]


def body_acceleration_affine(eta: np.ndarray, nu: np.ndarray, hull: HullArrays, current: np.ndarray | None = None,
                             reference_action: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``nu_dot = d0 + D1 @ u``: drift ``d0 (..., 3)`` (m/s^2, m/s^2, rad/s^2) and ``D1 = M^-1 B_u (..., 3, 2)``.

    Args:
        eta: ``[north, east, psi]`` (m, m, rad), ``(..., 3)``; only ``psi`` is used (to rotate the current).
        nu: ``[u, v, r]`` FRD over ground (m/s, rad/s), ``(..., 3)``.
        hull: Hull arrays of shape ``(...)``.
        current: Observed/estimated water velocity NED ``[v_north, v_east]`` (m/s), ``(..., 2)``; None: still water.
        reference_action: Linearisation point of the allocation (None: forward-region gain).
    """
    eta, nu = np.asarray(eta, dtype=float), np.asarray(nu, dtype=float)
    u_c, v_c = _body_current(eta[..., 2], current)
    tau0, b_u = body_force_affine(hull, reference_action)
    drift = acceleration_components(nu[..., 0], nu[..., 1], nu[..., 2], u_c, v_c, tau0[..., 0], tau0[..., 1],
                                    tau0[..., 2], hull)
    return np.stack(drift, axis=-1), hull.mass_matrix_inv @ b_u


def control_affine(eta: np.ndarray, nu: np.ndarray, hull: HullArrays, current: np.ndarray | None = None,
                   reference_action: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``x_dot = f + g @ u`` of the full state ``x = [north, east, psi, u, v, r]``: ``f (..., 6)``, ``g (..., 6, 2)``.

    Kinematics ``eta_dot = R(psi) nu`` (Fossen 2021, Ch. 2, in 3 DOF) on top of
    :func:`body_acceleration_affine` (same arguments).
    """
    eta, nu = np.asarray(eta, dtype=float), np.asarray(nu, dtype=float)
    d0, d1 = body_acceleration_affine(eta, nu, hull, current, reference_action)
    eta_dot = np.concatenate([ground_velocity(eta, nu), nu[..., 2:3]], axis=-1)
    g = np.concatenate([np.zeros(d1.shape[:-2] + (3, 2)), d1], axis=-2)
    return np.concatenate([eta_dot, d0], axis=-1), g


def _bow_and_starboard(psi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c, s = np.cos(psi), np.sin(psi)
    return np.stack([c, s], -1), np.stack([-s, c], -1)


def position_velocity(eta: np.ndarray, nu: np.ndarray, lookahead: float = 0.0) -> np.ndarray:
    """Velocity over ground NED (m/s), ``(..., 2)``, of the body origin (R(psi) [u, v],
    :func:`usv_mj.geometry.ground_velocity`) or of the point ``lookahead`` m ahead (plus r x lookahead abeam)."""
    eta, nu = np.asarray(eta, dtype=float), np.asarray(nu, dtype=float)
    vel = ground_velocity(eta, nu)
    return vel + lookahead * nu[..., 2:3] * _bow_and_starboard(eta[..., 2])[1] if lookahead else vel


def lookahead_point(eta: np.ndarray, lookahead: float = 0.0) -> np.ndarray:
    """``[north, east]`` (m) of the point ``lookahead`` m ahead of the body origin on the centre line, ``(..., 2)``."""
    eta = np.asarray(eta, dtype=float)
    return eta[..., :2] + lookahead * _bow_and_starboard(eta[..., 2])[0] if lookahead else eta[..., :2].copy()


def position_acceleration_thrust(eta: np.ndarray, nu: np.ndarray, hull: HullArrays, current: np.ndarray | None = None,
                                 *, lookahead: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """``p_ddot = a0 + P @ [T_port, T_stbd]``: the same model per propeller thrust (N), before the allocation.

    Returns ``a0 (..., 2)`` (m/s^2, thrust-free drift) and ``P (..., 2, 2)`` (m/s^2 per N). The shield builds its
    rows from this (each propeller's thrust is piecewise linear and convex in its fraction, see
    :mod:`usv_mj.shield.vessel`).
    """
    eta, nu = np.asarray(eta, dtype=float), np.asarray(nu, dtype=float)
    u_c, v_c = _body_current(eta[..., 2], current)
    zero = np.zeros_like(u_c)
    d0 = np.stack(acceleration_components(nu[..., 0], nu[..., 1], nu[..., 2], u_c, v_c, zero, zero, zero, hull), -1)
    return _position_terms(eta, nu, d0, hull.mass_matrix_inv @ thrust_mixing(hull), lookahead)


def yaw_and_position_thrust(eta: np.ndarray, nu: np.ndarray, hull: HullArrays, current: np.ndarray | None = None
                            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``p_ddot = a0 + P @ T`` of the body origin and ``r_dot = rho0 + rho1 @ T`` per propeller thrust ``T`` (N).

    Returns ``a0 (..., 2)`` (m/s^2), ``P (..., 2, 2)`` (m/s^2 per N), ``rho0 (...)`` (rad/s^2) and ``rho1 (..., 2)``
    (rad/s^2 per N): the inputs of the predictive barrier (:mod:`usv_mj.shield.predictive`).
    """
    eta, nu = np.asarray(eta, dtype=float), np.asarray(nu, dtype=float)
    u_c, v_c = _body_current(eta[..., 2], current)
    zero = np.zeros_like(u_c)
    d0 = np.stack(acceleration_components(nu[..., 0], nu[..., 1], nu[..., 2], u_c, v_c, zero, zero, zero, hull), -1)
    d1 = hull.mass_matrix_inv @ thrust_mixing(hull)
    a0, P = _position_terms(eta, nu, d0, d1, 0.0)
    return a0, P, d0[..., 2], d1[..., 2, :]


def _position_terms(eta, nu, d0, d1, lookahead):
    bow, stbd = _bow_and_starboard(eta[..., 2])
    rot = np.stack([bow, stbd], axis=-1)  # R2(psi): columns bow, starboard
    u, v, r = nu[..., 0], nu[..., 1], nu[..., 2]
    a0 = np.einsum("...ij,...j->...i", rot, d0[..., :2] + r[..., None] * np.stack([-v, u], -1))
    A1 = rot @ d1[..., :2, :]
    if lookahead:
        a0 = a0 + lookahead * (d0[..., 2:3] * stbd - (r * r)[..., None] * bow)
        A1 = A1 + lookahead * stbd[..., :, None] * d1[..., 2:3, :]
    return a0, A1


def position_acceleration_affine(eta: np.ndarray, nu: np.ndarray, hull: HullArrays, current: np.ndarray | None = None,
                                 *, reference_action: np.ndarray | None = None,
                                 lookahead: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """``p_ddot = a0 + A1 @ u`` in NED: ``a0 (..., 2)`` (m/s^2), ``A1 (..., 2, 2)`` (m/s^2 per unit delta, tau).

    ``p_ddot = R2(psi) ([u_dot, v_dot] + r [-v, u])`` (``d/dt R(psi) = R(psi) S(r)``, Fossen 2021, Ch. 2), with
    ``[u_dot, v_dot]`` from :func:`body_acceleration_affine`. With ``lookahead = l_a > 0`` the point
    ``p + l_a b(psi)`` (``b`` the bow direction, ``s`` starboard): ``+ l_a (r_dot s - r^2 b)``.

    At zero velocity and still water ``a0 = 0`` and ``A1 = R2(psi) [M^-1 B_u]_{uv}``; for the Otter heading north
    the surge column is ``2 T_fwd / M_11 = 2 * 0.01108 * 103.93^2 / 60.5 = 3.956`` m/s^2 per unit ``tau``.
    """
    eta, nu = np.asarray(eta, dtype=float), np.asarray(nu, dtype=float)
    d0, d1 = body_acceleration_affine(eta, nu, hull, current, reference_action)
    return _position_terms(eta, nu, d0, d1, lookahead)


def predict(eta: np.ndarray, nu: np.ndarray, hull: HullArrays, action: np.ndarray, horizon: float, *,
            current: np.ndarray | None = None, forward_gain: bool = False,
            dt: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    """Integrate ``x_dot = f(x) + g(x) u`` with ``action`` held for ``horizon`` s (classical RK4, step <= ``dt``).

    The allocation is the exact steady map (the piece of ``action``) unless ``forward_gain``; the shaft lag is
    neglected, as in the shield. Returns ``(eta, nu)`` at the horizon (heading not wrapped).
    """
    x = np.concatenate([np.asarray(eta, dtype=float), np.asarray(nu, dtype=float)], axis=-1)
    a = np.asarray(action, dtype=float)
    ref = None if forward_gain else a
    steps = max(1, int(np.ceil(horizon / dt - 1e-9)))
    h = horizon / steps

    def rate(state):
        f, g = control_affine(state[..., :3], state[..., 3:], hull, current, ref)
        return f + np.einsum("...ij,...j->...i", g, a)

    for _ in range(steps):
        k1 = rate(x)
        k2 = rate(x + 0.5 * h * k1)
        k3 = rate(x + 0.5 * h * k2)
        k4 = rate(x + h * k3)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x[..., :3], x[..., 3:]
