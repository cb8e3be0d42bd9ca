"""The Sea-Sense procedural scenario generator (paper §5.1, Table 4, Algorithm 5).

``generate(distribution, index, seed)`` is a pure function of its arguments: every draw comes from one
``numpy.random.default_rng(SeedSequence([seed, index, crc32(distribution)]))`` in a fixed order, so any
scenario of a dataset can be rebuilt from its three numbers. One call:

1. draws the tier (the distribution's tier weights, §5.1 30/40/30 %), the edge-case kind (``index % 4`` for the
   edge-case suite) and the environment: current (speed from the truncated Rayleigh of Table 4, direction
   uniform), weather (sea state, wind direction) and sensor noise of the tier;
2. Algorithm 5 step 1-2, repeated until it works: a map (open water with scattered obstacles, or a port map
   with coast bands and a channel, :mod:`usv_mj.scenarios.coastline`), start on a random edge and goal on the
   opposite one (> 0.8 × map size apart), and the Theta* reference path on a 5 m grid (scaled) inflated by the
   ego's length (a straight line when start and goal see each other, which is what Theta* returns then);
3. step 3: traffic count (clipped Poisson), encounter types (4:4:2), aggressiveness (Beta(2, 5)), archetypes,
   and placement of each vessel by intercept and back-propagation (:mod:`usv_mj.scenarios.placement`), the
   traffic class following from the speed (:func:`~usv_mj.scenarios.distributions.traffic_class`);
4. step 4: the kinematic sanity check; a failure discards the map and traffic and retries (the tier and
   environment are kept);
5. every traffic vessel's route on the chart, on the grid inflated for its own hull
   (:func:`~usv_mj.scenarios.routes.plan_route`).

Rejections are counted by reason in :class:`GenerationStats` (``generate_with_stats``).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
from scipy import ndimage

from usv_mj.sim.currents import CurrentConfig
from usv_mj.planning import OccupancyGrid, OccupancyGridConfig, PlanningError, theta_star
from usv_mj.scenarios.coastline import edge_start_goal, port_map, scatter_obstacles
from usv_mj.scenarios.distributions import (
    KNOT,
    DistributionConfig,
    TierConfig,
    assign_archetypes,
    get_distribution,
    sample_aggressiveness,
    sample_current_speed,
    sample_encounter_types,
    sample_obstacle_count,
    sample_speeds,
    sample_tier,
    sample_traffic_count,
)
from usv_mj.scenarios.edge_cases import AFTER_TRAFFIC, BEFORE_TRAFFIC, Draft
from usv_mj.scenarios.placement import (
    MAX_ATTEMPTS,
    OVERTAKING_SPEED_FRACTION,
    Fleet,
    PathGeometry,
    sanity_check,
)
from usv_mj.scenarios.routes import plan_route, route_grid
from usv_mj.scenarios.raster import build_grid
from usv_mj.scenarios.spec import EgoSpec, MapSpec, ScenarioSpec, TrafficSpec
from usv_mj.scenarios.validation import vessel_dimensions
from usv_mj.sim.sensors import SensorConfig
from usv_mj.sim.weather import WeatherConfig
from usv_mj.traffic.guard import route_margin

#: Why a map attempt was discarded.
REJECTION_REASONS = ("channel", "planning", "traffic", "edge_case", "sanity")
#: Map attempts per scenario before giving up.
MAX_MAP_ATTEMPTS = 200
#: Minimum start distance between the ego and every traffic vessel on the 1 km map, m (Table 4).
MIN_START_DISTANCE = 150.0
#: Start/goal inset from the map edge, m on the 1 km map.
EDGE_INSET = 20.0
#: Grid cell of the reference path, m on the 1 km map.
RESOLUTION = 5.0
#: Placement tries that keep the drawn speed (the lead-time range shrinks to its low end over them).
KEEP_SPEED_ATTEMPTS = 6


@dataclasses.dataclass
class GenerationStats:
    """What one ``generate`` call cost."""

    attempts: int = 0
    """Map attempts (1 when the first one was accepted)."""
    rejections: dict[str, int] = dataclasses.field(default_factory=lambda: dict.fromkeys(REJECTION_REASONS, 0))
    """Discarded attempts by reason."""
    vessels_requested: int = 0
    """Traffic count drawn (accepted attempt, regular traffic only)."""
    vessels_placed: int = 0
    """Regular traffic vessels that could be placed."""
    plan_time_s: float = 0.0
    """Wall time spent in Theta*, s."""
    time_s: float = 0.0
    """Total wall time, s."""

    @property
    def total_rejections(self) -> int:
        return sum(self.rejections.values())


def scenario_rng(distribution: str, index: int, seed: int) -> np.random.Generator:
    """The generator of scenario ``index`` of ``distribution`` in the dataset ``seed``."""
    config = get_distribution(distribution)
    for name, value in (("index", index), ("seed", seed)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
            raise ValueError(f"generate: {name} must be an integer >= 0, got {value!r}")
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(index), config.hash]))


def generate(distribution: str, index: int, seed: int) -> ScenarioSpec:
    """Scenario ``index`` of the named distribution for dataset ``seed`` (a pure function of the three)."""
    return generate_with_stats(distribution, index, seed)[0]


def generate_with_stats(distribution: str, index: int, seed: int) -> tuple[ScenarioSpec, GenerationStats]:
    """:func:`generate`, plus what it cost (attempts, rejections by reason, placement counts, timings)."""
    t0 = time.perf_counter()
    rng = scenario_rng(distribution, index, seed)
    config = get_distribution(distribution)
    tier = int(sample_tier(rng, config.tier_weights))
    tc = config.tier_config(tier)
    current, weather, sensors = _environment(rng, config, tc)
    edge = config.edge_cases[index % len(config.edge_cases)] if config.edge_cases else None
    stats = GenerationStats()
    for _ in range(MAX_MAP_ATTEMPTS):
        stats.attempts += 1
        outcome = _attempt(rng, config, tc, edge, stats)
        if isinstance(outcome, str):
            stats.rejections[outcome] += 1
            continue
        static_map, ego, path, traffic, events, planner = outcome
        spec = ScenarioSpec(static_map=static_map, ego=ego, reference_path=path, traffic=traffic, current=current,
                            weather=weather, sensors=sensors, planner=planner, tier=tier, distribution=config.name,
                            index=int(index), seed=int(seed), events=events)
        stats.time_s = time.perf_counter() - t0
        return spec, stats
    raise RuntimeError(f"generate({distribution!r}, {index}, {seed}): no valid scenario in {MAX_MAP_ATTEMPTS} map "
                       f"attempts (rejections {stats.rejections}); the distribution's rules are infeasible")


def _environment(rng: np.random.Generator, config: DistributionConfig, tc: TierConfig):
    """Current (Table 4), weather and sensors (Table 2; tier 3 noisier) of one scenario. On a small map the
    position noise is a length and the velocity noise a speed like any other (module docstring of
    :mod:`usv_mj.scenarios.distributions`): scaled by ``length_scale`` and ``speed_scale``, so Task_Heavy's 2 m
    hull at 2 m/s sees the noise a 16 m usv16 at 6 m/s sees, not a GPS error as long as itself."""
    s = config.speed_scale
    speed = float(sample_current_speed(rng, tc.current_scale * s, tc.current_max * s))
    current = CurrentConfig(speed=speed, direction_deg=float(rng.uniform(0.0, 360.0)))
    weather = WeatherConfig(sea_state=int(rng.integers(tc.sea_state[0], tc.sea_state[1] + 1)),
                            wind_from_deg=float(rng.uniform(0.0, 360.0)))
    sensors = SensorConfig(sigma_position=float(rng.uniform(*tc.sigma_position)) * config.length_scale,
                           sigma_heading_deg=float(rng.uniform(*tc.sigma_heading_deg)),
                           sigma_velocity=float(rng.uniform(*tc.sigma_velocity)) * s, latency=tuple(tc.latency_s))
    return current, weather, sensors


def _plan(grid: OccupancyGrid, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Theta* waypoints (paper §3.3); the straight line when start and goal see each other.

    A failing Theta* search explores every reachable cell, so unreachable goals are refused first, cheaply:
    Theta*'s moves (8-neighbour without corner cutting, and line-of-sight shortcuts over supercover cells) never
    leave a 4-connected component of free cells, so different components mean no path.
    """
    if grid.line_of_sight(start, goal):
        return np.array([start, goal])
    labels, _ = ndimage.label(~grid.blocked)
    here, there = labels[tuple(grid.cell_of(start))], labels[tuple(grid.cell_of(goal))]
    if here == 0 or here != there:
        raise PlanningError("start and goal lie in different free regions of the inflated grid")
    return theta_star(grid, start, goal).waypoints


