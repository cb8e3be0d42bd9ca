"""Fossen's 3-DOF maneuvering model, batched over (sims, vessels) in compiled loops.

The equations of motion in relative velocity nu_r = nu - nu_c (Fossen 2021, eq. 6.111 and
Property 8.1, irrotational current) are

    M nu_r_dot + C_RB(nu_r) nu_r + C_A(nu_r) nu_r + D nu_r + d_nl(nu_r) = tau + tau_crossflow + tau_env
    nu_dot = nu_r_dot + nu_c_dot,    nu_c_dot = [r v_c, -r u_c, 0]

with M = M_RB + M_A, C_RB in the angular-velocity form (its entries depend on r only, eq. 3.63,
which is what makes writing the rigid-body terms in nu_r exact), C_A(nu_r) including the Munk
moment (X_udot - Y_vdot) u_r v_r (eq. 6.51), linear damping D, quadratic yaw damping, and cross-flow
drag by strip theory (eq. 6.130) with Hoerner's 2-D drag coefficient. nu_c is the current velocity in
the body frame; nu_c_dot holds only the body-frame rotation term (the current field is treated as
uniform around the vessel and slowly varying in time).

Every array of hull parameters has shape (B, V); velocities (B, V, 3) in FRD (m/s, rad/s). The hot
functions (cross-flow, propulsion, nu_dot) are :func:`usv_mj.jit.njit` kernels looping over the vessels
with the arithmetic of the formulas below; the numpy-facing functions broadcast their arguments and call
them. :func:`joint_acceleration_into` is the simulator's per-sub-step entry: the same nu_dot, with the
kinematics to and from MuJoCo's joints, in one pass into preallocated buffers.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from usv_mj.jit import njit, njit_inline
from usv_mj.vessels.params import VesselParams

RHO_CROSSFLOW = 1026.0  # kg/m^3, Fossen's crossFlowDrag
CROSSFLOW_STRIPS = 20  # Fossen's crossFlowDrag: n = 20 strips, 21 stations from -L/2 to L/2
STATION_FRACTIONS = np.linspace(-0.5, 0.5, CROSSFLOW_STRIPS + 1)  # x_i / L


# Hoerner's 2-D cross-flow drag coefficient C_D against B / 2T (Fossen's Hoerner.m, digitised from
# Hoerner 1965 as given by Leite et al. 1998).
_HOERNER_B_2T = np.array([0.0109, 0.1766, 0.3530, 0.4519, 0.4728, 0.4929, 0.4933, 0.5585, 0.6464, 0.8336,
                          0.9880, 1.3081, 1.6392, 1.8600, 2.3129, 2.6000, 3.0088, 3.4508, 3.7379, 4.0031])
_HOERNER_CD = np.array([1.9661, 1.9657, 1.8976, 1.7872, 1.5837, 1.2786, 1.2108, 1.0836, 0.9986, 0.8796,
                        0.8284, 0.7599, 0.6914, 0.6571, 0.6307, 0.5962, 0.5868, 0.5859, 0.5599, 0.5593])


def hoerner_drag_coefficient(beam: np.ndarray | float, draft: np.ndarray | float) -> np.ndarray:
    """Hoerner's 2-D cross-flow drag coefficient at B / (2T) (dimensionless)."""
    return np.interp(np.asarray(beam) / (2.0 * np.asarray(draft)), _HOERNER_B_2T, _HOERNER_CD)


def _flattener(shape: tuple[int, ...]):
    """A function mapping an array (broadcastable to ``shape`` + trailing axes) to a C-contiguous float64
    (n, *trailing) array, n = prod(shape): what the kernels below take."""
    size = int(np.prod(shape, dtype=np.int64))

    def flat(array, *trailing: int) -> np.ndarray:
        full = np.asarray(array, dtype=np.float64)
        if full.shape != shape + trailing:
            full = np.broadcast_to(full, shape + trailing)
        return np.ascontiguousarray(full).reshape((size, *trailing))

    flat.size = size
    return flat


#: Per-sim scale factors that domain randomisation may apply to a hull, by name.
SCALE_NAMES = ("mass", "inertia", "added_mass", "damping", "thrust_gain", "actuator_lag")


