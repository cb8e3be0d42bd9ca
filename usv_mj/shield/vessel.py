"""The vessel CBF shield (paper §3.6): HOCBF rows from the hull's control-affine model, filtered by the QP.

For every obstacle point ``o`` (circle centre, nearest point of a polygon, traffic vessel) the safety function is
the paper's squared distance ``h = ||p||^2 - d^2`` (§3.6.2) with ``p = p_own - o`` and ``d`` the keep-out radius
(``D_safe`` plus the own and the obstacle's radius: ``D_safe`` is a clearance between surfaces). Position has
relative degree 2 in ``u = [delta, tau]`` (``p_ddot = a0 + A1 u``, :mod:`usv_mj.shield.affine`), so the
first-order condition of §3.6.2 has ``L_g h = 0`` and we use the higher-order CBF (Xiao & Belta 2019; Nguyen &
Sreenath 2016, see :mod:`usv_mj.shield.barriers`):

    psi_1 = h_dot + k1 h,      psi_1_dot + k2 psi_1 >= 0      (linear in u: QP rows per barrier)

Static circles: ``o`` the centre, radius folded into ``d``. Polygons: ``o`` the nearest boundary point with the
straight-edge form (``flat=True``); from inside, a virtual point ``d/2`` behind the ego gives ``h = -3/4 d^2``
(violated) and a row that pushes towards the nearest edge. Vessels: relative position and velocity as observed
(noise included), the target's acceleration assumed zero. Only obstacles within ``perception_radius``
(clearance) get a barrier, the ``max_constraints`` nearest; ``u`` is bounded by the actuator box ``[-1, 1]^2``.

Thrust allocation (``allocation="piecewise"``): a row is linear in the two propeller thrusts, and each thrust is
convex and piecewise linear in its fraction, ``T(f) = max(T_fwd f, T_rev f)`` on ``[-1, 1]``. Where a propeller's
row weight is >= 0 (more thrust is less safe: braking for an obstacle ahead) the row is required on both lines,
which is exact; where it is < 0 only the line of the proposal's piece is kept (both lines lie below ``T``: the row
is conservative) and the QP is re-solved on the answer's piece if that differs. Four rows ``|tau +- delta| <= 1``
keep the answer off the saturated corners of the box; they cost no thrust, since every thrust pair the box can
command is commanded from inside them. A proposal that meets every barrier under the exact thrust map is passed
through untouched. ``allocation="forward"``: one row per barrier with the forward-region gain, exact for
``0 <= tau +- delta <= 1`` but 1.8x the real astern thrust; ``model_mismatch`` flags such answers.

Caveats of a position barrier on this vessel model:

* **Lag.** The model neglects the shaft-speed lag (thrust is taken to respond instantly), so the first 1-2 time
  constants after a command change act late; ``k1``, ``k2`` and ``D_safe`` must leave room for it (usv16 at
  ``k1 = k2 = 2``: 2.7 m inside ``D_safe``; at the default 0.5: within 3 cm).
* **Under-actuation.** Sway is not actuated and ``delta`` reaches ``p_ddot`` only through the small sway-yaw mass
  coupling: at the body origin the barrier brakes (``tau``) rather than turns. A ``lookahead`` point ahead of
  the bow has ``r_dot`` in its acceleration; the origin stays outside ``D_safe`` whenever that point stays
  outside ``d + lookahead`` (triangle inequality).
* **Cannot always stop.** Surge and yaw are the only actuated directions and astern thrust is limited
  (``T_rev / T_fwd = 0.56``): a vessel closing faster than it can back off, or already inside its braking
  distance, has no safe action in the box. The QP then takes its relaxed path (``relaxed``); if even that fails,
  or the own state is not finite, the emergency manoeuvre of Algorithm 2 (``emergency``, full astern by default).

References: paper §3.6; Fossen (2021) eq. 6.111; Xiao & Belta (2019, IEEE CDC); Ames et al. (2019, ECC).
"""

from __future__ import annotations

import collections
import dataclasses
import math
import time

import numpy as np

