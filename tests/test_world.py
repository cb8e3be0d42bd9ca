"""The batched core: lockstep with B = 1, errors, sensors, randomisation, currents and memory."""

import subprocess
import sys

import numpy as np
import pytest

from usv_mj.sim.currents import CurrentConfig, CurrentField
from usv_mj.sim.model import PhysicsConfig
from usv_mj.sim.randomization import RandomizationConfig
from usv_mj.sim.sensors import SensorConfig
from usv_mj.vessels import get_vessel
from usv_mj.sim.weather import WeatherConfig
from usv_mj.sim.world import PhysicsError, World, WorldConfig

RICH = WorldConfig(
    current=CurrentConfig(speed=0.4, direction_deg=200.0, shear=0.002, eddies=((50.0, 20.0, 40.0, 0.3),),
                          speed_std=0.1, direction_std_deg=10.0, time_constant=30.0),
    weather=WeatherConfig(sea_state=4, wind_from_deg=45.0),
    randomization=RandomizationConfig.standard(),
)


def scripted_actions(num_sims, steps, num_vessels=2):
    rng = np.random.default_rng(0)
    return rng.uniform(-1, 1, (steps, num_sims, num_vessels, 2))


def test_batch_of_256_steps_each_sim_like_a_batch_of_one():
    """Sim k of a B = 256 world is bit-identical to a B = 1 world with sim_ids=[k] (mujoco.batch lockstep):
    randomised hulls, current variation, gusts, noise and latency included."""
    vessels = [get_vessel("otter"), get_vessel("workboat")]
    steps, big = 30, 256
    actions = scripted_actions(big, steps)
    start = np.zeros((big, 2, 3))
    start[:, 1, 0] = 300.0
    world = World(vessels, num_sims=big, config=RICH, seed=11)
    world.reset(eta=start)
    readings = []
    for k in range(steps):
        world.step(action=actions[k])
        readings.append(world.observe().eta)
    for sim in (0, 97, 255):
        single = World(vessels, num_sims=1, config=RICH, seed=11, sim_ids=[sim])
        single.reset(eta=start[sim:sim + 1])
        for k in range(steps):
            single.step(action=actions[k, sim:sim + 1])
            np.testing.assert_array_equal(single.observe().eta[0], readings[k][sim])
        np.testing.assert_array_equal(single.eta()[0], world.eta()[sim])
        np.testing.assert_array_equal(single.nu()[0], world.nu()[sim])
        np.testing.assert_array_equal(single.shaft_speed()[0], world.shaft_speed()[sim])
    assert np.ptp(world.hull.mass[:, 0]) > 0  # the sims really differ


def test_partial_resets_keep_every_sim_in_lockstep_with_its_batch_of_one():
    """mujoco.batch's lockstep through resets: sims reset at different steps (new poses, velocities and shaft
    speeds, fresh domain draws) stay bit-identical to B = 1 worlds reset at the same steps, and the sims that
    were not reset are untouched by their neighbours' resets."""
    vessels = [get_vessel("otter"), get_vessel("workboat")]
    big, steps = 5, 40
    actions = scripted_actions(big, steps)
    rng = np.random.default_rng(3)
    resets = {8: [1, 3], 17: [0], 25: [1, 2, 4]}  # step -> sims reset before it
    poses = {k: rng.uniform(-200.0, 200.0, (len(ids), 2, 3)) for k, ids in resets.items()}
    speeds = {k: rng.uniform(0.0, 2.0, (len(ids), 2, 3)) for k, ids in resets.items()}
    start = np.zeros((big, 2, 3))
    start[:, 1, 0] = 300.0

    def run(world, sims):
        world.reset(eta=start[sims])
        states = []
        for k in range(steps):
            if k in resets:
                rows = [i for i, sim in enumerate(resets[k]) if sim in sims]
                ids = [sims.index(resets[k][i]) for i in rows]
                if ids:
                    shafts = np.full((len(ids), 2, 2), 5.0)
                    world.reset(ids, eta=poses[k][rows], nu=speeds[k][rows], shaft_speed=shafts)
            world.step(action=actions[k, sims])
            states.append(np.concatenate([world.eta(), world.nu(), world.observe().eta], axis=-1))
        return np.array(states)  # (steps, len(sims), V, 9)

    batch = run(World(vessels, num_sims=big, config=RICH, seed=4), list(range(big)))
    for sim in range(big):
        alone = run(World(vessels, num_sims=1, config=RICH, seed=4, sim_ids=[sim]), [sim])
        np.testing.assert_array_equal(alone[:, 0], batch[:, sim], err_msg=f"sim {sim}")
    # The resets did something: after step 8 sim 1 is near its new pose, far from where a run without resets is.
    free = World(vessels, num_sims=1, config=RICH, seed=4, sim_ids=[1])
    free.reset(eta=start[1:2])
    for k in range(9):
        free.step(action=actions[k, 1:2])
    assert np.abs(free.eta()[0, :, :2] - batch[8, 1, :, :2]).max() > 10.0


