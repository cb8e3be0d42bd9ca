"""Frame conventions, in one place.

Three frames meet in this toolkit:

* **MuJoCo world** (z up): ``x`` east, ``y`` north, yaw angle ``theta`` counter-clockwise from east.
  A vessel's generalized coordinates are ``qpos = [x, y, theta]`` (slide x, slide y, hinge z) and
  ``qvel = [x_dot, y_dot, theta_dot]``, all in the world frame.
* **NED / FRD** (Fossen 2021, Ch. 2): ``eta = [north, east, psi]`` with heading ``psi`` clockwise from
  north, and body velocities ``nu = [u, v, r]``: surge forward, sway to starboard, yaw rate positive to
  starboard. Fossen's equations of motion are written in these.
* **Nautical** (every user-facing output): north/east in metres, heading and course in degrees
  clockwise from north in [0, 360), relative bearing in degrees clockwise from the bow (starboard
  positive), yaw rate in deg/s positive to starboard.

The maps between them are exact: ``psi = pi/2 - theta``, ``north = y``, ``east = x``; MuJoCo's body
y axis points to port, so FRD sway is ``-v_flu`` and FRD yaw rate is ``-theta_dot``.
All functions broadcast over leading batch axes. The planar primitives used in every frame (angle wrapping, the
rotation R(psi), CPA, polygon distances) are in :mod:`usv_mj.geometry`.
"""

from __future__ import annotations

import numpy as np

from usv_mj.geometry import wrap_pi
from usv_mj.jit import njit

HALF_PI = 0.5 * np.pi


def heading_from_theta(theta: np.ndarray | float) -> np.ndarray:
    """NED heading psi (rad, clockwise from north, wrapped to [-pi, pi)) from MuJoCo yaw theta."""
    return wrap_pi(HALF_PI - np.asarray(theta))


def theta_from_heading(psi: np.ndarray | float) -> np.ndarray:
    """MuJoCo yaw theta (rad, counter-clockwise from east) from NED heading psi (rad)."""
    return HALF_PI - np.asarray(psi)


def eta_from_qpos(qpos: np.ndarray) -> np.ndarray:
    """NED pose ``eta = [north, east, psi]`` from MuJoCo ``qpos = [x, y, theta]``, shape (..., 3)."""
    qpos = np.asarray(qpos)
    return np.stack([qpos[..., 1], qpos[..., 0], heading_from_theta(qpos[..., 2])], axis=-1)


def qpos_from_eta(eta: np.ndarray) -> np.ndarray:
    """MuJoCo ``qpos = [x, y, theta]`` from NED pose ``eta = [north, east, psi]``, shape (..., 3)."""
    eta = np.asarray(eta)
    return np.stack([eta[..., 1], eta[..., 0], theta_from_heading(eta[..., 2])], axis=-1)


def nu_from_qvel(qvel: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Body velocities ``nu = [u, v, r]`` (FRD, m/s and rad/s) from MuJoCo world ``qvel`` and yaw.

    Implements the inverse of Fossen's kinematics eta_dot = R(psi) nu (eq. 2.x) in MuJoCo's frame.
    """
    qvel = np.asarray(qvel)
    psi = HALF_PI - np.asarray(theta)
    n_dot, e_dot = qvel[..., 1], qvel[..., 0]
    c, s = np.cos(psi), np.sin(psi)
    u = c * n_dot + s * e_dot
    v = -s * n_dot + c * e_dot
    return np.stack([u, v, -qvel[..., 2]], axis=-1)


def qvel_from_nu(nu: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """MuJoCo world ``qvel = [x_dot, y_dot, theta_dot]`` from body ``nu = [u, v, r]`` (FRD)."""
    nu = np.asarray(nu)
    psi = HALF_PI - np.asarray(theta)
    c, s = np.cos(psi), np.sin(psi)
    n_dot = c * nu[..., 0] - s * nu[..., 1]
    e_dot = s * nu[..., 0] + c * nu[..., 1]
    return np.stack([e_dot, n_dot, -nu[..., 2]], axis=-1)


def ned_velocity_from_speed_course(speed: np.ndarray, course: np.ndarray) -> np.ndarray:
    """NED velocity ``[v_north, v_east]`` (m/s) from speed (m/s) and course (rad, clockwise from north)."""
    speed, course = np.asarray(speed), np.asarray(course)
    return np.stack([speed * np.cos(course), speed * np.sin(course)], axis=-1)


# --------------------------------------------------------------------------------------------------
# Compiled conversions of the batched core (usv_mj.sim.world): MuJoCo's joint state to planar work arrays
# (k, B, V) and on to the body frame.
@njit
def joint_state(qpos, qvel, act, state, shaft):
    """state (6, B, V) = [x, y, theta, x_dot, y_dot, theta_dot] and shaft (2, B, V) = [port, starboard] from
    MuJoCo's qpos, qvel (B, 3V: columns 3j..3j+2 of vessel j) and act (B, 2V: columns 2j, 2j+1), views
    with a row stride of one sim's data. Returns whether every value is finite."""
    finite = True
    for b in range(state.shape[1]):
        for j in range(state.shape[2]):
            for k in range(3):
                state[k, b, j] = qpos[b, 3 * j + k]
                state[3 + k, b, j] = qvel[b, 3 * j + k]
                finite &= np.isfinite(state[k, b, j]) & np.isfinite(state[3 + k, b, j])
            for k in range(2):
                shaft[k, b, j] = act[b, 2 * j + k]
                finite &= np.isfinite(shaft[k, b, j])
    return finite


@njit
def body_frame(state, water, drift_north, drift_east, body):
    """body (7, B, V) = [cos psi, sin psi, u, v, r, u_c, v_c] from the joint state (6, B, V) of
    :func:`joint_state`: the FRD velocities of each vessel and of the water (current ``water`` (2, B, V)
    NED plus the drift), nu = R(psi)^T eta_dot, with cos(psi) = sin(theta) and sin(psi) = cos(theta)."""
    for b in range(state.shape[1]):
        for j in range(state.shape[2]):
            theta, x_dot, y_dot, theta_dot = state[2, b, j], state[3, b, j], state[4, b, j], state[5, b, j]
            c, s = np.sin(theta), np.cos(theta)  # cos(psi), sin(psi)
            water_n, water_e = water[0, b, j] + drift_north, water[1, b, j] + drift_east
            body[0, b, j], body[1, b, j] = c, s
            body[2, b, j] = c * y_dot + s * x_dot
            body[3, b, j] = -s * y_dot + c * x_dot
            body[4, b, j] = -theta_dot
            body[5, b, j] = c * water_n + s * water_e
            body[6, b, j] = -s * water_n + c * water_e


@njit
def snapshot(state, out):
    """out (B, V, 6) = [north, east, psi unwrapped, u, v, r] of the joint state (6, B, V) of :func:`joint_state`
    (the arithmetic of :func:`eta_from_qpos` without the wrap and of :func:`nu_from_qvel`)."""
    for b in range(out.shape[0]):
        for j in range(out.shape[1]):
            x, y, x_dot, y_dot = state[0, b, j], state[1, b, j], state[3, b, j], state[4, b, j]
            psi = HALF_PI - state[2, b, j]
            c, s = np.cos(psi), np.sin(psi)
            out[b, j, 0], out[b, j, 1], out[b, j, 2] = y, x, psi
            out[b, j, 3] = c * y_dot + s * x_dot
            out[b, j, 4] = -s * y_dot + c * x_dot
            out[b, j, 5] = -state[5, b, j]
