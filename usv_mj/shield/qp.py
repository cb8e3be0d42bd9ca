"""The CBF-QP safety filter of paper §3.6.3, solved with ProxSuite (dense), and its batched form.

    u* = argmin_u  (u - u_rl)^T W (u - u_rl)   s.t.   G u <= b  (HOCBF rows, :mod:`usv_mj.shield.barriers`),
                                                      u_min <= u <= u_max  (actuator bounds)

with ``W`` diagonal. Per call, cheapest first (each step is exact, never a heuristic):

1. ``passthrough``: ``u_rl`` inside the box and ``G u_rl <= b``: returned unchanged, no QP.
2. ``clipped``: ``clip(u_rl)`` satisfies all rows: it is the QP solution (a diagonal-``W`` projection onto a
   box is the clip), no QP.
3. ``solved_warm`` / ``solved_cold``: ProxSuite on a *working set*: the rows active at the previous solution
   plus the row most violated at ``clip(u_rl)``. Rows the solution still violates join and the QP is solved
   again (constraint generation: a subset's optimum that satisfies every row is the full optimum), so a QP
   with 25 rows usually costs a ProxSuite QP with 2-3. ProxSuite dense QPs have fixed dims, so one ``QP``
   object per working-set size is cached (at most ``max_constraints``) and warm-started from its previous
   result (``WARM_START_WITH_PREVIOUS_RESULT``). We chose this cache over padding to a fixed K: padding
   2-row problems to 4 rows measured ~10 % slower, and it would still need the working set.
   Every ProxSuite answer is checked: status ``PROXQP_SOLVED`` *and* our own KKT test (primal and dual
   feasibility, complementarity, stationarity; NaN fails). A failure re-solves cold: a fresh ``init`` with no
   initial guess on a second object (``cold_backend``); the warm object re-initialises at its next use.
   ``solved_warm`` means the first attempt passed (warm-started whenever its object had a result),
   ``solved_cold`` that a cold re-solve was needed.
4. ``relaxed``: if the cold solve fails too, every row gets a slack ``s >= 0`` with the exact penalty
   ``rho (s^2 / 2 + s)`` and ``relaxed=True`` is flagged (infeasible rows, e.g. braking limits cannot meet
   one). If all slacks come out zero the penalty certifies the unrelaxed optimum: status ``solved_cold``
   (counted as ``relaxed_certified``).
5. ``emergency``: if even that fails (or the rows are not finite), ``u = clip(emergency_action)`` (or
   ``clip(u_rl)``) and ``emergency=True``: the caller hands over to the emergency manoeuvre (Algorithm 2).

A non-finite ``u_rl`` is replaced by ``fallback`` (default zeros), clipped to the box, filtered as above and
counted (``nan_proposal``). The output is never NaN.

ProxSuite 0.8.0 traps met here (besides DESIGN.md's warm-start one):

* ``PROXQP_SOLVED`` with wrong answers (feasible, not optimal: positive duals on slack rows). On a 25-row
  stream, cold solves: ``PrimalDualLDLT`` 473/500 wrong without the duality-gap check and 3/500 with it,
  ``PrimalLDLT`` 18/500 and 2/500; warm ``PrimalDualLDLT`` with the check 7/256 on random QPs.
* ``PROXQP_PRIMAL_INFEASIBLE`` on feasible QPs with small feasible polygons at the default
  ``eps_primal_inf = 1e-4`` (see :attr:`ShieldConfig.eps_primal_inf`).
* ``initial_guess = WARM_START_WITH_PREVIOUS_RESULT`` set before an object's first ``solve`` segfaults.
* ``results.x`` is a live view of the solver's buffer: the next solve overwrites what was returned.
* An explicit warm start ``solve(x, y, z)`` once hung for minutes; it is not used.

References: Ames et al. (2019), "Control barrier functions: theory and applications", ECC; Bambade et al.
(2022), "PROX-QP: Yet another quadratic programming solver for robotics and beyond", RSS.
"""

from __future__ import annotations

import collections
import dataclasses
import math
import time
from typing import NamedTuple

import numpy as np
import proxsuite

from usv_mj.shield.barriers import hocbf_constraints

_px = proxsuite.proxqp
_BIG = 1e20
_SOLVED, _NO_GUESS = _px.PROXQP_SOLVED, _px.InitialGuess.NO_INITIAL_GUESS
_WARM = _px.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
_BACKENDS = {"automatic": _px.dense.DenseBackend.Automatic, "primal_ldlt": _px.dense.DenseBackend.PrimalLDLT,
             "primal_dual_ldlt": _px.dense.DenseBackend.PrimalDualLDLT}