@dataclasses.dataclass
class HullArrays:
    """Hydrodynamic parameters of every vessel of every sim, arrays of shape (B, V)."""

    mass: np.ndarray
    x_g: np.ndarray
    inertia_cg: np.ndarray
    x_udot: np.ndarray
    y_vdot: np.ndarray
    n_rdot: np.ndarray
    y_rdot: np.ndarray
    d_surge: np.ndarray
    d_sway: np.ndarray
    d_yaw: np.ndarray
    d_yaw_quadratic: np.ndarray
    length: np.ndarray
    crossflow_gain: np.ndarray
    """0.5 rho T C_D (kg/m^3 · m): cross-flow force per unit length per (m/s)^2."""
    prop_offset: np.ndarray
    k_forward: np.ndarray
    k_reverse: np.ndarray
    n_min: np.ndarray
    n_max: np.ndarray
    shaft_time_constant: np.ndarray
    frontal_area: np.ndarray
    lateral_area: np.ndarray
    mass_matrix_inv: np.ndarray = dataclasses.field(init=False)
    """(B, V, 3, 3) inverse of M = M_RB + M_A."""
    stations: np.ndarray = dataclasses.field(init=False)
    """(B, V, 21) cross-flow stations x_i (m) from -L/2 to L/2."""
    strip_gain: np.ndarray = dataclasses.field(init=False)
    """(B, V, 1) 0.5 rho T C_D dx of one strip."""

    def __post_init__(self) -> None:
        self.mass_matrix_inv = np.linalg.inv(self.mass_matrix())
        self.stations = self.length[..., None] * STATION_FRACTIONS
        self.strip_gain = (self.crossflow_gain * self.length / CROSSFLOW_STRIPS)[..., None]

    def assign_rows(self, rows: np.ndarray, other: HullArrays) -> None:
        """Overwrite the sims ``rows`` with the (len(rows), V) arrays of ``other``."""
        for field in dataclasses.fields(self):
            getattr(self, field.name)[rows] = getattr(other, field.name)

    @classmethod
    def from_params(cls, vessels: Sequence[VesselParams] | Sequence[Sequence[VesselParams]], num_sims: int,
                    scales: dict[str, np.ndarray] | None = None) -> HullArrays:
        """Hull arrays for ``num_sims`` sims of the vessel slots ``vessels``.

        Args:
          vessels: one parameter set per vessel slot (V), shared by every sim; or a table of B rows of V
            parameter sets, a class per sim and slot.
          num_sims: B.
          scales: optional multiplicative factors per name of :data:`SCALE_NAMES`, each (B, V). Mass
            scales the rigid-body mass, inertia the rigid-body yaw inertia, added_mass all added-mass
            derivatives, damping every damping coefficient, thrust_gain both thrust coefficients and
            actuator_lag the shaft time constant.
        """
        scales = dict(scales or {})
        unknown = set(scales) - set(SCALE_NAMES)
        if unknown:
            raise ValueError(f"unknown hull scale(s) {sorted(unknown)}; allowed: {SCALE_NAMES}")
        table = [list(row) for row in vessels] if vessels and not isinstance(vessels[0], VesselParams) else None
        num_vessels = len(table[0]) if table else len(vessels)
        shape = (num_sims, num_vessels)
        if table is not None and (len(table) != num_sims or any(len(row) != num_vessels for row in table)):
            raise ValueError(f"a vessel table must have {num_sims} rows of {num_vessels} vessels")

        def column(name: str) -> np.ndarray:
            if table is not None:
                return np.array([[getattr(p, name) for p in row] for row in table], dtype=float)
            return np.broadcast_to(np.array([getattr(p, name) for p in vessels], dtype=float), shape).copy()

        def factor(name: str) -> np.ndarray:
            value = np.broadcast_to(np.asarray(scales.get(name, 1.0), dtype=float), shape)
            if not (np.isfinite(value).all() and (value > 0).all()):
                raise ValueError(f"hull scale {name!r} must be finite and > 0 everywhere")
            return value

        draft = column("draft") * factor("mass")
        cd = hoerner_drag_coefficient(column("pontoon_beam"), draft)
        return cls(
            mass=column("mass") * factor("mass"),
            x_g=column("x_g"),
            inertia_cg=column("inertia_cg") * factor("inertia"),
            x_udot=column("x_udot") * factor("added_mass"),
            y_vdot=column("y_vdot") * factor("added_mass"),
            n_rdot=column("n_rdot") * factor("added_mass"),
            y_rdot=column("y_rdot") * factor("added_mass"),
            d_surge=column("d_surge") * factor("damping"),
            d_sway=column("d_sway") * factor("damping"),
            d_yaw=column("d_yaw") * factor("damping"),
            d_yaw_quadratic=column("d_yaw_quadratic") * factor("damping"),
            length=column("length"),
            crossflow_gain=0.5 * RHO_CROSSFLOW * draft * cd * factor("damping"),
            prop_offset=column("prop_offset"),
            k_forward=column("k_forward") * factor("thrust_gain"),
            k_reverse=column("k_reverse") * factor("thrust_gain"),
            n_min=column("n_min"),
            n_max=column("n_max"),
            shaft_time_constant=column("shaft_time_constant") * factor("actuator_lag"),
            frontal_area=column("frontal_area"),
            lateral_area=column("lateral_area"),
        )

    def mass_matrix(self) -> np.ndarray:
        """M = M_RB + M_A about CO, (B, V, 3, 3) (Fossen 2021, eqs. 3.44 and 6.50)."""
        m, mxg = self.mass, self.mass * self.x_g
        matrix = np.zeros(self.mass.shape + (3, 3))
        matrix[..., 0, 0] = m - self.x_udot
        matrix[..., 1, 1] = m - self.y_vdot
        matrix[..., 1, 2] = matrix[..., 2, 1] = mxg - self.y_rdot
        matrix[..., 2, 2] = self.inertia_cg + m * self.x_g**2 - self.n_rdot
        return matrix


