"""The adapters over the one core, :class:`usv_mj.tasks.MaritimeEnv`; none has logic of its own.

* :func:`~usv_mj.envs.dm_control.load`: a dm_control ``Environment`` (B = 1) of a registered task.
* :class:`~usv_mj.envs.rsl_rl.RslRlVecEnv`: rsl-rl 5.5.1 ``VecEnv`` (torch tensors, TensorDict observation groups).
* :class:`~usv_mj.envs.gymnasium.MaritimeVectorEnv`: Gymnasium ``VectorEnv`` (numpy, ``SAME_STEP`` autoreset).

The RL adapters clip a policy's actions to [-1, 1] and count the clips (:mod:`usv_mj.envs.actions`); the physics
API underneath (:class:`~usv_mj.tasks.MaritimeEnv`, :class:`~usv_mj.sim.world.World`) refuses actions outside
it.

Imported lazily, so ``import usv_mj.envs`` pulls in neither torch, gymnasium nor dm_control.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {"load": "usv_mj.envs.dm_control", "RslRlVecEnv": "usv_mj.envs.rsl_rl", "MaritimeVectorEnv": "usv_mj.envs.gymnasium"}

__all__ = list(_LAZY)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'usv_mj.envs' has no attribute {name!r}; available: {', '.join(_LAZY)}")
