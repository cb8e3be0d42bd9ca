"""The compiled geometry kernels against their numpy oracles (tests/reference_geometry.py) on random scenes.

Exact equality where the arithmetic is the same operation for operation; ``rtol=1e-12`` where it is not: the
kernels take ``sqrt(x*x + y*y)`` where numpy took ``hypot`` (CPA distances), and compare squared distances where
numpy compared distances (a nearest boundary point on a near tie between two edges may come from the other
edge, within rounding). Every kernel also gives sim ``k`` of a batch bit for bit what a one-sim call gives.
"""

from __future__ import annotations

import types

import numpy as np
import pytest
import reference_geometry as ref

from usv_mj.geometry import (
    body_to_ned,
    cpa,
    cpa_pair,
    ground_velocity,
    ned_to_body,
    point_segment_distance,
    polygon_region_distance,
    polygon_signed_distance,
    polygon_signed_distances,
    to_body,
    wrap_angle,
    wrap_pi,
)
from usv_mj.shield.geometry import polygon_points
from usv_mj.shield.predictive import BrakePath, HoldPath, polygon_clearance, sample_times
from usv_mj.tasks.geometry import bounding_circles, circle_clearance, hull_polygon_clearance, pad_polygons
from usv_mj.tasks.perception import nearest_obstacles
from usv_mj.tasks.trg import TRGConfig, build_trg

CLOSE = dict(rtol=1e-12, atol=0.0)


def assert_same(new, old, close=()):
    """Same shapes, dtypes and values of two output tuples; the ``close`` fields to rtol 1e-12 only."""
    assert len(new) == len(old)
    for i, (a, b) in enumerate(zip(new, old)):
        a, b = np.asarray(a), np.asarray(b)
        assert a.shape == b.shape and a.dtype == b.dtype, (i, a.shape, b.shape, a.dtype, b.dtype)
        if i in close:
            np.testing.assert_allclose(a, b, **CLOSE, err_msg=f"output {i}")
        else:
            np.testing.assert_array_equal(a, b, err_msg=f"output {i}")


