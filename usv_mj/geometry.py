"""Planar geometry primitives, compiled: the one home of angle wrapping, the body/NED rotation R(psi), the closest
point of approach and point-to-segment / point-to-polygon distances.

Conventions (:mod:`usv_mj.frames`): positions ``[north, east]`` in m, velocities ``[v_north, v_east]`` in m/s,
headings and courses in rad clockwise from north, body-frame vectors ``[ahead, starboard]`` (FRD surge and sway).
Polygons are vertex rings ``[north, east]`` (m) with an implied closing edge from the last vertex back to the
first, convex or not; padded batches are ``(B, P, K, 2)`` with a vertex count per polygon (0: empty slot).

Each primitive has a scalar compiled form (:mod:`usv_mj.jit`) that kernels call per element and, where the batch
needs it, a numpy-facing form that runs one kernel over broadcast arrays. Distinct meanings have distinct names:

* :func:`polygon_signed_distance` / :func:`polygon_signed_distances`: signed distance to a polygon's *boundary*
  (negative inside) and the nearest boundary point.
* :func:`polygon_region_distance`: unsigned distance to the closed polygon *region* (0 inside).
* :func:`point_segment_distance` / :func:`segment_distance`: distances to line segments.
* A hull's *clearance* (its rectangle against obstacles) is footprint geometry: :mod:`usv_mj.tasks.geometry`.
"""

from __future__ import annotations

import math

import numpy as np

from usv_mj.jit import njit

TWO_PI = 2.0 * math.pi
#: Relative speed (m/s) below which two vessels are treated as having no relative motion (CPA).
RELATIVE_SPEED_EPS = 1e-6


def _f64(array) -> np.ndarray:
    return np.ascontiguousarray(array, np.float64)


# --------------------------------------------------------------------------------------------------
# Angles.
def wrap_pi(angle: np.ndarray | float) -> np.ndarray:
    """Angles in rad wrapped to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % TWO_PI - np.pi


def wrap_360(angle_deg: np.ndarray | float) -> np.ndarray:
    """Angles in degrees wrapped to [0, 360)."""
    return np.mod(angle_deg, 360.0)


@njit
def wrap_angle(angle: float) -> float:
    """:func:`wrap_pi` of one angle (rad) in compiled code: to [-pi, pi), the same value to the last bit."""
    shifted = angle + math.pi
    if not 0.0 <= shifted < TWO_PI:  # in range, the remainder is the value itself: skip its cost
        shifted %= TWO_PI
    return shifted - math.pi


# --------------------------------------------------------------------------------------------------
# The rotation R(psi) between the body frame and NED: eta_dot = R(psi) nu (Fossen 2021, Ch. 2, in 3 DOF).
@njit
def body_to_ned(psi: float, ahead: float, starboard: float) -> tuple[float, float]:
    """NED components ``(north, east)`` of the body-frame vector ``[ahead, starboard]`` at heading ``psi`` (rad):
    R(psi) [u, v]."""
    c, s = math.cos(psi), math.sin(psi)
    return c * ahead - s * starboard, s * ahead + c * starboard


@njit
def ned_to_body(psi: float, north: float, east: float) -> tuple[float, float]:
    """Body-frame components ``(ahead, starboard)`` of the NED vector ``[north, east]`` at heading ``psi`` (rad):
    R(psi)^T [n, e]."""
    c, s = math.cos(psi), math.sin(psi)
    return c * north + s * east, -s * north + c * east


def ground_velocity(eta: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Velocity over ground ``[v_north, v_east]`` (m/s) from poses eta (..., 3) and body velocities nu (..., 3):
    R(psi) [u, v] (:func:`body_to_ned`), broadcasting over the leading axes."""
    eta, nu = np.asarray(eta, float), np.asarray(nu, float)
    shape = np.broadcast_shapes(eta.shape[:-1], nu.shape[:-1])
    eta, nu = (a if a.shape[:-1] == shape else np.broadcast_to(a, (*shape, a.shape[-1])) for a in (eta, nu))
    velocity = np.empty((*shape, 2))
    _ground_velocity_kernel(_f64(eta).reshape(-1, eta.shape[-1]), _f64(nu).reshape(-1, nu.shape[-1]),
                            velocity.reshape(-1, 2))
    return velocity