def _traffic_speed(rng: np.random.Generator, config: DistributionConfig, tc: TierConfig, encounter: str) -> float:
    """Speed (m/s): U(speed_kn) (Table 4), scaled; an overtaken vessel is capped at 0.75 × the ego's speed, its
    range then starting at Table 4's 5 kn (scaled) if the tier's lower bound lies above the cap (``fleet_a``)."""
    s = config.speed_scale
    lo, hi = tc.speed_kn[0] * KNOT * s, tc.speed_kn[1] * KNOT * s
    if encounter == "overtaking":
        hi = min(hi, OVERTAKING_SPEED_FRACTION * config.ego_speed)
        if lo >= hi:
            lo = min(5.0 * KNOT * s, 0.5 * hi)
        return float(rng.uniform(lo, hi))
    return float(sample_speeds(rng, 1, tc.speed_kn[0], tc.speed_kn[1])[0] * s)


def _place_traffic(rng: np.random.Generator, draft: Draft, config: DistributionConfig, tc: TierConfig
                   ) -> tuple[int, int]:
    """Algorithm 5 step 3: draw the traffic (count, encounter types, aggressiveness, archetypes) and place each
    vessel (see :mod:`usv_mj.scenarios.placement` for the tries); returns (drawn, placed)."""
    n = int(sample_traffic_count(rng, tc.traffic_lambda, *tc.traffic_count))
    encounters = sample_encounter_types(rng, n, tc.encounter_weights)
    aggressiveness = sample_aggressiveness(rng, n, *tc.aggressiveness_beta)
    behaviours = assign_archetypes(aggressiveness, tc.archetype_thresholds, tc.forced_archetype, tc.hostile_archetype)
    placed = 0
    lead_lo, lead_hi = tc.lead_time_s
    for k in range(n):
        encounter = str(encounters[k])
        speed = _traffic_speed(rng, config, tc, encounter)
        for attempt in range(MAX_ATTEMPTS):
            if attempt >= KEEP_SPEED_ATTEMPTS:
                speed = _traffic_speed(rng, config, tc, encounter)
            shrink = 1.0 - min(attempt, KEEP_SPEED_ATTEMPTS - 1) / (KEEP_SPEED_ATTEMPTS - 1)
            lead = float(rng.uniform(lead_lo, lead_lo + shrink * (lead_hi - lead_lo)))
            placement = draft.try_place(encounter, speed, lead)
            if placement is not None:
                draft.add_vessel(placement, str(behaviours[k]), float(aggressiveness[k]))
                placed += 1
                break
    return n, placed


