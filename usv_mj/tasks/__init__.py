"""Tasks: scenario episodes as a batched core (:class:`MaritimeEnv`) and its adapters.

``load(name)`` returns a dm_control environment of a registered task, like ``dm_control.suite.load``.
"""

from usv_mj.tasks.config import TASK_NAMES, TaskConfig, task_config
from usv_mj.tasks.core import OUTCOMES, MaritimeEnv, StepResult

__all__ = ["OUTCOMES", "TASK_NAMES", "MaritimeEnv", "StepResult", "TaskConfig", "task_config"]
