"""The deployment loop of paper Algorithm 2 (Theta-TPPO with the safety shield), for any controller.

Per decision (10 Hz), batched over B sims of a :class:`~usv_mj.tasks.MaritimeEnv` (whose scenarios carry the
Theta* waypoints W and which advances waypoints and guards the timeout):

1. perceive (the env's noisy, delayed perception);
2. collision risk R(s_t): the largest, over perceived vessels, of exp(-tcpa / T_r) exp(-dcpa / D_r) for closing
   vessels (tcpa > 0), and over static obstacles exp(-clearance / D_r) (our choice of the paper's "DCPA/TCPA
   fusion with exponential decay");
3. if R > CRITICAL: the emergency manoeuvre (full astern, turning to starboard; Algorithm 2's EmergencyStop and
   EmergencyManeuver), and the sim's emergency count rises; past ``max_emergency_steps`` the mission is
   ABORTED (the episode ends with outcome "aborted");
4. else: the controller's proposal, through the CBF shield (:class:`~usv_mj.shield.vessel.VesselShield`) when on;
5. execute; the env advances the waypoint, checks the goal (SUCCESS) and the time limit (TIMEOUT).

Every decision's shield status is counted into the episode's metrics: ``shield_interventions`` (decisions
the shield changed), ``shield_infeasible`` (relaxed or emergency QP solutions), ``emergency_steps``, ``decisions``.
With the shield and the emergency layer both off (:data:`PLAIN`) the loop applies the controller's proposals as
they are: a plain run. :func:`usv_mj.control.episodes.run_episodes` runs a fixed set of episodes through it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from usv_mj.colregs import cpa
from usv_mj.shield.vessel import VesselShield, VesselShieldConfig
from usv_mj.validation import check_range


@dataclasses.dataclass(frozen=True)
class DeploymentConfig:
    shield: bool = True
    """Filter every proposal through the CBF-QP shield (paper §3.6)."""
    emergency: bool = True
    """Algorithm 2's risk layer: the emergency manoeuvre above ``risk_critical`` and the abort (steps 2-3)."""
    shield_config: VesselShieldConfig = dataclasses.field(default_factory=VesselShieldConfig)
    risk_critical: float = 0.9
    """R(s_t) above which the emergency manoeuvre takes over (in (0, 1])."""
    risk_time_s: float = 10.0
    """T_r: decay of the risk with TCPA (s)."""
    risk_distance_m: float = 15.0
    """D_r: decay of the risk with DCPA and obstacle clearance (m)."""
    max_emergency_steps: int = 300
    """Emergency decisions (0.1 s each) after which the mission is aborted."""
    emergency_action: tuple[float, float] = (1.0, -1.0)
    """[δ, τ] of the emergency manoeuvre: hard to starboard, full astern."""

    def __post_init__(self) -> None:
        owner = "DeploymentConfig"
        check_range(owner, "risk_critical", self.risk_critical, 0, 1, low_open=True)
        check_range(owner, "risk_time_s", self.risk_time_s, 0, np.inf, low_open=True, unit="s")
        check_range(owner, "risk_distance_m", self.risk_distance_m, 0, np.inf, low_open=True, unit="m")
        check_range(owner, "max_emergency_steps", self.max_emergency_steps, 1, np.inf, integer=True)
        if len(self.emergency_action) != 2 or not np.all(np.abs(self.emergency_action) <= 1.0):
            raise ValueError(f"DeploymentConfig.emergency_action = {self.emergency_action!r} must be in [-1, 1]^2")


