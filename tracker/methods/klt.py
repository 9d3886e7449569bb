"""``klt``: pyramidal Lucas–Kanade feature tracking, features grouped into
vehicles by the foreground blobs.

Per frame (the numbers are :meth:`KLT.update`'s steps):

1. detect blobs (:mod:`tracker.detect`) — or take the given detections' boxes
   as the blobs, each box's pixels its mask (``tracker run --detections``);
2. track every feature point with ``cv2.calcOpticalFlowPyrLK`` forward and back
   (a point survives if the forward–backward error is under ``fb_max_px``);
   a point off the foreground for more than ``off_fg_frames`` frames is dropped;
3. each track's image motion is the median displacement of its points (points
   moving unlike it are dropped); its predicted box is its box moved by it;
4. a blob is *owned* by the tracks holding enough of their points in it (a
   confirmed track whose points own none claims the blobs its predicted box
   lies in);
5. a blob owned by one track gives it its box (several such blobs: their
   union); a blob owned by two or more tracks is a merged blob: each owner
   keeps its own box, moved by its points' median flow and pushed inside the
   blob — the points, not the blob, keep touching vehicles apart;
6. unowned blobs are re-acquired by coasting tracks (box IoU, Hungarian);
7. life-cycle as in :mod:`tracker.association` (confirmation needs motion from
   the birth); a slow confirmed track that lost its blob is held in place
   (:class:`tracker.tracktable.HoldPolicy`);
8. the blobs left are born as tentative tracks;
9. every ``reseed_every`` frames (and at birth and re-acquisition) new
   Shi–Tomasi corners (``cv2.goodFeaturesToTrack``) are seeded inside each
   singly-owned blob;
10. deletion as in :mod:`tracker.association`, or on leaving the image.

The tracks are a :class:`tracker.tracktable.BoxTrackTable`; the feature points
(:class:`_Points`) name their track by its ``key``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from synth.camera import Camera

from ..association import LifeCycleParams, assign
from ..boxes import box_centre, box_iou, box_overlap_fraction, box_union, clip_boxes, foot_of_box, \
    px_box_from_index, push_inside
from ..detect import BlobDetector, Detections, DetectorParams
from ..detections import FrameDetections, boxes_to_blobs
from ..ground import GroundPlane
from ..registration import FrameRegistration, RegistrationParams
from ..track import Track
from ..tracktable import BoxTrackTable, HoldPolicy
from . import register
from .base import Method

__all__ = ["KLT", "KLTParams"]


@dataclass(frozen=True)
class KLTParams:
    """Parameters of ``klt``.

    Attributes
    ----------
    detector, life : blob detection and life-cycle parameters
    registration : frame-to-frame registration (:mod:`tracker.registration`; default ``auto``:
        a still camera is found in the first frames and nothing changes; a moving camera's blobs
        come from three-frame change detection on registered frames instead of background
        subtraction, :class:`tracker.methods.features.change.ChangeDetector`)
    win_px : Lucas–Kanade window (square, pixels)
    max_level : pyramid levels above the base
    fb_max_px : largest forward–backward error of a surviving point
    max_points : feature points per track
    min_points : points a track needs in a blob to own it
    min_flow_points : points a track needs for its median flow to set its motion (else it keeps its motion)
    outlier_px : a point whose motion differs from its track's median by more than this (or half
        the median's length) is dropped
    own_fraction : … or this fraction of its points on the foreground, whichever is larger
    min_distance_px, quality : Shi–Tomasi spacing and quality level
    reseed_every : frames between re-seeding features
    off_fg_frames : a point may be off the foreground this many frames in a row
    reacquire_iou : IoU of a coasting track's predicted box with a blob to re-acquire it
    claim_overlap : a confirmed track without points in any blob claims a blob holding this
        fraction of its predicted box
    output_coast : confirmed tracks are reported for up to this many frames without a blob
    min_confirm_motion_px : a tentative track is confirmed only once its box centre has moved this
        far from where it was born (ghosts of vehicles in the first frame never move)
    stopped_px_per_frame, stopped_hold_s : a confirmed track moving slower than this that loses its
        blob is a stopped vehicle absorbed by the background: held in place and reported for up
        to ``stopped_hold_s``
    """

    detector: DetectorParams = field(default_factory=DetectorParams)
    life: LifeCycleParams = field(default_factory=LifeCycleParams)
    registration: RegistrationParams = field(default_factory=RegistrationParams)
    win_px: int = 15
    max_level: int = 3
    fb_max_px: float = 1.0
    max_points: int = 40
    min_points: int = 3
    min_flow_points: int = 5
    outlier_px: float = 2.0
    own_fraction: float = 0.2
    min_distance_px: int = 3
    quality: float = 0.01
    reseed_every: int = 5
    off_fg_frames: int = 2
    reacquire_iou: float = 0.2
    claim_overlap: float = 0.5
    output_coast: int = 2
    min_confirm_motion_px: float = 3.0
    stopped_px_per_frame: float = 0.3
    stopped_hold_s: float = 20.0

    def __post_init__(self) -> None:
        if int(self.win_px) < 3:  # OpenCV's calcOpticalFlowPyrLK needs a window over 2 px
            raise ValueError(f"klt 'win_px': expected ≥ 3 (the Lucas–Kanade window), found {self.win_px!r}")
        if int(self.max_level) < 0:
            raise ValueError(f"klt 'max_level': expected ≥ 0 (pyramid levels above the base), found {self.max_level!r}")
        for name in ("max_points", "min_points", "min_flow_points", "min_distance_px", "reseed_every"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"klt {name!r}: expected ≥ 1, found {getattr(self, name)!r}")
        for name in ("fb_max_px", "quality", "own_fraction", "reacquire_iou", "claim_overlap", "outlier_px"):
            if not float(getattr(self, name)) > 0:
                raise ValueError(f"klt {name!r}: expected > 0, found {getattr(self, name)!r}")


class _Points:
    """The feature points of all tracks, struct of arrays: row j is point j.

    Attributes
    ----------
    xy : (N, 2) float32 px;  owner : (N,) int64, the ``key`` of the track the point belongs to
    off : (N,) int64 frames in a row off the foreground
    disp : (N, 2) float64 this frame's displacement (NaN: lost, or seeded this frame)
    label : (N,) int32 this frame's blob label under the point (0: background)
    """

    def __init__(self) -> None:
        self.xy = np.zeros((0, 2), np.float32)
        self.owner = np.zeros(0, np.int64)
        self.off = np.zeros(0, np.int64)
        self.disp = np.zeros((0, 2))
        self.label = np.zeros(0, np.int32)

    def __len__(self) -> int:
        return len(self.owner)

    def keep(self, mask: np.ndarray) -> None:
        """Keep only the points where ``mask`` (N,) is true."""
        if mask.all():
            return
        self.xy, self.owner, self.off = self.xy[mask], self.owner[mask], self.off[mask]
        self.disp, self.label = self.disp[mask], self.label[mask]

    def add(self, xy: np.ndarray, key: int) -> None:
        """Append points ``xy`` (M, 2) of track ``key``."""
        n = len(xy)
        self.xy = np.vstack([self.xy, xy.astype(np.float32)])
        self.owner = np.concatenate([self.owner, np.full(n, key)])
        self.off = np.concatenate([self.off, np.zeros(n, np.int64)])
        self.disp = np.concatenate([self.disp, np.full((n, 2), np.nan)])
        self.label = np.concatenate([self.label, np.zeros(n, np.int32)])


class KLT(Method):
    name = "klt"
    summary = "pyramidal Lucas–Kanade feature points (Shi–Tomasi), grouped into vehicles by foreground blobs"
    Params = KLTParams
    accepts_detections = True

    def __init__(self, camera: Camera, fps: float, params: KLTParams | None = None):
        super().__init__(camera, fps, params)
        P = self.params
        self.detector = BlobDetector(camera, P.detector, self.fps)  # unused with given detections
        from .features.change import ChangeDetector

        self.registration = FrameRegistration(P.registration, camera.width, camera.height)
        self._change = ChangeDetector(camera)  # a moving camera's blobs
        self._ground = GroundPlane(camera)
        self.tracks = BoxTrackTable(P.life, HoldPolicy.from_seconds(P.stopped_px_per_frame, P.stopped_hold_s, self.fps))
        self.points = _Points()
        self._prev: np.ndarray | None = None
        self._frame = 0

    # -- the loop -------------------------------------------------------------------
    def update(self, frame_bgr: np.ndarray, detections: FrameDetections | None = None) -> list[Track]:
        """See :meth:`Method.update`: call every frame; returns this frame's confirmed tracks.
        With ``detections`` (given for every frame) their boxes replace the blobs: a box's
        pixels are its blob (points are seeded in it, owned by it, dropped off every box).

        The steps (the module's docstring says why):

        1. detect the blobs (or take the given boxes);
        2. track the points into this frame; drop the lost and those long off the foreground;
        3. each track's motion: its points' median flow; its predicted box;
        4. which tracks own which blobs;
        5. owned blobs give their owners' boxes;
        6. coasting tracks re-acquire unowned blobs;
        7. life-cycle: hit, hold or miss every track;
        8. birth tentative tracks from the blobs left;
        9. every ``reseed_every`` frames, re-seed the points of singly-owned blobs;
        10. delete the dead and those gone out of the image.
        """
        grey = cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2GRAY)
        det = self._detect(frame_bgr, grey, detections)  # 1
        self._track_points(grey, det)  # 2
        pred = self._motion()  # 3
        owns = self._ownership(det, pred)  # 4
        hit = self._take_owned_blobs(det, owns, pred)  # 5
        free_b = self._reacquire(grey, det, owns, pred, hit)  # 6
        self._life_cycle(hit, pred)  # 7
        self._births(grey, det, free_b)  # 8
        self._reseed(grey, det, owns, hit)  # 9
        self._deaths()  # 10
        self._prev = grey
        self._frame += 1
        return self._output()

    def _detect(self, frame_bgr: np.ndarray, grey: np.ndarray, detections: FrameDetections | None) -> Detections:
        """Step 1: the given boxes; or this frame's blobs — background subtraction for a still
        camera, change detection on registered frames once registration finds it moving."""
        if detections is not None:
            return boxes_to_blobs(detections, self.camera, self._ground)
        if self.registration.active:
            H = self.registration.update(grey)
            moving = self._change(grey, H)
            if self.registration.moving:
                return moving
        return self.detector(frame_bgr)

    def feature_points_px(self) -> np.ndarray:
        """(N, 2) float32: this frame's feature points (x, y), every track's."""
        return self.points.xy.copy()

    def _track_points(self, grey: np.ndarray, det: Detections) -> None:
        """Step 2: flow every point into ``grey``; keep those found, noting the blob under each;
        drop those off the foreground for more than ``off_fg_frames`` frames in a row."""
        pts = self.points
        pts.disp = self._flow(grey)
        pts.keep(~np.isnan(pts.disp[:, 0]))
        H, W = grey.shape
        # blob label under each point; drop points that stay off the foreground
        ij = np.clip(np.round(pts.xy).astype(int), 0, [W - 1, H - 1])
        pts.label = det.labels[ij[:, 1], ij[:, 0]] if len(pts) else np.zeros(0, np.int32)
        pts.off = np.where(pts.label > 0, 0, pts.off + 1)
        pts.keep(pts.off <= self.params.off_fg_frames)

    def _motion(self) -> np.ndarray:
        """Step 3: a track with ``min_flow_points`` points moves by their median displacement
        (else it keeps its motion); points moving unlike their track slide along an occluding
        edge and are dropped.  Returns the predicted boxes (T, 4)."""
        P, tr, pts = self.params, self.tracks, self.points
        outlier = np.zeros(len(pts), dtype=bool)
        for r, key in enumerate(tr.key.tolist()):
            sel = np.nonzero(pts.owner == key)[0]
            if sel.size >= P.min_flow_points:
                med = np.median(pts.disp[sel], axis=0)
                dev = np.linalg.norm(pts.disp[sel] - med, axis=1)
                outlier[sel[dev > max(P.outlier_px, 0.5 * float(np.linalg.norm(med)))]] = True
                tr.vel_px[r] = med
        pts.keep(~outlier)
        return tr.predicted_boxes()

    def _ownership(self, det: Detections, pred: np.ndarray) -> np.ndarray:
        """Step 4: (T, B) bool — a track owns a blob holding ``min_points`` of its points (and
        ``own_fraction`` of those on the foreground); a confirmed track whose points own no blob
        claims the blobs its predicted box lies in (points are lost behind occluders; the blob
        may be shared with a neighbour)."""
        P, tr, pts = self.params, self.tracks, self.points
        n_blob = len(det)
        counts = np.zeros((len(tr), n_blob + 1), np.int64)  # (tracks × blobs) point counts
        if len(pts) and len(tr):
            np.add.at(counts, (tr.rows_of(pts.owner), pts.label), 1)
        on_fg = counts[:, 1:].sum(axis=1)
        need = np.maximum(P.min_points, np.ceil(P.own_fraction * on_fg))
        owns = counts[:, 1:] >= need[:, None]
        idle = np.nonzero(~owns.any(axis=1) & tr.confirmed)[0]
        if idle.size and n_blob:
            owns[idle] = box_overlap_fraction(pred[idle], det.bbox_px) >= P.claim_overlap
        return owns

    def _take_owned_blobs(self, det: Detections, owns: np.ndarray, pred: np.ndarray) -> np.ndarray:
        """Step 5: each track owning blobs takes its box from them — a merged blob (owned by
        others too): its own predicted box pushed inside it; else the union of its blobs (and,
        without points to measure the motion, the box's own motion).  Returns (T,) bool: hit."""
        P, tr = self.params, self.tracks
        n_owners = owns.sum(axis=0)
        hit = np.zeros(len(tr), dtype=bool)
        for r in np.nonzero(owns.any(axis=1))[0].tolist():
            blobs = np.nonzero(owns[r])[0]
            shared = blobs[n_owners[blobs] >= 2]
            if shared.size:  # merged blob: own flow (or constant motion), kept inside the blob
                new = push_inside(pred[r], det.bbox_px[shared[0]])[0]
            else:
                new = box_union(det.bbox_px[blobs])
                if np.count_nonzero(self.points.owner == tr.key[r]) < P.min_flow_points:
                    # no flow to measure the motion: the box's own, v = ½ v + ½ Δcentre
                    tr.vel_px[r] = 0.5 * tr.vel_px[r] + 0.5 * (box_centre(new) - box_centre(tr.box[r]))
            tr.box[r] = new
            hit[r] = True
        return hit

    def _reacquire(self, grey: np.ndarray, det: Detections, owns: np.ndarray, pred: np.ndarray,
                   hit: np.ndarray) -> list[int]:
        """Step 6: tracks without a blob re-acquire unowned blobs (IoU of the predicted box,
        Hungarian) and are re-seeded there; marks them in ``hit``.  Returns the blobs left."""
        free_b = np.nonzero(owns.sum(axis=0) == 0)[0].tolist()
        free_t = np.nonzero(~hit)[0]
        if not (free_b and free_t.size):
            return free_b
        iou = box_iou(pred[free_t], det.bbox_px[free_b])
        m, _, _ = assign(1.0 - iou, 1.0 - self.params.reacquire_iou)
        for a, b in m:
            r, blob = int(free_t[a]), free_b[b]
            self.tracks.box[r] = det.bbox_px[blob]
            hit[r] = True
            self._seed(grey, det, blob, int(self.tracks.key[r]))
        taken = {free_b[b] for _, b in m}
        return [b for b in free_b if b not in taken]

    def _life_cycle(self, hit: np.ndarray, pred: np.ndarray) -> None:
        """Step 7: hit tracks are confirmed once their box centre has moved from their birth;
        the others are held (stopped vehicles, kept where they are) or miss (moved to their
        predicted box)."""
        tr = self.tracks
        rows = np.nonzero(hit)[0]
        moved = np.linalg.norm(box_centre(tr.box[rows]) - tr.birth_px[rows], axis=1) >= self.params.min_confirm_motion_px
        tr.hit(rows, may_confirm=moved)
        rows = np.nonzero(~hit)[0]
        held = tr.coast(rows, tr.speed()[rows])
        tr.box[rows[~held]] = pred[rows[~held]]

    def _births(self, grey: np.ndarray, det: Detections, blobs: list[int]) -> None:
        """Step 8: tentative tracks from ``blobs``, seeded with their corners."""
        if not blobs:
            return
        rows = self.tracks.add(self._frame, det.bbox_px[blobs])
        for blob, key in zip(blobs, self.tracks.key[rows].tolist()):
            self._seed(grey, det, blob, key)

    def _reseed(self, grey: np.ndarray, det: Detections, owns: np.ndarray, hit: np.ndarray) -> None:
        """Step 9: every ``reseed_every`` frames, new corners for the hit tracks in the blobs they alone own."""
        if self._frame % self.params.reseed_every:
            return
        single = owns & (owns.sum(axis=0) == 1)
        for r in np.nonzero(hit)[0].tolist():
            for blob in np.nonzero(single[r])[0].tolist():
                self._seed(grey, det, blob, int(self.tracks.key[r]))

    def _deaths(self) -> None:
        """Step 10: delete the dead, and the tracks that missed while out of the image; their points go."""
        b, W, H = self.tracks.box, self.camera.width, self.camera.height
        self.tracks.bury((b[:, 2] < 0) | (b[:, 0] > W) | (b[:, 3] < 0) | (b[:, 1] > H))
        self.points.keep(np.isin(self.points.owner, self.tracks.key))

    def _output(self) -> list[Track]:
        tr = self.tracks
        rows = np.nonzero(tr.reported(self.params.output_coast))[0]
        if not rows.size:
            return []
        boxes = clip_boxes(tr.box[rows], self.camera.width, self.camera.height)
        out = []
        for r, b in zip(rows.tolist(), boxes):
            if b[2] - b[0] < 1 or b[3] - b[1] < 1:
                continue
            g = self.camera.ground_point(foot_of_box(b))[0, :2]
            out.append(Track(id=tr.life[r].id, bbox=tuple(px_box_from_index(b).tolist()),
                             ground_xy_m=tuple(g) if np.all(np.isfinite(g)) else None))
        return out

    # -- points -------------------------------------------------------------------
    def _flow(self, grey: np.ndarray) -> np.ndarray:
        """Track the points into ``grey``; returns their displacement (N, 2) (NaN where lost)."""
        P, pts = self.params, self.points
        disp = np.full((len(pts), 2), np.nan)
        if self._prev is None or not len(pts):
            return disp
        lk = dict(winSize=(P.win_px, P.win_px), maxLevel=P.max_level,
                  criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 20, 0.03))
        p0 = pts.xy.reshape(-1, 1, 2)
        p1, st, _ = cv2.calcOpticalFlowPyrLK(self._prev, grey, p0, None, **lk)
        p0r, st_b, _ = cv2.calcOpticalFlowPyrLK(grey, self._prev, p1, None, **lk)
        fb = np.linalg.norm((p0 - p0r).reshape(-1, 2), axis=1)  # forward–backward error
        H, W = grey.shape
        p1 = p1.reshape(-1, 2)
        ok = (st.ravel() == 1) & (st_b.ravel() == 1) & (fb < P.fb_max_px)
        ok &= (p1[:, 0] >= 0) & (p1[:, 0] <= W - 1) & (p1[:, 1] >= 0) & (p1[:, 1] <= H - 1)
        disp[ok] = p1[ok] - pts.xy[ok]
        pts.xy = np.where(ok[:, None], p1, pts.xy).astype(np.float32)
        return disp

    def _seed(self, grey: np.ndarray, det: Detections, blob: int, key: int) -> None:
        """Add Shi–Tomasi corners inside blob ``blob`` to track ``key``."""
        P, pts = self.params, self.points
        want = P.max_points - int(np.count_nonzero(pts.owner == key))
        if want <= 0:
            return
        x1, y1, x2, y2 = det.bbox_px[blob].astype(int)
        mask = (det.labels[y1:y2, x1:x2] == blob + 1).astype(np.uint8) * 255
        for (u, v) in pts.xy[pts.owner == key]:
            cv2.circle(mask, (int(round(u)) - x1, int(round(v)) - y1), P.min_distance_px, 0, -1)
        corners = cv2.goodFeaturesToTrack(grey[y1:y2, x1:x2], want, P.quality, P.min_distance_px, mask=mask, blockSize=3)
        if corners is not None:
            pts.add(corners.reshape(-1, 2) + np.array([x1, y1], np.float32), key)


register(KLT)