from usv_mj.hydrodynamics import HullArrays
from usv_mj.shield.affine import (
    allocation_piece,
    ego_hull,
    lookahead_point,
    position_acceleration_thrust,
    position_velocity,
    propeller_thrust_exact,
    thrust_limits,
)
from usv_mj.shield.barriers import hocbf_constraints
from usv_mj.shield.batched import BatchedShield
from usv_mj.shield.qp import ShieldConfig

KIND_NONE, KIND_CIRCLE, KIND_POLYGON, KIND_VESSEL = 0, 1, 2, 3
_ALLOCATIONS = ("piecewise", "forward")
_DIAMOND = np.array([[1.0, 1.0], [-1.0, -1.0], [-1.0, 1.0], [1.0, -1.0]])  # rows of |tau +- delta| <= 1 in [delta, tau]


def _check(name: str, value, low: float, high: float, *, low_open: bool = True, integer: bool = False) -> None:
    ok = isinstance(value, int) if integer else isinstance(value, int | float)
    if isinstance(value, bool) or not (ok and math.isfinite(value) and (value > low if low_open else value >= low)
                                       and value <= high):
        raise ValueError(f"VesselShieldConfig.{name} must be {'an integer' if integer else 'a finite number'} in "
                         f"{'(' if low_open else '['}{low:g}, {high:g}], got {value!r}")


