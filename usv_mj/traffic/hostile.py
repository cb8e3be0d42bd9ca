"""Bounded hostile manoeuvres of traffic vessels: the adversarial archetype's closing and the sudden swerve.

Both override a vessel's archetype command (course, speed) for a bounded time and then hand it back, so the
vessel resumes its route (course and speed from :meth:`TrafficBehavior.set_route`, or whatever route-following
feeds them). State per (sim, slot): IDLE -> ACTIVE -> DONE, once per episode.

* **Adversarial closing** (:attr:`Archetype.ADVERSARIAL`, paper §3.5.2 Table 4 "adversarial agents violating
  COLREGs"). The vessel ignores the rules: it never gives way, never slows down for the ego, and when a risk of
  collision with the ego arises (Rule 7 on its own and the ego's velocities over ground: closing, TCPA <=
  ``colregs.tcpa_threshold_s``, DCPA <= ``colregs.dcpa_threshold_m``, range <= ``colregs.detection_range_m``) it
  *closes*: it steers for the intercept point of a constant-velocity prediction of the ego
  (:func:`~usv_mj.traffic.geometry.intercept_course`, which cuts across the ego's bow when the ego holds course) at
  its route speed times ``adversarial_speed_factor`` (> 1: it speeds up where the rules would have it slow down;
  capped at its top speed), re-aimed every step while the intercept is more than ``adversarial_commit_s`` ahead
  and held from then on (a helmsman who keeps pointing at the ego from afar and commits to his heading for the
  final approach), for at most ``adversarial_close_s`` or until the closest approach has passed (the range
  opens), then resumes its route.
* **Sudden swerve** (:class:`~usv_mj.scenarios.events.SuddenSwerve`, paper §5.9 and Fig. 14: "a high-speed vessel
  programmed to suddenly swerve towards our USV at the last moment"). Until the event the vessel holds its
  scenario track (the scenario gives it a near-miss track that passes the ego); at the event it turns onto the
  collision course of that moment (the intercept course at the event's speed, computed once: no re-aiming) and
  holds that heading for at most ``swerve_hold_s`` or until the closest approach has passed, then resumes its
  route. A pursuer ignores the event: it is on a collision course already.

The relentless homing of the :attr:`Archetype.PURSUER` (re-aimed at its top speed for the whole episode, no
release) is not bounded and lives in :class:`~usv_mj.traffic.behaviors.TrafficBehavior` itself.
"""

from __future__ import annotations

import numpy as np

from usv_mj.geometry import cpa
from usv_mj.traffic.geometry import intercept_kernel

IDLE, ACTIVE, DONE = 0, 1, 2