def collision_risk(perception, config: DeploymentConfig, length: np.ndarray) -> np.ndarray:
    """R(s_t) in [0, 1] per sim (module docstring) from the perceived vessels and obstacles."""
    tcpa, dcpa = cpa(perception.ego_eta[:, None, :2], perception.ego_velocity[:, None],
                     perception.vessel_eta[..., :2], perception.vessel_velocity)
    closing = perception.vessel_valid & (tcpa > 0) & np.isfinite(tcpa)
    sizes = 0.5 * (length[:, :1] + length[:, 1:])  # hull half-lengths: the distance of a touch
    vessel_risk = np.where(closing, np.exp(-np.where(closing, tcpa, 0.0) / config.risk_time_s)
                           * np.exp(-np.maximum(dcpa - sizes, 0.0) / config.risk_distance_m), 0.0)
    gap = np.linalg.norm(perception.obstacle_centre - perception.ego_eta[:, None, :2], axis=-1)
    clearance = np.maximum(gap - perception.obstacle_radius - 0.5 * length[:, :1], 0.0)
    obstacle_risk = np.where(perception.obstacle_valid, np.exp(-clearance / config.risk_distance_m), 0.0)
    return np.maximum(vessel_risk.max(axis=1, initial=0.0), obstacle_risk.max(axis=1, initial=0.0))


class Deployment:
    """Algorithm 2 over a MaritimeEnv: ``step()`` makes one decision for every sim and steps the env.

    Args:
      env: the batched task (auto_reset on).
      controller: ``controller(env) -> (B, 2)`` proposals [δ, τ] (the classical baseline, or a policy).
      config: shield and risk settings.
    """

    def __init__(self, env, controller: Callable, config: DeploymentConfig | None = None):
        self.env, self.controller = env, controller
        self.config = config or DeploymentConfig()
        self.shield = (VesselShield(env.num_envs, env.world.hull, self.config.shield_config) if self.config.shield
                       else None)
        self.emergency_count = np.zeros(env.num_envs, np.int64)
        self._episode = env.episode.copy()
        self.last: dict = {}
        """The last decision: ``proposal``, ``action`` (B, 2), ``risk`` (B,), ``emergency`` (B,) and the shield's
        :class:`~usv_mj.shield.records.BatchIntervention` as ``shield`` (None without a shield), for diagnostics."""

    def step(self):
        env, config = self.env, self.config
        fresh = env.episode != self._episode  # sims that started a new episode since the last decision
        if fresh.any():
            self.emergency_count[fresh] = 0
            if self.shield is not None:
                self.shield.reset(np.flatnonzero(fresh))
            self._episode = env.episode.copy()
        if self.shield is not None and fresh.any():
            self.shield.set_hull(env.world.hull)  # randomised or reassigned ego hulls
        perception = env.perception
        proposal = np.asarray(self.controller(env), dtype=float)
        if config.emergency:
            risk = collision_risk(perception, config, env.scene.length)
            emergency = risk > config.risk_critical
            self.emergency_count += emergency
            abort = self.emergency_count > config.max_emergency_steps
        else:
            risk, emergency, abort = np.zeros(env.num_envs), np.zeros(env.num_envs, bool), None
        action, barriers, counts = proposal.copy(), None, {"decisions": np.ones(env.num_envs)}
        if self.shield is not None:
            scene = env.scene
            vertex_mask = np.arange(scene.polygons.shape[2])[None, None, :] < scene.polygon_counts[..., None]
            action, info = self.shield.filter(
                proposal, perception.ego_eta, perception.ego_nu, circles=scene.circles, circle_mask=scene.circle_valid,
                polygons=scene.polygons, polygon_mask=scene.polygon_counts > 0, vertex_mask=vertex_mask,
                vessel_pos=perception.vessel_eta[..., :2], vessel_vel=perception.vessel_velocity,
                vessel_mask=perception.vessel_valid, vessel_radius=0.5 * scene.length[:, 1:],
                vessel_yaw_rate=perception.vessel_nu[..., 2], bounds=scene.map_size)
            barriers = (info.modified, info.barrier_centre, info.barrier_radius)
            counts["shield_interventions"] = info.modified.astype(float)
            counts["shield_infeasible"] = (info.relaxed | info.emergency).astype(float)
        if config.emergency:
            action = np.where(emergency[:, None], np.asarray(config.emergency_action), action)
            counts["emergency_steps"] = emergency.astype(float)
        self.last = {"proposal": proposal, "action": action, "risk": risk, "emergency": emergency,
                     "shield": info if self.shield is not None else None}
        result = env.step(action, proposal=proposal, barriers=barriers, abort=abort, counts=counts)
        return result


PLAIN = DeploymentConfig(shield=False, emergency=False)
"""The controller's proposals applied as they are (no shield, no emergency layer)."""
