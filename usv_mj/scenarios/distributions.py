"""Scenario distributions: the Table 4 samplers, the per-tier rules and the named registry (paper §5.1).

Table 4 gives the envelope of the Sea-Sense dataset; §5.1 splits it into three tiers (30/40/30 %) without
numbers. Our per-tier rules (:data:`TIER_DEFAULTS`), on the paper's 1000 m map with the ``usv16`` ego:

========================= ================== ===================== =======================
                          tier 1 open water   tier 2 constrained     tier 3 chaos
========================= ================== ===================== =======================
static obstacles          U{0..5}            U{10..30}             U{0..30} (Table 4)
port map (coast+channel)  never              50 %                  25 %
traffic count             Poisson(4) → [2,8] Poisson(12) → [2,25]  Poisson(18) → [2,25]
archetypes (a = aggr.)    all compliant      a<0.5 compliant,      a<0.15 compliant, <0.30 erratic,
                                             else erratic          <0.45 aggressive, else adversarial
sensors (σ_p, σ_h)        0.1 m, 0.5° (T. 2) 0.1 m, 0.5°           U(0.5, 2) m, U(1, 3)°, + velocity noise
sea state (WMO)           U{0..3}            U{1..4}               U{3..6}
========================= ================== ===================== =======================

Shared by every tier (Table 4): obstacle radius N(20, 10) m clipped to [10, 50] m (30 % of obstacles are
star-shaped polygons of that mean radius); traffic speed U(5, 20) kn; encounter types head-on : crossing :
overtaking = 4 : 4 : 2; aggressiveness Beta(2, 5), read as the per-encounter probability of a COLREGs violation
(a compliant vessel keeps its draw for the record and never violates); current speed Rayleigh with scale
σ = 0.5 m/s truncated to [0, 1.5] m/s (mode 0.5 m/s; the truncation removes exp(-4.5) = 1.1 % of the mass),
direction uniform; wind direction uniform.

"x → [lo, hi]" means ``clip(x, lo, hi)`` (Table 4 "2∼25 Poisson"). Maps smaller than 1 km (``task_heavy``) scale
every length (radii, widths, clearances, grid cells, position noise) by ``map_size / 1000`` and every speed
(traffic, current, velocity noise) by the ratio of the ego's nominal speed to the ``usv16``'s.
"""

from __future__ import annotations

import dataclasses
import math
import types
import zlib
from collections.abc import Mapping

import numpy as np

from usv_mj.scenarios.spec import BEHAVIOURS, ENCOUNTER_TYPES
from usv_mj.scenarios.validation import vessel_dimensions
from usv_mj.validation import check_choice, check_interval, check_range

KNOT = 1852.0 / 3600.0  # m/s
#: Reference map edge of Table 4, m.
REFERENCE_MAP_SIZE = 1000.0
#: Reference ego class for the 1 km map.
REFERENCE_EGO = "usv16"
#: The ego's nominal cruise speed as a fraction of its calm-water maximum.
EGO_SPEED_FRACTION = 0.7
EDGE_CASE_KINDS = ("sudden_swerve", "ghost_vessel", "current_surge", "sensor_dropout", "pursuer")
#: Archetypes of the most aggressive bucket of :func:`assign_archetypes` (``TierConfig.hostile_archetype``).
HOSTILE_ARCHETYPES = ("adversarial", "pursuer")


