"""Settings of the vessel shield (:class:`usv_mj.shield.vessel.VesselShield`): barriers, backups, allocation, QP."""

from __future__ import annotations

import dataclasses

import numpy as np

from usv_mj.shield.qp_config import ShieldConfig
from usv_mj.validation import check_bool, check_choice, check_range

KIND_NONE, KIND_CIRCLE, KIND_POLYGON, KIND_VESSEL, KIND_BOUNDARY = 0, 1, 2, 3, 4
ALLOCATIONS = ("piecewise", "forward")
BARRIERS = ("predictive", "hocbf")
BACKUPS = ("hold", "brake", "flee")


@dataclasses.dataclass(frozen=True)
class VesselShieldConfig:
    """Barriers and QP of :class:`~usv_mj.shield.vessel.VesselShield`, validated on construction.

    ``barrier="predictive"`` (default) is the look-ahead clearance barrier of :mod:`usv_mj.shield.predictive`
    (relative degree 1 in thrust and rudder, class-K gain ``gamma``, horizon ``horizon_s``); ``"hocbf"`` the
    paper's squared-distance barrier as a second-order HOCBF (gains ``k1``, ``k2``, :mod:`usv_mj.shield.barriers`).
    """

    barrier: str = "predictive"
    """"predictive" (look-ahead clearance, see above) or "hocbf" (position HOCBF)."""
    d_safe_vessel: float = 50.0
    """Clearance kept to traffic vessels (m, between bounding circles); paper Table 11: ~50 m. Allowed (0, 1e4]."""
    d_safe_static: float = 20.0
    """Clearance kept to circles and polygons (m, own bounding circle to the obstacle surface). Allowed (0, 1e4]."""
    d_safe_boundary: float = 0.0
    """Clearance kept inside the chart's edges (m, own bounding circle to each edge of the map rectangle, when the
    filter is given ``bounds``): fleeing off the chart is not a safe manoeuvre. Allowed [0, 1e4]."""
    gamma: float = 0.5
    """Class-K gain of the predictive barrier, ``h_dot >= -gamma h`` (1/s): at 0.5 the predicted clearance may
    shrink by at most half its margin per second. Allowed (0, 100]."""
    max_recovery: float = 2.0
    """Predictive barrier, outside the safe set: the class-K function is extended as ``alpha(h) = c tanh(gamma h /
    c)`` for ``h < 0`` with ``c`` this (m/s): a predicted violation asks for an improvement of at most ``c`` m/s (a
    recovery the hull can give), not ``gamma |h|`` (tens of m/s, infeasible for a deep violation, which leaves
    the relaxed QP to trade rows off blindly). ``inf``: linear. Allowed (0, inf]."""
    horizon_s: float = 15.0
    """Look-ahead ``T`` of the predictive barrier (s): conflicts predicted later than this are left to the
    controller. About the time the usv16 needs to turn 90 deg (6 deg/s). Allowed (0, 600]."""
    tau_min_s: float = 0.5
    """First look-ahead sample (s, > 0: at 0 the input does not appear). Allowed (0, horizon_s)."""
    sample_dt_s: float = 0.5
    """Spacing of the look-ahead samples (s). Allowed (0, 60]."""
    backups: tuple[str, ...] = ("hold", "brake", "flee")
    """Predictive barrier: the backup manoeuvres whose best prediction counts (:mod:`usv_mj.shield.predictive`):
    "hold" (speed and rate of turn: the way past traffic), "brake" (full astern along the course: the way to stop
    short of an obstacle ahead), "flee" (full ahead along the heading: the way away from a vessel astern)."""
    brake_delay_s: float = 0.5
    """Predictive barrier: reaction time before the brake backup's full astern takes hold (s): the decision period
    and the shaft lag (0.28 s for the usv16). Allowed [0, 10]."""
    brake_terminal_s: float = 120.0
    """Predictive barrier: the brake backup ends at rest, which is safe from a vessel only if it then passes clear:
    its closest approach to the resting own ship is checked up to this look-ahead (s; straight-line traffic).
    Allowed [0, 3600]."""
    vessel_accel: float = 0.0
    """Predictive barrier: lateral acceleration (m/s^2) a traffic vessel may use to leave its predicted track; the
    clearance to it is reduced by ``min(a tau^2 / 2, U_o tau)`` (its reachable set grows with the look-ahead).
    0: the constant-velocity (or constant-turn) prediction is trusted. Allowed [0, 10]."""
    vessel_turn: bool = True
    """Predictive barrier: predict traffic on its constant-turn arc from its observed yaw rate (when given to
    :meth:`~usv_mj.shield.vessel.VesselShield.filter`), not on a straight line."""
    side_bias: float = 0.25
    """Predictive barrier: the row direction of a point obstacle is taken from the predicted offset shifted by
    ``side_bias * R`` to the starboard of the relative motion, so that a collision course (offset ~ 0, the
    direction noise) resolves to a consistent side. Allowed [0, 1]."""
    k1: float = 0.5
    """HOCBF gain of ``psi_1 = h_dot + k1 h`` (1/s), ``barrier="hocbf"``. Allowed (0, 100]."""
    k2: float = 0.5
    """HOCBF gain of ``psi_1_dot + k2 psi_1 >= 0`` (1/s), ``barrier="hocbf"``. Allowed (0, 100]."""
    max_constraints: int = 15
    """Most barriers per env: the smallest barrier values (predictive: the nearest predicted conflicts; HOCBF:
    the nearest obstacles). The QP gets :attr:`qp_rows` rows, at most ``qp.max_constraints``. Allowed [1, 1023]."""
    perception_radius: float = 500.0
    """Obstacles with a clearance up to this get a barrier (m). Allowed (0, 1e6]."""
    own_radius: float | None = None
    """Radius of the own bounding circle (m); None: half the hull length. Allowed [0, 1e3]."""
    lookahead: float = 0.0
    """HOCBF only: barrier point ahead of the body origin (m); > 0 lets the rows use the heading command.
    Allowed [0, 1e3]."""
    allocation: str = "piecewise"
    """"piecewise" (exact thrust map where it matters, conservative elsewhere) or "forward" (forward-region gain);
    see :mod:`usv_mj.shield.vessel`."""
    max_relinearizations: int = 3
    """Extra QP solves per env when the answer flips a propeller between ahead and astern. Allowed [0, 20]."""
    emergency_action: tuple[float, float] = (0.0, -1.0)
    """``[delta, tau]`` of the emergency manoeuvre (Algorithm 2's EmergencyStop: full astern)."""
    fallback_action: tuple[float, float] = (0.0, 0.0)
    """Replaces a non-finite proposal before filtering."""
    qp: ShieldConfig = dataclasses.field(default_factory=lambda: ShieldConfig(slack_penalty=1e4))
    """Solver settings; its ``k1``, ``k2`` and ``d_safe`` are not used (the fields above are). Slack penalty 1e4
    instead of ShieldConfig's 1e6: in a full-speed usv16 head-on, 254 of 254 relaxed QPs (with the allocation
    rows) failed in ProxSuite at 1e6 and none at 1e4; row duals here are O(1), so 1e4 keeps the penalty exact."""

    @property
    def qp_rows(self) -> int:
        """QP rows per env: 4 per barrier and 4 allocation rows ("piecewise"), or 1 per barrier ("forward")."""
        return 4 * self.max_constraints + 4 if self.allocation == "piecewise" else self.max_constraints

    def __post_init__(self) -> None:
        owner = "VesselShieldConfig"
        check_choice(owner, "barrier", self.barrier, BARRIERS)
        for name, high in (("d_safe_vessel", 1e4), ("d_safe_static", 1e4), ("k1", 100), ("k2", 100),
                           ("gamma", 100), ("horizon_s", 600), ("sample_dt_s", 60), ("perception_radius", 1e6)):
            check_range(owner, name, getattr(self, name), 0, high, low_open=True)
        check_range(owner, "tau_min_s", self.tau_min_s, 0, self.horizon_s, low_open=True, unit="s")
        check_range(owner, "side_bias", self.side_bias, 0, 1)
        check_range(owner, "d_safe_boundary", self.d_safe_boundary, 0, 1e4, unit="m")
        if not (isinstance(self.max_recovery, int | float) and not isinstance(self.max_recovery, bool)
                and self.max_recovery > 0):
            raise ValueError(f"VesselShieldConfig.max_recovery must be a number in (0, inf], got {self.max_recovery!r}")
        check_range(owner, "vessel_accel", self.vessel_accel, 0, 10, unit="m/s^2")
        check_range(owner, "brake_delay_s", self.brake_delay_s, 0, 10, unit="s")
        check_range(owner, "brake_terminal_s", self.brake_terminal_s, 0, 3600, unit="s")
        if (not isinstance(self.backups, tuple) or not self.backups or len(set(self.backups)) != len(self.backups)
                or any(b not in BACKUPS for b in self.backups)):
            raise ValueError(f"VesselShieldConfig.backups must be a non-empty tuple of distinct names from {BACKUPS}, "
                             f"got {self.backups!r}")
        check_bool(owner, "vessel_turn", self.vessel_turn)
        if self.tau_min_s >= self.horizon_s:
            raise ValueError(f"VesselShieldConfig.tau_min_s ({self.tau_min_s!r}) must be below horizon_s "
                             f"({self.horizon_s!r})")
        check_range(owner, "max_constraints", self.max_constraints, 1, 1023, integer=True)
        check_range(owner, "max_relinearizations", self.max_relinearizations, 0, 20, integer=True)
        check_range(owner, "lookahead", self.lookahead, 0, 1e3, unit="m")
        if self.own_radius is not None:
            check_range(owner, "own_radius", self.own_radius, 0, 1e3, unit="m")
        check_choice(owner, "allocation", self.allocation, ALLOCATIONS)
        if not isinstance(self.qp, ShieldConfig):
            raise ValueError(f"VesselShieldConfig.qp must be a ShieldConfig, got {type(self.qp).__name__}")
        if self.qp_rows > self.qp.max_constraints:
            raise ValueError(f"VesselShieldConfig: {self.max_constraints} barriers need {self.qp_rows} QP rows with "
                             f"allocation={self.allocation!r}, more than qp.max_constraints = "
                             f"{self.qp.max_constraints}; lower max_constraints or raise qp.max_constraints")
        for name in ("emergency_action", "fallback_action"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (2,) or not (np.isfinite(value).all() and (np.abs(value) <= 1.0).all()):
                raise ValueError(f"VesselShieldConfig.{name} must be two finite numbers in [-1, 1], got "
                                 f"{getattr(self, name)!r}")
