"""Standard manoeuvring trials (speed, turning circle, zig-zag, drift) for any vessel.

Every trial starts from rest at the origin heading north and runs the vessels of a list side by side
as separate slots of one sim (10 km apart, so they never meet), each with its own duration scaled
by Froude's time scale sqrt(L / 2 m) from the Otter's. Commands are shaft speeds [n_port,
n_starboard] in rad/s, or the paper's normalised action [δ, τ] (:mod:`usv_mj.vessels.allocation`).
Outputs use nautical frames: north/east in m, heading clockwise from north in deg, v and r positive to
starboard.

Resolution: a trial steps the world one physics sub-step at a time (``TrialSpec.physics.timestep``), whatever
the decision period, and the zig-zag reverses its command when the heading crosses the target, as the ITTC
procedure prescribes (ITTC Recommended Procedure 7.5-04-02-01, Full Scale Manoeuvring Trials, §2.2.2; IMO
MSC.137(76)): at the crossing time interpolated inside the sub-step (:class:`_ZigZag`). Deciding at the next
10 Hz step instead executes up to 0.1 s late, which adds up to 1.3 deg to the Otter's first overshoot. The
returned trajectory is sampled at the decision period (``TrialSpec.physics.control_timestep``); the metrics
come from the sub-step series. Definitions:

* speed: steady u (mean over the last 10 % of the run); t63 and t90 the first times u reaches 63 %
  and 90 % of it (linear interpolation between sub-steps).
* turning: steady u, v, r over the last 20 %; radius U / |r|; advance the distance along the initial
  heading when the heading has changed by 90 deg; tactical diameter the transfer (lateral offset) when
  it has changed by 180 deg (both measured from the start point, since the trial starts from rest).
* zigzag A: 30 s (Froude-scaled) straight at (NH, NH), then (NH, NL) until the heading has changed by
  +A, then (NL, NH) until -A, and so on; overshoots are the peak heading changes beyond +-A after the
  first and second switch; switch (execute) times are measured from the start of the zig-zag phase.
* drift: propellers stopped in a current; ground speed and course (deg toward, clockwise from north)
  over the last 20 %.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from usv_mj.sim.currents import CurrentConfig
from usv_mj.sim.model import PhysicsConfig
from usv_mj.sim.sensors import SensorConfig
from usv_mj.vessels.allocation import action_to_shaft_speeds
from usv_mj.vessels.params import VesselParams
from usv_mj.sim.world import World, WorldConfig

TRIALS = ("speed", "turning", "zigzag", "drift")
#: Default durations of the Otter (s); other vessels scale them by sqrt(L / 2 m).
BASE_DURATION = {"speed": 40.0, "turning": 120.0, "zigzag": 80.0, "drift": 60.0}
#: Default commands (normalised actions [δ, τ]) when neither shaft speeds nor an action is given.
DEFAULT_ACTION = {"speed": (0.0, 1.0), "turning": (0.3, 0.7), "zigzag": (0.5, 0.5), "drift": (0.0, 0.0)}
ZIGZAG_RUN_UP = 30.0  # s, for the Otter
SLOT_SPACING = 10_000.0  # m between vessels run side by side


@dataclasses.dataclass(frozen=True)
class TrialSpec:
    """One trial, validated on construction."""

    trial: str
    shaft_speeds: tuple[float, float] | None = None
    """(N1, N2) in rad/s: port and starboard shafts (zigzag: NH, NL)."""
    action: tuple[float, float] | None = None
    """(δ, τ) in [-1, 1] instead of shaft speeds (zigzag: δ is the switching amplitude)."""
    angle_deg: float = 10.0
    """Zig-zag heading change A (deg)."""
    current_speed: float | None = None
    """m/s in [0, 5]; None: 0.5 m/s for the drift trial, still water otherwise (an explicit 0 is still water)."""
    current_direction_deg: float = 90.0
    """Direction the current flows toward (deg, clockwise from north)."""
    duration: float | None = None
    """s; None: the trial's default scaled per vessel (rounded up to whole decision periods)."""
    physics: PhysicsConfig = dataclasses.field(default_factory=PhysicsConfig)
    """Physics sub-step (the resolution of every event and measured time) and decision period (the sampling
    period of the returned trajectory); the defaults are the tasks' (0.02 s, 10 Hz)."""

    def __post_init__(self) -> None:
        if self.trial not in TRIALS:
            raise ValueError(f"trial {self.trial!r} is unknown; available trials: {', '.join(TRIALS)}")
        if self.shaft_speeds is not None and self.action is not None:
            raise ValueError("give either shaft_speeds or action, not both")
        for name in ("shaft_speeds", "action"):
            value = getattr(self, name)
            if value is not None and (len(value) != 2 or not np.isfinite(value).all()):
                raise ValueError(f"{name} = {value!r} must be two finite numbers")
        if self.action is not None and not np.all(np.abs(self.action) <= 1.0):
            raise ValueError(f"action = {self.action!r} must lie in [-1, 1]")
        if not 0.0 < self.angle_deg <= 90.0:
            raise ValueError(f"angle_deg = {self.angle_deg!r} must be in (0, 90]")
        if self.current_speed is not None and not (np.isfinite(self.current_speed)
                                                   and 0.0 <= self.current_speed <= 5.0):
            raise ValueError(f"current_speed = {self.current_speed!r} must be in [0, 5] m/s")
        if not np.isfinite(self.current_direction_deg):
            raise ValueError("current_direction_deg must be finite")
        if self.duration is not None and not (np.isfinite(self.duration) and 1.0 <= self.duration <= 36000.0):
            raise ValueError(f"duration = {self.duration!r} must be in [1, 36000] s")
        if not isinstance(self.physics, PhysicsConfig):
            raise ValueError(f"physics = {self.physics!r} must be a PhysicsConfig")

    @property
    def current(self) -> float:
        """The current speed the trial runs in (m/s): ``current_speed``, or its default when None."""
        return (0.5 if self.trial == "drift" else 0.0) if self.current_speed is None else float(self.current_speed)


