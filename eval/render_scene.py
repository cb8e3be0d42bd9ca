"""The MuJoCo scene of a recorded episode: vessels, static obstacles and the two render cameras.

See :mod:`eval.render` for the ``meta`` keys read here. Polygons become extruded prisms: one mesh per polygon,
the outline at the bottom (:data:`SEA_DEPTH` below the surface) and at the top (:data:`OBSTACLE_HEIGHT` above),
side walls as two triangles per edge and both caps ear-clipped, so concave harbour outlines render as drawn
(a convex hull would fill the bays). Obstacles are visual only (no contacts: rendering never steps physics).
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from usv_mj.tasks.episode import EpisodeRecord
from usv_mj.frames import qpos_from_eta
from usv_mj.sim.model import build_spec
from usv_mj.vessels import VESSEL_NAMES, VesselParams, get_vessel

OBSTACLE_HEIGHT = 3.0
"""m above the sea surface, circles and polygons alike."""
SEA_DEPTH = 0.5
"""m below the surface where obstacle geometry starts (hides the waterline seam)."""
OBSTACLE_RGBA = (0.62, 0.58, 0.48, 1.0)
SEA_RGBA = (0.05, 0.25, 0.45, 1.0)
PARK_DISTANCE = 1.0e6
"""m east and north of the ego where inactive vessel slots are parked: beyond the far clip plane."""
TOP_CAMERA_HEIGHT = 500.0
"""m above the ego of the orthographic top camera (only the ordering matters)."""
NEAR, FAR = 0.5, 30000.0
"""Clip planes (m)."""


def _shape_errors(record: EpisodeRecord) -> list[str]:
    steps, vessels = record.eta.shape[:2]
    entities, barriers = record.trg_positions.shape[1:2] or (0,), record.barrier_radius.shape[1:2] or (0,)
    expected = {
        "speed": (steps, vessels), "active": (steps, vessels), "action": (steps, 2), "proposal": (steps, 2),
        "encounter": (steps, vessels), "trg_positions": (steps, *entities, 2),
        "trg_adjacency": (steps, *entities, *entities), "trg_valid": (steps, *entities), "shield_active": (steps,),
        "barrier_radius": (steps, *barriers), "barrier_centre": (steps, *barriers, 2),
        "waypoint_index": (steps,), "t": (steps,),
    }
    errors = [f"{name} has shape {getattr(record, name).shape}, expected {shape}"
              for name, shape in expected.items() if getattr(record, name).shape != shape]
    for name, width in (("waypoints", 2), ("circles", 3)):
        value = getattr(record, name)
        if value.size and (value.ndim != 2 or value.shape[1] != width):
            errors.append(f"{name} has shape {value.shape}, expected (M, {width})")
    return errors


def check_record(record: EpisodeRecord) -> None:
    """Raises ValueError naming the field when a record cannot be rendered (shapes, meta, non-finite ego)."""
    if record.num_steps == 0:
        raise ValueError("the episode has no recorded steps (len(t) == 0): nothing to render")
    errors = _shape_errors(record)
    if errors:
        raise ValueError("EpisodeRecord arrays do not fit together (T steps, V vessels, N TRG entities, "
                         "K barriers): " + "; ".join(errors))
    vessel_classes(record)
    present = record.active.astype(bool).copy()
    present[:, 0] = True  # the ego is always drawn: the cameras follow it
    bad = present & ~np.isfinite(record.eta).all(axis=-1)
    if bad.any():
        step, slot = np.argwhere(bad)[0]
        raise ValueError(f"eta[{step}, {slot}] = {record.eta[step, slot].tolist()} is not finite for a vessel in "
                         "the scene (the ego, or active[step, slot] True)")


def vessel_classes(record: EpisodeRecord) -> list[str]:
    """The vessel class name of each slot from ``meta["vessels"]`` (or ``meta["vessel_classes"]``)."""
    names = record.meta.get("vessels", record.meta.get("vessel_classes"))
    if names is None:
        raise ValueError(f"record.meta has no 'vessels': expected the class name of each of the "
                         f"{record.num_vessels} vessel slots (slot 0 the ego), from {', '.join(VESSEL_NAMES)}")
    names = [name["name"] if isinstance(name, dict) else name for name in names]
    if len(names) != record.num_vessels:
        raise ValueError(f"record.meta['vessels'] names {len(names)} classes but eta has {record.num_vessels} "
                         "vessel slots")
    unknown = [name for name in names if name not in VESSEL_NAMES]
    if unknown:
        raise ValueError(f"record.meta['vessels'] has unknown classes {unknown}; available: {', '.join(VESSEL_NAMES)}")
    return names


def vessel_params(record: EpisodeRecord) -> list[VesselParams]:
    """Per-slot parameters, with ``meta["lengths"]`` / ``meta["beams"]`` applied when given."""
    params = [get_vessel(name) for name in vessel_classes(record)]
    lengths = record.meta.get("lengths") or [p.length for p in params]
    beams = record.meta.get("beams") or [p.beam for p in params]
    if len(lengths) != len(params) or len(beams) != len(params):
        raise ValueError(f"record.meta lengths/beams must have one value per vessel slot ({len(params)}), got "
                         f"{len(lengths)} and {len(beams)}")
    sized = []
    for slot, (p, length, beam) in enumerate(zip(params, lengths, beams)):
        if (float(length), float(beam)) == (p.length, p.beam):
            sized.append(p)
            continue
        try:
            sized.append(dataclasses.replace(p, length=float(length), beam=float(beam)))
        except ValueError as error:
            raise ValueError(f"record.meta length {length} / beam {beam} of slot {slot} ({p.name}): {error}") from None
    return sized


def vessel_dimensions(record: EpisodeRecord) -> np.ndarray:
    """(V, 2) [length, beam] in metres of each slot's hull."""
    return np.array([[p.length, p.beam] for p in vessel_params(record)])


