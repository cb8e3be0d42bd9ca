"""Wind and wave drift as seeded stochastic disturbances, scaled by a sea-state code.

* Sea state (WMO code 0-9) gives a significant wave height H_s (middle of the code's band) and, for a
  fully developed Pierson-Moskowitz sea, the wind speed U = sqrt(g H_s / 0.21) and peak period
  T_p = 2 pi U / (0.877 g) (Fossen 2021, §10.2.1).
* Wind force (Fossen 2021, eq. 10.10 with eq. 10.13's coefficient shapes): with the relative air
  velocity w = v_wind - v_vessel in the body frame, speed V and flow angle beta = atan2(w_y, w_x),
  X = q c_x A_F cos(beta), Y = q c_y A_L sin(beta), N = q c_n A_L L sin(2 beta), q = 0.5 rho_a V^2.
  Gusts: a first-order Gauss-Markov variation of the wind speed (std = gust_intensity * U).
* Wave drift: a small vessel in waves much longer than itself drifts with the Stokes surface drift
  u_s = omega_p k_p a^2 (Kenyon 1969), a = H_s / (2 sqrt 2), k_p = omega_p^2 / g, toward the wave
  direction (= downwind). It enters the hydrodynamics as an extra current.

Wind direction follows the meteorological convention: the direction it blows **from**, degrees
clockwise from north; the waves run downwind.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from usv_mj.sim import rng
from usv_mj.jit import njit
from usv_mj.validation import check_range

GRAVITY = 9.81
RHO_AIR = 1.225  # kg/m^3
#: Middle of each WMO sea-state band of significant wave height (m).
SEA_STATE_HS = (0.0, 0.05, 0.3, 0.875, 1.875, 3.25, 5.0, 7.5, 11.5, 14.0)


@dataclasses.dataclass(frozen=True)
class WeatherConfig:
    sea_state: int = 0
    """WMO sea-state code, 0 (calm, glassy) to 9 (phenomenal)."""
    wind_from_deg: float = 0.0
    """Direction the wind blows from (deg, clockwise from north)."""
    gust_intensity: float = 0.15
    """Std of the gust speed as a fraction of the mean wind speed."""
    gust_time_constant: float = 20.0
    """Correlation time of gusts (s)."""
    c_x: float = 0.7
    c_y: float = 0.8
    c_n: float = 0.1
    """Wind coefficients (Fossen 2021, eq. 10.13 ranges: c_x 0.5-0.9, c_y 0.7-0.95, c_n 0.05-0.2)."""

    def __post_init__(self) -> None:
        owner = "WeatherConfig"
        check_range(owner, "sea_state", self.sea_state, 0, 9, integer=True, unit="(WMO sea-state code)")
        check_range(owner, "wind_from_deg", self.wind_from_deg, -np.inf, np.inf, unit="deg")
        check_range(owner, "gust_intensity", self.gust_intensity, 0, 1)
        check_range(owner, "gust_time_constant", self.gust_time_constant, 0, np.inf, low_open=True, unit="s")

    @property
    def significant_wave_height(self) -> float:
        return SEA_STATE_HS[self.sea_state]

    @property
    def wind_speed(self) -> float:
        """Mean wind speed of a fully developed sea of this height (m/s)."""
        return float(np.sqrt(GRAVITY * self.significant_wave_height / 0.21))

    @property
    def stokes_drift(self) -> float:
        """Surface Stokes drift speed (m/s)."""
        if self.wind_speed == 0.0:
            return 0.0
        omega = 0.877 * GRAVITY / self.wind_speed
        amplitude = self.significant_wave_height / (2.0 * np.sqrt(2.0))
        return float(omega * (omega**2 / GRAVITY) * amplitude**2)


class Weather:
    """Batched wind and wave drift; gusts advance once per control step."""

    def __init__(self, config: WeatherConfig, num_sims: int | np.ndarray, seed: int = 0):
        self.config = config
        self._key = rng.stream_key(seed, "gust")
        self._sims = np.arange(num_sims) if np.ndim(num_sims) == 0 else np.asarray(num_sims)
        num_sims = len(self._sims)
        self._gust = np.zeros(num_sims)
        self._counter = 0
        toward = np.deg2rad(config.wind_from_deg + 180.0)
        self._toward = np.array([np.cos(toward), np.sin(toward)])  # unit NED vector downwind

    def advance(self, dt: float) -> None:
        if self.config.wind_speed == 0.0 or self.config.gust_intensity == 0.0:
            return
        a = np.exp(-dt / self.config.gust_time_constant)
        w = rng.normal(self._key, self._sims, self._counter)
        self._counter += 1
        self._gust = a * self._gust + self.config.gust_intensity * self.config.wind_speed * np.sqrt(1 - a * a) * w

    def wind_velocity(self) -> np.ndarray:
        """Wind velocity NED (m/s), (B, 2)."""
        speed = np.maximum(self.config.wind_speed + self._gust, 0.0)
        return speed[:, None] * self._toward

    def drift_velocity(self) -> np.ndarray:
        """Wave (Stokes) drift velocity NED (m/s), (2,)."""
        return self.config.stokes_drift * self._toward

    def wind_components(self, u, v, cos_psi, sin_psi, hull) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Wind force (X, Y, N) in the body frame (N, N, N·m) on vessels with body velocity u, v (B, V)."""
        inputs = [np.ascontiguousarray(np.broadcast_to(np.asarray(a, dtype=np.float64), hull.length.shape))
                  for a in (u, v, cos_psi, sin_psi)]
        out = np.empty((3, *hull.length.shape))
        self.wind_into(*inputs, hull, out)
        return out[0], out[1], out[2]

    def wind_into(self, u, v, cos_psi, sin_psi, hull, out: np.ndarray) -> None:
        """:meth:`wind_components` into ``out`` (3, B, V); every array C-contiguous, of the hull's shape (B, V)."""
        shape = (len(self._gust), -1)
        cfg = self.config
        _wind_kernel(u.reshape(shape), v.reshape(shape), cos_psi.reshape(shape), sin_psi.reshape(shape),
                     cfg.wind_speed, self._gust, self._toward, cfg.c_x, cfg.c_y, cfg.c_n,
                     hull.frontal_area.reshape(shape), hull.lateral_area.reshape(shape), hull.length.reshape(shape),
                     out.reshape((3, *shape)))

    def wind_force(self, nu: np.ndarray, psi: np.ndarray, hull) -> np.ndarray:
        """Wind force [X, Y, N] in the body frame (N, N, N·m), (B, V, 3)."""
        if self.config.wind_speed == 0.0:
            return np.zeros(nu.shape)
        return np.stack(self.wind_components(nu[..., 0], nu[..., 1], np.cos(psi), np.sin(psi), hull), axis=-1)


