"""The vessel CBF shield (paper §3.6): barrier rows from the hull's control-affine model, filtered by the QP.

For every obstacle (circle, polygon, traffic vessel within ``perception_radius``; each edge of the chart when
``bounds`` are given) one barrier, with keep-out radius ``R = D_safe + own radius + obstacle radius`` (``D_safe``
a clearance between surfaces: ``d_safe_vessel`` to traffic, ``d_safe_static`` to circles and polygons,
``d_safe_boundary`` inside the chart's edges); moving vessels enter with their relative position and
velocity as observed (noise included), their acceleration assumed zero; ``u = [delta, tau]`` is bounded by the
actuator box ``[-1, 1]^2``. Two barriers (``VesselShieldConfig.barrier``):

* ``"predictive"`` (default): the smallest predicted clearance over a horizon ``T`` with the own ship holding its
  speed and rate of turn and the obstacle its velocity, ``h_dot >= -gamma h`` (:mod:`usv_mj.shield.predictive`;
  Tayal et al. 2024 collision cone, Gurriet et al. 2020 / Chen et al. 2021 backup trajectories). Relative degree
  1 in thrust and in differential thrust (through the yaw acceleration), so the QP can choose between braking,
  speeding up and turning away, and a vessel astern that overtakes fast asks for a turn or more speed instead of
  full astern. The barriers are the ``max_constraints`` smallest ``h``: the threats, not merely the nearest.
* ``"hocbf"``: the paper's squared distance ``h = ||p||^2 - R^2`` (§3.6.2) as a second-order HOCBF (Xiao & Belta
  2019; Nguyen & Sreenath 2016, :mod:`usv_mj.shield.barriers`), ``psi_1 = h_dot + k1 h``, ``psi_1_dot + k2 psi_1
  >= 0``, at the body origin or a ``lookahead`` point. Position has relative degree 2 in ``u``, and ``delta``
  reaches the origin's acceleration only through the small sway-yaw mass coupling, so it brakes rather than
  turns; polygons use the nearest boundary point with the straight-edge form (``flat=True``); from inside, a
  virtual point ``R/2`` behind the ego gives ``h = -3/4 R^2``.

Thrust allocation (``allocation="piecewise"``): a row is linear in the two propeller thrusts, and each thrust is
convex and piecewise linear in its fraction, ``T(f) = max(T_fwd f, T_rev f)`` on ``[-1, 1]``. Where a propeller's
row weight is >= 0 (more thrust is less safe: braking for an obstacle ahead) the row is required on both lines,
which is exact; where it is < 0 only the line of the proposal's piece is kept (both lines lie below ``T``: the row
is conservative) and the QP is re-solved on the answer's piece if that differs. Four rows ``|tau +- delta| <= 1``
keep the answer off the saturated corners of the box; they cost no thrust, since every thrust pair the box can
command is commanded from inside them. A proposal that meets every barrier under the exact thrust map is passed
through untouched. ``allocation="forward"``: one row per barrier with the forward-region gain, exact for
``0 <= tau +- delta <= 1`` but 1.8x the real astern thrust; ``model_mismatch`` flags such answers.

Caveats:

* **Lag.** The model neglects the shaft-speed lag (thrust is taken to respond instantly), so the first 1-2 time
  constants after a command change act late; gains and ``D_safe`` must leave room for it.
* **Prediction.** The predictive barrier assumes the obstacle keeps its velocity; a pursuer that re-aims (the
  adversarial archetype) is a disturbance the class-K term must absorb. The own prediction starts at
  ``tau_min`` > 0 (at 0 the input does not appear), so the clearance now is covered only to
  ``O(a tau_min^2)``.
* **Cannot always escape.** Surge and yaw are the only actuated directions and astern thrust is limited
  (``T_rev / T_fwd = 0.56``): a vessel faster than the own ship on an intercept course, or one already inside the
  own braking and turning distance, can leave no safe action in the box. The QP then takes its relaxed path
  (``relaxed``, the least violation); if even that fails, or the own state is not finite, the emergency
  manoeuvre of Algorithm 2 (``emergency``, full astern by default).

References: paper §3.6; Fossen (2021) eq. 6.111; Ames et al. (2019, ECC); Xiao & Belta (2019, IEEE CDC); Tayal
et al. (2024); Gurriet et al. (2020); Chen et al. (2021); Thyri et al. (2020, "Reactive collision avoidance for
ASVs based on control barrier functions", IEEE CCTA) for CBFs on surface vessels.
"""


