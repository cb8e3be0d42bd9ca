"""The three adapters over the one core: identical trajectories, rsl-rl's contract and runner, Gymnasium's autoreset."""

import numpy as np
import pytest
import torch
from rsl_rl.env import VecEnv
from rsl_rl.runners import OnPolicyRunner

from usv_mj.envs import MaritimeVectorEnv, RslRlVecEnv
from usv_mj.envs.rsl_rl import OBS_GROUPS, STRUCTURED_GROUPS
from usv_mj.scenarios import generate
from usv_mj.envs import load
from usv_mj.tasks import task_config

TASK = "open_ocean"
SEED = 5
STEPS = 50


def scripted_actions(steps: int) -> np.ndarray:
    """[δ, τ] on a 1/16 grid: exactly representable in float32, so rsl-rl's float32 actions are the same numbers."""
    t = np.arange(steps)
    return np.stack([np.round(16 * np.sin(0.3 * t)) / 16, np.round(16 * (0.5 + 0.5 * np.cos(0.1 * t))) / 16], 1)


def test_one_scenario_through_all_three_adapters_is_identical():
    """dm_control (B = 1), rsl-rl and Gymnasium (B = 2, sim 0 compared) replay one fixed scenario bit for bit."""
    config = task_config(TASK)
    scenarios = [generate(config.distribution, 0, 0)]
    dm = load(TASK, seed=SEED, task_kwargs={"scenarios": scenarios})
    rsl = RslRlVecEnv(config, num_envs=2, seed=SEED, scenarios=scenarios)
    gym = MaritimeVectorEnv(config, num_envs=2, seed=SEED, scenarios=scenarios)
    dm_observation = dm.reset().observation
    gym_observation, _ = gym.reset()
    for key, value in dm_observation.items():
        np.testing.assert_array_equal(value, gym_observation[key][0])
        np.testing.assert_array_equal(value, rsl.get_observations()[key][0].numpy())
    eta = {"dm": [], "rsl": [], "gym": []}
    reward = {"dm": [], "rsl": [], "gym": []}
    for action in scripted_actions(STEPS):
        batch = np.stack([action, -action])  # sim 1 does something else
        timestep = dm.step(action)
        assert timestep.mid(), "the comparison assumes the episode runs on"
        rsl_observation, rsl_reward, _, _ = rsl.step(torch.tensor(batch, dtype=torch.float32))
        gym_observation, gym_reward, *_ = gym.step(batch)
        reward["dm"].append(timestep.reward)
        reward["rsl"].append(rsl_reward[0].item())
        reward["gym"].append(gym_reward[0])
        for name, env in (("dm", dm.physics), ("rsl", rsl), ("gym", gym)):
            eta[name].append(env.core.world.eta()[0].copy())
        for key, value in timestep.observation.items():
            np.testing.assert_array_equal(value, gym_observation[key][0])
            np.testing.assert_array_equal(value, rsl_observation[key][0].numpy())
    np.testing.assert_array_equal(eta["dm"], eta["rsl"])
    np.testing.assert_array_equal(eta["dm"], eta["gym"])
    np.testing.assert_array_equal(reward["dm"], reward["gym"])
    np.testing.assert_array_equal(np.float32(reward["dm"]), np.float32(reward["rsl"]))  # rsl-rl rewards are float32


def test_rsl_rl_vec_env_contract_time_outs_and_reset_inside_step():
    env = RslRlVecEnv(task_config(TASK, time_limit_s=2.0), num_envs=2, seed=0)
    assert isinstance(env, VecEnv) and isinstance(env.cfg, dict)
    assert (env.num_envs, env.num_actions, env.max_episode_length) == (2, 2, 20)
    obs = env.get_observations()
    assert obs.batch_size == torch.Size([2]) and set(obs.keys()) == {"policy", *STRUCTURED_GROUPS}
    assert obs["policy"].dtype == torch.float32 and obs["adjacency"].dtype == torch.bool
    n = obs["entity_mask"].shape[1]
    assert obs["policy"].shape == (2, 9 + 6 + 8 + n * 16 + n + n * n)
    for step in range(1, 25):
        obs, rewards, dones, extras = env.step(torch.full((2, 2), 0.25))
        assert rewards.shape == dones.shape == extras["time_outs"].shape == (2,) and rewards.dtype == torch.float32
        if extras["time_outs"].any():
            break
    assert step == 20  # 2.0 s / 0.1 s
    time_outs = extras["time_outs"].numpy()
    assert (dones.numpy()[time_outs] == 1).all()
    # rsl-rl does not call reset: the sims were reset inside step, and obs is already their next episode's first.
    assert (env.core.world.time[time_outs] == 0.0).all() and (env.episode_length_buf[time_outs] == 0).all()
    np.testing.assert_array_equal(obs["ego"].numpy(), env.core.observation["ego"])
    assert {"Episode_Reward/progress", "Episode_Reward/safety", "Episode_Reward/colregs", "Episode_Reward/smooth",
            "Episode/success", "Episode/time_s"} <= set(extras["log"])
    assert extras["log"]["Episode/time_s"] == pytest.approx(2.0)