@njit
def _ground_velocity_kernel(eta, nu, velocity):
    """:func:`body_to_ned` of n poses (n, 3) and body velocities (n, 3) into ``velocity`` (n, 2)."""
    for i in range(eta.shape[0]):
        velocity[i, 0], velocity[i, 1] = body_to_ned(eta[i, 2], nu[i, 0], nu[i, 1])


def to_body(offset: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """``[ahead, starboard]`` components (m) of NED offsets (..., 2) in the body frame of ``heading`` (...,) (rad):
    R(psi)^T, as :func:`ned_to_body`."""
    c, s = np.cos(heading)[..., None], np.sin(heading)[..., None]
    north, east = offset[..., 0:1], offset[..., 1:2]
    return np.concatenate([c * north + s * east, -s * north + c * east], axis=-1)


# --------------------------------------------------------------------------------------------------
# Closest point of approach of two vessels holding course and speed.
def cpa(p_own: np.ndarray, v_own: np.ndarray, p_tgt: np.ndarray, v_tgt: np.ndarray,
        eps: float = RELATIVE_SPEED_EPS) -> tuple[np.ndarray, np.ndarray]:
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
    r = np.asarray(p_tgt, float) - np.asarray(p_own, float)
    v = np.asarray(v_tgt, float) - np.asarray(v_own, float)
    shape = r.shape
    if v.shape != shape:  # (np.broadcast_to is slow: only where needed)
        shape = np.broadcast(r, v).shape
        r, v = np.broadcast_to(r, shape), np.broadcast_to(v, shape)
    r, v = np.ascontiguousarray(r).reshape(-1, 2), np.ascontiguousarray(v).reshape(-1, 2)
    tcpa, dcpa = np.empty(len(r)), np.empty(len(r))
    _cpa_kernel(r, v, float(eps), tcpa, dcpa)
    return tcpa.reshape(shape[:-1]), dcpa.reshape(shape[:-1])


@njit
def cpa_pair(r_n: float, r_e: float, v_n: float, v_e: float, eps: float) -> tuple[float, float]:
    """``(tcpa, dcpa)`` (s, m) of one pair from its relative position (m) and velocity (m/s), as :func:`cpa`."""
    vv = v_n * v_n + v_e * v_e
    tcpa = -(r_n * v_n + r_e * v_e) / vv if vv >= eps * eps else math.inf
    t = tcpa if vv >= eps * eps else 0.0
    d_n, d_e = r_n + v_n * t, r_e + v_e * t
    return tcpa, math.sqrt(d_n * d_n + d_e * d_e)  # not hypot: 10x slower, and the metres never overflow


@njit
def _cpa_kernel(r, v, eps, tcpa, dcpa):
    """:func:`cpa_pair` over flat pairs: relative positions ``r`` and velocities ``v`` (n, 2) -> (n,) outputs."""
    for i in range(r.shape[0]):
        tcpa[i], dcpa[i] = cpa_pair(r[i, 0], r[i, 1], v[i, 0], v[i, 1], eps)


def is_closing(tcpa: np.ndarray) -> np.ndarray:
    """True where the CPA lies in the future (``0 < tcpa < inf``): the range is decreasing."""
    tcpa = np.asarray(tcpa, float)
    return (tcpa > 0.0) & np.isfinite(tcpa)


# --------------------------------------------------------------------------------------------------
# Segments and polygons.
@njit
def segment_point(north, east, n0, e0, seg_n, seg_e, length2):
    """Squared distance (m^2) from a point to the segment from (n0, e0) along (seg_n, seg_e) (``length2`` its
    squared length, m^2), and the segment point nearest to it: the projection clamped to the segment."""
    along = (north - n0) * seg_n + (east - e0) * seg_e
    # clip(along / length2, 0, 1) (length2 = 0 gives along = 0), dividing only when the projection is inside
    t = 0.0 if along <= 0.0 else (1.0 if along >= length2 else along / length2)
    q_n, q_e = n0 + t * seg_n, e0 + t * seg_e
    d_n, d_e = north - q_n, east - q_e
    return d_n * d_n + d_e * d_e, q_n, q_e


@njit
def ray_crosses(north, east, n0, e0, n1, e1) -> bool:
    """Whether the ray from the point along +east crosses the edge (n0, e0)-(n1, e1) (even-odd ray casting)."""
    return (n0 > north) != (n1 > north) and east < e0 + (north - n0) * (e1 - e0) / (n1 - n0)


@njit
def is_nearer(d2, best, first) -> bool:
    """Whether an edge at squared distance ``d2`` replaces the best so far (``np.argmin``: first minimum, or first
    NaN). Squares compare like distances (sqrt is monotonic), so one root is taken at the end."""
    return first or d2 < best or (d2 != d2 and best == best)


@njit
def polygon_signed_distance(north: float, east: float, vertices: np.ndarray,
                            count: int) -> tuple[float, float, float]:
    """Signed distance (m, negative inside) from a point to one polygon's boundary, and the nearest boundary point.

    ``vertices`` (K, 2) of which the first ``count`` (>= 1) are real; the closing edge goes back to vertex 0.
    The nearest point is that of the nearest edge (the first on ties); inside is an odd number of crossings.
    """
    best, near_n, near_e, crossings = math.inf, 0.0, 0.0, 0
    for k in range(count):
        n0, e0 = vertices[k, 0], vertices[k, 1]
        following = k + 1 if k + 1 < count else 0
        n1, e1 = vertices[following, 0], vertices[following, 1]
        seg_n, seg_e = n1 - n0, e1 - e0
        d2, q_n, q_e = segment_point(north, east, n0, e0, seg_n, seg_e, seg_n * seg_n + seg_e * seg_e)
        if is_nearer(d2, best, k == 0):
            best, near_n, near_e = d2, q_n, q_e
        if ray_crosses(north, east, n0, e0, n1, e1):
            crossings += 1
    root = math.sqrt(best)
    return (-root if crossings % 2 == 1 else root), near_n, near_e


def polygon_signed_distances(points: np.ndarray, vertices: np.ndarray, counts: np.ndarray,
                             candidate: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`polygon_signed_distance` of points (B, Q, 2) to padded polygons: signed distances (m, negative
    inside) (B, Q, P) and nearest boundary points (B, Q, P, 2).

    Args:
      points: (B, Q, 2) m.
      vertices: (B, P, K, 2) padded vertices (m); counts: (B, P) vertex counts (0: empty slot).
      candidate: (B, P) which (sim, polygon) pairs to compute (default: every non-empty slot); the others
        get +inf and nearest point (0, 0), so a caller can skip polygons a bounding-circle test puts out of reach.

    Each sim is computed from its own data only (sim ``k`` of a batch equals its one-sim result bit for bit).
    """
    points, vertices, counts = _f64(points), _f64(vertices), np.ascontiguousarray(counts, np.int64)
    b, q, p = points.shape[0], points.shape[1], vertices.shape[1]
    candidate = np.ones((b, p), bool) if candidate is None else np.ascontiguousarray(candidate, bool)
    distance, nearest = np.empty((b, q, p)), np.empty((b, q, p, 2))
    _signed_distances_kernel(points, vertices, counts, candidate, distance, nearest)
    return distance, nearest


@njit
def _signed_distances_kernel(points, vertices, counts, candidate, distance, nearest):
    """:func:`polygon_signed_distance` of every (sim, point, polygon); +inf and (0, 0) where not a non-empty
    candidate."""
    for b in range(points.shape[0]):
        for j in range(vertices.shape[1]):
            compute = candidate[b, j] and counts[b, j] > 0
            for i in range(points.shape[1]):
                if compute:
                    distance[b, i, j], nearest[b, i, j, 0], nearest[b, i, j, 1] = polygon_signed_distance(
                        points[b, i, 0], points[b, i, 1], vertices[b, j], counts[b, j])
                else:
                    distance[b, i, j], nearest[b, i, j, 0], nearest[b, i, j, 1] = math.inf, 0.0, 0.0


def masked_polygons(vertices: np.ndarray, vertex_mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Polygons given as vertices (..., K, 2) (m) with a validity mask (..., K) as rings of K vertices each, for
    :func:`polygon_signed_distances` with every count K, and whether each is usable (...).

    A polygon is usable with a valid first vertex and at least two valid, finite vertices. A masked vertex repeats
    the last valid one before it (a zero-length edge, which changes no distance); an unusable polygon becomes the
    point (0, 0).
    """
    k = vertices.shape[-2]
    finite = np.isfinite(np.where(vertex_mask[..., None], vertices, 0.0)).all((-1, -2))
    usable = vertex_mask[..., 0] & (vertex_mask.sum(-1) >= 2) & finite
    last = np.maximum.accumulate(np.where(vertex_mask, np.arange(k), 0), axis=-1)  # the last valid vertex so far
    ring = np.take_along_axis(np.where(usable[..., None, None], vertices, 0.0), last[..., None], axis=-2)
    return ring, usable


def polygon_region_distance(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Unsigned distance (m) from points (..., 2) to one closed polygon *region* (K, 2): 0 inside (an odd number
    of ray crossings), the distance to the nearest edge (:func:`segment_distance`) outside; shape (...)."""
    points = _f64(points)
    out = np.empty(points.shape[:-1])
    _region_distance_kernel(points.reshape(-1, 2), _f64(vertices), out.reshape(-1))
    return out


@njit
def _region_distance_kernel(points, vertices, out):
    """:func:`polygon_region_distance` of every point (P, 2) into ``out`` (P,)."""
    count = vertices.shape[0]
    for i in range(points.shape[0]):
        north, east, best, crossings = points[i, 0], points[i, 1], math.inf, 0
        for k in range(count):
            following = k + 1 if k + 1 < count else 0
            n0, e0, n1, e1 = vertices[k, 0], vertices[k, 1], vertices[following, 0], vertices[following, 1]
            best = min(best, segment_distance(north, east, n0, e0, n1, e1))
            if ray_crosses(north, east, n0, e0, n1, e1):
                crossings += 1
        out[i] = 0.0 if crossings % 2 == 1 else best


@njit
def segment_distance(north, east, n0, e0, n1, e1):
    """Distance (m) from a point to the segment (n0, e0)-(n1, e1): |(p - a) - t (b - a)| with t the projection
    clamped to [0, 1]. The scenario generator and the occupancy grid use this form (their former numpy arithmetic,
    to the last bit); the polygon distances use :func:`segment_point`, which also gives the nearest point."""
    ab_n, ab_e = n1 - n0, e1 - e0
    ap_n, ap_e = north - n0, east - e0
    t = (ap_n * ab_n + ap_e * ab_e) / max(ab_n * ab_n + ab_e * ab_e, 1e-300)
    t = min(max(t, 0.0), 1.0)
    r_n, r_e = ap_n - t * ab_n, ap_e - t * ab_e
    return math.sqrt(r_n * r_n + r_e * r_e)


def point_segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances (in the input unit) from points (P, 2) to the segments ``a[e] -> b[e]`` (E, 2), shape (P, E)
    (:func:`segment_distance`)."""
    points, a, b = _f64(np.reshape(points, (-1, 2))), _f64(np.reshape(a, (-1, 2))), _f64(np.reshape(b, (-1, 2)))
    out = np.empty((len(points), len(a)))
    _segment_distance_kernel(points, a, b, out)
    return out


@njit
def _segment_distance_kernel(points, a, b, out):
    """:func:`segment_distance` of every (point, segment) into ``out`` (P, E)."""
    for i in range(points.shape[0]):
        for e in range(a.shape[0]):
            out[i, e] = segment_distance(points[i, 0], points[i, 1], a[e, 0], a[e, 1], b[e, 0], b[e, 1])