def assert_batch_independent(fn, args, **kwargs):
    """``fn`` on the whole batch, sliced at sim k, equals ``fn`` on sim k alone (bit for bit)."""
    whole = fn(*args, **kwargs)
    for k in (0, len(args[0]) // 2, len(args[0]) - 1):
        for x, y in zip(whole, fn(*(a[k:k + 1] for a in args), **kwargs)):
            np.testing.assert_array_equal(x[k:k + 1], y)


def random_polygons(rng, batch, slots, max_vertices, spread=300.0):
    """Star-shaped polygons (3..max_vertices vertices, some slots empty) padded as the scene pads them."""
    sets = []
    for _ in range(batch):
        polygons = []
        for _ in range(rng.integers(0, slots + 1)):
            k = rng.integers(3, max_vertices + 1)
            angle = np.sort(rng.uniform(0, 2 * np.pi, k))
            r = rng.uniform(20.0, 80.0, k)
            centre = rng.uniform(-spread, spread, 2)
            polygons.append(centre + np.stack([r * np.cos(angle), r * np.sin(angle)], -1))
        sets.append(polygons)
    return pad_polygons(sets, slots, max_vertices)


# --- Angles and the rotation R(psi) --------------------------------------------------------------------------

def test_wrap_pi_and_its_compiled_scalar_agree_bit_for_bit():
    rng = np.random.default_rng(0)
    angles = np.concatenate([rng.uniform(-50.0, 50.0, 2000), [-np.pi, np.pi, 0.0, -0.0, 3 * np.pi, -7 * np.pi,
                                                             np.nextafter(np.pi, 0.0), 1e9, np.nan]])
    wrapped = wrap_pi(angles)
    np.testing.assert_array_equal(wrapped, ref.wrap_pi(angles))
    np.testing.assert_array_equal([wrap_angle(a) for a in angles], wrapped)
    finite = wrapped[np.isfinite(wrapped)]
    assert (finite >= -np.pi).all() and (finite < np.pi).all()
    np.testing.assert_allclose(np.cos(wrapped[:-1]), np.cos(angles[:-1]), atol=1e-6)  # the same direction


def test_rotation_body_ned_against_hand_values_and_the_reference():
    # Heading east (psi = pi/2): ahead is east and starboard is south.
    np.testing.assert_allclose(body_to_ned(0.5 * np.pi, 1.0, 0.0), (0.0, 1.0), atol=1e-15)
    np.testing.assert_allclose(body_to_ned(0.5 * np.pi, 0.0, 1.0), (-1.0, 0.0), atol=1e-15)
    rng = np.random.default_rng(1)
    eta = np.concatenate([rng.uniform(-100, 100, (5, 7, 2)), rng.uniform(-4, 4, (5, 7, 1))], -1)
    nu = rng.normal(0, 3, (5, 7, 3))
    velocity = ground_velocity(eta, nu)
    np.testing.assert_allclose(velocity, ref.ground_velocity(eta, nu), rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(ground_velocity(eta[:, :1], nu[0]), ref.ground_velocity(eta[:, :1], nu[0]),
                               rtol=1e-14, atol=1e-14)  # broadcast (5, 1) against (7,)
    body = to_body(velocity, eta[..., 2])  # R^T R = I
    np.testing.assert_allclose(body, nu[..., :2], rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(body, ref.to_body(velocity, eta[..., 2]))
    assert ned_to_body(eta[0, 0, 2], *velocity[0, 0]) == pytest.approx(tuple(nu[0, 0, :2]), abs=1e-12)


# --- CPA -------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("shapes", [((2,), (2,)), ((5, 1, 2), (5, 7, 2)), ((3, 2), (1, 2)), ((4, 6, 2), (4, 6, 2))])
def test_cpa_matches_reference_over_broadcast_shapes(shapes):
    rng = np.random.default_rng(0)
    own, tgt = shapes
    p_own, v_own = rng.uniform(-500, 500, own), rng.normal(0, 4, own)
    p_tgt, v_tgt = rng.uniform(-500, 500, tgt), rng.normal(0, 4, tgt)
    tcpa, dcpa = cpa(p_own, v_own, p_tgt, v_tgt)
    r_tcpa, r_dcpa = ref.cpa(p_own, v_own, p_tgt, v_tgt)
    assert np.shape(tcpa) == np.shape(r_tcpa) and np.shape(dcpa) == np.shape(r_dcpa)
    np.testing.assert_array_equal(tcpa, r_tcpa)  # the same operations
    np.testing.assert_allclose(dcpa, r_dcpa, **CLOSE)  # sqrt(x*x + y*y) instead of hypot


def test_cpa_zero_relative_speed_and_scalar_helper():
    p_own, p_tgt = np.array([[0.0, 0.0], [10.0, 0.0]]), np.array([[300.0, 400.0], [10.0, 0.0]])
    v = np.array([[3.0, 1.0], [0.0, 0.0]])
    tcpa, dcpa = cpa(p_own, v, p_tgt, v + np.array([[0.0, 1e-7], [0.0, 0.0]]))  # |v| < eps; coincident
    np.testing.assert_array_equal(tcpa, [np.inf, np.inf])
    np.testing.assert_allclose(dcpa, [500.0, 0.0], **CLOSE)
    assert cpa_pair(300.0, 0.0, -10.0, 0.0, 1e-6) == (30.0, 0.0)
    t, d = cpa_pair(3.0, 4.0, 0.0, 0.0, 1e-6)
    assert t == np.inf and d == 5.0


# --- Polygons --------------------------------------------------------------------------------------------

def test_polygon_signed_distance_inside_outside_and_padding():
    square = np.array([[0.0, 0.0], [0.0, 10.0], [10.0, 10.0], [10.0, 0.0], [10.0, 0.0], [10.0, 0.0]])
    assert polygon_signed_distance(5.0, 5.0, square, 4) == (-5.0, 0.0, 5.0)  # inside: negative, the first nearest edge
    assert polygon_signed_distance(5.0, 13.0, square, 4) == (3.0, 5.0, 10.0)
    assert polygon_signed_distance(-3.0, -4.0, square, 4) == (5.0, 0.0, 0.0)  # nearest to a vertex


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_polygon_signed_distances_matches_reference(seed):
    rng = np.random.default_rng(seed)
    vertices, counts = random_polygons(rng, 16, 4, 9)
    points = rng.uniform(-350, 350, (16, 6, 2))
    points[:, 0] = vertices[:, 0, 0]  # on a vertex (or the origin, for an empty slot)
    points[:, 1] = vertices[:, 0].mean(axis=1)  # near the centre: often inside (negative distance)
    for candidate in (None, rng.random(counts.shape) < 0.6):
        new = polygon_signed_distances(points, vertices, counts, candidate)
        old = ref.polygon_distance(points, vertices, counts, candidate)
        assert_same(new, old, close=(1,))
        assert (new[0] < 0).any() and np.isinf(new[0]).any()
    assert_batch_independent(polygon_signed_distances, (points, vertices, counts))


def test_polygon_signed_distances_empty_and_no_polygons():
    points = np.zeros((3, 2, 2))
    new = polygon_signed_distances(points, np.zeros((3, 2, 4, 2)), np.zeros((3, 2), np.int64))
    assert_same(new, ref.polygon_distance(points, np.zeros((3, 2, 4, 2)), np.zeros((3, 2), np.int64)))
    assert_same(polygon_signed_distances(points, np.zeros((3, 0, 4, 2)), np.zeros((3, 0), np.int64)),
                ref.polygon_distance(points, np.zeros((3, 0, 4, 2)), np.zeros((3, 0), np.int64)))


@pytest.mark.parametrize("seed", [0, 1])
def test_region_and_segment_distances_match_the_reference(seed):
    rng = np.random.default_rng(seed)
    vertices, counts = random_polygons(rng, 6, 1, 11)
    points = rng.uniform(-400, 400, (500, 2))
    for polygon, count in zip(vertices[:, 0], counts[:, 0]):
        if count == 0:
            continue
        ring = polygon[:count]
        points[:50] = ring.mean(axis=0) + rng.normal(0, 10, (50, 2))  # inside, mostly
        # The same arithmetic (scenario generation and the occupancy grid depend on it): equal to the last bit.
        region = polygon_region_distance(points, ring)
        np.testing.assert_array_equal(region, ref.polygon_region_distance(points, ring))
        assert (region == 0.0).any() and (region > 0.0).any()
        segments = point_segment_distance(points, ring, np.roll(ring, -1, axis=0))
        np.testing.assert_array_equal(segments, ref.point_segment_distance(points, ring, np.roll(ring, -1, axis=0)))
    # Degenerate segments are points.
    np.testing.assert_allclose(point_segment_distance(np.array([[3.0, 4.0]]), np.zeros((1, 2)), np.zeros((1, 2))),
                               [[5.0]])


def test_shield_polygon_points_match_the_reference():
    rng = np.random.default_rng(4)
    vertices, counts = random_polygons(rng, 24, 4, 9)
    vmask = np.arange(vertices.shape[2]) < counts[..., None]
    vmask[0, :, 2] = False  # a masked vertex in the middle: the previous one repeats
    vmask[1, 0, 0] = False  # an unusable polygon
    vertices[~vmask] = np.nan
    point = rng.uniform(-350, 350, (24, 2))
    filled = counts[:, 0] > 0
    point[filled] = np.nanmean(vertices[filled, 0], axis=1)  # near the first polygon's centre: often inside
    point[::3] = rng.uniform(-350, 350, (8, 2))
    new, old = polygon_points(point, vertices, vmask), ref.polygon_points(point, vertices, vmask)
    np.testing.assert_allclose(new[0], old[0], rtol=1e-12, atol=1e-9)
    np.testing.assert_array_equal(new[1], old[1])
    np.testing.assert_array_equal(new[2], old[2])
    assert new[1].any() and not new[2].all()


def test_shield_path_polygon_clearance_matches_the_reference():
    rng = np.random.default_rng(5)
    b = 24
    vertices, counts = random_polygons(rng, b, 4, 9, spread=150.0)
    vmask = np.arange(vertices.shape[2]) < counts[..., None]
    vmask[0, :, 2] = False
    vertices[~vmask] = np.nan
    p, v = rng.uniform(-200, 200, (b, 2)), rng.normal(0, 4, (b, 2))
    taus = sample_times(0.5, 20.0, 0.5)
    for path in (HoldPath(p, v, rng.normal(0, 0.1, b)), BrakePath(p, v, np.full(b, 0.45), np.full(b, 2.2), 0.5)):
        new = polygon_clearance(path, vertices, vmask, taus)
        old = ref.path_polygon_clearance(path, vertices, vmask, taus)
        for i in (0, 2, 3):  # distance, direction, nearest point
            np.testing.assert_allclose(new[i], old[i], rtol=1e-12, atol=1e-9, err_msg=f"output {i}")
        np.testing.assert_array_equal(new[1], old[1])  # tau*
        np.testing.assert_array_equal(new[4], old[4])  # usable
        assert (new[0][new[4]] < 0).any()  # some predicted entries


@pytest.mark.parametrize("seed", [0, 1])
def test_hull_polygon_clearance_matches_reference(seed):
    rng = np.random.default_rng(seed)
    b = 32
    vertices, counts = random_polygons(rng, b, 5, 12)
    bounds = bounding_circles(vertices, counts)
    position, heading = rng.uniform(-300, 300, (b, 2)), rng.uniform(-np.pi, np.pi, b)
    position[:4] = vertices[:4, 0, 0] + 1.0  # hull corners inside a polygon: negative clearance
    length, beam = rng.uniform(3, 40, b), rng.uniform(1, 10, b)
    for kwargs in ({}, dict(bounds=bounds, reach=0.0), dict(bounds=bounds, reach=100.0)):
        new = hull_polygon_clearance(position, heading, length, beam, vertices, counts, **kwargs)
        assert_same(new, ref.polygon_clearance(position, heading, length, beam, vertices, counts, **kwargs),
                    close=(1,))
        assert (new[0] < 0).any() and np.isinf(new[0]).any()
    args = (position, heading, length, beam, vertices, counts)
    assert_batch_independent(hull_polygon_clearance, args, reach=50.0)
    empty = hull_polygon_clearance(position, heading, length, beam, vertices[:, :0], counts[:, :0])
    assert_same(empty, ref.polygon_clearance(position, heading, length, beam, vertices[:, :0], counts[:, :0]))


def test_circle_clearance_matches_reference():
    rng = np.random.default_rng(3)
    b, c = 40, 7
    position, heading = rng.uniform(-100, 100, (b, 2)), rng.uniform(-np.pi, np.pi, b)
    length, beam = rng.uniform(3, 40, b), rng.uniform(1, 10, b)
    circles = np.concatenate([rng.uniform(-100, 100, (b, c, 2)), rng.uniform(1, 40, (b, c, 1))], -1)
    valid = rng.random((b, c)) < 0.7
    circles[~valid] = np.nan  # garbage in empty slots
    args = (position, heading, length, beam, circles, valid)
    new = circle_clearance(*args)
    np.testing.assert_array_equal(new, ref.circle_clearance(*args))
    assert (new < 0).any() and np.isinf(new).any()
    assert_batch_independent(lambda *a: (circle_clearance(*a),), args)
    assert circle_clearance(position, heading, length, beam, circles[:, :0], valid[:, :0]).shape == (b, 0)


# --- Nearest obstacles -----------------------------------------------------------------------------------

def random_scene(rng, b, circles, polygons):
    vertices, counts = random_polygons(rng, b, polygons, 8, spread=400.0)
    centre, radius = bounding_circles(vertices, counts)
    disc = np.concatenate([rng.uniform(-400, 400, (b, circles, 2)), rng.uniform(1, 30, (b, circles, 1))], -1)
    if circles > 1:
        disc[:, 1] = disc[:, 0]  # duplicate circles: equal gaps, kept in index order (stable sort)
    return types.SimpleNamespace(circles=disc, circle_valid=rng.random((b, circles)) < 0.7, polygons=vertices,
                                 polygon_counts=counts, polygon_centre=centre, polygon_radius=radius)


@pytest.mark.parametrize("circles, polygons, slots", [(12, 4, 6), (3, 2, 10), (5, 0, 4), (0, 3, 2), (4, 2, 0)])
def test_nearest_obstacles_matches_reference(circles, polygons, slots):
    rng = np.random.default_rng(circles * 10 + polygons)
    scene, position = random_scene(rng, 24, circles, polygons), rng.uniform(-400, 400, (24, 2))
    for max_range in (150.0, 1e4):
        new = nearest_obstacles(position, scene, slots, max_range)
        assert_same(new, ref.nearest_obstacles(position, scene, slots, max_range), close=(0,))  # boundary points
    whole = nearest_obstacles(position, scene, slots, 300.0)
    for k in (0, 11, 23):
        one = types.SimpleNamespace(**{name: value[k:k + 1] for name, value in vars(scene).items()})
        for x, y in zip(whole, nearest_obstacles(position[k:k + 1], one, slots, 300.0)):
            np.testing.assert_array_equal(x[k:k + 1], y)


# --- TRG -------------------------------------------------------------------------------------------------

def random_trg_inputs(rng, b, v, s):
    vessel_valid, obstacle_valid = rng.random((b, v)) < 0.75, rng.random((b, s)) < 0.7
    args = [rng.uniform(-150, 150, (b, 2)), rng.uniform(-np.pi, np.pi, b), rng.normal(0, 3, (b, 2)),
            rng.uniform(-150, 150, (b, v, 2)), rng.uniform(-np.pi, np.pi, (b, v)), rng.normal(0, 3, (b, v, 2)),
            vessel_valid, rng.uniform(-150, 150, (b, s, 2)), rng.uniform(1, 30, (b, s)), obstacle_valid]
    if v:
        args[5][:, 0] = args[2]  # the same velocity as the ego: tcpa = inf, dcpa = range
        args[3][~vessel_valid] = np.nan  # empty slots may hold garbage
        args[5][~vessel_valid] = np.nan
    if s:
        args[7][~obstacle_valid], args[8][~obstacle_valid] = np.nan, np.nan
    return args


@pytest.mark.parametrize("v, s", [(6, 5), (0, 4), (5, 0), (0, 0)])
@pytest.mark.parametrize("latched", [True, False])
@pytest.mark.parametrize("config", [TRGConfig(), TRGConfig(traffic_obstacle_edges=False, perception_radius_m=80.0)])
def test_build_trg_matches_reference(v, s, latched, config):
    rng = np.random.default_rng(v * 10 + s)
    args = random_trg_inputs(rng, 20, v, s)
    encounter = rng.integers(0, 6, (20, v)).astype(np.int8) if latched else None
    new = build_trg(*args, encounter=encounter, config=config)
    old = ref.build_trg(*args, encounter=encounter, config=config)
    assert_same(tuple(new), tuple(old), close=(6,))  # dcpa: sqrt instead of hypot
    assert np.isinf(new.tcpa).any() and new.adjacency.any()


def test_build_trg_batch_independent():
    rng = np.random.default_rng(7)
    args = random_trg_inputs(rng, 9, 5, 4)
    encounter = rng.integers(0, 6, (9, 5)).astype(np.int8)
    full = build_trg(*args, encounter=encounter)
    for k in (0, 4, 8):
        one = build_trg(*(a[k:k + 1] for a in args), encounter=encounter[k:k + 1])
        for name in ("adjacency", "edge_kinds", "encounter", "valid", "tcpa", "dcpa"):
            np.testing.assert_array_equal(getattr(full, name)[k:k + 1], getattr(one, name), err_msg=name)
        np.testing.assert_array_equal(full.kind, one.kind)