class HostileManoeuvres:
    """State of the bounded hostile manoeuvres of (B, V) vessel slots (module docstring).

    Args:
        shape: (B, V).
        config: A :class:`~usv_mj.traffic.behaviors.BehaviorConfig` (its ``colregs`` thresholds, ``adversarial_*``,
            ``swerve_hold_s`` and ``intercept_max_lead_s``).
        control_dt: Interval between calls of :meth:`apply` (s).
        ego_index: The ego's slot.

    Attributes:
        phase: IDLE (0), ACTIVE (1) or DONE (2), (B, V) int8.
        left: Time the active manoeuvre may still last (s), (B, V).
        speed: Speed of the active (or pending) manoeuvre (m/s), (B, V).
        heading: Latched course of an active swerve or committed closing (rad); NaN while re-aimed, (B, V).
        pending: Swerves ordered by :meth:`swerve`, started at the next :meth:`apply`, (B, V) bool.
    """

    def __init__(self, shape: tuple[int, int], config, control_dt: float, ego_index: int):
        self.shape, self.config, self.dt, self.ego_index = shape, config, float(control_dt), int(ego_index)
        self.phase = np.zeros(shape, np.int8)
        self.left, self.speed = np.zeros(shape), np.zeros(shape)
        self.heading = np.full(shape, np.nan)
        self.pending = np.zeros(shape, bool)

    def reset(self, rows: np.ndarray) -> None:
        """Forget the manoeuvres of sims ``rows`` (a new episode)."""
        self.phase[rows], self.left[rows], self.speed[rows] = IDLE, 0.0, 0.0
        self.heading[rows], self.pending[rows] = np.nan, False

    def swerve(self, mask: np.ndarray, speed: np.ndarray) -> None:
        """Order a sudden swerve of the slots ``mask`` (B, V) at ``speed`` (m/s, (B, V)), from the next step on."""
        mask = np.asarray(mask, bool)
        self.pending |= mask
        self.speed = np.where(mask, np.broadcast_to(np.asarray(speed, float), self.shape), self.speed)

    def apply(self, adversarial: np.ndarray, pursuer: np.ndarray, eta: np.ndarray, velocity: np.ndarray,
              route_speed: np.ndarray, max_speed: np.ndarray, course: np.ndarray, speed: np.ndarray) -> None:
        """Advance the manoeuvres one step and override ``course`` (rad) and ``speed`` (m/s), (B, V), in place.

        Args:
            adversarial, pursuer: Which slots have these archetypes (ego slot excluded), (B, V) bool.
            eta: Poses (m, m, rad), (B, V, 3); velocity: velocities over ground (m/s), (B, V, 2).
            route_speed, max_speed: Route and top speeds (m/s), (B, V).
        """
        config, ego = self.config, self.ego_index
        self.pending &= ~pursuer
        idle = adversarial & (self.phase == IDLE)
        if not (idle.any() or self.pending.any() or (self.phase == ACTIVE).any()):
            return
        p_ego, v_ego = np.ascontiguousarray(eta[:, ego, :2]), np.ascontiguousarray(velocity[:, ego])
        if idle.any():
            colregs = config.colregs
            tcpa, dcpa = cpa(eta[..., :2], velocity, p_ego[:, None], v_ego[:, None])
            distance = np.linalg.norm(eta[..., :2] - p_ego[:, None], axis=-1)
            risk = (idle & (tcpa > 0.0) & (tcpa <= colregs.tcpa_threshold_s) & (dcpa <= colregs.dcpa_threshold_m)
                    & (distance <= colregs.detection_range_m))
            self._start(risk, config.adversarial_close_s,
                        np.minimum(route_speed * config.adversarial_speed_factor, max_speed), np.nan)
        if self.pending.any():
            latched = np.full(self.shape, np.nan)
            intercept_kernel(eta, self.speed, p_ego, v_ego, float(config.intercept_max_lead_s), self.pending, latched)
            self._start(self.pending, config.swerve_hold_s, self.speed, latched)
            self.pending[:] = False
        active = self.phase == ACTIVE
        if not active.any():
            return
        aim = self.heading.copy()
        aiming = active & np.isnan(self.heading)
        if aiming.any():
            intercept_kernel(eta, self.speed, p_ego, v_ego, float(config.intercept_max_lead_s), aiming, aim)
            own = self.speed[..., None] * np.stack([np.cos(aim), np.sin(aim)], axis=-1)
            tcpa, _ = cpa(eta[..., :2], np.where(aiming[..., None], own, 0.0), p_ego[:, None], v_ego[:, None])
            self.heading = np.where(aiming & (tcpa <= config.adversarial_commit_s), aim, self.heading)
        np.copyto(course, aim, where=active)
        np.copyto(speed, self.speed, where=active)
        self.left -= np.where(active, self.dt, 0.0)
        opening = np.einsum("bvi,bvi->bv", p_ego[:, None] - eta[..., :2], v_ego[:, None] - velocity) > 0.0
        self.phase[active & ((self.left < 0.5 * self.dt) | opening)] = DONE  # half a step: no float drift

    def _start(self, mask: np.ndarray, duration: float, speed: np.ndarray, heading) -> None:
        self.phase[mask], self.left[mask] = ACTIVE, float(duration)
        self.speed = np.where(mask, speed, self.speed)
        self.heading = np.where(mask, heading, self.heading)
