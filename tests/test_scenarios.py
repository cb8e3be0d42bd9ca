"""Sea-Sense scenarios (paper §5.1, Table 4, Algorithm 5): specs, samplers, generator, distributions, CLI.

Statistical checks run the generator's own sampling functions on a few thousand draws at a fixed seed
(KS / chi-square, p > 0.001); hard constraints are checked on 100 full scenarios of the ``mixed`` distribution;
every registered distribution is generated and checked for what makes it what it is.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from scipy import stats

from usv_mj.cli import main as cli_main
from usv_mj.colregs import ENCOUNTER_NAMES, cpa, encounter_geometry, relative_bearing
from usv_mj.planning import OccupancyGrid, OccupancyGridConfig
from usv_mj.scenarios import (
    DISTRIBUTIONS,
    EgoSpec,
    MapSpec,
    ScenarioSpec,
    SuddenSwerve,
    TrafficSpec,
    event_from_dict,
    generate,
    generate_with_stats,
    get_distribution,
    register_distribution,
    scenario_rng,
)
from usv_mj.scenarios import distributions as D
from usv_mj.scenarios.placement import Fleet, PathGeometry, place_vessel, sanity_check
from usv_mj.scenarios.validation import vessel_dimensions

KNOT = 1852.0 / 3600.0
N_STAT = 4000


@pytest.fixture(scope="module")
def mixed() -> list[ScenarioSpec]:
    """100 full scenarios of the paper's tier mix."""
    return [generate("mixed", i, 0) for i in range(100)]


def small_spec(**changes) -> ScenarioSpec:
    """A hand-made valid scenario with one vessel, with fields replaced."""
    ego = EgoSpec(vessel="usv16", start=(20.0, 500.0), heading=0.0, speed=6.0, goal=(980.0, 500.0))
    vessel = TrafficSpec(vessel="workboat", position=(600.0, 500.0), heading=math.pi, speed=5.0)
    base = dict(static_map=MapSpec(circles=((500.0, 200.0, 30.0),)), ego=ego,
                reference_path=((20.0, 500.0), (980.0, 500.0)), traffic=(vessel,))
    return ScenarioSpec(**{**base, **changes})


# --- specs: round trip, regeneration, errors ---------------------------------------------------------------


@pytest.mark.parametrize("name", list(DISTRIBUTIONS))
def test_save_load_round_trip_and_regenerate(name, tmp_path):
    spec = generate(name, 1, 7)
    path = spec.save(tmp_path / "s.json")
    loaded = ScenarioSpec.load(path)
    assert loaded == spec
    assert loaded.save(tmp_path / "t.json").read_text() == path.read_text()
    assert generate(name, 1, 7) == spec  # a pure function of (distribution, index, seed)
    assert generate(name, 2, 7) != spec and generate(name, 1, 8) != spec


def test_numpy_and_list_inputs_normalise_to_equal_specs():
    spec = small_spec()
    again = small_spec(reference_path=np.array([[20.0, 500.0], [980.0, 500.0]]),
                       static_map=MapSpec(size=[1000, 1000], circles=np.array([[500.0, 200.0, 30.0]])))
    assert again == spec and hash(again.static_map) == hash(spec.static_map)


