"""An independent oracle for the compiled physics kernels: the numpy code they replaced, copied verbatim.

These are the numpy implementations, as they stood before the numba kernels (same equations, same units),
of :func:`usv_mj.sim.hydrodynamics.crossflow_components`, ``acceleration_components`` and
``propulsion_components``, ``CurrentField.velocity_components``, ``Weather.wind_components``,
``World._generalized_acceleration``, ``Sensors.read`` and the counter-based draws of :mod:`usv_mj.sim.rng`.
``tests/test_physics_kernels.py`` checks the kernels against them. The former methods take the object
(``self``) whose attributes they read, so they run on live ``CurrentField`` / ``Weather`` / ``World`` /
``Sensors`` instances (or stand-ins); the only edits are those renames, the calls of the former methods
on each other redirected to these copies, and ``sensor_read`` taking the history in its old order
(index 0 the newest snapshot) and returning (eta, nu). Do not "fix" this file along with the kernels.
"""

from __future__ import annotations

import numpy as np

from usv_mj.geometry import wrap_pi
from usv_mj.sim.weather import RHO_AIR

# --- usv_mj.sim.hydrodynamics -------------------------------------------------------------------------

def crossflow_components(v_r: np.ndarray, r: np.ndarray, hull: HullArrays) -> tuple[np.ndarray, np.ndarray]:
    """Cross-flow sway force Y_h (N) and yaw moment N_h (N·m) by strip theory (Fossen 2021, eq. 6.130).

    Y_h = -sum_i 0.5 rho T C_D |v_r + x_i r| (v_r + x_i r) dx over 21 stations x_i from -L/2 to L/2
    with dx = L/20 (Fossen's crossFlowDrag), N_h the same with the lever x_i.
    """
    v_local = v_r[..., None] + hull.stations * r[..., None]
    strip = -hull.strip_gain * np.abs(v_local) * v_local
    return strip.sum(axis=-1), (strip * hull.stations).sum(axis=-1)


def acceleration_components(u, v, r, u_c, v_c, tau_x, tau_y, tau_n, hull: HullArrays):
    """(u_dot, v_dot, r_dot) from Fossen's equations in relative velocity (module docstring).

    The hot path of the core: every argument is a (B, V) array (m/s, rad/s, N, N·m), and the matrix
    products are written out, with M^-1 applied through its block structure.
    """
    u_r, v_r = u - u_c, v - v_c
    m, mxg = hull.mass, hull.mass * hull.x_g
    y_h, n_h = crossflow_components(v_r, r, hull)
    c13 = hull.y_vdot * v_r + hull.y_rdot * r
    c23 = -hull.x_udot * u_r
    # tau - C_RB(nu_r) nu_r - C_A(nu_r) nu_r - D nu_r - d_nl + tau_crossflow, component by component.
    f_x = tau_x + m * r * v_r + mxg * r * r - c13 * r - hull.d_surge * u_r
    f_y = tau_y - m * r * u_r - c23 * r - hull.d_sway * v_r + y_h
    f_n = (tau_n - mxg * r * u_r + c13 * u_r + c23 * v_r - hull.d_yaw * r
           - hull.d_yaw_quadratic * np.abs(r) * r + n_h)
    inv = hull.mass_matrix_inv
    u_dot = inv[..., 0, 0] * f_x + r * v_c  # + nu_c_dot = [r v_c, -r u_c, 0]
    v_dot = inv[..., 1, 1] * f_y + inv[..., 1, 2] * f_n - r * u_c
    r_dot = inv[..., 2, 1] * f_y + inv[..., 2, 2] * f_n
    return u_dot, v_dot, r_dot


def propulsion_components(shaft_speed: np.ndarray, hull: HullArrays) -> tuple[np.ndarray, np.ndarray]:
    """Surge force X = T_left + T_right (N) and yaw moment N = l (T_left - T_right) (N·m).

    Args:
      shaft_speed: [n_port, n_starboard] (rad/s), (..., 2).
    """
    n = shaft_speed
    thrust = np.where(n > 0.0, hull.k_forward[..., None], hull.k_reverse[..., None]) * n * np.abs(n)
    return thrust[..., 0] + thrust[..., 1], hull.prop_offset * (thrust[..., 0] - thrust[..., 1])


# --- usv_mj.sim.currents.CurrentField ------------------------------------------------------------------

