"""Traffic vessels: course and speed autopilot and behaviour archetypes (paper §3.5.2, Table 4), batched.

* :mod:`~usv_mj.traffic.autopilot`: :class:`Autopilot` (feed-forward + PI speed, PID heading with yaw-rate
  damping, Froude-scaled gains, anti-windup) turning a desired course and speed into actions [δ, τ].
* :mod:`~usv_mj.traffic.behaviors`: :class:`TrafficBehavior` with the :class:`Archetype` codes compliant (0),
  aggressive (1), erratic (2), adversarial (3) and pursuer (4), giving each traffic vessel's desired course and speed.
* :mod:`~usv_mj.traffic.hostile`: the bounded hostile manoeuvres (adversarial closing, sudden swerve).
* :mod:`~usv_mj.traffic.route`: :class:`Routes`, LOS following of the routes planned on the chart.
* :mod:`~usv_mj.traffic.guard`: :class:`CourseGuard`, the look-ahead that keeps desired courses off land and
  obstacles, on the :class:`ChartField` (signed distance) of each sim's chart.
* :mod:`~usv_mj.traffic.controller`: :class:`TrafficController`, all of them together: actions for the traffic
  slots.
* :mod:`~usv_mj.traffic.geometry`: :func:`intercept_course` (collision-course geometry).
"""

from usv_mj.traffic.autopilot import REFERENCE_LENGTH, Autopilot, AutopilotConfig, froude_time_scale, hull_max_speed
from usv_mj.traffic.behaviors import (
    ARCHETYPE_NAMES,
    GIVE_WAY,
    STAND_ON,
    Archetype,
    BehaviorConfig,
    TrafficBehavior,
    sample_aggressiveness,
)
from usv_mj.traffic.controller import TrafficController
from usv_mj.traffic.guard import ChartArrays, ChartField, CourseGuard, GuardConfig, route_margin
from usv_mj.traffic.route import RouteConfig, Routes
from usv_mj.traffic.geometry import intercept_course

__all__ = [
    "ARCHETYPE_NAMES",
    "GIVE_WAY",
    "REFERENCE_LENGTH",
    "STAND_ON",
    "Archetype",
    "Autopilot",
    "AutopilotConfig",
    "BehaviorConfig",
    "ChartArrays",
    "ChartField",
    "CourseGuard",
    "GuardConfig",
    "RouteConfig",
    "Routes",
    "TrafficBehavior",
    "TrafficController",
    "froude_time_scale",
    "hull_max_speed",
    "intercept_course",
    "route_margin",
    "sample_aggressiveness",
]
