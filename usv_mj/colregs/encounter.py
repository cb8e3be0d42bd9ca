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
:class:`EncounterTracker` implements for a batch.
"""

from __future__ import annotations

import enum

import numpy as np

from usv_mj.colregs.config import ColregsConfig
from usv_mj.colregs.geometry import cpa, relative_bearing, target_range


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
            p_own: Own positions (m), shape ``(B, 2)``.
            psi_own: Own headings (rad), shape ``(B,)``.
            v_own: Own velocities (m/s), shape ``(B, 2)``.
            p_tgt: Target positions (m), shape ``(B, N, 2)``.
            psi_tgt: Target headings (rad), shape ``(B, N)``.
            v_tgt: Target velocities (m/s), shape ``(B, N, 2)``.
            valid: Which target slots hold a vessel, shape ``(B, N)``; all valid if omitted.
        """
        p_own, v_own = np.asarray(p_own, float)[:, None], np.asarray(v_own, float)[:, None]
        psi_own = np.asarray(psi_own, float)[:, None]
        self.tcpa, self.dcpa = (np.broadcast_to(a, self.state.shape).copy() for a in cpa(p_own, v_own, p_tgt, v_tgt))
        self.range = np.broadcast_to(target_range(p_own, p_tgt), self.state.shape).copy()
        beta = relative_bearing(p_own, psi_own, p_tgt)
        alpha = relative_bearing(p_tgt, psi_tgt, p_own)
        fresh = np.where(risk_of_collision(self.tcpa, self.dcpa, self.range, self.config),
                         encounter_geometry(beta, alpha, self.config), Encounter.NONE)
        latched = self.state != Encounter.NONE
        released = past_and_clear(self.tcpa, self.range, self.config)
        state = np.where(latched, np.where(released, Encounter.NONE, self.state), fresh)
        if valid is not None:
            state = np.where(np.asarray(valid, bool), state, Encounter.NONE)
        self.state = state.astype(np.int8)
        return self.state.copy()

    def reset(self, env_mask: np.ndarray | None = None) -> None:
        """Forget the encounters of the environments in ``env_mask`` (shape ``(B,)``; all if omitted)."""
        mask = slice(None) if env_mask is None else np.asarray(env_mask, bool)
        self.state[mask] = Encounter.NONE
        self.tcpa[mask] = np.inf
        self.dcpa[mask] = np.inf
        self.range[mask] = np.inf
