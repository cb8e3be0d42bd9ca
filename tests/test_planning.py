"""Global planner (paper §3.3): inflated grid, supercover line of sight, Theta* vs A*, pre-culling, CLI.

Independent references: the tangent-arc-tangent shortest path around a disk, brute-force box and polygon
distances written out here, and a separating-axis supercover cross-checking the line-of-sight walk.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import pytest

from usv_mj.cli import plan as plan_cli
from usv_mj.planning import (
    OccupancyGrid,
    OccupancyGridConfig,
    PlanningError,
    astar,
    path_length,
    prune_waypoints,
    theta_star,
)
from usv_mj.planning.grid import line_of_sight_cells, supercover_cells

RES, MARGIN = 5.0, 10.0
CONFIG = OccupancyGridConfig(resolution=RES, safety_margin=MARGIN)


# --- independent geometry -------------------------------------------------------------------------------


def sample_path(waypoints: np.ndarray, spacing: float = 0.25) -> np.ndarray:
    """Points every ``spacing`` m along a polyline, end points included."""
    pts = [waypoints[:1]]
    for a, b in zip(waypoints[:-1], waypoints[1:]):
        n = max(2, int(math.ceil(np.linalg.norm(b - a) / spacing)) + 1)
        pts.append(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a))
    return np.concatenate(pts)


def circle_clearance(points: np.ndarray, circles: np.ndarray) -> np.ndarray:
    """Distance from each point to the nearest circle boundary (negative inside)."""
    return (np.linalg.norm(points[:, None, :] - circles[None, :, :2], axis=-1) - circles[None, :, 2]).min(axis=1)


def cross2(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """z component of the cross product of 2-D vectors."""
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def triangle_distance(points: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Distance from points to a filled triangle: 0 inside (barycentric sign test), else nearest edge."""
    d = []
    inside = np.ones(len(points), bool)
    orient = np.sign(cross2(tri[1] - tri[0], tri[2] - tri[0]))
    for a, b in zip(tri, np.roll(tri, -1, axis=0)):
        ab, ap = b - a, points - a
        t = np.clip(ap @ ab / (ab @ ab), 0.0, 1.0)
        d.append(np.linalg.norm(ap - t[:, None] * ab, axis=1))
        inside &= np.sign(cross2(ab, ap)) * orient >= 0
    return np.where(inside, 0.0, np.min(d, axis=0))


def tangent_arc_tangent(start, goal, centre, radius) -> float:
    """Shortest path from start to goal that stays outside a disk whose chord blocks the straight line.

    L = sqrt(dS² − R²) + sqrt(dG² − R²) + R·(θ − arccos(R/dS) − arccos(R/dG)), with dS, dG the distances of
    start and goal from the centre and θ the angle start–centre–goal.
    """
    s, g, c = (np.asarray(v, float) for v in (start, goal, centre))
    ds, dg = np.linalg.norm(s - c), np.linalg.norm(g - c)
    theta = math.acos(float((s - c) @ (g - c)) / (ds * dg))
    arc = theta - math.acos(radius / ds) - math.acos(radius / dg)
    assert arc > 0.0, "the straight line must be blocked for this formula"
    return math.sqrt(ds**2 - radius**2) + math.sqrt(dg**2 - radius**2) + radius * arc


def assert_collision_free(grid: OccupancyGrid, waypoints: np.ndarray, clearance_fn) -> None:
    """Every segment passes grid line of sight and keeps >= safety_margin from the true obstacle geometry."""
    for a, b in zip(waypoints[:-1], waypoints[1:]):
        assert grid.line_of_sight(a, b), f"segment {a} -> {b} fails line of sight"
    clearance = clearance_fn(sample_path(waypoints))
    assert clearance.min() >= grid.config.safety_margin - 1e-9, f"clearance {clearance.min():.3f} m"


def random_circles(rng: np.random.Generator, k: int, size: float, keep_clear: list) -> np.ndarray:
    """k circles, radius ~ N(20, 10) clipped to [10, 50] m (paper Table 4), away from the given points."""
    circles = np.c_[rng.uniform(0.0, size, (k, 2)), np.clip(rng.normal(20.0, 10.0, k), 10.0, 50.0)]
    for p in keep_clear:
        circles = circles[np.linalg.norm(circles[:, :2] - p, axis=1) > circles[:, 2] + MARGIN + 3 * RES]
    return circles


