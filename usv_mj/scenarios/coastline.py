"""Static maps for the generator (Algorithm 5 step 1): scattered obstacles, and port maps with coastlines.

**Open-water maps.** Obstacles are scattered uniformly over the map; each is a circle with radius from
:func:`~usv_mj.scenarios.distributions.sample_obstacle_radii` (Table 4) or, with probability
``polygon_fraction``, a star-shaped polygon of 5-9 vertices whose vertex radii are 0.6-1.3 × such a radius.
An obstacle closer than ``clearance`` to the ego start or goal is redrawn.

**Port maps** ("Perlin noise or random polygons", Algorithm 5). We work in channel coordinates ``u`` (along
the ego's travel axis, 0..M) and ``w`` (across it). The channel centreline is
``w_c(u) = M/2 + offset + A · n1(u)`` and its width ``W(u) = W0 · (1 + 0.25 · n2(u))``, where ``n1, n2`` are
two-octave 1-D value noise (smoothstep-interpolated random lattice values in [-1, 1], lattice spacing M/3 and
M/6), ``offset ~ U(±0.12 M)``, ``A ~ U(0.04, 0.12) M``, ``W0`` from the tier's ``channel_width``. The two coast
bands are the land polygons between each bank (21 vertices, 50 m apart) and its side of the map. The ego starts on the
centreline at one end and its goal is at the other. The **channel width** is the narrowest bank-to-bank
distance (exact, polyline to polyline), validated to exceed 2 × the ego's beam (Algorithm 5) and 2 × the
planner's safety margin plus two cells (so Theta* can pass); otherwise the map is redrawn. Port obstacles are
moored-vessel/buoy circles inside the channel and rectangular piers jutting out from a bank (the polygon
share); each leaves a gap of at least ``2 · margin + 3`` cells beside it, else it is redrawn (up to 20 times,
then dropped).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from usv_mj.geometry import point_segment_distance
from usv_mj.scenarios.distributions import sample_obstacle_radii

#: Number of bank vertices of a coast band.
COAST_VERTICES = 21


@dataclasses.dataclass
class RawMap:
    """A drawn map before validation: obstacles and the ego's start and goal, all ``[north, east]`` m."""

    start: np.ndarray
    goal: np.ndarray
    circles: list[tuple[float, float, float]]
    polygons: list[np.ndarray]
    coastlines: list[np.ndarray]
    channel_width: float | None = None


def value_noise(rng: np.random.Generator, x: np.ndarray, spacing: float, octaves: int = 2) -> np.ndarray:
    """1-D value noise in [-1, 1] at points ``x`` (m): random lattice values, smoothstep interpolation.

    Octave ``k`` has lattice spacing ``spacing / 2**k`` and amplitude ``0.5**k``; the sum is normalised by the
    total amplitude.
    """
    x = np.asarray(x, float)
    total, amp_sum = np.zeros_like(x), 0.0
    for k in range(octaves):
        step, amp = spacing / 2**k, 0.5**k
        t = (x - x.min()) / step
        lattice = rng.uniform(-1.0, 1.0, int(np.floor(t.max())) + 2)
        i = np.floor(t).astype(int)
        f = t - i
        f = f * f * (3.0 - 2.0 * f)
        total += amp * (lattice[i] * (1.0 - f) + lattice[i + 1] * f)
        amp_sum += amp
    return total / amp_sum


def star_polygon(rng: np.random.Generator, centre: np.ndarray, radius: float) -> np.ndarray:
    """A random star-shaped polygon (5-9 vertices, radii 0.6-1.3 × ``radius``) around ``centre``, (k, 2) m."""
    k = int(rng.integers(5, 10))
    angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, k))
    radii = radius * rng.uniform(0.6, 1.3, k)
    return centre + np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=-1)


def edge_start_goal(rng: np.random.Generator, size: float, inset: float) -> tuple[np.ndarray, np.ndarray]:
    """Start on a random map edge and goal on the opposite one (Table 4), both ``inset`` m inside the map.

    The two points are at least ``size - 2 inset`` apart (960 m on the 1 km map with a 20 m inset), so Table 4's
    "> 800 m" holds by construction (the generator asserts it).
    """
    edge = int(rng.integers(4))  # 0 south, 1 north, 2 west, 3 east
    a, b = rng.uniform(inset, size - inset, 2)
    lo, hi = inset, size - inset
    if edge == 0:
        return np.array([lo, a]), np.array([hi, b])
    if edge == 1:
        return np.array([hi, a]), np.array([lo, b])
    if edge == 2:
        return np.array([a, lo]), np.array([b, hi])
    return np.array([a, hi]), np.array([b, lo])