@dataclasses.dataclass(frozen=True)
class VesselShieldConfig:
    """Barriers and QP of :class:`VesselShield`, validated on construction."""

    d_safe_vessel: float = 50.0
    """Clearance kept to traffic vessels (m, between bounding circles); paper Table 11: ~50 m. Allowed (0, 1e4]."""
    d_safe_static: float = 20.0
    """Clearance kept to circles and polygons (m, own bounding circle to the obstacle surface). Allowed (0, 1e4]."""
    k1: float = 0.5
    """HOCBF gain of ``psi_1 = h_dot + k1 h`` (1/s). Allowed (0, 100]."""
    k2: float = 0.5
    """HOCBF gain of ``psi_1_dot + k2 psi_1 >= 0`` (1/s). Allowed (0, 100]."""
    max_constraints: int = 15
    """Most barriers per env (the nearest obstacles first). The QP gets :attr:`qp_rows` rows, at most
    ``qp.max_constraints``. Allowed [1, 1023]."""
    perception_radius: float = 500.0
    """Obstacles with a clearance up to this get a barrier (m). Allowed (0, 1e6]."""
    own_radius: float | None = None
    """Radius of the own bounding circle (m); None: half the hull length. Allowed [0, 1e3]."""
    lookahead: float = 0.0
    """Barrier point ahead of the body origin (m); > 0 lets the rows use the heading command. Allowed [0, 1e3]."""
    allocation: str = "piecewise"
    """"piecewise" (exact thrust map where it matters, conservative elsewhere) or "forward" (forward-region gain);
    see the module docstring."""
    max_relinearizations: int = 3
    """Extra QP solves per env when the answer flips a propeller between ahead and astern. Allowed [0, 20]."""
    emergency_action: tuple[float, float] = (0.0, -1.0)
    """``[delta, tau]`` of the emergency manoeuvre (Algorithm 2's EmergencyStop: full astern)."""
    fallback_action: tuple[float, float] = (0.0, 0.0)
    """Replaces a non-finite proposal before filtering."""
    qp: ShieldConfig = dataclasses.field(default_factory=lambda: ShieldConfig(slack_penalty=1e4))
    """Solver settings; its ``k1``, ``k2`` and ``d_safe`` are not used (the fields above are). Slack penalty 1e4
    instead of ShieldConfig's 1e6: in a full-speed usv16 head-on, 254 of 254 relaxed QPs (with the allocation
    rows) failed in ProxSuite at 1e6 and none at 1e4; row duals here are O(1), so 1e4 keeps the penalty exact."""

    @property
    def qp_rows(self) -> int:
        """QP rows per env: 4 per barrier and 4 allocation rows ("piecewise"), or 1 per barrier ("forward")."""
        return 4 * self.max_constraints + 4 if self.allocation == "piecewise" else self.max_constraints

    def __post_init__(self) -> None:
        for name, high in (("d_safe_vessel", 1e4), ("d_safe_static", 1e4), ("k1", 100), ("k2", 100),
                           ("perception_radius", 1e6)):
            _check(name, getattr(self, name), 0, high)
        _check("max_constraints", self.max_constraints, 1, 1023, low_open=False, integer=True)
        _check("max_relinearizations", self.max_relinearizations, 0, 20, low_open=False, integer=True)
        _check("lookahead", self.lookahead, 0, 1e3, low_open=False)
        if self.own_radius is not None:
            _check("own_radius", self.own_radius, 0, 1e3, low_open=False)
        if self.allocation not in _ALLOCATIONS:
            raise ValueError(f"VesselShieldConfig.allocation must be one of {_ALLOCATIONS}, got {self.allocation!r}")
        if not isinstance(self.qp, ShieldConfig):
            raise ValueError(f"VesselShieldConfig.qp must be a ShieldConfig, got {type(self.qp).__name__}")
        if self.qp_rows > self.qp.max_constraints:
            raise ValueError(f"VesselShieldConfig: {self.max_constraints} barriers need {self.qp_rows} QP rows with "
                             f"allocation={self.allocation!r}, more than qp.max_constraints = "
                             f"{self.qp.max_constraints}; lower max_constraints or raise qp.max_constraints")
        for name in ("emergency_action", "fallback_action"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (2,) or not (np.isfinite(value).all() and (np.abs(value) <= 1.0).all()):
                raise ValueError(f"VesselShieldConfig.{name} must be two finite numbers in [-1, 1], got "
                                 f"{getattr(self, name)!r}")


@dataclasses.dataclass(frozen=True)
class VesselShieldInfo:
    """What :meth:`VesselShield.filter` did, per env (arrays over ``B``; ``K`` barrier slots)."""

    status: np.ndarray
    """``(B,)`` final status of :data:`usv_mj.shield.STATUSES`."""
    modified: np.ndarray
    relaxed: np.ndarray
    emergency: np.ndarray
    nan_proposal: np.ndarray
    delta_norm: np.ndarray
    """``(B,)`` ``||u - u_rl||`` (``u_rl`` after NaN replacement)."""
    active: np.ndarray
    """``(B, K)`` barriers active or violated at ``u`` (exact thrust map: ``G_T T(u) - b >= -active_tol``)."""
    max_violation: np.ndarray
    """``(B,)`` largest ``G_T T(u) - b`` over the barriers (m/s^2, normalised rows); -inf without barriers."""
    relinearizations: np.ndarray
    """``(B,)`` extra solves after an ahead/astern flip."""
    model_mismatch: np.ndarray
    """``(B,)`` a solved (not relaxed) answer violates a barrier under the exact thrust map ("forward" only)."""
    invalid_inputs: np.ndarray
    """``(B,)`` obstacle entries masked for non-finite data (vessels with a non-finite velocity kept as static)."""
    barrier_centre: np.ndarray
    """``(B, K, 2)`` obstacle points enforced (m, NED); zeros where unused."""
    barrier_radius: np.ndarray
    """``(B, K)`` keep-out radius around each centre for the controlled point (m); 0 where unused."""
    barrier_kind: np.ndarray
    """``(B, K)`` 0 unused, 1 circle, 2 polygon, 3 vessel."""
    clearance: np.ndarray
    """``(B, K)`` surface clearance (m) of each barrier's obstacle now; +inf where unused."""
    solve_time_us: float
    """Wall time of the whole call (µs)."""


def _mask(mask: np.ndarray | None, shape: tuple[int, ...]) -> np.ndarray:
    return np.ones(shape, bool) if mask is None else np.asarray(mask, bool).reshape(shape)


def _polygon_points(point: np.ndarray, verts: np.ndarray, vmask: np.ndarray):
    """Nearest boundary points ``(B, P, 2)``, inside flags and usable flags of padded polygons ``(B, P, Nv, 2)``."""
    nv = verts.shape[-2]
    finite = np.isfinite(np.where(vmask[..., None], verts, 0.0)).all((-1, -2))
    usable = vmask[..., 0] & (vmask.sum(-1) >= 2) & finite
    last = np.maximum.accumulate(np.where(vmask, np.arange(nv), 0), axis=-1)  # pad with the last valid vertex
    v = np.take_along_axis(np.where(usable[..., None, None], verts, 0.0), last[..., None], axis=-2)
    edge = np.roll(v, -1, axis=-2) - v
    rel = point[:, None, None, :] - v
    length2 = np.maximum(np.einsum("bpvi,bpvi->bpv", edge, edge), 1e-12)
    t = np.clip(np.einsum("bpvi,bpvi->bpv", rel, edge) / length2, 0.0, 1.0)
    cand = v + t[..., None] * edge
    d2 = np.einsum("bpvi,bpvi->bpv", point[:, None, None, :] - cand, point[:, None, None, :] - cand)
    nearest = np.take_along_axis(cand, np.argmin(d2, -1)[..., None, None], axis=-2)[..., 0, :]
    a, b = v, np.roll(v, -1, axis=-2)
    x, y = point[:, None, None, 0], point[:, None, None, 1]
    straddle = (a[..., 1] > y) != (b[..., 1] > y)
    dy = np.where(b[..., 1] == a[..., 1], 1e-12, b[..., 1] - a[..., 1])
    crossing = straddle & (x < a[..., 0] + (y - a[..., 1]) * (b[..., 0] - a[..., 0]) / dy)
    return nearest, (crossing.sum(-1) % 2) == 1, usable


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
        r = self.config.own_radius
        self.own_radius = 0.5 * hull.length if r is None else np.full(self.num_envs, float(r))

    def reset(self, env_ids: np.ndarray | None = None) -> None:
        """Forget the QP warm starts of ``env_ids`` (default all)."""
        self.batched.reset(env_ids)

    # ------------------------------------------------------------------ geometry
    def _geometry(self, eta, nu, circles, circle_mask, polygons, polygon_mask, vertex_mask, vessel_pos, vessel_vel,
                  vessel_mask, vessel_radius):
        """Candidate barriers, nearest ``max_constraints`` first: a dict of ``(B, K, ...)`` arrays."""
        cfg, B = self.config, self.num_envs
        la = cfg.lookahead
        point = lookahead_point(eta, la)
        vel = position_velocity(eta, nu, la)
        own_r = self.own_radius
        parts, invalid = [], np.zeros(B, dtype=np.int64)

        def add(obs, obs_vel, d, clear, valid, flat, kind):
            clear = np.where(valid, clear, np.inf)
            parts.append((obs, obs_vel, d, clear, valid & (clear <= cfg.perception_radius), flat, kind))

        if circles is not None:
            c = np.asarray(circles, dtype=float).reshape(B, -1, 3)
            m = _mask(circle_mask, c.shape[:2])
            ok = np.isfinite(c).all(-1) & (c[..., 2] >= 0)
            invalid += (m & ~ok).sum(-1)
            c = np.where(ok[..., None], c, 0.0)
            dist = np.linalg.norm(eta[:, None, :2] - c[..., :2], axis=-1)
            add(c[..., :2], np.zeros_like(c[..., :2]), c[..., 2] + cfg.d_safe_static + own_r[:, None] + la,
                dist - c[..., 2] - own_r[:, None], m & ok, np.zeros(c.shape[:2], bool), KIND_CIRCLE)
        if polygons is not None:
            v = np.asarray(polygons, dtype=float)
            v = v.reshape(B, -1, *v.shape[-2:])
            m = _mask(polygon_mask, v.shape[:2])
            nearest, inside, usable = _polygon_points(point, v, _mask(vertex_mask, v.shape[:3]))
            invalid += (m & ~usable).sum(-1)
            outward = nearest - point[:, None, :]
            gap = np.linalg.norm(outward, axis=-1)
            # Inside: a virtual obstacle point d/2 behind the ego, so p points to the nearest edge, h = -3/4 d^2 and
            # the row's bound stays of the order of the braking acceleration (a point at the ego would give -inf).
            d = np.full(m.shape, cfg.d_safe_static) + own_r[:, None] + la
            virtual = point[:, None, :] - 0.5 * d[..., None] * outward / np.maximum(gap, 1e-12)[..., None]
            obs = np.where(inside[..., None], virtual, nearest)
            add(obs, np.zeros_like(obs), d,
                np.where(inside, -gap, gap) - own_r[:, None], m & usable, np.ones(m.shape, bool), KIND_POLYGON)
        if vessel_pos is not None:
            pos = np.asarray(vessel_pos, dtype=float).reshape(B, -1, 2)
            ov = np.zeros_like(pos) if vessel_vel is None else np.asarray(vessel_vel, dtype=float).reshape(pos.shape)
            m = _mask(vessel_mask, pos.shape[:2])
            rv = np.zeros(pos.shape[:2]) if vessel_radius is None else np.broadcast_to(
                np.asarray(vessel_radius, dtype=float), pos.shape[:2])
            ok = np.isfinite(pos).all(-1) & np.isfinite(rv)
            invalid += (m & ~ok).sum(-1) + (m & ok & ~np.isfinite(ov).all(-1)).sum(-1)
            pos, rv = np.where(ok[..., None], pos, 0.0), np.where(ok, rv, 0.0)
            ov = np.where(np.isfinite(ov), ov, 0.0)
            dist = np.linalg.norm(eta[:, None, :2] - pos, axis=-1)
            add(pos, ov, cfg.d_safe_vessel + rv + own_r[:, None] + la, dist - rv - own_r[:, None], m & ok,
                np.zeros(m.shape, bool), KIND_VESSEL)
        if not parts:  # one inert row keeps the shapes (and the ego-state check) uniform
            add(np.zeros((B, 1, 2)), np.zeros((B, 1, 2)), np.ones((B, 1)), np.zeros((B, 1)), np.zeros((B, 1), bool),
                np.zeros((B, 1), bool), KIND_NONE)
        obs, obs_vel, d, clear, valid, flat = (np.concatenate([q[i] for q in parts], axis=1) for i in range(6))
        kind = np.concatenate([np.full(q[2].shape, q[6], np.int8) for q in parts], axis=1)
        clear = np.where(valid, clear, np.inf)
        order = np.argsort(clear, axis=1, kind="stable")[:, : min(obs.shape[1], cfg.max_constraints)]
        rows = np.arange(B)[:, None]
        take = lambda a: a[rows, order]  # noqa: E731
        valid = take(valid)
        return {"p": point[:, None, :] - take(obs), "p_dot": vel[:, None, :] - take(obs_vel), "d": take(d),
                "flat": take(flat), "valid": valid, "centre": np.where(valid[..., None], take(obs), 0.0),
                "radius": np.where(valid, take(d), 0.0), "kind": np.where(valid, take(kind), KIND_NONE),
                "clearance": np.where(valid, take(clear), np.inf), "invalid": invalid}

    def _thrust_rows(self, geo: dict, eta, nu, current, ego_ok) -> tuple[np.ndarray, np.ndarray]:
        """HOCBF rows in thrust space, ``G_T (B, K, 2) @ [T_port, T_stbd] <= b (B, K)`` (normalised, m/s^2 per N)."""
        a0, P = position_acceleration_thrust(eta, nu, self.hull, current, lookahead=self.config.lookahead)
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            G, b = hocbf_constraints(geo["p"], geo["p_dot"], a0[:, None], P[:, None], geo["d"], self.config.k1,
                                     self.config.k2, flat=geo["flat"])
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
               current: np.ndarray | None = None) -> tuple[np.ndarray, VesselShieldInfo]:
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
                             vessel_vel, vessel_mask, vessel_radius)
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
            # only tightens optimality, so a worse or relaxed re-solve is discarded.
            pulls = ((GT < 0.0) & np.isfinite(bT)[..., None]).any(1)  # (B, 2) propellers with a negative weight
            for _ in range(cfg.max_relinearizations):
                candidates = ~easy & ego_ok & ~emerg & ~relaxed & pulls.any(1)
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
                    if not (r.relaxed or r.emergency) and r.delta_norm <= delta[i]:
                        u[i], status[i], delta[i] = ui, r.status, r.delta_norm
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
        return u, VesselShieldInfo(
            status=status, modified=modified, relaxed=relaxed, emergency=emerg, nan_proposal=~finite_u,
            delta_norm=delta, active=active, max_violation=max_violation, relinearizations=relin,
            model_mismatch=mismatch, invalid_inputs=geo["invalid"], barrier_centre=geo["centre"],
            barrier_radius=geo["radius"], barrier_kind=geo["kind"], clearance=geo["clearance"],
            solve_time_us=(time.perf_counter_ns() - t0) * 1e-3)