# --- configuration and rasterization ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"resolution": 0.0}, r"OccupancyGridConfig\.resolution must be a finite number in \(0, inf\) m, got 0\.0"),
        ({"resolution": float("nan")}, r"OccupancyGridConfig\.resolution must be a finite number .*got nan"),
        ({"safety_margin": -1.0}, r"OccupancyGridConfig\.safety_margin must be a finite number in \[0, inf\) m"),
    ],
)
def test_config_rejects_out_of_range(kwargs, match):
    with pytest.raises(ValueError, match=match):
        OccupancyGridConfig(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"map_size": (1000.0, 1000.0), "config": OccupancyGridConfig(resolution=3.0)}, r"whole number of cells"),
        ({"circles": [(500.0, 500.0, -5.0)]}, r"circle 0 .* radius > 0 m"),
        ({"circles": [(500.0, 500.0)]}, r"rows \[north, east, radius\]"),
        ({"polygons": [[(0.0, 0.0), (1.0, 1.0)]]}, r"polygon 0 must be at least 3"),
    ],
)
def test_from_obstacles_rejects_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        OccupancyGrid.from_obstacles(**kwargs)


def test_circle_inflation_is_exact_on_cell_squares():
    grid = OccupancyGrid.from_obstacles([(103.0, 211.0, 17.0)], [], (300.0, 400.0), CONFIG)
    rows, cols = np.meshgrid(np.arange(grid.shape[0]), np.arange(grid.shape[1]), indexing="ij")
    # Nearest point of each cell square to the centre, by clamping the centre into the square.
    near_n = np.clip(103.0, rows * RES, (rows + 1) * RES)
    near_e = np.clip(211.0, cols * RES, (cols + 1) * RES)
    expected = np.hypot(near_n - 103.0, near_e - 211.0) <= 17.0 + MARGIN
    np.testing.assert_array_equal(grid.blocked, expected)
    assert grid.shape == (60, 80)


def test_polygon_inflation_is_conservative_and_tight():
    tri = np.array([(120.0, 40.0), (230.0, 160.0), (60.0, 170.0)])
    grid = OccupancyGrid.from_obstacles([], [tri], (300.0, 300.0), CONFIG)
    # 11 × 11 samples on every cell square, edges included.
    u = np.linspace(0.0, 1.0, 11)
    rows, cols = np.nonzero(np.ones(grid.shape, bool))
    pts = ((np.stack([rows, cols], -1)[:, None, None, :] + np.stack(np.meshgrid(u, u, indexing="ij"), -1)) * RES)
    dist = triangle_distance(pts.reshape(-1, 2), tri).reshape(len(rows), -1).min(axis=1)
    blocked = grid.blocked[rows, cols]
    assert dist[~blocked].min() > MARGIN  # free cells: the whole square is clear of the inflated obstacle
    assert dist[blocked].max() <= MARGIN + 0.1 * RES * math.sqrt(2) / 2 + 1e-9  # blocked ones do reach it


def test_obstacles_off_the_map_are_clipped():
    outside = [(-200.0, 50.0, 30.0), (50.0, 400.0, 30.0)]  # wholly south of / east of a 300 m map
    wall = [(100.0, -50.0), (120.0, -50.0), (120.0, 60.0), (100.0, 60.0)]  # pokes in from the west
    grid = OccupancyGrid.from_obstacles(outside, [wall], (300.0, 300.0), CONFIG)
    rows, cols = np.nonzero(grid.blocked)
    # The wall spans north 100..120 m and east ..60 m; inflated by 10 m: north 90..130, east ..70. Squares that
    # touch it count (distance <= margin): rows 17 (85..90) to 26 (130..135), cols 0 to 14 (70..75).
    assert (rows.min(), rows.max(), cols.min(), cols.max()) == (17, 26, 0, 14)


def test_grid_constructor_checks_its_shape():
    with pytest.raises(ValueError, match=r"bool array of shape \(20, 20\)"):
        OccupancyGrid(np.zeros((10, 10), bool), (100.0, 100.0), CONFIG, np.zeros((0, 3)), ())


# --- line of sight -----------------------------------------------------------------------------------------


def test_line_of_sight_matches_separating_axis_supercover():
    rng = np.random.default_rng(7)
    blocked = rng.random((20, 30)) < 0.06
    grid = OccupancyGrid(blocked, (100.0, 150.0), CONFIG, np.zeros((0, 3)), ())
    for trial in range(3000):
        kind = trial % 3  # cell centres, grid corners (the degenerate cases), arbitrary points
        if kind == 0:
            a, b = (rng.integers(0, (20, 30), (2, 2)) + 0.5).astype(float)
        elif kind == 1:
            a, b = rng.integers(0, (21, 31), (2, 2)).astype(float)
        else:
            a, b = rng.random((2, 2)) * (20.0, 30.0)
        cells = supercover_cells(a, b)
        inside = (cells >= 0).all(axis=1) & (cells[:, 0] < 20) & (cells[:, 1] < 30)
        expected = not blocked[cells[inside, 0], cells[inside, 1]].any()
        assert line_of_sight_cells(grid.los_tables, grid.shape, *a, *b) == expected, (a, b)