def coriolis_rigid_body(nu: np.ndarray, mass: np.ndarray, x_g: np.ndarray) -> np.ndarray:
    """C_RB(nu) in the angular-velocity form (Fossen 2021, eq. 3.63), (..., 3, 3).

    C_RB = [[0, -m r, -m x_g r], [m r, 0, 0], [m x_g r, 0, 0]]: it depends on the yaw rate only, so
    it vanishes at r = 0 whatever the linear velocities (Property 8.1 relies on this).
    """
    r = nu[..., 2]
    matrix = np.zeros(nu.shape[:-1] + (3, 3))
    matrix[..., 0, 1] = -mass * r
    matrix[..., 0, 2] = -mass * x_g * r
    matrix[..., 1, 0] = mass * r
    matrix[..., 2, 0] = mass * x_g * r
    return matrix


def coriolis_added_mass(nu_r: np.ndarray, hull: HullArrays) -> np.ndarray:
    """C_A(nu_r) (Fossen 2021, eq. 6.51 in 3 DOF), (..., 3, 3); its yaw row holds the Munk moment."""
    u_r, v_r, r = nu_r[..., 0], nu_r[..., 1], nu_r[..., 2]
    c13 = hull.y_vdot * v_r + hull.y_rdot * r
    c23 = -hull.x_udot * u_r
    matrix = np.zeros(nu_r.shape[:-1] + (3, 3))
    matrix[..., 0, 2] = c13
    matrix[..., 1, 2] = c23
    matrix[..., 2, 0] = -c13
    matrix[..., 2, 1] = -c23
    return matrix


@njit_inline
def _strip_sum(v_r, r, length, strip_gain):
    """Y_h and N_h of one vessel: the 21-station sums of :func:`crossflow_components` (the stations x_i are
    those of ``HullArrays.stations``, recomputed here rather than read from memory)."""
    y_h = 0.0
    n_h = 0.0
    for fraction in STATION_FRACTIONS:
        x = length * fraction
        v_local = v_r + x * r
        strip = -strip_gain * abs(v_local) * v_local
        y_h += strip
        n_h += strip * x
    return y_h, n_h


@njit_inline
def _propulsion(n_port, n_starboard, k_forward, k_reverse, prop_offset):
    """X and N of one vessel (see :func:`propulsion_components`)."""
    t_port = (k_forward if n_port > 0.0 else k_reverse) * n_port * abs(n_port)
    t_starboard = (k_forward if n_starboard > 0.0 else k_reverse) * n_starboard * abs(n_starboard)
    return t_port + t_starboard, prop_offset * (t_port - t_starboard)


