"""Typed, validated parameter sets of a 3-DOF surface vessel (Fossen 2021, Ch. 6-7, 10).

Conventions: Fossen's body frame (FRD) and his sign convention for hydrodynamic derivatives
(added-mass derivatives such as ``X_udot`` are negative). Linear and quadratic damping are stored as
positive coefficients: the damping force is ``-d * nu_r`` (so Fossen's ``D = diag(d_surge, d_sway,
d_yaw)``). All quantities in SI units: kg, m, s, rad, N, N·m.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from usv_mj.validation import check_choice, check_range

RHO_WATER = 1025.0  # kg/m^3, sea water for hydrostatics (Fossen's Otter)


@dataclasses.dataclass(frozen=True)
class VesselParams:
    """One vessel class: rigid body, added mass, damping, cross-flow hull and twin propellers.

    The equations these parameters enter are Fossen (2021) eq. 6.111 (3-DOF maneuvering model in
    relative velocity), with the angular-velocity form of C_RB (eq. 3.63 / Property 8.1).
    """

    name: str
    source: str
    """Where the numbers come from (paper, book, scaling)."""

    # Rigid body.
    mass: float
    """Rigid-body mass m (kg)."""
    length: float
    """Length L (m), also the cross-flow strip-integration length."""
    beam: float
    """Overall beam B (m)."""
    x_g: float
    """Centre of gravity ahead of the body origin CO (m)."""
    inertia_cg: float
    """Rigid-body yaw inertia about the CG, I_g (kg·m^2). About CO: I_g + m x_g^2."""

    # Added mass (Fossen's signed hydrodynamic derivatives, all <= 0 except the coupling).
    x_udot: float
    """Surge added-mass derivative X_udot (kg, <= 0)."""
    y_vdot: float
    """Sway added-mass derivative Y_vdot (kg, <= 0)."""
    n_rdot: float
    """Yaw added-mass derivative N_rdot (kg·m^2, <= 0)."""
    y_rdot: float = 0.0
    """Sway-yaw added-mass coupling Y_rdot = N_vdot (kg·m)."""

    # Damping (positive coefficients).
    d_surge: float = 0.0
    """Linear surge damping -X_u (N·s/m)."""
    d_sway: float = 0.0
    """Linear sway damping -Y_v (N·s/m)."""
    d_yaw: float = 0.0
    """Linear yaw damping -N_r (N·m·s/rad)."""
    d_yaw_quadratic: float = 0.0
    """Quadratic yaw damping: moment -d |r| r (N·m·s^2/rad^2)."""

    # Cross-flow drag by strip theory (Fossen 2021, eq. 6.130) over one demi-hull (pontoon).
    pontoon_beam: float = 0.0
    """Beam of the hull the cross-flow integral runs over, B_pont (m)."""
    block_coefficient: float = 0.4
    """Block coefficient C_b of each pontoon; with the mass it fixes the draft."""
    hulls: int = 2
    """Number of demi-hulls carrying the displacement (2 for a catamaran)."""

    # Twin propellers, thrust k n |n| (Fossen's Otter).
    prop_offset: float = 0.0
    """Lateral offset of each propeller from the centreline (m)."""
    k_forward: float = 0.0
    """Thrust coefficient for n > 0 (N/(rad/s)^2)."""
    k_reverse: float = 0.0
    """Thrust coefficient for n < 0 (N/(rad/s)^2)."""
    n_min: float = 0.0
    """Most negative shaft speed (rad/s)."""
    n_max: float = 0.0
    """Largest shaft speed (rad/s)."""
    shaft_time_constant: float = 0.1
    """First-order shaft-speed lag T_n (s)."""

    # Above-water projected areas for the wind model (Fossen 2021, eq. 10.10).
    frontal_area: float = 0.0
    """Frontal projected wind area A_Fw (m^2)."""
    lateral_area: float = 0.0
    """Lateral projected wind area A_Lw (m^2)."""

    def __post_init__(self) -> None:
        owner, inf = "VesselParams", math.inf
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if isinstance(value, float | int) and not isinstance(value, bool):
                check_range(owner, field.name, value, -inf, inf, low_open=True, high_open=True)
        for name in ("mass", "length", "beam", "inertia_cg", "pontoon_beam", "k_forward", "k_reverse", "n_max",
                     "shaft_time_constant"):
            check_range(owner, name, getattr(self, name), 0, inf, low_open=True, high_open=True)
        for name in ("d_surge", "d_sway", "d_yaw", "d_yaw_quadratic", "frontal_area", "lateral_area",
                     "prop_offset"):
            check_range(owner, name, getattr(self, name), 0, inf, high_open=True)
        for name in ("x_udot", "y_vdot", "n_rdot"):  # Fossen's sign convention: added-mass derivatives are <= 0
            check_range(owner, name, getattr(self, name), -inf, 0, low_open=True)
        check_range(owner, "n_min", self.n_min, -inf, 0, low_open=True, high_open=True)
        check_range(owner, "block_coefficient", self.block_coefficient, 0, 1, low_open=True)
        check_choice(owner, "hulls", self.hulls, (1, 2))
        half = 0.5 * self.length  # the centre of gravity lies inside the hull
        check_range(owner, "x_g", self.x_g, -half, half, low_open=True, high_open=True, unit="m")
        eigenvalues = np.linalg.eigvalsh(self.mass_matrix)
        if not np.allclose(self.mass_matrix, self.mass_matrix.T) or eigenvalues.min() <= 0.0:
            raise ValueError(
                f"VesselParams.mass_matrix of {self.name!r} is not symmetric positive definite "
                f"(eigenvalues {eigenvalues}); check inertia_cg, x_g and the added-mass derivatives"
            )

    # Derived quantities.
    @property
    def inertia_origin(self) -> float:
        """Rigid-body yaw inertia about CO, I_z = I_g + m x_g^2 (kg·m^2)."""
        return self.inertia_cg + self.mass * self.x_g**2

    @property
    def rigid_body_mass_matrix(self) -> np.ndarray:
        """M_RB about CO in 3 DOF (Fossen 2021, eq. 3.44)."""
        m, xg = self.mass, self.x_g
        return np.array([[m, 0.0, 0.0], [0.0, m, m * xg], [0.0, m * xg, self.inertia_origin]])

    @property
    def added_mass_matrix(self) -> np.ndarray:
        """M_A = -[[X_udot, 0, 0], [0, Y_vdot, Y_rdot], [0, N_vdot, N_rdot]] (Fossen 2021, eq. 6.50)."""
        return -np.array([[self.x_udot, 0.0, 0.0], [0.0, self.y_vdot, self.y_rdot],
                          [0.0, self.y_rdot, self.n_rdot]])

    @property
    def mass_matrix(self) -> np.ndarray:
        """M = M_RB + M_A (kg, kg·m, kg·m^2)."""
        return self.rigid_body_mass_matrix + self.added_mass_matrix

    @property
    def damping_matrix(self) -> np.ndarray:
        """Linear damping D = diag(d_surge, d_sway, d_yaw)."""
        return np.diag([self.d_surge, self.d_sway, self.d_yaw])

    @property
    def draft(self) -> float:
        """Draft T (m) from displacement: m = hulls * rho * C_b * L * B_pont * T."""
        return self.mass / (self.hulls * RHO_WATER * self.block_coefficient * self.length * self.pontoon_beam)

    @property
    def thrust_max(self) -> float:
        """Largest forward thrust of one propeller, k_forward n_max^2 (N)."""
        return self.k_forward * self.n_max**2

    @property
    def thrust_min(self) -> float:
        """Largest reverse thrust of one propeller, -k_reverse n_min^2 (N, negative)."""
        return -self.k_reverse * self.n_min**2

    @property
    def max_speed(self) -> float:
        """Steady surge speed at (n_max, n_max) in calm water: 2 k n^2 / d_surge (m/s)."""
        return 2.0 * self.thrust_max / self.d_surge

    def replace(self, **changes) -> VesselParams:
        """A validated copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)