@dataclasses.dataclass
class TrialResult:
    vessel: str
    spec: TrialSpec
    metrics: dict
    trajectory: dict[str, np.ndarray]
    """Columns t, north, east, heading_deg, u, v, r_deg_s, n1, n2."""

    def report(self) -> dict:
        current = self.spec.current
        return {"trial": self.spec.trial, "vessel": self.vessel, **self.metrics,
                "duration": float(self.trajectory["t"][-1]),
                "current_speed": current, "current_direction_deg": self.spec.current_direction_deg}


def _commands(spec: TrialSpec, vessels: Sequence[VesselParams]) -> tuple[np.ndarray, np.ndarray]:
    """High and low shaft speeds per vessel (V, 2) for the trial: (command, alternate command)."""
    if spec.shaft_speeds is not None:
        n1, n2 = spec.shaft_speeds
        for p in vessels:  # refused, not clipped: a trial reports what it was asked to run
            if not (p.n_min <= n1 <= p.n_max and p.n_min <= n2 <= p.n_max):
                raise ValueError(f"shaft_speeds = ({n1:g}, {n2:g}) rad/s must lie within {p.name}'s shaft range "
                                 f"[{p.n_min:g}, {p.n_max:g}] rad/s")
        high = np.tile([n1, n2], (len(vessels), 1))
        return high, high[:, ::-1].copy()
    delta, tau = spec.action if spec.action is not None else DEFAULT_ACTION[spec.trial]
    k_f = np.array([p.k_forward for p in vessels])
    k_r = np.array([p.k_reverse for p in vessels])
    n_min, n_max = np.array([p.n_min for p in vessels]), np.array([p.n_max for p in vessels])
    starboard = action_to_shaft_speeds(np.tile([delta, tau], (len(vessels), 1)), k_f, k_r, n_min, n_max)
    port = action_to_shaft_speeds(np.tile([-delta, tau], (len(vessels), 1)), k_f, k_r, n_min, n_max)
    return starboard, port


