"""Obstacle geometry of the vessel shield: the candidate barriers of each env, for either barrier.

Inputs are the padded, masked arrays of :meth:`usv_mj.shield.vessel.VesselShield.filter` (circles, polygons,
traffic vessels). Non-finite entries are masked and counted (``invalid``); a vessel with a non-finite velocity
is kept as a static point. Only obstacles whose surface clearance is within ``perception_radius`` get a
barrier, and of those the ``max_constraints`` with the smallest barrier value (the nearest for the HOCBF, the
nearest *predicted* conflicts for the predictive barrier): a vessel that is close but opening does not crowd out
one that will be closer within the horizon.

The chart's edges (``bounds``: the map rectangle ``[0, H] x [0, W]``, north by east) enter as four half-planes
with inward unit normals ``m`` and signed distance ``m . x + c`` from the edge; the keep-in radius is
``d_safe_boundary`` plus the own radius. A half-plane's distance is linear in position, so its predicted barrier
is the sampled minimum of ``m . P(tau) + c`` with the constant gradient direction ``n = m``.
"""

from __future__ import annotations

import numpy as np

from usv_mj.geometry import masked_polygons, polygon_signed_distances
from usv_mj.shield.affine import lookahead_point, position_velocity
from usv_mj.shield.vessel_config import (
    KIND_BOUNDARY,
    KIND_CIRCLE,
    KIND_NONE,
    KIND_POLYGON,
    KIND_VESSEL,
    VesselShieldConfig,
)
from usv_mj.shield.predictive import BrakePath, FleePath, HoldPath, point_clearance, polygon_clearance, sample_times


def _mask(mask: np.ndarray | None, shape: tuple[int, ...]) -> np.ndarray:
    return np.ones(shape, bool) if mask is None else np.asarray(mask, bool).reshape(shape)


def polygon_points(point: np.ndarray, verts: np.ndarray, vmask: np.ndarray):
    """Nearest boundary points ``(B, P, 2)`` (m), inside flags and usable flags ``(B, P)`` of the points ``(B, 2)``
    against padded polygons ``(B, P, Nv, 2)`` with vertex masks ``(B, P, Nv)``.

    Usable polygons and their masked vertices as :func:`usv_mj.geometry.masked_polygons` (an unusable one is the
    point (0, 0)); the distances are :func:`usv_mj.geometry.polygon_signed_distances` (inside: an odd number of ray
    crossings, the sign bit of the distance).
    """
    ring, usable = masked_polygons(verts, vmask)
    signed, nearest = polygon_signed_distances(point[:, None], ring, np.full(usable.shape, verts.shape[-2]))
    return nearest[:, 0], np.signbit(signed[:, 0]), usable


def _inputs(B, circles, circle_mask, polygons, polygon_mask, vertex_mask, vessel_pos, vessel_vel, vessel_mask,
            vessel_radius, vessel_yaw_rate=None):
    """Validated, masked inputs: ``(circles, cmask), (verts, pmask, vmask), (pos, vel, vmask, radius, yaw rate),
    invalid`` (a non-finite yaw rate counts as 0)."""
    invalid = np.zeros(B, dtype=np.int64)
    out_c = out_p = out_v = None
    if circles is not None:
        c = np.asarray(circles, dtype=float).reshape(B, -1, 3)
        m = _mask(circle_mask, c.shape[:2])
        ok = np.isfinite(c).all(-1) & (c[..., 2] >= 0)
        invalid += (m & ~ok).sum(-1)
        out_c = (np.where(ok[..., None], c, 0.0), m & ok)
    if polygons is not None:
        v = np.asarray(polygons, dtype=float)
        v = v.reshape(B, -1, *v.shape[-2:])
        out_p = (v, _mask(polygon_mask, v.shape[:2]), _mask(vertex_mask, v.shape[:3]))
    if vessel_pos is not None:
        pos = np.asarray(vessel_pos, dtype=float).reshape(B, -1, 2)
        ov = np.zeros_like(pos) if vessel_vel is None else np.asarray(vessel_vel, dtype=float).reshape(pos.shape)
        m = _mask(vessel_mask, pos.shape[:2])
        rv = np.zeros(pos.shape[:2]) if vessel_radius is None else np.broadcast_to(
            np.asarray(vessel_radius, dtype=float), pos.shape[:2])
        ok = np.isfinite(pos).all(-1) & np.isfinite(rv)
        invalid += (m & ~ok).sum(-1) + (m & ok & ~np.isfinite(ov).all(-1)).sum(-1)
        yr = np.zeros(pos.shape[:2]) if vessel_yaw_rate is None else np.broadcast_to(
            np.asarray(vessel_yaw_rate, dtype=float), pos.shape[:2])
        out_v = (np.where(ok[..., None], pos, 0.0), np.where(np.isfinite(ov), ov, 0.0), m & ok, np.where(ok, rv, 0.0),
                 np.where(np.isfinite(yr), yr, 0.0))
    return out_c, out_p, out_v, invalid


