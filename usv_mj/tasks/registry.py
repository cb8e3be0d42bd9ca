"""The one task registry, like ``dm_control.suite``: one name, one :class:`TaskConfig`.

Every task of :data:`~usv_mj.tasks.config.BUILTIN_TASKS` is registered at import. :func:`register` refuses a name
that is already taken, :func:`task_config` hands out copies (so no caller can change a registered task for the
others) and every entry point (``simulate``, ``evaluate``, the adapters, the benches) looks tasks up here, so a
task added with :func:`register` runs everywhere::

    from usv_mj.tasks import register, task_config
    register("short_port", task_config("port", time_limit_s=60.0))

The dm_control environment of a task is :func:`usv_mj.envs.load`.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import KeysView
from typing import Any

from usv_mj.tasks.config import BUILTIN_TASKS, TaskConfig

_REGISTRY: dict[str, TaskConfig] = {}

ALL_TASKS: KeysView[str] = _REGISTRY.keys()
"""Names of the registered tasks (a live, read-only view: tasks registered later appear in it)."""


def register(name: str, config: TaskConfig) -> None:
    """Register ``config`` as task ``name`` (its ``name`` field becomes ``name``); a taken name is an error."""
    if not isinstance(config, TaskConfig):
        raise TypeError(f"register({name!r}, ...): expected a TaskConfig, got {type(config).__name__}")
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"register({name!r}, ...): a task name must be an identifier (letters, digits, '_')")
    if name in _REGISTRY:
        raise ValueError(f"Task {name!r} is already registered. Registered tasks: {', '.join(ALL_TASKS)}. "
                         f"Pick another name, or build the variant with task_config({name!r}, **overrides).")
    _REGISTRY[name] = copy.deepcopy(config if config.name == name else config.replace(name=name))


def unregister(name: str) -> None:
    """Remove task ``name`` (for tests and notebooks that register temporary variants)."""
    if name not in _REGISTRY:
        raise ValueError(f"Task {name!r} not found. Available tasks: {', '.join(ALL_TASKS)}")
    del _REGISTRY[name]


def task_config(name: str, **overrides: Any) -> TaskConfig:
    """A copy of the config of task ``name``, with optional :class:`TaskConfig` field overrides."""
    if name not in _REGISTRY:
        raise ValueError(f"Task {name!r} not found. Available tasks: {', '.join(ALL_TASKS)}")
    fields = {f.name for f in dataclasses.fields(TaskConfig)} - {"name"}
    unknown = sorted(set(overrides) - fields)
    if unknown:
        raise ValueError(f"Task {name!r}: unknown TaskConfig field(s) {unknown}. Fields: {', '.join(sorted(fields))}")
    config = copy.deepcopy(_REGISTRY[name])
    return config.replace(**overrides) if overrides else config


for _config in BUILTIN_TASKS:
    register(_config.name, _config)