def run_trial(spec: TrialSpec, vessels: Sequence[VesselParams]) -> list[TrialResult]:
    """Run one trial for each vessel (side by side, one sim) and return a result per vessel.

    The world steps one physics sub-step per call (its decision period set to the sub-step), so the zig-zag
    switches where the heading crosses +-A (:class:`_ZigZag`); the decision period ``spec.physics.control_timestep``
    only sets the sampling of the returned trajectory.
    """
    vessels = list(vessels)
    physics = spec.physics
    time_scale = np.sqrt(np.array([p.length for p in vessels]) / 2.0)
    durations = spec.duration * np.ones(len(vessels)) if spec.duration else BASE_DURATION[spec.trial] * time_scale
    # Whole decision periods per vessel (the last trajectory sample is the end of the run), in sub-steps.
    samples = np.ceil(durations / physics.control_timestep - 1e-9).astype(int)
    steps = samples * physics.substeps
    current_speed = spec.current
    config = WorldConfig(physics=dataclasses.replace(physics, control_timestep=physics.timestep),
                         current=CurrentConfig(speed=current_speed, direction_deg=spec.current_direction_deg),
                         sensors=SensorConfig(sigma_position=0.0, sigma_heading_deg=0.0))
    world = World(vessels, num_sims=1, config=config)
    start = np.zeros((1, len(vessels), 3))
    start[0, :, 1] = SLOT_SPACING * np.arange(len(vessels))
    world.reset(eta=start)
    high, low = _commands(spec, vessels)
    if spec.trial == "drift":
        high = low = np.zeros_like(high)
    command, psi0 = high, world.heading_unwrapped()[0].copy()
    zigzag = None
    if spec.trial == "zigzag":
        lag = np.array([p.shaft_time_constant for p in vessels])
        zigzag = _ZigZag(high, low, ZIGZAG_RUN_UP * time_scale, np.deg2rad(spec.angle_deg), lag, physics.timestep)
    columns = {k: np.zeros((steps.max() + 1, len(vessels))) for k in ("t", "north", "east", "heading_deg", "u",
                                                                       "v", "r_deg_s", "n1", "n2")}

    def record(k: int) -> None:
        eta, nu, shaft = world.eta()[0], world.nu()[0], world.shaft_speed()[0]
        columns["t"][k] = world.time[0]
        columns["north"][k], columns["east"][k] = eta[:, 0], eta[:, 1] - start[0, :, 1]
        columns["heading_deg"][k] = np.rad2deg(world.heading_unwrapped()[0])
        columns["u"][k], columns["v"][k], columns["r_deg_s"][k] = nu[:, 0], nu[:, 1], np.rad2deg(nu[:, 2])
        columns["n1"][k], columns["n2"][k] = shaft[:, 0], shaft[:, 1]

    record(0)
    for k in range(steps.max()):
        if zigzag is not None:
            command = zigzag.command(k, world.time[0], world.heading_unwrapped()[0] - psi0, world.nu()[0, :, 2])
        world.step(shaft_speed=command[None])
        record(k + 1)

    results = []
    for i, vessel in enumerate(vessels):
        series = {name: values[: steps[i] + 1, i].copy() for name, values in columns.items()}
        metrics = _metrics(spec, series, zigzag.switches(i) if zigzag else [])
        trajectory = {name: values[:: physics.substeps] for name, values in series.items()}
        results.append(TrialResult(vessel.name, spec, metrics, trajectory))
    return results


class _ZigZag:
    """The zig-zag's commands, sub-step by sub-step, vectorised over the vessels.

    Each sub-step of length h starts with the heading change psi - psi0 and the yaw rate r of every vessel. A
    vessel turning toward +-A whose heading crosses the target within the coming sub-step (by linear
    extrapolation with r, at the fraction f of the sub-step; f = 0 once it has crossed) switches there: the
    sub-step's constant command is the zero-order-hold equivalent of a switch at t + f h, the blend
    n_old + w (n_new - n_old) with w = (1 - exp(-(1 - f) h / T_n)) / (1 - exp(-h / T_n)), whose exact first-order
    shaft lag (time constant T_n) ends the sub-step where a switch at t + f h would. From the next sub-step on,
    the command is the new one.

    Args:
      high, low: the (NH, NL) and (NL, NH) shaft speeds (rad/s), (V, 2).
      run_up: duration of the straight approach at (NH, NH) per vessel (s), (V,).
      angle: the heading change A (rad).
      lag: shaft time constants T_n (s), (V,).
      h: the physics sub-step (s).
    """

    SWITCHES = 3  # the first three executes bound the first two overshoot windows

    def __init__(self, high, low, run_up, angle, lag, h):
        self.high, self.low, self.run_up, self.angle, self.lag, self.h = high, low, run_up, angle, lag, h
        self.straight = np.tile(high[:, :1], (1, 2))
        self.phase = np.zeros(len(run_up), dtype=int)  # 0: run-up, 1: turning to +A, 2: turning to -A
        self.start = np.full(len(run_up), np.nan)  # time of the first execute (s)
        self.steps = np.full((len(run_up), self.SWITCHES), -1)  # sub-step of each switch
        self.times = np.full((len(run_up), self.SWITCHES), np.nan)  # time of each switch (s)
        self.count = np.zeros(len(run_up), dtype=int)

    def _phase_command(self) -> np.ndarray:
        turning = np.where((self.phase == 1)[:, None], self.high, self.low)
        return np.where((self.phase == 0)[:, None], self.straight, turning)

    def command(self, k: int, t: float, change: np.ndarray, rate: np.ndarray) -> np.ndarray:
        """Shaft speeds (V, 2) for sub-step ``k`` starting at time ``t`` (s), given the heading change (rad) and
        the yaw rate r (rad/s) of every vessel."""
        starting = (self.phase == 0) & (t >= self.run_up)
        self.phase[starting], self.start[starting] = 1, t
        sign = np.where(self.phase == 1, 1.0, -1.0)
        remaining = sign * self.angle - change  # heading change still to go (rad)
        with np.errstate(divide="ignore", invalid="ignore"):
            fraction = np.where(sign * remaining <= 0.0, 0.0, remaining / (rate * self.h))
        switch = (self.phase > 0) & (fraction >= 0.0) & (fraction < 1.0)
        logged = switch & (self.count < self.SWITCHES)
        self.steps[logged, self.count[logged]] = k
        self.times[logged, self.count[logged]] = t + fraction[logged] * self.h
        self.count += switch
        old = self._phase_command()
        self.phase[switch] = 3 - self.phase[switch]
        new = self._phase_command()
        hold = np.clip(fraction, 0.0, 1.0) * self.h
        weight = np.where(switch, np.expm1(-(self.h - hold) / self.lag) / np.expm1(-self.h / self.lag), 1.0)
        return old + weight[:, None] * (new - old)

    def switches(self, i: int) -> list[tuple[int, float]]:
        """The switches of vessel ``i``: (sub-step, time since the first execute in s), at most three."""
        return [(int(k), float(t - self.start[i])) for k, t in zip(self.steps[i], self.times[i]) if k >= 0]