INVALID = [
    (lambda: TrafficSpec("workboat", (1, 1), 0.0, 3.0, aggressiveness=1.5),
     r"TrafficSpec\.aggressiveness must be a finite number in \[0, 1\], got 1\.5"),
    (lambda: TrafficSpec("submarine", (1, 1), 0.0, 3.0), r"TrafficSpec\.vessel must be one of \('otter', 'heavy'"),
    (lambda: TrafficSpec("workboat", (1, 1), 0.0, 3.0, behaviour="pirate"),
     r"TrafficSpec\.behaviour must be one of \('compliant', 'aggressive', 'erratic', 'adversarial'.*\), got 'pirate'"),
    (lambda: TrafficSpec("workboat", (1, 1), 0.0, 3.0, encounter="tailgating"), r"TrafficSpec\.encounter must be"),
    (lambda: TrafficSpec("workboat", (1, 1), 0.0, 30.0), r"TrafficSpec\.speed must be .* \[0, 11\.3\d*\] m/s"),
    (lambda: TrafficSpec("workboat", (1, 1), 0.0, 3.0, intercept=(5, 5)),
     r"intercept, intercept_time_s and onset_time_s must be given together"),
    (lambda: TrafficSpec("workboat", (1, 1), 0.0, 3.0, intercept=(5, 5), intercept_time_s=10.0, onset_time_s=20.0),
     r"TrafficSpec\.onset_time_s must be .* \[0, 10\] s"),
    (lambda: EgoSpec("usv16", (20, 20), float("nan"), 6.0, (900, 900)), r"EgoSpec\.heading must be a finite number"),
    (lambda: EgoSpec("usv16", (20, float("inf")), 0.0, 6.0, (900, 900)), r"EgoSpec\.start must be a finite"),
    (lambda: MapSpec(circles=((1.0, 2.0, -3.0),)), r"MapSpec\.circles\[0\] .* radius > 0 m"),
    (lambda: MapSpec(polygons=(((0, 0), (1, 1)),)), r"MapSpec\.polygons\[0\] must be at least 3"),
    (lambda: small_spec(ego=EgoSpec("usv16", (1200.0, 5.0), 0.0, 6.0, (980.0, 500.0))),
     r"ScenarioSpec\.ego\.start \[1200\.0, 5\.0\] m is outside the map \(north in \[0, 1000\] m"),
    (lambda: small_spec(tier=4), r"ScenarioSpec\.tier must be an integer in \[1, 3\], got 4"),
    (lambda: small_spec(seed=-1), r"ScenarioSpec\.seed must be an integer in \[0, inf\), got -1"),
    (lambda: small_spec(reference_path=((30.0, 500.0), (980.0, 500.0))),
     r"reference_path first waypoint .* must equal ego\.start"),
    (lambda: small_spec(traffic=(TrafficSpec("workboat", (-5.0, 3.0), 0.0, 3.0),)),
     r"ScenarioSpec\.traffic\[0\]\.position .* is outside the map"),
    (lambda: small_spec(events=(SuddenSwerve(vessel=5, time_s=3.0, speed=5.0),)),
     r"events\[0\] \(sudden_swerve\) names vessel 5, but the scenario has 1 traffic vessels"),
    (lambda: event_from_dict({"kind": "tsunami"}), r"unknown event kind 'tsunami'; available kinds: sudden_swerve"),
    (lambda: event_from_dict({"kind": "sensor_dropout", "time_s": 1.0}), r"missing fields \['duration_s'\]"),
    (lambda: event_from_dict({"kind": "current_surge", "time_s": 1, "duration_s": 5, "speed": 9, "direction_deg": 0}),
     r"CurrentSurge\.speed must be a finite number in \[0, 5\] m/s, got 9"),
    (lambda: ScenarioSpec.from_dict({**small_spec().to_dict(), "foo": 1}), r"unknown keys \['foo'\]"),
    (lambda: ScenarioSpec.from_dict({"format": "something"}), r"not a scenario file"),
    (lambda: ScenarioSpec.from_dict({**small_spec().to_dict(), "ego": {"vessel": "usv16"}}),
     r"ScenarioSpec\.ego: .*missing"),
    (lambda: get_distribution("nope"), r"unknown scenario distribution 'nope'; available distributions: mixed, "),
    (lambda: generate("mixed", -1, 0), r"index must be an integer >= 0, got -1"),
    (lambda: register_distribution(DISTRIBUTIONS["mixed"]), r"'mixed' is already registered"),
    (lambda: D.TierConfig(tier=2, lead_time_s=(20.0, 60.0)), r"below the 60 s TCPA threshold"),
]


@pytest.mark.parametrize(("make", "message"), INVALID)
def test_invalid_specs_name_the_field_and_range(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_load_reports_the_file(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**small_spec().to_dict(), "tier": 0}))
    with pytest.raises(ValueError, match=r"bad\.json: ScenarioSpec\.tier must be an integer in \[1, 3\]"):
        ScenarioSpec.load(bad)


# --- Table 4 samplers -------------------------------------------------------------------------------------


def chi2_p(observed: np.ndarray, expected_p: np.ndarray) -> float:
    return stats.chisquare(observed, expected_p / expected_p.sum() * observed.sum()).pvalue