def _attempt(rng, config: DistributionConfig, tc: TierConfig, edge: str | None, stats: GenerationStats):
    """One map-and-traffic attempt: the pieces of a spec, or the rejection reason."""
    scale, size = config.length_scale, config.map_size
    ego_length, ego_beam, _ = vessel_dimensions(config.ego_vessel)
    res, inset = RESOLUTION * scale, EDGE_INSET * scale
    planner = OccupancyGridConfig(resolution=res, safety_margin=max(ego_length, 0.5 * res))
    margin = planner.safety_margin
    count = int(sample_obstacle_count(rng, *tc.obstacle_count))
    if rng.random() < tc.channel_probability:
        width = (tc.channel_width[0] * scale, tc.channel_width[1] * scale)
        raw = port_map(rng, count, size, tc.polygon_fraction, scale, width, inset,
                       min_width=max(2.0 * ego_beam, 2.0 * margin + 2.0 * res), min_gap=2.0 * margin + 3.0 * res)
        if raw is None:
            return "channel"
    else:
        start, goal = edge_start_goal(rng, size, inset)
        raw = scatter_obstacles(rng, count, size, start, goal, tc.polygon_fraction, scale,
                                clearance=margin + 2.0 * res + ego_length)
    assert np.linalg.norm(raw.goal - raw.start) > 0.8 * size  # Table 4; holds by construction (edge insets)
    grid = build_grid(raw.circles, raw.polygons, raw.coastlines, (size, size), planner)
    t0 = time.perf_counter()
    try:
        waypoints = _plan(grid, raw.start, raw.goal)
    except (PlanningError, ValueError):
        return "planning"
    finally:
        stats.plan_time_s += time.perf_counter() - t0
    path = PathGeometry(waypoints)
    ego_speed = config.ego_speed
    fleet = Fleet()
    fleet.add(raw.start, ego_speed * path.units[0], 0.5 * ego_length)
    draft = Draft(rng=rng, path=path, grid=grid, fleet=fleet, ego_speed=ego_speed, scale=scale,
                  speed_scale=config.speed_scale, min_start_distance=MIN_START_DISTANCE * scale, step=res,
                  lead_time_s=tc.lead_time_s, traffic_classes=config.traffic_classes, circles=list(raw.circles),
                  polygons=list(raw.polygons), coastlines=list(raw.coastlines))
    if edge in BEFORE_TRAFFIC and not BEFORE_TRAFFIC[edge](draft):
        return "edge_case"
    n, placed = _place_traffic(rng, draft, config, tc)
    if placed < tc.traffic_count[0]:
        return "traffic"
    if edge in AFTER_TRAFFIC and not AFTER_TRAFFIC[edge](draft):
        return "edge_case"
    lengths = np.array([ego_length] + [vessel_dimensions(v.vessel)[0] for v in draft.vessels])
    if not sanity_check(np.array(fleet.positions), np.array(fleet.velocities), lengths, draft.grid):
        return "sanity"
    stats.vessels_requested, stats.vessels_placed = n, placed
    t0 = time.perf_counter()
    routes = [_route(draft.grid, v) for v in draft.vessels]
    stats.plan_time_s += time.perf_counter() - t0
    traffic = tuple(
        TrafficSpec(vessel=v.vessel, position=tuple(v.placement.position), heading=v.placement.heading,
                    speed=v.placement.speed, behaviour=v.behaviour, aggressiveness=v.aggressiveness,
                    encounter=v.placement.encounter, intercept=tuple(v.placement.intercept),
                    intercept_time_s=v.placement.intercept_time_s, onset_time_s=v.placement.onset_time_s,
                    miss_distance=v.placement.miss_distance, route=tuple(map(tuple, route)))
        for v, route in zip(draft.vessels, routes))
    static_map = MapSpec(size=(size, size), circles=tuple(draft.circles), polygons=tuple(raw.polygons),
                         coastlines=tuple(raw.coastlines), channel_width=raw.channel_width)
    ego = EgoSpec(vessel=config.ego_vessel, start=tuple(raw.start), heading=float(path.headings[0]), speed=ego_speed,
                  goal=tuple(raw.goal))
    return static_map, ego, tuple(map(tuple, waypoints)), traffic, tuple(draft.events), planner