def _first_crossing(t: np.ndarray, x: np.ndarray, level: float) -> float | None:
    above = np.flatnonzero(x >= level)
    if len(above) == 0:
        return None
    k = above[0]
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (level - x[k - 1]) / (x[k] - x[k - 1]) * (t[k] - t[k - 1]))


def _metrics(spec: TrialSpec, tr: dict, switches: list[tuple[int, float]]) -> dict:
    """The trial's figures from its sub-step series ``tr``; ``switches`` are the zig-zag's first switches
    (sub-step, time since the first execute in s)."""
    t = tr["t"]
    tail = slice(int(0.8 * len(t)), None)
    if spec.trial == "speed":
        u_ss = float(tr["u"][int(0.9 * len(t)):].mean())
        return {"u": u_ss, "t63": _first_crossing(t, tr["u"], 0.63 * u_ss),
                "t90": _first_crossing(t, tr["u"], 0.9 * u_ss)}
    if spec.trial == "turning":
        u, v, r = (float(tr[k][tail].mean()) for k in ("u", "v", "r_deg_s"))
        change = np.abs(tr["heading_deg"] - tr["heading_deg"][0])
        # Initial heading is north: advance along north, transfer along east (sign of the turn).
        t90 = np.flatnonzero(change >= 90.0)
        t180 = np.flatnonzero(change >= 180.0)
        return {"u": u, "v": v, "r_deg_s": r,
                "radius": float(np.hypot(u, v) / abs(np.deg2rad(r))) if abs(r) > 1e-9 else None,
                "advance": float(tr["north"][t90[0]]) if len(t90) else None,
                "tactical_diameter": float(abs(tr["east"][t180[0]])) if len(t180) else None}
    if spec.trial == "zigzag":
        change = tr["heading_deg"] - tr["heading_deg"][0]
        overshoots, times = [None, None], [None, None]
        for j, (k, t_switch) in enumerate(switches[:2]):
            window = change[k: switches[j + 1][0] if j + 1 < len(switches) else None]
            overshoots[j] = float((window.max() if j % 2 == 0 else -window.min()) - spec.angle_deg)
            times[j] = t_switch
        return {"first_overshoot_deg": overshoots[0], "second_overshoot_deg": overshoots[1],
                "t_first_execute": times[0], "t_second_execute": times[1]}
    # drift
    north_dot = np.gradient(tr["north"], t)[tail].mean()
    east_dot = np.gradient(tr["east"], t)[tail].mean()
    return {"ground_speed": float(np.hypot(north_dot, east_dot)),
            "course_deg": float(np.rad2deg(np.arctan2(east_dot, north_dot)) % 360.0)}


def write_trajectory_csv(path, trajectory: dict[str, np.ndarray]) -> None:
    """Write a trajectory as CSV with columns t, north, east, heading_deg, u, v, r_deg_s, n1, n2."""
    names = list(trajectory)
    data = np.column_stack([trajectory[k] for k in names])
    np.savetxt(path, data, delimiter=",", header=",".join(names), comments="", fmt="%.6g")
