"""Encounter classification (COLREGs Rules 13-15, 17) and its persistence until past and clear.

Two relative bearings decide the geometry (both rad, clockwise from the bow, in [-pi, pi)):

* ``beta``: bearing of the target from own ship's bow;
* ``alpha``: bearing of own ship from the target's bow.

The relative course follows from them, ``psi_tgt - psi_own = pi + beta - alpha`` (mod 2 pi), so "each
sees the other ahead" (``|beta|, |alpha| <= w``) implies nearly reciprocal courses (within ``2 w``).
With the sector angle ``s = 112.5 deg`` (22.5 deg abaft the beam) the rules, in order of precedence, are:

1. ``|alpha| > s``: own ship comes up from abaft the target's beam: **overtaking** (Rule 13(a), "any other
   rule notwithstanding").
2. ``|beta| > s``: the target comes up from abaft own beam: **overtaken** (own ship stands on, Rule 17).
3. ``|beta| <= w`` and ``|alpha| <= w``: **head-on** (Rule 14).
4. ``beta >= 0`` (target to starboard, incl. dead ahead): **crossing give-way** (Rule 15); ``beta < 0``:
   **crossing stand-on** (Rule 17).

A situation is classified only when there is a risk of collision (Rule 7, our thresholds): closing
``0 <= tcpa < tcpa_threshold_s``, ``dcpa < dcpa_threshold_m`` and ``range < detection_range_m``.
Once classified it persists (Rule 13(d), 17: the duty lasts "until finally past and clear"), which
:class:`EncounterTracker` implements for a batch, every (env, target) pair in one compiled kernel
(:mod:`usv_mj.jit`) with the arithmetic of the functions below.
"""

from __future__ import annotations

import enum
import math

import numpy as np

from usv_mj.colregs.config import ColregsConfig
from usv_mj.colregs.geometry import relative_bearing, target_range
from usv_mj.geometry import RELATIVE_SPEED_EPS, cpa, cpa_pair, wrap_angle
from usv_mj.jit import njit


class Encounter(enum.IntEnum):
    """Encounter type from the own ship's point of view; the values are the integer codes in arrays."""

    NONE = 0
    HEAD_ON = 1  # Rule 14
    CROSSING_GIVE_WAY = 2  # Rule 15: target on own starboard side, own keeps out of the way
    CROSSING_STAND_ON = 3  # Rule 17: target on own port side
    OVERTAKING = 4  # Rule 13: own ship overtaking the target
    OVERTAKEN = 5  # Rules 13/17: own ship being overtaken by the target


#: Lower-case names indexed by code: ``ENCOUNTER_NAMES[2] == "crossing_give_way"``.
ENCOUNTER_NAMES: tuple[str, ...] = tuple(e.name.lower() for e in Encounter)

#: The same encounter seen from the other vessel: ``CONVERSE_ENCOUNTER[code_own]`` is the target's code.
CONVERSE_ENCOUNTER = np.array(
    [Encounter.NONE, Encounter.HEAD_ON, Encounter.CROSSING_STAND_ON, Encounter.CROSSING_GIVE_WAY,
     Encounter.OVERTAKEN, Encounter.OVERTAKING], dtype=np.int8)


def encounter_name(code: int) -> str:
    """Name of an encounter code, e.g. ``encounter_name(1) == "head_on"``."""
    try:
        return ENCOUNTER_NAMES[int(code)]
    except IndexError:
        raise ValueError(f"unknown encounter code {code!r}; known codes: "
                         f"{dict(enumerate(ENCOUNTER_NAMES))}") from None