def test_obstacle_radius_is_clipped_gaussian():
    r = D.sample_obstacle_radii(np.random.default_rng(1), N_STAT)  # Table 4: N(20, 10) clipped to [10, 50] m
    assert r.min() == 10.0 and r.max() <= 50.0
    assert stats.binomtest(int((r == 10.0).sum()), N_STAT, stats.norm.cdf(-1.0)).pvalue > 1e-3  # P(<10) = 15.9 %
    inner = r[(r > 10.0) & (r < 50.0)]
    a, b = (10.0 - 20.0) / 10.0, (50.0 - 20.0) / 10.0
    assert stats.kstest(inner, stats.truncnorm(a, b, loc=20.0, scale=10.0).cdf).pvalue > 1e-3


def test_counts_speeds_current_encounters_aggressiveness_follow_table_4():
    rng = np.random.default_rng(2)
    counts = D.sample_obstacle_count(rng, 0, 30, N_STAT)  # uniform int 0..30
    assert chi2_p(np.bincount(counts, minlength=31), np.ones(31)) > 1e-3
    traffic = D.sample_traffic_count(rng, 12.0, 2, 25, N_STAT)  # Poisson(12) clipped to 2..25
    pmf = stats.poisson(12.0).pmf(np.arange(26))
    pmf[2] += stats.poisson(12.0).cdf(1)
    pmf[25] += stats.poisson(12.0).sf(25)
    observed, expected = np.bincount(traffic, minlength=26)[2:], pmf[2:]
    merged = np.add.reduceat(observed, [0, 4] + list(range(5, 16)) + [16]), np.add.reduceat(expected, [0, 4] + list(
        range(5, 16)) + [16])
    assert traffic.min() >= 2 and traffic.max() <= 25 and chi2_p(*merged) > 1e-3
    speeds = D.sample_speeds(rng, N_STAT) / KNOT  # uniform 5-20 kn
    assert stats.kstest(speeds, stats.uniform(5.0, 15.0).cdf).pvalue > 1e-3
    current = D.sample_current_speed(rng, 0.5, 1.5, N_STAT)  # Rayleigh(0.5) truncated to 1.5 m/s
    assert current.max() <= 1.5
    assert stats.kstest(current, lambda x: D.truncated_rayleigh_cdf(x, 0.5, 1.5)).pvalue > 1e-3
    kinds = D.sample_encounter_types(rng, N_STAT)  # head-on : crossing : overtaking = 4 : 4 : 2
    observed = np.array([(kinds == k).sum() for k in ("head_on", "crossing", "overtaking")])
    assert chi2_p(observed, np.array([4.0, 4.0, 2.0])) > 1e-3
    a = D.sample_aggressiveness(rng, N_STAT)  # Beta(2, 5)
    assert stats.kstest(a, stats.beta(2, 5).cdf).pvalue > 1e-3


def test_tier_draw_of_the_generator_is_30_40_30():
    weights = DISTRIBUTIONS["mixed"].tier_weights
    tiers = np.array([D.sample_tier(scenario_rng("mixed", i, 0), weights) for i in range(3000)])
    assert chi2_p(np.bincount(tiers, minlength=4)[1:], np.array([0.3, 0.4, 0.3])) > 1e-3
    assert [generate("mixed", i, 0).tier for i in range(3)] == tiers[:3].tolist()


def test_archetype_rule_and_traffic_class():
    a = np.array([0.0, 0.149, 0.15, 0.299, 0.3, 0.45, 0.99])
    assert D.assign_archetypes(a, (0.15, 0.30, 0.45)).tolist() == [
        "compliant", "compliant", "erratic", "erratic", "aggressive", "adversarial", "adversarial"]
    assert set(D.assign_archetypes(a, forced="aggressive")) == {"aggressive"}
    # 0.9 × 14.7 kn = 13.2 kn: a workboat below, a ferry above (Algorithm 5's agile/sluggish profile)
    assert D.traffic_class(13.0 * KNOT) == "workboat" and D.traffic_class(13.5 * KNOT) == "ferry"


# --- placement and sanity check -----------------------------------------------------------------------------


