"""MJCF assembly: a world with V vessel bodies built from the parent hull in ``assets/vessels``.

Each vessel slot ``i`` is a copy of ``assets/vessels/otter.xml`` with the name prefix ``v{i}_``
(joints ``v{i}_x``, ``v{i}_y``, ``v{i}_yaw``; actuators ``v{i}_n1`` = port shaft, ``v{i}_n2`` =
starboard shaft), its geometry scaled to the class's length and beam and its inertial properties
written from the typed :class:`~usv_mj.vessels.VesselParams`. The generalized coordinates of slot i
are ``qpos[3 i : 3 i + 3] = [x_east, y_north, theta]`` and its actuators ``ctrl/act[2 i : 2 i + 2]``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import mujoco

from assets import ASSETS_DIR
from usv_mj.validation import check_range
from usv_mj.vessels.params import VesselParams

PARENT_HULL_XML = ASSETS_DIR / "vessels" / "otter.xml"
PARENT_LENGTH, PARENT_BEAM = 2.0, 1.08  # m, the geometry drawn in otter.xml


def vessel_prefix(slot: int) -> str:
    """Name prefix of vessel slot ``slot`` in the compiled model."""
    return f"v{slot}_"


@dataclasses.dataclass(frozen=True)
class PhysicsConfig:
    """Physics stepping, validated on construction."""

    timestep: float = 0.02
    """Physics sub-step (s). The core's sub-step is second order (usv_mj.sim.world), so 0.02 s keeps the
    position error against an exact integration of Fossen's equations at millimetres over 120 s."""
    control_timestep: float = 0.1
    """Decision period (s); the paper's 10 Hz loop (§5.2.1)."""
    contacts: bool = True
    """MuJoCo contact detection between hulls. Tasks turn it off: they detect collisions themselves (exact hull
    rectangles, usv_mj.tasks.geometry) and end the episode, so contact forces would never matter to the ego."""
    position_limit: float = 1e6
    """Largest |north| and |east| (m) a reset accepts: 1000 km, past every map (at most 10 km) and the task layer's
    parked slots (about 100 km out), where float64 positions still resolve 1e-10 m. Allowed (0, 1e8]."""
    speed_limit_factor: float = 10.0
    """A reset's |u| and |v| must be at most this multiple of the slot class's calm-water top speed
    (``VesselParams.max_speed``), and |r| this multiple of top speed / length (rad/s). Allowed [1, 1000]."""

    def __post_init__(self) -> None:
        check_range("PhysicsConfig", "position_limit", self.position_limit, 0, 1e8, low_open=True, unit="m")
        check_range("PhysicsConfig", "speed_limit_factor", self.speed_limit_factor, 1, 1000)
        check_range("PhysicsConfig", "timestep", self.timestep, 0, 0.05, low_open=True, unit="s")
        check_range("PhysicsConfig", "control_timestep", self.control_timestep, self.timestep, math.inf, unit="s")
        ratio = self.control_timestep / self.timestep
        if abs(ratio - round(ratio)) > 1e-6:
            raise ValueError(
                f"PhysicsConfig.control_timestep ({self.control_timestep}) must be an integer multiple of "
                f"timestep ({self.timestep})"
            )

    @property
    def substeps(self) -> int:
        """Physics sub-steps per control step."""
        return int(round(self.control_timestep / self.timestep))


def geometry_scale(params: VesselParams) -> tuple[float, float, float]:
    """Scale factors (x, y, z) of the parent hull's geometry for a vessel class: length, beam, length."""
    sx, sy = params.length / PARENT_LENGTH, params.beam / PARENT_BEAM
    return sx, sy, sx


def scale_geom(pos, size, geom_type: int, scale: tuple[float, float, float]) -> tuple[list, list]:
    """A parent-hull geom's position and size for the geometry scale (x, y, z).

    Boxes scale their half-extents per axis; a cylinder's size is [radius, half-height, unused].
    """
    sx, sy, sz = scale
    scaled_pos = [pos[0] * sx, pos[1] * sy, pos[2] * sz]
    if geom_type == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return scaled_pos, [size[0] * sx, size[1] * sz, size[2]]
    return scaled_pos, [size[0] * sx, size[1] * sy, size[2] * sz]


def _vessel_spec(params: VesselParams) -> mujoco.MjSpec:
    spec = mujoco.MjSpec.from_file(str(PARENT_HULL_XML))
    hull = spec.body("hull")
    sx, sy, sz = scale = geometry_scale(params)
    for geom in hull.geoms:
        geom.pos, geom.size = scale_geom(list(geom.pos), list(geom.size), geom.type, scale)
    for site in hull.sites:
        site.pos = [site.pos[0] * sx, site.pos[1] * sy, site.pos[2] * sz]
    for camera in hull.cameras:
        camera.pos = [camera.pos[0] * sx, camera.pos[1] * sx, camera.pos[2] * sx]
    hull.mass = params.mass
    hull.ipos = [params.x_g, 0.0, 0.0]
    # Roll and pitch inertias do not enter the planar dynamics; keep them physical (box estimates).
    hull.inertia = [params.mass * params.beam**2 / 12.0, params.mass * params.length**2 / 12.0, params.inertia_cg]
    for actuator in spec.actuators:
        actuator.dynprm[0] = params.shaft_time_constant
        actuator.ctrlrange = [params.n_min, params.n_max]
        actuator.actrange = [params.n_min, params.n_max]
    return spec


def build_spec(vessels: Sequence[VesselParams], physics: PhysicsConfig | None = None) -> mujoco.MjSpec:
    """An MjSpec with one body per vessel slot, a visual sea plane, light and a top camera."""
    if not vessels:
        raise ValueError("build_spec needs at least one vessel")
    physics = physics or PhysicsConfig()
    spec = mujoco.MjSpec()
    spec.modelname = "usv_mj_world"
    spec.option.timestep = physics.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    spec.option.gravity = [0.0, 0.0, 0.0]  # planar model: no dof feels gravity
    if not physics.contacts:  # vessels have no joint limits or equalities: without contacts, no constraint at all
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    spec.visual.global_.offwidth, spec.visual.global_.offheight = 1280, 720
    world = spec.worldbody
    world.add_geom(name="sea", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1], rgba=[0.05, 0.25, 0.45, 1],
                   contype=0, conaffinity=0)
    world.add_light(name="sun", pos=[0, 0, 200], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, castshadow=0)
    world.add_camera(name="top", pos=[0, 0, 60], xyaxes=[1, 0, 0, 0, 1, 0])
    for slot, params in enumerate(vessels):
        frame = world.add_frame()
        frame.attach_body(_vessel_spec(params).body("hull"), vessel_prefix(slot), "")
    return spec


def build_model(vessels: Sequence[VesselParams], physics: PhysicsConfig | None = None) -> mujoco.MjModel:
    """Compiled MjModel of the vessels (see :func:`build_spec`)."""
    return build_spec(vessels, physics).compile()
