"""Headless videos of recorded episodes: MuJoCo offscreen frames with OpenCV overlays, H.264 MP4 out.

Rendering happens after the rollout, from the recorded states of an :class:`~usv_mj.tasks.episode.EpisodeRecord`
(nothing here steps physics): the scene is rebuilt from the record's ``meta`` with
:func:`usv_mj.sim.model.build_spec` and each frame sets ``qpos`` from ``eta``. One ``mujoco.Renderer`` draws every
frame and is closed at the end (:class:`EpisodeRenderer` is a context manager).

Scene, added to the spec ``build_spec`` returns:

* vessels: ``meta["vessels"]`` (alias ``meta["vessel_classes"]``), the class name of each slot for
  :func:`usv_mj.vessels.get_vessel`; optional ``meta["lengths"]`` / ``meta["beams"]`` (m per slot) rescale the
  hulls. Slots that are not ``active`` at a step are parked :data:`PARK_DISTANCE` m away, out of every view.
* obstacles: ``record.circles`` as cylinders; ``meta["polygons"]`` (lists of ``[north, east]``) as extruded
  prisms, one mesh each (ear-clipped caps, so non-convex outlines render as drawn), all
  :data:`OBSTACLE_HEIGHT` m tall; optional ``meta["map_size"]`` ``[north, east]`` m is outlined.
* cameras, named in the model: ``render_top``, orthographic, north up, tracking the ego at a fixed world
  offset, its ``fovy`` the vertical extent in metres (``RenderOptions.extent``); ``render_chase``, perspective,
  fixed to the ego's hull behind and above it, looking ahead (it turns with the ego).

Overlays (:mod:`eval.render_overlays`) are mapped to pixels from the same camera pose MuJoCo rendered with: the path
and waypoints (current one highlighted), TRG edges coloured by encounter, encounter labels, hull outlines never
smaller than ``min_vessel_px``, a HUD (time, speed over ground in knots, heading, action ``[delta, tau]``), the
outcome on the final frames, and while ``shield_active``: barrier circles and proposal -> applied action.

Headless GL: set ``MUJOCO_GL=egl`` (or ``osmesa``) before anything imports mujoco. When this module is imported
first it sets ``egl`` itself; when mujoco was imported without ``MUJOCO_GL`` and there is no display, the
renderer falls back to MuJoCo's EGL context (see :func:`_use_headless_gl`).
"""

from __future__ import annotations

import dataclasses
import os
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Literal

if "mujoco" not in sys.modules and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
    os.environ.setdefault("MUJOCO_GL", "egl")

import cv2  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from eval import render_overlays as ov  # noqa: E402
from eval.render_scene import build_render_model, check_record, qpos_at, vessel_dimensions  # noqa: E402
from eval.video import Mp4Writer, h264_encoder  # noqa: E402
from usv_mj.tasks.episode import EpisodeRecord  # noqa: E402

MS_TO_KNOTS = 3600.0 / 1852.0


@dataclasses.dataclass(frozen=True)
class RenderOptions:
    """How to render an episode; validated on construction."""

    camera: Literal["top", "chase"] = "top"
    """``top``: orthographic, north up, centred on the ego; ``chase``: perspective, behind the ego."""
    width: int = 640
    """Frame width in pixels, even (H.264 4:2:0), 16 to 3840."""
    height: int = 480
    """Frame height in pixels, even, 16 to 2160."""
    extent: float = 200.0
    """Top camera: vertical extent of the view in metres, (0, 100000]."""
    fps: float | None = None
    """Video frame rate; None plays in real time at one frame per rendered step. Otherwise recorded steps are
    dropped or repeated to this rate, (0, 240]."""
    every: int = 1
    """Render every K-th recorded step (the last step is always rendered), >= 1."""
    hold_end_s: float = 1.0
    """Seconds the final frame (with the outcome) is held, [0, 60]."""
    min_vessel_px: int = 9
    """Hull outlines smaller than this many pixels become a marker of this size, [2, 100]."""
    overlays: bool = True
    """Draw the OpenCV overlays (False: the MuJoCo image only)."""
    multisample: int = 0
    """MSAA samples of the offscreen buffer, 0 to 16; 4 roughly doubles the render time on llvmpipe."""
    crf: int = 23
    """x264 constant rate factor, 0 (lossless) to 51."""
    chase_fovy: float = 45.0
    """Chase camera vertical field of view in degrees, (1, 120]."""

    def __post_init__(self) -> None:
        checks = [
            ("camera", self.camera in ("top", "chase"), "'top' or 'chase'"),
            ("width", isinstance(self.width, int) and 16 <= self.width <= 3840 and self.width % 2 == 0,
             "an even integer in [16, 3840]"),
            ("height", isinstance(self.height, int) and 16 <= self.height <= 2160 and self.height % 2 == 0,
             "an even integer in [16, 2160]"),
            ("extent", 0.0 < self.extent <= 1e5, "in (0, 100000] m"),
            ("fps", self.fps is None or 0.0 < self.fps <= 240.0, "None or in (0, 240]"),
            ("every", isinstance(self.every, int) and self.every >= 1, "an integer >= 1"),
            ("hold_end_s", 0.0 <= self.hold_end_s <= 60.0, "in [0, 60] s"),
            ("min_vessel_px", isinstance(self.min_vessel_px, int) and 2 <= self.min_vessel_px <= 100,
             "an integer in [2, 100]"),
            ("multisample", isinstance(self.multisample, int) and 0 <= self.multisample <= 16, "an integer in [0, 16]"),
            ("crf", isinstance(self.crf, int) and 0 <= self.crf <= 51, "an integer in [0, 51]"),
            ("chase_fovy", 1.0 < self.chase_fovy <= 120.0, "in (1, 120] deg"),
        ]
        for name, ok, allowed in checks:
            if not ok:
                raise ValueError(f"RenderOptions.{name} = {getattr(self, name)!r} is invalid: must be {allowed}")