@dataclasses.dataclass(frozen=True)
class TierConfig:
    """Sampling rules of one difficulty tier on the reference 1 km map (lengths in m, speeds in kn or m/s)."""

    tier: int
    """1, 2 or 3."""
    obstacle_count: tuple[int, int] = (0, 30)
    """Inclusive range of the uniform static-obstacle count (Table 4: 0-30)."""
    polygon_fraction: float = 0.3
    """Probability that an obstacle is a star-shaped polygon instead of a circle."""
    channel_probability: float = 0.0
    """Probability of a port map: two coast bands (value noise) leaving a navigable channel."""
    channel_width: tuple[float, float] = (140.0, 320.0)
    """Range of the mean channel width, m."""
    traffic_lambda: float = 12.0
    """Poisson mean of the traffic count (Table 4: 12)."""
    traffic_count: tuple[int, int] = (2, 25)
    """Clip range of the traffic count (Table 4: 2-25)."""
    speed_kn: tuple[float, float] = (5.0, 20.0)
    """Uniform traffic speed range, kn (Table 4: 5-20)."""
    encounter_weights: tuple[float, float, float] = (4.0, 4.0, 2.0)
    """Relative weights of head-on, crossing, overtaking (Table 4: 4:4:2)."""
    lead_time_s: tuple[float, float] = (20.0, 55.0)
    """Range of the TCPA at encounter onset, s (Table 4: < 60 s)."""
    aggressiveness_beta: tuple[float, float] = (2.0, 5.0)
    """Beta(a, b) of the aggressiveness (Table 4: Beta(2, 5))."""
    archetype_thresholds: tuple[float, float, float] = (0.15, 0.30, 0.45)
    """Aggressiveness cut points: below the first compliant, then erratic, aggressive, else the hostile archetype."""
    hostile_archetype: str = "adversarial"
    """Archetype above the last cut point: "adversarial" (bounded closing) or "pursuer" (the stress test's
    relentless homing)."""
    forced_archetype: str | None = None
    """Give every vessel this archetype instead of the thresholds."""
    sigma_position: tuple[float, float] = (0.1, 0.1)
    """Uniform range of the position noise std, m (Table 2: 0.1)."""
    sigma_heading_deg: tuple[float, float] = (0.5, 0.5)
    """Uniform range of the heading noise std, deg (Table 2: 0.5)."""
    sigma_velocity: tuple[float, float] = (0.0, 0.0)
    """Uniform range of the velocity noise std, m/s."""
    latency_s: tuple[float, float] = (0.05, 0.2)
    """Sensor latency range, s (§5.2.1: 50-200 ms)."""
    sea_state: tuple[int, int] = (0, 3)
    """Inclusive range of the uniform WMO sea-state code."""
    current_scale: float = 0.5
    """Rayleigh scale σ of the current speed, m/s (0: still water)."""
    current_max: float = 1.5
    """Truncation of the current speed, m/s (Table 4: 1.5)."""

    def __post_init__(self) -> None:
        name = f"TierConfig(tier={self.tier})"
        check_choice(name, "tier", self.tier, (1, 2, 3))
        check_interval(name, "obstacle_count", self.obstacle_count, 0, 200)
        check_interval(name, "traffic_count", self.traffic_count, 0, 100)
        for field, hi in (("channel_width", 1e4), ("speed_kn", 60.0), ("lead_time_s", 60.0),
                          ("sigma_position", 100.0), ("sigma_heading_deg", 90.0), ("sigma_velocity", 10.0),
                          ("latency_s", 2.0), ("sea_state", 9)):
            check_interval(name, field, getattr(self, field), 0.0, hi)
        if self.lead_time_s[1] >= 60.0:
            raise ValueError(f"{name}.lead_time_s must stay below the 60 s TCPA threshold of Table 4")
        for field in ("polygon_fraction", "channel_probability"):
            check_range(name, field, getattr(self, field), 0.0, 1.0)
        if min(self.encounter_weights) < 0 or sum(self.encounter_weights) <= 0:
            raise ValueError(f"{name}.encounter_weights must be >= 0 with a positive sum")
        if min(self.aggressiveness_beta) <= 0:
            raise ValueError(f"{name}.aggressiveness_beta must be > 0")
        t = self.archetype_thresholds
        if not 0.0 <= t[0] <= t[1] <= t[2] <= 1.0:
            raise ValueError(f"{name}.archetype_thresholds must be non-decreasing in [0, 1], got {t}")
        if self.hostile_archetype not in HOSTILE_ARCHETYPES:
            raise ValueError(f"{name}.hostile_archetype must be one of {HOSTILE_ARCHETYPES}, got "
                             f"{self.hostile_archetype!r}")
        if self.forced_archetype is not None and self.forced_archetype not in BEHAVIOURS:
            raise ValueError(f"{name}.forced_archetype must be None or one of {BEHAVIOURS}")
        if not (0.0 <= self.current_scale and 0.0 <= self.current_max <= 5.0):
            raise ValueError(f"{name}: current_scale must be >= 0 and current_max in [0, 5] m/s")


#: Our per-tier rules on the reference map (see the module docstring).
TIER_DEFAULTS: Mapping[int, TierConfig] = types.MappingProxyType({
    1: TierConfig(tier=1, obstacle_count=(0, 5), traffic_lambda=4.0, traffic_count=(2, 8),
                  forced_archetype="compliant", sea_state=(0, 3)),
    2: TierConfig(tier=2, obstacle_count=(10, 30), channel_probability=0.5, traffic_lambda=12.0,
                  archetype_thresholds=(0.5, 1.0, 1.0), sea_state=(1, 4)),
    3: TierConfig(tier=3, obstacle_count=(0, 30), channel_probability=0.25, traffic_lambda=18.0,
                  archetype_thresholds=(0.15, 0.30, 0.45), sigma_position=(0.5, 2.0), sigma_heading_deg=(1.0, 3.0),
                  sigma_velocity=(0.05, 0.2), latency_s=(0.05, 0.3), sea_state=(3, 6)),
})