def test_placement_back_propagates_onto_a_collision_course():
    path = PathGeometry(np.array([[20.0, 500.0], [980.0, 500.0]]))
    grid = OccupancyGrid.from_obstacles([], [], (1000.0, 1000.0), OccupancyGridConfig(5.0, 16.0))
    from usv_mj.scenarios.placement import Clearance

    rng = np.random.default_rng(3)
    for encounter in ("head_on", "crossing", "overtaking"):
        speed = 4.0 if encounter == "overtaking" else 8.0
        p = place_vessel(rng, path, grid, Clearance(grid), Fleet(), encounter=encounter, speed=speed, ego_speed=6.0,
                         lead_time=40.0, length=12.0, min_start_distance=150.0, step=5.0)
        ego_at_onset = np.array([20.0 + 6.0 * p.onset_time_s, 500.0])
        v_tgt = speed * np.array([math.cos(p.heading), math.sin(p.heading)])
        tcpa, dcpa = cpa(ego_at_onset, [6.0, 0.0], p.position + v_tgt * p.onset_time_s, v_tgt)
        assert tcpa == pytest.approx(40.0) and dcpa == pytest.approx(0.0, abs=1e-6)
        np.testing.assert_allclose(p.position + v_tgt * p.intercept_time_s, p.intercept, atol=1e-9)


def test_sanity_check_rejects_overlaps_and_obstacles():
    grid = OccupancyGrid.from_obstacles([[500.0, 500.0, 20.0]], [], (1000.0, 1000.0), OccupancyGridConfig())
    lengths = np.array([16.0, 12.0])
    far = np.array([[100.0, 100.0], [300.0, 300.0]])
    assert sanity_check(far, np.zeros((2, 2)), lengths, grid)
    # 15.5 m apart, closing at 2 m/s for 1 s: 13.5 m < 8 + 6 m (the sum of the half-lengths)
    assert not sanity_check(np.array([[100.0, 100.0], [100.0, 115.5]]), np.array([[0.0, 2.0], [0.0, 0.0]]),
                            lengths, grid)
    # 6 m from the circle's edge, 3 m/s toward it for 1 s: 3 m < its half-length 6 m
    assert not sanity_check(np.array([[100.0, 100.0], [500.0, 474.0]]), np.array([[0, 0], [0, 3.0]]), lengths,
                            grid)
    assert sanity_check(np.array([[100.0, 100.0], [500.0, 470.0]]), np.array([[0, 0], [0, 3.0]]), lengths, grid)


def test_fast_raster_equals_from_obstacles():
    """The scenario grid (coast bands, piers, star islands) has exactly the cells of the planner's own stamp."""
    specs = [generate("fleet_b", 0, 4), generate("mixed", 5, 4), generate("task_heavy", 5, 4)]
    assert specs[0].static_map.coastlines and specs[1].static_map.polygons
    for spec in specs:
        m = spec.static_map
        for margin in (spec.planner.safety_margin, 0.0, 3.3):
            config = OccupancyGridConfig(spec.planner.resolution, margin)
            plain = OccupancyGrid.from_obstacles(m.circles, m.polygons + m.coastlines, m.size, config)
            np.testing.assert_array_equal(m.occupancy_grid(config).blocked, plain.blocked)


# --- full scenarios: hard constraints ------------------------------------------------------------------------


