"""The CBF-QP safety filter of paper §3.6.3, solved with ProxSuite (dense), and its batched form.

    u* = argmin_u  (u - u_rl)^T W (u - u_rl)   s.t.   G u <= b  (CBF rows: :mod:`usv_mj.shield.barriers`,
                                                                 :mod:`usv_mj.shield.predictive`),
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
   ``solved_cold`` that a cold re-solve was needed. A warm attempt without an answer (``PROXQP_PRIMAL_INFEASIBLE``,
   or ``PROXQP_MAX_ITER_REACHED``, which is how ProxSuite mostly ends on an infeasible shield QP) skips the cold
   re-solve: the next step certifies or refutes it at the cost of one small QP. With ``max_iter = 50`` (warm
   solves take a median 5 iterations) an infeasible decision costs about 2 ms instead of 9.5 ms.
4. ``relaxed``: if the cold solve fails too (or infeasibility was reported), the rows get slacks ``s >= 0`` with
   the exact penalty ``rho (s^2 / 2 + s)`` and ``relaxed=True`` is flagged (infeasible rows, e.g. braking
   limits cannot meet one). Slacks go to the working set the unrelaxed QP failed on, and rows the relaxed answer
   violates join (constraint generation again: exact, and a 64-row relaxation costs a QP of 2 + 2-3
   variables instead of 2 + 64). If all slacks come out zero the penalty certifies the unrelaxed optimum:
   status ``solved_cold`` (counted as ``relaxed_certified``).
5. ``emergency``: if even that fails (or the rows are not finite), ``u = clip(emergency_action)`` (or
   ``clip(u_rl)``) and ``emergency=True``: the caller hands over to the emergency manoeuvre (Algorithm 2).

A non-finite ``u_rl`` is replaced by ``fallback`` (default zeros), clipped to the box, filtered as above and
counted (``nan_proposal``). The output is never NaN.

ProxSuite 0.8.0 traps met here (docs/architecture.md lists them with the pins):

* A warm start from the previous result can return a wrong answer after a jump in the rows (a new obstacle,
  a reset): hence the status and KKT check of every answer and the cold re-solve of step 3.
* ``PROXQP_SOLVED`` with wrong answers (feasible, not optimal: positive duals on slack rows). On a 25-row
  stream, cold solves: ``PrimalDualLDLT`` 473/500 wrong without the duality-gap check and 3/500 with it,
  ``PrimalLDLT`` 18/500 and 2/500; warm ``PrimalDualLDLT`` with the check 7/256 on random QPs.
* ``PROXQP_PRIMAL_INFEASIBLE`` on feasible QPs with small feasible polygons at the default
  ``eps_primal_inf = 1e-4`` (see :attr:`ShieldConfig.eps_primal_inf`).
* ``initial_guess = WARM_START_WITH_PREVIOUS_RESULT`` set before an object's first ``solve`` segfaults.
* ``results.x`` is a live view of the solver's buffer: the next solve overwrites what was returned.
* Answers differ in their last bits from one ``QP`` object to another (they depend on where its buffers sit on the
  heap), which a closed loop grows into another trajectory: every answer is recomputed on its active set in plain
  scalar arithmetic (:mod:`usv_mj.shield.active_set`), so a seed gives bit-identical runs.
* An explicit warm start ``solve(x, y, z)`` once hung for minutes; it is not used.

References: Ames et al. (2019), "Control barrier functions: theory and applications", ECC; Bambade et al.
(2022), "PROX-QP: Yet another quadratic programming solver for robotics and beyond", RSS.
"""

from __future__ import annotations

import collections
import math
import time

import numpy as np
import proxsuite

from usv_mj.shield.active_set import solve_on_active_set
from usv_mj.shield.qp_config import BACKENDS, ShieldConfig
from usv_mj.shield.records import STATUSES, Intervention

__all__ = ["STATUSES", "CBFShield", "Intervention", "ShieldConfig"]