@njit_inline
def _nu_dot(i, u, v, r, u_c, v_c, f_x, f_y, f_n, hull):
    """nu_dot of vessel i under the generalized force [f_x, f_y, f_n] (module docstring); ``hull`` holds
    the (n,) arrays of :func:`_hull_columns` (mass_matrix_inv (n, 3, 3))."""
    mass, x_g, x_udot, y_vdot, y_rdot, d_surge, d_sway, d_yaw, d_yaw_quadratic, length, strip_gain, inv = hull[:12]
    u_r, v_r = u - u_c, v - v_c
    m, mxg = mass[i], mass[i] * x_g[i]
    y_h, n_h = _strip_sum(v_r, r, length[i], strip_gain[i])
    c13 = y_vdot[i] * v_r + y_rdot[i] * r
    c23 = -x_udot[i] * u_r
    # tau - C_RB(nu_r) nu_r - C_A(nu_r) nu_r - D nu_r - d_nl + tau_crossflow, component by component.
    f_x = f_x + m * r * v_r + mxg * r * r - c13 * r - d_surge[i] * u_r
    f_y = f_y - m * r * u_r - c23 * r - d_sway[i] * v_r + y_h
    f_n = f_n - mxg * r * u_r + c13 * u_r + c23 * v_r - d_yaw[i] * r - d_yaw_quadratic[i] * abs(r) * r + n_h
    u_dot = inv[i, 0, 0] * f_x + r * v_c  # + nu_c_dot = [r v_c, -r u_c, 0]
    v_dot = inv[i, 1, 1] * f_y + inv[i, 1, 2] * f_n - r * u_c
    r_dot = inv[i, 2, 1] * f_y + inv[i, 2, 2] * f_n
    return u_dot, v_dot, r_dot


@njit
def _crossflow_kernel(v_r, r, length, strip_gain, out):
    """(2, n) out = [Y_h, N_h] of n vessels: v_r, r, length, strip_gain (n,)."""
    for i in range(v_r.shape[0]):
        out[0, i], out[1, i] = _strip_sum(v_r[i], r[i], length[i], strip_gain[i])


@njit
def _propulsion_kernel(n_port, n_starboard, k_forward, k_reverse, prop_offset, out):
    """(2, n) out = [X, N] of n vessels from their shaft speeds (n,) (see :func:`propulsion_components`)."""
    for i in range(n_port.shape[0]):
        out[0, i], out[1, i] = _propulsion(n_port[i], n_starboard[i], k_forward[i], k_reverse[i], prop_offset[i])


@njit
def _acceleration_kernel(u, v, r, u_c, v_c, tau_x, tau_y, tau_n, hull, out):
    """(3, n) out = nu_dot of n vessels (see :func:`acceleration_components`); every input is (n,)."""
    for i in range(u.shape[0]):
        out[0, i], out[1, i], out[2, i] = _nu_dot(i, u[i], v[i], r[i], u_c[i], v_c[i], tau_x[i], tau_y[i], tau_n[i],
                                                  hull)


@njit
def _joint_acceleration_kernel(theta, x_dot, y_dot, theta_dot, water_north, water_east, drift_north, drift_east,
                               n_port, n_starboard, wind_x, wind_y, wind_n, hull, accel, trig):
    """(3, n) accel = [x_ddot, y_ddot, theta_ddot] and (2, n) trig = [cos psi, sin psi] of n vessels in
    MuJoCo's planar joints (see :func:`joint_acceleration_into`); empty wind arrays (0,) mean no wind.

    The sines and cosines get a loop of their own, which lets LLVM vectorize the other over the vessels
    (lane by lane the same arithmetic, so the same bits as the scalar loop); one-dimensional inputs matter
    as well (with (n, 2) shaft speeds the loop runs at half the speed).
    """
    k_forward, k_reverse, prop_offset = hull[12:]
    windy = wind_x.shape[0] > 0
    for i in range(theta.shape[0]):
        trig[0, i], trig[1, i] = np.sin(theta[i]), np.cos(theta[i])  # cos(psi), sin(psi) with psi = pi/2 - theta
    for i in range(theta.shape[0]):
        c, s = trig[0, i], trig[1, i]
        u, v, r = c * y_dot[i] + s * x_dot[i], -s * y_dot[i] + c * x_dot[i], -theta_dot[i]  # nu = R(psi)^T eta_dot
        water_n, water_e = water_north[i] + drift_north, water_east[i] + drift_east
        u_c, v_c = c * water_n + s * water_e, -s * water_n + c * water_e
        f_x, f_n = _propulsion(n_port[i], n_starboard[i], k_forward[i], k_reverse[i], prop_offset[i])
        f_y = 0.0
        if windy:
            f_x, f_y, f_n = f_x + wind_x[i], wind_y[i], f_n + wind_n[i]
        u_dot, v_dot, r_dot = _nu_dot(i, u, v, r, u_c, v_c, f_x, f_y, f_n, hull)
        # eta_dot = R(psi) nu, differentiated: eta_ddot = R(psi) nu_dot + r R'(psi) nu.
        accel[0, i] = s * u_dot + c * v_dot + r * (c * u - s * v)  # east
        accel[1, i] = c * u_dot - s * v_dot - r * (s * u + c * v)  # north
        accel[2, i] = -r_dot