def test_line_of_sight_is_conservative_at_corners():
    blocked = np.zeros((4, 4), bool)
    blocked[0, 1] = blocked[1, 0] = True  # two diagonal neighbours
    grid = OccupancyGrid(blocked, (20.0, 20.0), CONFIG, np.zeros((0, 3)), ())
    assert not grid.line_of_sight((2.5, 2.5), (7.5, 7.5))  # cell (0,0) -> (1,1) through the shared corner
    blocked = np.zeros((4, 4), bool)
    blocked[1, 1] = True
    grid = OccupancyGrid(blocked, (20.0, 20.0), CONFIG, np.zeros((0, 3)), ())
    # In cell units: r + c = 2.1 clips the corner triangle of cell (1, 1) near (1, 1); r + c = 1.9 misses it.
    assert not grid.line_of_sight((0.5 * RES, 1.6 * RES), (1.6 * RES, 0.5 * RES))
    assert grid.line_of_sight((0.5 * RES, 1.4 * RES), (1.4 * RES, 0.5 * RES))
    assert not grid.line_of_sight((5.0, 5.0), (5.0, 15.0))  # along the edge of cell (1, 1): touching counts


# --- planning: known answers ----------------------------------------------------------------------------------


def test_empty_map_gives_the_straight_line():
    grid = OccupancyGrid.from_obstacles([], [], (1000.0, 1000.0), CONFIG)
    start, goal = np.array([12.3, 50.0]), np.array([950.0, 951.7])
    result = theta_star(grid, start, goal)
    assert result.waypoints.shape == (2, 2)
    np.testing.assert_array_equal(result.waypoints, [start, goal])
    assert result.path_length == pytest.approx(math.hypot(*(goal - start)), rel=1e-12)
    assert result.algorithm == "theta" and result.expanded > 0


def test_start_and_goal_in_one_cell():
    grid = OccupancyGrid.from_obstacles([], [], (100.0, 100.0), CONFIG)
    for plan in (theta_star, astar):
        result = plan(grid, (50.5, 50.5), (53.5, 54.5))  # both in cell (10, 10)
        np.testing.assert_allclose(result.waypoints, [(50.5, 50.5), (53.5, 54.5)])
        assert result.path_length == pytest.approx(5.0)


def test_single_circle_theta_star_beats_astar_and_nears_the_analytic_path():
    centre, radius = np.array([500.0, 500.0]), 100.0
    start, goal = (60.0, 45.0), (940.0, 955.0)
    grid = OccupancyGrid.from_obstacles([(*centre, radius)], [], (1000.0, 1000.0), CONFIG)
    theta, grid_astar = theta_star(grid, start, goal), astar(grid, start, goal)
    clearance = lambda p: circle_clearance(p, grid.circles)  # noqa: E731
    assert_collision_free(grid, theta.waypoints, clearance)
    assert_collision_free(grid, grid_astar.waypoints, clearance)
    reference = tangent_arc_tangent(start, goal, centre, radius + MARGIN)
    assert theta.path_length >= reference - 1e-9  # nothing that keeps the margin can be shorter
    assert theta.path_length <= 1.03 * reference
    assert theta.path_length < grid_astar.path_length
    assert len(theta.waypoints) < len(grid_astar.waypoints)


def test_polygon_obstacle_path_is_collision_free():
    tri = np.array([(300.0, 150.0), (700.0, 500.0), (250.0, 650.0)])
    grid = OccupancyGrid.from_obstacles([], [tri], (800.0, 800.0), CONFIG)
    for plan in (theta_star, astar):
        result = plan(grid, (100.0, 700.0), (700.0, 100.0))
        assert_collision_free(grid, result.waypoints, lambda p: triangle_distance(p, tri))


@pytest.mark.parametrize("seed", range(20))
def test_random_fields_theta_star_never_longer_than_astar(seed):
    rng = np.random.default_rng(seed)
    size = 500.0
    start, goal = np.array([10.0, rng.uniform(10.0, 490.0)]), np.array([490.0, rng.uniform(10.0, 490.0)])
    circles = random_circles(rng, int(rng.integers(5, 16)), size, [start, goal])
    grid = OccupancyGrid.from_obstacles(circles, [], (size, size), CONFIG)
    theta, grid_astar = theta_star(grid, start, goal), astar(grid, start, goal)
    clearance = lambda p: circle_clearance(p, circles) if len(circles) else np.full(len(p), np.inf)  # noqa: E731
    assert_collision_free(grid, theta.waypoints, clearance)
    assert_collision_free(grid, grid_astar.waypoints, clearance)
    assert theta.path_length <= grid_astar.path_length * (1.0 + 1e-9)
    assert theta.path_length >= np.linalg.norm(goal - start) - 1e-9