def load_episode(path: str | Path) -> EpisodeRecord:
    """An episode from its ``.npz`` file, checked for rendering.

    Raises:
        FileNotFoundError: No file at ``path``.
        ValueError: The file is not a readable usv-mj episode or its arrays or meta do not fit together.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no episode file at {path}" + (" (it is a folder)" if path.is_dir() else ""))
    if not zipfile.is_zipfile(path):
        raise ValueError(f"{path} is not a usv-mj episode: not an .npz (zip) archive as EpisodeRecord.save writes")
    try:
        record = EpisodeRecord.load(path)
    except ValueError as error:
        raise ValueError(str(error) if str(path) in str(error) else f"{path}: {error}") from error
    except Exception as error:  # noqa: BLE001 - BadZipFile, EOFError, OSError: all mean "not an episode"
        raise ValueError(f"{path} is not a readable usv-mj episode (.npz): {type(error).__name__}: {error}") from error
    check_record(record)
    return record


def _use_headless_gl() -> None:
    """Use MuJoCo's EGL (or OSMesa) context if mujoco was imported without ``MUJOCO_GL`` and there is no display.

    Without ``MUJOCO_GL`` MuJoCo picks GLFW, which cannot open a context on a headless machine. The choice is
    made once, when mujoco is imported, often before this module (the CLI imports every sub-command, pytest
    every test module), so the fallback swaps the context class the classic renderer instantiates. The backend is
    ``MUJOCO_GL`` as set now (``osmesa`` or ``egl``), else EGL. An explicit choice at import time is kept.
    """
    try:
        from mujoco.rendering.classic import gl_context
    except ImportError:
        return
    if getattr(gl_context, "_MUJOCO_GL", None) != "" or os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return
    try:
        if os.environ.get("MUJOCO_GL", "").lower() == "osmesa":
            from mujoco.osmesa import GLContext
        else:
            from mujoco.egl import GLContext
    except (ImportError, RuntimeError):
        return  # the renderer's own error then says what to set
    gl_context.GLContext = GLContext


class EpisodeRenderer:
    """Frames of one recorded episode; a context manager holding one ``mujoco.Renderer``.

    Example::

        with EpisodeRenderer(record, RenderOptions(camera="chase")) as frames:
            rgb = frames.frame(step=10)
    """

    def __init__(self, record: EpisodeRecord, options: RenderOptions | None = None) -> None:
        check_record(record)
        self.record = record
        self.options = options or RenderOptions()
        self.model = build_render_model(record, self.options)
        self.data = mujoco.MjData(self.model)
        self.camera_id = self.model.camera(f"render_{self.options.camera}").id
        self.dimensions = vessel_dimensions(record)
        self._renderer: mujoco.Renderer | None = None

    def open(self) -> EpisodeRenderer:
        """Creates the GL context and the renderer (shadows and reflections off, sky only for the chase camera)."""
        if self._renderer is None:
            _use_headless_gl()
            try:
                self._renderer = mujoco.Renderer(self.model, self.options.height, self.options.width)
            except Exception as error:  # noqa: BLE001 - GLFW, EGL and OSMesa each fail differently
                raise RuntimeError(
                    f"could not create an OpenGL context for offscreen rendering (MUJOCO_GL="
                    f"{os.environ.get('MUJOCO_GL', '<unset>')!r}): {error}. On a headless machine set MUJOCO_GL=egl "
                    "(or MUJOCO_GL=osmesa with Debian's libosmesa6) before Python imports mujoco."
                ) from error
            flags = self._renderer.scene.flags
            flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
            flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = int(self.options.camera == "chase")  # top: never seen
        return self

    def close(self) -> None:
        """Frees the renderer and its GL context (safe to call twice)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> EpisodeRenderer:
        return self.open()

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close()

    def pose(self, step: int) -> None:
        """Sets the recorded state of ``step`` and computes the camera poses (no physics)."""
        if not 0 <= step < self.record.num_steps:
            raise ValueError(f"step = {step} is out of range: the episode has {self.record.num_steps} steps")
        self.data.qpos[:] = qpos_at(self.record, step)
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    def projection(self, step: int) -> ov.CameraProjection:
        """The world -> pixel mapping of the render camera at ``step``."""
        self.pose(step)
        return ov.CameraProjection.from_data(self.model, self.data, self.camera_id, self.options.width,
                                             self.options.height)

    def frame(self, step: int) -> np.ndarray:
        """The RGB frame (height, width, 3) uint8 of recorded step ``step``, overlays included."""
        if self._renderer is None:
            raise RuntimeError("EpisodeRenderer is not open: use `with EpisodeRenderer(...) as r:` or call open()")
        proj = self.projection(step)
        self._renderer.update_scene(self.data, self.camera_id)
        rgb = self._renderer.render()
        if self.options.overlays:
            draw_overlays(rgb, proj, self.record, step, self.dimensions, self.options.min_vessel_px)
        return rgb


