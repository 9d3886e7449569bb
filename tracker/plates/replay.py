"""Replay the re-identification on a run: the matcher driven as a 3-D tracker would drive it.

An evaluation harness for :class:`~tracker.plates.reid.ReidMatcher` until
kcmk3d drives it itself.  Input: a run directory (video, camera) and 3-D tracks
(pose + shape per track and frame, e.g. :mod:`~tracker.plates.gtnoise`'s) in
which a track id that vanishes and comes back is the *same* vehicle.  The
harness hides those ids from the matcher: a track that vanishes is *lost*
(:meth:`ReidMatcher.lost` with its signature: last pose, speed, shape, mean
colour and the best plate of its last ``plate_memory`` frames); a track that
appears (first time or again) is a *candidate* with a fresh id, matched every
frame until the matcher accepts it, defers no more, or finds nothing.  The
result says, per appearance, which earlier id it got back and whether that was
right (the tracks' own ids are the truth here).

Signatures come from the video and the model only: the colour is the mean of
the pixels inside the projected model's hull; the plate is the model's plate,
located in the image (:func:`~tracker.plates.localise.locate_plate`) when it is
wholly in view, faces the camera and the track is not partly occluded.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from synth.camera import Camera
from synth.vehicle import vertices_world

from ..io import Sequence, read_tracks
from ..track import Track
from .localise import SEARCH_FRACTION, PlateCanvas, locate_plate, plate_sharpness, plate_view, to_grey, warp_plate
from .reid import ReidMatcher, ReidParams, Signature

__all__ = ["ReplayResult", "replay_reid", "signature_of"]


@dataclass
class ReplayResult:
    """``appearances``: one dict per candidate (track, frame, outcome, restored id, right);
    ``records``: the reid records (ReidDecision.to_json_dict) of every accept."""

    appearances: list[dict] = field(default_factory=list)
    records: list[dict] = field(default_factory=list)

    @property
    def wrong(self) -> list[dict]:
        """Appearances that took an id first given to another vehicle."""
        return [a for a in self.appearances if not a["right"]]

    def reidentified(self, track_id: int) -> bool:
        """Did a later appearance of ``track_id`` get its earlier id back?"""
        return any(a["track"] == track_id and a["restored"] is not None and a["right"] for a in self.appearances)


def _colour(frame_bgr: np.ndarray, camera: Camera, track: Track) -> np.ndarray | None:
    uv, _ = camera.project(vertices_world(track.shape, track.pose))
    mask = np.zeros(frame_bgr.shape[:2], np.uint8)
    if np.all(np.isfinite(uv)):
        cv2.fillConvexPoly(mask, cv2.convexHull(np.round(uv).astype(np.int32)), 1)
    if not mask.any() or track.occlusion not in (None, "normal"):
        return None  # no unoccluded view: the colour is unknown
    # the median of the silhouette's pixels (robust to the windows and the road at its edges), BGR → RGB
    return np.median(frame_bgr[mask.astype(bool)], axis=0)[::-1] / 255.0


def signature_of(track: Track, frame_bgr, grey, camera: Camera, frame: int, time_s: float, velocity_mps,
                 canvas: PlateCanvas, min_plate_px: float) -> Signature:
    """The signature of a 3-D track in one frame (plate only where it is well visible)."""
    plate, length, sharp = None, 0.0, 0.0
    view = plate_view(camera, track.shape, track.pose)
    if view is not None and view.in_image and view.length_px >= min_plate_px and track.occlusion in (None, "normal"):
        corners = locate_plate(grey, view.corners_px, search_px=max(3.0, SEARCH_FRACTION * view.length_px))
        plate, length = warp_plate(grey, corners, canvas), view.length_px
        sharp = plate_sharpness(plate, canvas)
    return Signature(track.id, frame, time_s, track.shape.as_array(), np.array([track.pose.x, track.pose.y]),
                     np.asarray(velocity_mps, dtype=float), _colour(frame_bgr, camera, track), plate, length, sharp)


def _with(sig: Signature, **kw) -> Signature:
    fields = ("track_id", "frame", "time_s", "shape", "position_xy_m", "velocity_mps", "colour_rgb", "plate",
              "plate_length_px", "plate_sharpness")
    return Signature(**{f: kw.get(f, getattr(sig, f)) for f in fields})


def replay_reid(run_dir: str | Path, tracks_dir: str | Path, params: ReidParams = ReidParams(),
                plate_memory: int = 60, velocity_frames: int = 10) -> ReplayResult:
    """Drive a matcher over the run (module docstring)."""
    seq = Sequence(run_dir)
    frames = read_tracks(tracks_dir)
    matcher, out = ReidMatcher(params), ReplayResult()
    last: dict[int, tuple[Signature, Track]] = {}  # track id → its latest signature and track
    best_plate: dict[int, Signature] = {}  # track id → its largest plate since it appeared
    clear: dict[int, Signature] = {}  # track id → its latest unoccluded signature (for the colour)
    out_id: dict[int, int] = {}  # track id → the id the tracker shows (decided)
    pending: dict[int, int] = {}  # track id → candidate id (undecided)
    first_owner: dict[int, int] = {}  # shown id → the track that first had it (the truth)
    history: dict[int, list[tuple[int, float, float]]] = {}  # track id → recent (frame, x, y)
    next_id = 1000
    for (k, frame_bgr), tf in zip(seq, frames):
        grey = to_grey(frame_bgr)
        now = {tr.id: tr for tr in tf.tracks if tr.pose is not None and tr.shape is not None}
        for tid in [i for i in last if i not in now]:  # vanished: lost to the matcher
            sig, _ = last.pop(tid)
            history.pop(tid, None)
            if tid in pending:  # never decided: a new vehicle after all
                out_id[tid] = pending.pop(tid)
                first_owner.setdefault(out_id[tid], tid)
            bp = best_plate.pop(tid, None)
            clear_sig = clear.pop(tid, None)
            if bp is not None and k - bp.frame <= plate_memory:  # its best plate and the colour of that view
                sig = _with(sig, plate=bp.plate, plate_length_px=bp.plate_length_px,
                            plate_sharpness=bp.plate_sharpness, colour_rgb=bp.colour_rgb)
            elif clear_sig is not None:
                sig = _with(sig, colour_rgb=clear_sig.colour_rgb)
            matcher.lost(_with(sig, track_id=out_id[tid]))
        for tid, tr in now.items():
            prev = last.get(tid)
            if prev is None:  # an appearance: a candidate with a fresh id
                pending[tid], next_id = next_id, next_id + 1
            hist = history.setdefault(tid, [])
            hist.append((k, tr.pose.x, tr.pose.y))
            del hist[:-velocity_frames]
            # v = (x_k − x_{k−n}) fps / n over the last n frames (a tracker's filter would smooth as much)
            n = hist[-1][0] - hist[0][0]
            v = ((hist[-1][1] - hist[0][1]) * seq.fps / n, (hist[-1][2] - hist[0][2]) * seq.fps / n) if n else (0, 0)
            sig = signature_of(tr, frame_bgr, grey, seq.camera, k, k / seq.fps, v, params.plate.canvas,
                               params.min_plate_px)
            sig = _with(sig, track_id=pending.get(tid, out_id.get(tid)))
            last[tid] = (sig, tr)
            if tr.occlusion in (None, "normal"):
                clear[tid] = sig
            if sig.plate is not None and (tid not in best_plate or sig.plate_length_px >= best_plate[tid].plate_length_px):
                best_plate[tid] = sig
            if tid not in pending:
                continue
            d = matcher.match(sig)
            if d is not None and d.outcome == "defer":
                continue
            cand = pending.pop(tid)
            restored = d.track_id if d is not None and d.outcome == "accept" else None
            out_id[tid] = restored if restored is not None else cand
            first_owner.setdefault(out_id[tid], tid)
            out.appearances.append({"track": tid, "frame": k, "candidate": cand, "restored": restored,
                                    "right": restored is None or first_owner[restored] == tid})
            if d is not None:
                out.records.append(d.to_json_dict())
    return out
