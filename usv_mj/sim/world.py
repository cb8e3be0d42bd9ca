"""The batched simulator core: B sims of V vessels on ``mujoco.batch.Batch``.

One control step (``PhysicsConfig.control_timestep``, 0.1 s by default) holds ``substeps`` physics
sub-steps (0.01 s each). Before every sub-step the core recomputes, in compiled loops over all (B, V)
vessels (:mod:`usv_mj.jit`, into preallocated work arrays), Fossen's body acceleration nu_dot
(:mod:`usv_mj.sim.hydrodynamics`) from the current state, the lagged shaft speeds (MuJoCo's ``act``), the
current and the wind, converts it to the generalized acceleration q_ddot of the planar joints, and writes

    qfrc_applied = M_mj(q) q_ddot + c_mj(q, q_dot)

so that MuJoCo's own dynamics (M_mj q_ddot + c = qfrc_applied) reproduce Fossen's acceleration
exactly. M_mj and the bias c are the planar rigid-body terms of the MJCF body (mass m, CG x_g ahead
of the origin, yaw inertia I_g), written analytically and tested against ``mj_fullM``/``mj_rne``.
Contacts, when they occur, act on the rigid body only (added mass ignored); contacts end episodes.

Nothing is clipped or silently reset: commands of another shape or outside their ranges, and reset states outside
physical ranges, raise a ValueError naming the field and range; a non-finite state or a MuJoCo warning (MuJoCo's
own reset of a sim that blew up) raises :class:`PhysicsError` naming the sim and vessel (:mod:`usv_mj.sim.guards`).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence

import mujoco
import mujoco.batch
import numpy as np

from usv_mj import frames
from usv_mj.sim.currents import CurrentConfig, CurrentField
from usv_mj.sim.guards import PhysicsError, check_reset_state, install_warning_handler, warning_error
from usv_mj.sim.hydrodynamics import HullArrays, joint_acceleration_into
from usv_mj.jit import njit
from usv_mj.sim.model import PhysicsConfig, build_model, geometry_scale, vessel_prefix
from usv_mj.sim.randomization import RandomizationConfig
from usv_mj.sim.sensors import SensorConfig, SensorReading, Sensors
from usv_mj.vessels.allocation import action_to_shaft_speeds
from usv_mj.vessels.params import VesselParams
from usv_mj.sim.weather import Weather, WeatherConfig


@dataclasses.dataclass(frozen=True)
class WorldConfig:
    physics: PhysicsConfig = dataclasses.field(default_factory=PhysicsConfig)
    current: CurrentConfig = dataclasses.field(default_factory=CurrentConfig)
    weather: WeatherConfig = dataclasses.field(default_factory=WeatherConfig)
    sensors: SensorConfig = dataclasses.field(default_factory=SensorConfig)
    randomization: RandomizationConfig = dataclasses.field(default_factory=RandomizationConfig)


_QUANTITIES = ("east position", "north position", "yaw angle", "east velocity", "north velocity", "yaw rate")


class World:
    """B sims of the vessel slots ``vessels``, stepped together.

    Args:
      vessels: one parameter set per vessel slot (V >= 1); slot 0 is the ego by convention.
      num_sims: B.
      config: physics, environment, sensors and randomisation.
      seed: seed of every stochastic quantity (randomisation, noise, gusts, current variation).
      nthread: MuJoCo batch threads (default: min(B, CPU count)).
      sim_ids: global indices of these sims for every random draw (default 0..B-1). A world with
        ``sim_ids=[k]`` reproduces sim k of a larger batch with the same seed bit for bit.
    """

    def __init__(self, vessels: Sequence[VesselParams], num_sims: int = 1, config: WorldConfig | None = None,
                 seed: int = 0, nthread: int | None = None, sim_ids: Sequence[int] | None = None):
        if not isinstance(num_sims, int | np.integer) or num_sims < 1:
            raise ValueError(f"num_sims = {num_sims!r} must be a positive integer")
        self.vessels = tuple(vessels)
        self.config = config or WorldConfig()
        self.num_sims, self.num_vessels = int(num_sims), len(self.vessels)
        self.seed = seed
        self.sim_ids = np.arange(self.num_sims) if sim_ids is None else np.asarray(sim_ids, dtype=np.int64)
        if self.sim_ids.shape != (self.num_sims,) or (self.sim_ids < 0).any():
            raise ValueError(f"sim_ids must be {self.num_sims} non-negative integers, got {sim_ids!r}")
        physics = self.config.physics
        self.dt, self.substeps = physics.timestep, physics.substeps
        self.control_dt = physics.control_timestep
        self.model = build_model(self.vessels, physics)
        nthread = nthread or min(self.num_sims, os.cpu_count() or 1)
        self.batch = mujoco.batch.Batch(self.model, nsim=self.num_sims, nthread=nthread)
        self._warnings = self.batch.warning  # (B, mjNWARNING, [lastinfo, count]), cleared by a sim's reset
        install_warning_handler()  # MuJoCo's text to logging, not MUJOCO_LOG.TXT in the user's folder

        self.slot_params = [self.vessels] * self.num_sims
        """The vessel class of each slot of each sim (B rows of V), see :meth:`assign_vessels`."""
        self._custom_classes = False
        self._top_speed, self._length = np.empty((2, self.num_sims, self.num_vessels))  # of each slot's class
        self._class_limits(np.arange(self.num_sims))
        self.hull = HullArrays.from_params(self.vessels, self.num_sims)
        self.current = CurrentField(self.config.current, self.sim_ids, seed)
        self.weather = Weather(self.config.weather, self.sim_ids, seed)
        self.sensors = Sensors(self.config.sensors, self.sim_ids, self.num_vessels, self.control_dt, seed)
        self.episode = np.zeros(self.num_sims, dtype=np.int64)
        """Episode index of each sim: domain randomisation redraws on every reset."""
        self.domain: dict[str, np.ndarray] = {}
        """The randomised quantities in force, by name: hull factors (B, V), the rest (B,)."""
        self._randomize(np.arange(self.num_sims))

        self._qpos, self._qvel = self.batch.bind("qpos"), self.batch.bind("qvel")
        self._ctrl, self._act = self.batch.bind("ctrl"), self.batch.bind("act")
        self._qfrc = self.batch.bind("qfrc_applied")
        self._qacc = self.batch.bind("qacc")  # MuJoCo's acceleration of the last sub-step (contacts included)
        self._windy = self.config.weather.wind_speed > 0.0
        self._drift = self.weather.drift_velocity()
        # Work arrays of a sub-step, per stage (start, mid-step): the joint state [x, y, theta, x_dot, y_dot,
        # theta_dot], the shaft speeds [port, starboard] and [cos psi, sin psi]; then the joint accelerations,
        # the current, the shaft commands and (wind only) the body frame and the wind force; all (k, B, V).
        shape = (self.num_sims, self.num_vessels)
        self._state, self._shafts, self._trig = (np.empty((2, k, *shape)) for k in (6, 2, 2))
        self._accel, self._water, self._command = (np.empty((k, *shape)) for k in (3, 2, 2))
        self._body, self._wind = np.empty((7, *shape)), np.empty((3, *shape))
        self._state_finite = True
        self._steps = np.zeros(self.num_sims, dtype=np.int64)  # control steps since each sim's reset
        self.reset(randomize=False)

    # ----------------------------------------------------------------------------------------------
    # Model parameters per sim.
    def assign_vessels(self, ids: Sequence[int], vessels: Sequence[Sequence[VesselParams]]) -> None:
        """Give sims ``ids`` their own vessel class per slot (one row of V parameter sets per sim).

        The hull arrays, MuJoCo masses, inertias, shaft lags and hull geometry of those sims follow; the
        sims' domain draws (if any) apply on top. Call :meth:`reset` for them afterwards.
        """
        ids = np.asarray(ids, dtype=np.int64).reshape(-1)
        rows = [tuple(row) for row in vessels]
        if len(rows) != len(ids) or any(len(row) != self.num_vessels for row in rows):
            raise ValueError(f"assign_vessels needs {len(ids)} rows of {self.num_vessels} VesselParams")
        for sim, row in zip(ids, rows):
            self.slot_params[sim] = row
        self._custom_classes = True
        self._class_limits(ids)
        self._randomize(ids, redraw=False)

    def _class_limits(self, ids: np.ndarray) -> None:
        """Calm-water top speed (m/s) and length (m) of each slot's class in sims ``ids``, for :meth:`reset`."""
        rows = [self.slot_params[i] for i in ids]
        self._top_speed[ids] = [[p.max_speed for p in row] for row in rows]
        self._length[ids] = [[p.length for p in row] for row in rows]

    def _randomize(self, ids: np.ndarray, redraw: bool = True) -> None:
        """Draw the domain of sims ``ids`` for their current episode and apply it everywhere."""
        randomization = self.config.randomization
        if randomization.enabled and redraw:
            draws = randomization.sample(self.seed, self.sim_ids[ids], self.num_vessels, self.episode[ids])
            for name, values in draws.items():
                self.domain.setdefault(name, np.zeros((self.num_sims, *values.shape[1:])))[ids] = values
            if "current_speed" in draws:
                self.current.mean_speed[ids] = draws["current_speed"]
            if "current_direction_deg" in draws:
                self.current.mean_direction[ids] = np.deg2rad(draws["current_direction_deg"])
            if "latency" in draws:
                self.sensors.latency[ids] = draws["latency"]
            if "noise_scale" in draws:
                self.sensors.noise_scale[ids] = draws["noise_scale"]
        scales = {k: v[ids] for k, v in self.domain.items() if k in RandomizationConfig.HULL}
        if scales or self._custom_classes:
            table = [self.slot_params[i] for i in ids]
            self.hull.assign_rows(ids, HullArrays.from_params(table, len(ids), scales))
            self._write_model_parameters(ids)
        self._inertia_origin = self.hull.inertia_cg + self.hull.mass * self.hull.x_g**2
        # Shaft state at mid-step under MuJoCo's exact first-order filter: act + (ctrl - act) * this.
        self._half_step_filter = 1.0 - np.exp(-0.5 * self.dt / self.hull.shaft_time_constant)

    def _write_model_parameters(self, ids: np.ndarray) -> None:
        """Write the masses, inertias, shaft lags (and hull geometry) of sims ``ids`` into their MuJoCo models."""
        model, hull = self.model, self.hull
        bodies = [model.body(vessel_prefix(i) + "hull").id for i in range(self.num_vessels)]
        mass = self.batch.expand("body_mass")
        inertia = self.batch.expand("body_inertia")
        dynprm = self.batch.expand("actuator_dynprm")
        ctrlrange, actrange = self.batch.expand("actuator_ctrlrange"), self.batch.expand("actuator_actrange")
        for j, body in enumerate(bodies):  # a loop over vessel slots (V), vectorized over sims
            # Roll and pitch inertias do not enter the planar dynamics: box estimates, as in model.py.
            length, beam = hull.length[ids, j], np.array([self.slot_params[i][j].beam for i in ids])
            inertia[ids, body, 0] = hull.mass[ids, j] * beam**2 / 12.0
            inertia[ids, body, 1] = hull.mass[ids, j] * length**2 / 12.0
            inertia[ids, body, 2] = hull.inertia_cg[ids, j]
            mass[ids, body] = hull.mass[ids, j]
            dynprm[ids, 2 * j, 0] = dynprm[ids, 2 * j + 1, 0] = hull.shaft_time_constant[ids, j]
            for limits in (ctrlrange, actrange):  # the class's shaft range, not the compiled slot class's
                limits[ids, 2 * j:2 * j + 2] = np.stack([hull.n_min[ids, j], hull.n_max[ids, j]], -1)[:, None]
        if self._custom_classes:
            self._write_geometry(ids, bodies)
        self.batch.set_const(ids)

    def _write_geometry(self, ids: np.ndarray, bodies: list[int]) -> None:
        """Scale each slot's hull geoms (and the CG offset) to the class of each sim ``ids``."""
        model = self.model
        geom_pos, geom_size = self.batch.expand("geom_pos"), self.batch.expand("geom_size")
        geom_rbound, body_ipos = self.batch.expand("geom_rbound"), self.batch.expand("body_ipos")
        for j, body in enumerate(bodies):
            nominal = np.array(geometry_scale(self.vessels[j]))
            ratio = np.array([geometry_scale(self.slot_params[i][j]) for i in ids]) / nominal  # (n, 3)
            for geom in np.flatnonzero(model.geom_bodyid == body):
                geom_pos[ids, geom] = model.geom_pos[geom] * ratio
                if model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_CYLINDER:
                    size_ratio = ratio[:, [0, 2, 2]]
                else:
                    size_ratio = ratio
                geom_size[ids, geom] = model.geom_size[geom] * size_ratio
                geom_rbound[ids, geom] = model.geom_rbound[geom] * size_ratio.max(axis=1)
            body_ipos[ids, body, 0] = self.hull.x_g[ids, j]

    @property
    def time(self) -> np.ndarray:
        """Time since each sim's reset (s), (B,)."""
        return self._steps * self.control_dt

    # ----------------------------------------------------------------------------------------------
    # Physics accessors (the only place that slices qpos/qvel/act).
    def _q(self) -> np.ndarray:
        return self._qpos.reshape(self.num_sims, self.num_vessels, 3)

    def _qd(self) -> np.ndarray:
        return self._qvel.reshape(self.num_sims, self.num_vessels, 3)

    def eta(self) -> np.ndarray:
        """True pose [north, east, psi] (m, m, rad in [-pi, pi)), (B, V, 3)."""
        return frames.eta_from_qpos(self._q())

    def heading_unwrapped(self) -> np.ndarray:
        """True heading psi without wrapping (rad), (B, V)."""
        return frames.HALF_PI - self._q()[..., 2]

    def nu(self) -> np.ndarray:
        """True body velocities [u, v, r] (FRD: m/s, m/s, rad/s), (B, V, 3)."""
        q = self._q()
        return frames.nu_from_qvel(self._qd(), q[..., 2])

    def shaft_speed(self) -> np.ndarray:
        """Lagged shaft speeds [n_port, n_starboard] (rad/s), (B, V, 2)."""
        return self._act.reshape(self.num_sims, self.num_vessels, 2).copy()

    def shaft_command(self) -> np.ndarray:
        """Commanded shaft speeds (rad/s), (B, V, 2)."""
        return self._ctrl.reshape(self.num_sims, self.num_vessels, 2).copy()

    def thrust(self) -> np.ndarray:
        """Propeller thrusts (N), (B, V, 2)."""
        n = self.shaft_speed()
        k = np.where(n > 0, self.hull.k_forward[..., None], self.hull.k_reverse[..., None])
        return k * n * np.abs(n)

    def current_velocity(self) -> np.ndarray:
        """Water velocity (current + wave drift) NED [v_north, v_east] at each vessel (m/s), (B, V, 2)."""
        q = self._q()
        return self.current.velocity(np.stack([q[..., 1], q[..., 0]], axis=-1)) + self.weather.drift_velocity()

    def ground_velocity(self) -> np.ndarray:
        """Velocity over ground NED [v_north, v_east] (m/s), (B, V, 2)."""
        qd = self._qd()
        return np.stack([qd[..., 1], qd[..., 0]], axis=-1)

    def observe(self) -> SensorReading:
        """What the agent sees: noisy, delayed eta and nu of every vessel."""
        return self.sensors.read()

    # ----------------------------------------------------------------------------------------------
    def reset(self, ids: np.ndarray | None = None, eta: np.ndarray | None = None, nu: np.ndarray | None = None,
              shaft_speed: np.ndarray | None = None, randomize: bool = True) -> None:
        """Reset sims ``ids`` (default all) to poses ``eta`` (n, V, 3), velocities ``nu`` and shaft speeds.

        With ``randomize`` (and a RandomizationConfig with ranges) the sims start a new episode with fresh
        domain draws; ``self.domain`` then holds them for the episode record.
        """
        ids = np.arange(self.num_sims) if ids is None else np.asarray(ids, dtype=np.int64).reshape(-1)
        if randomize and self.config.randomization.enabled:
            self.episode[ids] += 1
            self._randomize(ids)
        n, v = len(ids), self.num_vessels
        eta = np.zeros((n, v, 3)) if eta is None else np.broadcast_to(np.asarray(eta, float), (n, v, 3))
        nu = np.zeros((n, v, 3)) if nu is None else np.broadcast_to(np.asarray(nu, float), (n, v, 3))
        shaft = np.zeros((n, v, 2)) if shaft_speed is None else np.broadcast_to(np.asarray(shaft_speed, float),
                                                                                 (n, v, 2))
        physics = self.config.physics  # refused before anything is written (usv_mj.sim.guards)
        check_reset_state(ids, eta, nu, shaft, physics.position_limit,
                          physics.speed_limit_factor * self._top_speed[ids], self._length[ids], self.hull.n_min[ids],
                          self.hull.n_max[ids])
        self.batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)
        qpos = frames.qpos_from_eta(eta)
        self._qpos[ids] = qpos.reshape(n, 3 * v)
        self._qvel[ids] = frames.qvel_from_nu(nu, qpos[..., 2]).reshape(n, 3 * v)
        self._act[ids] = shaft.reshape(n, 2 * v)
        self._ctrl[ids] = shaft.reshape(n, 2 * v)
        self._qfrc[ids] = 0.0
        self._steps[ids] = 0
        eta_unwrapped = eta.copy()
        self.sensors.reset(ids, eta_unwrapped, nu)

    def step(self, shaft_speed: np.ndarray | None = None, action: np.ndarray | None = None) -> None:
        """Advance every sim by one control step.

        Args:
          shaft_speed: commanded shaft speeds (rad/s), (B, V, 2), each within its class's [n_min, n_max].
          action: alternatively, the paper's normalised actions [δ, τ] in [-1, 1], (B, V, 2)
            (:func:`usv_mj.vessels.action_to_shaft_speeds`).

        Raises:
          ValueError: a command of another shape, non-finite or outside its range (nothing is clipped: the
            message names the sim, vessel, value and range).
          PhysicsError: the state turned non-finite, or MuJoCo warned about a sim (and reset it by itself).
        """
        if (shaft_speed is None) == (action is None):
            raise ValueError("World.step needs exactly one of shaft_speed or action")
        shape = (self.num_sims, self.num_vessels, 2)
        name, command = ("action", action) if action is not None else ("shaft_speed", shaft_speed)
        command = np.asarray(command, dtype=float)
        if command.shape != shape:
            raise ValueError(f"World.step: {name} must have shape (B, V, 2) = {shape}, got {command.shape}")
        if action is not None:
            bad = _outside_unit_box(command)
            if bad >= 0:
                bad = np.unravel_index(bad, shape)
                raise ValueError(f"World.step: action[{bad[0]}, {bad[1]}, {bad[2]}] = {float(command[bad]):g} is "
                                 f"outside [-1, 1]")
            command = action_to_shaft_speeds(command, self.hull.k_forward, self.hull.k_reverse, self.hull.n_min,
                                             self.hull.n_max)
        bad = _command(np.ascontiguousarray(command), self.hull.n_min, self.hull.n_max, self._ctrl, self._command)
        if bad >= 0:
            sim, vessel, k = np.unravel_index(bad, shape)
            raise ValueError(f"World.step: shaft_speed[{sim}, {vessel}, {k}] = {float(command[sim, vessel, k]):g} "
                             f"rad/s is outside the class's range [{self.hull.n_min[sim, vessel]:g}, "
                             f"{self.hull.n_max[sim, vessel]:g}] rad/s")
        self.current.advance(self.control_dt)
        self.weather.advance(self.control_dt)
        frames.joint_state(self._qpos, self._qvel, self._act, self._state[0], self._shafts[0])
        for _ in range(self.substeps):
            self._substep()
        self._steps += 1
        self._check_finite()
        frames.snapshot(self._state[0], self.sensors.next_snapshot())

    def _generalized_acceleration(self, state: np.ndarray, shaft: np.ndarray, trig: np.ndarray) -> None:
        """Joint accelerations [x_ddot, y_ddot, theta_ddot] (3, B, V) into ``self._accel``, from Fossen's nu_dot.

        Args:
          state: MuJoCo's joint state (6, B, V) [x, y, theta, x_dot, y_dot, theta_dot] (east, north, yaw
            counter-clockwise from east).
          shaft: the shaft speeds (2, B, V) [port, starboard] (rad/s).
          trig: receives [cos psi, sin psi] = [sin theta, cos theta] (2, B, V).
        """
        water, wind = self._water, None
        self.current.velocity_into(state[1], state[0], water)
        if self._windy:
            body, wind = self._body, self._wind
            frames.body_frame(state, water, self._drift[0], self._drift[1], body)
            self.weather.wind_into(body[2], body[3], body[0], body[1], self.hull, wind)
        joint_acceleration_into(state, water, self._drift, shaft, wind, self.hull, self._accel, trig)

    def _substep(self) -> None:
        """One physics sub-step, second order in time (explicit midpoint + trapezoidal position).

        MuJoCo's Euler step is q_dot' = q_dot + dt a, q' = q + dt q_dot'. The core feeds it the
        acceleration a at the predicted mid-step state (midpoint rule for the velocity) and then moves
        q' back by dt^2 a / 2, so that q' = q + dt q_dot + dt^2 a / 2. Both are then second-order
        accurate (a first-order Euler step needs a 10x smaller dt for the same error; tests show it).
        The joint state ``self._state[0]`` holds qpos, qvel (and act) at the start; the end state
        replaces it.
        """
        (start, mid), (shaft, shaft_mid), (trig, trig_mid) = self._state, self._shafts, self._trig
        self._generalized_acceleration(start, shaft, trig)
        _midpoint(start, shaft, self._accel, 0.5 * self.dt, self._command, self._half_step_filter, mid, shaft_mid)
        self._generalized_acceleration(mid, shaft_mid, trig_mid)
        if not _applied_force(start, trig, self._accel, self.hull.mass, self.hull.x_g, self._inertia_origin,
                              self._qfrc):  # MuJoCo would silently reset such a sim: stop here instead
            self._raise_nonfinite(self._qfrc, "hydrodynamic force")
        try:
            self.batch.step()
        except mujoco.batch.SimulationError as error:
            sim = int(error.ids[0])
            raise PhysicsError(f"MuJoCo failed in sims {error.ids.tolist()}: {self.batch.error(sim)}") from None
        # MuJoCo's warnings, after every sub-step (a later one would overwrite the DOF MuJoCo named):
        if _correct_position(self._qpos, self._qacc, 0.5 * self.dt * self.dt, self._warnings):
            raise warning_error(self._warnings, self.time)
        self._state_finite = frames.joint_state(self._qpos, self._qvel, self._act, start, shaft)

    def _raise_nonfinite(self, values: np.ndarray, what: str) -> None:
        bad = ~np.isfinite(values)
        sim, column = np.argwhere(bad)[0]
        raise PhysicsError(
            f"sim {sim}, vessel {column // (values.shape[1] // self.num_vessels)}: {what} turned non-finite at "
            f"t = {self.time[sim]:.2f} s ({int(bad.any(axis=1).sum())} sims affected); this usually means a "
            f"parameter (mass, damping, thrust) or an input is invalid"
        )

    def _check_finite(self) -> None:
        if self._state_finite:  # qpos, qvel and act, as checked by frames.joint_state after the last sub-step
            return
        state = np.concatenate([self._qpos, self._qvel], axis=1)
        bad = ~np.isfinite(state)
        if not bad.any():
            bad_act = ~np.isfinite(self._act)
            if not bad_act.any():
                return
            sim, column = np.argwhere(bad_act)[0]
            raise PhysicsError(f"sim {sim}, vessel {column // 2}: shaft speed is non-finite at t = {self.time[sim]:.2f} s")
        sim, column = np.argwhere(bad)[0]
        dof = column % (3 * self.num_vessels)
        quantity = _QUANTITIES[(column >= 3 * self.num_vessels) * 3 + dof % 3]
        raise PhysicsError(
            f"sim {sim}, vessel {dof // 3}: {quantity} turned non-finite at t = {self.time[sim]:.2f} s; "
            f"this usually means a parameter (mass, damping) or a force input is invalid "
            f"({int(bad.any(axis=1).sum())} sims affected)"
        )