def test_hard_constraints_on_100_mixed_scenarios(mixed):
    tiers = np.bincount([s.tier for s in mixed], minlength=4)[1:]
    assert chi2_p(tiers, np.array([0.3, 0.4, 0.3])) > 1e-3
    for s in mixed:
        start, goal, size = np.array(s.ego.start), np.array(s.ego.goal), s.static_map.size[0]
        edge_s = np.array([start[0], size - start[0], start[1], size - start[1]])
        edge_g = np.array([size - goal[0], goal[0], size - goal[1], goal[1]])  # the opposite edges, same order
        assert edge_s.min() == pytest.approx(20.0) and edge_g[np.argmin(edge_s)] == pytest.approx(20.0)
        assert np.linalg.norm(goal - start) > 800.0
        grid = s.occupancy_grid()
        wp = np.array(s.reference_path)
        assert all(grid.line_of_sight(a, b) for a, b in zip(wp[:-1], wp[1:]))  # keeps >= the ego length clear
        lengths = [vessel_dimensions(s.ego.vessel)[0]] + [vessel_dimensions(v.vessel)[0] for v in s.traffic]
        assert sanity_check(np.array([s.ego.start] + [v.position for v in s.traffic]),
                            np.array([s.ego_nominal_state(0.0)[1]] + [v.velocity for v in s.traffic]),
                            np.array(lengths), grid)
        assert all(10.0 <= r <= 50.0 for *_, r in s.static_map.circles)
        assert s.current.speed <= 1.5 and len(s.traffic) <= 25
        assert s.tier != 1 or {v.behaviour for v in s.traffic} == {"compliant"}
        assert s.tier != 3 or s.sensors.sigma_position >= 0.5
        pos = np.array([v.position for v in s.traffic])
        assert (np.linalg.norm(pos - start, axis=1) >= 150.0).all()
        assert (grid.distance_to_obstacles(pos) >= [vessel_dimensions(v.vessel)[0] for v in s.traffic]).all()
        for v in s.traffic:
            assert v.vessel == D.traffic_class(v.speed)
            assert 5.0 - 1e-9 <= v.speed / KNOT <= 20.0 + 1e-9
        # at each vessel's encounter onset: TCPA < 60 s, DCPA 0, and the geometry is the intended encounter
        onset = [s.ego_nominal_state(v.onset_time_s) for v in s.traffic]
        p_ego, v_ego = np.array([o[0] for o in onset]), np.array([o[1] for o in onset])
        p_tgt = np.array([v.position_at(v.onset_time_s) for v in s.traffic])
        v_tgt = np.array([v.velocity for v in s.traffic])
        tcpa, dcpa = cpa(p_ego, v_ego, p_tgt, v_tgt)
        np.testing.assert_allclose(tcpa, [v.intercept_time_s - v.onset_time_s for v in s.traffic], rtol=1e-9)
        assert (tcpa < 60.0).all() and (dcpa < 1e-6).all()
        beta = relative_bearing(p_ego, np.arctan2(v_ego[:, 1], v_ego[:, 0]), p_tgt)
        alpha = relative_bearing(p_tgt, [v.heading for v in s.traffic], p_ego)
        codes = encounter_geometry(beta, alpha)
        assert all(ENCOUNTER_NAMES[c].startswith(v.encounter) for c, v in zip(codes, s.traffic))


def test_realised_encounter_mix_stays_near_4_4_2(mixed):
    kinds = [v.encounter for s in mixed for v in s.traffic]
    share = {k: kinds.count(k) / len(kinds) for k in ("head_on", "crossing", "overtaking")}
    assert abs(share["head_on"] - 0.4) < 0.08 and abs(share["crossing"] - 0.4) < 0.1
    assert abs(share["overtaking"] - 0.2) < 0.06


# --- every named distribution --------------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(DISTRIBUTIONS))
def test_every_distribution_generates_valid_scenarios(name):
    config = get_distribution(name)
    specs = [generate_with_stats(name, i, 11)[0] for i in range(4)]
    for i, s in enumerate(specs):
        assert s.distribution == name and s.index == i and config.tier_weights[s.tier - 1] > 0
        assert s.static_map.size == (config.map_size, config.map_size) and s.ego.vessel == config.ego_vessel
        assert s.ego.speed == pytest.approx(0.7 * vessel_dimensions(config.ego_vessel)[2])
        assert all(v.vessel in config.traffic_classes for v in s.traffic)
        grid = s.occupancy_grid()
        wp = np.array(s.reference_path)
        assert all(grid.line_of_sight(a, b) for a, b in zip(wp[:-1], wp[1:]))
        for v in s.traffic:
            assert np.linalg.norm(np.subtract(v.position, s.ego.start)) >= 150.0 * config.length_scale
            tcpa, dcpa = cpa(*s.ego_nominal_state(v.onset_time_s), v.position_at(v.onset_time_s), v.velocity)
            assert tcpa < 60.0 and dcpa == pytest.approx(v.miss_distance, abs=1e-6)
    behaviours = [v.behaviour for s in specs for v in s.traffic]
    if name == "fleet_b":
        assert all(s.static_map.coastlines and s.static_map.channel_width > 2 * 8.64 for s in specs)
    if name == "fleet_c":
        assert sum(b != "compliant" for b in behaviours) > 0.6 * len(behaviours)
    if name == "task_all_aggressive":
        assert set(behaviours) == {"aggressive"}
    if name == "crossing":
        assert all(len(s.traffic) == 1 and s.traffic[0].encounter == "crossing" for s in specs)
    if name == "task_heavy":
        assert all(v.speed <= 20.0 * KNOT * config.speed_scale + 1e-9 for s in specs for v in s.traffic)
    if name == "edge_cases":
        assert [s.events[0].kind for s in specs] == list(config.edge_cases)