def _edges(bounds, B: int) -> tuple[np.ndarray, np.ndarray]:
    """Inward normals ``m (B, 4, 2)`` and offsets ``c (B, 4)`` of the chart's edges: ``m . x + c`` is the signed
    distance (m, positive on the chart) of a point ``x`` to the south, north, west and east edge of the map
    rectangle ``[0, H] x [0, W]`` (``bounds (B, 2) = [H, W]``, m)."""
    size = np.asarray(bounds, dtype=float).reshape(B, 2)
    if not (np.isfinite(size).all() and (size > 0.0).all()):
        raise ValueError(f"VesselShield: bounds must be positive finite map extents [north, east] in m, got "
                         f"range [{size.min():g}, {size.max():g}]")
    m = np.broadcast_to(np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]), (B, 4, 2))
    c = np.stack([np.zeros(B), size[:, 0], np.zeros(B), size[:, 1]], axis=-1)
    return m, c


def _select(parts: list, B: int, cfg: VesselShieldConfig, invalid: np.ndarray, extra: dict) -> dict:
    """Concatenate candidate parts (dicts of ``(B, k, ...)`` arrays) and keep the ``max_constraints`` smallest ``h``.

    Without any obstacle input, one inert candidate (``extra`` gives its mode-specific entries) keeps the shapes
    (and the ego-state check) uniform.
    """
    if not parts:
        parts = [{"valid": np.zeros((B, 1), bool), "kind": np.full((B, 1), KIND_NONE, np.int8),
                  "h": np.full((B, 1), np.inf), "clearance": np.full((B, 1), np.inf), "radius": np.ones((B, 1)),
                  "centre": np.zeros((B, 1, 2)), "obs_vel": np.zeros((B, 1, 2)), **extra}]
    keys = parts[0].keys()
    cat = {k: np.concatenate([q[k] for q in parts], axis=1) for k in keys}
    valid = cat["valid"] & (cat["clearance"] <= cfg.perception_radius)
    key = np.where(valid, cat["h"], np.inf)
    order = np.argsort(key, axis=1, kind="stable")[:, : min(key.shape[1], cfg.max_constraints)]
    rows = np.arange(B)[:, None]
    out = {k: v[rows, order] for k, v in cat.items()}
    valid = valid[rows, order]
    out["valid"] = valid
    out["centre"] = np.where(valid[..., None], out["centre"], 0.0)
    out["radius"] = np.where(valid, out["radius"], 0.0)
    out["kind"] = np.where(valid, out["kind"], KIND_NONE)
    out["clearance"] = np.where(valid, out["clearance"], np.inf)
    out["h"] = np.where(valid, out["h"], np.inf)
    out["invalid"] = invalid
    return out


