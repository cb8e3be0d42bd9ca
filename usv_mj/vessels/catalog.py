"""The bundled vessel classes and how each one is derived.

* ``otter``: Maritime Robotics' Otter USV, hull only (no payload), with the coefficients of Fossen's
  Otter model (Fossen 2021; Python Vehicle Simulator, ``otter.py``): m = 55 kg, L = 2.0 m, B = 1.08 m,
  x_g = 0.2 m, I_g = m R66^2 + m x_g^2 = 15.95 kg·m^2 (R66 = 0.25 L, as that model defines it),
  X_udot = -0.1 m, Y_vdot = -1.5 m, N_rdot = -1.7 I_g, d_surge = 24.4 g / U_max (U_max = 6 x 0.5144 m/s),
  d_sway = M_22 / T_sway and d_yaw = M_33 / T_yaw with T_sway = T_yaw = 1 s, quadratic yaw damping
  10 d_yaw, Hoerner cross-flow over one pontoon. The resulting 3-DOF inertia is
  M = [[60.5, 0, 0], [0, 137.5, 11.0], [0, 11.0, 45.265]].
* ``heavy``: the sluggish vessel of Task_Heavy (paper §5.5). Same hull, with rigid-body mass, inertia
  and added mass tripled (a fully laden hull: the draft triples with the displacement, so the
  cross-flow drag grows too), linear damping unchanged, and a shaft-speed lag of 0.5 s (the paper's
  actuator lag, §5.2.1) instead of 0.1 s. Top speed is unchanged; accelerations and turn rates are
  roughly a third.
* ``usv16``, ``workboat``, ``ferry``: Froude-scaled Otter hulls (geometric similarity at equal Froude
  number, Fossen 2021 §6.x; scale factors below), so that their speeds span the 5-20 kn traffic of
  the paper's Table 4: a 16 m USV (λ = 8, 17 kn), a 12 m workboat (λ = 6, 14.7 kn) and a 32 m fast
  catamaran ferry (λ = 16, 24 kn).
"""

from __future__ import annotations

from usv_mj.vessels.params import VesselParams

GRAVITY = 9.81  # m/s^2
KNOT = 1852.0 / 3600.0  # m/s


def otter() -> VesselParams:
    """Fossen's Otter USV, hull only."""
    m, length, x_g = 55.0, 2.0, 0.2
    inertia_cg = m * (0.25 * length) ** 2 + m * x_g**2  # 15.95 kg m^2, as in otter.py
    x_udot, y_vdot, n_rdot = -0.1 * m, -1.5 * m, -1.7 * inertia_cg
    m22 = m - y_vdot
    m33 = inertia_cg + m * x_g**2 - n_rdot
    d_yaw = m33 / 1.0
    return VesselParams(
        name="otter",
        source="Fossen (2021) Handbook, Otter USV model (Python Vehicle Simulator otter.py), hull only",
        mass=m, length=length, beam=1.08, x_g=x_g, inertia_cg=inertia_cg,
        x_udot=x_udot, y_vdot=y_vdot, n_rdot=n_rdot, y_rdot=0.0,
        d_surge=24.4 * GRAVITY / (6.0 * 0.5144), d_sway=m22 / 1.0, d_yaw=d_yaw, d_yaw_quadratic=10.0 * d_yaw,
        pontoon_beam=0.25, block_coefficient=0.4, hulls=2,
        prop_offset=0.395, k_forward=0.01108, k_reverse=0.006445, n_min=-101.74, n_max=103.93,
        shaft_time_constant=0.1,
        # Above-water areas: estimates from the Otter's 0.25 m freeboard (deck 2.0 m x 1.08 m).
        frontal_area=0.3, lateral_area=0.6,
    )


def heavy() -> VesselParams:
    """Task_Heavy (paper §5.5): the Otter hull with 3x mass, inertia and added mass, 0.5 s shaft lag."""
    base = otter()
    return base.replace(
        name="heavy",
        source="otter with mass, inertia and added mass x3 and T_n = 0.5 s (usv-mj choice for Task_Heavy)",
        mass=3.0 * base.mass, inertia_cg=3.0 * base.inertia_cg,
        x_udot=3.0 * base.x_udot, y_vdot=3.0 * base.y_vdot, n_rdot=3.0 * base.n_rdot,
        shaft_time_constant=0.5,
    )


def froude_scaled(base: VesselParams, scale: float, name: str, source: str) -> VesselParams:
    """Geometric scaling by ``scale`` = λ at equal Froude number (Fossen 2021, §6.x; ITTC).

    Lengths scale with λ, velocities and times with sqrt(λ), masses and forces with λ^3, moments of
    inertia with λ^5. Hence linear damping (force per velocity) with λ^2.5, linear yaw damping (moment
    per rad/s) with λ^4.5, quadratic yaw damping with λ^5, shaft speeds with λ^-0.5, thrust
    coefficients (force per (rad/s)^2) with λ^4 and areas with λ^2.
    """
    if not scale > 0.0:
        raise ValueError(f"froude_scaled: scale = {scale!r} must be > 0")
    lam = scale
    return base.replace(
        name=name, source=source,
        mass=base.mass * lam**3, length=base.length * lam, beam=base.beam * lam, x_g=base.x_g * lam,
        inertia_cg=base.inertia_cg * lam**5,
        x_udot=base.x_udot * lam**3, y_vdot=base.y_vdot * lam**3, n_rdot=base.n_rdot * lam**5,
        y_rdot=base.y_rdot * lam**4,
        d_surge=base.d_surge * lam**2.5, d_sway=base.d_sway * lam**2.5, d_yaw=base.d_yaw * lam**4.5,
        d_yaw_quadratic=base.d_yaw_quadratic * lam**5,
        pontoon_beam=base.pontoon_beam * lam, prop_offset=base.prop_offset * lam,
        k_forward=base.k_forward * lam**4, k_reverse=base.k_reverse * lam**4,
        n_min=base.n_min / lam**0.5, n_max=base.n_max / lam**0.5,
        shaft_time_constant=base.shaft_time_constant * lam**0.5,
        frontal_area=base.frontal_area * lam**2, lateral_area=base.lateral_area * lam**2,
    )


def usv16() -> VesselParams:
    return froude_scaled(otter(), 8.0, "usv16", "otter Froude-scaled by 8 (16 m USV, 17 kn)")


def workboat() -> VesselParams:
    return froude_scaled(otter(), 6.0, "workboat", "otter Froude-scaled by 6 (12 m workboat, 14.7 kn)")


def ferry() -> VesselParams:
    return froude_scaled(otter(), 16.0, "ferry", "otter Froude-scaled by 16 (32 m catamaran ferry, 24 kn)")


_FACTORIES = {"otter": otter, "heavy": heavy, "usv16": usv16, "workboat": workboat, "ferry": ferry}

#: Names of the bundled vessel classes.
VESSEL_NAMES = tuple(_FACTORIES)


def get_vessel(name: str) -> VesselParams:
    """A fresh parameter set of a bundled vessel class by name."""
    try:
        return _FACTORIES[name]()
    except KeyError:
        raise ValueError(f"unknown vessel {name!r}; available vessels: {', '.join(VESSEL_NAMES)}") from None