def scatter_obstacles(rng: np.random.Generator, count: int, size: float, start: np.ndarray, goal: np.ndarray,
                      polygon_fraction: float, scale: float, clearance: float) -> RawMap:
    """An open-water map: ``count`` circles or star polygons uniformly over the map, clear of start and goal."""
    radii = sample_obstacle_radii(rng, count, 20.0 * scale, 10.0 * scale, 10.0 * scale, 50.0 * scale)
    is_polygon = rng.random(count) < polygon_fraction
    circles, polygons = [], []
    for radius, poly in zip(radii, is_polygon):
        bound = 1.3 * radius if poly else radius
        for _ in range(50):
            centre = rng.uniform(0.0, size, 2)
            if min(np.linalg.norm(centre - start), np.linalg.norm(centre - goal)) > bound + clearance:
                break
        else:
            continue
        if poly:
            polygons.append(star_polygon(rng, centre, radius))
        else:
            circles.append((float(centre[0]), float(centre[1]), float(radius)))
    return RawMap(start, goal, circles, polygons, [])


def _bank_distance(left: np.ndarray, right: np.ndarray) -> float:
    """Narrowest distance between two polylines (vertex-to-segment both ways; exact for polylines), m."""
    d1 = point_segment_distance(left, right[:-1], right[1:]).min()
    d2 = point_segment_distance(right, left[:-1], left[1:]).min()
    return float(min(d1, d2))


def port_map(rng: np.random.Generator, count: int, size: float, polygon_fraction: float, scale: float,
             width_range: tuple[float, float], inset: float, min_width: float, min_gap: float) -> RawMap | None:
    """A port map (see the module docstring), or None when the channel is too narrow (the caller retries).

    Args:
        count: obstacles to place in the channel (circles and piers).
        size: map edge M, m.
        polygon_fraction: probability that an obstacle is a pier (rectangle) rather than a circle.
        scale: length scale of the map relative to 1 km.
        width_range: range of the mean channel width W0, m (already scaled).
        inset: start/goal distance from the map edge, m.
        min_width: smallest acceptable bank-to-bank width, m.
        min_gap: smallest free gap an obstacle must leave beside it, m.
    """
    u = np.linspace(0.0, size, COAST_VERTICES)
    centre = size / 2 + rng.uniform(-0.12, 0.12) * size + rng.uniform(0.04, 0.12) * size * value_noise(
        rng, u, size / 3)
    width = rng.uniform(*width_range) * (1.0 + 0.25 * value_noise(rng, u, size / 6))
    left = np.clip(centre - width / 2, 0.03 * size, 0.97 * size)
    right = np.clip(centre + width / 2, 0.03 * size, 0.97 * size)
    bank_l, bank_r = np.stack([u, left], -1), np.stack([u, right], -1)
    channel_width = _bank_distance(bank_l, bank_r)
    if channel_width <= min_width:
        return None
    along_ns = bool(rng.random() < 0.5)  # channel axis north-south (u = north) or west-east (u = east)
    reverse = bool(rng.random() < 0.5)  # ego travels toward decreasing u
    mid = np.interp([inset, size - inset], u, centre)
    ends = np.array([[inset, mid[0]], [size - inset, mid[1]]])
    coast_l = np.vstack([bank_l, [[size, 0.0], [0.0, 0.0]]])
    coast_r = np.vstack([bank_r, [[size, size], [0.0, size]]])
    circles_uw, polygons_uw = [], []
    radii = sample_obstacle_radii(rng, count, 20.0 * scale, 10.0 * scale, 10.0 * scale, 50.0 * scale)
    is_pier = rng.random(count) < polygon_fraction
    for radius, pier in zip(radii, is_pier):
        for _ in range(20):
            uu = rng.uniform(0.1 * size, 0.9 * size)
            lo, hi = np.interp(uu, u, left), np.interp(uu, u, right)
            if pier:  # a rectangle from one bank into the channel, 2 × radius long, 0.6 × radius wide
                length, half = 2.0 * radius, 0.3 * radius
                if hi - lo - length < min_gap:
                    continue
                if rng.random() < 0.5:
                    w0, w1 = lo - 2.0 * half - 5.0 * scale, lo + length
                else:
                    w0, w1 = hi - length, hi + 2.0 * half + 5.0 * scale
                polygons_uw.append(np.array([[uu - half, w0], [uu + half, w0], [uu + half, w1], [uu - half, w1]]))
                break
            ww = rng.uniform(lo, hi)
            if max(ww - radius - lo, hi - ww - radius) >= min_gap:
                circles_uw.append((uu, ww, radius))
                break

    def to_ne(points: np.ndarray) -> np.ndarray:
        points = np.asarray(points, float)
        return points if along_ns else points[..., ::-1]

    start, goal = to_ne(ends[0]), to_ne(ends[1])
    if reverse:
        start, goal = goal, start
    circles = [(*to_ne(np.array([c[0], c[1]])).tolist(), float(c[2])) for c in circles_uw]
    return RawMap(start, goal, circles, [to_ne(p) for p in polygons_uw], [to_ne(coast_l), to_ne(coast_r)],
                  channel_width)
