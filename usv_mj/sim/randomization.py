"""Domain randomisation: every physical parameter per sim, from configured ranges, seeded and recorded.

Hull factors multiply the nominal class parameters (see :data:`usv_mj.sim.hydrodynamics.SCALE_NAMES`);
current speed and direction replace the configured mean current; noise_scale multiplies the sensor
noise std; latency replaces the sensor latency. Each is drawn uniformly in its (low, high) range,
independently per sim (and per vessel slot for hull factors), with :mod:`usv_mj.sim.rng`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from usv_mj.sim import rng
from usv_mj.validation import check_interval, check_range

Range = tuple[float, float]


@dataclasses.dataclass(frozen=True)
class RandomizationConfig:
    """Ranges (low, high); None leaves a quantity at its nominal value. Defaults: no randomisation."""

    mass: Range | None = None
    inertia: Range | None = None
    added_mass: Range | None = None
    damping: Range | None = None
    thrust_gain: Range | None = None
    actuator_lag: Range | None = None
    current_speed: Range | None = None
    """m/s."""
    current_direction_deg: Range | None = None
    """deg toward, clockwise from north."""
    noise_scale: Range | None = None
    latency: Range | None = None
    """s."""

    HULL = ("mass", "inertia", "added_mass", "damping", "thrust_gain", "actuator_lag")

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if value is None:
                continue
            low = check_interval("RandomizationConfig", field.name, value)[0]
            if field.name in self.HULL + ("noise_scale",):  # factors
                check_range("RandomizationConfig", f"{field.name}[0]", low, 0, np.inf, low_open=True)
            elif field.name in ("current_speed", "latency"):
                check_range("RandomizationConfig", f"{field.name}[0]", low, 0, np.inf)

    @classmethod
    def standard(cls) -> RandomizationConfig:
        """The sim-to-real preset: ±20 % mass and inertia, ±30 % added mass and damping, ±15 % thrust,
        0.5-2x actuator lag, currents up to 1.5 m/s (Table 4's range) in any direction, 0.5-2x noise,
        50-200 ms latency (§5.2.1)."""
        return cls(mass=(0.8, 1.2), inertia=(0.8, 1.2), added_mass=(0.7, 1.3), damping=(0.7, 1.3),
                   thrust_gain=(0.85, 1.15), actuator_lag=(0.5, 2.0), current_speed=(0.0, 1.5),
                   current_direction_deg=(0.0, 360.0), noise_scale=(0.5, 2.0), latency=(0.05, 0.2))

    @property
    def enabled(self) -> bool:
        return any(getattr(self, f.name) is not None for f in dataclasses.fields(self))

    def sample(self, seed: int, sims: int | np.ndarray, num_vessels: int,
               episode: int | np.ndarray = 0) -> dict[str, np.ndarray]:
        """Draw the randomised quantities: hull factors (B, V), the rest (B,).

        Args:
          seed: the world's seed.
          sims: B, or the global sim indices to draw for (see World's ``sim_ids``).
          num_vessels: V.
          episode: each sim's episode index (scalar or (B,)); every episode gets fresh draws.
        """
        sims = np.arange(sims) if np.ndim(sims) == 0 else np.asarray(sims)
        out: dict[str, np.ndarray] = {}
        for field in dataclasses.fields(self):
            bounds = getattr(self, field.name)
            if bounds is None:
                continue
            shape = (num_vessels,) if field.name in self.HULL else ()
            u = rng.uniform(rng.stream_key(seed, f"randomize/{field.name}"), sims, episode, shape)
            out[field.name] = bounds[0] + (bounds[1] - bounds[0]) * u
        return out
