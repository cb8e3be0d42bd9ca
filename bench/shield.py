"""Benchmark: the CBF-QP shield (paper §3.6.3) with ProxSuite, warm vs cold, against CVXPY (the paper's stack).

For K = 1, 5, 25 barrier rows, a stream of ``--solves`` slowly varying 2-input QPs like a 10 Hz control
loop: rows ``-p_hat^T A1`` (normalised HOCBF rows, :func:`usv_mj.shield.barriers.hocbf_constraints`) with
line-of-sight directions ``p_hat`` drifting around the own ship and a vessel-like input matrix
``A1 = R(psi) diag(0.6, 1.5)`` turning slowly; bounds (m/s^2) drifting in [0.05, 0.4]; ``u = [rudder, thrust]``
in [-1, 1]^2 and a proposal circling just outside the box (a turn a minute), saturated towards the worst row's
corner when its clip would be safe, so ``clip(u_rl)`` violates a row in every QP and the solver always runs.
``u = 0`` is strictly feasible, so every QP is feasible.

* ``proxsuite_warm_*``: one ProxSuite dense QP over all K rows, ``update`` + ``solve`` warm from the previous
  result, status read; ``proxsuite_cold_*``: a fresh ``init`` + ``solve`` with no initial guess.
  ``*_wrong`` counts answers off the CVXPY reference by more than 1e-5 although reported ``PROXQP_SOLVED``.
* ``shield_*``: the whole :meth:`CBFShield.filter` call (working set, KKT check, fallbacks, record).
* ``cvxpy_*``: one parametrised ``cvxpy.Problem`` reused for every solve (CLARABEL), every
  ``--solves // --cvxpy-every``-th QP of the same stream.
* ``batched_B256_us_per_qp``: :class:`BatchedShield` over B = 256 envs, all violating, K = 25, wall time per env
  per step; ``meta.batchqp_parallel_us_per_qp``: ProxSuite's ``BatchQP`` + ``solve_in_parallel`` on the same QPs
  (all rows, no checks), for comparison; ``batchqp_wrong_last_step`` counts its answers off the shield's
  KKT-checked ones at the last step.

Timings exclude a warm-up; medians and 99th percentiles over the stream. Run ``python bench/shield.py`` from
the repository root; it prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import proxsuite

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from usv_mj.shield import BatchedShield, CBFShield, ShieldConfig  # noqa: E402

LO, HI = -np.ones(2), np.ones(2)
_px = proxsuite.proxqp


def stream(rng: np.random.Generator, K: int, n: int, phase: float = 0.0) -> list[tuple[np.ndarray, ...]]:
    """``n`` QPs ``(G (K, 2), b (K,), u_rl (2,))`` of one slowly varying scene."""
    los0, b0, w = rng.uniform(0, 2 * np.pi, K), rng.uniform(0.1, 0.35, K), rng.uniform(0.5, 1.5, K)
    out = []
    for i in range(n):
        t = 0.1 * i + phase  # 10 Hz
        los = los0 + 0.05 * w * t
        psi = 0.02 * t
        c, s = np.cos(psi), np.sin(psi)
        A1 = np.array([[c, -s], [s, c]]) @ np.diag([0.6, 1.5])
        G = -np.stack([np.cos(los), np.sin(los)], -1) @ A1
        b = b0 + 0.05 * np.sin(0.03 * w * t + np.arange(K))
        u_rl = 1.1 * np.array([np.cos(0.1 * t), np.sin(0.1 * t)])
        if np.max(G @ np.clip(u_rl, LO, HI) - b) <= 0:  # saturate towards the worst row: the solver must work
            worst = np.argmax(np.abs(G).sum(axis=1) - b)  # ||G_i||_1 >= 0.6 > max b: its corner violates it
            u_rl = 1.05 * np.sign(G[worst])
        out.append((G, b, u_rl))
    return out


def stats(us: list[float]) -> tuple[float, float]:
    return float(np.median(us)), float(np.percentile(us, 99))


def proxsuite_qp(K: int, cfg: ShieldConfig):
    from usv_mj.shield.qp import _BACKENDS
    qp = _px.dense.QP(2, 0, K, True, _px.dense.HessianType.Dense, _BACKENDS[cfg.backend])
    st = qp.settings
    st.eps_abs, st.eps_rel, st.default_mu_in, st.max_iter = cfg.eps_abs, 0.0, cfg.mu_in, cfg.max_iter
    st.eps_primal_inf = cfg.eps_primal_inf
    st.check_duality_gap, st.eps_duality_gap_abs, st.eps_duality_gap_rel = cfg.check_duality_gap, cfg.eps_abs, 0.0
    return qp


def bench_raw(qps, K, cfg, warm: bool):
    """ProxSuite on all K rows; returns per-solve µs and solutions."""
    qp, lrow, H = proxsuite_qp(K, cfg), np.full(K, -1e20), np.eye(2)
    G, b, u_rl = qps[0]
    qp.settings.initial_guess = _px.InitialGuess.NO_INITIAL_GUESS
    qp.init(H, -u_rl, None, None, G, lrow, b, LO, HI)
    qp.solve()
    qp.settings.initial_guess = _px.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT if warm else \
        _px.InitialGuess.NO_INITIAL_GUESS
    times, xs, bad = [], [], 0
    for G, b, u_rl in qps:
        t0 = time.perf_counter_ns()
        if warm:
            qp.update(g=-u_rl, C=G, u=b)
        else:
            qp.init(H, -u_rl, None, None, G, lrow, b, LO, HI)
        qp.solve()
        ok = qp.results.info.status == _px.PROXQP_SOLVED
        times.append((time.perf_counter_ns() - t0) * 1e-3)
        bad += not ok
        xs.append(qp.results.x.copy())
    return times, xs, bad


def bench_cvxpy(qps, K):
    import cvxpy as cp
    u, Gp, bp, up = cp.Variable(2), cp.Parameter((K, 2)), cp.Parameter(K), cp.Parameter(2)
    prob = cp.Problem(cp.Minimize(cp.sum_squares(u - up)), [Gp @ u <= bp, u >= LO, u <= HI])
    times, xs = [], []
    for i, (G, b, u_rl) in enumerate(qps):
        Gp.value, bp.value, up.value = G, b, u_rl
        t0 = time.perf_counter_ns()
        prob.solve(solver="CLARABEL")
        dt = (time.perf_counter_ns() - t0) * 1e-3
        if i:  # the first solve compiles the problem
            times.append(dt)
        xs.append(np.array(u.value))
    return times, xs


def bench_batched(rng, B, K, steps):
    scenes = [stream(rng, K, steps, phase=float(i)) for i in range(B)]
    G = np.stack([[s[t][0] for s in scenes] for t in range(steps)])
    b = np.stack([[s[t][1] for s in scenes] for t in range(steps)])
    u = np.stack([[s[t][2] for s in scenes] for t in range(steps)])
    shield = BatchedShield(B, LO, HI)
    shield.filter(u[0], G[0], b[0])  # warm-up: builds the QP objects
    times = []
    for t in range(1, steps):
        t0 = time.perf_counter_ns()
        u_shield, _ = shield.filter(u[t], G[t], b[t])
        times.append((time.perf_counter_ns() - t0) * 1e-3 / B)
    # ProxSuite's own batch API on the same QPs (all K rows, box as rows: BatchQP has no box option).
    bq, lrow = _px.dense.BatchQP(B), np.full(K + 2, -1e20)
    lrow[K:] = LO
    for i in range(B):
        q = bq.init_qp_in_place(2, 0, K + 2)
        q.settings.eps_abs, q.settings.eps_rel = ShieldConfig().eps_abs, 0.0
        q.settings.eps_primal_inf = ShieldConfig().eps_primal_inf
        q.settings.initial_guess = _px.InitialGuess.NO_INITIAL_GUESS
        q.init(np.eye(2), -u[0, i], None, None, np.vstack([G[0, i], np.eye(2)]), lrow, np.r_[b[0, i], HI])
    _px.dense.solve_in_parallel(bq, num_threads=os.cpu_count())
    for i in range(B):
        bq.get(i).settings.initial_guess = _px.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
    ptimes = []
    for t in range(1, steps):
        t0 = time.perf_counter_ns()
        for i in range(B):
            bq.get(i).update(g=-u[t, i], C=np.vstack([G[t, i], np.eye(2)]), u=np.r_[b[t, i], HI])
        _px.dense.solve_in_parallel(bq, num_threads=os.cpu_count())
        xs = np.array([bq.get(i).results.x for i in range(B)])  # reading back is part of the cost
        ptimes.append((time.perf_counter_ns() - t0) * 1e-3 / B)
    bq_wrong = int((np.abs(xs - u_shield).max(axis=1) > 1e-5).sum())  # vs the KKT-checked shield, last step
    return float(np.median(times)), float(np.median(ptimes)), bq_wrong, dict(shield.counters)


def meta(args: argparse.Namespace) -> dict:
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True,
                                cwd=Path(__file__).resolve().parents[1]).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    import cvxpy
    cfg = ShieldConfig()
    return {"commit": commit, "python": platform.python_version(), "numpy": np.__version__,
            "proxsuite": proxsuite.__version__, "cvxpy": cvxpy.__version__, "cvxpy_solver": "CLARABEL",
            "machine": f"{platform.machine()} {platform.processor() or platform.platform()}, {os.cpu_count()} CPUs",
            "solves": args.solves, "cvxpy_solves": args.solves // args.cvxpy_every, "seed": args.seed,
            "batch": {"B": args.batch, "K": 25, "steps": args.batch_steps},
            "shield_config": {"backend": cfg.backend, "cold_backend": cfg.cold_backend, "eps_abs": cfg.eps_abs,
                              "mu_in": cfg.mu_in, "check_duality_gap": cfg.check_duality_gap}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--solves", type=int, default=2000)
    parser.add_argument("--cvxpy-every", type=int, default=10)
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--batch-steps", type=int, default=11)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    cfg = ShieldConfig()
    results = []
    for K in (1, 5, 25):
        qps = stream(rng, K, args.solves + 50)
        warmup, qps = qps[:50], qps[50:]
        shield = CBFShield(LO, HI, cfg)
        for G, b, u_rl in warmup:
            shield.filter(u_rl, G, b)
        shield.counters.clear()
        outs = [shield.filter(u_rl, G, b) for G, b, u_rl in qps]
        recs = [rec for _, rec in outs]
        warm_t, warm_x, warm_bad = bench_raw(qps, K, cfg, warm=True)
        cold_t, cold_x, cold_bad = bench_raw(qps, K, cfg, warm=False)
        sub = list(range(0, len(qps), args.cvxpy_every))
        cvx_t, cvx_x = bench_cvxpy([qps[i] for i in sub], K)

        def wrong(xs, ref_idx=sub):
            return int(sum(np.abs(xs[i] - cvx_x[j]).max() > 1e-5 for j, i in enumerate(ref_idx)))

        w_med, w_p99 = stats(warm_t)
        c_med, c_p99 = stats(cold_t)
        s_med, s_p99 = stats([r.solve_time_us for r in recs])
        x_med, _ = stats(cvx_t)
        results.append({
            "constraints": K, "proxsuite_warm_median_us": w_med, "proxsuite_warm_p99_us": w_p99,
            "proxsuite_cold_median_us": c_med, "proxsuite_cold_p99_us": c_p99, "cvxpy_median_us": x_med,
            "shield_median_us": s_med, "shield_p99_us": s_p99,
            "speedup_cvxpy_over_proxsuite_warm": x_med / w_med, "speedup_cvxpy_over_shield": x_med / s_med,
            "proxsuite_warm_wrong": wrong(warm_x), "proxsuite_cold_wrong": wrong(cold_x),
            "proxsuite_not_solved": warm_bad + cold_bad, "shield_wrong": wrong([u for u, _ in outs]),
            "shield_status": {k: v for k, v in shield.counters.items()},
            "shield_mean_working_rows": float(np.mean([r.n_working for r in recs])),
        })
    b_us, p_us, p_wrong, b_counts = bench_batched(rng, args.batch, 25, args.batch_steps)
    m = meta(args)
    m.update({"batchqp_parallel_us_per_qp": p_us, "batchqp_wrong_last_step": p_wrong, "batched_status": b_counts})
    print(json.dumps({"results": results, "batched_B256_us_per_qp": b_us, "meta": m}, indent=1))


if __name__ == "__main__":
    main()