def triangulate(xy: np.ndarray) -> list[tuple[int, int, int]]:
    """Ear-clipping triangulation of a simple counter-clockwise polygon (P, 2); triangles counter-clockwise."""
    remaining, triangles = list(range(len(xy))), []
    while len(remaining) > 3:
        for k in range(len(remaining)):
            i, j, m = remaining[k - 1], remaining[k], remaining[(k + 1) % len(remaining)]
            a, b, c = xy[i], xy[j], xy[m]
            if _cross(b - a, c - b) <= 1e-12:
                continue  # reflex or collinear corner: not an ear
            others = [xy[n] for n in remaining if n not in (i, j, m)]
            if any(_inside_triangle(p, a, b, c) for p in others):
                continue
            triangles.append((i, j, m))
            remaining.pop(k)
            break
        else:
            raise ValueError("polygon is not simple (self-intersecting or degenerate): no ear to clip")
    triangles.append(tuple(remaining))
    return triangles


def _cross(u: np.ndarray, v: np.ndarray) -> float:
    return float(u[0] * v[1] - u[1] * v[0])


def _inside_triangle(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> bool:
    return _cross(b - a, p - a) >= 0.0 and _cross(c - b, p - b) >= 0.0 and _cross(a - c, p - c) >= 0.0


def prism_mesh(north_east: np.ndarray, bottom: float, top: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (2P, 3) in the world frame and outward-facing triangles (F, 3) of an extruded polygon."""
    ne = np.asarray(north_east, float).reshape(-1, 2)
    if len(ne) > 1 and np.allclose(ne[0], ne[-1]):
        ne = ne[:-1]  # a closed outline repeats its first vertex
    if len(ne) < 3 or not np.isfinite(ne).all():
        raise ValueError(f"a polygon needs at least 3 finite [north, east] vertices, got {ne.tolist()}")
    xy = ne[:, ::-1].copy()  # MuJoCo x = east, y = north
    area = 0.5 * np.sum(xy[:, 0] * np.roll(xy[:, 1], -1) - np.roll(xy[:, 0], -1) * xy[:, 1])
    if abs(area) < 1e-9:
        raise ValueError(f"polygon {ne.tolist()} has zero area")
    if area < 0.0:
        xy = xy[::-1]
    p = len(xy)
    caps = triangulate(xy)
    faces = [(a + p, b + p, c + p) for a, b, c in caps] + [(c, b, a) for a, b, c in caps]
    for i in range(p):
        j = (i + 1) % p
        faces += [(i, j, j + p), (i, j + p, i + p)]
    verts = np.concatenate([np.c_[xy, np.full(p, bottom)], np.c_[xy, np.full(p, top)]])
    return verts, np.array(faces, dtype=int)


def _add_obstacles(spec: mujoco.MjSpec, record: EpisodeRecord) -> None:
    world, half = spec.worldbody, 0.5 * (OBSTACLE_HEIGHT + SEA_DEPTH)
    for k, (north, east, radius) in enumerate(record.circles.reshape(-1, 3)):
        world.add_geom(name=f"render_circle{k}", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[radius, half, 0],
                       pos=[east, north, half - SEA_DEPTH], material="render_obstacle", contype=0, conaffinity=0)
    for k, outline in enumerate(record.meta.get("polygons") or []):
        try:
            verts, faces = prism_mesh(outline, -SEA_DEPTH, OBSTACLE_HEIGHT)
        except ValueError as error:
            raise ValueError(f"record.meta['polygons'][{k}]: {error}") from None
        mesh = spec.add_mesh(name=f"render_polygon{k}", uservert=verts.ravel().tolist(),
                             userface=faces.ravel().tolist())
        mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
        world.add_geom(name=f"render_polygon{k}", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh.name,
                       material="render_obstacle", contype=0, conaffinity=0)


def _add_cameras(spec: mujoco.MjSpec, ego_length: float, chase_fovy: float) -> None:
    hull = spec.body("v0_hull")
    top = hull.add_camera(name="render_top", pos=[0.0, 0.0, TOP_CAMERA_HEIGHT], quat=[1.0, 0.0, 0.0, 0.0],
                          mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACK, fovy=45.0)  # fovy set after compile
    top.proj = mujoco.mjtProjection.mjPROJ_ORTHOGRAPHIC
    back = 3.0 * ego_length + 8.0
    up = 0.35 * back + 1.0
    pitch = np.arctan2(up, back + 2.0 * ego_length)  # looks at the sea 2 L ahead of the ego
    hull.add_camera(name="render_chase", pos=[-back, 0.0, up], fovy=chase_fovy,
                    xyaxes=[0.0, -1.0, 0.0, np.sin(pitch), 0.0, np.cos(pitch)])


def build_render_model(record: EpisodeRecord, options) -> mujoco.MjModel:
    """The compiled model of ``record``'s scene for ``options`` (an :class:`eval.render.RenderOptions`)."""
    params = vessel_params(record)
    spec = build_spec(params)
    material = spec.add_material(name="render_sea", rgba=SEA_RGBA, specular=0.05, shininess=0.0, reflectance=0.0)
    spec.geom("sea").material = material.name
    spec.add_material(name="render_obstacle", rgba=OBSTACLE_RGBA, specular=0.0, shininess=0.0)
    spec.visual.headlight.ambient, spec.visual.headlight.diffuse = [0.25] * 3, [0.25] * 3
    spec.add_texture(name="render_sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT, rgb1=[0.55, 0.72, 0.92], rgb2=[0.92, 0.95, 1.0],
                     width=64, height=64)
    _add_obstacles(spec, record)
    _add_cameras(spec, params[0].length, options.chase_fovy)
    glob = spec.visual.global_
    glob.offwidth, glob.offheight = max(glob.offwidth, options.width), max(glob.offheight, options.height)
    spec.visual.quality.offsamples = options.multisample
    model = spec.compile()
    model.cam_fovy[model.camera("render_top").id] = options.extent  # orthographic: metres (compile caps at 180)
    model.vis.map.znear, model.vis.map.zfar = NEAR / model.stat.extent, FAR / model.stat.extent
    return model


def qpos_at(record: EpisodeRecord, step: int) -> np.ndarray:
    """``qpos`` of recorded ``step``: every slot from ``eta``, inactive slots parked far from the ego."""
    qpos = qpos_from_eta(record.eta[step])
    parked = ~record.active[step].astype(bool) | ~np.isfinite(qpos).all(axis=-1)
    parked[0] = False
    qpos[parked] = [qpos[0, 0] + PARK_DISTANCE, qpos[0, 1] + PARK_DISTANCE, 0.0]
    return qpos.ravel()
