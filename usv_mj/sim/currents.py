"""Ocean currents: uniform, spatially varying (linear shear, Gaussian eddies) and slowly time-varying.

Directions follow the oceanographic convention: the direction the current flows **toward**, in
degrees clockwise from north. Velocities are NED [v_north, v_east] in m/s. The slow time variation of
speed and direction is a first-order Gauss-Markov process per sim (Fossen 2021, §10.3, eq. 10.117),
driven by :mod:`usv_mj.sim.rng` so each sim's current is independent of the batch it runs in. The field is
evaluated by one compiled loop over the positions (:mod:`usv_mj.jit`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from usv_mj.sim import rng
from usv_mj.jit import njit
from usv_mj.validation import check_range


@dataclasses.dataclass(frozen=True)
class CurrentConfig:
    """A current field. The defaults are still water."""

    speed: float = 0.0
    """Mean speed (m/s) at the map origin."""
    direction_deg: float = 0.0
    """Direction the current flows toward (deg, clockwise from north)."""
    shear: float = 0.0
    """Speed gradient across the flow (1/s): speed + shear * (cross-stream distance to the right)."""
    eddies: tuple[tuple[float, float, float, float], ...] = ()
    """Gaussian eddies (north m, east m, radius m, peak tangential speed m/s; > 0 clockwise)."""
    speed_std: float = 0.0
    """Std of the Gauss-Markov speed variation (m/s)."""
    direction_std_deg: float = 0.0
    """Std of the Gauss-Markov direction variation (deg)."""
    time_constant: float = 300.0
    """Correlation time of the slow variation (s)."""

    def __post_init__(self) -> None:
        owner, inf = "CurrentConfig", np.inf
        check_range(owner, "speed", self.speed, 0, 5, unit="m/s")
        check_range(owner, "direction_deg", self.direction_deg, -inf, inf, unit="deg")
        check_range(owner, "shear", self.shear, -inf, inf)
        check_range(owner, "speed_std", self.speed_std, 0, inf, unit="m/s")
        check_range(owner, "direction_std_deg", self.direction_std_deg, 0, inf, unit="deg")
        check_range(owner, "time_constant", self.time_constant, 0, inf, low_open=True, unit="s")
        for eddy in self.eddies:
            if len(eddy) != 4 or not np.isfinite(eddy).all() or eddy[2] <= 0:
                raise ValueError(f"CurrentConfig.eddies entry {eddy!r} must be (north, east, radius > 0, speed)")


class CurrentField:
    """Batched current field: per-sim mean speed and direction, plus the shared spatial structure.

    Args:
      config: the field's structure and variation.
      num_sims: B, or the global sim indices of the random draws (see World's ``sim_ids``).
      seed: seed of the time variation.
      speed: optional per-sim mean speeds (B,), e.g. from domain randomisation; default config.speed.
      direction_deg: optional per-sim mean directions (B,).
    """

    def __init__(self, config: CurrentConfig, num_sims: int | np.ndarray, seed: int = 0,
                 speed: np.ndarray | None = None, direction_deg: np.ndarray | None = None):
        self.config = config
        self._sims = np.arange(num_sims) if np.ndim(num_sims) == 0 else np.asarray(num_sims)
        num_sims = self.num_sims = len(self._sims)
        self.mean_speed = np.broadcast_to(config.speed if speed is None else speed, (num_sims,)).astype(float)
        self.mean_direction = np.deg2rad(
            np.broadcast_to(config.direction_deg if direction_deg is None else direction_deg, (num_sims,)))
        self._key = rng.stream_key(seed, "current")
        self._speed_dev = np.zeros(num_sims)
        self._direction_dev = np.zeros(num_sims)
        self._counter = 0
        self._eddies = np.array(config.eddies, dtype=float).reshape(-1, 4)  # rows: north, east, radius, speed

    @property
    def speed(self) -> np.ndarray:
        """Current speed at the origin (m/s), (B,)."""
        return np.maximum(self.mean_speed + self._speed_dev, 0.0)

    @property
    def direction(self) -> np.ndarray:
        """Current direction toward (rad, clockwise from north), (B,)."""
        return self.mean_direction + self._direction_dev

    def advance(self, dt: float) -> None:
        """Advance the Gauss-Markov variation by dt seconds (exact discretisation)."""
        if self.config.speed_std == 0.0 and self.config.direction_std_deg == 0.0:
            return
        a = np.exp(-dt / self.config.time_constant)
        w = rng.normal(self._key, self._sims, self._counter, (2,)) * np.sqrt(1.0 - a * a)
        self._counter += 1
        self._speed_dev = a * self._speed_dev + self.config.speed_std * w[:, 0]
        self._direction_dev = a * self._direction_dev + np.deg2rad(self.config.direction_std_deg) * w[:, 1]

    def velocity_components(self, north: np.ndarray, east: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Current velocity (v_north, v_east) in m/s at positions north, east (m), each (B, V)."""
        north, east = np.broadcast_arrays(np.asarray(north, dtype=np.float64), np.asarray(east, dtype=np.float64))
        out = np.empty((2, *north.shape))
        self.velocity_into(np.ascontiguousarray(north), np.ascontiguousarray(east), out)
        return out[0], out[1]

    def velocity_into(self, north: np.ndarray, east: np.ndarray, out: np.ndarray) -> None:
        """:meth:`velocity_components` into ``out`` (2, B, V), for C-contiguous (B, V) float arrays."""
        shape = (self.num_sims, -1)
        _velocity_kernel(north.reshape(shape), east.reshape(shape), self.mean_speed, self._speed_dev,
                         self.mean_direction, self._direction_dev, self.config.shear, self._eddies,
                         out.reshape((2, *shape)))

    def velocity(self, position: np.ndarray) -> np.ndarray:
        """Current velocity NED [v_north, v_east] (m/s) at positions (B, V, 2) [north, east] m."""
        return np.stack(self.velocity_components(position[..., 0], position[..., 1]), axis=-1)


@njit
def _velocity_kernel(north, east, mean_speed, speed_dev, mean_direction, direction_dev, shear, eddies, out):
    """(2, B, n) out = (v_north, v_east) at positions north, east (B, n): the field of :class:`CurrentField`.

    Per sim b the uniform part has speed max(mean_speed + speed_dev, 0) toward mean_direction +
    direction_dev, plus ``shear`` times the cross-stream distance; each eddy row (north, east, radius R,
    peak speed w) adds a Gaussian vortex of tangential speed w (r/R) exp((1 - r^2/R^2)/2), peak w at
    r = R, clockwise seen from above (north -> east) for w > 0.
    """
    for b in range(north.shape[0]):
        speed = max(mean_speed[b] + speed_dev[b], 0.0)
        direction = mean_direction[b] + direction_dev[b]
        c, s = np.cos(direction), np.sin(direction)
        for j in range(north.shape[1]):
            n, e = north[b, j], east[b, j]
            local_speed = speed
            if shear:
                cross = -s * n + c * e  # distance to the right of the flow axis
                local_speed = speed + shear * cross
            swirl_north = 0.0
            swirl_east = 0.0
            for k in range(eddies.shape[0]):
                d_north, d_east = n - eddies[k, 0], e - eddies[k, 1]
                rho2 = (d_north * d_north + d_east * d_east) / (eddies[k, 2] * eddies[k, 2])
                gain = eddies[k, 3] * np.exp(0.5 * (1.0 - rho2)) / eddies[k, 2]
                swirl_north += gain * d_east
                swirl_east += gain * d_north
            out[0, b, j] = local_speed * c - swirl_north
            out[1, b, j] = local_speed * s + swirl_east