def current_velocity_components(self, north: np.ndarray, east: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Current velocity (v_north, v_east) in m/s at positions north, east (m), each (B, V)."""
    speed, direction = self.speed[:, None], self.direction[:, None]
    c, s = np.cos(direction), np.sin(direction)
    if self.config.shear:
        cross = -s * north + c * east  # distance to the right of the flow axis
        speed = speed + self.config.shear * cross
    v_north, v_east = speed * c, speed * s
    if len(self._eddy_radius):
        d_north = north[..., None] - self._eddy_centre[:, 0]  # (B, V, K)
        d_east = east[..., None] - self._eddy_centre[:, 1]
        rho2 = (d_north**2 + d_east**2) / self._eddy_radius**2
        # Gaussian vortex: tangential speed w (r/R) exp((1 - r^2/R^2)/2), peak w at r = R,
        # clockwise seen from above (north -> east) for w > 0.
        gain = self._eddy_speed * np.exp(0.5 * (1.0 - rho2)) / self._eddy_radius
        v_north = v_north - (gain * d_east).sum(axis=-1)
        v_east = v_east + (gain * d_north).sum(axis=-1)
    return np.broadcast_to(v_north, north.shape), np.broadcast_to(v_east, north.shape)


# --- usv_mj.sim.weather.Weather --------------------------------------------------------------------------

def wind_components(self, u, v, cos_psi, sin_psi, hull) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Wind force (X, Y, N) in the body frame (N, N, N·m) on vessels with body velocity u, v (B, V)."""
    wind = self.wind_velocity()[:, None, :]  # (B, 1, 2) NED
    w_x = cos_psi * wind[..., 0] + sin_psi * wind[..., 1] - u
    w_y = -sin_psi * wind[..., 0] + cos_psi * wind[..., 1] - v
    q = 0.5 * RHO_AIR * (w_x**2 + w_y**2)
    beta = np.arctan2(w_y, w_x)
    cfg = self.config
    return (q * cfg.c_x * hull.frontal_area * np.cos(beta), q * cfg.c_y * hull.lateral_area * np.sin(beta),
            q * cfg.c_n * hull.lateral_area * hull.length * np.sin(2.0 * beta))


# --- usv_mj.sim.rng ------------------------------------------------------------------------------------

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


def _splitmix64(x: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore"):
        z = x + _GOLDEN
        z = (z ^ (z >> np.uint64(30))) * _M1
        z = (z ^ (z >> np.uint64(27))) * _M2
        return z ^ (z >> np.uint64(31))


def uniform(key: np.uint64, sim_ids: np.ndarray, counter: int | np.ndarray, shape: tuple[int, ...] = ()) -> np.ndarray:
    """Uniform numbers in [0, 1), shape (len(sim_ids), *shape), one independent stream per sim.

    ``counter`` is a scalar or one counter per sim (e.g. the sim's episode or step index).
    """
    sim_ids = np.asarray(sim_ids, dtype=np.uint64)
    counter = np.asarray(counter, dtype=np.uint64)
    size = int(np.prod(shape, dtype=np.int64)) if shape else 1
    lanes = np.arange(size, dtype=np.uint64)
    with np.errstate(over="ignore"):
        x = _splitmix64(key ^ _splitmix64(sim_ids * np.uint64(0x100000001B3) + counter))
        bits = _splitmix64(x[:, None] + lanes[None, :] * _GOLDEN)
    values = (bits >> np.uint64(11)).astype(np.float64) * (1.0 / 9007199254740992.0)
    return values.reshape((len(sim_ids), *shape))


def normal(key: np.uint64, sim_ids: np.ndarray, counter: int | np.ndarray, shape: tuple[int, ...] = ()) -> np.ndarray:
    """Standard normal numbers (Box-Muller), shape (len(sim_ids), *shape)."""
    u = uniform(key, sim_ids, counter, (2, *shape))
    u1 = 1.0 - u[:, 0]  # (0, 1]
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u[:, 1])


# --- usv_mj.sim.world.World and usv_mj.sim.sensors.Sensors ----------------------------------------------

def generalized_acceleration(self, x, y, theta, x_dot, y_dot, theta_dot, shaft):
    """Joint accelerations (x_ddot, y_ddot, theta_ddot), each (B, V), from Fossen's nu_dot.

    The state is MuJoCo's (east, north, yaw counter-clockwise from east) and the shaft speeds
    (B, V, 2); with psi = pi/2 - theta, cos(psi) = sin(theta) and sin(psi) = cos(theta).
    """
    c, s = np.sin(theta), np.cos(theta)  # cos(psi), sin(psi)
    u, v, r = c * y_dot + s * x_dot, -s * y_dot + c * x_dot, -theta_dot  # FRD body velocities
    water_n, water_e = current_velocity_components(self.current, y, x)
    water_n, water_e = water_n + self._drift[0], water_e + self._drift[1]
    u_c, v_c = c * water_n + s * water_e, -s * water_n + c * water_e
    tau_x, tau_n = propulsion_components(shaft, self.hull)
    tau_y = 0.0
    if self._windy:
        wind_x, wind_y, wind_n = wind_components(self.weather, u, v, c, s, self.hull)
        tau_x, tau_y, tau_n = tau_x + wind_x, wind_y, tau_n + wind_n
    u_dot, v_dot, r_dot = acceleration_components(u, v, r, u_c, v_c, tau_x, tau_y, tau_n, self.hull)
    # Kinematics eta_dot = R(psi) nu, differentiated.
    n_ddot = c * u_dot - s * v_dot - r * (s * u + c * v)
    e_ddot = s * u_dot + c * v_dot + r * (c * u - s * v)
    return e_ddot, n_ddot, -r_dot


def sensor_read(self, history, advance=None):
    """The delayed, noisy reading of every sim; ``advance`` (B,) bool limits whose noise counters move on."""
    lag = self.latency / self.dt
    j0 = np.floor(lag).astype(np.int64)
    frac = (lag - j0)[:, None, None]
    limit = np.minimum(self._step, self.depth - 1)
    i0 = np.minimum(j0, limit)
    i1 = np.minimum(j0 + 1, limit)
    newer, older = history[i0, self._rows], history[i1, self._rows]
    state = (1.0 - frac) * newer + frac * older
    cfg = self.config
    sigma = np.array([cfg.sigma_position, cfg.sigma_position, np.deg2rad(cfg.sigma_heading_deg),
                      cfg.sigma_velocity, cfg.sigma_velocity, np.deg2rad(cfg.sigma_yaw_rate_deg)])
    if sigma.any():
        noise = normal(self._key, self._sims, self._draws, state.shape[1:])
        self._draws += 1 if advance is None else np.asarray(advance, dtype=np.int64)
        state = state + noise * sigma * self.noise_scale[:, None, None]
    eta = state[..., :3].copy()
    eta[..., 2] = wrap_pi(eta[..., 2])
    return eta, state[..., 3:].copy()