def hocbf_geometry(cfg: VesselShieldConfig, own_r: np.ndarray, eta, nu, *obstacles, bounds=None) -> dict:
    """Candidates of the position HOCBF: relative position ``p`` and velocity ``p_dot`` of the controlled point
    (the body origin, or ``lookahead`` m ahead) to each obstacle point, keep-out radius ``d``, ``flat`` edges; the
    chart's edges (``bounds``) as straight edges through the nearest point on each."""
    B, la = eta.shape[0], cfg.lookahead
    point, vel = lookahead_point(eta, la), position_velocity(eta, nu, la)
    (circ, poly, ves, invalid) = _inputs(B, *obstacles)
    parts = []

    def add(obs, obs_vel, d, clear, valid, flat, kind):
        p = point[:, None, :] - obs
        h = np.einsum("bki,bki->bk", p, p) - d * d
        parts.append({"valid": valid, "kind": np.full(valid.shape, kind, np.int8), "h": h, "clearance": clear,
                      "radius": d, "centre": obs, "obs_vel": obs_vel, "p": p,
                      "p_dot": vel[:, None, :] - obs_vel, "flat": flat})

    if circ is not None:
        c, ok = circ
        dist = np.linalg.norm(eta[:, None, :2] - c[..., :2], axis=-1)
        add(c[..., :2], np.zeros_like(c[..., :2]), c[..., 2] + cfg.d_safe_static + own_r[:, None] + la,
            dist - c[..., 2] - own_r[:, None], ok, np.zeros(ok.shape, bool), KIND_CIRCLE)
    if poly is not None:
        v, m, vm = poly
        nearest, inside, usable = polygon_points(point, v, vm)
        invalid += (m & ~usable).sum(-1)
        outward = nearest - point[:, None, :]
        gap = np.linalg.norm(outward, axis=-1)
        # Inside: a virtual obstacle point d/2 behind the ego, so p points to the nearest edge, h = -3/4 d^2 and
        # the row's bound stays of the order of the braking acceleration (a point at the ego would give -inf).
        d = np.full(m.shape, cfg.d_safe_static) + own_r[:, None] + la
        virtual = point[:, None, :] - 0.5 * d[..., None] * outward / np.maximum(gap, 1e-12)[..., None]
        obs = np.where(inside[..., None], virtual, nearest)
        add(obs, np.zeros_like(obs), d, np.where(inside, -gap, gap) - own_r[:, None], m & usable,
            np.ones(m.shape, bool), KIND_POLYGON)
    if ves is not None:
        pos, ov, ok, rv, _ = ves
        dist = np.linalg.norm(eta[:, None, :2] - pos, axis=-1)
        add(pos, ov, cfg.d_safe_vessel + rv + own_r[:, None] + la, dist - rv - own_r[:, None], ok,
            np.zeros(ok.shape, bool), KIND_VESSEL)
    if bounds is not None:
        m, c = _edges(bounds, B)
        gap = np.einsum("bki,bi->bk", m, point) + c
        d = np.full(gap.shape, cfg.d_safe_boundary) + own_r[:, None] + la
        # Off the chart: a virtual point d/2 beyond the ego, as for a polygon's inside, so p points back on.
        obs = point[:, None] - np.where(gap[..., None] < 0.0, 0.5 * d[..., None], gap[..., None]) * m
        add(obs, np.zeros_like(obs), d, np.einsum("bki,bi->bk", m, eta[:, :2]) + c - own_r[:, None],
            np.ones(gap.shape, bool), np.ones(gap.shape, bool), KIND_BOUNDARY)
    if parts:
        for q in parts:  # the HOCBF keeps the nearest obstacles (its h is m^2, the nearest are the smallest)
            q["h"] = np.where(q["valid"], q["clearance"], np.inf)
    out = _select(parts, B, cfg, invalid, {"p": np.ones((B, 1, 2)), "p_dot": np.zeros((B, 1, 2)),
                                           "flat": np.zeros((B, 1), bool)})
    p = out["p"]
    out["h"] = np.where(out["valid"], np.einsum("bki,bki->bk", p, p) - out["radius"] ** 2, np.inf)
    return out