def encounter_geometry(beta: np.ndarray, alpha: np.ndarray, config: ColregsConfig | None = None) -> np.ndarray:
    """Encounter type from the bearings alone, ignoring risk of collision (see the module docstring).

    Args:
        beta: Relative bearing of the target from own bow (rad), shape ``(...)``.
        alpha: Relative bearing of own ship from the target's bow (rad), shape ``(...)``.
        config: Sector angles; defaults to ``ColregsConfig()``.

    Returns:
        Never-``NONE`` encounter codes (``int8``), shape ``(...)``.
    """
    config = config or ColregsConfig()
    beta, alpha = np.broadcast_arrays(np.asarray(beta, float), np.asarray(alpha, float))
    sector = np.deg2rad(config.overtaking_sector_deg)
    width = np.deg2rad(config.head_on_half_width_deg)
    crossing = np.where(beta >= 0.0, Encounter.CROSSING_GIVE_WAY, Encounter.CROSSING_STAND_ON)
    code = np.select(
        [np.abs(alpha) > sector, np.abs(beta) > sector, (np.abs(beta) <= width) & (np.abs(alpha) <= width)],
        [Encounter.OVERTAKING, Encounter.OVERTAKEN, Encounter.HEAD_ON],
        default=crossing,
    )
    return code.astype(np.int8)


def risk_of_collision(tcpa: np.ndarray, dcpa: np.ndarray, rng: np.ndarray,
                      config: ColregsConfig | None = None) -> np.ndarray:
    """Rule 7 risk test: ``0 <= tcpa < tcpa_threshold_s``, ``dcpa < dcpa_threshold_m``, ``range < detection``."""
    config = config or ColregsConfig()
    tcpa = np.asarray(tcpa, float)
    return ((tcpa >= 0.0) & (tcpa < config.tcpa_threshold_s) & (np.asarray(dcpa) < config.dcpa_threshold_m)
            & (np.asarray(rng) < config.detection_range_m))


def classify_encounter(
    p_own: np.ndarray,
    psi_own: np.ndarray,
    v_own: np.ndarray,
    p_tgt: np.ndarray,
    psi_tgt: np.ndarray,
    v_tgt: np.ndarray,
    config: ColregsConfig | None = None,
) -> np.ndarray:
    """Instantaneous encounter codes of targets as seen from own ship (Rules 7, 13-15, 17).

    Args:
        p_own: Own position ``[north, east]`` (m), shape ``(..., 2)``, e.g. ``(B, 1, 2)``.
        psi_own: Own heading (rad, clockwise from north), e.g. ``(B, 1)``.
        v_own: Own velocity over ground (m/s), ``(..., 2)``.
        p_tgt: Target positions (m), e.g. ``(B, N, 2)``.
        psi_tgt: Target headings (rad), e.g. ``(B, N)``; the bearings use headings (where the bow points).
        v_tgt: Target velocities over ground (m/s), ``(..., 2)``; the CPA uses velocities.
        config: Thresholds; defaults to ``ColregsConfig()``.

    Returns:
        ``int8`` codes of :class:`Encounter`, ``NONE`` where there is no risk of collision, shape ``(B, N)``.
    """
    config = config or ColregsConfig()
    tcpa, dcpa = cpa(p_own, v_own, p_tgt, v_tgt)
    rng = target_range(p_own, p_tgt)
    beta = relative_bearing(p_own, psi_own, p_tgt)
    alpha = relative_bearing(p_tgt, psi_tgt, p_own)
    code = encounter_geometry(beta, alpha, config)
    return np.where(risk_of_collision(tcpa, dcpa, rng, config), code, Encounter.NONE).astype(np.int8)


def past_and_clear(tcpa: np.ndarray, rng: np.ndarray, config: ColregsConfig | None = None) -> np.ndarray:
    """True where the vessels are opening (``tcpa < 0`` or no relative motion) and ``range > clear_distance_m``."""
    config = config or ColregsConfig()
    tcpa = np.asarray(tcpa, float)
    opening = (tcpa < 0.0) | np.isposinf(tcpa)
    return opening & (np.asarray(rng) > config.clear_distance_m)


