"""Settings of the CBF-QP filter (:class:`usv_mj.shield.qp.CBFShield`): barrier gains, tolerances, ProxSuite
options."""

from __future__ import annotations

import dataclasses

import numpy as np
import proxsuite

from usv_mj.shield.barriers import hocbf_constraints
from usv_mj.validation import check_bool, check_choice, check_range

_px = proxsuite.proxqp
BACKENDS = {"automatic": _px.dense.DenseBackend.Automatic, "primal_ldlt": _px.dense.DenseBackend.PrimalLDLT,
            "primal_dual_ldlt": _px.dense.DenseBackend.PrimalDualLDLT}
"""ProxSuite dense backends by name."""


@dataclasses.dataclass(frozen=True)
class ShieldConfig:
    """Gains, tolerances and limits of the CBF shield (paper §3.6), validated on construction.

    ``k1``, ``k2`` and ``d_safe`` shape the barrier rows (:meth:`barrier_rows`); the QP only sees the rows.
    """

    k1: float = 0.5
    """HOCBF gain of ``psi_1 = h_dot + k1 h`` (1/s). Allowed (0, 100]."""
    k2: float = 0.5
    """HOCBF gain of ``psi_1_dot + k2 psi_1 >= 0`` (1/s). Allowed (0, 100]."""
    d_safe: float = 50.0
    """Safety distance (m); paper Table 11 reports minimum distances of ``D_safe + eps`` ~ 50 m. Allowed (0, 1e4]."""
    slack_penalty: float = 1e6
    """Penalty ``rho`` of the relaxed QP's slacks (per unit of row residual, m/s^2 for normalised rows).
    Allowed [1, 1e12]."""
    feas_tol: float = 1e-6
    """Accepted row violation ``G u - b <= feas_tol (1 + |b|)`` and box violation. Allowed (0, 1e-2]."""
    kkt_tol: float = 1e-5
    """Tolerance of our stationarity and complementarity check on ProxSuite's answer. Allowed (0, 1e-1]."""
    active_tol: float = 1e-5
    """Rows with ``G u - b >= -active_tol`` at the solution are reported active. Allowed (0, 1]."""
    eps_abs: float = 1e-8
    """ProxSuite absolute accuracy; must not exceed ``feas_tol``. Allowed (0, 1e-2]."""
    eps_primal_inf: float = 1e-9
    """ProxSuite's primal infeasibility threshold. Its default 1e-4 declared feasible shield QPs with small
    feasible polygons infeasible (3 in 18 450 bench solves); at 1e-9 none, and a truly infeasible QP still
    stops in < 1 ms. Allowed (0, 1e-2]."""
    max_iter: int = 50
    """ProxSuite iteration cap per solve (bounds the latency). Warm solves of shield QPs take a median 5 iterations;
    ProxSuite usually ends an infeasible QP at the cap rather than with an infeasibility certificate, so the cap is
    what an infeasible decision costs before the relaxed QP (which also certifies a feasible QP that hit it).
    Allowed [1, 100000]."""
    max_constraints: int = 64
    """Most barrier rows per call (a shape check; also bounds the QP cache). Allowed [1, 4096]."""
    backend: str = "primal_dual_ldlt"
    """ProxSuite dense backend of the warm-started solves: "automatic", "primal_ldlt" or "primal_dual_ldlt"."""
    cold_backend: str = "primal_ldlt"
    """Backend of the cold re-solves and the relaxed QP (PrimalLDLT returned far fewer wrong answers cold)."""
    mu_in: float = 1e-3
    """ProxSuite's initial inequality proximal parameter (``default_mu_in``; its default 0.1 took 2-3x the
    iterations on shield QPs). Allowed (0, 1]."""
    check_duality_gap: bool = True
    """ProxSuite's duality-gap stopping test (cuts its wrong 'solved' answers; our KKT check stays on)."""
    log_size: int = 10_000
    """Interventions kept in ``CBFShield.log`` (a ring buffer; counters count all). Allowed [0, 1e7]."""

    def __post_init__(self) -> None:
        owner = "ShieldConfig"
        for name, high in (("k1", 100), ("k2", 100), ("d_safe", 1e4), ("feas_tol", 1e-2), ("kkt_tol", 1e-1),
                           ("active_tol", 1), ("eps_abs", 1e-2), ("eps_primal_inf", 1e-2), ("mu_in", 1)):
            check_range(owner, name, getattr(self, name), 0, high, low_open=True)
        check_range(owner, "slack_penalty", self.slack_penalty, 1, 1e12)
        check_range(owner, "max_iter", self.max_iter, 1, 100_000, integer=True)
        check_range(owner, "max_constraints", self.max_constraints, 1, 4096, integer=True)
        check_range(owner, "log_size", self.log_size, 0, 1e7, integer=True)
        if self.eps_abs > self.feas_tol:
            raise ValueError(f"ShieldConfig.eps_abs ({self.eps_abs:g}) must not exceed feas_tol "
                             f"({self.feas_tol:g}): the solver's answers would fail the feasibility check")
        check_bool(owner, "check_duality_gap", self.check_duality_gap)
        for name in ("backend", "cold_backend"):
            check_choice(owner, name, getattr(self, name), sorted(BACKENDS))

    def barrier_rows(self, p: np.ndarray, p_dot: np.ndarray, a0: np.ndarray, A1: np.ndarray, *,
                     d_safe: np.ndarray | float | None = None, flat: np.ndarray | bool = False):
        """:func:`~usv_mj.shield.barriers.hocbf_constraints` with this config's ``k1``, ``k2`` and (unless given,
        e.g. with obstacle radii folded in) ``d_safe``; returns ``(G, b)`` for ``G u <= b``."""
        return hocbf_constraints(p, p_dot, a0, A1, self.d_safe if d_safe is None else d_safe, self.k1, self.k2,
                                 flat=flat)
