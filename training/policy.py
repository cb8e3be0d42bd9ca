"""A trained agent as a controller: ``factory(env) -> controller(env) -> (B, 2)`` deterministic actions [δ, τ].

The checkpoint is the file ``usv-mj train`` writes (:mod:`training.checkpoint`). The controller reads the env's
observation (``env.observation`` of a :class:`usv_mj.tasks.core.MaritimeEnv`, what the deployment loop of
Algorithm 2 passes), converts it to the rsl-rl observation groups with the rsl-rl adapter's own conversion
(:meth:`usv_mj.envs.rsl_rl.RslRlVecEnv._to_tensordict`), and returns the actor's mean action, the deterministic
policy of paper §3.4.4, clipped to the action box [-1, 1].
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict

from training.checkpoint import load_actor, read_checkpoint
from training.models import AgentModel


class _Groups:
    """The two attributes :meth:`RslRlVecEnv._to_tensordict` reads (batch size, device), so that the controller
    converts an observation exactly as the rsl-rl adapter does during training."""

    def __init__(self, num_envs: int, device: torch.device):
        self.num_envs, self.device = num_envs, device


def observation_groups(env) -> TensorDict:
    """The rsl-rl observation groups (``ego``, ``task``, ``entities``, ...) of ``env.observation``, (B, ...)."""
    from usv_mj.envs.rsl_rl import RslRlVecEnv

    return RslRlVecEnv._to_tensordict(_Groups(env.num_envs, torch.device("cpu")), env.observation)


def actor_controller(actor: AgentModel) -> Callable:
    """``controller(env) -> (B, 2)``: the actor's mean action on ``env``'s observation (float64, in [-1, 1])."""
    if actor.is_recurrent:
        raise ValueError("policy controller: the checkpoint's actor is recurrent; running a GRU policy as a "
                         "controller (hidden state and r_(t-1) per episode) is not available yet")

    def controller(env) -> np.ndarray:
        was_training = actor.training
        actor.eval()
        with torch.inference_mode():
            mean = actor(observation_groups(env))
        actor.train(was_training)
        return np.clip(mean.to(torch.float64).numpy(), -1.0, 1.0)

    return controller


def policy_factory(path: str | Path) -> Callable:
    """The factory ``factory(env) -> controller`` of the checkpoint at ``path`` (checked now: one clear
    ``ValueError`` if it is missing or is not a ``usv-mj train`` checkpoint). Each call of the factory builds its own
    actor, so two envs never share state."""
    checkpoint = read_checkpoint(path)
    # One torch thread: the sims take the other cores. On this 2-core machine under load, 2 threads made a
    # batch-16 GGT decision about 10x slower (OpenMP threads competing with the simulation).
    torch.set_num_threads(1)

    def factory(env) -> Callable:
        return actor_controller(load_actor(checkpoint, observation_groups(env), path))

    return factory
