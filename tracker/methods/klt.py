"""``klt``: pyramidal Lucas–Kanade feature tracking, features grouped into
vehicles by the foreground blobs.

Per frame:

1. detect blobs (:mod:`tracker.detect`) — or take the given detections' boxes
   as the blobs, each box's pixels its mask (``tracker run --detections``);
2. track every feature point with ``cv2.calcOpticalFlowPyrLK`` forward and back
   (a point survives if the forward–backward error is under ``fb_max_px``);
   a point off the foreground for more than ``off_fg_frames`` frames is dropped;
3. each track's image motion is the median displacement of its points;
4. a blob is *owned* by the tracks holding enough of their points in it; a blob
   owned by one track gives it its box (several such blobs: their union); a
   blob owned by two or more tracks is a merged blob: each owner keeps its
   own box, moved by its points' median flow and pushed inside the blob —
   the points, not the blob, keep touching vehicles apart;
5. unowned blobs are re-acquired by coasting tracks (box IoU, Hungarian), or
   born as tentative tracks; confirmation and deletion as in
   :mod:`tracker.association`;
6. every ``reseed_every`` frames (and at birth) new Shi–Tomasi corners
   (``cv2.goodFeaturesToTrack``) are seeded inside each singly-owned blob.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from synth.camera import Camera

from ..association import IdCounter, LifeCycle, LifeCycleParams, assign, box_iou, box_overlap_fraction
from ..detect import BlobDetector, Detections, DetectorParams
from ..detections import FrameDetections, boxes_to_blobs
from ..ground import GroundPlane
from ..track import Track
from . import register
from .base import Method
from .kalman2d import foot_of_box, index_box_to_px

__all__ = ["KLT", "KLTParams"]


@dataclass(frozen=True)
class KLTParams:
    """Parameters of ``klt``.

    Attributes
    ----------
    detector, life : blob detection and life-cycle parameters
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
        for name in ("win_px", "max_points", "min_points", "min_flow_points", "min_distance_px", "reseed_every"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"klt {name!r}: expected ≥ 1, found {getattr(self, name)!r}")
        for name in ("fb_max_px", "quality", "own_fraction", "reacquire_iou", "claim_overlap", "outlier_px"):
            if not float(getattr(self, name)) > 0:
                raise ValueError(f"klt {name!r}: expected > 0, found {getattr(self, name)!r}")


@dataclass
class _Track:
    uid: int  # internal key (points refer to it); the public id is life.id
    life: LifeCycle
    bbox: np.ndarray  # (4,)
    birth_centre_px: np.ndarray  # confirmation needs motion from here
    vel_px: np.ndarray = field(default_factory=lambda: np.zeros(2))  # box motion, px per frame


def _push_inside(box: np.ndarray, outer: np.ndarray) -> np.ndarray:
    """Shift ``box`` (not resize it) sideways so that it lies inside ``outer`` where it fits.
    (Not vertically: an occluder hiding the blob's bottom would lift the box.)"""
    b = box.copy()
    for lo, hi in ((0, 2),):
        if b[hi] - b[lo] <= outer[hi] - outer[lo]:
            d = max(outer[lo] - b[lo], 0.0) + min(outer[hi] - b[hi], 0.0)
            b[lo] += d
            b[hi] += d
    return b


