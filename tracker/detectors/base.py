"""The interface every detector implements.

A detector is constructed once per sequence from the calibrated camera, the
frame rate, a frozen ``Params`` dataclass and the run directory, and is then
asked for every frame in order through :meth:`Detector.detect`.  A detector
that reads the run's ground truth (an evaluation tool, such as ``oracle``)
sets ``uses_ground_truth`` — every output made from it says so.
"""
from __future__ import annotations

import abc
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from synth.camera import Camera

from ..detections import FrameDetections
from ..methods.base import ParamError, checked_fps_and_params

__all__ = ["Detector", "ParamError"]


class Detector(abc.ABC):
    """Base class of the detectors.

    Subclasses set ``name`` (the registry key), ``summary`` (one line for
    ``tracker detectors``), ``Params`` (a frozen dataclass whose defaults are the
    detector's defaults), ``needs_video`` (False: :meth:`detect` gets no frames and
    the video is not decoded) and ``uses_ground_truth``.
    """

    name: ClassVar[str]
    summary: ClassVar[str]
    Params: ClassVar[type]
    needs_video: ClassVar[bool] = True
    uses_ground_truth: ClassVar[bool] = False

    def __init__(self, camera: Camera, fps: float, params: Any = None, run_dir: str | Path | None = None):
        self.fps, self.params = checked_fps_and_params(self.name, fps, params, self.Params)
        self.camera = camera
        self.run_dir = Path(run_dir) if run_dir is not None else None

    def n_frames(self) -> int | None:
        """Frames this detector can answer without the video (``needs_video`` False), else None."""
        return None

    @abc.abstractmethod
    def detect(self, frame: int, frame_bgr: np.ndarray | None) -> FrameDetections:
        """The detections of one frame.

        Contract: call once for every frame, in order, from frame 0 (a
        background model learns from each); ``frame_bgr`` is ``(height, width, 3)
        uint8`` matching the camera, or None for a detector that does not need the
        video.  Returns boxes in OpenCV pixel coordinates (docs/conventions.md),
        inside the image, with scores in [0, 1]; possibly none.
        """