# --- pre-culling ------------------------------------------------------------------------------------------------


def test_astar_collinear_culling_keeps_length_and_theta_culling_only_shortens():
    grid = OccupancyGrid.from_obstacles([(250.0, 250.0, 60.0)], [], (500.0, 500.0), CONFIG)
    start, goal = (20.0, 30.0), (480.0, 470.0)
    grid_astar = astar(grid, start, goal)
    assert len(grid_astar.waypoints) < len(grid_astar.raw_waypoints)
    assert grid_astar.path_length == pytest.approx(path_length(grid_astar.raw_waypoints), rel=1e-12)
    theta = theta_star(grid, start, goal)
    assert theta.path_length <= path_length(theta.raw_waypoints) + 1e-9
    smoothed = prune_waypoints(grid, grid_astar.raw_waypoints)  # A* with post-smoothing
    assert path_length(smoothed) < grid_astar.path_length


def test_prune_waypoints_rules():
    grid = OccupancyGrid.from_obstacles([(50.0, 50.0, 10.0)], [], (100.0, 100.0), CONFIG)
    line = np.array([(2.5, 2.5), (12.5, 2.5), (22.5, 2.5), (32.5, 2.5)])
    np.testing.assert_array_equal(prune_waypoints(grid, line, use_line_of_sight=False), line[[0, -1]])
    around = np.array([(5.0, 5.0), (5.0, 95.0), (95.0, 95.0)])  # the corner cannot be cut: circle in the way
    np.testing.assert_array_equal(prune_waypoints(grid, np.insert(around, 1, (5.0, 50.0), axis=0)), around)
    with pytest.raises(ValueError, match="collinear_tol_m must be >= 0"):
        prune_waypoints(grid, line, collinear_tol_m=-1.0)


# --- errors ---------------------------------------------------------------------------------------------------------


def test_start_inside_obstacle_names_it_and_suggests_a_smaller_margin():
    grid = OccupancyGrid.from_obstacles([(500.0, 500.0, 50.0)], [], (1000.0, 1000.0), CONFIG)
    with pytest.raises(ValueError, match=r"start \[445\.0, 500\.0\] m lies in blocked cell .*smaller safety margin"):
        theta_star(grid, (445.0, 500.0), (900.0, 900.0))  # 5 m outside the circle, inside the 10 m margin
    with pytest.raises(ValueError, match=r"goal \[500\.0, 520\.0\] m lies in blocked cell .*inside an obstacle"):
        theta_star(grid, (100.0, 100.0), (500.0, 520.0))


def test_goal_outside_map():
    grid = OccupancyGrid.from_obstacles([], [], (1000.0, 1000.0), CONFIG)
    with pytest.raises(ValueError, match=r"goal \[1200\.0, 10\.0\] m is outside the map \(north in \[0, 1000\]"):
        astar(grid, (10.0, 10.0), (1200.0, 10.0))


def test_unreachable_goal_raises_planning_error():
    wall = [(480.0, -10.0), (520.0, -10.0), (520.0, 1010.0), (480.0, 1010.0)]  # across the whole map
    grid = OccupancyGrid.from_obstacles([], [wall], (1000.0, 1000.0), CONFIG)
    for plan in (theta_star, astar):
        with pytest.raises(PlanningError, match=r"goal \[900\.0, 500\.0\] m is unreachable .*smaller safety margin"):
            plan(grid, (100.0, 500.0), (900.0, 500.0))
    assert issubclass(PlanningError, ValueError)


# --- CLI ------------------------------------------------------------------------------------------------------------


def _run_cli(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="usv-mj")
    plan_cli.register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["plan", *argv])
    return args.func(args)


def test_cli_json_and_plot(tmp_path, capsys):
    png = tmp_path / "plan.png"
    argv = ["--start", "50", "50", "--goal", "450", "450", "--circle", "250", "250", "60", "--map-size", "500", "500",
            "--json", "--plot", str(png)]
    assert _run_cli(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"waypoints", "path_length", "expanded", "algorithm"} <= out.keys()
    assert out["algorithm"] == "theta"
    assert out["waypoints"][0] == [50.0, 50.0] and out["waypoints"][-1] == [450.0, 450.0]
    assert out["path_length"] == pytest.approx(path_length(np.array(out["waypoints"])), abs=1e-2)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_table_with_astar(capsys):
    argv = ["--start", "12.5", "12.5", "--goal", "87.5", "12.5", "--map-size", "100", "100", "--algorithm", "astar"]
    assert _run_cli(argv) == 0
    out = capsys.readouterr().out
    assert out.startswith("A*: 2 waypoints, 75.0 m")  # along one column of cell centres
