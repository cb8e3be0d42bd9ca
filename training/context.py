"""r_{t-1} as an observation group, for the GRU context of RL² (paper §3.5.3: z_fused, z_dyn, a_{t-1}, r_{t-1}).

The core's observation carries a_{t-1} (the last two ``ego`` features) but no reward, and rsl-rl passes models
observations only. :class:`PreviousRewardEnv` wraps any rsl-rl ``VecEnv`` and adds the group ``previous_reward``
(B, 1) float32: the reward of the step that produced the observation, 0 at the first observation of an episode
(or, with ``carry_across_episodes``, the last reward of the previous episode: RL² trials of one task, where the
model's hidden state is kept too, :attr:`training.models.AgentModel.carry_context`). Everything else passes
through unchanged.
"""

from __future__ import annotations

import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from training.model_config import PREVIOUS_REWARD_GROUP


class PreviousRewardEnv(VecEnv):
    """``env`` with the ``previous_reward`` group (module docstring).

    Args:
        env: The wrapped rsl-rl env (e.g. :class:`usv_mj.envs.RslRlVecEnv`); reachable as :attr:`env`.
        carry_across_episodes: Keep r_{t-1} at episode starts instead of zeroing it.
    """

    def __init__(self, env: VecEnv, carry_across_episodes: bool = False):
        self.env = env
        self.carry_across_episodes = carry_across_episodes
        self.num_envs, self.num_actions = env.num_envs, env.num_actions
        self.max_episode_length, self.device, self.cfg = env.max_episode_length, env.device, env.cfg
        self.previous_reward = torch.zeros(env.num_envs, 1, device=env.device)
        """r_{t-1} of every env, (B, 1)."""

    @property
    def episode_length_buf(self) -> torch.Tensor:
        return self.env.episode_length_buf

    @episode_length_buf.setter
    def episode_length_buf(self, value: torch.Tensor) -> None:  # rsl-rl's learn(init_at_random_ep_len=True)
        self.env.episode_length_buf = value

    def __getattr__(self, name: str):
        """Anything else (``core``, ``clipped_actions``, ...) from the wrapped env."""
        if name == "env":  # not yet set: during unpickling
            raise AttributeError(name)
        return getattr(self.env, name)

    def get_observations(self) -> TensorDict:
        return self._with_reward(self.env.get_observations())

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        obs, rewards, dones, extras = self.env.step(actions)
        self.previous_reward = rewards.detach().reshape(-1, 1).to(torch.float32).clone()
        if not self.carry_across_episodes:
            self.previous_reward[dones.reshape(-1).bool()] = 0.0
        return self._with_reward(obs), rewards, dones, extras

    def _with_reward(self, obs: TensorDict) -> TensorDict:
        out = obs.copy()  # shallow: the wrapped env's own TensorDict stays as it was
        out[PREVIOUS_REWARD_GROUP] = self.previous_reward.clone()
        return out
