"""Headless episode videos (eval.render, usv-mj render): H.264 MP4 out, overlays where the camera says.

Tests that draw frames take the ``record`` fixture, which needs the ``gl`` fixture (tests/conftest.py): they
skip, with the reason, where no offscreen OpenGL context can be made.

A hand-built 20-step episode: the ego (usv16) heads north at 5 m/s from the origin, a workboat crosses from
starboard heading west, one circle obstacle and one concave polygon, two waypoints, TRG edges ego-workboat and
ego-circle, and the CBF shield active on steps 8-12 with a barrier around the workboat.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported, when this file runs on its own

import av  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from eval import render_overlays as ov  # noqa: E402
from eval.render import (  # noqa: E402
    EpisodeRenderer,
    RenderOptions,
    frame_schedule,
    load_episode,
    render_episode,
    render_frame,
    write_thumbnail,
)
from eval.render_scene import OBSTACLE_HEIGHT, PARK_DISTANCE, prism_mesh, qpos_at, triangulate  # noqa: E402
from usv_mj.cli import main  # noqa: E402
from usv_mj.colregs import Encounter  # noqa: E402
from usv_mj.tasks.episode import EpisodeRecord  # noqa: E402

STEPS, DT = 20, 0.1
SHIELD_STEPS = slice(8, 13)
EXTENT = 100.0  # m: 480 px / 100 m = 4.8 px per metre in the top camera


def make_record(**meta_overrides) -> EpisodeRecord:
    t = DT * np.arange(STEPS)
    eta = np.zeros((STEPS, 2, 3))
    eta[:, 0, 0] = 5.0 * t  # ego: north at 5 m/s, heading 0
    eta[:, 1, 0], eta[:, 1, 1], eta[:, 1, 2] = 25.0, 30.0 - 4.0 * t, -0.5 * np.pi  # workboat heading west
    active = np.ones((STEPS, 2), bool)
    active[:2, 1] = False  # the workboat enters the scene at step 2
    action = np.tile([0.1, 0.8], (STEPS, 1))
    proposal = action.copy()
    shield = np.zeros(STEPS, bool)
    shield[SHIELD_STEPS] = True
    proposal[shield] = [-0.6, 1.0]
    encounter = np.zeros((STEPS, 2), np.int8)
    encounter[2:, 1] = Encounter.CROSSING_GIVE_WAY
    circles = np.array([[10.0, -25.0, 5.0]])  # [north, east, radius]
    positions = np.stack([eta[:, 0, :2], eta[:, 1, :2], np.tile(circles[0, :2], (STEPS, 1))], axis=1)
    adjacency = np.zeros((STEPS, 3, 3), bool)
    adjacency[:, 0, 1] = adjacency[:, 1, 0] = adjacency[:, 0, 2] = adjacency[:, 2, 0] = True
    valid = np.ones((STEPS, 3), bool)
    valid[:2, 1] = False
    meta = {"vessels": ["usv16", "workboat"], "outcome": "success",
            "polygons": [[[-30, 20], [-30, 40], [-15, 40], [-22, 30], [-15, 20]]]}
    meta.update(meta_overrides)
    return EpisodeRecord(
        t=t, eta=eta, speed=np.tile([5.0, 4.0], (STEPS, 1)), active=active, action=action, proposal=proposal,
        encounter=encounter, trg_positions=positions, trg_adjacency=adjacency, trg_valid=valid,
        shield_active=shield, barrier_radius=np.full((STEPS, 1), 12.0), barrier_centre=eta[:, 1:2, :2].copy(),
        waypoints=np.array([[30.0, 20.0], [45.0, -10.0]]), waypoint_index=np.zeros(STEPS, int), circles=circles,
        meta=meta)


@pytest.fixture(scope="module")
def record(gl) -> EpisodeRecord:
    """The hand-built episode; every test that draws takes it, so all of them skip together without OpenGL."""
    return make_record()


@pytest.fixture(scope="module")
def video(record, tmp_path_factory):
    path = tmp_path_factory.mktemp("render") / "episode.mp4"
    return render_episode(record, path, RenderOptions(extent=EXTENT))


def decode(path) -> tuple[dict, list[np.ndarray]]:
    """The video stream's properties and its decoded RGB frames."""
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        info = {"codec": stream.codec_context.name, "pix_fmt": stream.codec_context.pix_fmt,
                "size": (stream.width, stream.height), "rate": stream.average_rate}
        return info, [frame.to_ndarray(format="rgb24") for frame in container.decode(stream)]


def colour_fraction(img: np.ndarray, rgb, tol: int = 40) -> float:
    return float((np.abs(img.astype(int) - rgb) <= tol).all(axis=-1).mean())