def draw_overlays(img: np.ndarray, proj: ov.CameraProjection, record: EpisodeRecord, step: int,
                  dimensions: np.ndarray, min_px: int) -> None:
    """Draws every overlay of ``step`` onto ``img`` in place (see the module docstring)."""
    meta, vessels = record.meta, record.num_vessels
    if "map_size" in meta:
        h, w = np.asarray(meta["map_size"], float)[:2]
        ov.draw_polyline(img, proj, np.array([[0.0, 0.0], [h, 0.0], [h, w], [0.0, w]]), ov.MAP_EDGE_RGB, 1, True)
    waypoints = record.waypoints.reshape(-1, 2)
    ov.draw_polyline(img, proj, waypoints, ov.PATH_RGB, 1)
    ov.draw_trg_edges(img, proj, record.trg_positions[step], record.trg_adjacency[step], record.trg_valid[step],
                      record.encounter[step], vessels)
    shielded = bool(record.shield_active[step])
    if shielded:
        for centre, radius in zip(record.barrier_centre[step], record.barrier_radius[step]):
            if np.isfinite(radius) and radius > 0.0 and np.isfinite(centre).all():
                ov.draw_circle(img, proj, centre, float(radius), ov.BARRIER_RGB, 2)
    current = int(record.waypoint_index[step])
    for k, waypoint in enumerate(waypoints):
        ov.draw_dot(img, proj, waypoint, 4, ov.WAYPOINT_RGB)
        if k == current:
            ov.draw_dot(img, proj, waypoint, 8, ov.CURRENT_WAYPOINT_RGB, 2)
    for slot in range(vessels):
        if not record.active[step, slot]:
            continue
        rgb = ov.EGO_RGB if slot == 0 else ov.ENCOUNTER_RGB.get(int(record.encounter[step, slot]), ov.TRAFFIC_RGB)
        centre = ov.draw_vessel(img, proj, record.eta[step, slot], *dimensions[slot], rgb, min_px)
        if slot and centre is not None:
            ov.put_text(img, ov.encounter_label(slot, record.encounter[step, slot]), centre + (10, -6), rgb, 0.42)
    ov.draw_hud(img, hud_lines(record, step))
    ov.draw_action_panel(img, record.action[step], record.proposal[step] if shielded else None)
    if shielded:
        p, a = record.proposal[step], record.action[step]
        ov.draw_banner(img, f"SHIELD  delta {p[0]:+.2f}->{a[0]:+.2f}  tau {p[1]:+.2f}->{a[1]:+.2f}",
                       ov.PROPOSAL_RGB, row=1)
    if step == record.num_steps - 1 and meta.get("outcome") is not None:
        ov.draw_banner(img, f"outcome: {format_outcome(meta['outcome'])}", (255, 255, 255))