STATUSES = ("passthrough", "clipped", "solved_warm", "solved_cold", "relaxed", "emergency")


def _check(name: str, value: float, low: float, high: float, *, low_open: bool = True, integer: bool = False) -> None:
    ok = isinstance(value, int) if integer else isinstance(value, (int, float)) and not isinstance(value, bool)
    if not (ok and math.isfinite(value) and (value > low if low_open else value >= low) and value <= high):
        kind = "an integer" if integer else "a finite number"
        raise ValueError(f"ShieldConfig.{name} must be {kind} in {'(' if low_open else '['}{low:g}, {high:g}], "
                         f"got {value!r}")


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
    max_iter: int = 200
    """ProxSuite iteration cap per solve (bounds the latency). Allowed [1, 100000]."""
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
        for name, high in (("k1", 100), ("k2", 100), ("d_safe", 1e4), ("feas_tol", 1e-2), ("kkt_tol", 1e-1),
                           ("active_tol", 1), ("eps_abs", 1e-2), ("eps_primal_inf", 1e-2)):
            _check(name, getattr(self, name), 0, high)
        _check("slack_penalty", self.slack_penalty, 1, 1e12, low_open=False)
        _check("max_iter", self.max_iter, 1, 100_000, low_open=False, integer=True)
        _check("max_constraints", self.max_constraints, 1, 4096, low_open=False, integer=True)
        _check("log_size", self.log_size, 0, 1e7, low_open=False, integer=True)
        if self.eps_abs > self.feas_tol:
            raise ValueError(f"ShieldConfig.eps_abs ({self.eps_abs:g}) must not exceed feas_tol "
                             f"({self.feas_tol:g}): the solver's answers would fail the feasibility check")
        _check("mu_in", self.mu_in, 0, 1)
        if not isinstance(self.check_duality_gap, bool):
            raise ValueError(f"ShieldConfig.check_duality_gap must be a bool, got {self.check_duality_gap!r}")
        for name in ("backend", "cold_backend"):
            if getattr(self, name) not in _BACKENDS:
                raise ValueError(f"ShieldConfig.{name} must be one of {sorted(_BACKENDS)}, got {getattr(self, name)!r}")

    def barrier_rows(self, p: np.ndarray, p_dot: np.ndarray, a0: np.ndarray, A1: np.ndarray, *,
                     d_safe: np.ndarray | float | None = None, flat: np.ndarray | bool = False):
        """:func:`~usv_mj.shield.barriers.hocbf_constraints` with this config's ``k1``, ``k2`` and (unless given,
        e.g. with obstacle radii folded in) ``d_safe``; returns ``(G, b)`` for ``G u <= b``."""
        return hocbf_constraints(p, p_dot, a0, A1, self.d_safe if d_safe is None else d_safe, self.k1, self.k2,
                                 flat=flat)


class Intervention(NamedTuple):
    """What the shield did on one call (immutable; ``CBFShield.log`` keeps the latest ones)."""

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


