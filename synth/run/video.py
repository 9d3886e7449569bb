"""The one video writer of both packages (H.264 MP4 through PyAV) and a reader for tests.

The only module that touches video codecs for writing.
"""
from __future__ import annotations

import os
from fractions import Fraction
from pathlib import Path

import cv2
import numpy as np

from ..outputs import OutputError

__all__ = ["VideoWriter", "read_video_frames"]

_CHANNEL_ORDERS = {"rgb": "rgb24", "bgr": "bgr24"}


class VideoWriter:
    """H.264 (libx264, yuv420p) MP4; readable by ``cv2.VideoCapture``; bit-identical run to run.

    Parameters
    ----------
    path : output file
    width, height : frame size, pixels.  yuv420p halves the chroma, so the size
        must be even — unless ``crop_to_even``, which drops an odd last column / row
    fps : frames per second (kept as a fraction: 30000/1001 stays exact)
    crf : x264 constant rate factor (lower = better; 18 ≈ visually lossless)
    channel_order : ``"rgb"`` (the renderer's frames) or ``"bgr"`` (OpenCV's)
    faststart : write the index (moov) before the data, so a browser plays the
        file while it loads (the bench's overlay videos).  Off by default: the
        run's video.mp4 keeps its bytes

    ``write`` takes one ``(height, width, 3) uint8`` frame; use as a context
    manager or call :meth:`close`.
    """

    def __init__(self, path: str | os.PathLike[str], width: int, height: int, fps: float, *, crf: int = 18,
                 preset: str = "veryfast", channel_order: str = "rgb", crop_to_even: bool = False,
                 faststart: bool = False):
        import av  # local: only this module touches codecs

        if channel_order not in _CHANNEL_ORDERS:
            raise ValueError(f"channel_order: expected one of {', '.join(_CHANNEL_ORDERS)}, found {channel_order!r}")
        if not fps > 0:
            raise OutputError(f"{path}: fps: expected a positive number, found {fps!r}")
        if crop_to_even:
            width, height = width - width % 2, height - height % 2
        elif width % 2 or height % 2:
            raise OutputError(f"{path}: H.264 (yuv420p) needs an even frame size, found {width}×{height}")
        self._container = av.open(str(path), mode="w", options={"movflags": "+faststart"} if faststart else {})
        self._stream = self._container.add_stream("libx264", rate=Fraction(fps).limit_denominator(1001))
        self._stream.width, self._stream.height = width, height
        self._stream.pix_fmt = "yuv420p"
        # Frame threads off: x264's output is then bit-identical run to run.
        self._stream.options = {"crf": str(crf), "preset": preset, "threads": "1"}
        self._format = _CHANNEL_ORDERS[channel_order]
        self._av = av
        self.frames = 0

    def write(self, frame: np.ndarray) -> None:
        """Append one (H, W, 3) uint8 frame (cropped to the stream's size)."""
        h, w = self._stream.height, self._stream.width
        vf = self._av.VideoFrame.from_ndarray(np.ascontiguousarray(frame[:h, :w]), format=self._format)
        for packet in self._stream.encode(vf):
            self._container.mux(packet)
        self.frames += 1

    def close(self) -> None:
        """Flush the encoder and close the file; idempotent."""
        if self._container is None:
            return
        for packet in self._stream.encode():
            self._container.mux(packet)
        self._container.close()
        self._container = None

    def __enter__(self) -> "VideoWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def read_video_frames(path: str | os.PathLike[str]) -> list[np.ndarray]:
    """All frames of a video as (H, W, 3) uint8 RGB (for tests and previews)."""
    cap = cv2.VideoCapture(str(Path(path)))
    frames = []
    while True:
        ok, bgr = cap.read()
        if not ok:
            break
        frames.append(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
    cap.release()
    return frames
