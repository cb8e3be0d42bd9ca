"""Verbatim copies of the COLREGs tracker and traffic code as it was before its compiled rewrite: references of
tests/test_task_layer_kernels.py (the task core's former code: tests/reference_task_env.py).

Each class subclasses the production one and overrides only the rewritten methods with their former numpy
code (copied unchanged), so a reference object and a production object can be stepped side by side.
"""

from __future__ import annotations

import numpy as np

from usv_mj.sim import rng
from usv_mj.colregs import Encounter, EncounterTracker, cpa, true_bearing
from usv_mj.colregs.encounter import encounter_geometry, past_and_clear, risk_of_collision
from usv_mj.colregs.geometry import relative_bearing, target_range
from usv_mj.frames import wrap_pi
from usv_mj.traffic import Archetype, Autopilot, TrafficBehavior
from usv_mj.traffic.behaviors import GIVE_WAY, STAND_ON, _is_any


# --- usv_mj/traffic/geometry.py -------------------------------------------------------------------------------
def ground_velocity(eta: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Velocity over ground [v_north, v_east] (m/s) from eta (..., 3) and body nu (..., 3) (eta_dot = R(ψ) nu)."""
    c, s = np.cos(eta[..., 2]), np.sin(eta[..., 2])
    u, v = nu[..., 0], nu[..., 1]
    return np.stack([c * u - s * v, s * u + c * v], axis=-1)


def intercept_course(p_own: np.ndarray, speed: np.ndarray, p_tgt: np.ndarray, v_tgt: np.ndarray,
                     max_lead_s: float) -> np.ndarray:
    """Course (rad, clockwise from north) onto a collision course with a constant-velocity target.

    The intercept time t is the smallest positive root of |p_tgt + v_tgt t - p_own| = U t, i.e.
    (|v_tgt|² - U²) t² + 2 (r · v_tgt) t + |r|² = 0 with r = p_tgt - p_own. Without one (a target faster than
    U and running away) the lead is the range over U (lead pursuit); either is capped at ``max_lead_s``.

    Args:
        p_own: Own positions [north, east] (m), (..., 2).
        speed: Own speed U (m/s), (...).
        p_tgt: Target positions (m), (..., 2).
        v_tgt: Target velocities over ground (m/s), (..., 2).
        max_lead_s: Longest prediction horizon (s).
    """
    r = np.asarray(p_tgt, float) - np.asarray(p_own, float)
    v = np.asarray(v_tgt, float)
    speed = np.maximum(np.asarray(speed, float), 1e-6)
    a = np.einsum("...i,...i->...", v, v) - speed**2
    b = 2.0 * np.einsum("...i,...i->...", r, v)
    c = np.einsum("...i,...i->...", r, r)
    disc = b * b - 4.0 * a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    quadratic = np.abs(a) > 1e-9
    safe_a = np.where(quadratic, a, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        roots = np.stack([(-b - root) / (2.0 * safe_a), (-b + root) / (2.0 * safe_a),
                          np.where(b < 0.0, -c / np.where(b < 0.0, b, -1.0), np.inf)], axis=-1)
    valid = np.stack([quadratic & (disc >= 0.0)] * 2 + [~quadratic], axis=-1) & (roots > 0.0)
    t = np.min(np.where(valid, roots, np.inf), axis=-1)
    t = np.where(np.isfinite(t), t, np.sqrt(c) / speed)
    aim = r + v * np.minimum(t, max_lead_s)[..., None]
    return np.arctan2(aim[..., 1], aim[..., 0])


class ReferenceEncounterTracker(EncounterTracker):
    """``EncounterTracker`` with its former numpy ``update``."""

    def update(
        self,
        p_own: np.ndarray,
        psi_own: np.ndarray,
        v_own: np.ndarray,
        p_tgt: np.ndarray,
        psi_tgt: np.ndarray,
        v_tgt: np.ndarray,
        valid: np.ndarray | None = None,
    ) -> np.ndarray:
        """Advance the state one step and return it (a copy), shape ``(B, N)``.

        Args:
            p_own: Own positions (m), shape ``(B, 2)``.
            psi_own: Own headings (rad), shape ``(B,)``.
            v_own: Own velocities (m/s), shape ``(B, 2)``.
            p_tgt: Target positions (m), shape ``(B, N, 2)``.
            psi_tgt: Target headings (rad), shape ``(B, N)``.
            v_tgt: Target velocities (m/s), shape ``(B, N, 2)``.
            valid: Which target slots hold a vessel, shape ``(B, N)``; all valid if omitted.
        """
        p_own, v_own = np.asarray(p_own, float)[:, None], np.asarray(v_own, float)[:, None]
        psi_own = np.asarray(psi_own, float)[:, None]
        self.tcpa, self.dcpa = (np.broadcast_to(a, self.state.shape).copy() for a in cpa(p_own, v_own, p_tgt, v_tgt))
        self.range = np.broadcast_to(target_range(p_own, p_tgt), self.state.shape).copy()
        beta = relative_bearing(p_own, psi_own, p_tgt)
        alpha = relative_bearing(p_tgt, psi_tgt, p_own)
        fresh = np.where(risk_of_collision(self.tcpa, self.dcpa, self.range, self.config),
                         encounter_geometry(beta, alpha, self.config), Encounter.NONE)
        latched = self.state != Encounter.NONE
        released = past_and_clear(self.tcpa, self.range, self.config)
        state = np.where(latched, np.where(released, Encounter.NONE, self.state), fresh)
        if valid is not None:
            state = np.where(np.asarray(valid, bool), state, Encounter.NONE)
        self.state = state.astype(np.int8)
        return self.state.copy()


class ReferenceAutopilot(Autopilot):
    """``Autopilot`` with its former numpy control step."""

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
        course = np.broadcast_to(np.asarray(course, float), shape)
        speed = np.clip(np.broadcast_to(np.asarray(speed, float), shape), 0.0, self.max_speed)
        if not (np.isfinite(course).all() and np.isfinite(speed).all()):
            raise ValueError("Autopilot: desired course or speed contains NaN or inf")
        active = np.ones(shape, bool) if active is None else np.broadcast_to(np.asarray(active, bool), shape)
        delta = self._heading(wrap_pi(course - self.measured_course(eta, nu)), nu[..., 2], active)
        tau = self._speed(speed, nu[..., 0], active)
        return np.where(active[..., None], np.stack([delta, tau], axis=-1), 0.0)

    def _heading(self, error: np.ndarray, yaw_rate: np.ndarray, active: np.ndarray) -> np.ndarray:
        """δ = k_p e + k_i ∫ e dt - k_d r, saturated to [-1, 1], with conditional integration."""
        c = self.config
        raw = c.heading_kp * error + self.heading_ki * self.heading_integral - self.heading_kd * yaw_rate
        winding = (np.abs(raw) >= 1.0) & (np.sign(error) == np.sign(raw))
        integrate = active & ~winding & (np.abs(error) < np.deg2rad(c.integral_zone_deg))
        bound = 1.0 / np.maximum(self.heading_ki, 1e-12)
        self.heading_integral = np.where(
            integrate, np.clip(self.heading_integral + error * self.dt, -bound, bound), self.heading_integral)
        delta = c.heading_kp * error + self.heading_ki * self.heading_integral - self.heading_kd * yaw_rate
        return np.clip(delta, -1.0, 1.0)

    def _speed(self, speed: np.ndarray, surge: np.ndarray, active: np.ndarray) -> np.ndarray:
        """τ = u_d / u_max + k_p ê_u + k_i ∫ ê_u dt, saturated to [-1, 1], with conditional integration."""
        c = self.config
        error = (speed - surge) / self.max_speed
        feed_forward = speed / self.max_speed
        raw = feed_forward + c.speed_kp * error + self.speed_ki * self.speed_integral
        winding = (np.abs(raw) >= 1.0) & (np.sign(error) == np.sign(raw))
        bound = 1.0 / np.maximum(self.speed_ki, 1e-12)
        self.speed_integral = np.where(active & ~winding,
                                       np.clip(self.speed_integral + error * self.dt, -bound, bound),
                                       self.speed_integral)
        return np.clip(feed_forward + c.speed_kp * error + self.speed_ki * self.speed_integral, -1.0, 1.0)


class ReferenceTrafficBehavior(TrafficBehavior):
    """``TrafficBehavior`` with its former numpy step (and a :class:`ReferenceEncounterTracker`)."""

    def use_former_tracker(self) -> None:
        """The former layout of the behaviour's tracker: B x V envs of one target (the ego) each."""
        self._tracker = ReferenceEncounterTracker(self.shape[0] * self.shape[1], 1, self.config.colregs)

    def _forget_encounters(self, rows: np.ndarray) -> None:
        """Clear the encounters, alterations and violations of sims ``rows`` (new episode or new archetypes)."""
        if not isinstance(self._tracker, ReferenceEncounterTracker):  # first call, from TrafficBehavior.__init__
            self.use_former_tracker()
        self.encounter[rows], self.alteration[rows], self.violating[rows] = 0, 0.0, False
        env_mask = np.zeros(self.shape, bool)
        env_mask[rows] = True
        self._tracker.reset(env_mask.reshape(-1))

    @property
    def range_to_ego(self) -> np.ndarray:
        """Range (m) of each vessel to the ego at the last :meth:`step`, (B, V) (inf for the ego slot)."""
        return np.where(self.traffic_mask, self._tracker.range.reshape(self.shape), np.inf)

    def step(self, eta, nu, velocity=None):
        """The production signature; the former step computed the velocity itself."""
        return self.former_step(eta, nu)

    def former_step(self, eta: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One control step: desired course (rad) and speed (m/s) of every vessel, each (B, V).

        Args:
            eta: Poses [north, east, ψ] of all vessels (m, m, rad), (B, V, 3), true or observed.
            nu: Body velocities [u, v, r] (FRD), (B, V, 3).
        """
        eta, nu = np.asarray(eta, float), np.asarray(nu, float)
        if eta.shape != (*self.shape, 3) or nu.shape != (*self.shape, 3):
            raise ValueError(f"TrafficBehavior.step: eta and nu must have shape {(*self.shape, 3)}, got "
                             f"{eta.shape} and {nu.shape}")
        position, psi, velocity = eta[..., :2], eta[..., 2], ground_velocity(eta, nu)
        ego = self.ego_index
        p_ego, v_ego = position[:, ego:ego + 1], velocity[:, ego:ego + 1]  # (B, 1, 2)
        archetype = np.where(self.traffic_mask, self.archetype, -1)  # the ego's entry is ignored
        course, speed = self.course.copy(), self.speed.copy()
        if ((archetype == Archetype.COMPLIANT) | (archetype == Archetype.AGGRESSIVE)).any():
            encounter = self._update_encounters(position, psi, velocity, p_ego, psi[:, ego:ego + 1], v_ego)
            course, speed = self._compliant(position, p_ego, v_ego, encounter)
        erratic = archetype == Archetype.ERRATIC
        if erratic.any():
            erratic_course, erratic_speed = self._erratic()
            course, speed = np.where(erratic, erratic_course, course), np.where(erratic, erratic_speed, speed)
        adversarial = archetype == Archetype.ADVERSARIAL
        if adversarial.any():
            pursuit = self.max_speed if self.config.adversarial_speed == "max" else self.speed
            intercept = intercept_course(position, pursuit, p_ego, v_ego, self.config.adversarial_max_lead_s)
            course, speed = np.where(adversarial, intercept, course), np.where(adversarial, pursuit, speed)
        self._steps += 1
        course = np.where(self.traffic_mask, course, psi)
        speed = np.where(self.traffic_mask, np.minimum(speed, self.max_speed), nu[..., 0])
        return wrap_pi(course), speed

    def _update_encounters(self, position, psi, velocity, p_ego, psi_ego, v_ego) -> np.ndarray:
        """Advance the trackers (own = each vessel, target = the ego) and the aggressive draws; the new codes."""
        n = self.shape[0] * self.shape[1]
        previous = self.encounter
        state = self._tracker.update(
            position.reshape(n, 2), psi.reshape(n), velocity.reshape(n, 2),
            np.broadcast_to(p_ego, position.shape).reshape(n, 1, 2),
            np.broadcast_to(psi_ego, psi.shape).reshape(n, 1),
            np.broadcast_to(v_ego, velocity.shape).reshape(n, 1, 2),
            valid=self.traffic_mask.reshape(n, 1))
        encounter = state.reshape(self.shape)
        give_way = _is_any(encounter, GIVE_WAY)
        started = give_way & (previous == Encounter.NONE)
        if (started & (self.archetype == Archetype.AGGRESSIVE)).any():
            draw = rng.uniform(self._aggressive_key, self.sim_ids, self._counter(), (self.shape[1],))
            self.violating = np.where(started, (self.archetype == Archetype.AGGRESSIVE)
                                      & (draw < self.aggressiveness), self.violating)
        self.violating &= give_way
        self.encounter = encounter
        return encounter

    def _compliant(self, position, p_ego, v_ego, encounter) -> tuple[np.ndarray, np.ndarray]:
        """Course and speed of the compliant (and aggressive) archetypes (module docstring)."""
        config = self.config
        give_way = _is_any(encounter, GIVE_WAY) & ~self.violating
        alteration = np.zeros(self.shape)
        if give_way.any():  # only the give-way vessels: a handful of the B x V slots
            sim, slot = np.nonzero(give_way)
            needed = self._needed_alteration(position[sim, slot], p_ego[sim, 0], v_ego[sim, 0], encounter[sim, slot],
                                             self.course[sim, slot], self.speed[sim, slot])
            alteration[sim, slot] = np.maximum(self.alteration[sim, slot], needed)
        if config.stand_on_action_range_m > 0.0:
            tracker = self._tracker
            late = (_is_any(encounter, STAND_ON) & (tracker.range.reshape(self.shape) < config.stand_on_action_range_m)
                    & (tracker.dcpa.reshape(self.shape) < config.passing_distance_m)
                    & (tracker.tcpa.reshape(self.shape) > 0.0))
            held = _is_any(encounter, STAND_ON) & (self.alteration > 0.0)  # Rule 17(b) action, once taken
            alteration = np.where(late | held, np.deg2rad(config.max_alteration_deg), alteration)
        self.alteration = alteration
        course = self.course + alteration
        if config.violation == "toward":
            course = np.where(self.violating, true_bearing(position, p_ego), course)
        return course, self.speed.copy()

    def _needed_alteration(self, position, p_ego, v_ego, encounter, course, speed) -> np.ndarray:
        """Smallest candidate starboard alteration that passes the ego as the rules require, (n,) rad.

        Arguments are the n give-way vessels' positions (n, 2), the ego's position and velocity (n, 2), the
        encounter codes, route courses and speeds (n,).

        For each candidate course χ = route course + a, at route speed and with the ego's velocity held, the
        CPA must be at least ``passing_distance_m`` away (or already past), with the ego to port at the CPA in a
        head-on (port-to-port, Rule 14) and the vessel astern of the ego in a crossing (Rule 15). Where no
        candidate passes, the largest is taken.
        """
        candidates = self.config.alterations  # (K,)
        chi = course[..., None] + candidates  # (n, K)
        heading = np.stack([np.cos(chi), np.sin(chi)], axis=-1)
        v_own = speed[..., None, None] * heading  # (n, K, 2)
        p_own, p_tgt, v_tgt = position[:, None], p_ego[:, None], v_ego[:, None]
        tcpa, dcpa = cpa(p_own, v_own, p_tgt, v_tgt)
        ahead = (tcpa > 0.0) & np.isfinite(tcpa)
        r_cpa = (p_tgt - p_own) + (v_tgt - v_own) * np.where(ahead, tcpa, 0.0)[..., None]  # own -> ego at CPA
        ego_to_port = heading[..., 0] * r_cpa[..., 1] - heading[..., 1] * r_cpa[..., 0] < 0.0
        astern_of_ego = np.einsum("...i,...i->...", r_cpa, np.broadcast_to(v_tgt, r_cpa.shape)) >= 0.0
        code = encounter[..., None]
        side = np.where(code == Encounter.HEAD_ON, ego_to_port,
                        np.where(code == Encounter.CROSSING_GIVE_WAY, astern_of_ego, True))
        ok = ~ahead | ((dcpa >= self.config.passing_distance_m) & side)
        first = np.where(ok.any(axis=-1), np.argmax(ok, axis=-1), len(candidates) - 1)
        return candidates[first]

    def _erratic(self) -> tuple[np.ndarray, np.ndarray]:
        """Advance the erratic random walk one step; course and speed of the erratic archetype."""
        config = self.config
        draw = rng.uniform(self._erratic_key, self.sim_ids, self._counter(), (self.shape[1], 4))
        event = draw[..., 0] < -np.expm1(-self.control_dt / config.erratic_mean_interval_s)
        low, high = np.deg2rad(config.erratic_course_change_deg)
        change = np.where(draw[..., 1] < 0.5, -1.0, 1.0) * (low + (high - low) * draw[..., 2])
        factor = 1.0 + config.erratic_speed_change * (2.0 * draw[..., 3] - 1.0)
        self.course_offset = np.where(event, wrap_pi(self.course_offset + change), self.course_offset)
        self.speed_factor = np.where(event, factor, self.speed_factor)
        return self.course + self.course_offset, np.minimum(self.speed * self.speed_factor, self.max_speed)