def test_randomised_draws_depend_only_on_seed_and_sim_index():
    config = WorldConfig(randomization=RandomizationConfig.standard())
    a = World([get_vessel("otter")], num_sims=64, config=config, seed=5)
    b = World([get_vessel("otter")], num_sims=8, config=config, seed=5)
    c = World([get_vessel("otter")], num_sims=8, config=config, seed=6)
    for name in a.domain:
        np.testing.assert_array_equal(a.domain[name][:8], b.domain[name])
        assert not np.array_equal(b.domain[name], c.domain[name])
    lo, hi = RandomizationConfig.standard().mass
    assert lo <= a.domain["mass"].min() and a.domain["mass"].max() <= hi
    # The draws reach MuJoCo: per-sim body masses and shaft lags.
    body = a.model.body("v0_hull").id
    np.testing.assert_allclose(a.batch.expanded("body_mass")[:, body], 55.0 * a.domain["mass"][:, 0])
    np.testing.assert_allclose(a.batch.expanded("actuator_dynprm")[:, 0, 0], 0.1 * a.domain["actuator_lag"][:, 0])


def test_nonfinite_state_names_sim_and_quantity():
    world = World([get_vessel("otter")], num_sims=4)
    world.hull.d_surge[2] = np.nan  # corrupt sim 2's damping
    with pytest.raises(PhysicsError, match=r"sim 2, vessel 0: hydrodynamic force turned non-finite"):
        for _ in range(3):
            world.step(shaft_speed=np.full((4, 1, 2), 50.0))


def test_bad_inputs_raise_clear_errors():
    world = World([get_vessel("otter")])
    with pytest.raises(ValueError, match=r"shaft_speed\[0, 0, 0\] = nan rad/s is outside the class's range"):
        world.step(shaft_speed=np.array([[[np.nan, 1.0]]]))
    with pytest.raises(ValueError, match="exactly one of shaft_speed or action"):
        world.step()
    with pytest.raises(ValueError, match="eta north of sim 0, vessel 0 is nan"):
        world.reset(eta=np.array([np.nan, 0, 0]))
    with pytest.raises(ValueError, match="num_sims"):
        World([get_vessel("otter")], num_sims=0)
    with pytest.raises(ValueError, match=r"PhysicsConfig.control_timestep \(0.1\) must be an integer multiple"):
        PhysicsConfig(timestep=0.03)
    with pytest.raises(ValueError, match=r"CurrentConfig\.speed must be a finite number in \[0, 5\] m/s, got 9\.0"):
        CurrentConfig(speed=9.0)
    with pytest.raises(ValueError, match="SensorConfig.latency"):
        SensorConfig(latency=(0.3, 0.1))
    with pytest.raises(ValueError, match=r"WeatherConfig\.sea_state must be an integer in \[0, 9\] \(WMO"):
        WeatherConfig(sea_state=12)
    with pytest.raises(ValueError, match=r"RandomizationConfig.mass = \(1.2, 0.8\)"):
        RandomizationConfig(mass=(1.2, 0.8))


