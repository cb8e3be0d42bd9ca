"""The batched simulator core: B sims of V vessels on ``mujoco.batch.Batch``.

One control step (``PhysicsConfig.control_timestep``, 0.1 s by default) holds ``substeps`` physics
sub-steps (0.01 s each). Before every sub-step the core recomputes, in numpy over all (B, V) vessels,
Fossen's body acceleration nu_dot (:mod:`usv_mj.hydrodynamics`) from the current state, the lagged
shaft speeds (MuJoCo's ``act``), the current and the wind, converts it to the generalized
acceleration q_ddot of the planar joints, and writes

    qfrc_applied = M_mj(q) q_ddot + c_mj(q, q_dot)

so that MuJoCo's own dynamics (M_mj q_ddot + c = qfrc_applied) reproduce Fossen's acceleration
exactly. M_mj and the bias c are the planar rigid-body terms of the MJCF body (mass m, CG x_g ahead
of the origin, yaw inertia I_g), written analytically and tested against ``mj_fullM``/``mj_rne``.
Contacts, when they occur, act on the rigid body only (added mass ignored); contacts end episodes.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence

import mujoco
import mujoco.batch
import numpy as np

from usv_mj import frames
from usv_mj.currents import CurrentConfig, CurrentField
from usv_mj.hydrodynamics import HullArrays, acceleration_components, propulsion_components
from usv_mj.model import PhysicsConfig, build_model, geometry_scale, vessel_prefix
from usv_mj.randomization import RandomizationConfig
from usv_mj.sensors import SensorConfig, SensorReading, Sensors
from usv_mj.vessels.allocation import action_to_shaft_speeds
from usv_mj.vessels.params import VesselParams
from usv_mj.weather import Weather, WeatherConfig


class PhysicsError(RuntimeError):
    """A sim's state turned non-finite or MuJoCo failed; the message names the sim and quantity."""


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

        self.slot_params = [self.vessels] * self.num_sims
        """The vessel class of each slot of each sim (B rows of V), see :meth:`assign_vessels`."""
        self._custom_classes = False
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
        self._randomize(ids, redraw=False)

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
        self._half_step_filter = (1.0 - np.exp(-0.5 * self.dt / self.hull.shaft_time_constant))[..., None]

    def _write_model_parameters(self, ids: np.ndarray) -> None:
        """Write the masses, inertias, shaft lags (and hull geometry) of sims ``ids`` into their MuJoCo models."""
        model, hull = self.model, self.hull
        bodies = [model.body(vessel_prefix(i) + "hull").id for i in range(self.num_vessels)]
        mass = self.batch.expand("body_mass")
        inertia = self.batch.expand("body_inertia")
        dynprm = self.batch.expand("actuator_dynprm")
        for j, body in enumerate(bodies):  # a loop over vessel slots (V), vectorized over sims
            # Roll and pitch inertias do not enter the planar dynamics: box estimates, as in model.py.
            length, beam = hull.length[ids, j], np.array([self.slot_params[i][j].beam for i in ids])
            inertia[ids, body, 0] = hull.mass[ids, j] * beam**2 / 12.0
            inertia[ids, body, 1] = hull.mass[ids, j] * length**2 / 12.0
            inertia[ids, body, 2] = hull.inertia_cg[ids, j]
            mass[ids, body] = hull.mass[ids, j]
            dynprm[ids, 2 * j, 0] = dynprm[ids, 2 * j + 1, 0] = hull.shaft_time_constant[ids, j]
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
        for name, value in (("eta", eta), ("nu", nu), ("shaft_speed", shaft)):
            if not np.isfinite(value).all():
                raise ValueError(f"World.reset: {name} contains NaN or inf")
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
          shaft_speed: commanded shaft speeds (rad/s), (B, V, 2); clipped to each class's range.
          action: alternatively, the paper's normalised actions [δ, τ] in [-1, 1], (B, V, 2)
            (:func:`usv_mj.vessels.action_to_shaft_speeds`).
        """
        if (shaft_speed is None) == (action is None):
            raise ValueError("World.step needs exactly one of shaft_speed or action")
        shape = (self.num_sims, self.num_vessels, 2)
        if action is not None:
            action = np.broadcast_to(np.asarray(action, float), shape)
            shaft_speed = action_to_shaft_speeds(action, self.hull.k_forward, self.hull.k_reverse,
                                                 self.hull.n_min, self.hull.n_max)
        shaft_speed = np.broadcast_to(np.asarray(shaft_speed, float), shape)
        if not np.isfinite(shaft_speed).all():
            sim = int(np.argwhere(~np.isfinite(shaft_speed))[0, 0])
            raise ValueError(f"World.step: shaft_speed command of sim {sim} is NaN or inf")
        self._ctrl[:] = np.clip(shaft_speed, self.hull.n_min[..., None], self.hull.n_max[..., None]).reshape(
            self.num_sims, -1)
        self.current.advance(self.control_dt)
        self.weather.advance(self.control_dt)
        for _ in range(self.substeps):
            self._substep()
        self._steps += 1
        self._check_finite()
        self.sensors.record(np.concatenate([self.eta()[..., :2], self.heading_unwrapped()[..., None]], -1), self.nu())

    def _generalized_acceleration(self, x, y, theta, x_dot, y_dot, theta_dot, shaft):
        """Joint accelerations (x_ddot, y_ddot, theta_ddot), each (B, V), from Fossen's nu_dot.

        The state is MuJoCo's (east, north, yaw counter-clockwise from east) and the shaft speeds
        (B, V, 2); with psi = pi/2 - theta, cos(psi) = sin(theta) and sin(psi) = cos(theta).
        """
        c, s = np.sin(theta), np.cos(theta)  # cos(psi), sin(psi)
        u, v, r = c * y_dot + s * x_dot, -s * y_dot + c * x_dot, -theta_dot  # FRD body velocities
        water_n, water_e = self.current.velocity_components(y, x)
        water_n, water_e = water_n + self._drift[0], water_e + self._drift[1]
        u_c, v_c = c * water_n + s * water_e, -s * water_n + c * water_e
        tau_x, tau_n = propulsion_components(shaft, self.hull)
        tau_y = 0.0
        if self._windy:
            wind_x, wind_y, wind_n = self.weather.wind_components(u, v, c, s, self.hull)
            tau_x, tau_y, tau_n = tau_x + wind_x, wind_y, tau_n + wind_n
        u_dot, v_dot, r_dot = acceleration_components(u, v, r, u_c, v_c, tau_x, tau_y, tau_n, self.hull)
        # Kinematics eta_dot = R(psi) nu, differentiated.
        n_ddot = c * u_dot - s * v_dot - r * (s * u + c * v)
        e_ddot = s * u_dot + c * v_dot + r * (c * u - s * v)
        return e_ddot, n_ddot, -r_dot

    def _substep(self) -> None:
        """One physics sub-step, second order in time (explicit midpoint + trapezoidal position).

        MuJoCo's Euler step is q_dot' = q_dot + dt a, q' = q + dt q_dot'. The core feeds it the
        acceleration a at the predicted mid-step state (midpoint rule for the velocity) and then moves
        q' back by dt^2 a / 2, so that q' = q + dt q_dot + dt^2 a / 2. Both are then second-order
        accurate (a first-order Euler step needs a 10x smaller dt for the same error; tests show it).
        """
        shape = (self.num_sims, self.num_vessels)
        q, qd = self._qpos.reshape(*shape, 3), self._qvel.reshape(*shape, 3)
        x, y, theta = q[..., 0], q[..., 1], q[..., 2]
        x_dot, y_dot, theta_dot = qd[..., 0], qd[..., 1], qd[..., 2]
        shaft = self._act.reshape(*shape, 2)
        h = 0.5 * self.dt
        a_x, a_y, a_yaw = self._generalized_acceleration(x, y, theta, x_dot, y_dot, theta_dot, shaft)
        shaft_mid = shaft + (self._ctrl.reshape(*shape, 2) - shaft) * self._half_step_filter
        a_x, a_y, a_yaw = self._generalized_acceleration(x + h * x_dot, y + h * y_dot, theta + h * theta_dot,
                                                         x_dot + h * a_x, y_dot + h * a_y,
                                                         theta_dot + h * a_yaw, shaft_mid)
        # qfrc_applied = M_mj(q) a + c_mj(q, q_dot): planar body with its CG x_g on the body x axis.
        m, mxg = self.hull.mass, self.hull.mass * self.hull.x_g
        ct, st = np.cos(theta), np.sin(theta)
        theta_dot2 = theta_dot * theta_dot
        qfrc = self._qfrc.reshape(*shape, 3)
        qfrc[..., 0] = m * a_x - mxg * st * a_yaw - mxg * ct * theta_dot2
        qfrc[..., 1] = m * a_y + mxg * ct * a_yaw - mxg * st * theta_dot2
        qfrc[..., 2] = -mxg * st * a_x + mxg * ct * a_y + self._inertia_origin * a_yaw
        if not np.isfinite(self._qfrc).all():  # MuJoCo would silently reset such a sim: stop here instead
            self._raise_nonfinite(self._qfrc, "hydrodynamic force")
        try:
            self.batch.step()
        except mujoco.batch.SimulationError as error:
            sim = int(error.ids[0])
            raise PhysicsError(f"MuJoCo failed in sims {error.ids.tolist()}: {self.batch.error(sim)}") from None
        self._qpos -= (0.5 * self.dt * self.dt) * self._qacc

    def _raise_nonfinite(self, values: np.ndarray, what: str) -> None:
        bad = ~np.isfinite(values)
        sim, column = np.argwhere(bad)[0]
        raise PhysicsError(
            f"sim {sim}, vessel {column // (values.shape[1] // self.num_vessels)}: {what} turned non-finite at "
            f"t = {self.time[sim]:.2f} s ({int(bad.any(axis=1).sum())} sims affected); this usually means a "
            f"parameter (mass, damping, thrust) or an input is invalid"
        )

    def _check_finite(self) -> None:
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