class KLT(Method):
    name = "klt"
    summary = "pyramidal Lucas–Kanade feature points (Shi–Tomasi), grouped into vehicles by foreground blobs"
    Params = KLTParams
    accepts_detections = True

    def __init__(self, camera: Camera, fps: float, params: KLTParams | None = None):
        super().__init__(camera, fps, params)
        self.detector = BlobDetector(camera, self.params.detector, self.fps)  # unused with given detections
        self._ground = GroundPlane(camera)
        self._ids = IdCounter()
        self._uids = IdCounter()
        self._tracks: dict[int, _Track] = {}
        self._prev: np.ndarray | None = None
        self._pts = np.zeros((0, 2), np.float32)
        self._owner = np.zeros(0, np.int64)
        self._off = np.zeros(0, np.int64)
        self._frame = 0

    # -- points -------------------------------------------------------------------
    def _flow(self, grey: np.ndarray) -> np.ndarray:
        """Track the points into ``grey``; returns their displacement (N, 2) (NaN where lost)."""
        P = self.params
        disp = np.full((len(self._pts), 2), np.nan)
        if self._prev is None or not len(self._pts):
            return disp
        lk = dict(winSize=(P.win_px, P.win_px), maxLevel=P.max_level,
                  criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 20, 0.03))
        p0 = self._pts.reshape(-1, 1, 2)
        p1, st, _ = cv2.calcOpticalFlowPyrLK(self._prev, grey, p0, None, **lk)
        p0r, st_b, _ = cv2.calcOpticalFlowPyrLK(grey, self._prev, p1, None, **lk)
        fb = np.linalg.norm((p0 - p0r).reshape(-1, 2), axis=1)  # forward–backward error
        H, W = grey.shape
        p1 = p1.reshape(-1, 2)
        ok = (st.ravel() == 1) & (st_b.ravel() == 1) & (fb < P.fb_max_px)
        ok &= (p1[:, 0] >= 0) & (p1[:, 0] <= W - 1) & (p1[:, 1] >= 0) & (p1[:, 1] <= H - 1)
        disp[ok] = p1[ok] - self._pts[ok]
        self._pts = np.where(ok[:, None], p1, self._pts).astype(np.float32)
        return disp

    def _keep_points(self, keep: np.ndarray) -> None:
        self._pts, self._owner, self._off = self._pts[keep], self._owner[keep], self._off[keep]

    def _seed(self, grey: np.ndarray, det: Detections, blob: int, uid: int) -> None:
        """Add Shi–Tomasi corners inside blob ``blob`` to track ``uid``."""
        P = self.params
        have = int(np.count_nonzero(self._owner == uid))
        want = P.max_points - have
        if want <= 0:
            return
        x1, y1, x2, y2 = det.bbox_px[blob].astype(int)
        mask = (det.labels[y1:y2, x1:x2] == blob + 1).astype(np.uint8) * 255
        for (u, v) in self._pts[self._owner == uid]:
            cv2.circle(mask, (int(round(u)) - x1, int(round(v)) - y1), P.min_distance_px, 0, -1)
        corners = cv2.goodFeaturesToTrack(grey[y1:y2, x1:x2], want, P.quality, P.min_distance_px, mask=mask, blockSize=3)
        if corners is None:
            return
        new = corners.reshape(-1, 2) + np.array([x1, y1], np.float32)
        self._pts = np.vstack([self._pts, new.astype(np.float32)])
        self._owner = np.concatenate([self._owner, np.full(len(new), uid)])
        self._off = np.concatenate([self._off, np.zeros(len(new), np.int64)])

    # -- the loop -------------------------------------------------------------------
    def update(self, frame_bgr: np.ndarray, detections: FrameDetections | None = None) -> list[Track]:
        """See :meth:`Method.update`: call every frame; returns this frame's confirmed tracks.
        With ``detections`` (given for every frame) their boxes replace the blobs: a box's
        pixels are its blob (points are seeded in it, owned by it, dropped off every box)."""
        P = self.params
        grey = cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2GRAY)
        det = self.detector(frame_bgr) if detections is None else boxes_to_blobs(detections, self.camera, self._ground)
        disp = self._flow(grey)
        lost = np.isnan(disp[:, 0])
        self._keep_points(~lost)
        disp = disp[~lost]
        H, W = grey.shape

        # blob label under each point; drop points that stay off the foreground
        ij = np.clip(np.round(self._pts).astype(int), 0, [W - 1, H - 1])
        lab = det.labels[ij[:, 1], ij[:, 0]] if len(self._pts) else np.zeros(0, np.int32)
        self._off = np.where(lab > 0, 0, self._off + 1)
        keep = self._off <= P.off_fg_frames
        self._keep_points(keep)
        disp, lab = disp[keep], lab[keep]

        # predicted box of each track: median flow of its points, else its last motion
        uids = list(self._tracks)
        pred = {}
        outlier = np.zeros(len(self._pts), dtype=bool)
        for uid in uids:
            tr = self._tracks[uid]
            sel = np.nonzero(self._owner == uid)[0]
            if sel.size >= P.min_flow_points:
                med = np.median(disp[sel], axis=0)
                # points moving unlike their vehicle slide along an occluding edge: drop them
                dev = np.linalg.norm(disp[sel] - med, axis=1)
                outlier[sel[dev > max(P.outlier_px, 0.5 * float(np.linalg.norm(med)))]] = True
                tr.vel_px = med
            pred[uid] = tr.bbox + np.tile(tr.vel_px, 2)
        self._keep_points(~outlier)
        disp, lab = disp[~outlier], lab[~outlier]

        # ownership: (tracks × blobs) point counts
        n_blob = len(det)
        counts = np.zeros((len(uids), n_blob + 1), np.int64)
        row = {uid: r for r, uid in enumerate(uids)}
        if len(self._pts) and uids:
            np.add.at(counts, (np.array([row[o] for o in self._owner]), lab), 1)
        on_fg = counts[:, 1:].sum(axis=1)
        need = np.maximum(P.min_points, np.ceil(P.own_fraction * on_fg))
        owns = counts[:, 1:] >= need[:, None]  # (T, B)
        # a track whose points own no blob claims the blobs its predicted box lies in
        # (points are lost behind occluders; the blob may be shared with a neighbour)
        idle = [r for r in range(len(uids)) if not owns[r].any() and self._tracks[uids[r]].life.confirmed]
        if idle and n_blob:
            inside = box_overlap_fraction(np.array([pred[uids[r]] for r in idle]), det.bbox_px) >= P.claim_overlap
            for r, row_in in zip(idle, inside):
                owns[r] = row_in
        n_owners = owns.sum(axis=0)

        hit = set()
        for r, uid in enumerate(uids):
            tr = self._tracks[uid]
            blobs = np.nonzero(owns[r])[0]
            if not blobs.size:
                continue
            shared = blobs[n_owners[blobs] >= 2]
            few_points = np.count_nonzero(self._owner == uid) < P.min_flow_points
            if shared.size:  # merged blob: own flow (or constant motion), kept inside the blob
                new = _push_inside(pred[uid], det.bbox_px[shared[0]])
            else:
                bb = det.bbox_px[blobs]
                new = np.array([bb[:, 0].min(), bb[:, 1].min(), bb[:, 2].max(), bb[:, 3].max()])
                if few_points:  # no flow to measure the motion: the box's own motion
                    tr.vel_px = 0.5 * tr.vel_px + 0.5 * ((new[:2] + new[2:]) / 2 - (tr.bbox[:2] + tr.bbox[2:]) / 2)
            tr.bbox = new
            hit.add(uid)

        # unowned blobs: re-acquired by tracks without a blob (IoU), else born
        free_b = [b for b in range(n_blob) if n_owners[b] == 0]
        free_t = [uid for uid in uids if uid not in hit]
        if free_b and free_t:
            iou = box_iou(np.array([pred[u] for u in free_t]), det.bbox_px[free_b])
            m, _, _ = assign(1.0 - iou, 1.0 - P.reacquire_iou)
            for a, b in m:
                uid, blob = free_t[a], free_b[b]
                self._tracks[uid].bbox = det.bbox_px[blob].copy()
                hit.add(uid)
                self._seed(grey, det, blob, uid)
            taken = {free_b[b] for _, b in m}
            free_b = [b for b in free_b if b not in taken]
        max_hold = int(round(P.stopped_hold_s * self.fps))
        for uid in uids:
            tr = self._tracks[uid]
            if uid in hit:
                moved = np.linalg.norm((tr.bbox[:2] + tr.bbox[2:]) / 2 - tr.birth_centre_px) >= P.min_confirm_motion_px
                tr.life.hit(self._ids, may_confirm=bool(moved))
            else:
                stopped = float(np.linalg.norm(tr.vel_px)) < P.stopped_px_per_frame
                if tr.life.confirmed and tr.life.misses == 0 and stopped and tr.life.held < max_hold:
                    tr.life.hold()  # a stopped vehicle fading into the background: hold it in place
                    tr.vel_px = np.zeros(2)
                else:
                    tr.life.miss()
                    tr.bbox = pred[uid]
        for blob in free_b:
            uid = self._uids.next()
            b = det.bbox_px[blob].copy()
            self._tracks[uid] = _Track(uid, LifeCycle(P.life), b, (b[:2] + b[2:]) / 2)
            self._seed(grey, det, blob, uid)

        # re-seed singly-owned blobs
        if self._frame % P.reseed_every == 0:
            for r, uid in enumerate(uids):
                if uid in self._tracks and uid in hit:
                    for blob in np.nonzero(owns[r] & (n_owners == 1))[0]:
                        self._seed(grey, det, int(blob), uid)

        # deaths
        for uid in list(self._tracks):
            tr = self._tracks[uid]
            b = tr.bbox
            gone = b[2] < 0 or b[0] > W or b[3] < 0 or b[1] > H
            if tr.life.dead or (tr.life.misses and gone):
                del self._tracks[uid]
        self._keep_points(np.isin(self._owner, list(self._tracks)))
        self._prev = grey
        self._frame += 1
        return self._output()

    def _output(self) -> list[Track]:
        W, H = self.camera.width, self.camera.height
        out = []
        for tr in self._tracks.values():
            if not tr.life.confirmed or tr.life.misses > self.params.output_coast:
                continue
            b = np.array([max(tr.bbox[0], 0.0), max(tr.bbox[1], 0.0), min(tr.bbox[2], W), min(tr.bbox[3], H)])
            if b[2] - b[0] < 1 or b[3] - b[1] < 1:
                continue
            g = self.camera.ground_point(foot_of_box(b))[0, :2]
            out.append(Track(id=tr.life.id, bbox=tuple(index_box_to_px(b).tolist()),
                             ground_xy_m=tuple(g) if np.all(np.isfinite(g)) else None))
        return out


register(KLT)