def test_sensor_latency_is_exact_for_straight_motion():
    # A vessel at constant velocity: the reading delayed by d equals the true position at t - d.
    sensors = SensorConfig(sigma_position=0.0, sigma_heading_deg=0.0, latency=(0.15, 0.15))
    world = World([get_vessel("otter")], config=WorldConfig(sensors=sensors))
    world.reset(nu=np.array([2.0, 0.0, 0.0]), shaft_speed=np.full(2, np.sqrt(2.0 * 77.554 / (2 * 0.01108))))
    for _ in range(20):
        world.step(shaft_speed=world.shaft_speed())
    true_north = world.eta()[0, 0, 0]
    reading = world.observe()
    assert reading.eta[0, 0, 0] == pytest.approx(true_north - 2.0 * 0.15, abs=2e-3)
    assert reading.latency[0] == 0.15


def test_sensor_noise_has_table2_statistics_and_never_touches_truth():
    sensors = SensorConfig(latency=(0.0, 0.0))
    world = World([get_vessel("otter")], num_sims=2000, config=WorldConfig(sensors=sensors), seed=1)
    world.step(shaft_speed=np.zeros((2000, 1, 2)))
    reading = world.observe()
    error = reading.eta[:, 0] - world.eta()[:, 0]
    assert np.std(error[:, 0]) == pytest.approx(0.1, rel=0.08)  # sigma_p = 0.1 m
    assert np.rad2deg(np.std(error[:, 2])) == pytest.approx(0.5, rel=0.08)  # sigma_h = 0.5 deg
    np.testing.assert_array_equal(world.eta()[:, 0, :2], 0.0)  # the true state stays noise-free


def test_latency_is_drawn_in_range_per_sim():
    world = World([get_vessel("otter")], num_sims=500, seed=2)
    assert 0.05 <= world.sensors.latency.min() and world.sensors.latency.max() <= 0.2
    assert np.ptp(world.sensors.latency) > 0.1


def test_eddy_and_shear_fields():
    # Gaussian eddy: peak tangential speed w at r = R, clockwise (north -> east) for w > 0.
    field = CurrentField(CurrentConfig(eddies=((0.0, 0.0, 50.0, 0.4),)), num_sims=1)
    v = field.velocity(np.array([[[50.0, 0.0], [0.0, 50.0], [0.0, 500.0]]]))
    np.testing.assert_allclose(v[0, 0], [0.0, 0.4], atol=1e-12)  # north of the centre: flowing east
    np.testing.assert_allclose(v[0, 1], [-0.4, 0.0], atol=1e-12)  # east of it: flowing south
    assert np.abs(v[0, 2]).max() < 1e-10
    # Shear: current toward north, speed grows to the east (right of the flow) by 0.01 m/s per m.
    field = CurrentField(CurrentConfig(speed=0.5, direction_deg=0.0, shear=0.01), num_sims=1)
    v = field.velocity(np.array([[[0.0, 10.0]]]))
    np.testing.assert_allclose(v[0, 0], [0.6, 0.0], atol=1e-12)


def test_slow_current_variation_is_stationary_with_configured_std():
    field = CurrentField(CurrentConfig(speed=1.0, speed_std=0.2, time_constant=10.0), num_sims=4000, seed=3)
    for _ in range(200):
        field.advance(1.0)
    assert np.std(field.speed) == pytest.approx(0.2, rel=0.1)
    assert np.mean(field.speed) == pytest.approx(1.0, abs=0.02)


def test_wind_pushes_a_stopped_vessel_downwind():
    config = WorldConfig(weather=WeatherConfig(sea_state=5, wind_from_deg=270.0, gust_intensity=0.0),
                         sensors=SensorConfig(sigma_position=0, sigma_heading_deg=0))
    world = World([get_vessel("otter")], config=config)
    for _ in range(300):
        world.step(shaft_speed=np.zeros((1, 1, 2)))
    north, east, _ = world.eta()[0, 0]
    assert east > 1.0 and abs(north) < 0.5 * east  # wind from the west drives it east