@dataclasses.dataclass(frozen=True)
class DistributionConfig:
    """A named scenario distribution: tier mix, per-tier rules, map scale, ego and traffic classes."""

    name: str
    description: str
    tier_weights: tuple[float, float, float] = (0.3, 0.4, 0.3)
    """Probabilities of tiers 1, 2, 3 (§5.1: 30/40/30 %)."""
    tiers: tuple[TierConfig, TierConfig, TierConfig] = (TIER_DEFAULTS[1], TIER_DEFAULTS[2], TIER_DEFAULTS[3])
    """Rules of tiers 1, 2, 3."""
    map_size: float = REFERENCE_MAP_SIZE
    """Square map edge, m (Table 4: 1000)."""
    ego_vessel: str = REFERENCE_EGO
    """Ego vessel class."""
    traffic_classes: tuple[str, ...] = ("workboat", "ferry")
    """Traffic classes, slowest first: a vessel gets the first class whose 0.9 × max speed exceeds its speed."""
    edge_cases: tuple[str, ...] = ()
    """Edge-case kinds; scenario ``index`` gets ``edge_cases[index % len]``."""

    def __post_init__(self) -> None:
        owner = f"DistributionConfig({self.name!r})"
        if not self.name or not isinstance(self.name, str):
            raise ValueError("DistributionConfig.name must be a non-empty string")
        w = self.tier_weights
        if len(w) != 3 or min(w) < 0 or not math.isclose(sum(w), 1.0, abs_tol=1e-9):
            raise ValueError(f"{owner}.tier_weights must be 3 probabilities summing to 1, got {w}")
        if [t.tier for t in self.tiers] != [1, 2, 3]:
            raise ValueError(f"{owner}.tiers must be the TierConfigs of tiers 1, 2, 3 in order")
        if not 100.0 <= self.map_size <= 1e4:
            raise ValueError(f"{owner}.map_size must be in [100, 10000] m, got {self.map_size!r}")
        vessel_dimensions(self.ego_vessel)
        if not self.traffic_classes:
            raise ValueError(f"{owner}.traffic_classes must name at least one vessel class")
        speeds = [vessel_dimensions(c)[2] for c in self.traffic_classes]
        if speeds != sorted(speeds):
            raise ValueError(f"{owner}.traffic_classes must be ordered by max speed, slowest first")
        bad = [k for k in self.edge_cases if k not in EDGE_CASE_KINDS]
        if bad:
            raise ValueError(f"{owner}.edge_cases has unknown kinds {bad}; available: {', '.join(EDGE_CASE_KINDS)}")

    @property
    def length_scale(self) -> float:
        """Map edge over the reference 1000 m: every length of the tier rules is multiplied by it."""
        return self.map_size / REFERENCE_MAP_SIZE

    @property
    def ego_speed(self) -> float:
        """Ego nominal cruise speed, m/s: 0.7 × its max speed (6.1 m/s = 11.9 kn for the usv16)."""
        return EGO_SPEED_FRACTION * vessel_dimensions(self.ego_vessel)[2]

    @property
    def speed_scale(self) -> float:
        """Ego nominal speed over the usv16's: traffic and current speeds are multiplied by it."""
        return self.ego_speed / (EGO_SPEED_FRACTION * vessel_dimensions(REFERENCE_EGO)[2])

    def tier_config(self, tier: int) -> TierConfig:
        return self.tiers[tier - 1]

    @property
    def hash(self) -> int:
        """Stable 32-bit hash of the name, part of every scenario's seed sequence."""
        return zlib.crc32(self.name.encode())


def with_tiers(**changes) -> tuple[TierConfig, TierConfig, TierConfig]:
    """The default tiers with the same field changes applied to each."""
    return tuple(dataclasses.replace(TIER_DEFAULTS[t], **changes) for t in (1, 2, 3))


# --- the Table 4 samplers (vectorized; the generator calls exactly these) ------------------------------------


def sample_tier(rng: np.random.Generator, weights: tuple[float, float, float], size: int | None = None):
    """Tier 1, 2 or 3 with the given probabilities (§5.1: 0.3, 0.4, 0.3)."""
    return rng.choice(np.array([1, 2, 3]), size=size, p=np.asarray(weights, float))


def sample_obstacle_count(rng: np.random.Generator, low: int = 0, high: int = 30, size: int | None = None):
    """Static obstacle count, uniform integer on ``low..high`` inclusive (Table 4: 0-30)."""
    return rng.integers(low, high + 1, size=size)


