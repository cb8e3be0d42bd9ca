"""The baseline's thresholds come from the ego's own hull (usv_mj.control.dynamics), checked against hand
computations from the catalogue's parameters, and the expert is competent on the sluggish Task_Heavy hull."""

from __future__ import annotations

import math

import numpy as np
import pytest

from usv_mj.control import BaselineController
from usv_mj.control.dynamics import hull_figures
from usv_mj.scenarios import EgoSpec, MapSpec, ScenarioSpec
from usv_mj.sim.world import World
from usv_mj.tasks.core import MaritimeEnv
from usv_mj.tasks.registry import task_config
from usv_mj.traffic import AutopilotConfig
from usv_mj.traffic.autopilot import settling_figures
from usv_mj.vessels import get_vessel


def _figures(name: str, cruise: float = 0.7):
    """Figures of one catalogue hull, read as (1, 1) hull arrays."""
    params = get_vessel(name)
    arrays = type("Hull", (), {f: np.array([[getattr(params, f)]], float) for f in params.to_dict()
                               if isinstance(getattr(params, f), float | int)})
    return hull_figures(arrays, cruise)


def test_heavy_figures_hand_computed():
    # Task_Heavy: the Otter with m = 165 kg, X_udot = -16.5 kg, I_g = 47.85, N_rdot = -81.345 kg m^2, T_n = 0.5 s;
    # d_u = 24.4 g / (6 kn) = 77.554 N s/m, d_r = 45.265 N m s, T_max = 0.01108 * 103.93^2 = 119.68 N, l = 0.395 m.
    d_u, d_r, t_max = 24.4 * 9.81 / (6 * 0.5144), 45.265, 0.01108 * 103.93**2
    u_max, t_u = 2 * t_max / d_u, (165.0 + 16.5) / d_u
    t_r = (47.85 + 165.0 * 0.2**2 + 81.345) / d_r
    cruise, astern = 0.7 * u_max, 2 * 0.006445 * 101.74**2
    stop = cruise * 0.5 + t_u * (cruise - astern / d_u * math.log(1 + d_u * cruise / astern))
    f = _figures("heavy")
    assert f.max_speed[0] == pytest.approx(u_max, rel=1e-4) and u_max == pytest.approx(3.086, abs=1e-3)
    assert f.surge_time_constant[0] == pytest.approx(t_u, rel=1e-4)
    assert f.yaw_time_constant[0] == pytest.approx(t_r, rel=1e-4) and t_r == pytest.approx(3.0, rel=1e-3)
    assert f.yaw_gain[0] == pytest.approx(2 * 0.395 * t_max / d_r, rel=1e-4)
    assert f.stopping_distance[0] == pytest.approx(stop, rel=1e-4)
    assert f.turn_lag[0] == pytest.approx(t_r + 0.5, rel=1e-4)
    # Steady turn: d_r r + 10 d_r r^2 = 2 l T_max (1 - 0.7).
    moment = 2 * 0.395 * t_max * 0.3
    rate = (-d_r + math.sqrt(d_r**2 + 40 * d_r * moment)) / (20 * d_r)
    assert f.turn_rate[0] == pytest.approx(rate, rel=1e-4)
    assert f.turning_radius[0] == pytest.approx(cruise / rate, rel=1e-4)


def test_heavy_needs_more_room_and_time_than_the_hulls_it_is_built_from():
    heavy, otter, usv16 = _figures("heavy"), _figures("otter"), _figures("usv16")
    # The same hull three times as heavy: three times the time constants, a longer stop, the same top speed.
    assert heavy.max_speed[0] == pytest.approx(otter.max_speed[0])
    assert heavy.surge_time_constant[0] == pytest.approx(3 * otter.surge_time_constant[0])
    assert heavy.yaw_time_constant[0] == pytest.approx(3 * otter.yaw_time_constant[0])
    assert heavy.stopping_distance[0] > 3 * otter.stopping_distance[0]
    # Per ego length it stops in more than three times the usv16's distance (1.4 L against 0.4 L).
    assert heavy.stopping_distance[0] / 2.0 > 3 * usv16.stopping_distance[0] / 16.0
    assert heavy.turn_lag[0] > usv16.turn_lag[0] > otter.turn_lag[0]


@pytest.mark.parametrize("name, scale", [("otter", 1.0), ("usv16", math.sqrt(8)), ("ferry", 4.0)])
def test_froude_scaled_hulls_get_the_autopilot_gains(name, scale):
    c = AutopilotConfig()
    kp, kd, ki = _figures(name).heading_gains[0]
    assert (kp, kd, ki) == pytest.approx((c.heading_kp, c.heading_kd * scale, c.heading_ki / scale), rel=1e-9)


def test_heavy_gains_settle_where_the_otter_gains_oscillate():
    kp, kd, ki = _figures("heavy").heading_gains[0]
    # Pole placement: same ω_n and ζ as the Otter's loop; T_r is 3x and K equal, so k_p = 3 x 4.
    assert kp == pytest.approx(12.0, rel=1e-6)
    placed = settling_figures(("heavy",), duration=20.0,
                              config=AutopilotConfig(heading_kp=kp, heading_kd=kd, heading_ki=ki))["heavy"]
    default = settling_figures(("heavy",), duration=20.0)["heavy"]
    assert placed["overshoot_deg"] < 3.0 and placed["settling_time_s"] < 10.0
    assert default["overshoot_deg"] > 10.0 and default["settling_time_s"] >= 19.0


def test_a_reassigned_hull_gets_its_own_shaft_range():
    """World compiled with a usv16 slot, re-assigned the heavy hull: it must reach the heavy's top speed."""
    world = World([get_vessel("usv16")])
    world.assign_vessels([0], [[get_vessel("heavy")]])
    world.reset()
    for _ in range(600):
        world.step(action=np.array([[[0.0, 1.0]]]))
    assert world.nu()[0, 0, 0] == pytest.approx(get_vessel("heavy").max_speed, rel=1e-3)


def test_expert_reaches_the_goal_on_a_simple_heavy_scenario():
    start, goal = (40.0, 150.0), (260.0, 150.0)
    ego = EgoSpec(vessel="heavy", start=start, heading=0.0, speed=2.16, goal=goal)
    scenario = ScenarioSpec(static_map=MapSpec(size=(300.0, 300.0), circles=((150.0, 150.0, 12.0),)), ego=ego,
                            reference_path=(start, goal))
    env = MaritimeEnv(task_config("heavy"), num_envs=1, seed=0, scenarios=[scenario])
    controller = BaselineController()
    track, info = [], None
    while info is None:
        track.append(env.world.eta()[0, 0].copy())
        episodes = env.step(controller(env)).episodes
        info = episodes[0] if episodes else None
    assert info["outcome"] == "success"
    # 220 m at the 2.16 m/s cruise speed is 102 s; the detour round the circle and the turns cost little.
    assert info["time_s"] < 140.0 and info["path_length"] < 1.15 * 220.0
    clearance = np.linalg.norm(np.array(track)[:, :2] - [150.0, 150.0], axis=-1) - 12.0
    assert clearance.min() > 1.0  # the 2 m hull never touches the circle