# --------------------------------------------------------------------------------------------------
# Kernels of the sub-step (the frame conversions are in usv_mj.frames). MuJoCo's qpos/qacc/ctrl/qfrc_applied
# are (B, 3V) or (B, 2V) views with a row stride of one sim's data; vessel j's joints are columns 3j..3j+2,
# its shafts 2j, 2j+1. The work arrays are C-contiguous (k, B, V).
@njit
def _command(shaft_speed, n_min, n_max, ctrl, command):
    """ctrl (MuJoCo's, B x 2V) and command (2, B, V) = shaft_speed (B, V, 2), if every shaft speed is within its
    [n_min, n_max] (B, V); returns -1, or the flat index of the first that is not (NaN included) and writes
    nothing."""
    for b in range(command.shape[1]):
        for j in range(command.shape[2]):
            for k in range(2):
                if not n_min[b, j] <= shaft_speed[b, j, k] <= n_max[b, j]:
                    return (b * command.shape[2] + j) * 2 + k
    for b in range(command.shape[1]):
        for j in range(command.shape[2]):
            for k in range(2):
                ctrl[b, 2 * j + k] = command[k, b, j] = shaft_speed[b, j, k]
    return -1


@njit
def _midpoint(state, shaft, accel, h, command, half_step_filter, mid, shaft_mid):
    """The predicted mid-step state mid = state + h [q_dot, accel] (6, B, V) and the shafts' exact first-order
    lag response at mid-step, shaft_mid = shaft + (command - shaft) * half_step_filter (2, B, V)."""
    for b in range(state.shape[1]):
        for j in range(state.shape[2]):
            for k in range(3):
                mid[k, b, j] = state[k, b, j] + h * state[3 + k, b, j]
                mid[3 + k, b, j] = state[3 + k, b, j] + h * accel[k, b, j]
            for k in range(2):
                lag = (command[k, b, j] - shaft[k, b, j]) * half_step_filter[b, j]
                shaft_mid[k, b, j] = shaft[k, b, j] + lag