def sample_obstacle_radii(rng: np.random.Generator, size: int, mean: float = 20.0, std: float = 10.0,
                          low: float = 10.0, high: float = 50.0) -> np.ndarray:
    """Obstacle radii, m: N(mean, std) clipped to [low, high] (Table 4: N(20, 10), 10-50 m)."""
    return np.clip(rng.normal(mean, std, size), low, high)


def sample_traffic_count(rng: np.random.Generator, lam: float = 12.0, low: int = 2, high: int = 25,
                         size: int | None = None):
    """Traffic vessel count: Poisson(lam) clipped to ``low..high`` (Table 4: Poisson(12), 2-25)."""
    return np.clip(rng.poisson(lam, size), low, high)


def sample_speeds(rng: np.random.Generator, size: int, low_kn: float = 5.0, high_kn: float = 20.0) -> np.ndarray:
    """Traffic speeds in m/s, uniform on [low_kn, high_kn] kn (Table 4: 5-20 kn)."""
    return rng.uniform(low_kn, high_kn, size) * KNOT


def sample_current_speed(rng: np.random.Generator, scale: float = 0.5, high: float = 1.5,
                         size: int | None = None):
    """Current speed, m/s: Rayleigh(scale) truncated to [0, high] (Table 4: Rayleigh, 0-1.5 m/s).

    Sampled exactly by inverting the truncated CDF ``F(x) = (1 - exp(-x²/2σ²)) / (1 - exp(-high²/2σ²))`` (the
    same law as resampling until ``x <= high``). ``scale = 0`` gives still water.
    """
    if scale == 0.0 or high == 0.0:
        return np.zeros(size) if size is not None else 0.0
    mass = -np.expm1(-high**2 / (2.0 * scale**2))
    u = rng.random(size)
    return scale * np.sqrt(-2.0 * np.log1p(-u * mass))


def truncated_rayleigh_cdf(x: np.ndarray, scale: float = 0.5, high: float = 1.5) -> np.ndarray:
    """CDF of :func:`sample_current_speed`."""
    x = np.clip(np.asarray(x, float), 0.0, high)
    return np.expm1(-x**2 / (2.0 * scale**2)) / np.expm1(-high**2 / (2.0 * scale**2))


def sample_encounter_types(rng: np.random.Generator, size: int,
                           weights: tuple[float, float, float] = (4.0, 4.0, 2.0)) -> np.ndarray:
    """Encounter type names (:data:`ENCOUNTER_TYPES`), drawn in the ratio ``weights`` (Table 4: 4:4:2)."""
    p = np.asarray(weights, float) / np.sum(weights)
    return np.asarray(ENCOUNTER_TYPES)[rng.choice(3, size=size, p=p)]


def sample_aggressiveness(rng: np.random.Generator, size: int, a: float = 2.0, b: float = 5.0) -> np.ndarray:
    """Aggressiveness = COLREGs violation probability, Beta(a, b) (Table 4: Beta(2, 5))."""
    return rng.beta(a, b, size)


def assign_archetypes(aggressiveness: np.ndarray, thresholds: tuple[float, float, float] = (0.15, 0.30, 0.45),
                      forced: str | None = None, hostile: str = "adversarial") -> np.ndarray:
    """Behaviour archetypes from the aggressiveness (our rule; see the module docstring).

    ``a < t0``: compliant, ``t0 <= a < t1``: erratic, ``t1 <= a < t2``: aggressive, ``a >= t2``: ``hostile``
    (adversarial, or pursuer in the pursuit stress test) — the likelier a vessel is to break the rules, the more
    hostile the way it does; ``forced`` overrides.
    """
    a = np.asarray(aggressiveness, float)
    if forced is not None:
        return np.full(a.shape, forced, dtype=object).astype(str)
    order = np.array(["compliant", "erratic", "aggressive", hostile])
    return order[np.searchsorted(np.asarray(thresholds, float), a, side="right")]


def traffic_class(speed: float, classes: tuple[str, ...] = ("workboat", "ferry")) -> str:
    """The first (slowest) class whose 0.9 × max speed exceeds ``speed`` (m/s), else the fastest.

    With the default classes: a workboat below 0.9 × 14.7 kn = 13.2 kn, else a ferry — the "agile/sluggish
    hydrodynamic profile" of Algorithm 5 step 3.
    """
    for name in classes:
        if speed < 0.9 * vessel_dimensions(name)[2]:
            return name
    return classes[-1]


# --- the registry ------------------------------------------------------------------------------------------

