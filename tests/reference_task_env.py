"""Verbatim copies of the task core as it was before its compiled rewrite (step, perception, clearances, the
observation, two reward terms, the compliance recorder's judging): references of tests/test_task_layer_kernels.py.

:class:`ReferenceMaritimeEnv` drives the former traffic and trackers of tests/reference_task_layer.py.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from reference_task_layer import ReferenceAutopilot, ReferenceEncounterTracker, ReferenceTrafficBehavior

from usv_mj.colregs import ComplianceRecorder, Encounter, cpa
from usv_mj.colregs.compliance import (
    RULES_BY_ENCOUNTER,
    ComplianceResult,
    Verdict,
    evaluate_compliance,
    verdict_reason,
)
from usv_mj.colregs.encounter import encounter_name
from usv_mj.colregs.recorder import EncounterRecord
from usv_mj.sim.randomization import RandomizationConfig
from usv_mj.tasks import rewards as production_rewards
from usv_mj.tasks.core import MaritimeEnv, StepResult
from usv_mj.tasks.geometry import circle_clearance, hulls_overlap, polygon_clearance, to_body
from usv_mj.tasks.perception import Perception, ground_velocity, nearest_obstacles
from usv_mj.tasks.rewards import RewardConfig
from usv_mj.traffic import Archetype, hull_max_speed
from usv_mj.tasks.trg import attention_adjacency, build_trg


# --- usv_mj/tasks/observations.py ----------------------------------------------------------------------------
def encode(perception, trg, adjacency: np.ndarray, env, encounter: np.ndarray) -> dict[str, np.ndarray]:
    """Observation arrays of every sim (module docstring); ``env`` is the :class:`MaritimeEnv`."""
    world, scene = env.world, env.scene
    b = env.num_envs
    rows = np.arange(b)
    ego_eta, ego_nu = perception.ego_eta, perception.ego_nu
    top_speed = hull_max_speed(world.hull)[:, 0]
    shaft = world.shaft_speed()[:, 0] / world.hull.n_max[:, :1]
    ego = np.concatenate([ego_nu[:, :2] / top_speed[:, None], ego_nu[:, 2:3] / np.deg2rad(10.0),
                          np.sin(ego_eta[:, 2:3]), np.cos(ego_eta[:, 2:3]), shaft, env._previous_action], axis=1)

    waypoint = scene.waypoints[rows, env._waypoint]
    previous = np.where((env._waypoint > 0)[:, None], scene.waypoints[rows, np.maximum(env._waypoint - 1, 0)],
                        scene.start_eta[:, 0, :2])
    offset = waypoint - ego_eta[:, :2]
    distance = np.linalg.norm(offset, axis=1)
    bearing = np.arctan2(offset[:, 1], offset[:, 0]) - ego_eta[:, 2]
    leg = waypoint - previous
    leg_length = np.maximum(np.linalg.norm(leg, axis=1), 1e-6)
    cross = (leg[:, 0] * (ego_eta[:, 1] - previous[:, 1]) - leg[:, 1] * (ego_eta[:, 0] - previous[:, 0])) / leg_length
    goal = scene.waypoints[rows, scene.num_waypoints - 1]
    task = np.stack([np.minimum(distance / 1000.0, 2.0), np.sin(bearing), np.cos(bearing),
                     np.clip(cross / 100.0, -2.0, 2.0), env._waypoint / np.maximum(scene.num_waypoints - 1, 1),
                     np.minimum(np.linalg.norm(goal - ego_eta[:, :2], axis=1) / 1000.0, 2.0)], axis=1)

    ego_velocity = perception.ego_velocity
    positions = np.concatenate([ego_eta[:, None, :2], perception.vessel_eta[..., :2], perception.obstacle_centre], 1)
    velocities = np.concatenate([ego_velocity[:, None], perception.vessel_velocity,
                                 np.zeros(perception.obstacle_centre.shape)], 1)
    valid = trg.valid
    n_t, n_s = perception.vessel_eta.shape[1], perception.obstacle_centre.shape[1]
    rel_position = to_body(positions - ego_eta[:, None, :2], ego_eta[:, None, 2]) / 1000.0
    rel_velocity = to_body(velocities - ego_velocity[:, None], ego_eta[:, None, 2]) / top_speed[:, None, None]
    size = np.concatenate([scene.length[:, :1], scene.length[:, 1:], 2.0 * perception.obstacle_radius], 1) / 100.0
    kind = np.zeros((b, 1 + n_t + n_s, 3))
    kind[:, 0, 0], kind[:, 1:1 + n_t, 1], kind[:, 1 + n_t:, 2] = 1.0, 1.0, 1.0
    tcpa, dcpa = cpa(ego_eta[:, None, :2], ego_velocity[:, None], positions, velocities)
    dcpa = np.maximum(dcpa - np.concatenate([np.zeros((b, 1 + n_t)), perception.obstacle_radius], 1), 0.0)
    tcpa_feature = np.where(np.isfinite(tcpa) & (tcpa > 0), np.clip(tcpa / 120.0, -1.0, 1.0), 1.0)
    tcpa_feature[:, 0] = 0.0
    one_hot = np.zeros((b, 1 + n_t + n_s, 6))
    one_hot[:, 1:1 + n_t] = np.eye(6)[encounter]
    entities = np.concatenate([rel_position, rel_velocity, size[..., None], kind, tcpa_feature[..., None],
                               np.minimum(dcpa / 1000.0, 1.0)[..., None], one_hot], axis=-1)
    entities = np.where(valid[..., None], entities, 0.0).astype(np.float32)

    factors = [np.log(world.domain[name][:, 0]) if name in world.domain else np.zeros(b)
               for name in RandomizationConfig.HULL]
    z_dyn = np.stack([*factors, scene.length[:, 0] / 16.0, top_speed / 10.0], axis=1)
    return {"ego": ego.astype(np.float32), "task": task.astype(np.float32), "entities": entities,
            "entity_mask": valid.copy(), "adjacency": adjacency.copy(), "z_dyn": z_dyn.astype(np.float32)}


# --- usv_mj/tasks/rewards.py ---------------------------------------------------------------------------------
def safety(clearance: np.ndarray, config: RewardConfig) -> np.ndarray:
    """-max_j clip((D_warn - d_j) / (D_warn - D_safe), 0, 1) over clearances (B, K) in m (inf for none)."""
    if clearance.shape[-1] == 0:
        return np.zeros(clearance.shape[:-1])
    danger = np.clip((config.d_warn - clearance) / (config.d_warn - config.d_safe), 0.0, 1.0)
    return -danger.max(axis=-1)


def colregs(encounter: np.ndarray, yaw_rate: np.ndarray, ranges: np.ndarray, config: RewardConfig) -> np.ndarray:
    """Mean per-encounter COLREGs shaping over the ego's encounters (B, V); 0 without encounters.

    Args:
      encounter: the ego's latched codes (B, V).
      yaw_rate: the ego's yaw rate r (rad/s, > 0 to starboard), (B,).
      ranges: ranges to the vessels (m), (B, V).
    """
    turn = np.rad2deg(yaw_rate)[:, None] / config.yaw_rate_ref_deg
    give_way = (encounter == Encounter.HEAD_ON) | (encounter == Encounter.CROSSING_GIVE_WAY)
    stand_on = encounter == Encounter.CROSSING_STAND_ON
    overtaking = encounter == Encounter.OVERTAKING
    term = np.where(give_way, np.clip(turn, -1.0, 1.0), 0.0)
    term = np.where(stand_on, -np.clip(-turn, 0.0, 1.0), term)
    term = np.where(overtaking, -np.clip((config.d_warn - ranges) / (config.d_warn - config.d_safe), 0, 1), term)
    active = give_way | stand_on | overtaking
    count = active.sum(axis=-1)
    return np.where(count > 0, term.sum(axis=-1) / np.maximum(count, 1), 0.0)


#: The reward module as the reference env sees it: the former safety and colregs terms.
rewards = SimpleNamespace(progress=production_rewards.progress, safety=safety, colregs=colregs,
                          smooth=production_rewards.smooth, total=production_rewards.total)


class ReferenceComplianceRecorder(ComplianceRecorder):
    """``ComplianceRecorder`` with its former ``_judge`` (stacking every env of every stored step)."""

    _FIELDS = ("t", "own_position", "own_heading", "own_velocity", "target_position", "target_heading")

    def _judge(self, ended: np.ndarray, last: int) -> list[EncounterRecord]:
        """Judge the encounters marked in ``ended`` over their steps ``[start, last]``, batched."""
        envs, targets = np.nonzero(ended)
        if envs.size == 0:
            return []
        first = int(self._start[ended].min())
        rows = self._history[first - self._offset: last - self._offset + 1]
        stack = {k: np.stack([r[k] for r in rows]) for k in self._FIELDS}  # (L, B, ...)
        length = len(rows)
        steps = first + np.arange(length)
        valid = steps[None, :] >= self._start[envs, targets][:, None]  # (K, L)
        codes = self._code[envs, targets]
        m = evaluate_compliance(
            codes,
            stack["t"][:, envs].T,
            stack["own_position"][:, envs].transpose(1, 0, 2),
            stack["own_heading"][:, envs].T,
            stack["own_velocity"][:, envs].transpose(1, 0, 2),
            stack["target_position"][:, envs, targets].transpose(1, 0, 2),
            stack["target_heading"][:, envs, targets].T,
            valid=valid,
            config=self.config,
        )
        done = []
        for i, (e, j) in enumerate(zip(envs, targets)):
            verdict = Verdict(int(m.verdict[i]))
            mi = type(m)(*(field[i] for field in m))
            code = int(codes[i])
            result = ComplianceResult(encounter_name(code), verdict == Verdict.PASSED, verdict,
                                      RULES_BY_ENCOUNTER[code], verdict_reason(code, verdict, mi, self.config))
            t_row = stack["t"][:, e]
            start = int(self._start[e, j]) - first
            done.append(EncounterRecord(int(e), int(j), float(t_row[start]), float(t_row[-1]), result))
        self.records.extend(done)
        return done


class ReferenceMaritimeEnv(MaritimeEnv):
    """``MaritimeEnv`` with its former step, perception and clearances, driving the reference traffic, trackers,
    observation and reward terms above."""

    def reset(self, ids=None):
        if not isinstance(self.ego_tracker, ReferenceEncounterTracker):  # first reset, from __init__
            for tracker in (self.ego_tracker, self.true_tracker):
                tracker.__class__ = ReferenceEncounterTracker
            self.traffic.behavior.__class__ = ReferenceTrafficBehavior
            self.traffic.behavior.use_former_tracker()
            self.traffic.autopilot.__class__ = ReferenceAutopilot
        return super().reset(ids)

    def step(self, action: np.ndarray, proposal: np.ndarray | None = None,
             barriers: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None, abort: np.ndarray | None = None,
             counts: dict[str, np.ndarray] | None = None) -> StepResult:
        """Advance every sim one control step with the ego actions ``action`` (B, 2) = [δ, τ] ∈ [-1, 1].

        Args:
          action: the applied ego actions.
          proposal: the policy's actions before a safety shield (recorded only).
          barriers: (shield_active (B,), barrier centres (B, K, 2), radii (B, K)) the shield enforced (recorded).
          abort: (B,) bool: end these sims' episodes as "aborted" (Algorithm 2's MISSION ABORTED).
          counts: per-step counts (B,) by name (e.g. shield interventions), summed per episode into its metrics.
        """
        action = np.asarray(action, dtype=float).reshape(self.num_envs, 2)
        if not np.isfinite(action).all():
            env = int(np.argwhere(~np.isfinite(action))[0, 0])
            raise ValueError(f"MaritimeEnv.step: the action of env {env} is NaN or inf; expected [delta, tau] in [-1, 1]")
        action = np.clip(action, -1.0, 1.0)
        world, scene = self.world, self.scene
        t = world.time
        self._apply_events(t)
        eta, nu = world.eta(), world.nu()
        traffic_action, _ = self.traffic(eta, nu)
        actions = np.where(scene.active[..., None], traffic_action, 0.0)
        actions[:, 0] = action
        world.step(action=actions)
        eta, nu = world.eta(), world.nu()
        t = world.time

        # Waypoints, collisions and goal on the true state.
        ego, previous = eta[:, 0], self._last_position
        self._path_length += np.linalg.norm(ego[:, :2] - previous, axis=-1)
        self._last_position = ego[:, :2].copy()
        advance = (self._waypoint_distance(ego[:, :2]) < self.config.waypoint_radius_m) & (
            self._waypoint < scene.num_waypoints - 1)
        self._waypoint = self._waypoint + advance
        before = np.where(advance, self._waypoint_distance(previous), self._distance)
        after = self._waypoint_distance(ego[:, :2])
        self._distance = after
        goal = (self._waypoint == scene.num_waypoints - 1) & (after < self.config.waypoint_radius_m)
        vessel_gap, obstacle_gap, collided = self._clearances(eta)
        self._min_distance = np.minimum(self._min_distance, np.minimum(vessel_gap.min(1), obstacle_gap))
        h, w = self._map_size()
        outside = (ego[:, 0] < -100) | (ego[:, 1] < -100) | (ego[:, 0] > h + 100) | (ego[:, 1] > w + 100)

        # Reward terms (Table 3).
        velocity = ground_velocity(eta, nu)
        true_code = self.true_tracker.update(ego[:, :2], ego[:, 2], velocity[:, 0], eta[:, 1:, :2], eta[:, 1:, 2],
                                             velocity[:, 1:], valid=scene.active[:, 1:])
        rc = self.config.reward
        terms = {
            "progress": rewards.progress(before, after, hull_max_speed(world.hull)[:, 0], self.dt, rc),
            "safety": rewards.safety(np.concatenate([vessel_gap, obstacle_gap[:, None]], axis=1), rc),
            "colregs": rewards.colregs(true_code, nu[:, 0, 2], self.true_tracker.range, rc),
            "smooth": rewards.smooth(action, self._previous_action, rc),
        }
        self._previous_action = action.copy()
        aborted = np.zeros(self.num_envs, bool) if abort is None else np.asarray(abort, bool)
        terminated = collided | goal | outside | aborted
        for name, value in (counts or {}).items():
            self._counts.setdefault(name, np.zeros(self.num_envs))
            self._counts[name] += value
        truncated = ~terminated & (t >= self.config.time_limit_s)
        reward = rewards.total(terms, collided, goal, rc)
        for record in self.compliance.record(t, true_code, ego[:, :2], ego[:, 2], velocity[:, 0], eta[:, 1:, :2],
                                             eta[:, 1:, 2]):
            self._count(record)

        self._perceive(np.ones(self.num_envs, bool), fresh=False)
        if self._buffers is not None:
            self._record_step(action, proposal, barriers)
        done = terminated | truncated
        episodes, final = [], None
        if done.any():
            outcome = np.select([collided, goal, outside, aborted, truncated], [2, 1, 4, 5, 3], 0)
            episodes = self._finish(np.flatnonzero(done), outcome)
            if self.auto_reset:
                final = {k: v.copy() for k, v in self._observation.items()}
                self.episode[done] += 1
                self._start_episodes(np.flatnonzero(done))
                self._perceive(done, fresh=True)
        return StepResult(self._observation, reward, terminated, truncated, terms, episodes, final)

    def _map_size(self) -> tuple[np.ndarray, np.ndarray]:
        sizes = np.array([s.static_map.size for s in self.scenarios])
        return sizes[:, 0], sizes[:, 1]

    def _waypoint_distance(self, position: np.ndarray) -> np.ndarray:
        target = self.scene.waypoints[np.arange(self.num_envs), self._waypoint]
        return np.linalg.norm(target - position, axis=-1)

    def _clearances(self, eta: np.ndarray):
        """Centre distances to active vessels (B, T), the obstacle surface clearance (B,), and collisions."""
        scene, ego = self.scene, eta[:, 0]
        active = scene.active[:, 1:]
        gap = np.linalg.norm(eta[:, 1:, :2] - ego[:, None, :2], axis=-1)
        vessel_gap = np.where(active, gap, np.inf)
        # Hull rectangles can only overlap within half their summed diagonals: test those pairs exactly.
        reach = 0.5 * (np.hypot(scene.length[:, :1], scene.beam[:, :1]) + np.hypot(scene.length[:, 1:], scene.beam[:, 1:]))
        near = active & (gap < reach)
        overlap = np.zeros_like(near)
        if near.any():
            sim, slot = np.nonzero(near)
            overlap[sim, slot] = hulls_overlap(ego[sim, :2], ego[sim, 2], scene.length[sim, 0], scene.beam[sim, 0],
                                               eta[sim, slot + 1, :2], eta[sim, slot + 1, 2], scene.length[sim, slot + 1],
                                               scene.beam[sim, slot + 1])
        circle = circle_clearance(ego[:, :2], ego[:, 2], scene.length[:, 0], scene.beam[:, 0], scene.circles,
                                  scene.circle_valid)
        polygon, _ = polygon_clearance(ego[:, :2], ego[:, 2], scene.length[:, 0], scene.beam[:, 0], scene.polygons,
                                       scene.polygon_counts, (scene.polygon_centre, scene.polygon_radius),
                                       reach=self.config.reward.d_warn)
        obstacle_gap = np.minimum(circle.min(axis=1, initial=np.inf), polygon.min(axis=1, initial=np.inf))
        collided = (overlap & active).any(axis=1) | (obstacle_gap < 0.0)
        return vessel_gap, obstacle_gap, collided

    def _apply_events(self, t: np.ndarray) -> None:
        scene, world = self.scene, self.world
        swerve = (t[:, None] >= scene.swerve_time) & ~self._swerved & scene.active
        if swerve.any():
            for i, j in np.argwhere(swerve):  # rare, one-off events
                archetype = self.traffic.behavior.archetype[i].copy()
                speed = self.traffic.behavior.speed[i].copy()
                archetype[j], speed[j] = Archetype.ADVERSARIAL, scene.swerve_speed[i, j]
                self.traffic.behavior.set_route([i], archetype=archetype[None], speed=speed[None])
            self._swerved |= swerve
        in_surge = (t >= scene.surge[:, 0]) & (t < scene.surge[:, 1])
        base_speed, base_direction = self._base_current
        world.current.mean_speed[:] = np.where(in_surge, scene.surge[:, 2], base_speed)
        world.current.mean_direction[:] = np.where(in_surge, np.deg2rad(scene.surge[:, 3]), base_direction)

    def _perceive(self, update: np.ndarray, fresh: bool) -> None:
        """Read the sensors, build the perception, TRG and observation of sims ``update`` (others keep theirs).

        ``fresh``: the sims ``update`` start an episode (no dropout hold; only their sensor counters advance,
        so every sim's noise depends on its own history alone).
        """
        world, scene, config = self.world, self.scene, self.config
        if config.observe_truth:
            eta, nu = world.eta(), world.nu()
        else:
            reading = world.sensors.read(advance=update)
            eta, nu = reading.eta, reading.nu
        t = world.time
        if self._last_reading is not None and not fresh:
            dropout = (t >= scene.dropout[:, 0]) & (t < scene.dropout[:, 1])
            scope = scene.dropout[:, 2]
            hold = np.zeros((self.num_envs, self.num_vessels), bool)
            hold[:, 0] = dropout & (scope != 2)
            hold[:, 1:] = (dropout & (scope != 1))[:, None]
            eta = np.where(hold[..., None], self._last_reading[0], eta)
            nu = np.where(hold[..., None], self._last_reading[1], nu)
        if self._last_reading is None or update.all():
            self._last_reading = (eta.copy(), nu.copy())
        else:
            self._last_reading[0][update], self._last_reading[1][update] = eta[update], nu[update]
        ego_eta, ego_nu = eta[:, 0], nu[:, 0]
        visible = scene.active[:, 1:] & (t[:, None] >= scene.appear_time[:, 1:])
        in_range = np.linalg.norm(eta[:, 1:, :2] - ego_eta[:, None, :2], axis=-1) <= config.perception_range_m
        centre, radius, valid, _ = nearest_obstacles(ego_eta[:, :2], scene, config.max_obstacles,
                                                     config.obstacle_range_m)
        perception = Perception(ego_eta, ego_nu, eta[:, 1:], nu[:, 1:], visible & in_range, centre, radius, valid)
        ego_velocity, vessel_velocity = perception.ego_velocity, perception.vessel_velocity
        code = self.ego_tracker.update(ego_eta[:, :2], ego_eta[:, 2], ego_velocity, eta[:, 1:, :2], eta[:, 1:, 2],
                                       vessel_velocity, valid=perception.vessel_valid)
        trg = build_trg(ego_eta[:, :2], ego_eta[:, 2], ego_velocity, eta[:, 1:, :2], eta[:, 1:, 2], vessel_velocity,
                        perception.vessel_valid, centre, radius, valid, encounter=code, config=config.trg)
        observation = encode(perception, trg, attention_adjacency(trg), self, code)
        if not self._observation or update.all():
            self._observation = observation
        else:
            for key, value in observation.items():
                self._observation[key][update] = value[update]
        self.perception, self.trg = perception, trg