def _pairs(value, shape: tuple[int, int], trailing: tuple[int, ...], own: bool = False) -> np.ndarray:
    """``value`` as a float64 array (B, 1 or N, *trailing) for the kernel, which broadcasts its axis 1.

    Own-ship arrays come as (B, *trailing) (one own ship per env) or (B, N, *trailing) (one per pair); other
    shapes are broadcast as numpy would. Strided views (e.g. ``eta[:, 1:, :2]``) pass as they are: the kernel
    reads them in place, where a contiguous copy of such a view would cost more than the whole update.
    """
    array = np.asarray(value, dtype=np.float64)
    if own and array.ndim == 1 + len(trailing):  # one own ship per env: (B, 1, *trailing)
        array = array[:, None]
    fits = array.ndim == 2 + len(trailing) and array.shape[0] == shape[0] and array.shape[2:] == trailing
    return array if fits and array.shape[1] in (1, shape[1]) else np.broadcast_to(array, (*shape, *trailing))


# Integer codes for the kernel (numba folds module-level ints into constants).
_NONE, _HEAD_ON, _CROSSING_GIVE_WAY, _CROSSING_STAND_ON, _OVERTAKING, _OVERTAKEN = (int(e) for e in Encounter)


@njit
def _slot(array, j: int) -> int:
    """Index along axis 1 of a (B, 1 or N, ...) kernel input: j, or 0 where that axis broadcasts."""
    return j if array.shape[1] > 1 else 0


@njit
def _track(p_own, psi_own, v_own, p_tgt, psi_tgt, v_tgt, valid, thresholds, state, tcpa_out, dcpa_out,
           range_out):
    """One :meth:`EncounterTracker.update` of every (env, target) pair, in place.

    The same arithmetic as :func:`cpa`, :func:`target_range`, :func:`relative_bearing`,
    :func:`classify_encounter` and :func:`past_and_clear`, pair by pair, for own and target arrays of shape
    (B, 1 or N, ...) (broadcast along axis 1, any strides). ``thresholds`` holds the overtaking
    sector and head-on half width (rad), the tcpa (s), dcpa (m), detection (m) and clear (m) distances.
    ``state`` (B, N) int8 holds the latched codes and receives the new ones; ``tcpa_out``, ``dcpa_out`` and
    ``range_out`` (B, N) receive the geometry.
    """
    sector, width, tcpa_max, dcpa_max, detection, clear = thresholds
    for b in range(state.shape[0]):
        for j in range(state.shape[1]):
            po, ho, vo = _slot(p_own, j), _slot(psi_own, j), _slot(v_own, j)  # axis 1 broadcasts from 1
            pt, ht, vt = _slot(p_tgt, j), _slot(psi_tgt, j), _slot(v_tgt, j)
            r_n, r_e = p_tgt[b, pt, 0] - p_own[b, po, 0], p_tgt[b, pt, 1] - p_own[b, po, 1]
            v_n, v_e = v_tgt[b, vt, 0] - v_own[b, vo, 0], v_tgt[b, vt, 1] - v_own[b, vo, 1]
            t_cpa, d_cpa = cpa_pair(r_n, r_e, v_n, v_e, RELATIVE_SPEED_EPS)
            distance = math.sqrt(r_n * r_n + r_e * r_e)
            tcpa_out[b, j], dcpa_out[b, j], range_out[b, j] = t_cpa, d_cpa, distance
            code = int(state[b, j])
            if not valid[b, j]:
                code = _NONE
            elif code != _NONE:  # latched: held until past and clear
                if (t_cpa < 0.0 or t_cpa == math.inf) and distance > clear:
                    code = _NONE
            elif 0.0 <= t_cpa < tcpa_max and d_cpa < dcpa_max and distance < detection:  # Rule 7 risk
                beta = wrap_angle(wrap_angle(math.atan2(r_e, r_n)) - psi_own[b, ho])
                alpha = wrap_angle(wrap_angle(math.atan2(-r_e, -r_n)) - psi_tgt[b, ht])
                if abs(alpha) > sector:
                    code = _OVERTAKING
                elif abs(beta) > sector:
                    code = _OVERTAKEN
                elif abs(beta) <= width and abs(alpha) <= width:
                    code = _HEAD_ON
                elif beta >= 0.0:
                    code = _CROSSING_GIVE_WAY
                else:
                    code = _CROSSING_STAND_ON
            state[b, j] = code


