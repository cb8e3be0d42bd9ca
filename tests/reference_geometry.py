"""Independent numpy oracles of the compiled geometry kernels: the numpy implementations as they were before
they moved into numba kernels, copied verbatim, for tests/test_geometry_kernels.py.

Copied from usv_mj/colregs/geometry.py (cpa), usv_mj/tasks/geometry.py (to_body, footprint_corners,
circle_clearance, polygon_distance, polygon_clearance), usv_mj/tasks/perception.py (nearest_obstacles,
ground_velocity), usv_mj/tasks/trg.py (build_trg), usv_mj/frames.py (wrap_pi), usv_mj/planning/grid.py
(point_segment_distance and the region distance, there called polygon_distance, with matplotlib's inside test),
usv_mj/shield/geometry.py (polygon_points) and usv_mj/shield/predictive.py (polygon_clearance, here
path_polygon_clearance), as they were before they moved into usv_mj/geometry.py. Do not change them to follow
the kernels: they are the reference.
"""

from __future__ import annotations

import numpy as np
from matplotlib.path import Path

from usv_mj.colregs import CONVERSE_ENCOUNTER, Encounter, classify_encounter
from usv_mj.geometry import RELATIVE_SPEED_EPS
from usv_mj.tasks.trg import TRG, EdgeKind, EntityKind, TRGConfig



def cpa(
    p_own: np.ndarray,
    v_own: np.ndarray,
    p_tgt: np.ndarray,
    v_tgt: np.ndarray,
    eps: float = RELATIVE_SPEED_EPS,
) -> tuple[np.ndarray, np.ndarray]:
    """Time and distance at the closest point of approach, assuming both vessels hold course and speed.

    With relative position ``r = p_tgt - p_own`` and relative velocity ``v = v_tgt - v_own``,
    ``tcpa = -(r . v) / |v|^2`` and ``dcpa = |r + v tcpa|``.

    Conventions:
        * **Opening targets** (range already increasing) get a **negative** ``tcpa``: the CPA lies in the
          past of the straight-line extrapolation, and ``dcpa`` is the distance at that past CPA (so it may be
          smaller than the current range). Use :func:`is_closing` to tell closing from opening.
        * **No relative motion** (``|v| < eps``): ``tcpa = +inf`` and ``dcpa`` = the current range.

    Args:
        p_own: Own position ``[north, east]`` (m), shape ``(..., 2)``.
        v_own: Own velocity over ground ``[v_north, v_east]`` (m/s), shape ``(..., 2)``.
        p_tgt: Target position (m), shape ``(..., 2)``, broadcast against ``p_own``.
        v_tgt: Target velocity (m/s), shape ``(..., 2)``.
        eps: Relative speed (m/s) below which the vessels are treated as relatively at rest.

    Returns:
        ``(tcpa, dcpa)`` in s and m, each shaped like the broadcast batch axes.
    """
    p_own, p_tgt = np.asarray(p_own, float), np.asarray(p_tgt, float)
    v_own, v_tgt = np.asarray(v_own, float), np.asarray(v_tgt, float)
    # Written per component: no (..., 2) temporaries on the hot path (the TRG calls this on B x N x N pairs).
    r_n, r_e = p_tgt[..., 0] - p_own[..., 0], p_tgt[..., 1] - p_own[..., 1]
    v_n, v_e = v_tgt[..., 0] - v_own[..., 0], v_tgt[..., 1] - v_own[..., 1]
    r_n, r_e, v_n, v_e = np.broadcast_arrays(r_n, r_e, v_n, v_e)
    vv = v_n * v_n + v_e * v_e
    moving = vv >= eps * eps
    tcpa = np.where(moving, -(r_n * v_n + r_e * v_e) / np.where(moving, vv, 1.0), np.inf)
    t = np.where(moving, tcpa, 0.0)
    dcpa = np.hypot(r_n + v_n * t, r_e + v_e * t)
    return tcpa, dcpa


def wrap_pi(angle: np.ndarray | float) -> np.ndarray:
    """Wrap angles in rad to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def ground_velocity(eta: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """NED velocity from pose and body velocity: R(psi) [u, v], (..., 2)."""
    c, s = np.cos(eta[..., 2]), np.sin(eta[..., 2])
    return np.stack([c * nu[..., 0] - s * nu[..., 1], s * nu[..., 0] + c * nu[..., 1]], axis=-1)


def point_segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances from points (P, 2) to segments ``a[e]→b[e]`` (E, 2), shape (P, E), in the input unit."""
    ab = b - a  # (E, 2)
    ap = points[:, None, :] - a[None, :, :]  # (P, E, 2)
    denom = np.maximum(np.einsum("ej,ej->e", ab, ab), 1e-300)
    t = np.clip(np.einsum("pej,ej->pe", ap, ab) / denom, 0.0, 1.0)
    return np.linalg.norm(ap - t[..., None] * ab[None], axis=-1)