from __future__ import annotations

import collections
import time

import numpy as np

from usv_mj.sim.hydrodynamics import HullArrays
from usv_mj.shield.affine import (
    allocation_piece,
    ego_hull,
    position_acceleration_thrust,
    position_velocity,
    propeller_thrust_exact,
    thrust_limits,
    yaw_and_position_thrust,
)
from usv_mj.shield.barriers import hocbf_constraints
from usv_mj.shield.batched import BatchedShield
from usv_mj.shield.records import BatchIntervention
from usv_mj.shield.vessel_config import (
    KIND_CIRCLE,
    KIND_NONE,
    KIND_POLYGON,
    KIND_VESSEL,
    VesselShieldConfig,
)
from usv_mj.shield.geometry import hocbf_geometry, predictive_geometry
from usv_mj.shield.predictive import predictive_rows

_DIAMOND = np.array([[1.0, 1.0], [-1.0, -1.0], [-1.0, 1.0], [1.0, -1.0]])  # rows of |tau +- delta| <= 1 in [delta, tau]

__all__ = ["KIND_CIRCLE", "KIND_NONE", "KIND_POLYGON", "KIND_VESSEL", "VesselShield", "VesselShieldConfig"]


class VesselShield:
    """CBF-QP shield of one ego vessel per env (paper §3.6.3) on a :class:`BatchedShield` over ``num_envs`` envs.

    Args:
        num_envs: ``B``.
        hull: The ego's hull: ``(B,)`` arrays (:func:`usv_mj.shield.affine.ego_hull`) or a world's ``(B, V)``
            hull, of which ``slot`` is taken.
        config: Barriers and solver settings.
        slot: Vessel slot of a ``(B, V)`` hull (the ego is slot 0).
    """

    def __init__(self, num_envs: int, hull: HullArrays, config: VesselShieldConfig | None = None, slot: int = 0):
        self.config = config or VesselShieldConfig()
        self.batched = BatchedShield(num_envs, -np.ones(2), np.ones(2), self.config.qp)
        self.num_envs = num_envs
        self.set_hull(hull, slot)
        self.counters: collections.Counter[str] = collections.Counter()

    def set_hull(self, hull: HullArrays, slot: int = 0) -> None:
        """Use ``hull`` (e.g. after domain randomisation redrew the ego's parameters)."""
        hull = ego_hull(hull, slot) if hull.mass.ndim == 2 else hull
        if hull.mass.shape != (self.num_envs,):
            raise ValueError(f"VesselShield: the ego hull must have {self.num_envs} rows, got {hull.mass.shape}")
        self.hull = hull
        self._t_fwd, self._t_rev = thrust_limits(hull)
        inv = hull.mass_matrix_inv[:, 0, 0]
        # surge damping rate (1/s), full-astern deceleration and full-ahead acceleration (m/s^2): the backups
        self._surge = (hull.d_surge * inv, 2.0 * self._t_rev * inv, 2.0 * self._t_fwd * inv)
        r = self.config.own_radius
        self.own_radius = 0.5 * hull.length if r is None else np.full(self.num_envs, float(r))

    def reset(self, env_ids: np.ndarray | None = None) -> None:
        """Forget the QP warm starts of ``env_ids`` (default all)."""
        self.batched.reset(env_ids)

    # ------------------------------------------------------------------ geometry and rows
    def _geometry(self, eta, nu, *obstacles, bounds=None) -> dict:
        """Candidate barriers of every env, the ``max_constraints`` smallest barrier values (:mod:`.geometry`)."""
        if self.config.barrier == "hocbf":
            return hocbf_geometry(self.config, self.own_radius, eta, nu, *obstacles, bounds=bounds)
        return predictive_geometry(self.config, self.own_radius, eta, nu, *obstacles, surge=self._surge,
                                   bounds=bounds)

    def _thrust_rows(self, geo: dict, eta, nu, current, ego_ok) -> tuple[np.ndarray, np.ndarray]:
        """Barrier rows in thrust space, ``G_T (B, K, 2) @ [T_port, T_stbd] <= b (B, K)`` (m/s^2 per N, m/s^2)."""
        cfg = self.config
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            if cfg.barrier == "predictive":
                a0, P, rho0, rho1 = yaw_and_position_thrust(eta, nu, self.hull, current)
                G, b = predictive_rows(geo["jvn"], geo["q"], geo["drift"], geo["n"], geo["tau"],
                                       np.where(geo["valid"], geo["h"], 0.0), position_velocity(eta, nu),
                                       geo["obs_vel"], a0, P, rho0, rho1, cfg.gamma, cfg.max_recovery)
            else:
                a0, P = position_acceleration_thrust(eta, nu, self.hull, current, lookahead=cfg.lookahead)
                G, b = hocbf_constraints(geo["p"], geo["p_dot"], a0[:, None], P[:, None], geo["radius"], cfg.k1,
                                         cfg.k2, flat=geo["flat"])
        valid = geo["valid"] & ego_ok[:, None]
        return np.where(valid[..., None], G, 0.0), np.where(valid, b, np.inf)

    def _action_rows(self, GT: np.ndarray, b: np.ndarray, reference: np.ndarray, idx) -> tuple[np.ndarray, np.ndarray]:
        """Rows in ``u = [delta, tau]`` for envs ``idx`` whose thrust rows ``GT``, ``b`` hold; see the module docstring.

        ``forward``: one row per barrier with the forward-region gain. ``piecewise``: per barrier the four
        combinations of ahead/astern slopes of the two propellers (``T(f) = max(T_fwd f, T_rev f)`` on
        ``[-1, 1]`` is convex, so where a propeller's weight is >= 0 requiring every line is exact), keeping for
        a propeller with a negative weight only the line of the reference's piece (each line is a global lower
        bound of ``T``, so the row stays conservative); plus the four rows ``|tau +- delta| <= 1``.
        """
        t_fwd, t_rev = self._t_fwd[idx], self._t_rev[idx]
        if self.config.allocation == "forward":
            return np.stack([GT[..., 0] - GT[..., 1], GT[..., 0] + GT[..., 1]], -1) * t_fwd[:, None, None], b
        slopes = np.stack([np.stack([t_fwd, t_fwd], -1), np.stack([t_fwd, t_rev], -1), np.stack([t_rev, t_fwd], -1),
                           np.stack([t_rev, t_rev], -1)], axis=1)  # (n, 4, 2): combos FF, FR, RF, RR
        w = GT[:, :, None, :] * slopes[:, None]  # (n, K, 4, 2) per-propeller row weights in fraction space
        G = np.stack([w[..., 0] - w[..., 1], w[..., 0] + w[..., 1]], -1)  # f_port = tau + delta, f_stbd = tau - delta
        ahead = np.stack([reference[:, 1] + reference[:, 0], reference[:, 1] - reference[:, 0]], -1) >= 0.0
        combo_ahead = np.array([[True, True], [True, False], [False, True], [False, False]])
        keep = ((GT[:, :, None, :] >= 0.0) | (combo_ahead[None, None] == ahead[:, None, None, :])).all(-1)
        bc = np.where(keep, b[:, :, None], np.inf)
        n = GT.shape[0]
        G = np.concatenate([G.reshape(n, -1, 2), np.broadcast_to(_DIAMOND, (n, 4, 2))], axis=1)
        return G, np.concatenate([bc.reshape(n, -1), np.ones((n, 4))], axis=1)

    def _thrust(self, u: np.ndarray, i: int) -> np.ndarray:
        """Exact steady thrusts ``[T_port, T_stbd]`` (N) of env ``i`` at action ``u (2,)``."""
        a = np.clip(u, -1.0, 1.0)
        f = np.clip(np.array([a[1] + a[0], a[1] - a[0]]), -1.0, 1.0)
        return np.where(f >= 0.0, self._t_fwd[i], self._t_rev[i]) * f

    def _exact_residual(self, GT: np.ndarray, b: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``G_T @ T(u) - b`` (B, K) with the exact steady thrust map (saturation included)."""
        with np.errstate(invalid="ignore"):
            return np.einsum("bki,bi->bk", GT, propeller_thrust_exact(u, self.hull)) - b

    # ------------------------------------------------------------------ filter
    def filter(self, u_rl: np.ndarray, ego_eta: np.ndarray, ego_nu: np.ndarray, *, circles: np.ndarray | None = None,
               circle_mask: np.ndarray | None = None, polygons: np.ndarray | None = None,
               polygon_mask: np.ndarray | None = None, vertex_mask: np.ndarray | None = None,
               vessel_pos: np.ndarray | None = None, vessel_vel: np.ndarray | None = None,
               vessel_mask: np.ndarray | None = None, vessel_radius: np.ndarray | None = None,
               vessel_yaw_rate: np.ndarray | None = None, bounds: np.ndarray | None = None,
               current: np.ndarray | None = None) -> tuple[np.ndarray, BatchIntervention]:
        """Filter proposals ``u_rl`` ``(B, 2)`` = ``[delta, tau]``; returns ``(u_safe (B, 2), info)``, never NaN.

        Args:
            u_rl: Policy proposals; a non-finite row is replaced by ``fallback_action`` and counted.
            ego_eta: Own ``[north, east, psi]`` (m, rad), ``(B, 3)``, true or as observed.
            ego_nu: Own ``[u, v, r]`` FRD over ground (m/s, rad/s), ``(B, 3)``.
            circles: Static circles ``[north, east, radius]`` (m), ``(B, C, 3)``, with ``circle_mask (B, C)``.
            polygons: Vertices (m), ``(B, P, Nv, 2)`` padded, with ``polygon_mask (B, P)`` and ``vertex_mask
                (B, P, Nv)`` (valid vertices first, in order; the closing edge is implied).
            vessel_pos: Traffic positions NED (m), ``(B, V, 2)`` (not the ego), as observed.
            vessel_vel: Traffic velocities NED (m/s), ``(B, V, 2)``; default zero.
            vessel_mask: ``(B, V)`` which traffic entries exist.
            vessel_radius: Traffic bounding radii (m), ``(B, V)``; default 0 (then ``D_safe`` is to the centre).
            vessel_yaw_rate: Traffic yaw rates (rad/s), ``(B, V)``, as observed; the predictive barrier predicts
                traffic on its constant-turn arc (``vessel_turn``). Default: straight.
            bounds: The chart's extent ``[north, east]`` (m), ``(B, 2)``: the map rectangle ``[0, H] x [0, W]``,
                whose edges the own ship keeps ``d_safe_boundary`` inside (fleeing off the chart is not safe).
                Default: no boundary.
            current: Observed/estimated water velocity NED at the ego (m/s), ``(B, 2)``; default still water.
        """
        t0 = time.perf_counter_ns()
        cfg, B = self.config, self.num_envs
        u_in = np.asarray(u_rl, dtype=float)
        eta, nu = np.asarray(ego_eta, dtype=float), np.asarray(ego_nu, dtype=float)
        if u_in.shape != (B, 2) or eta.shape != (B, 3) or nu.shape != (B, 3):
            raise ValueError(f"VesselShield.filter: expected u_rl ({B}, 2), ego_eta ({B}, 3), ego_nu ({B}, 3); got "
                             f"{u_in.shape}, {eta.shape}, {nu.shape}")
        if current is not None:
            current = np.asarray(current, dtype=float).reshape(B, 2)
        ego_ok = np.isfinite(eta).all(1) & np.isfinite(nu).all(1)
        if current is not None:
            ego_ok &= np.isfinite(current).all(1)
        eta_s, nu_s = np.where(ego_ok[:, None], eta, 0.0), np.where(ego_ok[:, None], nu, 0.0)
        cur_s = None if current is None else np.where(ego_ok[:, None], current, 0.0)
        geo = self._geometry(eta_s, nu_s, circles, circle_mask, polygons, polygon_mask, vertex_mask, vessel_pos,
                             vessel_vel, vessel_mask, vessel_radius, vessel_yaw_rate, bounds=bounds)
        finite_u = np.isfinite(u_in).all(1)
        fallback = np.broadcast_to(np.asarray(cfg.fallback_action, dtype=float), (B, 2))
        emergency = np.broadcast_to(np.asarray(cfg.emergency_action, dtype=float), (B, 2))
        proposal = np.where(finite_u[:, None], u_in, fallback)
        reference = np.clip(proposal, -1.0, 1.0)
        GT, bT = self._thrust_rows(geo, eta_s, nu_s, cur_s, ego_ok)
        # Envs whose (clipped) proposal meets every barrier under the exact thrust map get inert rows: the QP layer
        # passes them through (bit-identical) or clips them.
        easy = ego_ok & (self._exact_residual(GT, bT, reference) <= 0.0).all(1)
        G, b = self._action_rows(GT, bT, reference, slice(None))
        G, b = np.where(easy[:, None, None], 0.0, G), np.where(easy[:, None], np.inf, b)
        b[:, 0] = np.where(ego_ok, b[:, 0], np.nan)  # a non-finite own state hands over (emergency)
        u, rec = self.batched.filter(u_in, G, b, fallback=fallback, emergency_action=emergency)
        status, modified, relaxed = rec.status.copy(), rec.modified.copy(), rec.relaxed.copy()
        emerg, delta = rec.emergency.copy(), rec.delta_norm.copy()
        relin = np.zeros(B, dtype=np.int64)
        if cfg.allocation == "piecewise":
            # Every iterate is safe under the exact map; re-linearising where the answer left the reference's piece
            # only tightens optimality, so a worse or relaxed re-solve is discarded. A relaxed answer is re-solved
            # too (the conservative line can make a feasible QP look infeasible) and replaced by a feasible answer,
            # or by a relaxed one with a smaller violation under the exact thrust map.
            pulls = ((GT < 0.0) & np.isfinite(bT)[..., None]).any(1)  # (B, 2) propellers with a negative weight
            for _ in range(cfg.max_relinearizations):
                candidates = ~easy & ego_ok & ~emerg & pulls.any(1)
                if not candidates.any():
                    break
                # Only a propeller with a negative weight in some barrier row uses its reference piece's line.
                moved = (allocation_piece(u) >= 2) != (allocation_piece(reference) >= 2)  # ahead <-> astern, (B, 2)
                todo = np.flatnonzero(candidates & (moved & pulls).any(1))
                if not todo.size:
                    break
                reference[todo] = u[todo]
                Gi, bi = self._action_rows(GT[todo], bT[todo], reference[todo], todo)
                for j, i in enumerate(todo):
                    ui, r = self.batched.shields[i].filter(proposal[i], Gi[j], bi[j], emergency_action=emergency[i])
                    if r.emergency:
                        continue
                    if relaxed[i]:
                        worst = [np.max(GT[i] @ self._thrust(x, i) - bT[i]) for x in (ui, u[i])]
                        better = not r.relaxed or worst[0] < worst[1] - cfg.qp.feas_tol
                    else:
                        better = not r.relaxed and r.delta_norm <= delta[i]
                    if better:
                        u[i], status[i], delta[i], relaxed[i] = ui, r.status, r.delta_norm, r.relaxed
                relin[todo] += 1
        bad_u = ~np.isfinite(u).all(1)
        if bad_u.any():  # the QP layer never returns NaN; this guard keeps the promise if that ever changes
            self.counters["nan_output_replaced"] += int(bad_u.sum())
            u[bad_u], status[bad_u], emerg[bad_u], modified[bad_u] = emergency[bad_u], "emergency", True, True
        resid = np.where(geo["valid"] & ego_ok[:, None], self._exact_residual(GT, bT, u), -np.inf)
        max_violation = resid.max(1)
        tol = cfg.qp.feas_tol * (1.0 + np.abs(np.where(np.isfinite(bT), bT, 0.0)))
        mismatch = ego_ok & ~relaxed & ~emerg & (resid > tol).any(1)
        active = geo["valid"] & ego_ok[:, None] & (resid >= -cfg.qp.active_tol)
        self.counters.update(status.tolist())
        for name, flags in (("nan_proposal", ~finite_u), ("model_mismatch", mismatch), ("ego_state_invalid", ~ego_ok)):
            self.counters[name] += int(flags.sum())
        self.counters["relinearizations"] += int(relin.sum())
        return u, BatchIntervention(
            status=status, modified=modified, relaxed=relaxed, emergency=emerg, nan_proposal=~finite_u,
            delta_norm=delta, n_solved=rec.n_solved, active=active, max_violation=max_violation,
            relinearizations=relin, model_mismatch=mismatch, invalid_inputs=geo["invalid"],
            barrier_centre=geo["centre"], barrier_radius=geo["radius"], barrier_kind=geo["kind"],
            clearance=geo["clearance"], barrier_value=geo["h"],
            solve_time_us=(time.perf_counter_ns() - t0) * 1e-3)
