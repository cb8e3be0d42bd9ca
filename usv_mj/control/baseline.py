"""The classical baseline: LOS waypoint guidance with COLREGs-aware velocity-obstacle avoidance, batched over B.

Each control step, for every sim at once (no Python loop over sims or vessels):

1. **Guidance.** Lookahead-based LOS along the current Theta* leg, or along a Theta* detour when the way back to
   it is blocked by the chart (Fossen 2021, §12.4.2; :func:`~usv_mj.control.guidance.los_course`,
   :mod:`~usv_mj.control.replan`), gives the course χ_LOS; the desired speed U_d is the cruise speed
   ``cruise_speed_fraction`` · u_max, lowered in congestion. While the ego is the stand-on vessel of an encounter
   (Rule 17(a)) the desired course is instead the course it had at the onset (it holds course and speed), as
   long as that course is clear of the chart and of imminent danger (Rule 17(b)).
2. **Candidates.** Course offsets around χ_LOS times speed factors of U_d, a sprint speed per offset, the held
   course and the previous choice, each rolled out and checked against every perceived vessel and the chart
   (:mod:`usv_mj.control.avoidance`: velocity obstacles after Fiorini & Shiller 1998 in the CPA form of Kuwata et
   al. 2014, with COLREGs preferences for Rules 13-17).
3. **Choice.** The cheapest candidate: the worst predicted safety violation (w_collision, graded by depth and
   imminence, so that with no safe candidate the one with the largest and latest closest approach wins;
   groundings weigh double), then COLREGs preferences (w_colregs), proximity, deviation from the desired course
   and speed and the change from the previous command. The previous choice is kept unless another is cheaper by
   ``hysteresis`` (no chattering); the desired candidate is taken whenever it carries no cost of risk at all.
4. **Control.** The heading and speed :class:`usv_mj.traffic.Autopilot` turns the choice into [δ, τ]; the
   heading command is the chosen course over ground less a low-passed crab angle, frozen during encounters
   judged on heading (head-on, stand-on), so that limits on course changes there are limits on heading changes.
   Its heading gains are pole-placed on the hull's Nomoto model (:mod:`usv_mj.control.dynamics`).
   Everything above works on a filtered ego pose and velocity (a fixed-gain complementary observer, Fossen 2021
   §13.1), not on the raw perception: a small hull's measured course is mostly sensor noise.

It reads only what the ego may know: ``env.perception`` (noisy, delayed), the chart and waypoints
(``env.scene``, ``env.scenarios``), the current waypoint ``env._waypoint``, the ego's encounter codes
``env.ego_tracker`` and its own hull: every figure of its own motion it predicts with (top speed, turn rate and
turn lag, speed time constant, turning radius) and the autopilot's heading gains come from the sim's Fossen
parameters (:func:`~usv_mj.control.dynamics.hull_figures`), so the same thresholds hold on the usv16 and on
Task_Heavy's hull.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from usv_mj.colregs import Encounter
from usv_mj.control.avoidance import (
    follow_guidance,
    hold_cost,
    rollout,
    safety_cost,
    severity,
    static_clearance,
    vessel_costs,
    vessel_geometry,
)
from usv_mj.control.config import BaselineConfig
from usv_mj.control.dynamics import hull_figures
from usv_mj.control.guidance import ClearanceMap, los_course
from usv_mj.control.replan import Detours
from usv_mj.geometry import ground_velocity, wrap_pi
from usv_mj.traffic import Autopilot


class BaselineController:
    """LOS + COLREGs velocity-obstacle controller over the B sims of a :class:`~usv_mj.tasks.core.MaritimeEnv`.

    Call it with the env after every ``step``/``reset``; it returns the ego actions [δ, τ] (B, 2). New episodes
    (auto-resets) are detected from ``env.episode``; :meth:`reset` forces a re-initialisation of some sims.

    Args:
        config: Guidance, candidate, COLREGs and autopilot parameters.

    Attributes:
        last: Diagnostics of the last call, (B,) each: ``course`` (rad) and ``speed`` (m/s) commanded,
            ``desired_course``, ``desired_speed``, ``cost`` of the choice, ``nominal`` (the desired candidate was
            chosen), ``holding`` (stand-on, holding course).
    """

    def __init__(self, config: BaselineConfig = BaselineConfig()):
        if not isinstance(config, BaselineConfig):
            raise ValueError(f"BaselineController: config must be a BaselineConfig, got {type(config).__name__}")
        self.config = config
        self.num_envs = self.num_targets = 0
        self._env_id: int | None = None
        self.last: dict[str, np.ndarray] = {}

    def reset(self, ids: Sequence[int] | np.ndarray | None = None) -> None:
        """Forget the state of sims ``ids`` (default all); they are re-initialised on the next call."""
        if self.num_envs:
            self._stale[slice(None) if ids is None else np.asarray(ids, dtype=np.int64).reshape(-1)] = True

    # ------------------------------------------------------------------------------------------------------
    def _allocate(self, env) -> None:
        b, t = env.num_envs, env.num_vessels - 1
        self.num_envs, self.num_targets, self._env_id = b, t, id(env)
        self._stale, self._episode = np.ones(b, bool), np.full(b, -1, np.int64)
        self.clearance = ClearanceMap(b)
        self.detours = Detours(b, self.config.replan_cooldown_s)
        self.autopilot = Autopilot(np.ones((b, 1)), np.ones((b, 1)), self.config.autopilot, env.dt)
        self.length, self.max_speed = np.ones(b), np.ones(b)
        self.turn_rate, self.speed_time_constant, self.turn_lag = np.ones(b), np.ones(b), np.zeros(b)
        self.heading_gain_ratio, self.turning_radius = np.ones(b), np.ones(b)
        self.previous_course, self.previous_speed = np.zeros(b), np.zeros(b)
        self.previous_nominal, self._blocked = np.ones(b, bool), np.zeros(b, bool)
        self.crab, self.current = np.zeros(b), np.zeros((b, 2))
        self.eta, self.nu = np.zeros((b, 3)), np.zeros((b, 3))
        self.reference_course, self.reference_speed = np.zeros((b, t)), np.zeros((b, t))
        self.reference_heading, self.max_starboard = np.zeros((b, t)), np.zeros((b, t))
        self.min_speed_ratio = np.ones((b, t))
        self._code = np.zeros((b, t), np.int8)

    def _initialise(self, env, rows: np.ndarray) -> None:
        """Per-episode state of sims ``rows``: chart, hull, autopilot, estimates, encounter references."""
        hull = env.world.hull
        for i in rows:  # one raster per new episode (not on the per-step path)
            self.clearance.set(int(i), env.scenarios[i], self.config.wall_margin_m)
        self.detours.reset(rows)
        figures = hull_figures(hull, self.config.cruise_speed_fraction, autopilot=self.config.autopilot)
        self.length[rows], self.max_speed[rows] = figures.length[rows], figures.max_speed[rows]
        self.turn_rate[rows], self.turn_lag[rows] = figures.turn_rate[rows], figures.turn_lag[rows]
        self.speed_time_constant[rows] = figures.surge_time_constant[rows]
        self.turning_radius[rows] = figures.turning_radius[rows]
        # The autopilot's k_p is common to its slots: the heading error it sees is scaled by k_p / k_p,0 (and its
        # k_i divided by that ratio), which gives each sim its own pole-placed [k_p, k_d, k_i].
        kp, kd, ki = figures.heading_gains[rows].T
        self.heading_gain_ratio[rows] = kp / self.config.autopilot.heading_kp
        self.autopilot.reset(rows, max_speed=self.max_speed[rows, None])
        self.autopilot.heading_kd[rows, 0] = kd
        self.autopilot.heading_ki[rows, 0] = ki / self.heading_gain_ratio[rows]
        self.previous_course[rows] = env.perception.ego_eta[rows, 2]
        self.previous_speed[rows], self.previous_nominal[rows], self._blocked[rows] = 0.0, True, False
        self.crab[rows], self.current[rows] = 0.0, 0.0
        self.eta[rows], self.nu[rows] = env.perception.ego_eta[rows], env.perception.ego_nu[rows]
        for array in (self.reference_course, self.reference_speed, self.reference_heading, self.max_starboard):
            array[rows] = 0.0
        self.min_speed_ratio[rows], self._code[rows] = 1.0, Encounter.NONE
        self._episode[rows], self._stale[rows] = env.episode[rows], False

    # ------------------------------------------------------------------------------------------------------
    def __call__(self, env) -> np.ndarray:
        """Ego actions [δ, τ] ∈ [-1, 1], (B, 2), for the current perception of ``env``."""
        if self.num_envs != env.num_envs or self.num_targets != env.num_vessels - 1 or self._env_id != id(env):
            self._allocate(env)
        fresh = self._stale | (self._episode != env.episode)
        if fresh.any():
            self._initialise(env, np.flatnonzero(fresh))
        c, b, p = self.config, self.num_envs, env.perception
        rows, length = np.arange(b), self.length
        eta, nu = self._filter(env, fresh)
        position, psi, velocity = eta[:, :2], eta[:, 2], ground_velocity(eta, nu)
        speed = np.linalg.norm(velocity, axis=-1)
        course = np.where(speed > 0.1 * self.max_speed, np.arctan2(velocity[:, 1], velocity[:, 0]), psi)
        hard = (0.5 + c.static_margin_lengths) * length

        # 1. Guidance and encounters.
        los, leg_start, leg_end, lookahead = self._guidance(env, position, hard)
        valid, target_position, target_velocity = p.vessel_valid, p.vessel_eta[..., :2], p.vessel_velocity
        ranges = np.linalg.norm(target_position - position[:, None], axis=-1)
        crowd = (valid & (ranges < c.congestion_range_lengths * length[:, None])).sum(axis=1)
        cruise = c.cruise_speed_fraction * self.max_speed
        desired_speed = cruise * np.maximum(c.min_speed_fraction, 1.0 - c.congestion_slowdown * crowd)
        active, stand_on, acted = self._encounters(env, valid, psi, speed)
        holding = stand_on.any(axis=1)
        hold_course = self.reference_course[rows, np.argmax(stand_on, axis=1)]
        self._estimate(env, active, stand_on, psi, course, speed, nu)

        # 2. Candidates (B, K): offsets x (speeds + sprint) around χ_LOS, then the held course, then the previous.
        offsets, factors = np.deg2rad(np.asarray(c.course_offsets_deg)), np.asarray(c.speed_factors)
        sprint = np.maximum(c.sprint_speed_fraction * self.max_speed, desired_speed)
        grid_speed = np.concatenate([desired_speed[:, None] * factors, sprint[:, None]], axis=1)  # (B, S)
        grid_course = los[:, None, None] + offsets[None, :, None] + 0.0 * grid_speed[:, None]
        los_index = (int(np.flatnonzero(offsets == 0.0)[0]) * grid_speed.shape[1]
                     + int(np.flatnonzero(factors == 1.0)[0]))
        hold_index = grid_course[0].size
        previous = np.where(self.previous_nominal, np.where(holding, hold_course, los), self.previous_course)
        cand_course = wrap_pi(np.concatenate([grid_course.reshape(b, -1), hold_course[:, None], previous[:, None]], 1))
        cand_speed = np.concatenate([np.broadcast_to(grid_speed[:, None], grid_course.shape).reshape(b, -1),
                                     desired_speed[:, None],
                                     np.where(self.previous_nominal, desired_speed, self.previous_speed)[:, None]], 1)
        sprinting = cand_speed > desired_speed[:, None] + 1e-9

        # Predictions: turn-phase rollouts (drifting with the current when slow), vessels and chart.
        side = np.stack([-np.sin(cand_course), np.cos(cand_course)], axis=-1)
        slow = np.clip(1.0 - cand_speed / (c.drift_speed_fraction * cruise[:, None]), 0.0, 1.0)
        drift = (slow * np.einsum("bki,bi->bk", side, self.current))[..., None] * side
        turn_rate, time_constant = self.turn_rate, self.speed_time_constant
        track = rollout(position, course, speed, cand_course, cand_speed, turn_rate, time_constant, self.turn_lag,
                        drift, c)
        track = follow_guidance(track, los_index, position, course, speed, desired_speed,
                                lambda q: los_course(q, leg_start, leg_end, lookahead)[0], turn_rate, time_constant,
                                c.static_reach_lengths * length, c)
        geometry = vessel_geometry(track, position, target_position, target_velocity, p.vessel_eta[..., 2], valid,
                                   c.horizon_s)
        to_end = leg_end - position
        aligned = ((np.abs(wrap_pi(cand_course - np.arctan2(to_end[:, 1], to_end[:, 0])[:, None])) < np.deg2rad(20.0))
                   | (np.abs(wrap_pi(cand_course - los[:, None])) < np.deg2rad(20.0)))
        limit = np.where(aligned, (np.linalg.norm(to_end, axis=-1) + length)[:, None], np.inf)
        clearance, clearance_time = static_clearance(track, self.clearance, c.static_floor_speed_fraction * cruise,
                                                     c.static_reach_lengths * length, limit, c)
        grounding, shallow = severity(clearance, clearance_time, hard[:, None],
                                      (hard + c.static_comfort_lengths * length)[:, None], c.static_horizon_s, c)

        # 3. Rule 17: hold while the held course is clear of the chart and brings no vessel within d_safe before
        # stand_on_danger_s (stand-on targets) or the horizon (others); the stand-on targets' later risk is theirs.
        d_safe = (c.safety_factor * (length[:, None] + env.scene.length[:, 1:])
                  + c.safety_margin_lengths * length[:, None])
        overtaking = np.minimum(c.overtaking_factor * env.config.colregs.overtaking_min_distance_m,
                                d_safe + self.turning_radius[:, None])
        d_safe = np.where(active == Encounter.OVERTAKING, np.maximum(d_safe, overtaking), d_safe)
        short = np.where(stand_on, c.stand_on_danger_s, c.horizon_s)
        danger = valid & (geometry.min_distance[:, hold_index] < d_safe) & (geometry.min_time[:, hold_index] < short)
        hold = holding & ~danger.any(axis=1) & (grounding[:, hold_index] <= 0.0)
        nominal = np.where(hold, hold_index, los_index)
        desired = np.where(hold, hold_course, los)
        horizon = np.where(stand_on & hold[:, None], c.stand_on_danger_s, c.horizon_s)

        # Costs (B, K) and the choice.
        deviation = wrap_pi(cand_course - desired[:, None])
        cost = c.w_course * np.abs(deviation) / (0.5 * np.pi) * np.where(deviation < 0.0, c.port_factor, 1.0)
        cost = cost + c.w_speed * np.abs(1.0 - np.minimum(cand_speed, desired_speed[:, None])
                                         / np.maximum(desired_speed[:, None], 1e-9))
        cost = cost + c.w_sprint * sprinting + c.w_stop * (cand_speed <= 1e-9)
        cost = cost + c.w_switch * np.abs(wrap_pi(cand_course - self.previous_course[:, None])) / (0.5 * np.pi)
        early = env.config.colregs.early_action_time_s
        turn_time = np.deg2rad(c.min_alteration_deg) / turn_rate + self.turn_lag
        late = env.ego_tracker.tcpa < early + turn_time[:, None] + 2.0
        worst, total, near, rules = vessel_costs(geometry, valid, d_safe, c.comfort_factor * d_safe, horizon, active,
                                                 cand_course, cand_speed, self.reference_course,
                                                 self.reference_speed, acted, late,
                                                 env.ego_tracker.tcpa < early + 1.0, c)
        held = hold_cost(hold, deviation, cand_speed / np.maximum(desired_speed[:, None], 1e-6), c)
        risky = safety_cost(worst, total, grounding, c) + near + shallow + rules + held
        cost = cost + risky
        self._blocked = grounding[rows, los_index] > 0.0  # the LOS way is blocked: re-plan (next step)
        best = np.argmin(cost, axis=1)
        free = risky[rows, nominal] <= 1e-9
        keep = ~free & (cost[:, -1] <= cost[rows, best] + c.hysteresis)
        choice = np.where(free, nominal, np.where(keep, cost.shape[1] - 1, best))
        chosen_course, chosen_speed = cand_course[rows, choice], cand_speed[rows, choice]
        is_nominal = (choice == nominal) | (keep & self.previous_nominal)
        self.previous_course, self.previous_speed, self.previous_nominal = chosen_course, chosen_speed, is_nominal
        self._candidates = (cand_course, cand_speed, cost)
        self._debug = {"vessel": worst, "rules": rules, "chart": grounding, "active": active, "geometry": geometry,
                       "d_safe": d_safe, "clearance": clearance, "los_index": los_index, "hold_index": hold_index}
        self.last = {"course": chosen_course, "speed": chosen_speed, "desired_course": desired,
                     "desired_speed": desired_speed, "cost": cost[rows, choice], "nominal": is_nominal, "holding": hold}

        # 4. Heading (course over ground less the crab angle) and speed autopilot.
        measured = self.autopilot.measured_course(eta[:, None], nu[:, None])[:, 0]
        error = np.clip(self.heading_gain_ratio * wrap_pi(chosen_course - self.crab - measured), -3.0, 3.0)
        heading = measured + error  # |error| < pi: the autopilot's own wrap keeps its sign
        action = self.autopilot(eta[:, None], nu[:, None], heading[:, None], chosen_speed[:, None])
        return action[:, 0]

    # ------------------------------------------------------------------------------------------------------
    def _guidance(self, env, position: np.ndarray, hard: np.ndarray):
        """LOS course (B,) along the current task leg or detour leg, that leg's start and end (B, 2) and the
        lookahead distance (B,)."""
        c, scene, rows = self.config, env.scene, np.arange(self.num_envs)
        k = env._waypoint
        waypoint = scene.waypoints[rows, k]
        start = np.where((k > 0)[:, None], scene.waypoints[rows, np.maximum(k - 1, 0)], scene.start_eta[:, 0, :2])
        radius = np.full(self.num_envs, env.config.waypoint_radius_m)
        leg_start, leg_end, _ = self.detours.leg(position, k, start, waypoint, radius)
        if self.detours.update(env, position, leg_end, waypoint, k, self.clearance, hard, env.dt, self._blocked):
            leg_start, leg_end, _ = self.detours.leg(position, k, start, waypoint, radius)
        lookahead = np.maximum(c.lookahead_lengths * self.length, env.config.waypoint_radius_m)
        return los_course(position, leg_start, leg_end, lookahead)[0], leg_start, leg_end, lookahead

    def _encounters(self, env, valid: np.ndarray, psi: np.ndarray, speed: np.ndarray):
        """Latch the course, heading and speed at each encounter onset and track the action taken since.

        Returns the codes of the encounters still ahead of their CPA (B, T), which of them make the ego the
        stand-on vessel (B, T), and whether the ego has already taken its apparent action in each (B, T).
        """
        c, tracker = self.config, env.ego_tracker
        code = np.where(valid, tracker.state, Encounter.NONE).astype(np.int8)
        onset = (code != Encounter.NONE) & (code != self._code)
        self._code = code
        self.reference_course = np.where(onset, wrap_pi(psi + self.crab)[:, None], self.reference_course)
        self.reference_speed = np.where(onset, speed[:, None], self.reference_speed)
        self.reference_heading = np.where(onset, psi[:, None], self.reference_heading)
        turned = wrap_pi(psi[:, None] - self.reference_heading)
        self.max_starboard = np.where(onset, 0.0, np.maximum(self.max_starboard, turned))
        slowed = speed[:, None] / np.maximum(self.reference_speed, 1e-6)
        self.min_speed_ratio = np.where(onset, 1.0, np.minimum(self.min_speed_ratio, slowed))
        acted = (self.max_starboard >= np.deg2rad(c.achieved_alteration_deg)) | (
            (code == Encounter.CROSSING_GIVE_WAY) & (self.min_speed_ratio <= c.apparent_speed_fraction))
        closing = (tracker.tcpa > 0.0) & np.isfinite(tracker.tcpa)
        active = np.where(closing & valid, code, Encounter.NONE)
        stand_on = (active == Encounter.CROSSING_STAND_ON) | (active == Encounter.OVERTAKEN)
        return active, stand_on, acted

    def _filter(self, env, fresh: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Filtered ego pose η̂ (B, 3) and body velocity ν̂ (B, 3) from the noisy perception.

        A complementary (fixed-gain observer) filter, Fossen 2021 §13.1: the velocity [u, v] is low-passed with
        ``velocity_filter_time_constant_s``, the yaw rate r is taken as measured; the pose is predicted with
        η̂ += dt R(ψ̂) ν̂ and corrected towards the measurement with ``pose_filter_time_constant_s``. Heading and
        velocity noise (a few degrees and 0.1 m/s) barely matter at the usv16's 6 m/s but make up most of a
        2 m hull's measured course at 1 m/s, and an unfiltered heading loop answers them with full rudder.
        Sims that just started an episode (``fresh``) take the measurement as it is.
        """
        c, p, dt = self.config, env.perception, env.dt
        gain_nu = 1.0 - np.exp(-dt / c.velocity_filter_time_constant_s) if c.velocity_filter_time_constant_s else 1.0
        gain_eta = 1.0 - np.exp(-dt / c.pose_filter_time_constant_s) if c.pose_filter_time_constant_s else 1.0
        nu = self.nu.copy()
        nu[:, :2] = nu[:, :2] + gain_nu * (p.ego_nu[:, :2] - nu[:, :2])
        nu[:, 2] = p.ego_nu[:, 2]
        predicted = self.eta.copy()
        predicted[:, :2] = predicted[:, :2] + dt * ground_velocity(self.eta, nu)
        predicted[:, 2] = predicted[:, 2] + dt * nu[:, 2]
        innovation = p.ego_eta - predicted
        innovation[:, 2] = wrap_pi(innovation[:, 2])
        eta = predicted + gain_eta * innovation
        eta[:, 2] = wrap_pi(eta[:, 2])
        eta = np.where(fresh[:, None], p.ego_eta, eta)
        nu = np.where(fresh[:, None], p.ego_nu, nu)
        self.eta, self.nu = eta, nu
        return eta, nu

    def _estimate(self, env, active, stand_on, psi, course, speed, nu) -> None:
        """Crab angle β = χ - ψ (low-passed; frozen while an encounter judged on heading is open) and the current
        across the heading (from the sway over ground while running straight)."""
        c, p = self.config, env.perception
        on_heading = ((active == Encounter.HEAD_ON) | stand_on).any(axis=1)
        gain = 1.0 - np.exp(-env.dt / c.crab_time_constant_s)
        measured = np.where(speed > 0.1 * self.max_speed, wrap_pi(course - psi), self.crab)
        self.crab = np.where(on_heading, self.crab, self.crab + gain * wrap_pi(measured - self.crab))
        across = np.stack([-np.sin(psi), np.cos(psi)], axis=-1)
        straight = (speed > 0.2 * self.max_speed) & (np.abs(nu[:, 2]) < np.deg2rad(2.0))
        innovation = nu[:, 1] - np.einsum("bi,bi->b", self.current, across)
        rate = np.where(straight, 1.0 - np.exp(-env.dt / c.current_time_constant_s), 0.0)
        self.current = self.current + (rate * innovation)[:, None] * across