def hud_lines(record: EpisodeRecord, step: int) -> list[str]:
    """The HUD text of ``step``: time, ego speed (kn) and heading (deg), action, waypoint."""
    heading = np.rad2deg(record.eta[step, 0, 2]) % 360.0
    delta, tau = record.action[step]
    lines = [f"t {record.t[step]:7.1f} s  step {step + 1}/{record.num_steps}",
             f"SOG {record.speed[step, 0] * MS_TO_KNOTS:5.1f} kn  HDG {heading:05.1f} deg",
             f"delta {delta:+.2f}  tau {tau:+.2f}"]
    if len(record.waypoints):
        lines.append(f"waypoint {int(record.waypoint_index[step]) + 1}/{len(record.waypoints)}")
    return lines


def format_outcome(outcome) -> str:
    """A one-line outcome: a string as is, a dict as ``key=value`` pairs."""
    if isinstance(outcome, dict):
        return ", ".join(f"{k}={v}" for k, v in outcome.items())
    return str(outcome)


def record_timestep(record: EpisodeRecord) -> float:
    """The recorded control period (s): the median step of ``t``, or ``meta["control_timestep"]`` (0.1)."""
    if record.num_steps < 2:
        return float(record.meta.get("control_timestep", 0.1))
    dt = float(np.median(np.diff(record.t)))
    if not np.isfinite(dt) or dt <= 0.0:
        raise ValueError(f"record.t must increase: its median step is {dt!r} s")
    return dt


def frame_schedule(record: EpisodeRecord, options: RenderOptions | None = None) -> tuple[np.ndarray, float]:
    """Which recorded step each video frame shows, and the frame rate.

    Steps ``0, K, 2K, ...`` (``K = options.every``) plus the last step; with ``options.fps`` they are resampled
    to that rate (the latest step at or before each frame time: drops or repeats); then the last step is held
    for ``hold_end_s``.

    Returns:
        ``(steps, fps)``: int array of step indices, one per frame, and the frame rate.
    """
    options = options or RenderOptions()
    last = record.num_steps - 1
    steps = np.arange(0, record.num_steps, options.every)
    steps = steps if steps[-1] == last else np.append(steps, last)
    dt = record_timestep(record)
    if options.fps is None:
        fps = 1.0 / (dt * options.every)
        if fps > 240.0:
            raise ValueError(f"the record's step {dt:g} s gives {fps:g} fps (> 240): pass fps (--fps) or every")
    else:
        fps = options.fps
        duration = float(record.t[last] - record.t[0]) if last else 0.0
        times = record.t[0] + np.arange(int(np.floor(duration * fps + 1e-9)) + 1) / fps
        picks = np.searchsorted(record.t[steps], times + 1e-9, side="right") - 1
        steps = steps[np.clip(picks, 0, len(steps) - 1)]
        steps = steps if steps[-1] == last else np.append(steps, last)
    hold = int(round(options.hold_end_s * fps))
    return np.concatenate([steps, np.full(hold, last)]).astype(int), fps


def render_episode(record: EpisodeRecord, path: str | Path, options: RenderOptions | None = None,
                   progress: Callable[[int, int], None] | None = None) -> Path:
    """Renders ``record`` to an H.264 MP4 at ``path`` and returns the path.

    Args:
        record: The episode.
        path: Output ``.mp4`` file (its folder is created).
        options: Camera, size, rate; defaults to ``RenderOptions()``.
        progress: Called as ``progress(frames_done, frames_total)`` after each frame.

    Raises:
        RuntimeError: No H.264 encoder or no OpenGL context (the message says how to fix it).
    """
    options = options or RenderOptions()
    path = Path(path)
    if path.suffix.lower() != ".mp4":
        raise ValueError(f"video path {path} must end in .mp4")
    h264_encoder()
    steps, fps = frame_schedule(record, options)
    with EpisodeRenderer(record, options) as frames, \
            Mp4Writer(path, options.width, options.height, fps, crf=options.crf) as video:
        rgb, previous = None, None
        for done, step in enumerate(steps, start=1):
            if step != previous:
                rgb, previous = frames.frame(int(step)), step
            video.write(rgb)
            if progress is not None:
                progress(done, len(steps))
    return path


def render_frame(record: EpisodeRecord, step: int = -1, options: RenderOptions | None = None) -> np.ndarray:
    """One RGB frame (height, width, 3) uint8 of ``step`` (negative counts from the end)."""
    step = step % record.num_steps if record.num_steps else step
    with EpisodeRenderer(record, options) as frames:
        return frames.frame(step)


def write_thumbnail(record: EpisodeRecord, png_path: str | Path, options: RenderOptions | None = None,
                    step: int = -1) -> Path:
    """Writes one frame (default the last, with the outcome) as a PNG and returns its path."""
    png_path = Path(png_path)
    png_path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(png_path), cv2.cvtColor(render_frame(record, step, options), cv2.COLOR_RGB2BGR)):
        raise ValueError(f"could not write a PNG to {png_path} (does its name end in .png?)")
    return png_path