def _hull_columns(hull: HullArrays, flat) -> tuple[np.ndarray, ...]:
    """The hull arrays the kernels take, each mapped through ``flat`` to (n,) (mass_matrix_inv (n, 3, 3))."""
    return (flat(hull.mass), flat(hull.x_g), flat(hull.x_udot), flat(hull.y_vdot), flat(hull.y_rdot),
            flat(hull.d_surge), flat(hull.d_sway), flat(hull.d_yaw), flat(hull.d_yaw_quadratic), flat(hull.length),
            flat(hull.strip_gain, 1).reshape(-1), flat(hull.mass_matrix_inv, 3, 3), flat(hull.k_forward),
            flat(hull.k_reverse), flat(hull.prop_offset))


def crossflow_components(v_r: np.ndarray, r: np.ndarray, hull: HullArrays) -> tuple[np.ndarray, np.ndarray]:
    """Cross-flow sway force Y_h (N) and yaw moment N_h (N·m) by strip theory (Fossen 2021, eq. 6.130).

    Y_h = -sum_i 0.5 rho T C_D |v_r + x_i r| (v_r + x_i r) dx over 21 stations x_i from -L/2 to L/2
    with dx = L/20 (Fossen's crossFlowDrag), N_h the same with the lever x_i.
    """
    shape = np.broadcast_shapes(np.shape(v_r), np.shape(r), hull.length.shape)
    flat = _flattener(shape)
    out = np.empty((2, flat.size))
    _crossflow_kernel(flat(v_r), flat(r), flat(hull.length), flat(hull.strip_gain, 1).reshape(-1), out)
    return out[0].reshape(shape), out[1].reshape(shape)


def crossflow_drag(nu_r: np.ndarray, hull: HullArrays) -> np.ndarray:
    """tau_crossflow = [0, Y_h, N_h] (see :func:`crossflow_components`), (..., 3)."""
    y_h, n_h = crossflow_components(nu_r[..., 1], nu_r[..., 2], hull)
    return np.stack([np.zeros_like(y_h), y_h, n_h], axis=-1)


def propulsion_components(shaft_speed: np.ndarray, hull: HullArrays) -> tuple[np.ndarray, np.ndarray]:
    """Surge force X = T_left + T_right (N) and yaw moment N = l (T_left - T_right) (N·m).

    Each propeller's thrust is T = k n |n| with k = k_forward for n > 0, else k_reverse.

    Args:
      shaft_speed: [n_port, n_starboard] (rad/s), (..., 2).
    """
    shape = np.broadcast_shapes(np.shape(shaft_speed)[:-1], hull.k_forward.shape)
    flat = _flattener(shape)
    out = np.empty((2, flat.size))
    shafts = np.ascontiguousarray(flat(shaft_speed, 2).T)
    _propulsion_kernel(shafts[0], shafts[1], flat(hull.k_forward), flat(hull.k_reverse), flat(hull.prop_offset), out)
    return out[0].reshape(shape), out[1].reshape(shape)


def propulsion_force(shaft_speed: np.ndarray, hull: HullArrays) -> np.ndarray:
    """tau = [X, 0, N] from shaft speeds (..., 2) in rad/s (see :func:`propulsion_components`)."""
    x, n = propulsion_components(shaft_speed, hull)
    return np.stack([x, np.zeros_like(x), n], axis=-1)