@njit
def _wind_kernel(u, v, cos_psi, sin_psi, wind_speed, gust, toward, c_x, c_y, c_n, frontal_area, lateral_area,
                 length, out):
    """out (3, B, n) = wind force (X, Y, N) on vessels with body velocity u, v and heading cosines/sines
    (B, n): the wind of sim b blows at max(wind_speed + gust[b], 0) m/s toward the NED unit vector
    ``toward``; module docstring for the force."""
    for b in range(u.shape[0]):
        speed = max(wind_speed + gust[b], 0.0)
        wind_north, wind_east = speed * toward[0], speed * toward[1]
        for j in range(u.shape[1]):
            c, s = cos_psi[b, j], sin_psi[b, j]
            w_x = c * wind_north + s * wind_east - u[b, j]
            w_y = -s * wind_north + c * wind_east - v[b, j]
            q = 0.5 * RHO_AIR * (w_x * w_x + w_y * w_y)
            beta = np.arctan2(w_y, w_x)
            out[0, b, j] = q * c_x * frontal_area[b, j] * np.cos(beta)
            out[1, b, j] = q * c_y * lateral_area[b, j] * np.sin(beta)
            out[2, b, j] = q * c_n * lateral_area[b, j] * length[b, j] * np.sin(2.0 * beta)
