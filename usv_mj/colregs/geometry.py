"""Relative geometry between vessels for the COLREGs: range, true and relative bearing.

All positions are NED ``[north, east]`` in metres (see :mod:`usv_mj.frames`), headings in rad clockwise from
north. Every function broadcasts over leading batch axes: own-ship arrays shaped ``(B, 1, 2)`` against targets
shaped ``(B, N, 2)`` give ``(B, N)`` results. The closest point of approach (:func:`usv_mj.geometry.cpa`) and the
angle wrap are primitives of :mod:`usv_mj.geometry`.
"""

from __future__ import annotations

import numpy as np

from usv_mj.geometry import wrap_pi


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