def test_gymnasium_same_step_autoreset_puts_the_final_observation_in_infos():
    env = MaritimeVectorEnv(task_config(TASK, time_limit_s=1.0), num_envs=2, seed=0)
    assert env.metadata["autoreset_mode"].value == "SameStep"
    observation, infos = env.reset(seed=3)
    assert env.observation_space.contains(observation) and infos == {}
    np.testing.assert_array_equal(env.reset(seed=3)[0]["task"], observation["task"])  # reset(seed) replays
    for _ in range(10):
        observation, rewards, terminations, truncations, infos = env.step(np.full((2, 2), 0.5))
        assert set(infos["terms"]) == {"progress", "safety", "colregs", "smooth"}
        if truncations.any() or terminations.any():
            break
    assert truncations.all() and infos["_final_obs"].all()
    assert list(infos["final_info"]["outcome"]) == ["timeout", "timeout"]
    for i in range(2):
        final = infos["final_obs"][i]
        assert env.single_observation_space.contains(final)
        assert not np.array_equal(final["task"], observation["task"][i])  # the next episode started
    assert env.observation_space.contains(observation) and (env.core.world.time == 0.0).all()


def test_on_policy_runner_learns_two_iterations(tmp_path):
    """Our VecEnv with rsl-rl 5.5.1's OnPolicyRunner and a small MLP config in the 5.x shape (catches drift)."""
    env = RslRlVecEnv(task_config(TASK, time_limit_s=0.8), num_envs=4, seed=0)
    train_cfg = {
        "num_steps_per_env": 8,
        "save_interval": 50,
        "obs_groups": {k: list(v) for k, v in OBS_GROUPS.items()},
        "actor": {"class_name": "MLPModel", "hidden_dims": [32, 32], "activation": "elu", "obs_normalization": True,
                  "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": 0.5}},
        "critic": {"class_name": "MLPModel", "hidden_dims": [32, 32], "activation": "elu", "obs_normalization": True},
        "algorithm": {"class_name": "PPO", "num_learning_epochs": 2, "num_mini_batches": 2, "learning_rate": 1e-3,
                      "gamma": 0.99, "lam": 0.95, "clip_param": 0.2, "entropy_coef": 0.01, "desired_kl": 0.01,
                      "schedule": "adaptive", "max_grad_norm": 1.0},
        "logger": "tensorboard",
    }
    runner = OnPolicyRunner(env, train_cfg, log_dir=str(tmp_path), device="cpu")
    runner.learn(num_learning_iterations=2)
    assert runner.current_learning_iteration == 1
    assert (tmp_path / "model_1.pt").exists()
    policy = runner.get_inference_policy()
    assert policy(env.get_observations()).shape == (4, 2)


def test_core_refuses_what_the_adapters_clip_and_count():
    """MaritimeEnv (the physics API) refuses actions outside [-1, 1] or of another shape; the RL adapters clip
    them, count each clipped env, and then step exactly as the core does with the clipped action."""
    config = task_config(TASK)
    scenarios = [generate(config.distribution, 0, 0)] * 2
    gym = MaritimeVectorEnv(config, num_envs=2, seed=SEED, scenarios=scenarios)
    rsl = RslRlVecEnv(config, num_envs=2, seed=SEED, scenarios=scenarios)
    dm = load(TASK, seed=SEED, task_kwargs={"scenarios": scenarios[:1]})
    gym.reset()
    dm.reset()
    core = gym.core
    with pytest.raises(ValueError, match=r"MaritimeEnv.step: action\[1, 0\] = 1e\+09 is outside \[-1, 1\]"):
        core.step(np.array([[0.0, 0.5], [1e9, 0.5]]))
    with pytest.raises(ValueError, match=r"MaritimeEnv.step: action must have shape \(B, 2\) = \(2, 2\), got \(2,\)"):
        core.step(np.array([0.0, 0.5]))
    with pytest.raises(ValueError, match=r"MaritimeVectorEnv.step: actions must have shape \(B, 2\) = \(2, 2\)"):
        gym.step(np.zeros(2))
    with pytest.raises(ValueError, match=r"RslRlVecEnv.step: the action of env 0 is NaN"):
        rsl.step(torch.tensor([[np.nan, 0.0], [0.0, 0.0]]))
    assert core.world.time.max() == 0.0  # nothing stepped

    wild = np.array([[3.0, 0.5], [0.25, 0.5]])
    _, _, _, _, infos = gym.step(wild)
    np.testing.assert_array_equal(infos["action_clipped"], [True, False])
    assert gym.clipped_actions == 1
    _, _, _, extras = rsl.step(torch.tensor(wild))
    assert extras["action_clipped"].tolist() == [True, False] and extras["log"]["Actions/clipped_fraction"] == 0.5
    np.testing.assert_array_equal(gym.core.world.eta(), rsl.core.world.eta())  # both stepped clip(wild)
    clipped = MaritimeVectorEnv(config, num_envs=2, seed=SEED, scenarios=scenarios)
    clipped.reset()
    clipped.step(np.clip(wild, -1.0, 1.0))
    np.testing.assert_array_equal(clipped.core.world.eta(), gym.core.world.eta())
    dm.step(np.array([-7.0, 0.5]))
    assert dm.physics.clipped_actions == 1
    reference = load(TASK, seed=SEED, task_kwargs={"scenarios": scenarios[:1]})
    reference.reset()
    reference.step(np.array([-1.0, 0.5]))
    assert reference.physics.clipped_actions == 0
    np.testing.assert_array_equal(dm.physics.core.world.eta(), reference.physics.core.world.eta())
