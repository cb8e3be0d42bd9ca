"""The task registry and :func:`load`, like ``dm_control.suite``: one name, one :class:`TaskConfig`.

Every task of :data:`usv_mj.tasks.TASK_NAMES` is registered at import. :func:`register` refuses a name that is
already taken, :func:`get_config` hands out copies (so no caller can change a registered task for the others)
and :func:`load` builds a dm_control environment (:mod:`usv_mj.tasks.dm_control_env`)::

    from usv_mj.tasks import load
    env = load("port", seed=3, task_kwargs={"time_limit_s": 60.0})
    timestep = env.reset()
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import KeysView
from typing import Any

from dm_control.rl import control

from usv_mj.tasks.config import TASK_NAMES, TaskConfig, task_config
from usv_mj.tasks.dm_control_env import make_environment

_REGISTRY: dict[str, TaskConfig] = {}

ALL_TASKS: KeysView[str] = _REGISTRY.keys()
"""Names of the registered tasks (a live, read-only view: tasks registered later appear in it)."""

_CORE_KWARGS = ("scenarios", "record", "sim_id")
"""``task_kwargs`` keys that go to the core rather than override a :class:`TaskConfig` field."""


def register(name: str, config: TaskConfig) -> None:
    """Register ``config`` as task ``name`` (its ``name`` field becomes ``name``); a taken name is an error."""
    if not isinstance(config, TaskConfig):
        raise TypeError(f"register({name!r}, ...): expected a TaskConfig, got {type(config).__name__}")
    if name in _REGISTRY:
        raise ValueError(f"Task {name!r} is already registered. Registered tasks: {', '.join(ALL_TASKS)}. "
                         f"Pick another name, or build the variant with get_config({name!r}, **overrides).")
    _REGISTRY[name] = copy.deepcopy(config if config.name == name else config.replace(name=name))


def get_config(name: str, **overrides: Any) -> TaskConfig:
    """A copy of the config of task ``name``, with optional :class:`TaskConfig` field overrides."""
    if name not in _REGISTRY:
        raise ValueError(f"Task {name!r} not found. Available tasks: {', '.join(ALL_TASKS)}")
    fields = {f.name for f in dataclasses.fields(TaskConfig)} - {"name"}
    unknown = sorted(set(overrides) - fields)
    if unknown:
        raise ValueError(f"Task {name!r}: unknown TaskConfig field(s) {unknown}. Fields: {', '.join(sorted(fields))}; "
                         f"task_kwargs of load() may also hold {', '.join(_CORE_KWARGS)}.")
    config = copy.deepcopy(_REGISTRY[name])
    return config.replace(**overrides) if overrides else config


def load(name: str, seed: int = 0, task_kwargs: dict[str, Any] | None = None,
         environment_kwargs: dict[str, Any] | None = None) -> control.Environment:
    """A dm_control environment of the registered task ``name`` (``dm_control.suite.load`` style).

    Args:
      name: a registered task (:data:`ALL_TASKS`).
      seed: seed of the scenarios, the domain randomisation, the sensors and the traffic.
      task_kwargs: :class:`TaskConfig` field overrides (e.g. ``time_limit_s``), plus optionally ``scenarios``
        (fixed scenarios to replay), ``record`` and ``sim_id`` for the core.
      environment_kwargs: keyword arguments of ``control.Environment`` (e.g. ``time_limit``,
        ``flat_observation``).
    """
    overrides = dict(task_kwargs or {})
    core_kwargs = {k: overrides.pop(k) for k in _CORE_KWARGS if k in overrides}
    config = get_config(name, **overrides)
    return make_environment(config, seed=seed, **core_kwargs, **(environment_kwargs or {}))


for _name in TASK_NAMES:
    register(_name, task_config(_name))
