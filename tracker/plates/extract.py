"""Which frames a vehicle's plate is taken from, and the plates cut from the video.

Two sources of plate corners per (vehicle, frame):

* ground truth (``plate_corners_image`` of ground_truth.jsonl) — an evaluation
  mode: the descriptor alone, exact corners;
* a 3-D method's tracks (``pose`` + ``shape`` per track and frame, tracks.jsonl):
  the model's plate (:func:`~tracker.plates.localise.plate_view`) refined in the
  image — the whole pipeline.

A plate is *well visible* in a frame when it faces the camera, lies inside the
image with ``border_px`` to spare, is wholly unoccluded (ground truth: its
``visible_fraction`` ≥ 0.99; tracks: the track's ``occlusion`` is not partial or
total where the method says) and its long edge is at least ``min_plate_px``.
The two views of Table I are the first well-visible frame f₁ and the
well-visible frame nearest to f₁ + ``gap_frames`` (not after it), so the second
view is ``gap_frames`` later where the plate stays in view that long.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from synth.camera import Camera
from ..io import Sequence, TrackFrame
from .localise import SEARCH_FRACTION, PlateCanvas, plate_length_px, plate_sharpness, plate_view, locate_plate, to_grey, warp_plate

__all__ = ["ViewRule", "PlateSighting", "Plate", "gt_sightings", "track_sightings", "choose_views", "cut_plates"]


@dataclass(frozen=True)
class ViewRule:
    """When a plate counts as well visible and how far apart the two views are."""

    min_plate_px: float = 60.0
    gap_frames: int = 20
    border_px: float = 4.0

    def __post_init__(self) -> None:
        if not self.min_plate_px > 0:
            raise ValueError(f"min_plate_px: expected > 0, found {self.min_plate_px!r}")
        if not (isinstance(self.gap_frames, int) and self.gap_frames >= 1):
            raise ValueError(f"gap_frames: expected a whole number ≥ 1, found {self.gap_frames!r}")


@dataclass(frozen=True)
class PlateSighting:
    """Corners of one vehicle's plate in one frame (image px, TL TR BR BL); ``refine``: move
    them onto the image's plate edges before warping (the tracker's model corners)."""

    key: int
    frame: int
    corners_px: np.ndarray
    refine: bool

    @property
    def length_px(self) -> float:
        return plate_length_px(self.corners_px)


@dataclass(frozen=True, eq=False)
class Plate:
    """A view-normalised plate cut from the video: ``canvas`` (rows, cols) float grey in [0, 1]."""

    sighting: PlateSighting
    corners_px: np.ndarray
    canvas: np.ndarray
    sharpness: float


def _inside(c: np.ndarray, camera: Camera, border: float) -> bool:
    return bool(np.all(c >= border) and np.all(c[:, 0] <= camera.width - 1 - border)
                and np.all(c[:, 1] <= camera.height - 1 - border))


def gt_sightings(gt_lines: Iterable[Mapping], camera: Camera, rule: ViewRule) -> dict[int, list[PlateSighting]]:
    """Well-visible plates of every ground-truth vehicle, from ground_truth.jsonl's objects."""
    out: dict[int, list[PlateSighting]] = {}
    for obj in gt_lines:
        for v in obj["vehicles"]:
            for side in ("front", "rear"):
                p = (v.get("plate_corners_image") or {}).get(side) or {}
                c = p.get("corners")
                if c is None or p.get("visible_fraction", 0) < 0.99 or any(x is None for x in c):
                    continue
                c = np.asarray(c, dtype=np.float64)
                if _inside(c, camera, rule.border_px) and plate_length_px(c) >= rule.min_plate_px:
                    out.setdefault(int(v["id"]), []).append(PlateSighting(int(v["id"]), int(obj["frame"]), c, False))
    return out


def track_sightings(frames: Iterable[TrackFrame], camera: Camera, rule: ViewRule,
                    ids: Iterable[int] | None = None) -> dict[int, list[PlateSighting]]:
    """Well-visible model plates of every 3-D track (tracks with ``pose`` and ``shape``)."""
    wanted = None if ids is None else set(ids)
    out: dict[int, list[PlateSighting]] = {}
    for tf in frames:
        for t in tf.tracks:
            if t.pose is None or t.shape is None or (wanted is not None and t.id not in wanted):
                continue
            if t.occlusion in ("partial", "total"):
                continue
            view = plate_view(camera, t.shape, t.pose)
            if view is None or not _inside(view.corners_px, camera, rule.border_px):
                continue
            if view.length_px >= rule.min_plate_px:
                out.setdefault(t.id, []).append(PlateSighting(t.id, tf.frame, view.corners_px, True))
    return out


def choose_views(sightings: Mapping[int, list[PlateSighting]], rule: ViewRule) -> dict[int, tuple[PlateSighting, ...]]:
    """(first, second) sighting per key: f₁ the first well-visible frame, f₂ the one nearest to
    f₁ + gap (at most that); keys seen in one frame only are left out."""
    out = {}
    for key, seen in sorted(sightings.items()):
        seen = sorted(seen, key=lambda s: s.frame)
        first = seen[0]
        later = [s for s in seen if first.frame < s.frame <= first.frame + rule.gap_frames]
        if later:
            out[key] = (first, later[-1])
    return out


def cut_plates(run_dir: str | Path, wanted: Iterable[PlateSighting],
               canvas: PlateCanvas = PlateCanvas()) -> dict[tuple[int, int], Plate]:
    """Warp every wanted sighting's plate out of the run's video: ``{(key, frame): Plate}``."""
    by_frame: dict[int, list[PlateSighting]] = {}
    for s in wanted:
        by_frame.setdefault(s.frame, []).append(s)
    out = {}
    if not by_frame:
        return out
    last = max(by_frame)
    for k, frame in Sequence(run_dir):
        if k in by_frame:
            grey = to_grey(frame)
            for s in by_frame[k]:
                c = s.corners_px
                if s.refine:  # search ±25 % of the plate's length (at least 3 px) around the model's plate
                    c = locate_plate(grey, c, search_px=float(max(3.0, SEARCH_FRACTION * s.length_px)))
                plate = warp_plate(grey, c, canvas)
                out[(s.key, s.frame)] = Plate(s, c, plate, plate_sharpness(plate, canvas))
        if k >= last:
            break
    return out
