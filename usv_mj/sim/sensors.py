"""Sensors: Gaussian noise and latency on what the agent observes, never on the true state.

Paper Table 2: position noise sigma_p = 0.1 m (GPS), heading noise sigma_h = 0.5 deg (compass);
§5.2.1: 50-200 ms perception latency. The delayed state at t - d is interpolated linearly between the
recorded control-step snapshots (heading through its unwrapped angle), then noise is added. Velocity
noise defaults to zero (Table 2 specifies none) but can be set. Every vessel of a sim is observed
through the same model; noise comes from :mod:`usv_mj.sim.rng` (independent per sim, per step), drawn only
for the channels whose sigma is not zero. The snapshots live in a ring buffer and the reading is one
compiled loop (:mod:`usv_mj.jit`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from usv_mj.geometry import wrap_angle
from usv_mj.sim import rng
from usv_mj.jit import njit
from usv_mj.validation import check_interval, check_range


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
            check_range("SensorConfig", name, getattr(self, name), 0, np.inf)
        check_interval("SensorConfig", "latency", self.latency, 0.0, 2.0, unit="s")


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
        # Ring buffer of snapshots [north, east, psi_unwrapped, u, v, r]: slot _head is the newest, _head - i
        # (mod depth) the one i control steps older.
        self._history = np.zeros((self.depth, num_sims, num_vessels, 6))
        self._head = 0
        self._step = np.zeros(num_sims, dtype=np.int64)  # snapshots recorded since reset
        self._draws = np.zeros(num_sims, dtype=np.int64)  # noise draws since construction (never reset)
        sigma = np.array([config.sigma_position, config.sigma_position, np.deg2rad(config.sigma_heading_deg),
                          config.sigma_velocity, config.sigma_velocity, np.deg2rad(config.sigma_yaw_rate_deg)])
        # Only the channels with noise are drawn: lane j * 6 + c of the (V, 6) draw is channel c of vessel j.
        self._sigma, self._channels = sigma, np.flatnonzero(sigma).astype(np.int64)
        self._lanes = (6 * np.arange(num_vessels)[:, None] + self._channels).reshape(-1)
        self._noise = np.zeros((num_sims, num_vessels, len(self._channels)))

    def reset(self, ids: np.ndarray, eta: np.ndarray, nu: np.ndarray) -> None:
        """Fill the history of sims ``ids`` with their initial state."""
        snapshot = np.concatenate([eta, nu], axis=-1)
        self._history[:, ids] = snapshot[None]
        self._step[ids] = 0

    def record(self, eta_unwrapped: np.ndarray, nu: np.ndarray) -> None:
        """Push the true state after a control step (heading unwrapped, rad)."""
        snapshot = self.next_snapshot()
        snapshot[..., :3] = eta_unwrapped
        snapshot[..., 3:] = nu

    def next_snapshot(self) -> np.ndarray:
        """Push a snapshot and return it, (B, V, 6) [north, east, psi_unwrapped, u, v, r], to be filled in place."""
        self._head = (self._head + 1) % self.depth
        self._step += 1
        return self._history[self._head]

    def read(self, advance: np.ndarray | None = None) -> SensorReading:
        """The delayed, noisy reading of every sim; ``advance`` (B,) bool limits whose noise counters move on."""
        num_sims, num_vessels = self._history.shape[1:3]
        if len(self._channels):
            rng.normal_into(self._key, self._sims, self._draws, (num_vessels, 6), self._lanes,
                            self._noise.reshape(num_sims, -1))
            self._draws += 1 if advance is None else np.asarray(advance, dtype=np.int64)
        eta, nu = np.empty((num_sims, num_vessels, 3)), np.empty((num_sims, num_vessels, 3))
        _read_kernel(self._history, self._head, self._step, self.latency, self.dt, self._noise, self._channels,
                     self._sigma, self.noise_scale, eta, nu)
        return SensorReading(eta=eta, nu=nu, latency=self.latency.copy())


@njit
def _read_kernel(history, head, step, latency, dt, noise, channels, sigma, noise_scale, eta, nu):
    """The reading (eta, nu), each (B, V, 3): the ring ``history`` interpolated linearly at t - latency
    (clamped to the oldest snapshot since reset), plus noise[b, j, i] * sigma[c] * noise_scale[b] on channel
    c = channels[i], heading wrapped to [-pi, pi)."""
    depth = history.shape[0]
    state = np.empty(6)
    for b in range(history.shape[1]):
        lag = latency[b] / dt
        j0 = np.int64(np.floor(lag))
        frac = lag - j0
        limit = min(step[b], depth - 1)
        newer, older = (head - min(j0, limit)) % depth, (head - min(j0 + 1, limit)) % depth
        for j in range(history.shape[2]):
            for c in range(6):
                state[c] = (1.0 - frac) * history[newer, b, j, c] + frac * history[older, b, j, c]
            for i in range(channels.shape[0]):
                state[channels[i]] = state[channels[i]] + noise[b, j, i] * sigma[channels[i]] * noise_scale[b]
            eta[b, j, 0], eta[b, j, 1] = state[0], state[1]
            eta[b, j, 2] = wrap_angle(state[2])
            nu[b, j, 0], nu[b, j, 1], nu[b, j, 2] = state[3], state[4], state[5]
