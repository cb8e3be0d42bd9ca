"""The Gymnasium adapter: a :class:`gymnasium.vector.VectorEnv` over the batched :class:`MaritimeEnv`.

Thin by design: spaces and info layout only; every reward, observation, termination and reset comes from the
core. Autoreset mode is ``SAME_STEP``: the core resets finished sims inside :meth:`step`, so the observation of
a done sim is already the first of its next episode, and its last one is in ``infos["final_obs"][i]`` (an object
array of per-env observation dicts, ``None`` elsewhere; mask ``infos["_final_obs"]``). ``infos["final_info"]``
holds the core's episode metrics of the sims that finished (masks ``_<key>``); ``infos["terms"]`` the reward
terms of every sim on every step.

Actions are clipped to the ``[-1, 1]^2`` box before the core (which refuses anything outside it), as a sampling
policy needs; ``infos["action_clipped"]`` (B,) marks the envs clipped on the step and :attr:`clipped_actions`
counts them since construction (:mod:`usv_mj.envs.actions`). A wrong shape or a NaN action raises.

Observations are a ``Dict`` of the core's groups (:mod:`usv_mj.tasks.observations`): float32 ``Box`` for
``ego``, ``task``, ``entities`` and ``z_dyn``, ``MultiBinary`` (int8) for ``entity_mask`` and ``adjacency``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from usv_mj.envs.actions import clip_actions
from usv_mj.scenarios import ScenarioSpec
from usv_mj.tasks.config import TaskConfig
from usv_mj.tasks.core import MaritimeEnv

BINARY_GROUPS = ("entity_mask", "adjacency")


class MaritimeVectorEnv(gymnasium.vector.VectorEnv):
    """B sims of one task as a Gymnasium vector env.

    Args:
      config: the task.
      num_envs: B.
      seed: seed of the core; ``reset(seed=s)`` rebuilds the core with seed ``s``.
      scenarios: fixed scenarios to replay (see :class:`MaritimeEnv`).
      record: keep episode records in ``core.records``.
      sim_ids: global sim indices (see :class:`MaritimeEnv`).
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, config: TaskConfig, num_envs: int = 1, seed: int = 0,
                 scenarios: Sequence[ScenarioSpec] | None = None, record: bool = False,
                 sim_ids: Sequence[int] | None = None):
        self._kwargs = dict(config=config, num_envs=num_envs, scenarios=scenarios, auto_reset=True, record=record,
                            sim_ids=sim_ids)
        self.core = MaritimeEnv(seed=seed, **self._kwargs)
        # The core starts its first episode when it is built; the first reset plays that one, so this env plays
        # the same episodes as the other adapters.
        self._unplayed = True
        self.num_envs = self.core.num_envs
        self.single_observation_space = spaces.Dict({
            k: spaces.MultiBinary(v.shape[1:]) if k in BINARY_GROUPS
            else spaces.Box(-np.inf, np.inf, v.shape[1:], np.float32)
            for k, v in self.core.observation.items()})
        self.single_action_space = spaces.Box(-1.0, 1.0, (2,), np.float64)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.clipped_actions = 0
        """Env steps whose action was clipped to the box, since construction."""

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start new episodes: all sims, or those of ``options["reset_mask"]`` (B,) bool.

        ``seed`` rebuilds the core with that seed (as if constructed with it), so the same seed replays the same
        episodes.
        """
        if seed is not None and (seed != self.core.seed or not self._unplayed):
            self.core, self._unplayed = MaritimeEnv(seed=int(seed), **self._kwargs), True
        mask = None if options is None else options.get("reset_mask")
        if not self._unplayed or mask is not None:
            self.core.reset(None if mask is None else np.flatnonzero(np.asarray(mask, bool)))
        self._unplayed = False
        return self._convert(self.core.observation), {}

    def step(self, actions: np.ndarray) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray,
                                                  dict[str, Any]]:
        self._unplayed = False
        actions, clipped = clip_actions("MaritimeVectorEnv.step", actions, self.num_envs)
        self.clipped_actions += int(clipped.sum())
        result = self.core.step(actions)
        every = np.ones(self.num_envs, bool)
        infos: dict[str, Any] = {"terms": dict(result.terms), "_terms": every, "action_clipped": clipped,
                                 "_action_clipped": every}
        if result.final_observation is not None:
            final = self._convert(result.final_observation)
            for episode in result.episodes:
                i = episode["env"]
                infos = self._add_info(infos, {"final_obs": {k: v[i] for k, v in final.items()},
                                               "final_info": episode}, i)
        return (self._convert(result.observation), result.reward.copy(), result.terminated.copy(),
                result.truncated.copy(), infos)

    @staticmethod
    def _convert(observation: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Fresh copies in the dtypes of the spaces."""
        return {k: v.astype(np.int8) if k in BINARY_GROUPS else v.copy() for k, v in observation.items()}
