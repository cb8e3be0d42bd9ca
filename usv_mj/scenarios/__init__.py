"""Sea-Sense scenarios (paper §5.1, Table 4, Algorithm 5): specs, distributions and the generator.

* :mod:`~usv_mj.scenarios.spec`: :class:`ScenarioSpec` and its parts (:class:`MapSpec`, :class:`EgoSpec`,
  :class:`TrafficSpec`), frozen, validated, saved and loaded as JSON.
* :mod:`~usv_mj.scenarios.events`: edge-case event descriptors (sudden swerve, ghost vessel, current surge,
  sensor dropout) that the task layer interprets.
* :mod:`~usv_mj.scenarios.distributions`: the Table 4 samplers, our per-tier rules and the registry
  :data:`DISTRIBUTIONS` (``mixed``, ``fleet_a``, ``fleet_b``, ``fleet_c``, ``task_heavy``, ``task_all_aggressive``,
  ``crossing``, ``edge_cases``).
* :mod:`~usv_mj.scenarios.generator`: :func:`generate` ``(distribution, index, seed) -> ScenarioSpec``, a pure
  function; :mod:`~usv_mj.scenarios.coastline` (maps), :mod:`~usv_mj.scenarios.placement` (traffic by intercept
  and back-propagation, sanity check), :mod:`~usv_mj.scenarios.edge_cases`, :mod:`~usv_mj.scenarios.raster`
  (the planning grid, exact and fast for polygons and coastlines).
* :mod:`~usv_mj.scenarios.plot`: top-down PNG (``usv-mj scenarios show``); the CLI is :mod:`usv_mj.cli.scenarios`.

Example::

    from usv_mj.scenarios import generate, ScenarioSpec
    spec = generate("mixed", index=7, seed=0)
    spec.save("scenario.json")
    assert ScenarioSpec.load("scenario.json") == spec == generate("mixed", 7, 0)
"""

from usv_mj.scenarios.distributions import (
    DISTRIBUTIONS,
    EDGE_CASE_KINDS,
    TIER_DEFAULTS,
    DistributionConfig,
    TierConfig,
    get_distribution,
    register_distribution,
)
from usv_mj.scenarios.events import (
    EVENT_KINDS,
    CurrentSurge,
    Event,
    GhostVessel,
    SensorDropout,
    SuddenSwerve,
    event_from_dict,
    event_to_dict,
)
from usv_mj.scenarios.generator import GenerationStats, describe, generate, generate_with_stats, scenario_rng
from usv_mj.scenarios.spec import (
    BEHAVIOURS,
    ENCOUNTER_TYPES,
    EgoSpec,
    MapSpec,
    ScenarioSpec,
    TrafficSpec,
    load_scenario,
)

__all__ = [
    "BEHAVIOURS",
    "DISTRIBUTIONS",
    "EDGE_CASE_KINDS",
    "ENCOUNTER_TYPES",
    "EVENT_KINDS",
    "TIER_DEFAULTS",
    "CurrentSurge",
    "DistributionConfig",
    "EgoSpec",
    "Event",
    "GenerationStats",
    "GhostVessel",
    "MapSpec",
    "ScenarioSpec",
    "SensorDropout",
    "SuddenSwerve",
    "TierConfig",
    "TrafficSpec",
    "describe",
    "event_from_dict",
    "event_to_dict",
    "generate",
    "generate_with_stats",
    "get_distribution",
    "load_scenario",
    "register_distribution",
    "scenario_rng",
]
