"""Course and speed autopilot of traffic vessels, batched over (B, V) sims and vessel slots.

The plant is any twin-propeller vessel of :mod:`usv_mj.vessels` driven by the paper's normalised action
a = [δ, τ] ∈ [-1, 1]² (§3.4.3, :mod:`usv_mj.vessels.allocation`): each propeller gets the thrust fraction
f = clip(τ ± δ) of its thrust range, so thrust is linear in the action.

**Speed loop** (feed-forward plus PI). Running straight (δ = 0) the surge force is X = 2 τ T_max and, with the
linear surge damping of the catalogue's hulls (Fossen 2021, eq. 6.111; no quadratic surge term), the steady
surge speed is u_ss = X / d_surge = τ · u_max with u_max = 2 T_max / d_surge = ``VesselParams.max_speed``. Hence

    τ = u_d / u_max + k_p,u ê_u + k_i,u ∫ ê_u dt,        ê_u = (u_d - u) / u_max  (dimensionless).

The PI part removes what the feed-forward misses: speed lost in turns (cross-flow drag, Coriolis terms),
current, wind and randomised hulls. The measured speed is the surge speed u over ground.

**Heading loop** (PID with yaw-rate damping). With e = wrap(ψ_d - ψ) (rad, positive: turn to starboard)

    δ = k_p e + k_i ∫ e dt - k_d r,

the damping acts on the measured yaw rate r (FRD, > 0 to starboard), not on the derivative of the error, so a
step of the set-point gives no derivative kick. By default the loop tracks the heading ψ; with
``track_course_over_ground`` it tracks the course over ground χ = ψ + atan2(v, u) instead (which removes the
crab angle of a current or wind), falling back to ψ below ``cog_min_speed_fraction`` of u_max.

**Froude scaling of the gains.** The catalogue's usv16, workboat and ferry are Froude-scaled Otters
(:func:`usv_mj.vessels.froude_scaled`): at equal Froude number their times scale with s = sqrt(L / L_ref),
L_ref = 2 m (the Otter), and their normalised action has the same effect. The gains are given for the
Otter; a vessel of length L uses k_p unchanged, k_d · s (s) and k_i / s (1/s), which makes every Froude-scaled
hull respond exactly like the Otter in time t / s (the same scaling as :mod:`usv_mj.sim.maneuvers`).

**Anti-windup.** Conditional integration (clamping): an integrator holds while its loop's output is saturated
and the error would drive it further into saturation; the heading integrator also only runs within
``integral_zone_deg`` of the set-point (a 60° step never winds it up), and each integral term is bounded
to ±1 of the action.

Settling with the default gains (:func:`settling_figures`, run by
``python -c "from usv_mj.traffic.autopilot import settling_figures; print(settling_figures())"``; checked by
tests/test_traffic.py): a 60° heading step together with a speed step 0.6 → 0.8 u_max, from steady running,
settles to within 2° in 4.5 s · s (Otter 4.5 s, workboat 11.1 s, usv16 12.8 s, ferry 18.2 s) with an overshoot
of 1.1°, and the surge speed is within 3 % of the target after 3.6 s · s. The default gains are a compromise
measured on the Otter: higher yaw-rate damping (k_d > 6 s) makes it chatter on the 50-200 ms delayed
observation of :class:`usv_mj.sim.sensors.Sensors`. Note that the catalogue's hulls are directionally unstable at
speed (the Otter at 0.8 u_max and δ = 0 falls into a 10°/s turn after a small yaw disturbance), which the
heading loop must stabilise; the Task_Heavy ``heavy`` hull (3x inertia at the same length, 0.5 s shaft lag) is
not Froude-similar and falls into a limit cycle with these gains: it needs about k_p = 12, k_d = 20 s
(settling in 5.5 s), i.e. its own AutopilotConfig.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from usv_mj.geometry import wrap_angle, wrap_pi
from usv_mj.jit import njit
from usv_mj.validation import check_bool, check_range

#: Reference length of the gains (m): the Otter, whose Froude time scale sqrt(L / L_ref) is 1.
REFERENCE_LENGTH = 2.0


@dataclasses.dataclass(frozen=True)
class AutopilotConfig:
    """Gains and limits of :class:`Autopilot`, for the 2 m Otter (other lengths: Froude-scaled, module doc)."""

    heading_kp: float = 4.0
    """Proportional heading gain (δ per rad of heading error). Allowed (0, 20]."""
    heading_kd: float = 4.0
    """Yaw-rate damping (δ per rad/s, i.e. s) for the Otter; scaled by sqrt(L / 2 m). Allowed [0, 20]."""
    heading_ki: float = 0.1
    """Integral heading gain (δ per rad·s, i.e. 1/s) for the Otter; scaled by 1 / sqrt(L / 2 m). Allowed [0, 10]."""
    integral_zone_deg: float = 10.0
    """The heading integrator runs only while |heading error| is below this (deg). Allowed (0, 180]."""
    speed_kp: float = 1.0
    """Proportional speed gain (τ per unit of (u_d - u) / u_max). Allowed [0, 20]."""
    speed_ki: float = 0.5
    """Integral speed gain (τ per unit of (u_d - u) / u_max per s) for the Otter; scaled by 1 / sqrt(L / 2 m).
    Allowed [0, 10]."""
    track_course_over_ground: bool = False
    """Track the course over ground χ = ψ + atan2(v, u) instead of the heading ψ."""
    cog_min_speed_fraction: float = 0.1
    """Below this fraction of u_max the course over ground is undefined and the heading is used. Allowed [0, 1]."""

    def __post_init__(self) -> None:
        check_range("AutopilotConfig", "heading_kp", self.heading_kp, 0, 20, low_open=True)
        check_range("AutopilotConfig", "heading_kd", self.heading_kd, 0, 20, unit="s")
        check_range("AutopilotConfig", "heading_ki", self.heading_ki, 0, 10, unit="1/s")
        check_range("AutopilotConfig", "integral_zone_deg", self.integral_zone_deg, 0, 180, low_open=True,
                    unit="deg")
        check_range("AutopilotConfig", "speed_kp", self.speed_kp, 0, 20)
        check_range("AutopilotConfig", "speed_ki", self.speed_ki, 0, 10, unit="1/s")
        check_range("AutopilotConfig", "cog_min_speed_fraction", self.cog_min_speed_fraction, 0, 1)
        check_bool("AutopilotConfig", "track_course_over_ground", self.track_course_over_ground)


def hull_max_speed(hull) -> np.ndarray:
    """Steady calm-water top speed u_max = 2 k_forward n_max² / d_surge (m/s) of :class:`HullArrays`, (B, V).

    The same as ``VesselParams.max_speed``, but with the sim's randomised thrust and damping.
    """
    return 2.0 * hull.k_forward * hull.n_max**2 / hull.d_surge


def froude_time_scale(length: np.ndarray) -> np.ndarray:
    """Froude time scale s = sqrt(L / L_ref) relative to the 2 m Otter (dimensionless)."""
    return np.sqrt(np.asarray(length, float) / REFERENCE_LENGTH)


def _as_batch(name: str, value, shape: tuple[int, int] | None = None) -> np.ndarray:
    value = np.asarray(value, dtype=float)
    if shape is not None:
        try:
            value = np.broadcast_to(value, shape)
        except ValueError:
            raise ValueError(f"Autopilot: {name} has shape {value.shape}, expected (B, V) = {shape}") from None
    if value.ndim != 2:
        raise ValueError(f"Autopilot: {name} must have shape (B, V), got {value.shape}")
    if not np.isfinite(value).all():
        raise ValueError(f"Autopilot: {name} contains NaN or inf")
    return value.copy()


class Autopilot:
    """Batched course and speed autopilot producing normalised actions [δ, τ] (see the module docstring).

    Args:
        length: Vessel length L (m), shape (B, V); sets the Froude scaling of the gains.
        max_speed: Calm-water top speed u_max (m/s), shape (B, V) (:func:`hull_max_speed`).
        config: Gains; defaults to ``AutopilotConfig()``.
        dt: Control time step (s), the interval between calls.

    Attributes:
        heading_kd, heading_ki, speed_ki: The Froude-scaled gains of each vessel (s, 1/s, 1/s), shape (B, V).
        heading_integral: ∫ e dt (rad·s), shape (B, V).
        speed_integral: ∫ ê_u dt (s), shape (B, V).
    """

    def __init__(self, length, max_speed, config: AutopilotConfig | None = None, dt: float = 0.1):
        check_range("Autopilot", "dt", dt, 0, 10, low_open=True, unit="s")
        self.config = config or AutopilotConfig()
        self.dt = float(dt)
        self.length = _as_batch("length", length)
        self.max_speed = _as_batch("max_speed", max_speed, self.length.shape)
        for name, value in (("length", self.length), ("max_speed", self.max_speed)):
            if (value <= 0).any():
                raise ValueError(f"Autopilot: {name} must be > 0 everywhere, got min {value.min()!r}")
        self.heading_integral = np.zeros(self.length.shape)
        self.speed_integral = np.zeros(self.length.shape)
        self._scale_gains()

    @classmethod
    def from_world(cls, world, config: AutopilotConfig | None = None) -> Autopilot:
        """An autopilot for every vessel slot of ``world`` (a :class:`usv_mj.sim.world.World`), its hulls included."""
        return cls(world.hull.length, hull_max_speed(world.hull), config, world.control_dt)

    @property
    def shape(self) -> tuple[int, int]:
        """(B, V)."""
        return self.length.shape

    def _scale_gains(self) -> None:
        scale = froude_time_scale(self.length)
        c = self.config
        self.heading_kd = c.heading_kd * scale
        self.heading_ki = c.heading_ki / scale
        self.speed_ki = c.speed_ki / scale

    def reset(self, ids=None, max_speed=None, length=None) -> None:
        """Clear the integrators of sims ``ids`` (default all), optionally with new hulls ((n, V) arrays)."""
        ids = slice(None) if ids is None else np.asarray(ids, dtype=np.int64).reshape(-1)
        if max_speed is not None:
            self.max_speed[ids] = np.broadcast_to(np.asarray(max_speed, float), self.max_speed[ids].shape)
        if length is not None:
            self.length[ids] = np.broadcast_to(np.asarray(length, float), self.length[ids].shape)
            self._scale_gains()
        self.heading_integral[ids] = 0.0
        self.speed_integral[ids] = 0.0

    def measured_course(self, eta: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """The angle the heading loop tracks (rad): ψ, or the course over ground χ (module docstring), (B, V)."""
        psi = eta[..., 2]
        if not self.config.track_course_over_ground:
            return psi
        u, v = nu[..., 0], nu[..., 1]
        moving = np.hypot(u, v) > self.config.cog_min_speed_fraction * self.max_speed
        return np.where(moving, wrap_pi(psi + np.arctan2(v, u)), psi)

    def __call__(self, eta: np.ndarray, nu: np.ndarray, course: np.ndarray, speed: np.ndarray,
                 active: np.ndarray | None = None) -> np.ndarray:
        """One control step: actions [δ, τ] in [-1, 1], shape (B, V, 2).

        Args:
            eta: Pose [north, east, ψ] (m, m, rad), (B, V, 3).
            nu: Body velocities [u, v, r] (m/s, m/s, rad/s; FRD), (B, V, 3).
            course: Desired heading or course (rad, clockwise from north), (B, V).
            speed: Desired surge speed (m/s), (B, V); clipped to [0, u_max].
            active: Which slots the autopilot drives, (B, V) bool; the integrators of the others hold.
        """
        shape = self.shape
        eta, nu = np.asarray(eta, float), np.asarray(nu, float)
        if eta.shape != (*shape, 3) or nu.shape != (*shape, 3):
            raise ValueError(f"Autopilot: eta and nu must have shape {(*shape, 3)}, got {eta.shape} and {nu.shape}")
        course, speed = _batch(course, shape, float), _batch(speed, shape, float)  # speed clipped by the kernel
        if not _commands_valid(course, speed):
            raise ValueError("Autopilot: desired course or speed contains NaN or inf")
        active = np.ones(shape, bool) if active is None else _batch(active, shape, bool)
        c = self.config
        gains = np.array([c.heading_kp, np.deg2rad(c.integral_zone_deg), c.speed_kp, self.dt, c.cog_min_speed_fraction])
        eta, nu = np.ascontiguousarray(eta), np.ascontiguousarray(nu)
        action = np.empty((*shape, 2))
        _control(eta, nu, course, speed, active, self.max_speed, self.heading_kd, self.heading_ki, self.speed_ki,
                 gains, c.track_course_over_ground, self.heading_integral, self.speed_integral, action)
        return action


def _batch(value, shape: tuple[int, int], dtype) -> np.ndarray:
    """``value`` as a C-contiguous (B, V) array of ``dtype`` (broadcast where needed)."""
    array = np.asarray(value, dtype)
    return np.ascontiguousarray(array if array.shape == shape else np.broadcast_to(array, shape))


@njit
def _commands_valid(course, speed) -> bool:
    """Whether every desired course is finite and no desired speed is NaN (±inf speeds clip to [0, u_max])."""
    for b in range(course.shape[0]):
        for j in range(course.shape[1]):
            if not math.isfinite(course[b, j]) or math.isnan(speed[b, j]):
                return False
    return True


@njit
def _saturated_loop(error, raw, integral, increment, bound, integrate):
    """The anti-windup rule (module docstring): the new integral of one loop with output ``raw``."""
    winding = abs(raw) >= 1.0 and _sign(error) == _sign(raw)
    return min(max(integral + increment, -bound), bound) if integrate and not winding else integral


@njit
def _sign(x):
    """np.sign of one value: -1, 0 or 1 (0 for NaN)."""
    return 1 if x > 0.0 else (-1 if x < 0.0 else 0)


@njit
def _control(eta, nu, course, speed, active, max_speed, heading_kd, heading_ki, speed_ki, gains, track_cog,
             heading_integral, speed_integral, action):
    """:meth:`Autopilot.__call__` of every (sim, slot): actions [δ, τ] into ``action`` (B, V, 2), in place.

    ``gains`` holds k_p (heading), the integral zone (rad), k_p (speed), dt (s) and the course-over-ground speed
    fraction; ``heading_kd`` (s), ``heading_ki``, ``speed_ki`` (1/s) and ``max_speed`` (m/s) are (B, V). The
    integrators of the active slots advance; inactive slots get a zero action.
    """
    kp, zone, speed_kp, dt, cog_fraction = gains
    for b in range(eta.shape[0]):
        for j in range(eta.shape[1]):
            if not active[b, j]:
                action[b, j, 0] = action[b, j, 1] = 0.0
                continue
            psi, u, v, r = eta[b, j, 2], nu[b, j, 0], nu[b, j, 1], nu[b, j, 2]
            measured = psi
            if track_cog and math.hypot(u, v) > cog_fraction * max_speed[b, j]:
                measured = wrap_angle(psi + math.atan2(v, u))
            # Heading loop: δ = k_p e + k_i ∫ e dt - k_d r.
            error = wrap_angle(course[b, j] - measured)
            ki, kd = heading_ki[b, j], heading_kd[b, j]
            raw = kp * error + ki * heading_integral[b, j] - kd * r
            integral = _saturated_loop(error, raw, heading_integral[b, j], error * dt, 1.0 / max(ki, 1e-12),
                                       abs(error) < zone)
            heading_integral[b, j] = integral
            action[b, j, 0] = min(max(kp * error + ki * integral - kd * r, -1.0), 1.0)
            # Speed loop: τ = u_d / u_max + k_p ê_u + k_i ∫ ê_u dt.
            top = max_speed[b, j]
            target = min(max(speed[b, j], 0.0), top)
            error = (target - u) / top
            feed_forward = target / top
            ki = speed_ki[b, j]
            raw = feed_forward + speed_kp * error + ki * speed_integral[b, j]
            integral = _saturated_loop(error, raw, speed_integral[b, j], error * dt, 1.0 / max(ki, 1e-12), True)
            speed_integral[b, j] = integral
            action[b, j, 1] = min(max(feed_forward + speed_kp * error + ki * integral, -1.0), 1.0)


def settling_figures(classes=("otter", "usv16", "workboat", "ferry"), step_deg: float = 60.0,
                     speeds: tuple[float, float] = (0.6, 0.8), duration: float = 10.0,
                     config: AutopilotConfig | None = None) -> dict[str, dict[str, float]]:
    """Measure the step response quoted in the module docstring, per vessel class.

    Each class starts heading north at ``speeds[0]`` u_max in steady state and is commanded ``step_deg`` and
    ``speeds[1]`` u_max (the classes run side by side, 5 km apart, in one World of default physics) for
    ``duration`` · sqrt(L / 2 m) seconds.

    Returns:
        Per class: ``overshoot_deg``, ``settling_time_s`` (the last time the heading is more than 2° off),
        ``speed_settling_time_s`` (the last time the surge speed is more than 3 % off), both also divided by
        the Froude time scale (``*_scaled``), and ``final_speed_error`` (fraction of the target).
    """
    from usv_mj.vessels import get_vessel
    from usv_mj.sim.world import World

    vessels = [get_vessel(name) for name in classes]
    world = World(vessels)
    u_max = np.array([p.max_speed for p in vessels])
    eta = np.zeros((1, len(vessels), 3))
    eta[..., 1] = 5000.0 * np.arange(len(vessels))
    nu = np.zeros_like(eta)
    nu[..., 0] = speeds[0] * u_max
    shaft = np.repeat((np.array([p.n_max for p in vessels]) * np.sqrt(speeds[0]))[None, :, None], 2, axis=2)
    world.reset(eta=eta, nu=nu, shaft_speed=shaft)
    autopilot = Autopilot.from_world(world, config)
    scale = froude_time_scale([p.length for p in vessels])
    steps = int(round(duration * scale.max() / world.control_dt))
    heading, surge = np.zeros((steps, len(vessels))), np.zeros((steps, len(vessels)))
    for k in range(steps):
        world.step(action=autopilot(world.eta(), world.nu(), np.deg2rad(step_deg), speeds[1] * u_max))
        heading[k], surge[k] = np.rad2deg(world.heading_unwrapped()[0]), world.nu()[0, :, 0]
    time = world.control_dt * np.arange(1, steps + 1)
    figures = {}
    for j, params in enumerate(vessels):
        window = time <= duration * scale[j]
        error = heading[window, j] - step_deg
        speed_error = (surge[window, j] - speeds[1] * u_max[j]) / (speeds[1] * u_max[j])

        def last_outside(bad: np.ndarray) -> float:
            return float(time[window][bad].max()) if bad.any() else 0.0

        settle, speed_settle = last_outside(np.abs(error) > 2.0), last_outside(np.abs(speed_error) > 0.03)
        figures[params.name] = {
            "overshoot_deg": round(float(max(error.max(), 0.0)), 3),
            "settling_time_s": round(settle, 2), "settling_time_scaled": round(settle / float(scale[j]), 3),
            "speed_settling_time_s": round(speed_settle, 2),
            "speed_settling_time_scaled": round(speed_settle / float(scale[j]), 3),
            "final_speed_error": round(float(abs(speed_error[-1])), 5),
        }
    return figures
