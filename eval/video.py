"""H.264 MP4 writing with PyAV: browser-playable video from RGB frames.

Browsers play H.264 in MP4 when the pixels are 4:2:0 (``yuv420p``), the frame size is even and the ``moov``
atom comes first (``movflags=+faststart``). OpenCV's own FFmpeg (opencv-python-headless) has no H.264 encoder, only mp4v, so the
encoding goes through PyAV, whose wheels bundle libx264.

Example::

    with Mp4Writer("episode.mp4", width=640, height=480, fps=10.0) as video:
        for rgb in frames:
            video.write(rgb)
"""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import numpy as np

#: Encoder names tried in order; the first that PyAV's FFmpeg can open for writing is used.
H264_ENCODERS: tuple[str, ...] = ("libx264", "h264", "libopenh264")


def h264_encoder() -> str:
    """The name of an available H.264 encoder.

    Raises:
        RuntimeError: PyAV is missing or its FFmpeg build has no H.264 encoder.
    """
    try:
        import av
    except ImportError as error:
        raise RuntimeError("PyAV is not installed: `pip install 'av>=16'` (needed for H.264 MP4 video)") from error
    for name in H264_ENCODERS:
        try:
            av.codec.Codec(name, "w")
        except Exception:  # noqa: BLE001 - PyAV raises UnknownCodecError or ValueError by version
            continue
        return name
    raise RuntimeError(
        f"no H.264 encoder in PyAV {av.__version__}'s FFmpeg (tried {', '.join(H264_ENCODERS)}); install the "
        "PyAV wheel from PyPI, which bundles libx264, rather than a build against a system FFmpeg without it"
    )


def video_rate(fps: float) -> Fraction:
    """``fps`` as the rational frame rate the container stores (e.g. 29.97 -> 2997/100)."""
    if not 0.0 < fps <= 240.0:
        raise ValueError(f"fps = {fps!r} must be in (0, 240]")
    return Fraction(fps).limit_denominator(1001)


class Mp4Writer:
    """Writes RGB frames to an H.264 MP4 (``yuv420p``, ``+faststart``); use as a context manager.

    The file is written to ``<name>.part.mp4`` and renamed on a clean close, so an interrupted run never
    leaves a truncated video under the final name.
    """

    def __init__(self, path: str | Path, width: int, height: int, fps: float, crf: int = 23,
                 preset: str = "veryfast") -> None:
        """Opens the container and the encoder.

        Args:
            path: Output file; its folder is created.
            width: Frame width in pixels; must be even (4:2:0 chroma).
            height: Frame height in pixels; must be even.
            fps: Frame rate (frames per second of playback).
            crf: x264 constant rate factor (0 lossless ... 51 worst; 23 is x264's default).
            preset: x264 speed preset (``ultrafast`` ... ``veryslow``).
        """
        import av

        if width % 2 or height % 2 or width < 2 or height < 2:
            raise ValueError(f"frame size {width}x{height} must be even and positive for yuv420p H.264")
        self.path = Path(path)
        self.width, self.height = width, height
        self.frames = 0
        self._part = self.path.with_name(self.path.stem + ".part.mp4")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        codec = h264_encoder()
        rate = video_rate(fps)
        self._container = av.open(str(self._part), mode="w", format="mp4",
                                  container_options={"movflags": "+faststart"})
        options = {"crf": str(crf), "preset": preset} if codec == "libx264" else {}
        self._stream = self._container.add_stream(codec, rate=rate, options=options)
        self._stream.width, self._stream.height = width, height
        self._stream.pix_fmt = "yuv420p"
        self._stream.time_base = 1 / rate
        self._frame_class = av.VideoFrame

    def write(self, rgb: np.ndarray) -> None:
        """Encodes one ``(height, width, 3)`` uint8 RGB frame."""
        if rgb.shape != (self.height, self.width, 3) or rgb.dtype != np.uint8:
            raise ValueError(f"frame must be ({self.height}, {self.width}, 3) uint8 RGB, got {rgb.shape} {rgb.dtype}")
        frame = self._frame_class.from_ndarray(np.ascontiguousarray(rgb), format="rgb24")
        frame.pts = self.frames
        for packet in self._stream.encode(frame):
            self._container.mux(packet)
        self.frames += 1

    def close(self, keep: bool = True) -> None:
        """Flushes the encoder and closes the file; ``keep=False`` deletes the partial file instead."""
        if self._container is None:
            return
        try:
            if keep:
                for packet in self._stream.encode(None):
                    self._container.mux(packet)
        finally:
            self._container.close()
            self._container = None
        if keep:
            self._part.replace(self.path)
        else:
            self._part.unlink(missing_ok=True)

    def __enter__(self) -> Mp4Writer:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(keep=exc_type is None)
