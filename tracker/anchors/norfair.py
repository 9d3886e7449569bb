"""Norfair (``norfair-enough`` 2.4.3, the maintained fork of tryolabs' norfair) on our detections.

Each box becomes a two-point :class:`norfair.Detection` — its corners
``[[x1, y1], [x2, y2]]``, both scored with the box's score — compared by
Norfair's ``"iou"`` distance (1 − IoU of the boxes the corners span,
continuous coordinates, so the project's convention — OpenCV pixel centres,
``x2, y2`` the far edges — goes in and comes back unchanged).  The tracks of a
frame are what ``Tracker.update`` returns (initialised objects whose hit
counter is still ≥ 0, including those coasting without a detection this
frame): the box is the object's Kalman estimate of the two corners (Norfair's
``TrackedObject.estimate``), the id Norfair's per-tracker ``id`` (from 1), the
score the mean score of its last detection.  An estimate whose corners cross
(x2 ≤ x1 or y2 ≤ y1, possible while a shrinking box coasts) is not a box and is
not reported; Norfair logs "Incorrect bounding boxes" each time it compares
one (about 1,500 times over the canonical scenarios' bench), and that one
message is filtered out of its logger (:class:`_CrossedBoxFilter`).

Parameters: Norfair's ``Tracker`` defaults, except the two it has no default
for: ``distance_function="iou"`` and ``distance_threshold=0.7``, the values of
Norfair's own box-tracking demo (demos/ultralytics/src/demo.py,
``DISTANCE_THRESHOLD_BBOX``).  ``initialization_delay`` defaults in Norfair to
``hit_counter_max // 2``; here it is that value for the default
``hit_counter_max`` (7 for 15): set both to change them.  Norfair counts in
frames and does not scale with the frame rate.  The Kalman filter is Norfair's
default (``OptimizedKalmanFilterFactory``).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..methods import Method, ParamError, register
from ..track import Track
from . import ANCHORS, import_library, library_version

__all__ = ["NorfairParams", "Norfair"]


@dataclass(frozen=True)
class NorfairParams:
    """``norfair.Tracker``'s parameters for boxes.

    Attributes
    ----------
    distance_threshold : largest 1 − IoU at which a detection can match an object
    hit_counter_max : frames an object survives without detections (its hit counter's ceiling)
    initialization_delay : hits an object needs before it is reported (< hit_counter_max)
    pointwise_hit_counter_max : the same ceiling per corner
    detection_threshold : corners scoring at most this are ignored
    past_detections_length : detections kept per object
    """

    distance_threshold: float = 0.7
    hit_counter_max: int = 15
    initialization_delay: int = 7
    pointwise_hit_counter_max: int = 4
    detection_threshold: float = 0.0
    past_detections_length: int = 4

    def __post_init__(self) -> None:
        if not (isinstance(self.distance_threshold, (int, float)) and 0 < self.distance_threshold <= 1):
            raise ValueError(f"norfair 'distance_threshold': expected a number in (0, 1], "
                             f"found {self.distance_threshold!r}")
        for name in ("hit_counter_max", "initialization_delay", "pointwise_hit_counter_max", "past_detections_length"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"norfair {name!r}: expected a whole number ≥ 0, found {v!r}")
        if not self.initialization_delay < self.hit_counter_max:
            raise ValueError(f"norfair 'initialization_delay': expected < hit_counter_max ({self.hit_counter_max}), "
                             f"found {self.initialization_delay!r}")


class _CrossedBoxFilter(logging.Filter):
    """Drops Norfair's "Incorrect bounding boxes" warning (a crossed estimate; see the module docstring)."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not record.getMessage().startswith("Incorrect bounding boxes")


_FILTER = _CrossedBoxFilter()


@register
class Norfair(Method):
    name = "norfair"
    summary = "ANCHOR Norfair (norfair-enough): Kalman-filtered box corners, IoU distance"
    Params = NorfairParams
    accepts_detections = True
    needs_detections = True

    def __init__(self, camera, fps, params=None):
        super().__init__(camera, fps, params)
        norfair = import_library(self.name)
        logger = logging.getLogger("norfair.distances")
        if _FILTER not in logger.filters:
            logger.addFilter(_FILTER)
        p = self.params
        self._Detection = norfair.Detection
        self._tracker = norfair.Tracker(distance_function="iou", distance_threshold=p.distance_threshold,
                                        hit_counter_max=p.hit_counter_max,
                                        initialization_delay=p.initialization_delay,
                                        pointwise_hit_counter_max=p.pointwise_hit_counter_max,
                                        detection_threshold=p.detection_threshold,
                                        past_detections_length=p.past_detections_length)

    def provenance(self):
        anchor = next(a for a in ANCHORS if a.name == self.name)
        return {"library": {"name": anchor.distribution, "class": "norfair.Tracker", "version": library_version(anchor),
                            "distance_function": "iou"}}

    def update(self, frame_bgr, detections=None):
        """Feed this frame's boxes (``frame_bgr`` is not used) to ``Tracker.update`` — every
        frame, with none as well, so that objects coast and age — and return its objects as
        tracks.  Contract: :meth:`Method.update`."""
        if detections is None:
            raise ParamError(f"{self.name}: tracks given detections only (--detections)")
        dets = [self._Detection(points=b.reshape(2, 2).copy(), scores=np.array([s, s]))
                for b, s in zip(detections.bbox_px, detections.score)]
        tracks = []
        for obj in self._tracker.update(detections=dets):
            (x1, y1), (x2, y2) = np.asarray(obj.estimate, dtype=np.float64)
            if not (x2 > x1 and y2 > y1 and np.isfinite([x1, y1, x2, y2]).all()):
                continue
            last = obj.last_detection
            score = float(np.mean(last.scores)) if last is not None and last.scores is not None else 1.0
            tracks.append(Track(id=int(obj.id), bbox=(float(x1), float(y1), float(x2), float(y2)),
                                score=float(np.clip(score, 0.0, 1.0))))
        return tracks
