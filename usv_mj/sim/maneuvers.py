"""Standard manoeuvring trials (speed, turning circle, zig-zag, drift) for any vessel (issue #2, §4).

Every trial starts from rest at the origin heading north and runs the vessels of a list side by side
as separate slots of one sim (10 km apart, so they never meet), each with its own duration scaled
by Froude's time scale sqrt(L / 2 m) from the Otter's. Commands are shaft speeds [n_port,
n_starboard] in rad/s, or the paper's normalised action [δ, τ] (:mod:`usv_mj.vessels.allocation`).
Outputs use nautical frames: north/east in m, heading clockwise from north in deg, v and r positive to
starboard. Definitions:

* speed: steady u (mean over the last 10 % of the run); t63 and t90 the first times u reaches 63 %
  and 90 % of it (linear interpolation between control steps).
* turning: steady u, v, r over the last 20 %; radius U / |r|; advance the distance along the initial
  heading when the heading has changed by 90 deg; tactical diameter the transfer (lateral offset) when
  it has changed by 180 deg (both measured from the start point, since the trial starts from rest).
* zigzag A: 30 s (Froude-scaled) straight at (NH, NH), then (NH, NL) until the heading has changed by
  +A, then (NL, NH) until -A, and so on; overshoots are the peak heading changes beyond +-A after the
  first and second switch; switch times are measured from the start of the zig-zag phase.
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
    current_speed: float = 0.0
    """m/s; the drift trial uses 0.5 m/s if left at 0."""
    current_direction_deg: float = 90.0
    """Direction the current flows toward (deg, clockwise from north)."""
    duration: float | None = None
    """s; None: the trial's default scaled per vessel."""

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
        if not (np.isfinite(self.current_speed) and 0.0 <= self.current_speed <= 5.0):
            raise ValueError(f"current_speed = {self.current_speed!r} must be in [0, 5] m/s")
        if not np.isfinite(self.current_direction_deg):
            raise ValueError("current_direction_deg must be finite")
        if self.duration is not None and not (np.isfinite(self.duration) and 1.0 <= self.duration <= 36000.0):
            raise ValueError(f"duration = {self.duration!r} must be in [1, 36000] s")


@dataclasses.dataclass
class TrialResult:
    vessel: str
    spec: TrialSpec
    metrics: dict
    trajectory: dict[str, np.ndarray]
    """Columns t, north, east, heading_deg, u, v, r_deg_s, n1, n2."""

    def report(self) -> dict:
        current = self.spec.current_speed or (0.5 if self.spec.trial == "drift" else 0.0)
        return {"trial": self.spec.trial, "vessel": self.vessel, **self.metrics,
                "duration": float(self.trajectory["t"][-1]),
                "current_speed": current, "current_direction_deg": self.spec.current_direction_deg}


def _commands(spec: TrialSpec, vessels: Sequence[VesselParams]) -> tuple[np.ndarray, np.ndarray]:
    """High and low shaft speeds per vessel (V, 2) for the trial: (command, alternate command)."""
    if spec.shaft_speeds is not None:
        n1, n2 = spec.shaft_speeds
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
    """Run one trial for each vessel (side by side, one sim) and return a result per vessel."""
    vessels = list(vessels)
    time_scale = np.sqrt(np.array([p.length for p in vessels]) / 2.0)
    durations = spec.duration * np.ones(len(vessels)) if spec.duration else BASE_DURATION[spec.trial] * time_scale
    current_speed = spec.current_speed or (0.5 if spec.trial == "drift" else 0.0)
    config = WorldConfig(physics=PhysicsConfig(),
                         current=CurrentConfig(speed=current_speed, direction_deg=spec.current_direction_deg),
                         sensors=SensorConfig(sigma_position=0.0, sigma_heading_deg=0.0))
    world = World(vessels, num_sims=1, config=config)
    start = np.zeros((1, len(vessels), 3))
    start[0, :, 1] = SLOT_SPACING * np.arange(len(vessels))
    world.reset(eta=start)
    high, low = _commands(spec, vessels)
    if spec.trial == "drift":
        high = low = np.zeros_like(high)
    steps = int(np.ceil(durations.max() / world.control_dt))
    psi0 = world.heading_unwrapped()[0].copy()
    run_up = ZIGZAG_RUN_UP * time_scale
    phase = np.zeros(len(vessels), dtype=int)  # zigzag: 0 run-up, 1 turning to +A, 2 turning to -A
    switches: list[list[float]] = [[] for _ in vessels]
    angle = np.deg2rad(spec.angle_deg)
    columns = {k: np.zeros((steps + 1, len(vessels))) for k in ("t", "north", "east", "heading_deg", "u", "v",
                                                                 "r_deg_s", "n1", "n2")}

    def record(k: int) -> None:
        eta, nu, shaft = world.eta()[0], world.nu()[0], world.shaft_speed()[0]
        columns["t"][k] = world.time[0]
        columns["north"][k], columns["east"][k] = eta[:, 0], eta[:, 1] - start[0, :, 1]
        columns["heading_deg"][k] = np.rad2deg(world.heading_unwrapped()[0])
        columns["u"][k], columns["v"][k], columns["r_deg_s"][k] = nu[:, 0], nu[:, 1], np.rad2deg(nu[:, 2])
        columns["n1"][k], columns["n2"][k] = shaft[:, 0], shaft[:, 1]

    record(0)
    for k in range(steps):
        command = high
        if spec.trial == "zigzag":
            t = world.time[0]
            change = world.heading_unwrapped()[0] - psi0
            start_zigzag = (phase == 0) & (t >= run_up)
            phase[start_zigzag] = 1
            for i in np.flatnonzero(((phase == 1) & (change >= angle)) | ((phase == 2) & (change <= -angle))):
                switches[i].append(t - run_up[i])
                phase[i] = 3 - phase[i]
            straight = np.tile(high[:, :1], (1, 2))
            command = np.where((phase == 0)[:, None], straight, np.where((phase == 1)[:, None], high, low))
        world.step(shaft_speed=command[None])
        record(k + 1)

    results = []
    for i, vessel in enumerate(vessels):
        n = int(np.ceil(durations[i] / world.control_dt)) + 1
        trajectory = {name: values[:n, i].copy() for name, values in columns.items()}
        metrics = _metrics(spec, trajectory, switches[i], run_up[i], angle)
        results.append(TrialResult(vessel.name, spec, metrics, trajectory))
    return results


def _first_crossing(t: np.ndarray, x: np.ndarray, level: float) -> float | None:
    above = np.flatnonzero(x >= level)
    if len(above) == 0:
        return None
    k = above[0]
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (level - x[k - 1]) / (x[k] - x[k - 1]) * (t[k] - t[k - 1]))


def _metrics(spec: TrialSpec, tr: dict, switches: list[float], run_up: float, angle: float) -> dict:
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
        a = np.rad2deg(angle)
        overshoots = []
        for j, t_switch in enumerate(switches[:2]):
            window = (t >= t_switch + run_up) & (t < (switches[j + 1] + run_up if j + 1 < len(switches) else np.inf))
            peak = change[window].max() if j % 2 == 0 else -change[window].min()
            overshoots.append(float(peak - a))
        overshoots += [None] * (2 - len(overshoots))
        times = [*switches[:2], None, None][:2]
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
