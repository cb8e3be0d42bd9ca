"""Tasks: scenario episodes as a batched core (:class:`MaritimeEnv`) and the one task registry.

The adapters over the core (dm_control, rsl-rl, Gymnasium) are in :mod:`usv_mj.envs`; ``usv_mj.envs.load(name)``
returns a dm_control environment of a registered task, like ``dm_control.suite.load``.
"""

from usv_mj.tasks.config import TaskConfig
from usv_mj.tasks.core import OUTCOMES, MaritimeEnv, StepResult
from usv_mj.tasks.registry import ALL_TASKS, register, task_config, unregister

__all__ = ["ALL_TASKS", "OUTCOMES", "MaritimeEnv", "StepResult", "TaskConfig", "register", "task_config", "unregister"]