_px = proxsuite.proxqp
_BIG = 1e20
_SOLVED, _NO_GUESS = _px.PROXQP_SOLVED, _px.InitialGuess.NO_INITIAL_GUESS
_INFEASIBLE = _px.PROXQP_PRIMAL_INFEASIBLE
_WARM = _px.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
_BACKENDS = BACKENDS  # the name bench/shield.py imports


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
            relaxed = self._solve_relaxed(u_in, G, b, work)
            if relaxed is None:
                return self._emergency(t0, u_in, G, b, nan, emergency_action, "relaxed QP failed")
            x, n_work = relaxed
            r = (G @ x - b).tolist()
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
        """Cached ``[QP, l_rows, initialised, last status, (m, dual_tol, feas_tol)]`` per ``(kind, k)`` (ProxSuite
        dense dims are fixed at construction; the last entry is :func:`solve_on_active_set`'s arguments)."""
        entry = self._qps.get((kind, k))
        if entry is None:
            cfg = self.config
            backend = cfg.backend if kind == "warm" else cfg.cold_backend
            qp = _px.dense.QP(n, 0, k, True, _px.dense.HessianType.Dense, _BACKENDS[backend])
            st = qp.settings
            st.eps_abs, st.eps_rel, st.max_iter, st.default_mu_in = cfg.eps_abs, 0.0, cfg.max_iter, cfg.mu_in
            st.check_duality_gap, st.eps_primal_inf = cfg.check_duality_gap, cfg.eps_primal_inf
            st.eps_duality_gap_abs, st.eps_duality_gap_rel = cfg.eps_abs, 0.0
            entry = [qp, np.full(k, -_BIG), False, None, (self.m, cfg.eps_abs, cfg.feas_tol)]
            self._qps[(kind, k)] = entry
        return entry

    @staticmethod
    def _run(entry: list, H, g, C, u, lo, hi, cold: bool):
        """One ProxSuite solve, warm from the entry's previous result unless ``cold`` or first use.

        Returns ``(x, z)`` arrays, or ``None`` unless the status is ``PROXQP_SOLVED``. ``x`` is recomputed exactly on
        ProxSuite's active set (:func:`~usv_mj.shield.active_set.solve_on_active_set`): ProxSuite's own ``x``
        depends in its last bits on where its buffers sit on the heap, and the shield's output must depend on its
        inputs only. Where the recomputed ``x`` fails its feasibility checks, ProxSuite's ``x`` is kept.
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
        entry[3] = res.info.status
        if res.info.status != _SOLVED:
            entry[2] = False  # never warm-start from a failed solve
            return None
        x, z = np.array(res.x), res.z  # views of ProxSuite's buffers: the next solve overwrites them
        m = entry[4][0]
        exact = solve_on_active_set(H.diagonal().tolist(), g.tolist(), C[:, :m].tolist(), u.tolist(), lo.tolist(),
                                    hi.tolist(), x.tolist(), z.tolist(), *entry[4])
        return (x if exact is None else np.array(exact)), z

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
            if sol is None:
                # No answer (primal infeasibility reported, or the iteration cap reached: ProxSuite's usual
                # outcome on an infeasible QP) goes straight to the relaxed QP, which certifies it (zero slack:
                # the QP was feasible and the answer is its optimum) at the cost of one small QP; a cold
                # re-solve would cost another max_iter iterations first.
                self.counters["infeasible_reported" if warm[3] == _INFEASIBLE else "max_iter_reached"] += 1
                return None
            if sol is None or not self._kkt_ok(sol[0].tolist(), sol[1].tolist(), Gwl, bwl, ul):
                self.counters["cold_resolve"] += 1
                cold_used, warm[2] = True, False
                sol = self._run(self._entry("cold", self.m, k), self._H, g, Gw, bw, self.u_min, self.u_max, True)
                if sol is None or not self._kkt_ok(sol[0].tolist(), sol[1].tolist(), Gwl, bwl, ul):
                    return None
            x = np.minimum(np.maximum(sol[0], self.u_min), self.u_max)  # inside the box by feas_tol: exactly in it
            r = (G @ x - b).tolist()
            if max(r) <= tf:
                return x, ("solved_cold" if cold_used else "solved_warm"), k, r
            new = [i for i, ri in enumerate(r) if ri > tf * (1.0 + abs(bl[i])) and i not in work]
            if not new:
                return x, ("solved_cold" if cold_used else "solved_warm"), k, r
            work.update(new)

    def _solve_relaxed(self, u_ref: np.ndarray, G: np.ndarray, b: np.ndarray, work: set):
        """Per-row slacks ``G u - s <= b``, ``s >= 0``, penalty ``rho (s^2/2 + s)``; ``(u, rows)`` or ``None``.

        Constraint generation as in :meth:`_solve_working_set`: slacks only for the rows of ``work`` (the set the
        unrelaxed QP failed on), then every row the answer violates joins. A subset's optimum that meets all other
        rows is the optimum of the relaxed QP over all rows (their slacks can be zero, and dropping rows only
        lowers the optimum), so a 64-row relaxation usually costs a ProxSuite QP with 2 + 2-3 variables.
        """
        cfg, m, tf = self.config, self.m, self.config.feas_tol
        finite = np.isfinite(b)
        work = {i for i in work if finite[i]}
        if not work:
            work = set(np.flatnonzero(finite).tolist()[:1])
        tol_rows = tf * (1.0 + np.abs(np.where(finite, b, 0.0)))
        while True:
            idx = np.array(sorted(work))
            k = idx.size
            C = np.hstack([G[idx], -np.eye(k)])
            rho = np.full(k, cfg.slack_penalty)
            H = np.diag(np.concatenate([self.weight, rho]))
            g = np.concatenate([self._neg_w * u_ref, rho])
            lo, hi = np.concatenate([self.u_min, np.zeros(k)]), np.concatenate([self.u_max, np.full(k, _BIG)])
            sol = self._run(self._entry("relaxed", m + k, k), H, g, C, b[idx], lo, hi, True)
            if sol is None or not np.isfinite(sol[0]).all():
                return None
            x = sol[0]
            if (x < lo - tf).any() or (x > hi + tf).any() or (C @ x - b[idx] > tol_rows[idx]).any():
                return None
            u = np.clip(x[:m], self.u_min, self.u_max)
            new = set(np.flatnonzero(finite & (G @ u - b > tol_rows)).tolist()) - work
            if not new:
                self.counters["relaxed_rows"] += k
                return u, k
            work |= new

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
