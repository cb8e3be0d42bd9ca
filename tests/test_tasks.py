"""Suite-style checks of every registered task through the dm_control adapter (dm_control's suite_test).

A new task gets all of them by being registered. Each task runs a few dozen steps with B = 1.
"""

import dataclasses

import numpy as np
import pytest
from dm_control.rl import control

from usv_mj.envs import load
from usv_mj.scenarios import DISTRIBUTIONS
from usv_mj.tasks import ALL_TASKS, register, task_config, unregister

TERMS = {"progress", "safety", "colregs", "smooth"}
STEPS = 15


def random_actions(steps: int, seed: int = 0) -> np.ndarray:
    """Uniform in the action spec [-1, 1]^2."""
    return np.random.default_rng(seed).uniform(-1.0, 1.0, (steps, 2))


def rollout(env: control.Environment, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The true poses (steps + 1, V, 3) and the rewards (steps,) of ``actions`` from a reset."""
    env.reset()
    etas, rewards = [env.physics.core.world.eta()[0].copy()], []
    for action in actions:
        timestep = env.step(action)
        etas.append(env.physics.core.world.eta()[0].copy())
        rewards.append(timestep.reward)
        if timestep.last():
            break
    return np.array(etas), np.array(rewards)


def check_observation(observation, observation_spec) -> None:
    assert list(observation) == list(observation_spec)
    for name, spec in observation_spec.items():
        value = observation[name]
        assert value.shape == spec.shape and value.dtype == spec.dtype, name
        spec.validate(value)
        assert np.isfinite(value).all(), f"observation {name!r} is not finite"


def test_every_registered_task_names_itself_and_an_existing_distribution():
    """The tasks of the paper's tables are registered, each under its own name, each drawing from a registered
    scenario distribution (a task whose distribution is missing could not reset)."""
    assert {"open_ocean", "port", "adversarial", "heavy", "edge_case"} <= set(ALL_TASKS)
    for name in ALL_TASKS:
        config = task_config(name)
        assert config.name == name and config.distribution in DISTRIBUTIONS, name


@pytest.mark.parametrize("name", tuple(ALL_TASKS))
def test_environment_conforms_to_its_specs(name):
    env = load(name, seed=0)
    observation_spec = env.observation_spec()
    timestep = env.reset()
    assert timestep.first()
    check_observation(timestep.observation, observation_spec)
    for action in random_actions(STEPS):
        env.action_spec().validate(action)
        timestep = env.step(action)
        check_observation(timestep.observation, observation_spec)
        if timestep.first():
            continue
        assert np.isfinite(timestep.reward) and timestep.discount in (0.0, 1.0)
        terms = env.physics.terms  # the reward terms of Table 3, logged separately
        assert set(terms) == TERMS and all(np.isfinite(v) for v in terms.values())
        if timestep.last():  # next step resets
            assert env.physics.episodes and env.physics.episodes[0]["outcome"] != "running"


@pytest.mark.parametrize("name", tuple(ALL_TASKS))
def test_same_seed_gives_the_same_trajectory(name):
    actions = random_actions(STEPS, seed=1)
    etas_a, rewards_a = rollout(load(name, seed=3), actions)
    etas_b, rewards_b = rollout(load(name, seed=3), actions)
    np.testing.assert_array_equal(etas_a, etas_b)
    np.testing.assert_array_equal(rewards_a, rewards_b)


@pytest.mark.parametrize("name", tuple(ALL_TASKS))
def test_initial_state_is_randomised(name):
    first = [load(name, seed=seed) for seed in (0, 1)]
    for env in first:
        env.reset()
    eta = [env.physics.core.world.eta()[0] for env in first]
    assert not np.array_equal(eta[0], eta[1])


@pytest.mark.parametrize("name", tuple(ALL_TASKS))
def test_consecutive_observations_do_not_share_memory(name):
    env = load(name, seed=0)
    before = env.reset().observation
    after = env.step(np.zeros(2)).observation
    for key in before:
        assert not np.shares_memory(before[key], after[key]), key
        assert not np.shares_memory(after[key], env.physics.core.observation[key]), key


def test_time_limit_is_a_truncation_with_discount_one():
    env = load("open_ocean", seed=0, task_kwargs={"time_limit_s": 1.0})
    env.reset()
    steps = [env.step(np.array([0.0, 0.5])) for _ in range(10)]  # 1.0 s / 0.1 s
    assert all(t.mid() for t in steps[:-1])
    assert steps[-1].last() and steps[-1].discount == 1.0
    assert env.physics.episodes[0]["outcome"] == "timeout"
    assert env.step(np.zeros(2)).first() and env.physics.time() == 0.0


def test_each_reset_plays_the_next_scenario():
    env = load("open_ocean", seed=0, task_kwargs={"time_limit_s": 0.2})
    indices = []
    for _ in range(2):
        env.reset()
        indices.append(env.physics.core.scenarios[0].index)
    assert indices[0] != indices[1]


def test_unknown_task_error_lists_the_tasks():
    with pytest.raises(ValueError, match=r"^Task 'x' not found\. Available tasks: open_ocean, port, "):
        load("x")
    with pytest.raises(ValueError, match=r"unknown TaskConfig field\(s\) \['speed'\]\. Fields: colregs"):
        load("port", task_kwargs={"speed": 1.0})


def test_registry_refuses_duplicates_and_hands_out_copies():
    with pytest.raises(ValueError, match=r"Task 'port' is already registered\. Registered tasks: open_ocean"):
        register("port", task_config("port"))
    register("test_short_port", task_config("port", time_limit_s=5.0))
    try:
        assert "test_short_port" in ALL_TASKS  # a live view
        config = task_config("test_short_port")
        assert config.name == "test_short_port" and config.time_limit_s == 5.0
        assert config is not task_config("test_short_port") and config == task_config("test_short_port")
        assert config.reward is not task_config("test_short_port").reward
        assert dataclasses.replace(config, name="port") == task_config("port", time_limit_s=5.0)
    finally:
        unregister("test_short_port")


def test_a_registered_task_runs_from_the_cli(tmp_path, capsys):
    """A task added with register() is a valid --task of `simulate` (the CLI reads the one registry)."""
    import json

    from usv_mj.cli import main

    register("test_cli_port", task_config("port", time_limit_s=3.0))
    try:
        code = main(["simulate", "--task", "test_cli_port", "--episodes", "1", "--num-envs", "1", "--json",
                     "--out", str(tmp_path / "run")])
        assert code == 0
        report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
        assert report["episodes"] == 1
        config = json.loads((tmp_path / "run" / "config.json").read_text())
        assert config["task"] == "test_cli_port" and config["task_config"]["time_limit_s"] == 3.0
    finally:
        unregister("test_cli_port")
