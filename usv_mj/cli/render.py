"""``usv-mj render``: a recorded episode as an H.264 MP4 with overlays (episode review, paper §5.8).

Example::

    usv-mj render runs/eval-01/episodes/ep0003.npz --camera chase --fps 20

The video shows the MuJoCo scene rebuilt from the record (MuJoCo offscreen, ``MUJOCO_GL=egl`` headless) with the
waypoints, TRG edges, encounter labels, a HUD and the CBF shield's barriers and corrections drawn on
(:mod:`eval.render`).
"""

from __future__ import annotations

import argparse
import sys
import time

from usv_mj.cli import args as types


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``render`` sub-command to the ``usv-mj`` parser."""
    from eval.render import RenderOptions  # light: no GL context is created here

    defaults = RenderOptions()
    parser = subparsers.add_parser(
        "render",
        help="render a recorded episode (.npz) to an H.264 MP4 with overlays",
        description="Render a recorded episode to a browser-playable H.264 MP4: the MuJoCo scene from the "
        "recorded states, with waypoints, TRG edges, encounter labels, a HUD and shield corrections drawn on.",
    )
    parser.add_argument("episode", metavar="EPISODE.npz", type=types.input_file,
                        help="episode file written by EpisodeRecord.save")
    parser.add_argument("--out", metavar="FILE.mp4", type=types.output_file(*types.VIDEO_SUFFIXES),
                        help="output video (default: the episode's name with .mp4)")
    parser.add_argument("--camera", choices=("top", "chase"), default=defaults.camera,
                        help=f"top: orthographic, north up, on the ego; chase: behind the ego (default: "
                        f"{defaults.camera})")
    parser.add_argument("--extent", type=types.finite, default=defaults.extent, metavar="M",
                        help=f"top camera: vertical extent of the view [m] (default: {defaults.extent:g})")
    parser.add_argument("--fps", type=types.finite, metavar="F",
                        help="video frame rate; steps are dropped or repeated to it (default: real time, one "
                        "frame per rendered step)")
    parser.add_argument("--width", type=int, default=defaults.width, metavar="W",
                        help=f"frame width [px], even (default: {defaults.width})")
    parser.add_argument("--height", type=int, default=defaults.height, metavar="H",
                        help=f"frame height [px], even (default: {defaults.height})")
    parser.add_argument("--every", type=int, default=defaults.every, metavar="K",
                        help="render every K-th recorded step (default: 1)")
    parser.add_argument("--hold", type=types.finite, default=defaults.hold_end_s, metavar="S",
                        help=f"seconds the final frame with the outcome is held (default: {defaults.hold_end_s:g})")
    parser.add_argument("--thumbnail", metavar="FILE.png", type=types.output_file(".png"),
                        help="also write the final frame as a PNG")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Render the episode, print the path, frame count and time taken; returns the exit code."""
    from eval.render import RenderOptions, frame_schedule, load_episode, render_episode, write_thumbnail

    options = RenderOptions(camera=args.camera, width=args.width, height=args.height, extent=args.extent,
                            fps=args.fps, every=args.every, hold_end_s=args.hold)
    episode = args.episode
    out = args.out or types.output_file(*types.VIDEO_SUFFIXES)(str(episode.with_suffix(".mp4")))
    record = load_episode(episode)
    steps, fps = frame_schedule(record, options)
    start = time.perf_counter()
    try:
        with _progress(len(steps)) as bar:
            render_episode(record, out, options, progress=lambda done, total: bar.update(1))
        if args.thumbnail:
            write_thumbnail(record, args.thumbnail, options)
    except RuntimeError as error:  # no GL context or no H.264 encoder: the message says how to fix it
        print(f"usv-mj render: error: {error}", file=sys.stderr)
        return 1
    seconds = time.perf_counter() - start
    print(f"{out}: {len(steps)} frames, {options.width}x{options.height} at {fps:g} fps ({options.camera} camera), "
          f"{seconds:.1f} s ({1e3 * seconds / len(steps):.1f} ms/frame)")
    if args.thumbnail:
        print(f"thumbnail: {args.thumbnail}")
    return 0


def _progress(total: int):
    """A tqdm bar on stderr when it is a terminal, else a silent stand-in."""
    from tqdm import tqdm

    return tqdm(total=total, unit="frame", desc="render", disable=not sys.stderr.isatty(), leave=False)
