"""Loud failures for the batched core (:mod:`usv_mj.sim.world`): reset states outside physical ranges are
refused, and a MuJoCo warning (its own reset of a sim that blew up) becomes a :class:`PhysicsError`.

MuJoCo checks every sub-step for positions, velocities and accelerations beyond 1e10 (``mjWARN_BADQPOS``,
``mjWARN_BADQVEL``, ``mjWARN_BADQACC``) and bad controls; on one it resets that sim's data, bumps the sim's warning
counter and prints, by default into ``MUJOCO_LOG.TXT`` in the working directory. Left alone, the vessel goes on
from the origin while every finiteness check passes. ``mujoco.batch.Batch.warning`` holds the counters of every
sim, (B, mjNWARNING, [lastinfo, number]); MuJoCo's reset of a sim (and ``Batch.reset``) clears them.
"""

from __future__ import annotations

import logging

import mujoco
import numpy as np

HEADING_LIMIT = 1e4
"""Largest |psi| (rad) a reset accepts: unwrapped headings of many turns; past that sin and cos lose their digits."""

_PER_VESSEL = {mujoco.mjtWarning.mjWARN_BADQPOS: 3, mujoco.mjtWarning.mjWARN_BADQVEL: 3,
               mujoco.mjtWarning.mjWARN_BADQACC: 3, mujoco.mjtWarning.mjWARN_BADCTRL: 2}
"""Warnings whose ``lastinfo`` is a DOF (3 per vessel) or an actuator (2 per vessel) index."""


class PhysicsError(RuntimeError):
    """A sim's state turned non-finite, MuJoCo warned about it or failed; the message names the sim and vessel."""


def log_mujoco_warning(message: str) -> None:
    """MuJoCo's warning handler once a World exists (unless the user installed one): the text goes to logging,
    not into ``MUJOCO_LOG.TXT`` in the working directory. The World raises :class:`PhysicsError` on the warning."""
    logging.getLogger("usv_mj.sim").warning("MuJoCo: %s", message)


def install_warning_handler() -> None:
    """Route MuJoCo's warnings through :func:`log_mujoco_warning` if no handler is installed (process-wide)."""
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(log_mujoco_warning)


def warning_error(warnings: np.ndarray, time: np.ndarray) -> PhysicsError:
    """The :class:`PhysicsError` for the first sim whose counters are set, naming the sim, the vessel where MuJoCo
    names a DOF or actuator, MuJoCo's text and the start time (s) of the control step."""
    counts = warnings[..., 1]
    sims = np.flatnonzero(counts.any(axis=1))
    sim = sims[0]
    kind = int(np.flatnonzero(counts[sim])[0])
    info = int(warnings[sim, kind, 0])
    per_vessel = _PER_VESSEL.get(kind)
    where = f"sim {sim}" + ("" if per_vessel is None else f", vessel {info // per_vessel}")
    return PhysicsError(f"{where}: MuJoCo warned '{mujoco.mju_warningText(kind, info)}' in the control step from "
                        f"t = {time[sim]:.2f} s and reset the sim by itself (sims affected: {len(sims)}); the state "
                        f"(or a force, a parameter) was out of any physical range")


def check_reset_state(ids: np.ndarray, eta: np.ndarray, nu: np.ndarray, shaft: np.ndarray, position_limit: float,
                      speed_limit: np.ndarray, length: np.ndarray, n_min: np.ndarray, n_max: np.ndarray) -> None:
    """Refuse reset states outside physical ranges: a ValueError naming the field, sim, vessel, value and range.

    Args:
        ids: The sims reset, (n,).
        eta, nu, shaft: Their poses [north, east, psi], body velocities [u, v, r] (n, V, 3) and shaft speeds
            (n, V, 2).
        position_limit: Largest |north|, |east| (m).
        speed_limit: Largest |u|, |v| (m/s), (n, V); |r| may reach ``speed_limit / length`` (rad/s).
        length: Hull lengths (m), (n, V).
        n_min, n_max: Shaft ranges (rad/s), (n, V).

    |psi| must be at most :data:`HEADING_LIMIT`. NaN fails every range.
    """
    pose = np.array([position_limit, position_limit, HEADING_LIMIT])
    rates = np.stack([speed_limit, speed_limit, speed_limit / length], -1)
    checks = (("eta", eta, ("north", "east", "psi"), ("m", "m", "rad"), -pose, pose),
              ("nu", nu, ("u", "v", "r"), ("m/s", "m/s", "rad/s"), -rates, rates),
              ("shaft_speed", shaft, ("port", "starboard"), ("rad/s", "rad/s"), n_min[..., None], n_max[..., None]))
    for name, value, parts, units, low, high in checks:
        inside = (value >= low) & (value <= high)
        if not inside.all():
            row, vessel, k = np.argwhere(~inside)[0]
            lo, hi = (np.broadcast_to(bound, value.shape)[row, vessel, k] for bound in (low, high))
            raise ValueError(f"World.reset: {name} {parts[k]} of sim {ids[row]}, vessel {vessel} is "
                             f"{float(value[row, vessel, k]):g}; it must be within [{lo:.6g}, {hi:.6g}] {units[k]}")
