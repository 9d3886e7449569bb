"""SORT, ByteTrack and OC-SORT from roboflow's ``trackers`` (2.6.1) on our detections.

The three share one interface: ``tracker.update(sv.Detections) → sv.Detections``
holding this frame's detections with a ``tracker_id`` each (−1: not (yet) a
confirmed track).  The adapter hands each frame's boxes over as they are —
the library treats ``x1, y1, x2, y2`` as continuous coordinates (its IoU is
(x2 − x1)(y2 − y1), no "+1" pixel), so the project's convention (OpenCV pixel
centres, ``x2, y2`` the far edges) goes in and comes back unchanged — and
writes the detections that got a non-negative ``tracker_id`` as the frame's
tracks: the box is the associated detection's (the libraries' own output; not
the Kalman state), the id ``tracker_id + 1`` (ours start at 1), the score the
detection's.  A track not matched in a frame is not reported in it (the
libraries' ``update`` return value; they keep it alive for ``lost_track_buffer``).

Parameters: the libraries' defaults of 2.6.1, one field each
(``tests/tracker/test_anchors.py`` checks them against the installed
library's signature); ``frame_rate`` is the video's (the library scales
``lost_track_buffer``, given in 30 fps frames, by it); the Kalman state is the
library's default (``XYXYStateEstimator`` for SORT and ByteTrack,
``XCYCSRStateEstimator`` for OC-SORT).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..methods import Method, ParamError, register
from ..track import Track
from . import ANCHORS, import_library, library_version

_ANCHOR = {a.name: a for a in ANCHORS}

__all__ = ["SortParams", "ByteTrackParams", "OCSortParams", "Sort", "ByteTrack", "OCSort"]


def _check(name: str, params: Any, probabilities: tuple[str, ...], counts: tuple[str, ...]) -> None:
    for f in probabilities:
        v = getattr(params, f)
        if not (isinstance(v, (int, float)) and 0 <= v <= 1):
            raise ValueError(f"{name} {f!r}: expected a number in [0, 1], found {v!r}")
    for f in counts:
        v = getattr(params, f)
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise ValueError(f"{name} {f!r}: expected a whole number ≥ 0, found {v!r}")


@dataclass(frozen=True)
class SortParams:
    """``trackers.SORTTracker``'s parameters (its defaults).

    Attributes
    ----------
    lost_track_buffer : frames (at 30 fps; scaled by the video's rate) a lost track is kept
    track_activation_threshold : a detection scoring at least this starts a track
    minimum_consecutive_frames : matched frames before a track is confirmed (reported)
    minimum_iou_threshold : least IoU of a predicted box and a detection to associate them
    """

    lost_track_buffer: int = 30
    track_activation_threshold: float = 0.25
    minimum_consecutive_frames: int = 3
    minimum_iou_threshold: float = 0.3

    def __post_init__(self) -> None:
        _check("sort", self, ("track_activation_threshold", "minimum_iou_threshold"),
               ("lost_track_buffer", "minimum_consecutive_frames"))


@dataclass(frozen=True)
class ByteTrackParams:
    """``trackers.ByteTrackTracker``'s parameters (its defaults).

    Attributes
    ----------
    lost_track_buffer : frames (at 30 fps; scaled by the video's rate) a lost track is kept
    track_activation_threshold : a detection scoring at least this starts a track
    minimum_consecutive_frames : consecutive matched frames before a track is confirmed
    minimum_iou_threshold : least IoU to associate
    high_conf_det_threshold : detections scoring at least this enter the first association stage,
        the others only the second (ours score 1 — mog2, oracle — so all are "high")
    """

    lost_track_buffer: int = 30
    track_activation_threshold: float = 0.7
    minimum_consecutive_frames: int = 2
    minimum_iou_threshold: float = 0.1
    high_conf_det_threshold: float = 0.6

    def __post_init__(self) -> None:
        _check("bytetrack", self, ("track_activation_threshold", "minimum_iou_threshold", "high_conf_det_threshold"),
               ("lost_track_buffer", "minimum_consecutive_frames"))


@dataclass(frozen=True)
class OCSortParams:
    """``trackers.OCSORTTracker``'s parameters (its defaults).

    Attributes
    ----------
    lost_track_buffer : frames (at 30 fps; scaled by the video's rate) a lost track is kept
    minimum_consecutive_frames : matched frames before a track is confirmed
    minimum_iou_threshold : least IoU to associate
    direction_consistency_weight : weight of the observation-centric momentum (direction) term
    high_conf_det_threshold : detections scoring below this are not associated
    delta_t : frames back for the velocity direction
    """

    lost_track_buffer: int = 30
    minimum_consecutive_frames: int = 3
    minimum_iou_threshold: float = 0.3
    direction_consistency_weight: float = 0.2
    high_conf_det_threshold: float = 0.6
    delta_t: int = 3

    def __post_init__(self) -> None:
        _check("ocsort", self, ("minimum_iou_threshold", "high_conf_det_threshold"),
               ("lost_track_buffer", "minimum_consecutive_frames", "delta_t"))
        if not self.delta_t >= 1:
            raise ValueError(f"ocsort 'delta_t': expected ≥ 1, found {self.delta_t!r}")


class _RoboflowTracker(Method):
    """A ``trackers`` tracker on given detections (see the module docstring)."""

    accepts_detections = True
    needs_detections = True
    library_class: ClassVar[str]

    def __init__(self, camera, fps, params=None):
        super().__init__(camera, fps, params)
        trackers = import_library(self.name)
        import supervision

        self._sv = supervision
        self._tracker = getattr(trackers, self.library_class)(frame_rate=self.fps, **dataclasses.asdict(self.params))

    def provenance(self):
        return {"library": {"name": "trackers", "class": self.library_class,
                            "version": library_version(_ANCHOR[self.name])}}

    def update(self, frame_bgr, detections=None):
        """Associate this frame's detections (``frame_bgr`` is not used); the detections that
        belong to a confirmed track, as tracks.  Contract: :meth:`Method.update`; the
        library's ``update`` is called for every frame, with no boxes as well."""
        if detections is None:
            raise ParamError(f"{self.name}: tracks given detections only (--detections)")
        dets = self._sv.Detections(xyxy=np.array(detections.bbox_px, dtype=np.float64).reshape(-1, 4),
                                   confidence=np.array(detections.score, dtype=np.float64),
                                   class_id=np.zeros(len(detections), dtype=int))
        out = self._tracker.update(dets)
        ids = np.asarray(out.tracker_id, dtype=int).reshape(-1)
        score = out.confidence if out.confidence is not None else np.ones(len(ids))
        return [Track(id=int(ids[i]) + 1, bbox=tuple(float(v) for v in out.xyxy[i]),
                      score=float(np.clip(score[i], 0.0, 1.0)))
                for i in np.nonzero(ids >= 0)[0]]


@register
class Sort(_RoboflowTracker):
    name = "sort"
    summary = "ANCHOR SORT (roboflow trackers): Kalman boxes + Hungarian IoU matching"
    Params = SortParams
    library_class = "SORTTracker"


@register
class ByteTrack(_RoboflowTracker):
    name = "bytetrack"
    summary = "ANCHOR ByteTrack (roboflow trackers): two-stage matching, high- then low-score boxes"
    Params = ByteTrackParams
    library_class = "ByteTrackTracker"


@register
class OCSort(_RoboflowTracker):
    name = "ocsort"
    summary = "ANCHOR OC-SORT (roboflow trackers): observation-centric momentum and recovery"
    Params = OCSortParams
    library_class = "OCSORTTracker"
