"""The batched task core: B sims of scenario episodes with traffic, perception, TRG, reward and termination.

Every adapter (dm_control, rsl-rl, Gymnasium) is a thin layer over :class:`MaritimeEnv`; no reward,
observation or physics code lives anywhere else. One control step (0.1 s, paper §5.2.1):

1. scenario events (sudden swerve, current surge) take effect;
2. traffic vessels act (route, behaviour archetype, chart guard, autopilot; on the true state) and the ego's
   action is applied;
3. the world steps (physics sub-steps); traffic vessels on land or an obstacle run aground (an event, they stop);
   the sensors read (noise, latency; ghost vessels hidden, dropouts held);
4. waypoints advance, collisions and goal are checked (true state), the reward terms of Table 3 are computed;
5. the TRG (§3.4.1) and the observation are built from what the ego perceives;
6. with ``auto_reset``, finished sims start their next episode (rsl-rl convention: resets inside ``step``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from usv_mj.sim import rng
from usv_mj.colregs import ComplianceRecorder, EncounterTracker
from usv_mj.geometry import ground_velocity
from usv_mj.scenarios import ScenarioSpec, generate
from usv_mj.tasks import rewards
from usv_mj.tasks.chart import chart_field, traffic_groundings
from usv_mj.tasks.config import TaskConfig
from usv_mj.tasks.ego_state import advance_waypoints, vessel_ranges
from usv_mj.tasks.geometry import circle_clearance, hull_polygon_clearance, hulls_overlap
from usv_mj.tasks.observations import encode
from usv_mj.tasks.perception import Perception, nearest_obstacles
from usv_mj.tasks.recorder import EpisodeBuffer
from usv_mj.tasks.scene import SceneArrays, assign_rows, padded_sizes, scene_arrays
from usv_mj.traffic import TrafficController, hull_max_speed
from usv_mj.tasks.trg import attention_adjacency, build_trg
from usv_mj.vessels import get_vessel
from usv_mj.sim.world import World, WorldConfig

OUTCOMES = ("running", "success", "collision", "timeout", "out_of_bounds", "aborted")


@dataclasses.dataclass
class StepResult:
    observation: dict[str, np.ndarray]
    reward: np.ndarray  # (B,)
    terminated: np.ndarray  # (B,) bool
    truncated: np.ndarray  # (B,) bool
    terms: dict[str, np.ndarray]  # reward terms (B,)
    episodes: list[dict]  # one dict of metrics per episode that ended on this step
    final_observation: dict[str, np.ndarray] | None = None  # before the auto-reset, for done sims


class MaritimeEnv:
    """B sims of one task.

    Args:
      config: the task.
      num_envs: B.
      seed: seed of the scenarios, the domain randomisation, the sensors and the traffic draws.
      scenarios: fixed scenarios to replay instead of generating (sim b plays ``scenarios[(b + B e) % n]`` in
        its episode e); a saved scenario replays bit-identically.
      auto_reset: reset finished sims inside :meth:`step` (rsl-rl, Gymnasium); off for dm_control.
      record: keep an :class:`~usv_mj.tasks.episode.EpisodeRecord` of every finished episode in ``records``.
      sim_ids: global sim indices (see :class:`~usv_mj.sim.world.World`): a one-sim env with ``sim_ids=[k]`` plays
        exactly what sim k of a larger batch plays.

    Episode identity: sim i's e-th episode (auto-reset, or :meth:`reset` without ``episodes``) plays scenario
    ``generate(distribution, i * 100003 + e, seed)`` with the random streams of global sim i. A runner that hands
    episodes of a fixed set to whichever sim is free passes ``reset(ids, episodes=k)`` instead: episode k is
    then what sim k plays first, whichever sim of how large a batch plays it.
    """

    def __init__(self, config: TaskConfig, num_envs: int = 1, seed: int = 0,
                 scenarios: Sequence[ScenarioSpec] | None = None, auto_reset: bool = True, record: bool = False,
                 sim_ids: Sequence[int] | None = None, nthread: int | None = None):
        self.config, self.num_envs, self.seed = config, int(num_envs), int(seed)
        self.auto_reset, self.record = auto_reset, record
        self.sim_ids = np.arange(self.num_envs) if sim_ids is None else np.array(sim_ids, dtype=np.int64)
        self._fixed = list(scenarios) if scenarios is not None else None
        if self._fixed is not None and not self._fixed:
            raise ValueError("MaritimeEnv: scenarios is empty")
        self.num_vessels = 1 + config.max_traffic
        self.episode = np.zeros(self.num_envs, np.int64)
        self._episode_base = np.zeros(self.num_envs, np.int64)  # episode[i] at which sim i's stream sequence began
        self.scenarios: list[ScenarioSpec] = [None] * self.num_envs  # type: ignore[list-item]
        default = [get_vessel("usv16")] + [get_vessel("workboat")] * config.max_traffic
        world_config = WorldConfig(physics=config.physics, randomization=config.randomization)
        self.world = World(default, self.num_envs, world_config, seed, nthread, sim_ids=self.sim_ids)
        self.dt = self.world.control_dt
        b, v = self.num_envs, self.num_vessels
        zeros = np.zeros((b, v))
        self.traffic = TrafficController.from_world(self.world, np.zeros((b, v), np.int64), zeros, zeros, zeros)
        self.ego_tracker = EncounterTracker(b, v - 1, config.colregs)  # on the perceived state: TRG, observation
        self.true_tracker = EncounterTracker(b, v - 1, config.colregs)  # on the true state: reward, compliance
        self.compliance = ComplianceRecorder(b, v - 1, config.colregs)
        self.scenarios = [self._scenario(i) for i in range(b)]
        self._sizes = padded_sizes(self.scenarios)
        self.scene: SceneArrays = scene_arrays(self.scenarios, config.max_traffic, self._sizes)
        self._buffers = [EpisodeBuffer() for _ in range(b)] if record else None
        self.records: list = []
        self._base_current = (np.zeros(b), np.zeros(b))  # each sim's scenario current (speed m/s, direction rad)
        self._waypoint = np.zeros(b, np.int64)
        self._previous_action = np.zeros((b, 2))
        self._last_position = np.zeros((b, 2))
        self._min_distance = np.full(b, np.inf)
        self._distance = np.zeros(b)
        self._path_length = np.zeros(b)
        self._judged = np.zeros(b, np.int64)
        self._passed = np.zeros(b, np.int64)
        self._swerved = np.zeros((b, v), bool)
        self._grounded = np.zeros((b, v), bool)  # traffic vessels aground this episode (stopped)
        self.traffic_events: list[list[dict]] = [[] for _ in range(b)]
        """Per sim, the traffic events of its running episode (groundings: kind, t, vessel slot, position)."""
        self._last_reading = None
        self._observation: dict[str, np.ndarray] = {}
        self._started = np.zeros(b, bool)  # sims that have played an episode: their next reset moves on
        self._counts: dict[str, np.ndarray] = {}  # per-episode sums of the counts passed to step()
        self.reset()

    # ------------------------------------------------------------------------------------------------
    def _scenario(self, i: int) -> ScenarioSpec:
        local = int(self.episode[i] - self._episode_base[i])
        if self._fixed is not None:
            return self._fixed[(int(self.sim_ids[i]) + self.num_envs * local) % len(self._fixed)]
        index = int(self.sim_ids[i]) * 100_003 + local
        return generate(self.config.distribution, index, self.seed)

    def reset(self, ids: Sequence[int] | None = None,
              episodes: Sequence[int] | None = None) -> dict[str, np.ndarray]:
        """Start new episodes in sims ``ids`` (default all) and return the observation of every sim.

        Args:
          ids: the sims to reset.
          episodes: optional, one index >= 0 per sim of ``ids``: the episode of the task's episode set each plays
            next. Episode k is what global sim k plays first: scenario ``generate(distribution, k * 100003, seed)``
            (fixed ``scenarios``: ``scenarios[k % n]``), and the domain draws, sensor noise, scenario latency and
            traffic draws of sim k from its first episode on. It depends on (config, seed, k) alone, not on which
            sim of how large a batch plays it; ``episode[i]`` is k while it runs.
        """
        ids = np.arange(self.num_envs) if ids is None else np.asarray(ids, dtype=np.int64).reshape(-1)
        if len(ids) == 0:
            return self._observation
        if episodes is None:
            self.episode[ids] += self._started[ids]
        else:
            self._restart_streams(ids, np.asarray(episodes, dtype=np.int64).reshape(-1))
        self._started[ids] = True
        self._start_episodes(ids)
        self._perceive(_mask(ids, self.num_envs), fresh=True)
        return self._observation

    def _restart_streams(self, ids: np.ndarray, episodes: np.ndarray) -> None:
        """Give sims ``ids`` the identity of global sims ``episodes`` at their first episode (see :meth:`reset`)."""
        if episodes.shape != ids.shape or (episodes < 0).any():
            raise ValueError(f"MaritimeEnv.reset: episodes must be {len(ids)} integers >= 0, one per sim of ids, "
                             f"got {episodes.tolist()!r}")
        # One id array keys every stream: the world, its current, weather and sensors, and the traffic hold it.
        self.sim_ids[ids] = episodes
        self.episode[ids] = self._episode_base[ids] = episodes
        self.world.episode[ids] = 0  # domain-randomisation counter, as after construction
        self.world.sensors._draws[ids] = 0  # sensor-noise counter, as after construction
        self.traffic.behavior.episode[ids] = 0  # traffic-draw counter, as after construction
        # The current's and the gusts' step counters are shared by all sims; tasks keep both off (default
        # CurrentConfig and WeatherConfig), so no draw of theirs enters an episode.

    def _start_episodes(self, ids: np.ndarray) -> None:
        world, config = self.world, self.config
        for i in ids:
            self.scenarios[i] = self._scenario(i)
        new = [self.scenarios[i] for i in ids]
        need = padded_sizes(new)
        if any(need[k] > self._sizes[k] for k in need):  # rare: grow the padding and lay every sim out again
            self._sizes = {k: max(need[k], self._sizes[k]) for k in need}
            self.scene = scene_arrays(self.scenarios, config.max_traffic, self._sizes)
        scene = scene_arrays(new, config.max_traffic, self._sizes)
        assign_rows(self.scene, ids, scene)
        world.assign_vessels(ids, scene.vessels)
        hull = world.hull
        start_shaft = np.sqrt(np.maximum(scene.start_nu[..., 0], 0.0) * hull.d_surge[ids] / (2 * hull.k_forward[ids]))
        world.reset(ids, eta=scene.start_eta, nu=scene.start_nu, shaft_speed=np.repeat(start_shaft[..., None], 2, -1))
        for k, i in enumerate(ids):  # per-scenario current and sensor settings (a loop over resets, not steps)
            scenario = self.scenarios[i]
            world.current.mean_speed[i] = scenario.current.speed
            world.current.mean_direction[i] = np.deg2rad(scenario.current.direction_deg)
            lo, hi = scenario.sensors.latency
            u = rng.uniform(rng.stream_key(self.seed, "scenario-latency"), self.sim_ids[i:i + 1],
                            self.episode[i] - self._episode_base[i])[0]
            world.sensors.latency[i] = lo + (hi - lo) * u
            world.sensors.noise_scale[i] = scenario.sensors.sigma_position / 0.1 if scenario.sensors.sigma_position else 0.0
            self._base_current[0][i] = world.current.mean_speed[i]
            self._base_current[1][i] = world.current.mean_direction[i]
        routes = [[None] + [v.route for v in s.traffic[:config.max_traffic]] for s in new]
        charts = [chart_field(s.static_map, s.planner.resolution) for s in new]
        self.traffic.reset(ids, world=world, routes=routes, charts=charts, archetype=scene.archetype,
                           aggressiveness=scene.aggressiveness, course=scene.course, speed=scene.speed)
        self.traffic.autopilot.reset(ids, length=hull.length[ids])
        mask = _mask(ids, self.num_envs)
        self.ego_tracker.reset(mask)
        self.true_tracker.reset(mask)
        self._waypoint[ids] = 0
        self._last_position[ids] = scene.start_eta[:, 0, :2]
        self._previous_action[ids] = 0.0
        self._min_distance[ids] = np.inf
        self._path_length[ids] = 0.0
        self._judged[ids] = self._passed[ids] = 0
        self._swerved[ids] = self._grounded[ids] = False
        for i in ids:
            self.traffic_events[i] = []
        for values in self._counts.values():
            values[ids] = 0.0
        distance = self._waypoint_distance(world.eta()[:, 0, :2])
        self._distance = np.where(mask, distance, self._distance)
        if self._buffers is not None:
            for i in ids:
                self._buffers[i].clear()

    # ------------------------------------------------------------------------------------------------
    def step(self, action: np.ndarray, proposal: np.ndarray | None = None,
             barriers: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None, abort: np.ndarray | None = None,
             counts: dict[str, np.ndarray] | None = None) -> StepResult:
        """Advance every sim one control step with the ego actions ``action`` (B, 2) = [δ, τ] ∈ [-1, 1].

        An action of another shape, non-finite or outside [-1, 1] raises a ValueError (nothing is clipped here; the
        RL adapters in :mod:`usv_mj.envs` clip and count).

        Args:
          action: the applied ego actions.
          proposal: the policy's actions before a safety shield (recorded only).
          barriers: (shield_active (B,), barrier centres (B, K, 2), radii (B, K)) the shield enforced (recorded).
          abort: (B,) bool: end these sims' episodes as "aborted" (Algorithm 2's MISSION ABORTED).
          counts: per-step counts (B,) by name (e.g. shield interventions), summed per episode into its metrics.
        """
        action = np.asarray(action, dtype=float)
        if action.shape != (self.num_envs, 2):
            raise ValueError(f"MaritimeEnv.step: action must have shape (B, 2) = ({self.num_envs}, 2), got "
                             f"{action.shape}")
        if not (action.min() >= -1.0 and action.max() <= 1.0):  # refused, not clipped; NaN fails too
            env, k = np.argwhere(~((action >= -1.0) & (action <= 1.0)))[0]
            raise ValueError(f"MaritimeEnv.step: action[{env}, {k}] = {float(action[env, k]):g} is outside [-1, 1] "
                             f"(actions are [delta, tau])")
        world, scene = self.world, self.scene
        t = world.time
        self._apply_events(t)
        traffic_action, _ = self.traffic(world.eta(), world.nu(), world.ground_velocity())
        actions = np.where(scene.active[..., None], traffic_action, 0.0)
        actions[:, 0] = action
        world.step(action=actions)
        eta, nu, velocity = world.eta(), world.nu(), world.ground_velocity()
        t = world.time
        self._ground_traffic(eta, t)

        # Waypoints, collisions and goal on the true state.
        ego = eta[:, 0]
        before, goal = advance_waypoints(ego[:, :2], self._last_position, scene.waypoints, scene.num_waypoints,
                                         self._waypoint, self._distance, self._path_length,
                                         self.config.waypoint_radius_m)
        after = self._distance.copy()
        self._last_position = ego[:, :2].copy()
        vessel_gap, obstacle_gap, collided = self._clearances(eta)
        self._min_distance = np.minimum(self._min_distance, np.minimum(vessel_gap.min(1), obstacle_gap))
        h, w = scene.map_size[:, 0], scene.map_size[:, 1]
        outside = (ego[:, 0] < -100) | (ego[:, 1] < -100) | (ego[:, 0] > h + 100) | (ego[:, 1] > w + 100)

        # Reward terms (Table 3).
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

    # ------------------------------------------------------------------------------------------------
    def _waypoint_distance(self, position: np.ndarray) -> np.ndarray:
        target = self.scene.waypoints[np.arange(self.num_envs), self._waypoint]
        return np.linalg.norm(target - position, axis=-1)

    def _clearances(self, eta: np.ndarray):
        """Centre distances to active vessels (B, T), the obstacle surface clearance (B,), and collisions."""
        scene, ego = self.scene, eta[:, 0]
        active = scene.active[:, 1:]
        gap = vessel_ranges(eta)
        vessel_gap = np.where(active, gap, np.inf)
        # Hull rectangles can only overlap within half their summed diagonals: test those pairs exactly.
        near = active & (gap < 0.5 * (scene.diagonal[:, :1] + scene.diagonal[:, 1:]))
        overlap = np.zeros_like(near)
        if near.any():
            sim, slot = np.nonzero(near)
            overlap[sim, slot] = hulls_overlap(ego[sim, :2], ego[sim, 2], scene.length[sim, 0], scene.beam[sim, 0],
                                               eta[sim, slot + 1, :2], eta[sim, slot + 1, 2], scene.length[sim, slot + 1],
                                               scene.beam[sim, slot + 1])
        circle = circle_clearance(ego[:, :2], ego[:, 2], scene.length[:, 0], scene.beam[:, 0], scene.circles,
                                  scene.circle_valid)
        polygon, _ = hull_polygon_clearance(ego[:, :2], ego[:, 2], scene.length[:, 0], scene.beam[:, 0],
                                            scene.polygons, scene.polygon_counts,
                                            (scene.polygon_centre, scene.polygon_radius),
                                            reach=self.config.reward.d_warn)
        obstacle_gap = np.minimum(circle.min(axis=1, initial=np.inf), polygon.min(axis=1, initial=np.inf))
        collided = (overlap & active).any(axis=1) | (obstacle_gap < 0.0)
        return vessel_gap, obstacle_gap, collided

    def _ground_traffic(self, eta: np.ndarray, t: np.ndarray) -> None:
        """Traffic vessels whose hull is on land or an obstacle run aground: an event, and their propulsion stops."""
        live = self.scene.active & ~self._grounded
        live[:, 0] = False
        hit = traffic_groundings(self.traffic.chart, self.scene, eta, live)
        if hit.any():  # rare: the traffic's course guard keeps vessels off the chart
            self._grounded |= hit
            self.traffic.stop(hit)
            for i, j in np.argwhere(hit):
                self.traffic_events[i].append({"kind": "traffic_grounding", "t": float(t[i]), "vessel": int(j),
                                               "position": eta[i, j, :2].tolist()})

    def _apply_events(self, t: np.ndarray) -> None:
        scene, world = self.scene, self.world
        swerve = (t[:, None] >= scene.swerve_time) & ~self._swerved & scene.active
        if swerve.any():  # usv_mj.traffic.hostile: hold the collision heading of this moment, then the route
            self.traffic.behavior.swerve(swerve, scene.swerve_speed)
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
        dropout = (t >= scene.dropout[:, 0]) & (t < scene.dropout[:, 1])
        if self._last_reading is not None and not fresh and dropout.any():  # hold the last reading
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
        in_range = vessel_ranges(eta) <= config.perception_range_m
        centre, radius, valid, _ = nearest_obstacles(ego_eta[:, :2], scene, config.max_obstacles,
                                                     config.obstacle_range_m)
        perception = Perception(ego_eta, ego_nu, eta[:, 1:], nu[:, 1:], visible & in_range, centre, radius, valid)
        velocity = ground_velocity(eta, nu)  # = perception.ego_velocity and .vessel_velocity, computed once
        ego_velocity, vessel_velocity = velocity[:, 0], velocity[:, 1:]
        partial = getattr(self, "perception", None) is not None and not update.all()  # the others keep theirs
        tracked = self.ego_tracker
        kept = (tracked.state.copy(), tracked.tcpa.copy(), tracked.dcpa.copy(), tracked.range.copy()) if partial else None
        code = tracked.update(ego_eta[:, :2], ego_eta[:, 2], ego_velocity, eta[:, 1:, :2], eta[:, 1:, 2],
                              vessel_velocity, valid=perception.vessel_valid)
        if partial:
            for array, old in zip((tracked.state, tracked.tcpa, tracked.dcpa, tracked.range, code), kept + kept[:1]):
                array[~update] = old[~update]
        trg = build_trg(ego_eta[:, :2], ego_eta[:, 2], ego_velocity, eta[:, 1:, :2], eta[:, 1:, 2], vessel_velocity,
                        perception.vessel_valid, centre, radius, valid, encounter=code, config=config.trg)
        observation = encode(perception, trg, attention_adjacency(trg), self, code, (ego_velocity, vessel_velocity))
        if not self._observation or update.all():
            self._observation = observation
        else:
            for key, value in observation.items():
                self._observation[key][update] = value[update]
        if partial:
            perception, trg = _keep_rows(perception, self.perception, update), _keep_rows(trg, self.trg, update)
        self.perception, self.trg = perception, trg

    def _count(self, record) -> None:
        from usv_mj.colregs.compliance import Verdict

        if record.result.verdict != Verdict.NOT_APPLICABLE:
            self._judged[record.env] += 1
            self._passed[record.env] += int(record.result.passed)

    def _finish(self, ids: np.ndarray, outcome: np.ndarray) -> list[dict]:
        for record in self.compliance.finish(_mask(ids, self.num_envs)):
            self._count(record)
        episodes = []
        for i in ids:
            scenario = self.scenarios[i]
            info = {
                "env": int(i), "episode": int(self.episode[i]), "distribution": scenario.distribution,
                "scenario_index": scenario.index, "scenario_seed": scenario.seed, "tier": scenario.tier,
                "outcome": OUTCOMES[outcome[i]], "success": bool(outcome[i] == 1), "collision": bool(outcome[i] == 2),
                "time_s": float(self.world.time[i]), "path_length": float(self._path_length[i]),
                "min_distance": float(self._min_distance[i]), "encounters_judged": int(self._judged[i]),
                "encounters_passed": int(self._passed[i]),
                "ccr": float(self._passed[i] / self._judged[i]) if self._judged[i] else None,
                "domain": {k: np.asarray(v[i]).tolist() for k, v in self.world.domain.items()},
                "steps": int(round(self.world.time[i] / self.dt)),
                "traffic_groundings": int(self._grounded[i].sum()),
                **{name: float(values[i]) for name, values in self._counts.items()},
            }
            episodes.append(info)
            if self._buffers is not None:
                self.records.append(self._buffers[i].finish(self, i, info))
        return episodes

    def _record_step(self, action, proposal, barriers) -> None:
        for i, buffer in enumerate(self._buffers):
            buffer.append(self, i, action[i], None if proposal is None else proposal[i],
                          None if barriers is None else tuple(b[i] for b in barriers))

    @property
    def observation(self) -> dict[str, np.ndarray]:
        return self._observation


def _mask(ids: np.ndarray, n: int) -> np.ndarray:
    mask = np.zeros(n, bool)
    mask[ids] = True
    return mask


def _keep_rows(new, old, update: np.ndarray):
    """``new`` (a :class:`Perception` or a TRG) with the sims not in ``update`` (B,) taken from ``old``: a
    partial observe (a reset of some sims) must leave what the other sims perceive exactly as it was."""
    keep = ~update

    def merge(fresh, previous):
        out = np.array(fresh, copy=True)
        out[keep] = previous[keep]
        return out

    if isinstance(new, tuple):  # the TRG, a NamedTuple; its ``kind`` (N,) is not per sim
        return new._replace(**{f: merge(getattr(new, f), getattr(old, f)) for f in new._fields if f != "kind"})
    return dataclasses.replace(new, **{f.name: merge(getattr(new, f.name), getattr(old, f.name))
                                       for f in dataclasses.fields(new)})
