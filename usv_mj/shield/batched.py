"""The batched CBF shield (paper §3.6.3) for training-time use over B envs: see :class:`BatchedShield`."""

from __future__ import annotations

import collections
import time

import numpy as np

from usv_mj.shield.qp import CBFShield, ShieldConfig
from usv_mj.shield.records import BatchIntervention


class BatchedShield:
    """``B`` independent shields for training-time use (one :class:`CBFShield`, with its warm starts, per env).

    Passthrough and clipped envs are decided in one vectorised pass and never reach Python-level code per env;
    the rest (and any env with a NaN proposal or non-finite rows) call their own ``CBFShield.filter``, so each
    env's result equals an unbatched shield's bit for bit. ``proxsuite.proxqp.dense.BatchQP`` with
    ``solve_in_parallel`` exists in 0.8.0 but was not faster on 2 cores (bench/shield.py reports both) and
    would bypass the per-env working sets and fallbacks.

    Args:
        num_envs: ``B``.
        u_min, u_max, config, weight: As :class:`CBFShield`, shared by all envs.
    """

    def __init__(self, num_envs: int, u_min: np.ndarray, u_max: np.ndarray, config: ShieldConfig | None = None,
                 weight: np.ndarray | None = None) -> None:
        if not (isinstance(num_envs, int) and num_envs >= 1):
            raise ValueError(f"BatchedShield: num_envs must be an integer >= 1, got {num_envs!r}")
        self.shields = [CBFShield(u_min, u_max, config, weight) for _ in range(num_envs)]
        first = self.shields[0]
        self.num_envs, self.m, self.config = num_envs, first.m, first.config
        self.u_min, self.u_max = first.u_min, first.u_max
        self.counters: collections.Counter[str] = collections.Counter()

    def reset(self, env_ids: np.ndarray | None = None) -> None:
        """Forget the warm starts of ``env_ids`` (default all)."""
        for i in range(self.num_envs) if env_ids is None else np.asarray(env_ids).reshape(-1):
            self.shields[int(i)].reset()

    def filter(self, u_rl: np.ndarray, rows: np.ndarray, bounds: np.ndarray, *, fallback: np.ndarray | None = None,
               emergency_action: np.ndarray | None = None) -> tuple[np.ndarray, BatchIntervention]:
        """Filter ``(B, m)`` proposals through ``(B, K, m)`` rows and ``(B, K)`` bounds; see :meth:`CBFShield.filter`.

        ``fallback`` and ``emergency_action`` are ``(B, m)`` or ``None``. Returns ``(u (B, m), summary)``.
        """
        t0 = time.perf_counter_ns()
        u_in = np.asarray(u_rl, dtype=float)
        G = np.asarray(rows, dtype=float)
        b = np.asarray(bounds, dtype=float)
        B, m = self.num_envs, self.m
        if u_in.shape != (B, m) or G.ndim != 3 or G.shape[0] != B or G.shape[2] != m or b.shape != G.shape[:2]:
            raise ValueError(f"BatchedShield.filter: expected u_rl ({B}, {m}), rows ({B}, K, {m}), bounds ({B}, K); "
                             f"got {u_in.shape}, {G.shape}, {b.shape}")
        finite_u = np.isfinite(u_in).all(axis=1)
        valid = (np.isfinite(G).all(axis=2) & ~np.isnan(b) & (b != -np.inf)).all(axis=1)
        with np.errstate(invalid="ignore"):
            r0 = np.einsum("bkm,bm->bk", G, u_in) - b
            inbox = ((u_in >= self.u_min) & (u_in <= self.u_max)).all(axis=1)
            uc = np.minimum(np.maximum(u_in, self.u_min), self.u_max)
            rc = np.einsum("bkm,bm->bk", G, uc) - b
        easy = finite_u & valid
        if G.shape[1]:
            passthrough = easy & inbox & (r0.max(axis=1) <= 0.0)
            clipped = easy & ~passthrough & (rc.max(axis=1) <= 0.0)
        else:
            passthrough, clipped = easy & inbox, easy & ~inbox
        u = np.where(passthrough[:, None], u_in, uc)
        status = np.where(passthrough, "passthrough", "clipped").astype("<U11")
        relaxed, emergency, nan = (np.zeros(B, dtype=bool) for _ in range(3))
        modified = ~passthrough
        delta = np.where(passthrough, 0.0, np.linalg.norm(uc - np.where(finite_u[:, None], u_in, uc), axis=1))
        hard = np.flatnonzero(~(passthrough | clipped))
        for i in hard:
            u[i], rec = self.shields[i].filter(
                u_in[i], G[i], b[i], fallback=None if fallback is None else fallback[i],
                emergency_action=None if emergency_action is None else emergency_action[i])
            status[i], modified[i], relaxed[i], emergency[i], nan[i], delta[i] = (
                rec.status, rec.modified, rec.relaxed, rec.emergency, rec.nan_proposal, rec.delta_norm)
        self.counters.update(status.tolist())
        self.counters["nan_proposal"] += int(nan.sum())
        elapsed_us = (time.perf_counter_ns() - t0) * 1e-3
        return u, BatchIntervention(status=status, modified=modified, relaxed=relaxed, emergency=emergency,
                                    nan_proposal=nan, delta_norm=delta, solve_time_us=elapsed_us,
                                    n_solved=int(hard.size))