_T1, _T2, _T3 = TIER_DEFAULTS[1], TIER_DEFAULTS[2], TIER_DEFAULTS[3]
_ALL4 = EDGE_CASE_KINDS[:4]
_REPLACE = dataclasses.replace

_BUILTIN = (
    DistributionConfig(
        "mixed", "Sea-Sense pre-training mix (§5.1): tiers 1/2/3 at 30/40/30 %"),
    DistributionConfig(
        "fleet_a", "Fleet A, open ocean (§5.1): sparse, fast traffic, long-range encounters",
        tier_weights=(1.0, 0.0, 0.0),
        tiers=(_REPLACE(_T1, obstacle_count=(0, 3), speed_kn=(10.0, 20.0), lead_time_s=(40.0, 59.0),
                        sea_state=(2, 5)), _T2, _T3)),
    DistributionConfig(
        "fleet_b", "Fleet B, port (§5.1): coastlines and a channel, many obstacles, dense unpredictable traffic",
        tier_weights=(0.0, 1.0, 0.0),
        tiers=(_T1, _REPLACE(_T2, channel_probability=1.0, traffic_lambda=16.0, speed_kn=(5.0, 14.0),
                             archetype_thresholds=(0.3, 0.6, 1.0), sea_state=(0, 2)), _T3)),
    DistributionConfig(
        "fleet_c", "Fleet C, adversarial (§5.1): many non-compliant, aggressive vessels",
        tier_weights=(0.0, 0.0, 1.0),
        tiers=(_T1, _T2, _REPLACE(_T3, obstacle_count=(0, 10), channel_probability=0.0, traffic_lambda=16.0,
                                  archetype_thresholds=(0.1, 0.2, 0.35)))),
    DistributionConfig(
        "task_heavy", "Task_Heavy (§5.5): sluggish 'heavy' Otter ego on a 300 m map, lengths ×0.3, speeds ×0.35",
        map_size=300.0, ego_vessel="heavy", traffic_classes=("otter", "workboat")),
    DistributionConfig(
        "task_all_aggressive", "Task_AllAggressive (§5.5): every traffic vessel aggressive, aggressiveness "
        "Beta(5, 2)", tiers=with_tiers(forced_archetype="aggressive", aggressiveness_beta=(5.0, 2.0))),
    DistributionConfig(
        "crossing", "COLREGs test: one compliant crossing vessel in open, calm, still water",
        tier_weights=(1.0, 0.0, 0.0),
        tiers=(_REPLACE(_T1, obstacle_count=(0, 0), traffic_count=(1, 1), encounter_weights=(0.0, 1.0, 0.0),
                        sea_state=(0, 0), current_scale=0.0), _T2, _T3)),
    DistributionConfig(
        "edge_cases", "Edge-case suite (Table 11): sudden swerve, ghost vessel, current surge, sensor dropout "
        "(index % 4)", tier_weights=(0.0, 0.0, 1.0),
        tiers=(_T1, _T2, _REPLACE(_T3, obstacle_count=(0, 10), channel_probability=0.0, traffic_lambda=6.0,
                                  traffic_count=(2, 12))),
        edge_cases=_ALL4),
    DistributionConfig(
        "edge_cases_pursuit", "Pursuit stress test: the edge-case suite with relentless pursuers (top speed, "
        "re-aimed all episode) in place of the sudden swerve (index % 4 == 0) and of the adversarial traffic",
        tier_weights=(0.0, 0.0, 1.0),
        tiers=(_T1, _T2, _REPLACE(_T3, obstacle_count=(0, 10), channel_probability=0.0, traffic_lambda=6.0,
                                  traffic_count=(2, 12), hostile_archetype="pursuer")),
        edge_cases=("pursuer", "ghost_vessel", "current_surge", "sensor_dropout")),
)

_REGISTRY: dict[str, DistributionConfig] = {d.name: d for d in _BUILTIN}
#: Read-only view of the registered distributions by name.
DISTRIBUTIONS: Mapping[str, DistributionConfig] = types.MappingProxyType(_REGISTRY)


def get_distribution(name: str) -> DistributionConfig:
    """A registered distribution by name, or a ValueError listing the available names."""
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown scenario distribution {name!r}; available distributions: "
                         f"{', '.join(_REGISTRY)}") from None


def register_distribution(config: DistributionConfig) -> None:
    """Add a distribution; refuses a name that is taken (configs are frozen, so none needs copying)."""
    if not isinstance(config, DistributionConfig):
        raise ValueError(f"register_distribution needs a DistributionConfig, got {type(config).__name__}")
    if config.name in _REGISTRY:
        raise ValueError(f"scenario distribution {config.name!r} is already registered; pick another name")
    _REGISTRY[config.name] = config