@njit
def _applied_force(state, trig, accel, mass, x_g, inertia_origin, qfrc):
    """qfrc_applied = M_mj(q) a + c_mj(q, q_dot) at the joint ``state`` (trig = [sin theta, cos theta]),
    a = ``accel``: planar bodies with their CG x_g on the body x axis. Returns whether all are finite."""
    finite = True
    for b in range(state.shape[1]):
        for j in range(state.shape[2]):
            a_x, a_y, a_yaw = accel[0, b, j], accel[1, b, j], accel[2, b, j]
            m, mxg = mass[b, j], mass[b, j] * x_g[b, j]
            st, ct, theta_dot2 = trig[0, b, j], trig[1, b, j], state[5, b, j] * state[5, b, j]
            f_x = m * a_x - mxg * st * a_yaw - mxg * ct * theta_dot2
            f_y = m * a_y + mxg * ct * a_yaw - mxg * st * theta_dot2
            f_yaw = -mxg * st * a_x + mxg * ct * a_y + inertia_origin[b, j] * a_yaw
            qfrc[b, 3 * j], qfrc[b, 3 * j + 1], qfrc[b, 3 * j + 2] = f_x, f_y, f_yaw
            finite &= np.isfinite(f_x) & np.isfinite(f_y) & np.isfinite(f_yaw)
    return finite


@njit
def _outside_unit_box(action):
    """The flat index of the first entry of ``action`` outside [-1, 1] (NaN included), or -1."""
    for i, value in enumerate(action.flat):
        if not -1.0 <= value <= 1.0:
            return i
    return -1


@njit
def _correct_position(qpos, qacc, gain, warnings):
    """qpos -= gain * qacc: the trapezoidal position of :meth:`World._substep` (gain = dt^2 / 2), unless one of
    MuJoCo's warning counters ``warnings`` (B, mjNWARNING, 2) is set: returns whether one is (MuJoCo has then
    reset a sim; the caller raises)."""
    for value in warnings.flat:
        if value:
            return True
    for b in range(qpos.shape[0]):
        for k in range(qpos.shape[1]):
            qpos[b, k] -= gain * qacc[b, k]
    return False
