"""Twin-propeller actuation: thrust from shaft speed, and the paper's action [δ, τ] to shaft speeds.

Thrust of one propeller (Fossen's Otter): T = k n |n| with k = k_forward for n > 0 and k_reverse
otherwise. Yaw moment N = l (T_left - T_right) with l = prop_offset: the port (left) propeller
ahead turns the vessel to starboard (positive yaw rate, FRD).

Action allocation (usv-mj choice; the paper's action is a = [δ, τ] ∈ [-1, 1]^2, §3.4.3): each
propeller gets a thrust fraction f_left = clip(τ + δ), f_right = clip(τ - δ) in [-1, 1], mapped
linearly onto its thrust range (f >= 0: f·T_max forward, f < 0: |f|·T_min reverse), and inverted to
the shaft speed that gives that thrust. So τ is a collective thrust command, δ a differential
("rudder") command with δ > 0 turning to starboard, and thrust is linear in the action.
"""

from __future__ import annotations

import numpy as np


def propeller_thrust(n: np.ndarray, k_forward: np.ndarray, k_reverse: np.ndarray) -> np.ndarray:
    """Thrust T = k n |n| (N) of propellers at shaft speed n (rad/s), broadcasting."""
    k = np.where(n > 0.0, k_forward, k_reverse)
    return k * n * np.abs(n)


def action_to_shaft_speeds(action: np.ndarray, k_forward, k_reverse, n_min, n_max) -> np.ndarray:
    """Shaft-speed commands [n_left, n_right] (rad/s), shape (..., 2), from actions [δ, τ] (..., 2).

    Actions outside [-1, 1] are clipped; NaN raises.
    """
    action = np.asarray(action, dtype=float)
    if action.shape[-1] != 2:
        raise ValueError(f"action must have a last axis of size 2 ([delta, tau]), got shape {action.shape}")
    if not np.isfinite(action).all():
        raise ValueError("action contains NaN or inf; expected [delta, tau] in [-1, 1]")
    action = np.clip(action, -1.0, 1.0)
    fraction = np.empty(action.shape)
    np.add(action[..., 1], action[..., 0], out=fraction[..., 0])  # port:      tau + delta
    np.subtract(action[..., 1], action[..., 0], out=fraction[..., 1])  # starboard: tau - delta
    np.clip(fraction, -1.0, 1.0, out=fraction)
    # T = f k_f n_max^2 forward  ->  n = n_max sqrt(f);  reverse: n = n_min sqrt(|f|).
    return np.sqrt(np.abs(fraction)) * np.where(fraction >= 0.0, np.asarray(n_max)[..., None],
                                                np.asarray(n_min)[..., None])