def _route(grid: OccupancyGrid, vessel) -> np.ndarray:
    """The route of a placed vessel on its own route grid (:func:`~usv_mj.scenarios.routes.plan_route`)."""
    p = vessel.placement
    own = route_grid(grid, route_margin(vessel_dimensions(vessel.vessel)[0], grid.resolution))
    cpa_point = p.position + p.speed * p.intercept_time_s * np.array([math.cos(p.heading), math.sin(p.heading)])
    return plan_route(own, p.position, p.heading, cpa_point)


def describe(spec: ScenarioSpec) -> str:
    """A few lines summarising a scenario (for the CLI)."""
    m = spec.static_map
    lines = [f"{spec.distribution}[{spec.index}] seed {spec.seed}: tier {spec.tier}, map {m.size[0]:g} × "
             f"{m.size[1]:g} m, {len(m.circles)} circles, {len(m.polygons)} polygons, {len(m.coastlines)} coast "
             f"bands" + (f" (channel >= {m.channel_width:.0f} m)" if m.channel_width else ""),
             f"ego {spec.ego.vessel} {spec.ego.speed / KNOT:.1f} kn from [{spec.ego.start[0]:.0f}, "
             f"{spec.ego.start[1]:.0f}] to [{spec.ego.goal[0]:.0f}, {spec.ego.goal[1]:.0f}] m, reference path "
             f"{len(spec.reference_path)} waypoints, {_path_length(spec.reference_path):.0f} m",
             f"current {spec.current.speed:.2f} m/s toward {spec.current.direction_deg:.0f}°, sea state "
             f"{spec.weather.sea_state}, sensors σp {spec.sensors.sigma_position:.2f} m σh "
             f"{spec.sensors.sigma_heading_deg:.2f}°"]
    for i, v in enumerate(spec.traffic):
        lines.append(f"  {i:>2} {v.vessel:<8} {v.encounter:<10} {v.behaviour:<11} a={v.aggressiveness:.2f} "
                     f"{v.speed / KNOT:5.1f} kn, CPA at t={v.intercept_time_s or math.nan:.1f} s")
    lines += [f"  event {e.kind}: {dataclasses.asdict(e)}" for e in spec.events]
    return "\n".join(lines)


def _path_length(waypoints) -> float:
    w = np.asarray(waypoints)
    return float(np.linalg.norm(np.diff(w, axis=0), axis=1).sum())