class TestVideo:
    def test_h264_mp4_with_one_frame_per_step_and_a_held_end(self, record, video):
        info, frames = decode(video)
        steps, fps = frame_schedule(record, RenderOptions(extent=EXTENT))
        assert info == {"codec": "h264", "pix_fmt": "yuv420p", "size": (640, 480), "rate": 10}
        assert fps == pytest.approx(10.0)
        assert len(frames) == len(steps) == STEPS + 10  # 1 s hold of the last step at 10 fps
        assert all(frame.shape == (480, 640, 3) for frame in frames)
        assert min(frame.std() for frame in frames) > 10.0  # not blank

    def test_faststart_puts_the_moov_atom_before_the_media(self, video):
        head = video.read_bytes()
        assert 0 <= head.find(b"moov") < head.find(b"mdat")

    def test_waypoint_marker_is_where_the_top_camera_maps_the_waypoint(self, record, video):
        # Ego at the origin at step 0, camera centred on it: u = 320 + 20 m * 4.8, v = 240 - 30 m * 4.8.
        with EpisodeRenderer(record, RenderOptions(extent=EXTENT)) as frames:
            uv, visible = frames.projection(0).project(ov.world_points(record.waypoints[0]))
        assert visible and uv == pytest.approx([416.0, 96.0])
        _, decoded = decode(video)
        window = decoded[0][94:99, 414:419].reshape(-1, 3).mean(axis=0)
        assert np.abs(window - ov.WAYPOINT_RGB).max() < 45


class TestOverlays:
    def test_projection_is_mujocos_for_both_cameras(self, record):
        """The obstacle's rendered pixels start where the overlay mapping puts its outline (within 1.5 px)."""
        north, east, radius = record.circles[0]
        angle = np.linspace(0.0, 2.0 * np.pi, 720)
        ring = np.stack([north + radius * np.cos(angle), east + radius * np.sin(angle)], axis=-1)
        for camera, step in (("top", 5), ("chase", 0)):
            with EpisodeRenderer(record, RenderOptions(camera=camera, extent=EXTENT, overlays=False)) as frames:
                img, proj = frames.frame(step), frames.projection(step)
            uv = np.concatenate([proj.project(ov.world_points(ring, z))[0] for z in (0.0, OBSTACLE_HEIGHT)])
            lo, hi = np.floor(uv.min(axis=0)).astype(int) - 3, np.ceil(uv.max(axis=0)).astype(int) + 3
            patch = img[max(lo[1], 0):hi[1], max(lo[0], 0):hi[0]].astype(int)
            sandy = (patch[..., 0] > patch[..., 2] + 20)  # obstacle colour; the sea and sky are blue
            ys, xs = np.nonzero(sandy)
            assert xs.min() + max(lo[0], 0) == pytest.approx(uv[:, 0].min(), abs=1.5), camera
            assert ys.min() + max(lo[1], 0) == pytest.approx(uv[:, 1].min(), abs=1.5), camera

    def test_barriers_and_the_proposal_arrow_only_while_the_shield_acts(self, record):
        options = RenderOptions(extent=EXTENT)
        with EpisodeRenderer(record, options) as frames:
            shielded, free = frames.frame(10), frames.frame(15)
        assert colour_fraction(shielded, ov.BARRIER_RGB, 30) > 1e-3
        assert colour_fraction(free, ov.BARRIER_RGB, 30) < 1e-4
        assert colour_fraction(shielded, ov.PROPOSAL_RGB, 30) > colour_fraction(free, ov.PROPOSAL_RGB, 30) + 1e-3

    def test_a_vessel_far_below_a_pixel_is_still_drawn(self, record):
        img = render_frame(record, 0, RenderOptions(extent=50_000.0))  # 16 m hull = 0.15 px
        centre = img[230:250, 310:330]
        assert colour_fraction(centre, ov.EGO_RGB, 40) * centre.shape[0] * centre.shape[1] >= 12

    def test_inactive_slots_are_parked_out_of_view(self, record):
        qpos = qpos_at(record, 0).reshape(-1, 3)
        assert qpos[1, 0] - qpos[0, 0] == PARK_DISTANCE and qpos[1, 1] - qpos[0, 1] == PARK_DISTANCE
        assert qpos_at(record, 5).reshape(-1, 3)[1] == pytest.approx([30.0 - 4.0 * 0.5, 25.0, np.pi])


