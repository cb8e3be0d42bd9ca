"""The dm_control adapter: a real :class:`dm_control.rl.control.Environment` over a one-sim :class:`MaritimeEnv`.

No reward, observation or termination logic lives here; everything comes from the batched core (B = 1,
``auto_reset=False``: dm_control resets through :meth:`control.Environment.reset`).

* :class:`MaritimePhysics` is the small Physics-like object ``control.Environment`` needs: ``timestep()``
  (one 0.1 s control step; the physics sub-steps happen inside the core), ``step(1)``, ``reset_context()``,
  ``time()`` and a settable ``legacy_step``.
* :class:`MaritimeTask` maps the dm_control task hooks onto the core: ``initialize_episode`` resets it,
  ``before_step`` hands it the action (clipped to the action spec's box and counted in
  :attr:`MaritimePhysics.clipped_actions`, :mod:`usv_mj.envs.actions`), ``get_termination`` returns discount 0.0
  on a terminal state and 1.0 on the core's time-limit truncation, ``get_observation`` returns the observation
  groups of sim 0 as float64.

Usually built through :func:`load`.
"""

from __future__ import annotations

import collections
import contextlib
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
from dm_control.rl import control
from dm_env import specs

from usv_mj.envs.actions import clip_actions
from usv_mj.scenarios import ScenarioSpec
from usv_mj.tasks.config import TaskConfig
from usv_mj.tasks.registry import task_config
from usv_mj.tasks.core import MaritimeEnv, StepResult


class MaritimePhysics:
    """The Physics-like view of a one-sim :class:`MaritimeEnv` that ``control.Environment`` drives.

    Args:
      config: the task.
      seed: seed of the core (scenarios, randomisation, sensors, traffic).
      scenarios: fixed scenarios to replay (see :class:`MaritimeEnv`).
      record: keep episode records in ``core.records``.
      sim_id: the global sim index; this env plays exactly what sim ``sim_id`` of a batched core plays.
    """

    legacy_step: bool = True
    """Set by ``control.Environment``; meaningless here (the core always steps from the current state)."""

    def __init__(self, config: TaskConfig, seed: int = 0, scenarios: Sequence[ScenarioSpec] | None = None,
                 record: bool = False, sim_id: int = 0):
        self.core = MaritimeEnv(config, num_envs=1, seed=seed, scenarios=scenarios, auto_reset=False,
                                record=record, sim_ids=[sim_id])
        self._action = np.zeros((1, 2))
        self.clipped_actions = 0
        """Steps whose action was clipped to [-1, 1], since construction."""
        self.result: StepResult | None = None
        """The core's result of the last step (None right after a reset)."""
        # The core starts its first episode when it is built; the first reset plays that one, so a dm_control env
        # plays the same episodes as the batched adapters (which never call reset before their first step).
        self._unplayed = True

    def timestep(self) -> float:
        """One control step (s)."""
        return float(self.core.dt)

    def time(self) -> float:
        """Time since the episode started (s)."""
        return float(self.core.world.time[0])

    def set_action(self, action: np.ndarray) -> None:
        """The ego action [δ, τ] (2,) for the next :meth:`step`, clipped to [-1, 1] (and counted)."""
        action = np.asarray(action, dtype=float)
        if action.shape != (2,):
            raise ValueError(f"MaritimePhysics.set_action: action must have shape (2,), got {action.shape}")
        self._action, clipped = clip_actions("MaritimePhysics.set_action", action[None], 1)
        self.clipped_actions += int(clipped[0])

    def step(self, n_sub_steps: int = 1) -> None:
        """Advance one control step (the only step size: ``control.Environment`` must use ``n_sub_steps=1``)."""
        if n_sub_steps != 1:
            raise ValueError(f"MaritimePhysics.step: n_sub_steps = {n_sub_steps!r}, expected 1 (one {self.timestep()}"
                             " s control step; the physics sub-steps happen inside the core). Leave control_timestep"
                             " and n_sub_steps of control.Environment unset.")
        self.result = self.core.step(self._action)

    def reset(self) -> None:
        """Start a new episode (the first call plays the episode the core started when it was built)."""
        if not self._unplayed:
            self.core.reset()
        self._unplayed = False
        self.result = None

    @contextlib.contextmanager
    def reset_context(self) -> Iterator[MaritimePhysics]:
        """What ``control.Environment.reset`` wraps ``initialize_episode`` in; nothing to recompute here."""
        yield self

    @property
    def terms(self) -> dict[str, float]:
        """The reward terms of the last step (Table 3), each logged separately; empty after a reset."""
        return {} if self.result is None else {k: float(v[0]) for k, v in self.result.terms.items()}

    @property
    def episodes(self) -> list[dict]:
        """Metrics of the episode that ended on the last step (empty list if it goes on)."""
        return [] if self.result is None else self.result.episodes


