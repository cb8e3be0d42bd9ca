"""What the shield did: one record type for an intervention, per env (:class:`Intervention`, from
:meth:`~usv_mj.shield.qp.CBFShield.filter`) and over a batch (:class:`BatchIntervention`, the same fields as ``(B,)``
arrays, from :meth:`~usv_mj.shield.batched.BatchedShield.filter` and
:meth:`~usv_mj.shield.vessel.VesselShield.filter`)."""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np

STATUSES = ("passthrough", "clipped", "solved_warm", "solved_cold", "relaxed", "emergency")
"""Outcome of one filter call, in order of escalation (:mod:`usv_mj.shield.qp`): the proposal was safe and in the
box; clipping it to the box made it safe; the first QP attempt passed our checks; a cold re-solve was needed (or the
relaxed QP certified the unrelaxed optimum); the relaxed QP (least slack-weighted violation) answered; the emergency
action was returned."""


class Intervention(NamedTuple):
    """What :meth:`~usv_mj.shield.qp.CBFShield.filter` did on one call (immutable; ``CBFShield.log`` keeps the
    latest ones)."""

    status: str
    """One of :data:`STATUSES`."""
    active: tuple[int, ...]
    """Rows active at the returned ``u`` (``G u - b >= -active_tol``) or violated by the proposal."""
    delta_norm: float
    """``||u - u_rl||_2`` (``u_rl`` after NaN replacement)."""
    solve_time_us: float
    """Wall time of the whole call (µs)."""
    modified: bool
    """``u`` differs from the proposal (always true for a NaN proposal)."""
    relaxed: bool
    emergency: bool
    nan_proposal: bool
    max_violation: float
    """``max(G u - b)`` at the returned ``u`` (<= feas_tol unless relaxed or emergency; -inf without rows)."""
    n_constraints: int
    n_working: int
    """Rows in the last QP solved (0 when no QP ran)."""
    reason: str = ""


@dataclasses.dataclass(frozen=True)
class BatchIntervention:
    """What one batched filter call did, per env (arrays over ``B``; ``K`` barrier slots).

    The first fields are :class:`Intervention`'s, per env. The barrier diagnostics after ``n_solved`` are filled by
    :class:`~usv_mj.shield.vessel.VesselShield`, which builds the rows from obstacles; a bare
    :class:`~usv_mj.shield.batched.BatchedShield` is handed rows, and leaves them ``None``.
    """

    status: np.ndarray
    """``(B,)`` strings from :data:`STATUSES`."""
    modified: np.ndarray
    """``(B,)`` ``u`` differs from the proposal."""
    relaxed: np.ndarray
    emergency: np.ndarray
    nan_proposal: np.ndarray
    delta_norm: np.ndarray
    """``(B,)`` ``||u - u_rl||`` (``u_rl`` after NaN replacement)."""
    solve_time_us: float
    """Wall time of the whole call (µs)."""
    n_solved: int
    """Envs that went through the per-env QP path (the others were decided vectorised)."""
    active: np.ndarray | None = None
    """``(B, K)`` barriers active or violated at ``u`` (exact thrust map: ``G_T T(u) - b >= -active_tol``)."""
    max_violation: np.ndarray | None = None
    """``(B,)`` largest ``G_T T(u) - b`` over the barriers (m/s^2, normalised rows); -inf without barriers."""
    relinearizations: np.ndarray | None = None
    """``(B,)`` extra solves after an ahead/astern flip."""
    model_mismatch: np.ndarray | None = None
    """``(B,)`` a solved (not relaxed) answer violates a barrier under the exact thrust map ("forward" only)."""
    invalid_inputs: np.ndarray | None = None
    """``(B,)`` obstacle entries masked for non-finite data (vessels with a non-finite velocity kept as static)."""
    barrier_centre: np.ndarray | None = None
    """``(B, K, 2)`` obstacle points enforced (m, NED; polygons: the boundary point nearest to the prediction);
    zeros where unused."""
    barrier_radius: np.ndarray | None = None
    """``(B, K)`` keep-out radius around each centre for the controlled point (m); 0 where unused."""
    barrier_kind: np.ndarray | None = None
    """``(B, K)`` 0 unused, 1 circle, 2 polygon, 3 vessel, 4 chart edge
    (:data:`usv_mj.shield.vessel_config.KIND_VESSEL` etc.)."""
    clearance: np.ndarray | None = None
    """``(B, K)`` surface clearance (m) of each barrier's obstacle now; +inf where unused."""
    barrier_value: np.ndarray | None = None
    """``(B, K)`` ``h``: predicted clearance margin (m, predictive) or ``||p||^2 - d^2`` (m^2, HOCBF); +inf unused."""
