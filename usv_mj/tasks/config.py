"""Task configuration: one :class:`TaskConfig` per task, and the built-in tasks (the registry holds them)."""

from __future__ import annotations

import dataclasses

from usv_mj.colregs import ColregsConfig
from usv_mj.sim.model import PhysicsConfig
from usv_mj.sim.randomization import RandomizationConfig
from usv_mj.tasks.rewards import RewardConfig
from usv_mj.tasks.trg import TRGConfig
from usv_mj.validation import check_range


@dataclasses.dataclass(frozen=True)
class TaskConfig:
    """One task: where its scenarios come from and how an episode is scored and ended."""

    name: str
    distribution: str
    """Scenario distribution (:data:`usv_mj.scenarios.DISTRIBUTIONS`)."""
    max_traffic: int = 12
    """Traffic vessel slots per sim; a scenario with more keeps its first ``max_traffic`` vessels."""
    max_obstacles: int = 10
    """Static-obstacle entity slots in the observation and the TRG: the nearest circles and polygon points."""
    time_limit_s: float = 400.0
    """Episodes end (truncated) after this long (s)."""
    waypoint_radius_m: float = 40.0
    """A waypoint counts as reached within this distance (m); the last one is the goal."""
    perception_range_m: float = 1000.0
    """Vessels beyond this range (m) are not observed."""
    obstacle_range_m: float = 300.0
    """Static obstacles whose surface is farther than this (m) are not observed."""
    observe_truth: bool = False
    """Observe the true state instead of the noisy, delayed sensor reading (for debugging and oracles)."""
    reward: RewardConfig = dataclasses.field(default_factory=RewardConfig)
    trg: TRGConfig = dataclasses.field(default_factory=TRGConfig)
    colregs: ColregsConfig = dataclasses.field(default_factory=ColregsConfig)
    physics: PhysicsConfig = dataclasses.field(default_factory=lambda: PhysicsConfig(timestep=0.05, contacts=False))
    """Tasks step physics at 0.05 s (2 sub-steps per decision): the second-order sub-step keeps the position error
    against an exact integration at about 1 cm over 120 s there (docs/physics.md), and it halves the cost of
    stepping 13 vessels; contacts are off because the task detects collisions itself."""
    randomization: RandomizationConfig = dataclasses.field(default_factory=RandomizationConfig)

    def __post_init__(self) -> None:
        check_range("TaskConfig", "max_traffic", self.max_traffic, 1, 64, integer=True)
        check_range("TaskConfig", "max_obstacles", self.max_obstacles, 0, 64, integer=True)
        for name, unit in (("time_limit_s", "s"), ("waypoint_radius_m", "m"), ("perception_range_m", "m"),
                           ("obstacle_range_m", "m")):
            check_range("TaskConfig", name, getattr(self, name), 0, 1e6, low_open=True, high_open=True, unit=unit)

    def replace(self, **changes) -> TaskConfig:
        return dataclasses.replace(self, **changes)


BUILTIN_TASKS = (
    TaskConfig("open_ocean", "fleet_a"),
    TaskConfig("port", "fleet_b"),
    TaskConfig("adversarial", "fleet_c"),
    TaskConfig("heavy", "task_heavy", waypoint_radius_m=10.0, time_limit_s=400.0),
    TaskConfig("all_aggressive", "task_all_aggressive"),
    TaskConfig("edge_case", "edge_cases"),
    TaskConfig("edge_case_pursuit", "edge_cases_pursuit"),
    TaskConfig("mixed", "mixed"),
    TaskConfig("crossing", "crossing", max_traffic=2),
)
"""The tasks :mod:`usv_mj.tasks.registry` registers at import (Table 4's fleets, the held-out tasks, the suites)."""
