"""Batched adapters over the one core, :class:`usv_mj.tasks.MaritimeEnv` (the dm_control one is ``usv_mj.tasks.load``).

* :class:`~usv_mj.envs.rsl_rl.RslRlVecEnv`: rsl-rl 5.5.1 ``VecEnv`` (torch tensors, TensorDict observation groups).
* :class:`~usv_mj.envs.gymnasium.MaritimeVectorEnv`: Gymnasium ``VectorEnv`` (numpy, ``SAME_STEP`` autoreset).

Imported lazily, so ``import usv_mj.envs`` pulls in neither torch nor gymnasium.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {"RslRlVecEnv": "usv_mj.envs.rsl_rl", "MaritimeVectorEnv": "usv_mj.envs.gymnasium"}

__all__ = list(_LAZY)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'usv_mj.envs' has no attribute {name!r}; available: {', '.join(_LAZY)}")
