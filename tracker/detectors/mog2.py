"""``mog2``: the background-subtraction blob detector of :mod:`tracker.detect` on its own.

The same detector kalman2d and klt run inside, with its parameters
(``DetectorParams``: ``method`` mog2 or knn, thresholds, morphology), but
without a tracker behind it: no *selective update* (a tracker's slow confirmed
vehicles are not kept out of the background model) and no sparing of tracked
boxes in ghost healing, so a stopped vehicle fades into the background sooner
than inside kalman2d.  Blobs have no confidence: every score is 1.
"""
from __future__ import annotations

import numpy as np

from synth.camera import Camera

from ..boxes import px_box_from_index
from ..detect import BlobDetector, DetectorParams
from ..detections import FrameDetections
from . import register
from .base import Detector

__all__ = ["MOG2Detector"]


class MOG2Detector(Detector):
    name = "mog2"
    summary = "background subtraction (OpenCV MOG2) → morphology sized by the camera → blobs (the methods' own detector)"
    Params = DetectorParams

    def __init__(self, camera: Camera, fps: float, params: DetectorParams | None = None, run_dir=None):
        super().__init__(camera, fps, params, run_dir)
        self._blobs = BlobDetector(camera, self.params, self.fps)

    def detect(self, frame: int, frame_bgr: np.ndarray | None) -> FrameDetections:
        """See :meth:`Detector.detect` (every frame, in order: the background model learns from each)."""
        det = self._blobs(frame_bgr)
        # blob boxes count pixel indices (x2, y2 exclusive); detections use OpenCV pixel
        # coordinates:  b_px = b_index − ½
        return FrameDetections(frame, px_box_from_index(det.bbox_px), np.ones(len(det)))


register(MOG2Detector)