def polygon_region_distance(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Euclidean distance (m) from points (P, 2) to a closed polygon region (0 inside), shape (P,)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    edges_a, edges_b = vertices, np.roll(vertices, -1, axis=0)
    dist = point_segment_distance(points, edges_a, edges_b).min(axis=1)
    inside = Path(vertices).contains_points(points)
    return np.where(inside, 0.0, dist)


def polygon_points(point: np.ndarray, verts: np.ndarray, vmask: np.ndarray):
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


def path_polygon_clearance(path, verts: np.ndarray, vmask: np.ndarray,
                      taus: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Smallest signed predicted distance of ``path`` to padded polygons ``(B, P, Nv, 2)`` (``vmask (B, P, Nv)``,
    valid vertices first) over the sampled horizon; negative where a predicted position is inside.

    Returns ``(dist (B, P), tau* (B, P), n (B, P, 2), nearest (B, P, 2), usable (B, P))``: ``n`` the unit vector
    that increases the distance (away from the boundary outside, towards it inside), ``nearest`` the boundary
    point then.
    """
    nv = verts.shape[-2]
    finite = np.isfinite(np.where(vmask[..., None], verts, 0.0)).all((-1, -2))
    usable = vmask[..., 0] & (vmask.sum(-1) >= 2) & finite
    last = np.maximum.accumulate(np.where(vmask, np.arange(nv), 0), axis=-1)  # pad with the last valid vertex
    v = np.take_along_axis(np.where(usable[..., None, None], verts, 0.0), last[..., None], axis=-2)  # (B, P, Nv, 2)
    edge = np.roll(v, -1, axis=-2) - v
    own = path.at(np.broadcast_to(taus, (verts.shape[0],) + taus.shape))  # (B, S, 2)
    pt = own[:, None, :, None, :]  # (B, 1, S, 1, 2)
    rel = pt - v[:, :, None]  # (B, P, S, Nv, 2)
    length2 = np.maximum(np.einsum("bpvi,bpvi->bpv", edge, edge), 1e-12)[:, :, None]
    t = np.clip(np.einsum("bpsvi,bpvi->bpsv", rel, edge) / length2, 0.0, 1.0)
    off = rel - t[..., None] * edge[:, :, None]  # point - candidate
    d2 = np.einsum("bpsvi,bpsvi->bpsv", off, off)
    best = np.argmin(d2, axis=-1)  # (B, P, S)
    off = np.take_along_axis(off, best[..., None, None], axis=-2)[..., 0, :]  # (B, P, S, 2)
    dist = np.sqrt(np.take_along_axis(d2, best[..., None], -1)[..., 0])
    a, b = v[:, :, None], np.roll(v, -1, axis=-2)[:, :, None]  # (B, P, 1, Nv, 2)
    x, y = pt[..., 0], pt[..., 1]  # (B, 1, S, 1)
    straddle = (a[..., 1] > y) != (b[..., 1] > y)
    dy = np.where(b[..., 1] == a[..., 1], 1e-12, b[..., 1] - a[..., 1])
    inside = ((straddle & (x < a[..., 0] + (y - a[..., 1]) * (b[..., 0] - a[..., 0]) / dy)).sum(-1) % 2) == 1
    signed = np.where(inside, -dist, dist)  # (B, P, S)
    k = np.argmin(signed, axis=-1)
    sel = lambda arr: np.take_along_axis(arr, k[..., None], -1)[..., 0]  # noqa: E731
    dmin, ins = sel(signed), sel(inside)
    offk = np.take_along_axis(off, k[..., None, None], -2)[..., 0, :]
    norm = np.maximum(np.linalg.norm(offk, axis=-1), 1e-9)
    n = np.where(ins[..., None], -1.0, 1.0) * offk / norm[..., None]
    nearest = np.take_along_axis(own, k.reshape(k.shape[0], -1)[..., None], axis=1).reshape(offk.shape) - offk
    return dmin, taus[k], n, nearest, usable


def to_body(offset: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """[ahead, starboard] components (m) of NED offsets (..., 2) in the body frame of ``heading`` (...,)."""
    c, s = np.cos(heading)[..., None], np.sin(heading)[..., None]
    north, east = offset[..., 0:1], offset[..., 1:2]
    return np.concatenate([c * north + s * east, -s * north + c * east], axis=-1)


def footprint_corners(position: np.ndarray, heading: np.ndarray, length: np.ndarray, beam: np.ndarray) -> np.ndarray:
    """The four corners (..., 4, 2) of hull rectangles (bow-starboard, bow-port, stern-port, stern-starboard)."""
    half = np.stack([0.5 * np.asarray(length), 0.5 * np.asarray(beam)], axis=-1)  # (..., 2)
    signs = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]], dtype=float)
    local = signs * half[..., None, :]  # (..., 4, 2) [ahead, starboard]
    c, s = np.cos(heading)[..., None], np.sin(heading)[..., None]
    north = c * local[..., 0] - s * local[..., 1]
    east = s * local[..., 0] + c * local[..., 1]
    return np.asarray(position)[..., None, :] + np.stack([north, east], axis=-1)


def circle_clearance(position, heading, length, beam, circles, valid) -> np.ndarray:
    """Distance (m) from each hull rectangle (B,) to each circle's surface (B, C); negative when overlapping.

    Exact: the circle centre is expressed in the body frame and clamped to the rectangle.
    """
    offset = to_body(circles[..., :2] - position[:, None, :], heading[:, None])  # (B, C, 2)
    half = np.stack([0.5 * length, 0.5 * beam], axis=-1)[:, None, :]
    nearest = np.clip(offset, -half, half)
    clearance = np.linalg.norm(offset - nearest, axis=-1) - circles[..., 2]
    return np.where(valid, clearance, np.inf)


def polygon_distance(points: np.ndarray, vertices: np.ndarray, counts: np.ndarray,
                     candidate: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance (m, negative inside) and nearest boundary point of points (B, Q, 2) to polygons.

    Args:
      points: (B, Q, 2).
      vertices: (B, P, K, 2) padded vertices; counts: (B, P) vertex counts (0: empty slot).
      candidate: (B, P) which (sim, polygon) pairs to compute (default: every non-empty slot); the others
        get +inf, so a caller can skip polygons that a bounding-circle test already puts out of reach.

    Returns:
      distance (B, Q, P) and nearest points (B, Q, P, 2) (zeros where not computed).
    """
    b, q = points.shape[:2]
    p = vertices.shape[1]
    distance = np.full((b, q, p), np.inf)
    nearest_out = np.zeros((b, q, p, 2))
    pairs = (counts > 0) if candidate is None else (np.asarray(candidate, bool) & (counts > 0))
    sim, poly = np.nonzero(pairs)
    if len(sim) == 0:
        return distance, nearest_out
    start, count, pts = vertices[sim, poly], counts[sim, poly], points[sim]  # (n, K, 2), (n,), (n, Q, 2)
    index = np.arange(start.shape[1])
    following = np.where(index[None, :] + 1 < count[:, None], index + 1, 0)  # the closing edge goes back to 0
    end = np.take_along_axis(start, following[..., None], axis=1)
    seg = end - start
    rel = pts[:, :, None, :] - start[:, None]  # (n, Q, K, 2)
    length2 = (seg**2).sum(-1)[:, None]
    t = np.clip((rel * seg[:, None]).sum(-1) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
    nearest = start[:, None] + t[..., None] * seg[:, None]
    diff = pts[:, :, None, :] - nearest
    dist = np.sqrt((diff**2).sum(-1))
    real = (index[None, :] < count[:, None])[:, None]  # (n, 1, K)
    dist = np.where(real, dist, np.inf)
    k = dist.argmin(axis=-1)
    best = np.take_along_axis(dist, k[..., None], axis=-1)[..., 0]
    point = np.take_along_axis(nearest, k[..., None, None], axis=-2)[..., 0, :]
    # Inside test by ray casting along +east, over the real edges only.
    y, x = pts[..., 0][..., None], pts[..., 1][..., None]
    y0, x0, y1, x1 = start[:, None, :, 0], start[:, None, :, 1], end[:, None, :, 0], end[:, None, :, 1]
    straddle = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    inside = ((straddle & (x < x_cross) & real).sum(-1) % 2) == 1
    distance[sim, :, poly] = np.where(inside, -best, best)
    nearest_out[sim, :, poly] = point
    return distance, nearest_out


def polygon_clearance(position, heading, length, beam, vertices, counts, bounds=None,
                      reach: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Clearance (m) of hull rectangles (B,) to polygons (B, P): the smallest signed distance of the hull's
    centre and corners to each polygon (a hull corner inside the polygon gives a negative clearance), and the
    boundary point nearest to the hull centre (B, P, 2).

    ``bounds`` (bounding circles, :func:`bounding_circles`) skip polygons farther than ``reach`` + half the hull
    length: they get +inf (an exact clearance is only needed near them).
    """
    if vertices.shape[1] == 0:
        return np.zeros((len(position), 0)), np.zeros((len(position), 0, 2))
    candidate = None
    if bounds is not None:
        centre, radius = bounds
        gap = np.linalg.norm(centre - position[:, None], axis=-1) - radius
        candidate = gap <= reach + 0.5 * np.asarray(length)[:, None]
    corners = footprint_corners(position, heading, length, beam)  # (B, 4, 2)
    probes = np.concatenate([position[:, None, :], corners], axis=1)  # (B, 5, 2)
    distance, nearest = polygon_distance(probes, vertices, counts, candidate)
    return distance.min(axis=1), nearest[:, 0]


def nearest_obstacles(position: np.ndarray, scene, slots: int, max_range: float):
    """The ``slots`` nearest obstacle entities to ``position`` (B, 2) by surface distance, within ``max_range``.

    Circles enter with their centre and radius; each polygon near enough (bounding-circle test) with its
    boundary point nearest to ``position`` and radius 0. Returns centres (B, S, 2), radii (B, S), valid (B, S)
    and surface distances (B, S).
    """
    b = len(position)
    if slots == 0:
        return np.zeros((b, 0, 2)), np.zeros((b, 0)), np.zeros((b, 0), bool), np.zeros((b, 0))
    circles = scene.circles
    centre_dist = np.linalg.norm(circles[..., :2] - position[:, None], axis=-1) - circles[..., 2]
    circle_gap = np.where(scene.circle_valid, centre_dist, np.inf)
    if scene.polygons.shape[1]:
        reach = np.linalg.norm(scene.polygon_centre - position[:, None], axis=-1) - scene.polygon_radius
        poly_gap, poly_point = polygon_distance(position[:, None], scene.polygons, scene.polygon_counts,
                                                candidate=reach <= max_range)
        poly_gap, poly_point = poly_gap[:, 0], poly_point[:, 0]
    else:
        poly_gap, poly_point = np.zeros((b, 0)), np.zeros((b, 0, 2))
    centres = np.concatenate([circles[..., :2], poly_point], axis=1)
    radii = np.concatenate([circles[..., 2], np.zeros(poly_gap.shape)], axis=1)
    gaps = np.concatenate([circle_gap, poly_gap], axis=1)
    if gaps.shape[1] < slots:  # fewer candidates than slots: pad with empty ones
        pad = slots - gaps.shape[1]
        centres = np.concatenate([centres, np.zeros((b, pad, 2))], 1)
        radii = np.concatenate([radii, np.zeros((b, pad))], 1)
        gaps = np.concatenate([gaps, np.full((b, pad), np.inf)], 1)
    order = np.argsort(gaps, axis=1, kind="stable")[:, :slots]
    gap = np.take_along_axis(gaps, order, axis=1)
    valid = np.isfinite(gap) & (gap <= max_range)
    return (np.take_along_axis(centres, order[..., None], axis=1), np.take_along_axis(radii, order, axis=1), valid,
            gap)


def _empty(batch: int, count: int, *tail: int) -> np.ndarray:
    return np.zeros((batch, count, *tail))


def build_trg(
    ego_position: np.ndarray,
    ego_heading: np.ndarray,
    ego_velocity: np.ndarray,
    vessel_position: np.ndarray | None = None,
    vessel_heading: np.ndarray | None = None,
    vessel_velocity: np.ndarray | None = None,
    vessel_valid: np.ndarray | None = None,
    obstacle_center: np.ndarray | None = None,
    obstacle_radius: np.ndarray | None = None,
    obstacle_valid: np.ndarray | None = None,
    encounter: np.ndarray | None = None,
    config: TRGConfig | None = None,
) -> TRG:
    """Build the TRG of a batch of ego vessels (paper §3.4.1; edge rules in the module docstring).

    Args:
        ego_position: Ego ``[north, east]`` (m), shape ``(B, 2)``.
        ego_heading: Ego heading (rad), shape ``(B,)``.
        ego_velocity: Ego velocity over ground (m/s), shape ``(B, 2)``.
        vessel_position: Traffic positions (m), ``(B, V, 2)``; omitted means ``V = 0``.
        vessel_heading: Traffic headings (rad), ``(B, V)``.
        vessel_velocity: Traffic velocities (m/s), ``(B, V, 2)``.
        vessel_valid: Which vessel slots are filled, ``(B, V)``; all if omitted.
        obstacle_center: Obstacle centres (m), ``(B, S, 2)``; omitted means ``S = 0``.
        obstacle_radius: Obstacle radii (m), ``(B, S)``.
        obstacle_valid: Which obstacle slots are filled, ``(B, S)``; all if omitted.
        encounter: Latched ego-vessel encounter codes ``(B, V)`` (e.g. ``EncounterTracker.state``); classified
            instantaneously with ``config.colregs`` if omitted.
        config: Thresholds; defaults to ``TRGConfig()``.

    Returns:
        The :class:`TRG`.
    """
    config = config or TRGConfig()
    ego_position = np.asarray(ego_position, float)
    batch = ego_position.shape[0]
    if vessel_position is None:
        vessel_position, vessel_heading, vessel_velocity = _empty(batch, 0, 2), _empty(batch, 0), _empty(batch, 0, 2)
    if obstacle_center is None:
        obstacle_center, obstacle_radius = _empty(batch, 0, 2), _empty(batch, 0)
    vessel_position, obstacle_center = np.asarray(vessel_position, float), np.asarray(obstacle_center, float)
    n_v, n_s = vessel_position.shape[1], obstacle_center.shape[1]
    n = 1 + n_v + n_s
    vessel_valid = np.ones((batch, n_v), bool) if vessel_valid is None else np.asarray(vessel_valid, bool)
    obstacle_valid = np.ones((batch, n_s), bool) if obstacle_valid is None else np.asarray(obstacle_valid, bool)

    kind = np.array([EntityKind.EGO] + [EntityKind.VESSEL] * n_v + [EntityKind.OBSTACLE] * n_s, np.int8)
    valid = np.concatenate([np.ones((batch, 1), bool), vessel_valid, obstacle_valid], axis=1)
    position = np.concatenate([ego_position[:, None], vessel_position, obstacle_center], axis=1)
    velocity = np.concatenate([np.asarray(ego_velocity, float)[:, None], np.asarray(vessel_velocity, float),
                               np.zeros((batch, n_s, 2))], axis=1)
    radius = np.concatenate([np.zeros((batch, 1 + n_v)), np.asarray(obstacle_radius, float)], axis=1)
    # Empty slots may hold NaN or garbage: give them harmless values so no comparison warns.
    position = np.where(valid[..., None], position, 0.0)
    velocity = np.where(valid[..., None], velocity, 0.0)
    radius = np.where(valid, radius, 0.0)

    tcpa, dcpa = cpa(position[:, :, None], velocity[:, :, None], position[:, None], velocity[:, None])
    surface = radius[:, :, None] + radius[:, None, :]  # only one side of a judged pair has a radius
    dcpa = np.maximum(dcpa - surface, 0.0)
    d_north = position[:, None, :, 0] - position[:, :, None, 0]
    d_east = position[:, None, :, 1] - position[:, :, None, 1]
    gap = np.maximum(np.hypot(d_north, d_east) - surface, 0.0)

    static = kind == EntityKind.OBSTACLE
    vessel = kind == EntityKind.VESSEL
    pair_ok = ~(static[:, None] & static[None, :])
    if not config.traffic_obstacle_edges:
        pair_ok &= ~((vessel[:, None] & static[None, :]) | (static[:, None] & vessel[None, :]))
    off_diag = ~np.eye(n, dtype=bool)
    pair = valid[:, :, None] & valid[:, None, :] & (pair_ok & off_diag)

    risk = pair & (tcpa >= 0.0) & (tcpa <= config.tcpa_threshold_s) & (dcpa <= config.dcpa_threshold_m)
    proximity = pair & (gap <= config.perception_radius_m)

    if encounter is None:
        encounter = classify_encounter(ego_position[:, None], np.asarray(ego_heading, float)[:, None],
                                       np.asarray(ego_velocity, float)[:, None], position[:, 1:1 + n_v],
                                       np.asarray(vessel_heading, float), velocity[:, 1:1 + n_v], config.colregs)
    code = np.where(vessel_valid, np.asarray(encounter, np.int8), Encounter.NONE).astype(np.int8)
    encounters = np.zeros((batch, n, n), np.int8)
    encounters[:, 0, 1:1 + n_v] = code
    encounters[:, 1:1 + n_v, 0] = CONVERSE_ENCOUNTER[code]
    situational = encounters != Encounter.NONE

    kinds = (np.eye(n, dtype=bool) & valid[:, :, None]) * np.uint8(EdgeKind.SELF)
    kinds = kinds | risk * np.uint8(EdgeKind.COLLISION_RISK)
    kinds = kinds | situational * np.uint8(EdgeKind.SITUATIONAL)
    kinds = (kinds | proximity * np.uint8(EdgeKind.PROXIMITY)).astype(np.uint8)
    return TRG(kinds != 0, kinds, encounters, valid, kind, tcpa, dcpa)