class EncounterTracker:
    """Batched encounter state that latches a type when first classified and holds it until past and clear.

    Persistence rule: an ``(env, target)`` pair with no encounter takes the instantaneous classification of
    :func:`classify_encounter`; a pair with an encounter keeps that type (even if the geometry would now read
    differently, Rule 13(d)) until :func:`past_and_clear` holds, i.e. the vessels are opening and farther apart
    than ``clear_distance_m``; then it returns to ``NONE`` (and can enter a new encounter on a later step).
    Invalid target slots are reset to ``NONE``.

    Attributes:
        state: ``int8`` encounter codes, shape ``(B, N)``.
        tcpa, dcpa, range: Geometry of the last :meth:`update` (s, m, m), shape ``(B, N)``.
    """

    def __init__(self, num_envs: int, num_targets: int, config: ColregsConfig | None = None):
        self.config = config or ColregsConfig()
        shape = (num_envs, num_targets)
        self.state = np.zeros(shape, dtype=np.int8)
        self.tcpa = np.full(shape, np.inf)
        self.dcpa = np.full(shape, np.inf)
        self.range = np.full(shape, np.inf)

    def update(
        self,
        p_own: np.ndarray,
        psi_own: np.ndarray,
        v_own: np.ndarray,
        p_tgt: np.ndarray,
        psi_tgt: np.ndarray,
        v_tgt: np.ndarray,
        valid: np.ndarray | None = None,
    ) -> np.ndarray:
        """Advance the state one step and return it (a copy), shape ``(B, N)``.

        Args:
            p_own: Own positions (m), shape ``(B, 2)``, or ``(B, N, 2)`` for an own ship per pair (e.g. every
                traffic vessel against the ego, with the targets ``(B, 1, ...)``).
            psi_own: Own headings (rad), shape ``(B,)`` or ``(B, N)``.
            v_own: Own velocities (m/s), shape ``(B, 2)`` or ``(B, N, 2)``.
            p_tgt: Target positions (m), shape ``(B, N, 2)`` (or ``(B, 1, 2)``, one target for all slots).
            psi_tgt: Target headings (rad), shape ``(B, N)``.
            v_tgt: Target velocities (m/s), shape ``(B, N, 2)``.
            valid: Which target slots hold a vessel, shape ``(B, N)``; all valid if omitted.
        """
        shape = self.state.shape
        p_own, psi_own, v_own = (_pairs(a, shape, trailing, own=True)
                                 for a, trailing in ((p_own, (2,)), (psi_own, ()), (v_own, (2,))))
        p_tgt, psi_tgt, v_tgt = (_pairs(a, shape, trailing)
                                 for a, trailing in ((p_tgt, (2,)), (psi_tgt, ()), (v_tgt, (2,))))
        valid = np.ones(shape, bool) if valid is None else np.asarray(valid, bool)
        valid = valid if valid.shape == shape else np.broadcast_to(valid, shape)
        c = self.config
        thresholds = np.array([np.deg2rad(c.overtaking_sector_deg), np.deg2rad(c.head_on_half_width_deg),
                               c.tcpa_threshold_s, c.dcpa_threshold_m, c.detection_range_m, c.clear_distance_m])
        self.tcpa, self.dcpa, self.range = np.empty(shape), np.empty(shape), np.empty(shape)
        state = self.state.copy()
        _track(p_own, psi_own, v_own, p_tgt, psi_tgt, v_tgt, valid, thresholds, state, self.tcpa, self.dcpa,
               self.range)
        self.state = state
        return state.copy()

    def reset(self, env_mask: np.ndarray | None = None) -> None:
        """Forget the encounters of the environments in ``env_mask`` (shape ``(B,)``; all if omitted)."""
        mask = slice(None) if env_mask is None else np.asarray(env_mask, bool)
        self.state[mask] = Encounter.NONE
        self.tcpa[mask] = np.inf
        self.dcpa[mask] = np.inf
        self.range[mask] = np.inf