def acceleration_components(u, v, r, u_c, v_c, tau_x, tau_y, tau_n, hull: HullArrays):
    """(u_dot, v_dot, r_dot) from Fossen's equations in relative velocity (module docstring).

    The hot path of the core: every argument is a (B, V) array (m/s, rad/s, N, N·m), and the matrix
    products are written out, with M^-1 applied through its block structure, in one compiled loop
    over the vessels (the arguments broadcast against each other and the hull's shape).
    """
    inputs = (u, v, r, u_c, v_c, tau_x, tau_y, tau_n)
    shape = np.broadcast_shapes(*(np.shape(a) for a in inputs), hull.mass.shape)
    flat = _flattener(shape)
    out = np.empty((3, flat.size))
    _acceleration_kernel(*(flat(a) for a in inputs), _hull_columns(hull, flat), out)
    return out[0].reshape(shape), out[1].reshape(shape), out[2].reshape(shape)


def joint_acceleration_into(state: np.ndarray, water: np.ndarray, drift: np.ndarray, shaft_speed: np.ndarray,
                            wind: np.ndarray | None, hull: HullArrays, accel: np.ndarray, trig: np.ndarray) -> None:
    """Fossen's model in MuJoCo's planar joint coordinates: the joint accelerations of every vessel.

    With psi = pi/2 - theta (:mod:`usv_mj.frames`), nu = R(psi)^T eta_dot and nu_c = R(psi)^T (water +
    drift); nu_dot is that of :func:`acceleration_components` under tau = propulsion (+ wind), and the
    joint acceleration is eta_ddot = R(psi) nu_dot + r R'(psi) nu. The simulator's hot path: every array
    is a C-contiguous float64 work buffer of the hull's shape (B, V) (not checked).

    Args:
      state: joint state (6, B, V) [x, y, theta, x_dot, y_dot, theta_dot] (east, north, yaw
        counter-clockwise from east; m, rad, m/s, rad/s).
      water: current velocity NED (2, B, V) [v_north, v_east] (m/s) at the vessels; drift: a uniform
        NED velocity (2,) (wave drift) added to it.
      shaft_speed: lagged shaft speeds (2, B, V) [n_port, n_starboard] (rad/s).
      wind: wind force (3, B, V) [X, Y, N] (N, N, N·m), or None.
      accel: receives [x_ddot, y_ddot, theta_ddot] (3, B, V).
      trig: receives [cos psi, sin psi] = [sin theta, cos theta] (2, B, V).
    """
    n = hull.mass.size
    x_dot, y_dot, theta, theta_dot = state[3].reshape(n), state[4].reshape(n), state[2].reshape(n), state[5].reshape(n)
    wind_x, wind_y, wind_n = (_NONE, _NONE, _NONE) if wind is None else wind.reshape(3, n)
    _joint_acceleration_kernel(theta, x_dot, y_dot, theta_dot, *water.reshape(2, n), drift[0], drift[1],
                               *shaft_speed.reshape(2, n), wind_x, wind_y, wind_n,
                               _hull_columns(hull, lambda a, *trailing: a.reshape((n, *trailing))),
                               accel.reshape(3, n), trig.reshape(2, n))


_NONE = np.empty(0)


def body_acceleration(nu: np.ndarray, nu_c: np.ndarray, tau: np.ndarray, hull: HullArrays) -> np.ndarray:
    """nu_dot (m/s^2, rad/s^2), (B, V, 3), from Fossen's equations in relative velocity (module doc).

    Args:
      nu: body velocities [u, v, r] (FRD), (B, V, 3).
      nu_c: current velocity in the body frame [u_c, v_c, 0], (B, V, 3).
      tau: external generalized forces (propulsion, wind, waves) [X, Y, N], (B, V, 3).
      hull: the hull parameters.
    """
    return np.stack(acceleration_components(nu[..., 0], nu[..., 1], nu[..., 2], nu_c[..., 0], nu_c[..., 1],
                                            tau[..., 0], tau[..., 1], tau[..., 2], hull), axis=-1)


def damping_force(nu_r: np.ndarray, hull: HullArrays) -> np.ndarray:
    """Total dissipative force D nu_r + d_nl(nu_r) - tau_crossflow (N, N, N·m), (..., 3).

    Linear damping plus quadratic yaw damping d |r| r (Fossen's Otter) plus cross-flow drag.
    """
    force = np.stack([hull.d_surge * nu_r[..., 0], hull.d_sway * nu_r[..., 1],
                      hull.d_yaw * nu_r[..., 2] + hull.d_yaw_quadratic * np.abs(nu_r[..., 2]) * nu_r[..., 2]],
                     axis=-1)
    return force - crossflow_drag(nu_r, hull)
