"""Tasks: scenario episodes as a batched core (:class:`MaritimeEnv`) and its adapters.

``load(name)`` returns a dm_control environment of a registered task, like ``dm_control.suite.load``.
"""

from usv_mj.tasks.config import TASK_NAMES, TaskConfig, task_config
from usv_mj.tasks.core import OUTCOMES, MaritimeEnv, StepResult
from usv_mj.tasks.registry import ALL_TASKS, get_config, load, register

__all__ = [
    "ALL_TASKS", "OUTCOMES", "TASK_NAMES", "MaritimeEnv", "StepResult", "TaskConfig", "get_config", "load", "register",
    "task_config",
]
