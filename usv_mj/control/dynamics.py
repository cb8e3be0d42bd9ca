"""Manoeuvring figures of the ego hull, derived from its Fossen parameters: what the baseline's thresholds use.

The baseline predicts its own candidates (turn phase, speed response, chart reach) and steers with a heading
autopilot; every one of those figures comes from the sim's own hull arrays (:class:`usv_mj.sim.hydrodynamics.
HullArrays`, randomised draws included), none from a reference vessel. For a twin-propeller hull with thrust
T_max = k_forward n_max² per propeller, offset l, and the 3-DOF model of Fossen (2021), eq. 6.111:

* **Top speed and surge time constant.** Straight ahead the surge equation is (m - X_u̇) u̇ = -d_u u + 2 τ T_max,
  so u_max = 2 T_max / d_u and the speed follows a first-order lag with T_u = (m - X_u̇) / d_u.
* **Yaw: Nomoto's first-order model** (Fossen 2021, §7.2, sway coupling neglected): T_r ṙ + r = K δ with
  T_r = (I_z - N_ṙ) / d_r and K = 2 l T_max / d_r (rad/s per unit of the differential command δ).
* **Steady turn rate and turning radius.** At the cruise collective thrust τ_c the differential still available
  without saturating the outer propeller is δ_t = 1 - τ_c; the steady rate solves d_r r + d_rr r² = 2 l T_max δ_t
  (linear plus quadratic yaw damping), and the turning radius is R = U_c / r.
* **Turn lag.** A rate command reaches the heading after the yaw time constant plus the shaft lag T_n, so the
  turn of a predicted manoeuvre starts T_r + T_n late.
* **Stopping distance** (crash stop from U_c): the shafts reverse within T_n (the vessel runs on at U_c), then
  (m - X_u̇) u̇ = -d_u u - F_r with the full astern thrust F_r = 2 k_reverse n_min²:
  s = U_c T_n + T_u (U_c - (F_r / d_u) ln(1 + d_u U_c / F_r)).
* **Heading gains by pole placement** on the Nomoto model (Fossen 2021, §15.3): with the PD law δ = k_p e - k_d r
  the closed loop has ω_n² = K k_p / T_r and 2 ζ ω_n = (1 + K k_d) / T_r, hence k_p = T_r ω_n² / K and
  k_d = (2 ζ ω_n T_r - 1) / K. ω_n and ζ are those the default :class:`usv_mj.traffic.AutopilotConfig` gains give
  the Otter (for which they were tuned), with ω_n scaled by the Froude time scale sqrt(2 m / L): every
  Froude-scaled hull (usv16, workboat, ferry) gets exactly the autopilot's own gains back, while a hull that is not
  Froude-similar, like Task_Heavy's (three times the yaw inertia), gets gains placed for its own T_r and K
  (k_p 12 instead of 4: with the Otter's gains it falls into a limit cycle). The integral gain keeps the
  autopilot's ratio k_i / k_p, Froude-scaled.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from usv_mj.traffic import AutopilotConfig
from usv_mj.traffic.autopilot import froude_time_scale
from usv_mj.vessels import get_vessel


@dataclasses.dataclass(frozen=True)
class HullFigures:
    """Manoeuvring figures of one vessel slot of B sims, each (B,), SI units (module docstring)."""

    length: np.ndarray
    """L (m)."""
    max_speed: np.ndarray
    """u_max = 2 T_max / d_u (m/s)."""
    surge_time_constant: np.ndarray
    """T_u = (m - X_u̇) / d_u (s)."""
    yaw_time_constant: np.ndarray
    """Nomoto T_r = (I_z - N_ṙ) / d_r (s)."""
    yaw_gain: np.ndarray
    """Nomoto K = 2 l T_max / d_r (rad/s per unit δ)."""
    shaft_time_constant: np.ndarray
    """T_n (s)."""
    turn_rate: np.ndarray
    """Steady turn rate at the cruise thrust with the differential 1 - τ_c (rad/s)."""
    turning_radius: np.ndarray
    """R = U_c / turn_rate (m)."""
    turn_lag: np.ndarray
    """T_r + T_n (s): how late a commanded turn shows in the heading."""
    stopping_distance: np.ndarray
    """Crash-stop distance from the cruise speed U_c (m)."""
    heading_gains: np.ndarray
    """(B, 3) heading-loop gains [k_p, k_d (s), k_i (1/s)] by pole placement."""


def _nomoto(hull, slot: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """u_max, T_u, T_r, K of slot ``slot`` of hull arrays (anything with the HullArrays fields), each (B,)."""
    get = lambda name: np.asarray(getattr(hull, name), float)[..., slot]  # noqa: E731
    thrust = get("k_forward") * get("n_max") ** 2
    inertia = get("inertia_cg") + get("mass") * get("x_g") ** 2 - get("n_rdot")
    return (2.0 * thrust / get("d_surge"), (get("mass") - get("x_udot")) / get("d_surge"), inertia / get("d_yaw"),
            2.0 * get("prop_offset") * thrust / get("d_yaw"))


def _reference_poles(autopilot: AutopilotConfig) -> tuple[float, float]:
    """Natural frequency ω_n (rad/s) and damping ζ of the autopilot's default PD gains on the Otter's Nomoto model."""
    otter = get_vessel("otter")
    _, _, t_r, k = _nomoto(_ParamsAsArrays(otter), 0)
    omega = float(np.sqrt(k[0] * autopilot.heading_kp / t_r[0]))
    return omega, float((1.0 + k[0] * autopilot.heading_kd) / (2.0 * omega * t_r[0]))


class _ParamsAsArrays:
    """A :class:`~usv_mj.vessels.VesselParams` read like HullArrays of one sim with one slot."""

    def __init__(self, params):
        self._params = params

    def __getattr__(self, name):
        return np.array([[getattr(self._params, name)]], float)


def hull_figures(hull, cruise_fraction: float, slot: int = 0,
                 autopilot: AutopilotConfig = AutopilotConfig()) -> HullFigures:
    """The :class:`HullFigures` of vessel slot ``slot`` of ``hull`` (B, V arrays) at the cruise speed
    ``cruise_fraction`` · u_max; the heading gains place the poles of ``autopilot``'s defaults on the Otter."""
    u_max, t_u, t_r, k = _nomoto(hull, slot)
    get = lambda name: np.asarray(getattr(hull, name), float)[..., slot]  # noqa: E731
    length, t_n, offset = get("length"), get("shaft_time_constant"), get("prop_offset")
    d_r, d_rr = get("d_yaw"), get("d_yaw_quadratic")
    cruise = cruise_fraction * u_max
    moment = 2.0 * offset * get("k_forward") * get("n_max") ** 2 * (1.0 - cruise_fraction)
    rate = np.where(d_rr > 0.0, (np.sqrt(d_r**2 + 4.0 * d_rr * moment) - d_r) / (2.0 * np.maximum(d_rr, 1e-300)),
                    moment / d_r)
    astern = 2.0 * get("k_reverse") * get("n_min") ** 2
    d_u = get("d_surge")
    stopping = cruise * t_n + t_u * (cruise - astern / d_u * np.log1p(d_u * cruise / astern))
    omega0, zeta = _reference_poles(autopilot)
    scale = froude_time_scale(length)
    omega = omega0 / scale
    kp = t_r * omega**2 / k
    kd = (2.0 * zeta * omega * t_r - 1.0) / k
    ki = autopilot.heading_ki / autopilot.heading_kp * kp / scale
    return HullFigures(length=length, max_speed=u_max, surge_time_constant=t_u, yaw_time_constant=t_r, yaw_gain=k,
                       shaft_time_constant=t_n, turn_rate=rate, turning_radius=cruise / rate, turn_lag=t_r + t_n,
                       stopping_distance=stopping, heading_gains=np.stack([kp, kd, ki], axis=-1))
