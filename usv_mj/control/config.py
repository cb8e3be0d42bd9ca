"""Parameters of the classical baseline controller (:mod:`usv_mj.control.baseline`), one frozen dataclass.

Lengths that must scale with the vessel are given in ego lengths L (the usv16 is 16 m, the Task_Heavy Otter 2 m),
times in seconds, angles in degrees, speeds as fractions of the ego's calm-water top speed u_max. What the
controller predicts of its own motion (turn rate, turn lag, speed time constant, turning radius, heading gains)
is not configured here: it comes from each sim's hull (:func:`usv_mj.control.dynamics.hull_figures`).
"""

from __future__ import annotations

import dataclasses
import math

from usv_mj.traffic import AutopilotConfig
from usv_mj.validation import check_range


def _degrees(owner: str, name: str, values: tuple[float, ...], low: float, high: float) -> tuple[float, ...]:
    values = tuple(float(v) for v in values)
    if not values or any(not (math.isfinite(v) and low <= v <= high) for v in values):
        raise ValueError(f"{owner}.{name} must be a non-empty tuple of finite values in [{low:g}, {high:g}], got "
                         f"{values!r}")
    if len(set(values)) != len(values):
        raise ValueError(f"{owner}.{name} has duplicates: {values!r}")
    return values


@dataclasses.dataclass(frozen=True)
class BaselineConfig:
    """LOS guidance, velocity-obstacle candidates, COLREGs preferences and the autopilot of the baseline.

    Raises:
        ValueError: on construction, naming the field, its value and the allowed range.
    """

    # --- guidance (Fossen 2021, §12.4.2) -----------------------------------------------------------------------
    lookahead_lengths: float = 3.0
    """LOS lookahead distance Δ in ego lengths; Δ is at least the task's waypoint radius. Allowed (0, 50]."""
    cruise_speed_fraction: float = 0.7
    """Cruise speed U_c as a fraction of u_max (the scenarios' nominal ego speed). Allowed (0, 1]."""
    congestion_range_lengths: float = 12.0
    """Vessels closer than this (ego lengths) count as congestion. Allowed [0, 1000]."""
    congestion_slowdown: float = 0.1
    """Desired speed U_d = U_c (1 - this · vessels within the congestion range), at least
    ``min_speed_fraction`` U_c. Allowed [0, 1]."""
    min_speed_fraction: float = 0.6
    """Floor of the congestion slowdown (fraction of U_c). Allowed [0, 1]."""

    # --- candidates (velocity obstacles, Fiorini & Shiller 1998) -----------------------------------------------
    course_offsets_deg: tuple[float, ...] = (-60.0, -45.0, -30.0, -20.0, -10.0, 0.0, 10.0, 20.0, 30.0, 45.0, 60.0,
                                             75.0, 90.0, 120.0)
    """Candidate course offsets from the desired course (deg, starboard positive); must contain 0."""
    speed_factors: tuple[float, ...] = (1.0, 0.6, 0.3, 0.0)
    """Candidate speeds as fractions of the desired speed; must contain 1."""
    sprint_speed_fraction: float = 1.0
    """An extra candidate speed (fraction of u_max) for escapes, used only when it is faster than U_d. 0 turns
    it off. Allowed [0, 1]."""

    # --- prediction ----------------------------------------------------------------------------------------------
    horizon_s: float = 90.0
    """Vessel risk horizon (s): a CPA later than this is no risk. Allowed (0, 600]."""
    maneuver_time_s: float = 15.0
    """Length of the turn phase of a candidate's rollout (s); after it the candidate holds its velocity.
    Allowed (0, 120]."""
    rollout_dt_s: float = 2.5
    """Sample interval of the turn phase (s). Allowed (0, maneuver_time_s]."""

    # --- safety distances ------------------------------------------------------------------------------------
    safety_factor: float = 1.0
    """Hard safety distance d_safe = safety_factor (L_ego + L_target) + safety_margin_lengths L_ego (centre to
    centre, m). Allowed (0, 10]."""
    safety_margin_lengths: float = 1.0
    """See ``safety_factor`` (ego lengths). Allowed [0, 20]."""
    comfort_factor: float = 2.0
    """Distances below comfort_factor · d_safe cost a little (graded). Allowed [1, 10]."""
    overtaking_factor: float = 1.3
    """Smallest d_safe when the ego overtakes (Rule 13: keep out of the way): this times the compliance check's
    overtaking distance (``ColregsConfig.overtaking_min_distance_m``, 50 m: 65 m for the usv16), but no more than
    d_safe plus one turning radius of the ego (from that distance it can always turn away; Task_Heavy's 2 m hull
    turns within 11 m and could never pass a slower vessel on its 300 m map at 65 m). Allowed [0, 10]."""
    static_horizon_s: float = 25.0
    """Static obstacles are checked along the candidate track up to this time (s). Allowed (0, 300]."""
    static_sample_s: float = 3.0
    """Sample interval of the straight part of the static check (s). Allowed (0, static_horizon_s]."""
    static_reach_lengths: float = 5.0
    """The straight part of the chart check reaches at least this far (ego lengths) beyond the turn phase,
    however slow the candidate (a stopped candidate must leave room to get under way). Allowed [0, 100]."""
    static_floor_speed_fraction: float = 0.5
    """Speed (fraction of the cruise speed) at least assumed for the times of that check. Allowed (0, 1]."""
    static_margin_lengths: float = 0.2
    """Hard static clearance: hull half-length plus this (ego lengths), from the hull centre (the usv16's corners
    lie 0.57 L from it). The Theta* legs keep 1 L. Allowed [0, 10]."""
    static_comfort_lengths: float = 1.0
    """Clearances below the hard one plus this (ego lengths) cost a little (graded). Allowed [0, 20]."""
    wall_margin_m: float = 60.0
    """Beyond the map edge by more than this (m) counts as an obstacle (the task ends episodes 100 m out).
    Allowed [0, 100]."""

    # --- COLREGs (Kuwata et al. 2014) -------------------------------------------------------------------------
    min_alteration_deg: float = 25.0
    """Starboard alteration (course over ground, deg) asked of candidates in head-on and give-way encounters
    (Rules 8(b), 14, 16) until the heading has changed by ``achieved_alteration_deg``. Allowed (0, 90]."""
    achieved_alteration_deg: float = 20.0
    """Heading change to starboard since the onset (deg) after which the apparent action counts as taken (the
    compliance check needs 15 deg). Allowed (0, 90]."""
    port_tolerance_deg: float = 3.0
    """Course changes to port beyond this (deg) count as port alterations (the check tolerates 5 deg).
    Allowed [0, 45]."""
    stand_on_hold_deg: float = 4.0
    """A stand-on vessel holding course keeps within this (deg) of its course at the onset. Allowed [0, 45]."""
    apparent_speed_fraction: float = 0.45
    """A give-way vessel slowed to this fraction of its onset speed has taken apparent action (the check needs
    a 50 % reduction). Allowed (0, 1)."""
    stand_on_danger_s: float = 45.0
    """A stand-on vessel acts (Rule 17(b)) once the held course would bring the give-way vessel within d_safe
    sooner than this (s); until then that vessel's risk is left to it. Allowed [0, 600]."""

    # --- costs (dimensionless) --------------------------------------------------------------------------------
    w_course: float = 1.0
    """Cost of a course deviation of 90 deg from the desired course."""
    port_factor: float = 1.3
    """Course deviations to port cost this much more (a standing preference for starboard)."""
    w_speed: float = 1.0
    """Cost of stopping (speed deviations are linear in the fraction of U_d)."""
    w_sprint: float = 0.5
    """Extra cost of the sprint speed."""
    w_stop: float = 1.0
    """Extra cost of stopping (speed factor 0): with a current a stopped vessel drifts, so stopping is a last
    resort against vessels, not against the chart."""
    w_collision: float = 100.0
    """Cost of a predicted hard-safety violation (plus up to 2 w_collision graded by depth and imminence)."""
    chart_factor: float = 2.0
    """A predicted grounding weighs this many times a predicted vessel conflict of the same grade."""
    multiple_factor: float = 0.2
    """Each violation but the worst adds this fraction of its cost."""
    w_colregs: float = 10.0
    """Cost of each COLREGs preference a candidate violates, per target."""
    w_proximity: float = 2.0
    """Cost of a predicted pass at the hard distance (falls linearly to 0 at the comfort distance)."""
    w_switch: float = 0.2
    """Cost of a change of 90 deg from the previous commanded course (smoothness)."""
    hysteresis: float = 0.15
    """The previous choice is kept unless another candidate is cheaper by more than this; the LOS candidate is
    always taken when it carries no risk or COLREGs cost."""

    # --- re-planning ------------------------------------------------------------------------------------------
    replan_cooldown_s: float = 5.0
    """Least time between two plans of one sim (s). Allowed [0, 600]."""

    crab_time_constant_s: float = 5.0
    """Low-pass time constant (s) of the crab-angle estimate β = χ - ψ that turns a desired course over ground
    into a heading command; β is frozen while an encounter judged on heading (head-on, stand-on) is open, so
    that course limits relative to the onset are heading limits (the compliance check measures heading).
    Allowed (0, 600]."""
    current_time_constant_s: float = 20.0
    """Time constant (s) of the current estimate, from the sway over ground while running straight (the
    current's component across the heading; the speed loop removes the one along it). Allowed (0, 3600]."""
    drift_speed_fraction: float = 0.3
    """Candidates slower than this fraction of the cruise speed are predicted to drift sideways with the
    estimated current (a stopped vessel cannot hold its track). Allowed (0, 1]."""
    pose_filter_time_constant_s: float = 1.0
    """Correction time constant (s) of the ego pose filter (:meth:`BaselineController._filter`): the pose is
    predicted from the filtered velocity and pulled towards the noisy measurement at this rate. 0 uses the
    measurement as it is. Allowed [0, 60]."""
    velocity_filter_time_constant_s: float = 1.0
    """Low-pass time constant (s) of the measured surge and sway speed; 0 uses them as they are.
    Allowed [0, 60]."""
    autopilot: AutopilotConfig = dataclasses.field(default_factory=AutopilotConfig)
    """Heading and speed loop (:class:`usv_mj.traffic.Autopilot`); it tracks the heading command."""

    def __post_init__(self) -> None:
        owner = "BaselineConfig"
        for name, low, high, low_open in (
                ("lookahead_lengths", 0, 50, True), ("cruise_speed_fraction", 0, 1, True),
                ("congestion_range_lengths", 0, 1000, False), ("congestion_slowdown", 0, 1, False),
                ("min_speed_fraction", 0, 1, False), ("sprint_speed_fraction", 0, 1, False),
                ("horizon_s", 0, 600, True), ("maneuver_time_s", 0, 120, True), ("safety_factor", 0, 10, True),
                ("safety_margin_lengths", 0, 20, False), ("comfort_factor", 1, 10, False),
                ("overtaking_factor", 0, 10, False), ("static_horizon_s", 0, 300, True),
                ("static_floor_speed_fraction", 0, 1, True), ("static_reach_lengths", 0, 100, False),
                ("static_margin_lengths", 0, 10, False), ("static_comfort_lengths", 0, 20, False),
                ("wall_margin_m", 0, 100, False), ("min_alteration_deg", 0, 90, True),
                ("achieved_alteration_deg", 0, 90, True),
                ("port_tolerance_deg", 0, 45, False), ("stand_on_hold_deg", 0, 45, False),
                ("stand_on_danger_s", 0, 600, False),
                ("replan_cooldown_s", 0, 600, False), ("crab_time_constant_s", 0, 600, True),
                ("current_time_constant_s", 0, 3600, True), ("drift_speed_fraction", 0, 1, True),
                ("pose_filter_time_constant_s", 0, 60, False), ("velocity_filter_time_constant_s", 0, 60, False)):
            check_range(owner, name, getattr(self, name), low, high, low_open=low_open)
        check_range(owner, "rollout_dt_s", self.rollout_dt_s, 0, self.maneuver_time_s, low_open=True, unit="s")
        check_range(owner, "static_sample_s", self.static_sample_s, 0, self.static_horizon_s, low_open=True,
                    unit="s")
        check_range(owner, "apparent_speed_fraction", self.apparent_speed_fraction, 0, 1, low_open=True,
                    high_open=True)
        for name in ("w_course", "port_factor", "w_speed", "w_sprint", "w_stop", "w_collision", "w_colregs",
                     "w_proximity", "w_switch", "hysteresis", "chart_factor", "multiple_factor"):
            check_range(owner, name, getattr(self, name), 0, math.inf, high_open=True)
        offsets = _degrees(owner, "course_offsets_deg", self.course_offsets_deg, -180, 180)
        speeds = _degrees(owner, "speed_factors", self.speed_factors, 0, 1.5)
        if 0.0 not in offsets or 1.0 not in speeds:
            raise ValueError(f"{owner}: course_offsets_deg must contain 0 and speed_factors 1 (the nominal "
                             f"candidate), got {offsets!r} and {speeds!r}")
        object.__setattr__(self, "course_offsets_deg", offsets)
        object.__setattr__(self, "speed_factors", speeds)
        if not isinstance(self.autopilot, AutopilotConfig):
            raise ValueError(f"{owner}.autopilot must be an AutopilotConfig, got {type(self.autopilot).__name__}")