class CBFShield:
    """Minimal-intervention CBF-QP filter for one vessel (paper §3.6.3, Algorithm 2).

    Args:
        u_min: Lower actuator bounds, ``(m,)``.
        u_max: Upper actuator bounds, ``(m,)``, ``>= u_min``.
        config: Shield settings.
        weight: Diagonal of ``W`` (> 0), ``(m,)``; default ones.
    """

    def __init__(self, u_min: np.ndarray, u_max: np.ndarray, config: ShieldConfig | None = None,
                 weight: np.ndarray | None = None) -> None:
        self.config = config or ShieldConfig()
        self.u_min = np.array(u_min, dtype=float).reshape(-1)
        self.u_max = np.array(u_max, dtype=float).reshape(-1)
        self.weight = np.ones_like(self.u_min) if weight is None else np.array(weight, dtype=float).reshape(-1)
        m = self.u_min.size
        if (self.u_max.shape != (m,) or m == 0 or not np.all(np.isfinite(self.u_min))
                or not np.all(np.isfinite(self.u_max)) or np.any(self.u_min > self.u_max)):
            raise ValueError(f"CBFShield: need finite u_min <= u_max of one shape (m,), got {self.u_min} and "
                             f"{self.u_max}")
        if self.weight.shape != (m,) or not np.all(np.isfinite(self.weight) & (self.weight > 0)):
            raise ValueError(f"CBFShield: weight must be finite and > 0 with shape ({m},), got {self.weight}")
        self.m = m
        self._lo, self._hi, self._w = self.u_min.tolist(), self.u_max.tolist(), self.weight.tolist()
        self._H, self._neg_w = np.diag(self.weight), -self.weight
        self.log: collections.deque[Intervention] = collections.deque(maxlen=self.config.log_size)
        self.counters: collections.Counter[str] = collections.Counter()
        self._qps: dict[tuple[str, int], list] = {}
        self._prev_active: list[int] | tuple = ()
        self._prev_k = -1

    def reset(self) -> None:
        """Forget warm starts and the previous active set (e.g. at an episode reset); keeps log and counters."""
        self._qps.clear()
        self._prev_active, self._prev_k = (), -1

    # ------------------------------------------------------------------ public filter
    def filter(self, u_rl: np.ndarray, rows: np.ndarray, bounds: np.ndarray, *, fallback: np.ndarray | None = None,
               emergency_action: np.ndarray | None = None) -> tuple[np.ndarray, Intervention]:
        """Filter one proposal through the CBF-QP.

        Args:
            u_rl: Policy proposal, ``(m,)``.
            rows: Barrier rows ``G``, ``(K, m)`` with ``K <= max_constraints`` (``K = 0`` allowed). A row with
                bound ``+inf`` never binds.
            bounds: Barrier bounds ``b``, ``(K,)``; the constraint is ``G u <= b``.
            fallback: Replacement for a non-finite ``u_rl`` (default zeros), clipped to the bounds.
            emergency_action: Returned (clipped) when the shield hands over (``emergency``).

        Returns:
            ``(u, intervention)``: the filtered input ``(m,)``, never NaN, and the record (also logged).

        Raises:
            ValueError: On wrong shapes or more than ``max_constraints`` rows (a caller bug, not a state).
        """
        t0 = time.perf_counter_ns()
        u_in = np.asarray(u_rl, dtype=float)
        G = np.asarray(rows, dtype=float)
        b = np.asarray(bounds, dtype=float)
        K = b.shape[0] if b.ndim == 1 else -1
        if u_in.shape != (self.m,) or G.shape != (K, self.m) or K > self.config.max_constraints:
            raise ValueError(f"CBFShield.filter: expected u_rl ({self.m},), rows (K, {self.m}), bounds (K,) with "
                             f"K <= max_constraints={self.config.max_constraints}; got {u_in.shape}, {G.shape}, "
                             f"{b.shape}")
        # Small-array numpy calls cost 3-7 us each on our machines, so the per-call path works on lists and
        # keeps numpy for the matrix products.
        ul = u_in.tolist()
        nan = not all(map(math.isfinite, ul))
        if nan:
            self.counters["nan_proposal"] += 1
            fb = np.zeros(self.m) if fallback is None else np.asarray(fallback, dtype=float).reshape(self.m)
            u_in = np.clip(np.where(np.isfinite(fb), fb, 0.0), self.u_min, self.u_max)
            ul = u_in.tolist()
        inbox = all(lo <= v <= hi for v, lo, hi in zip(ul, self._lo, self._hi))
        r0 = (G @ u_in - b).tolist()
        if inbox and all(r <= 0.0 for r in r0):
            return self._record(t0, "passthrough", u_in.copy(), ul, (), max(r0, default=-math.inf), K, nan, 0)
        if any(map(math.isnan, r0)):
            return self._emergency(t0, u_in, G, b, nan, emergency_action, "non-finite barrier rows or bounds")
        if inbox:
            rc = r0
        else:
            uc = np.array([min(max(v, lo), hi) for v, lo, hi in zip(ul, self._lo, self._hi)])
            rc = (G @ uc - b).tolist()
            if all(r <= 0.0 for r in rc):
                active = tuple(i for i, r in enumerate(r0) if r > 0.0)
                return self._record(t0, "clipped", uc, ul, active, max(rc, default=-math.inf), K, nan, 0)
        if not math.isfinite(G.sum()) or max(rc) == math.inf:
            return self._emergency(t0, u_in, G, b, nan, emergency_action, "non-finite barrier rows or bounds")
        # Working set: the rows active at the previous solution plus the row most violated at clip(u_rl); the
        # loop in _solve_working_set adds any row the solution still violates.
        work = {rc.index(max(rc))}
        if self._prev_k == K:
            work.update(self._prev_active)
        out = self._solve_working_set(u_in, ul, G, b, work)
        if out is None:
            x = self._solve_relaxed(u_in, G, b)
            if x is None:
                return self._emergency(t0, u_in, G, b, nan, emergency_action, "relaxed QP failed")
            n_work, r = int(np.isfinite(b).sum()), (G @ x - b).tolist()
            tf = self.config.feas_tol
            if all(ri <= tf * (1.0 + abs(bi)) for ri, bi in zip(r, b.tolist())):
                # Zero slack: the exact penalty certifies this as the unrelaxed optimum, the infeasibility
                # report (or failed check) was wrong.
                status = "solved_cold"
                self.counters["relaxed_certified"] += 1
            else:
                status = "relaxed"
        else:
            x, status, n_work, r = out
        tol = -self.config.active_tol
        self._prev_active, self._prev_k = ([i for i, ri in enumerate(r) if ri >= tol], K) if out else ((), -1)
        active = tuple(i for i, (ri, r0i) in enumerate(zip(r, r0)) if ri >= tol or r0i > 0.0)
        return self._record(t0, status, x, ul, active, max(r), K, nan, n_work)

    # ------------------------------------------------------------------ QP plumbing
    def _entry(self, kind: str, n: int, k: int) -> list:
        """Cached ``[QP, l_rows, initialised]`` per ``(kind, k)``: ProxSuite dense dims are fixed at construction."""
        entry = self._qps.get((kind, k))
        if entry is None:
            cfg = self.config
            backend = cfg.backend if kind == "warm" else cfg.cold_backend
            qp = _px.dense.QP(n, 0, k, True, _px.dense.HessianType.Dense, _BACKENDS[backend])
            st = qp.settings
            st.eps_abs, st.eps_rel, st.max_iter, st.default_mu_in = cfg.eps_abs, 0.0, cfg.max_iter, cfg.mu_in
            st.check_duality_gap, st.eps_primal_inf = cfg.check_duality_gap, cfg.eps_primal_inf
            st.eps_duality_gap_abs, st.eps_duality_gap_rel = cfg.eps_abs, 0.0
            entry = [qp, np.full(k, -_BIG), False]
            self._qps[(kind, k)] = entry
        return entry

    @staticmethod
    def _run(entry: list, H, g, C, u, lo, hi, cold: bool):
        """One ProxSuite solve, warm from the entry's previous result unless ``cold`` or first use.

        Returns ``(x, z)`` arrays, or ``None`` unless the status is ``PROXQP_SOLVED``.
        """
        qp = entry[0]
        if cold or not entry[2]:
            qp.settings.initial_guess = _NO_GUESS
            qp.init(H, g, None, None, C, entry[1], u, lo, hi)
            qp.solve()
            # Only after a first solve: WARM_START_WITH_PREVIOUS_RESULT before it segfaults in ProxSuite 0.8.0.
            qp.settings.initial_guess = _WARM
            entry[2] = True
        else:
            qp.update(g=g, C=C, u=u)
            qp.solve()
        res = qp.results
        if res.info.status != _SOLVED:
            entry[2] = False  # never warm-start from a failed solve
            return None
        return np.array(res.x), res.z  # res.x is a view of ProxSuite's buffer: the next solve overwrites it

    def _kkt_ok(self, x: list, z: list, Gw: list, bw: list, u_ref: list) -> bool:
        """Our optimality certificate for ProxSuite's answer to ``min (u-u_ref)^T W (u-u_ref)/2, Gw u <= bw, box``.

        Primal feasibility, dual feasibility, complementarity and stationarity, in plain Python over the
        (small) working set; every test is written so that NaN fails it. ``z`` is ProxSuite's ``[z_rows, z_box]``.
        """
        tf, tk, k = self.config.feas_tol, self.config.kkt_tol, len(bw)
        grad = [w * (xi - ui) for w, xi, ui in zip(self._w, x, u_ref)]
        m = len(grad)
        for i in range(k):
            gi, zi, bi = Gw[i], z[i], bw[i]
            ri = -bi
            for j in range(m):
                ri += gi[j] * x[j]
                grad[j] += gi[j] * zi
            if not (ri <= tf * (1.0 + abs(bi)) and zi >= -tk and (zi <= 0.0 or -zi * ri <= tk)):
                return False
        scale = tk * (1.0 + max(abs(w * u) for w, u in zip(self._w, u_ref)))
        for j in range(m):
            xj, lo, hi, zb = x[j], self._lo[j], self._hi[j], z[k + j]
            if not (lo - tf <= xj <= hi + tf and (zb <= 0.0 or zb * (hi - xj) <= tk)
                    and (zb >= 0.0 or zb * (lo - xj) <= tk) and abs(grad[j] + zb) <= scale):
                return False
        return True

    def _solve_working_set(self, u_ref: np.ndarray, ul: list, G: np.ndarray, b: np.ndarray, work: set):
        """Constraint generation over ProxSuite solves; ``(x, status, k, residuals)`` or ``None`` (then relax).

        Each working-set QP is solved warm (``backend``); a bad status or a failed KKT check re-solves it
        cold on a fresh ``init`` (``cold_backend``, no initial guess), and the warm object re-initialises next
        time instead of warm-starting from a wrong answer.
        """
        tf = self.config.feas_tol
        g = self._neg_w * u_ref
        cold_used = False
        Gl, bl = G.tolist(), b.tolist()
        while True:
            idx = sorted(work)
            Gwl, bwl = [Gl[i] for i in idx], [bl[i] for i in idx]
            Gw, bw = np.array(Gwl), np.array(bwl)
            k = len(idx)
            warm = self._entry("warm", self.m, k)
            sol = self._run(warm, self._H, g, Gw, bw, self.u_min, self.u_max, False)
            if sol is None or not self._kkt_ok(sol[0].tolist(), sol[1].tolist(), Gwl, bwl, ul):
                self.counters["cold_resolve"] += 1
                cold_used, warm[2] = True, False
                sol = self._run(self._entry("cold", self.m, k), self._H, g, Gw, bw, self.u_min, self.u_max, True)
                if sol is None or not self._kkt_ok(sol[0].tolist(), sol[1].tolist(), Gwl, bwl, ul):
                    return None
            x = sol[0]
            r = (G @ x - b).tolist()
            if max(r) <= tf:
                return x, ("solved_cold" if cold_used else "solved_warm"), k, r
            new = [i for i, ri in enumerate(r) if ri > tf * (1.0 + abs(bl[i])) and i not in work]
            if not new:
                return x, ("solved_cold" if cold_used else "solved_warm"), k, r
            work.update(new)

    def _solve_relaxed(self, u_ref: np.ndarray, G: np.ndarray, b: np.ndarray):
        """Per-row slacks ``G u - s <= b``, ``s >= 0``, penalty ``rho (s^2/2 + s)``; ``u`` or ``None``."""
        cfg, m = self.config, self.m
        idx = np.flatnonzero(np.isfinite(b))
        k = idx.size
        C = np.hstack([G[idx], -np.eye(k)])
        rho = np.full(k, cfg.slack_penalty)
        H = np.diag(np.concatenate([self.weight, rho]))
        g = np.concatenate([self._neg_w * u_ref, rho])
        lo, hi = np.concatenate([self.u_min, np.zeros(k)]), np.concatenate([self.u_max, np.full(k, _BIG)])
        sol = self._run(self._entry("relaxed", m + k, k), H, g, C, b[idx], lo, hi, True)
        if sol is None or not np.isfinite(sol[0]).all():
            return None
        x, tol = sol[0], cfg.feas_tol
        if (x < lo - tol).any() or (x > hi + tol).any() or (C @ x - b[idx] > tol * (1.0 + np.abs(b[idx]))).any():
            return None
        return np.clip(x[:m], self.u_min, self.u_max)

    # ------------------------------------------------------------------ records
    def _record(self, t0: int, status: str, u: np.ndarray, ul: list, active: tuple, max_violation: float, K: int,
                nan: bool, n_work: int, reason: str = "") -> tuple[np.ndarray, Intervention]:
        xl = u.tolist()
        rec = Intervention(status, active, math.dist(xl, ul), (time.perf_counter_ns() - t0) * 1e-3,
                           nan or xl != ul, status == "relaxed", status == "emergency", nan, float(max_violation), K,
                           n_work, reason)
        self.counters[status] += 1
        self.log.append(rec)
        return u, rec

    def _emergency(self, t0, u_in, G, b, nan, emergency_action, reason) -> tuple[np.ndarray, Intervention]:
        ea = None if emergency_action is None else np.asarray(emergency_action, dtype=float).reshape(self.m)
        u = np.clip(ea if ea is not None and np.isfinite(ea).all() else u_in, self.u_min, self.u_max)
        with np.errstate(invalid="ignore"):
            r0 = np.nan_to_num(G @ u_in - b, nan=np.inf)
            r = np.nan_to_num(G @ u - b, nan=np.inf)
        active = tuple(np.flatnonzero((r >= -self.config.active_tol) | (r0 > 0.0)).tolist())
        return self._record(t0, "emergency", u, u_in.tolist(), active, r.max() if r.size else -math.inf, r.size,
                            nan, 0, reason)
