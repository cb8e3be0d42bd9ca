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
All functions broadcast over leading batch axes.
"""

from __future__ import annotations

import numpy as np

HALF_PI = 0.5 * np.pi


def wrap_pi(angle: np.ndarray | float) -> np.ndarray:
    """Wrap angles in rad to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def wrap_360(angle_deg: np.ndarray | float) -> np.ndarray:
    """Wrap angles in degrees to [0, 360)."""
    return np.mod(angle_deg, 360.0)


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


def rotation_ned(psi: np.ndarray) -> np.ndarray:
    """Fossen's R(psi) (eq. 2.x, 3-DOF): body FRD to NED, shape (..., 3, 3)."""
    c, s = np.cos(psi), np.sin(psi)
    zero, one = np.zeros_like(c), np.ones_like(c)
    return np.stack(
        [np.stack([c, -s, zero], -1), np.stack([s, c, zero], -1), np.stack([zero, zero, one], -1)], -2
    )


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