class MaritimeTask(control.Task):
    """The dm_control task hooks over :class:`MaritimePhysics`; all logic is the core's."""

    def initialize_episode(self, physics: MaritimePhysics) -> None:
        physics.reset()

    def before_step(self, action: np.ndarray, physics: MaritimePhysics) -> None:
        physics.set_action(action)

    def action_spec(self, physics: MaritimePhysics) -> specs.BoundedArray:
        return specs.BoundedArray((2,), float, [-1.0, -1.0], [1.0, 1.0], name="delta_tau")

    def get_observation(self, physics: MaritimePhysics) -> collections.OrderedDict[str, np.ndarray]:
        # Fresh float64 copies: consecutive observations never share memory with each other or the core.
        observation = physics.core.observation
        return collections.OrderedDict((k, np.array(v[0], dtype=np.float64)) for k, v in observation.items())

    def get_reward(self, physics: MaritimePhysics) -> float:
        return float(physics.result.reward[0])

    def get_termination(self, physics: MaritimePhysics) -> float | None:
        result = physics.result
        if result is None:
            return None
        if result.terminated[0]:
            return 0.0
        # The core's time limit is a truncation, not a terminal state: the episode ends with discount 1.0.
        return 1.0 if result.truncated[0] else None


def make_environment(config: TaskConfig, seed: int = 0, scenarios: Sequence[ScenarioSpec] | None = None,
                     record: bool = False, sim_id: int = 0, **environment_kwargs: Any) -> control.Environment:
    """A dm_control environment of ``config`` (``environment_kwargs`` go to ``control.Environment``)."""
    physics = MaritimePhysics(config, seed=seed, scenarios=scenarios, record=record, sim_id=sim_id)
    return control.Environment(physics, MaritimeTask(), **environment_kwargs)


_CORE_KWARGS = ("scenarios", "record", "sim_id")
"""``task_kwargs`` keys of :func:`load` that go to the core rather than override a :class:`TaskConfig` field."""


def load(name: str, seed: int = 0, task_kwargs: dict[str, Any] | None = None,
         environment_kwargs: dict[str, Any] | None = None) -> control.Environment:
    """A dm_control environment of the registered task ``name`` (``dm_control.suite.load`` style).

    Args:
      name: a registered task (:data:`usv_mj.tasks.ALL_TASKS`).
      seed: seed of the scenarios, the domain randomisation, the sensors and the traffic.
      task_kwargs: :class:`TaskConfig` field overrides (e.g. ``time_limit_s``), plus optionally ``scenarios``
        (fixed scenarios to replay), ``record`` and ``sim_id`` for the core.
      environment_kwargs: keyword arguments of ``control.Environment`` (e.g. ``time_limit``,
        ``flat_observation``).
    """
    overrides = dict(task_kwargs or {})
    core_kwargs = {k: overrides.pop(k) for k in _CORE_KWARGS if k in overrides}
    config = task_config(name, **overrides)
    return make_environment(config, seed=seed, **core_kwargs, **(environment_kwargs or {}))