class TestScene:
    def test_cameras_are_named_and_the_top_one_is_orthographic_with_the_extent(self, record):
        frames = EpisodeRenderer(record, RenderOptions(extent=EXTENT))
        top, chase = frames.model.camera("render_top"), frames.model.camera("render_chase")
        assert frames.model.cam_projection[top.id] == 1 and frames.model.cam_fovy[top.id] == EXTENT
        assert frames.model.cam_projection[chase.id] == 0

    def test_ear_clipping_covers_a_concave_polygon(self):
        # An L of area 3 (unit squares): (0,0) (2,0) (2,1) (1,1) (1,2) (0,2).
        xy = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], float)
        triangles = triangulate(xy)
        areas = [0.5 * ((xy[b] - xy[a])[0] * (xy[c] - xy[a])[1] - (xy[b] - xy[a])[1] * (xy[c] - xy[a])[0])
                 for a, b, c in triangles]
        assert len(triangles) == 4 and min(areas) > 0 and sum(areas) == pytest.approx(3.0)

    def test_prism_faces_point_outward(self):
        verts, faces = prism_mesh([[0, 0], [0, 2], [1, 2], [1, 1], [2, 1], [2, 0]], -0.5, 3.0)  # [north, east]
        a, b, c = verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]
        volume = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0  # divergence theorem
        assert volume == pytest.approx(3.0 * 3.5)

    def test_renderer_is_closed_after_the_with_block(self, record):
        with EpisodeRenderer(record, RenderOptions(width=64, height=48)) as frames:
            assert frames.frame(0).shape == (48, 64, 3)
        with pytest.raises(RuntimeError, match="not open"):
            frames.frame(0)


@pytest.mark.parametrize(("field", "value", "message"), [
    ("camera", "side", r"RenderOptions.camera = 'side' is invalid: must be 'top' or 'chase'"),
    ("width", 641, r"RenderOptions.width = 641 is invalid: must be an even integer in \[16, 3840\]"),
    ("extent", 0.0, r"RenderOptions.extent = 0.0 is invalid"),
    ("fps", 0.0, r"RenderOptions.fps = 0.0 is invalid: must be None or in \(0, 240\]"),
    ("every", 0, r"RenderOptions.every = 0 is invalid"),
])
def test_render_options_name_the_field_and_range(field, value, message):
    with pytest.raises(ValueError, match=message):
        RenderOptions(**{field: value})


def test_frame_schedule_drops_and_repeats_steps():
    record = make_record()
    steps, fps = frame_schedule(record, RenderOptions(every=3, hold_end_s=0.0))
    assert steps.tolist() == [0, 3, 6, 9, 12, 15, 18, 19] and fps == pytest.approx(1.0 / 0.3)
    steps, fps = frame_schedule(record, RenderOptions(fps=20.0, hold_end_s=0.5))
    assert steps[:6].tolist() == [0, 0, 1, 1, 2, 2] and len(steps) == 39 + 10 and fps == 20.0
    steps, _ = frame_schedule(record, RenderOptions(fps=5.0, hold_end_s=0.0))
    assert steps.tolist() == [0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 19]


@pytest.mark.parametrize(("meta", "message"), [
    ({"vessels": None}, r"no 'vessels'"),
    ({"vessels": ["usv16"]}, r"names 1 classes but eta has 2 vessel slots"),
    ({"vessels": ["usv16", "tanker"]}, r"unknown classes \['tanker'\]; available: otter"),
    ({"polygons": [[[0, 0], [1, 1]]]}, r"polygons'\]\[0\]: a polygon needs at least 3"),
])
def test_records_that_cannot_be_rendered_say_why(meta, message):
    record = make_record(**meta)
    if meta.get("vessels", "") is None:
        del record.meta["vessels"]
    with pytest.raises(ValueError, match=message):
        EpisodeRenderer(record)


def test_thumbnail_is_a_png_of_the_frame_size(record, tmp_path):
    path = write_thumbnail(record, tmp_path / "thumb.png", RenderOptions(width=160, height=120))
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


class TestCli:
    def test_writes_the_video_next_to_the_episode_and_reports(self, record, tmp_path, capsys):
        episode = record.save(tmp_path / "ep.npz")
        assert main(["render", str(episode), "--width", "320", "--height", "240", "--hold", "0"]) == 0
        out = capsys.readouterr().out
        assert (tmp_path / "ep.mp4").is_file() and str(tmp_path / "ep.mp4") in out and f"{STEPS} frames" in out
        assert load_episode(episode).num_steps == STEPS

    @pytest.mark.parametrize(("setup", "message"), [
        ("missing", "argument EPISODE.npz: no file"),
        ("garbage", "is not a usv-mj episode: not an .npz"),
        ("not_episode", "is not a usv-mj episode: missing"),
    ])
    def test_bad_input_is_one_error_line_and_exit_code_2(self, tmp_path, capsys, setup, message):
        path = tmp_path / "bad.npz"
        if setup == "garbage":
            path.write_text("not an archive")
        elif setup == "not_episode":
            np.savez(path, x=np.zeros(3))
        assert main(["render", str(path)]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("usv-mj render: error:") and message in err and "\n" not in err