def predictive_geometry(cfg: VesselShieldConfig, own_r: np.ndarray, eta, nu, *obstacles,
                        surge: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None, bounds=None) -> dict:
    """Candidates of the predictive barrier (:mod:`usv_mj.shield.predictive`): ``h`` the predicted clearance margin
    (m) over the horizon of the better backup (``cfg.backups``), ``tau`` its time, ``n`` the unit direction that
    increases it, ``jvn`` and ``q`` its Jacobian terms, ``backup`` which one (index into ``cfg.backups``).

    ``surge = (k, a_astern, a_ahead)``: the surge damping rate (1/s) and the full-astern and full-ahead
    accelerations (m/s^2) of the brake and flee backups, ``(B,)`` each. ``bounds (B, 2)``: the chart's extent
    ``[H, W]`` (m), whose edges become keep-in barriers (module docstring).
    """
    B = eta.shape[0]
    p, V, r = eta[:, :2], position_velocity(eta, nu), nu[:, 2]
    taus = sample_times(cfg.tau_min_s, cfg.horizon_s, cfg.sample_dt_s)
    paths = []
    for name in cfg.backups:
        if name == "hold":
            paths.append(HoldPath(p, V, r))
            continue
        if surge is None:
            raise ValueError(f"predictive_geometry: the {name} backup needs surge=(k, a_astern, a_ahead)")
        if name == "brake":
            paths.append(BrakePath(p, V, surge[0], surge[1], cfg.brake_delay_s))
        else:
            paths.append(FleePath(p, V, eta[:, 2], r, surge[0], surge[2]))
    (circ, poly, ves, invalid) = _inputs(B, *obstacles)
    parts = []

    def best(values: list) -> np.ndarray:
        """Index of the backup with the largest clearance, per candidate."""
        return np.argmax(np.stack(values, 0), axis=0)

    static_paths = [path for path in paths if not isinstance(path, FleePath)] or paths

    def add_points(obs, obs_vel, R, clear, valid, kind, obs_r=None, accel=0.0):
        # Fleeing straight ahead is never better than holding course against a static obstacle: statics use the
        # other backups only (the backup index is that of cfg.backups all the same).
        use = paths if kind == KIND_VESSEL else static_paths
        # The brake backup ends at rest: traffic is predicted straight for it, and must pass clear after the
        # horizon as well (terminal_s); the hold backup uses the turn of the traffic.
        res = [point_clearance(path, obs, obs_vel, taus, None if isinstance(path, BrakePath) else obs_r, accel,
                               terminal_s=cfg.brake_terminal_s if isinstance(path, BrakePath) else 0.0)
               for path in use]
        j = best([x[0] for x in res])
        dist, tau = (np.choose(j, [x[i] for x in res]) for i in (0, 1))
        d, vel_at = (_choose3(j, [x[i] for x in res]) for i in (2, 3))
        # On a collision course (d(tau*) ~ 0: every intercepting pursuer) the direction of d is noise, and a
        # gradient that flips sides from one decision to the next turns the ego neither way. The row direction n
        # is therefore taken from d shifted by side_bias * R to the starboard of the relative motion at tau*
        # (a pass with the obstacle to port, COLREGs Rules 14-15); h itself is the unbiased clearance.
        own_v = _choose3(j, [path.velocity(tau) for path in use])
        rel = own_v - vel_at
        rel_n = np.linalg.norm(rel, axis=-1, keepdims=True)
        side = np.where(rel_n > 1e-6, np.stack([-rel[..., 1], rel[..., 0]], -1) / np.maximum(rel_n, 1e-6), 0.0)
        biased = d + (cfg.side_bias * R)[..., None] * side
        bn = np.linalg.norm(biased, axis=-1)
        fallback = np.broadcast_to(np.stack([-np.sin(eta[:, 2]), np.cos(eta[:, 2])], -1)[:, None], d.shape)
        n = np.where((bn > 1e-9)[..., None], biased / np.maximum(bn, 1e-9)[..., None], fallback)
        jac = [path.jacobian_terms(tau, n) for path in use]
        index = np.array([paths.index(path) for path in use], np.int8)
        parts.append({"valid": valid, "kind": np.full(valid.shape, kind, np.int8), "h": dist - R, "clearance": clear,
                      "radius": R, "centre": obs, "obs_vel": vel_at, "n": n, "tau": tau,
                      "jvn": _choose3(j, [x[0] for x in jac]), "q": np.choose(j, [x[1] for x in jac]),
                      "drift": np.choose(j, [x[2] for x in jac]), "backup": index[j]})

    if circ is not None:
        c, ok = circ
        dist = np.linalg.norm(p[:, None] - c[..., :2], axis=-1)
        add_points(c[..., :2], np.zeros_like(c[..., :2]), c[..., 2] + cfg.d_safe_static + own_r[:, None],
                   dist - c[..., 2] - own_r[:, None], ok, KIND_CIRCLE)
    if ves is not None:
        pos, ov, ok, rv, yr = ves
        dist = np.linalg.norm(p[:, None] - pos, axis=-1)
        add_points(pos, ov, cfg.d_safe_vessel + rv + own_r[:, None], dist - rv - own_r[:, None], ok, KIND_VESSEL,
                   yr if cfg.vessel_turn else None, cfg.vessel_accel)
    if poly is not None:
        v, m, vm = poly
        nearest, inside, usable = polygon_points(p, v, vm)
        invalid += (m & ~usable).sum(-1)
        gap = np.linalg.norm(nearest - p[:, None], axis=-1)
        clear = np.where(inside, -gap, gap) - own_r[:, None]
        valid = m & usable
        # Only polygons the prediction can reach: the columns of P no env reaches are not evaluated at all.
        reach = np.linalg.norm(V, axis=-1) * cfg.horizon_s + cfg.d_safe_static + own_r
        cols = np.flatnonzero((valid & (clear <= np.minimum(reach[:, None], cfg.perception_radius))).any(0))
        R = np.full(m.shape, cfg.d_safe_static) + own_r[:, None]
        shape = m.shape
        h, tau, n, centre = np.full(shape, np.inf), np.ones(shape), np.zeros(shape + (2,)), nearest.copy()
        jvn, q, drift, backup = np.zeros(shape + (2,)), np.zeros(shape), np.zeros(shape), np.zeros(shape, np.int8)
        if cols.size:
            res = [polygon_clearance(path, v[:, cols], vm[:, cols], taus) for path in static_paths]
            j = best([x[0] for x in res])
            dmin, tk = np.choose(j, [x[0] for x in res]), np.choose(j, [x[1] for x in res])
            nk, ck = _choose3(j, [x[2] for x in res]), _choose3(j, [x[3] for x in res])
            jac = [path.jacobian_terms(tk, nk) for path in static_paths]
            h[:, cols], tau[:, cols], n[:, cols], centre[:, cols] = dmin - R[:, cols], tk, nk, ck
            jvn[:, cols], q[:, cols] = _choose3(j, [x[0] for x in jac]), np.choose(j, [x[1] for x in jac])
            drift[:, cols] = np.choose(j, [x[2] for x in jac])
            backup[:, cols] = np.array([paths.index(path) for path in static_paths], np.int8)[j]
        reachable = np.zeros(shape, bool)
        reachable[:, cols] = True
        parts.append({"valid": valid & reachable, "kind": np.full(shape, KIND_POLYGON, np.int8), "h": h,
                      "clearance": clear, "radius": R, "centre": centre, "obs_vel": np.zeros(shape + (2,)),
                      "n": n, "tau": tau, "jvn": jvn, "q": q, "drift": drift, "backup": backup})
    if bounds is not None:
        m, c = _edges(bounds, B)
        res = []
        for path in static_paths:
            gap = np.einsum("bki,bsi->bks", m, path.at(np.broadcast_to(taus, (B,) + taus.shape))) + c[..., None]
            k = np.argmin(gap, axis=-1)
            res.append((np.take_along_axis(gap, k[..., None], -1)[..., 0], taus[k]))
        j = best([x[0] for x in res])
        dmin, tau = np.choose(j, [x[0] for x in res]), np.choose(j, [x[1] for x in res])
        jac = [path.jacobian_terms(tau, m) for path in static_paths]
        centre = _choose3(j, [path.at(tau) for path in static_paths]) - dmin[..., None] * m  # point on the edge
        R = np.full(dmin.shape, cfg.d_safe_boundary) + own_r[:, None]
        parts.append({"valid": np.ones(dmin.shape, bool), "kind": np.full(dmin.shape, KIND_BOUNDARY, np.int8),
                      "h": dmin - R, "clearance": np.einsum("bki,bi->bk", m, p) + c - own_r[:, None], "radius": R,
                      "centre": centre, "obs_vel": np.zeros(m.shape), "n": np.array(m), "tau": tau,
                      "jvn": _choose3(j, [x[0] for x in jac]), "q": np.choose(j, [x[1] for x in jac]),
                      "drift": np.choose(j, [x[2] for x in jac]),
                      "backup": np.array([paths.index(path) for path in static_paths], np.int8)[j]})
    return _select(parts, B, cfg, invalid, {"n": np.zeros((B, 1, 2)), "tau": np.ones((B, 1)),
                                            "jvn": np.zeros((B, 1, 2)), "q": np.zeros((B, 1)),
                                            "drift": np.zeros((B, 1)),
                                            "backup": np.zeros((B, 1), np.int8)})


def _choose3(j: np.ndarray, arrays: list) -> np.ndarray:
    """``arrays[j]`` element-wise for ``(B, K, 2)`` arrays and ``j (B, K)``."""
    return np.take_along_axis(np.stack(arrays, 0), j[None, ..., None], axis=0)[0]