def test_memory_of_1024_sims_under_1_gib():
    # The peak is read from /proc/self/status (VmHWM: this program's own address space). getrusage's ru_maxrss
    # would not do: Linux carries it across fork and exec, so it reports the pytest process's peak instead.
    code = (
        "import re, numpy as np\n"
        "from usv_mj.sim.world import World, WorldConfig\n"
        "from usv_mj.sim.randomization import RandomizationConfig\n"
        "from usv_mj.vessels import get_vessel\n"
        "w = World([get_vessel('otter')], num_sims=1024, config=WorldConfig(randomization=RandomizationConfig.standard()))\n"
        "for _ in range(10): w.step(action=np.full((1024, 1, 2), 0.5)); w.observe()\n"
        "print(re.search(r'VmHWM:\\s+(\\d+) kB', open('/proc/self/status').read()).group(1))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    peak_kib = int(out.stdout.strip().splitlines()[-1])
    assert 50 * 1024 < peak_kib < 1024 * 1024, f"peak RSS {peak_kib / 1024:.0f} MiB"


def test_reset_redraws_the_domain_of_the_reset_sims_only():
    config = WorldConfig(randomization=RandomizationConfig.standard())
    world = World([get_vessel("otter")], num_sims=4, config=config, seed=9)
    before = {k: v.copy() for k, v in world.domain.items()}
    mass_before = world.hull.mass.copy()
    world.reset(ids=[1])
    assert world.episode.tolist() == [0, 1, 0, 0]
    assert world.domain["mass"][1, 0] != before["mass"][1, 0]
    np.testing.assert_array_equal(np.delete(world.domain["mass"], 1, 0), np.delete(before["mass"], 1, 0))
    assert world.hull.mass[1, 0] == pytest.approx(55.0 * world.domain["mass"][1, 0])
    np.testing.assert_array_equal(np.delete(world.hull.mass, 1, 0), np.delete(mass_before, 1, 0))
    expected = RandomizationConfig.standard().sample(9, np.array([1]), 1, episode=1)
    np.testing.assert_array_equal(world.domain["latency"][1], expected["latency"][0])
    assert world.sensors.latency[1] == expected["latency"][0]


def test_assign_vessels_gives_each_sim_its_own_class_per_slot():
    """A sim whose slot is reassigned to the ferry moves exactly like a world built with the ferry there."""
    otter, workboat, ferry = get_vessel("otter"), get_vessel("workboat"), get_vessel("ferry")
    mixed = World([otter, workboat], num_sims=3)
    mixed.assign_vessels([1], [[otter, ferry]])
    mixed.reset(eta=np.array([[0.0, 0.0, 0.0], [0.0, 500.0, 0.0]]))
    reference = World([otter, ferry], num_sims=1)
    reference.reset(eta=np.array([[0.0, 0.0, 0.0], [0.0, 500.0, 0.0]]))
    for _ in range(50):
        mixed.step(action=np.tile([0.3, 0.9], (3, 2, 1)))
        reference.step(action=np.tile([0.3, 0.9], (1, 2, 1)))
    np.testing.assert_allclose(mixed.eta()[1], reference.eta()[0], rtol=1e-12, atol=1e-9)
    assert not np.allclose(mixed.eta()[0, 1], mixed.eta()[1, 1])  # sim 0 still has the workboat
    # MuJoCo's model of sim 1 has the ferry's mass and geometry in slot 1.
    model = mixed.batch.get_model(1)
    body = model.body("v1_hull").id
    assert model.body_mass[body] == pytest.approx(ferry.mass)
    pontoon = model.geom("v1_pontoon_port").id
    np.testing.assert_allclose(model.geom_size[pontoon], reference.model.geom_size[pontoon])
    assert mixed.slot_params[1][1].name == "ferry"