def test_edge_case_constructions():
    swerve, ghost = generate("edge_cases", 4, 3), generate("edge_cases", 5, 3)
    event = swerve.events[0]
    vessel = swerve.traffic[event.vessel]
    assert vessel.behaviour == "aggressive" and 80.0 <= vessel.miss_distance <= 150.0
    assert vessel.onset_time_s < event.time_s < vessel.intercept_time_s and vessel.speed / KNOT >= 16.0
    event = ghost.events[0]
    vessel, (cn, ce, r) = ghost.traffic[event.vessel], ghost.static_map.circles[event.occluder]

    def hidden(t: float) -> bool:  # does the ego-to-vessel sight line cross the occluder?
        a, b = ghost.ego_nominal_state(t)[0], vessel.position_at(t)
        u = np.clip(np.dot([cn, ce] - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
        return float(np.linalg.norm(a + u * (b - a) - [cn, ce])) < r

    assert hidden(event.appear_time_s - 0.25) and not hidden(event.appear_time_s + 0.1)
    assert event.appear_time_s <= vessel.intercept_time_s - 3.0


# --- CLI ---------------------------------------------------------------------------------------------------


def test_cli_generate_and_show(tmp_path, capsys):
    out = tmp_path / "ds"
    assert cli_main(["scenarios", "generate", "--distribution", "crossing", "--count", "3", "--seed", "2",
                     "--out", str(out)]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["count"] == 3 and manifest["counts_per_tier"] == {"1": 3, "2": 0, "3": 0}
    assert manifest["distribution_config"]["name"] == "crossing" and "usv_mj" in manifest["versions"]
    for row in manifest["files"]:
        assert ScenarioSpec.load(out / row["file"]) == generate("crossing", row["index"], 2)
    assert cli_main(["scenarios", "show", str(out / manifest["files"][0]["file"]), "--out",
                     str(tmp_path / "s.png")]) == 0
    assert (tmp_path / "s.png").read_bytes()[:4] == b"\x89PNG" and "crossing[0] seed 2" in capsys.readouterr().out
    assert cli_main(["scenarios", "generate", "--distribution", "nope", "--out", str(tmp_path / "x")]) == 2
    assert "unknown scenario distribution 'nope'" in capsys.readouterr().err


def test_distribution_configs_are_frozen_and_documented():
    for config in DISTRIBUTIONS.values():
        assert config.description and dataclasses.is_dataclass(config)
        with pytest.raises(dataclasses.FrozenInstanceError):
            config.map_size = 5.0  # type: ignore[misc]


def test_small_maps_scale_the_sensor_noise_like_every_length_and_speed():
    # Reference: the tier-3 ranges of Table 2's noisier tier, times the distribution's own length and speed
    # scales (0.3 and the heavy Otter's nominal speed over the usv16's); heading noise is an angle, unscaled.
    heavy, tier3 = D.DISTRIBUTIONS["task_heavy"], D.DISTRIBUTIONS["task_heavy"].tier_config(3)
    assert heavy.length_scale == pytest.approx(0.3) and heavy.speed_scale < 0.5
    seen = [s for s in (generate("task_heavy", i, 0) for i in range(40)) if s.tier == 3]
    assert len(seen) >= 5
    for spec in seen:
        low, high = (heavy.length_scale * v for v in tier3.sigma_position)
        assert low - 1e-12 <= spec.sensors.sigma_position <= high + 1e-12
        low, high = (heavy.speed_scale * v for v in tier3.sigma_velocity)
        assert low - 1e-12 <= spec.sensors.sigma_velocity <= high + 1e-12
        assert tier3.sigma_heading_deg[0] <= spec.sensors.sigma_heading_deg <= tier3.sigma_heading_deg[1]
    mixed = [s for s in (generate("mixed", i, 0) for i in range(40)) if s.tier == 3]
    assert mixed and all(tier3.sigma_position[0] <= s.sensors.sigma_position for s in mixed)  # 1 km maps: as drawn
