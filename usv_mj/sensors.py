"""Sensors: Gaussian noise and latency on what the agent observes, never on the true state.

Paper Table 2: position noise sigma_p = 0.1 m (GPS), heading noise sigma_h = 0.5 deg (compass);
§5.2.1: 50-200 ms perception latency. The delayed state at t - d is interpolated linearly between the
recorded control-step snapshots (heading through its unwrapped angle), then noise is added. Velocity
noise defaults to zero (Table 2 specifies none) but can be set. Every vessel of a sim is observed
through the same model; noise comes from :mod:`usv_mj.rng` (independent per sim, per step).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from usv_mj import rng
from usv_mj.frames import wrap_pi


@dataclasses.dataclass(frozen=True)
class SensorConfig:
    sigma_position: float = 0.1
    """Position noise std (m), Table 2 sigma_p."""
    sigma_heading_deg: float = 0.5
    """Heading noise std (deg), Table 2 sigma_h."""
    sigma_velocity: float = 0.0
    """Surge/sway velocity noise std (m/s)."""
    sigma_yaw_rate_deg: float = 0.0
    """Yaw-rate noise std (deg/s)."""
    latency: tuple[float, float] = (0.05, 0.2)
    """Range of the per-sim latency (s), drawn uniformly (§5.2.1)."""

    def __post_init__(self) -> None:
        for name in ("sigma_position", "sigma_heading_deg", "sigma_velocity", "sigma_yaw_rate_deg"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"SensorConfig.{name} = {value!r} must be finite and >= 0")
        lo, hi = self.latency
        if not (np.isfinite([lo, hi]).all() and 0.0 <= lo <= hi <= 2.0):
            raise ValueError(f"SensorConfig.latency = {self.latency!r} must satisfy 0 <= low <= high <= 2 s")


@dataclasses.dataclass
class SensorReading:
    eta: np.ndarray
    """Observed [north, east, psi] (m, m, rad), (B, V, 3)."""
    nu: np.ndarray
    """Observed [u, v, r] (m/s, m/s, rad/s), (B, V, 3)."""
    latency: np.ndarray
    """The latency each sim's reading carries (s), (B,)."""


class Sensors:
    """Batched noisy, delayed observation of every vessel's eta and nu."""

    def __init__(self, config: SensorConfig, num_sims: int | np.ndarray, num_vessels: int, control_timestep: float,
                 seed: int = 0, latency: np.ndarray | None = None, noise_scale: np.ndarray | None = None):
        self.config = config
        self.dt = control_timestep
        self._sims = np.arange(num_sims) if np.ndim(num_sims) == 0 else np.asarray(num_sims)  # global ids
        num_sims = len(self._sims)
        self._rows = np.arange(num_sims)
        self._key = rng.stream_key(seed, "sensors")
        if latency is None:
            lo, hi = config.latency
            latency = lo + (hi - lo) * rng.uniform(rng.stream_key(seed, "latency"), self._sims, 0)
        self.latency = np.broadcast_to(np.asarray(latency, dtype=float), (num_sims,)).copy()
        self.noise_scale = np.broadcast_to(1.0 if noise_scale is None else noise_scale, (num_sims,)).astype(float)
        self.depth = int(np.ceil(max(config.latency[1], self.latency.max()) / control_timestep)) + 2
        self._history = np.zeros((self.depth, num_sims, num_vessels, 6))  # [north, east, psi_unwrapped, u, v, r]
        self._step = np.zeros(num_sims, dtype=np.int64)  # snapshots recorded since reset
        self._draws = np.zeros(num_sims, dtype=np.int64)  # noise draws since construction (never reset)

    def reset(self, ids: np.ndarray, eta: np.ndarray, nu: np.ndarray) -> None:
        """Fill the history of sims ``ids`` with their initial state."""
        snapshot = np.concatenate([eta, nu], axis=-1)
        self._history[:, ids] = snapshot[None]
        self._step[ids] = 0

    def record(self, eta_unwrapped: np.ndarray, nu: np.ndarray) -> None:
        """Push the true state after a control step (heading unwrapped, rad)."""
        self._history = np.roll(self._history, 1, axis=0)
        self._history[0] = np.concatenate([eta_unwrapped, nu], axis=-1)
        self._step += 1

    def read(self, advance: np.ndarray | None = None) -> SensorReading:
        """The delayed, noisy reading of every sim; ``advance`` (B,) bool limits whose noise counters move on."""
        lag = self.latency / self.dt
        j0 = np.floor(lag).astype(np.int64)
        frac = (lag - j0)[:, None, None]
        limit = np.minimum(self._step, self.depth - 1)
        i0 = np.minimum(j0, limit)
        i1 = np.minimum(j0 + 1, limit)
        newer, older = self._history[i0, self._rows], self._history[i1, self._rows]
        state = (1.0 - frac) * newer + frac * older
        cfg = self.config
        sigma = np.array([cfg.sigma_position, cfg.sigma_position, np.deg2rad(cfg.sigma_heading_deg),
                          cfg.sigma_velocity, cfg.sigma_velocity, np.deg2rad(cfg.sigma_yaw_rate_deg)])
        if sigma.any():
            noise = rng.normal(self._key, self._sims, self._draws, state.shape[1:])
            self._draws += 1 if advance is None else np.asarray(advance, dtype=np.int64)
            state = state + noise * sigma * self.noise_scale[:, None, None]
        eta = state[..., :3].copy()
        eta[..., 2] = wrap_pi(eta[..., 2])
        return SensorReading(eta=eta, nu=state[..., 3:].copy(), latency=self.latency.copy())
