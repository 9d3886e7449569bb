"""``kalman2d``: the baseline — blobs tracked on the road plane with a
constant-velocity Kalman filter per vehicle.

Per frame (top to bottom, SORT-like):

1. detect blobs (background subtraction, :mod:`tracker.detect`) — or take the
   given detections' boxes as the blobs (``tracker run --detections``);
2. predict every track (F, Q of :mod:`tracker.kalman`);
3. merge *fragments*: blobs lying mostly inside one confirmed track's predicted
   box and no other's are one vehicle split by an occluder;
4. split *merged blobs*: a blob covering the predicted boxes of two or more
   confirmed tracks holds touching vehicles, and is split among them, one
   pseudo-measurement each, from the blob's mask pixels in the track's own
   columns (:meth:`Kalman2D._split_group`): the nearest vehicle of the group
   (lowest predicted foot) is in front, so the bottom of the mask there is its
   foot; a farther one may have its bottom hidden, so the top of the mask plus
   its predicted height is; sideways, the predicted box pushed inside the blob
   (the blob's outer edges steer the vehicles at its ends).  Sizes come from the
   recent unmerged blobs and are not updated; the noise is inflated
   (``group_noise_factor``); a pseudo-measurement outside the gate is dropped
   (the track coasts but is kept); no track is born from a merged blob;
5. Hungarian assignment of the remaining blobs on the squared Mahalanobis
   distance of ground points, gated at χ²₂(99 %); the measured foot is
   *anchored*: when a blob is much smaller than the prediction (partly
   hidden), the visible edge nearest the prediction fixes the foot;
6. update matched tracks; misses coast; birth tentative tracks from the
   remaining blobs; confirm after ``n_init`` hits; delete after ``max_age``
   misses or on leaving the image; a blob must have moved before its track is
   confirmed (ghosts of vehicles in the first frame do not move).

The box of a track is drawn from its state: the foot is the projection of
(x, y, 0) and the size is the track's *metric* size s = size_px · z / f
(z = camera depth of the foot), so boxes shrink and grow with distance.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from synth.camera import Camera

from ..association import (GATE_CHI2_2DOF_99, IdCounter, LifeCycle, LifeCycleParams, assign,
                           box_overlap_fraction)
from ..detect import BlobDetector, DetectorParams
from ..detections import FrameDetections, boxes_to_blobs
from ..ground import GroundPlane
from ..kalman import KalmanBank, MotionParams, measurement_noise
from ..track import Track
from . import register
from .base import Method

__all__ = ["Kalman2D", "Kalman2DParams", "box_from_foot", "foot_of_box"]


@dataclass(frozen=True)
class Kalman2DParams:
    """Parameters of ``kalman2d``.

    Attributes
    ----------
    detector, motion, life : the detection, motion-model and life-cycle parameters
    gate_chi2 : gate on the squared Mahalanobis distance
    group_overlap : a predicted box at least this fraction inside a blob belongs to it
    group_noise_factor : pixel-noise multiplier of the pseudo-measurement of a grouped track
    anchor_ratio : a blob smaller than this fraction of the predicted size (w or h) is anchored
    size_smoothing : weight of a new measurement in the metric box size (exponential smoothing)
    output_coast : confirmed tracks are reported for up to this many frames without a detection
    border_noise_factor : pixel-noise multiplier of a foot coordinate whose blob edge is cut by the image border
    min_confirm_motion_px : a tentative track is confirmed only once its blob's foot has moved this far
        from where it was born (the ghost a vehicle of the first frame leaves in the background
        model never moves)
    stopped_speed_mps, stopped_hold_s : a confirmed track slower than this that loses its blob is
        a stopped vehicle absorbed by the background model: it is held in place and reported
        for up to ``stopped_hold_s`` (then deleted) instead of coasting to deletion.  Short by
        default: with the selective update (``freeze_speed_mps``) a stopped vehicle keeps its blob,
        so a slow track without one for long is on nothing
    size_free_s : during a track's first seconds its size follows its blob both ways (the first
        blobs of a vehicle may include a ghost or a merged neighbour); later a blob much smaller
        than the prediction is taken as partly hidden and leaves the size alone
    freeze_speed_mps : *selective background update*: the predicted boxes of confirmed tracks
        slower than this are not learnt into the background model (it absorbs a pixel covered
        for about 0.1 · adapt_time_s = 1 s; a vehicle faster than ~6 m/s uncovers the pixels of
        its longest uniform face, ~5 m, sooner) and that have travelled ``freeze_min_travel_m``
        from their birth (a slow track that never went anywhere may be a ghost or a false blob:
        freezing it would keep it alive)
    """

    detector: DetectorParams = field(default_factory=DetectorParams)
    motion: MotionParams = field(default_factory=lambda: MotionParams(init_speed_std_mps=20.0))
    life: LifeCycleParams = field(default_factory=LifeCycleParams)
    gate_chi2: float = GATE_CHI2_2DOF_99
    group_overlap: float = 0.5
    group_noise_factor: float = 3.0
    anchor_ratio: float = 0.8
    size_smoothing: float = 0.3
    output_coast: int = 2
    border_noise_factor: float = 8.0
    min_confirm_motion_px: float = 3.0
    stopped_speed_mps: float = 1.0
    stopped_hold_s: float = 0.5
    size_free_s: float = 1.0
    freeze_speed_mps: float = 6.0
    freeze_min_travel_m: float = 2.0

    def __post_init__(self) -> None:
        for name in ("gate_chi2", "group_overlap", "group_noise_factor", "anchor_ratio", "size_smoothing", "border_noise_factor"):
            if not float(getattr(self, name)) > 0:
                raise ValueError(f"kalman2d {name!r}: expected > 0, found {getattr(self, name)!r}")
        if int(self.output_coast) < 0:
            raise ValueError(f"kalman2d 'output_coast': expected ≥ 0, found {self.output_coast!r}")


def index_box_to_px(bbox: np.ndarray) -> np.ndarray:
    """Internal boxes count pixel indices (x2, y2 exclusive: pixel i spans [i, i + 1));
    tracks.jsonl, like the ground truth, uses OpenCV pixel coordinates (pixel i spans
    [i − ½, i + ½]):  b_px = b_index − ½."""
    return np.asarray(bbox, dtype=np.float64) - 0.5


def foot_of_box(bbox: np.ndarray) -> np.ndarray:
    """(N, 4) boxes (x2, y2 exclusive) → (N, 2) bottom-centre pixels: u = (x1 + x2 − 1)/2, v = y2 − 1."""
    b = np.asarray(bbox, dtype=np.float64).reshape(-1, 4)
    return np.stack([(b[:, 0] + b[:, 2] - 1) / 2, b[:, 3] - 1], axis=1)


def box_from_foot(foot_px: np.ndarray, size_px: np.ndarray) -> np.ndarray:
    """Inverse of :func:`foot_of_box` for boxes of ``size_px`` (N, 2) = (w, h)."""
    f = np.asarray(foot_px, dtype=np.float64).reshape(-1, 2)
    s = np.asarray(size_px, dtype=np.float64).reshape(-1, 2)
    x1 = f[:, 0] - (s[:, 0] - 1) / 2
    y2 = f[:, 1] + 1
    return np.stack([x1, y2 - s[:, 1], x1 + s[:, 0], y2], axis=1)


class Kalman2D(Method):
    name = "kalman2d"
    summary = "background-subtraction blobs + ground-plane constant-velocity Kalman filter, Hungarian on Mahalanobis"
    Params = Kalman2DParams
    accepts_detections = True

    def __init__(self, camera: Camera, fps: float, params: Kalman2DParams | None = None):
        super().__init__(camera, fps, params)
        self.detector = BlobDetector(camera, self.params.detector, self.fps)  # unused with given detections
        self.ground = GroundPlane(camera)
        self._ids = IdCounter()
        # the tracks, struct of arrays: row i of each is track i
        self._kf = KalmanBank(self.dt, self.params.motion)  # states and covariances
        self._life: list[LifeCycle] = []
        self._size_m = np.zeros((0, 2))  # (w, h) · z / f, metres at unit depth
        self._birth_foot = np.zeros((0, 2))  # where each was born (confirmation needs motion)
        self._birth_frame = np.zeros(0, np.int64)  # the frame of each birth
        self._birth_xy = np.zeros((0, 2))  # ground point of each birth (m)
        self._frame = 0
        self._f = np.array([camera.K[0, 0], camera.K[1, 1]])

    # -- geometry -------------------------------------------------------------
    def _predicted_boxes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Boxes, feet (px) and depths of the current track states."""
        uv, z = self.ground.project(self._kf.x[:, :2])
        with np.errstate(invalid="ignore", divide="ignore"):
            size_px = self._size_m * self._f / z[:, None]
        return box_from_foot(uv, size_px), uv, z

    def _metric_size(self, bbox: np.ndarray, foot_px: np.ndarray) -> np.ndarray:
        z = self.ground.depth(foot_px)
        wh = np.column_stack([bbox[:, 2] - bbox[:, 0], bbox[:, 3] - bbox[:, 1]])
        return wh * z[:, None] / self._f

    def _cut_scale(self, det_box: np.ndarray) -> np.ndarray:
        """(D, 2) pixel-noise scale (s_u, s_v) of each blob's foot: ``border_noise_factor``
        on an axis whose edge is cut by the image border (left/right: u; bottom: v)."""
        W, H = self.camera.width, self.camera.height
        f = self.params.border_noise_factor
        su = np.where((det_box[:, 0] <= 0) | (det_box[:, 2] >= W), f, 1.0)
        sv = np.where(det_box[:, 3] >= H, f, 1.0)
        return np.stack([su, sv], axis=1)

    def _anchored_feet(self, pred_box: np.ndarray, det_box: np.ndarray) -> np.ndarray:
        """(T, D, 2) measured feet per pair: the blob's own foot unless the blob is
        much smaller than the prediction, when the edge nearest the predicted one anchors it."""
        pw = pred_box[:, None, 2] - pred_box[:, None, 0]
        ph = pred_box[:, None, 3] - pred_box[:, None, 1]
        d = det_box[None, :, :]
        p = pred_box[:, None, :]
        # u candidates: centre, left edge + w/2, right edge − w/2 (predicted width)
        u_c = (d[..., 0] + d[..., 2] - 1) / 2
        u_l = d[..., 0] + (pw - 1) / 2
        u_r = d[..., 2] - (pw + 1) / 2
        u_pred = (p[..., 0] + p[..., 2] - 1) / 2
        small_w = (d[..., 2] - d[..., 0]) < self.params.anchor_ratio * pw
        cand_u = np.stack([u_l, u_r], axis=-1)
        best_u = np.take_along_axis(cand_u, np.abs(cand_u - u_pred[..., None]).argmin(-1)[..., None], -1)[..., 0]
        u = np.where(small_w, best_u, u_c)
        # a blob cut by the image border: its inner edge anchors it (when the prediction is wider)
        W = self.camera.width
        wider = (d[..., 2] - d[..., 0]) < pw
        u = np.where((d[..., 0] <= 0) & wider, u_r, u)
        u = np.where((d[..., 2] >= W) & wider, u_l, u)
        # v candidates: bottom edge, top edge + h (predicted height)
        v_b = d[..., 3] - 1
        v_t = d[..., 1] + ph - 1
        v_pred = p[..., 3] - 1
        small_h = (d[..., 3] - d[..., 1]) < self.params.anchor_ratio * ph
        v = np.where(small_h & (np.abs(v_t - v_pred) < np.abs(v_b - v_pred)), v_t, v_b)
        return np.stack([u, v], axis=-1)

    # -- the loop ---------------------------------------------------------------
    def update(self, frame_bgr: np.ndarray, detections: FrameDetections | None = None) -> list[Track]:
        """See :meth:`Method.update`: call every frame; returns this frame's confirmed tracks.
        With ``detections`` (given for every frame) their boxes replace the blobs of step 1;
        a merged group is split by its box (the box's pixels stand for the blob's mask)."""
        P = self.params
        self._kf.predict()  # x⁻ = F x;  P⁻ = F P Fᵀ + Q  (every track)
        n_tr = len(self._life)
        grouped = np.zeros(n_tr, dtype=bool)
        pred_box, pred_foot, pred_z = self._predicted_boxes()
        confirmed = np.array([lc.confirmed for lc in self._life], dtype=bool)
        # 1. detect; selective update: slow confirmed vehicles are not learnt into the background
        slow = confirmed & (np.hypot(self._kf.x[:, 2], self._kf.x[:, 3]) < P.freeze_speed_mps)
        slow &= np.all(np.isfinite(pred_box), axis=1)
        # … once seen travelling (a track that never went anywhere may be a ghost: freezing it would keep it)
        slow &= np.linalg.norm(self._kf.x[:, :2] - self._birth_xy, axis=1) >= P.freeze_min_travel_m
        # ghost healing spares confirmed vehicles, except those born on the first frames, whose
        # blobs carry their own ghost (where they stood in the frame that initialised the model)
        spare = confirmed & (self._birth_frame > P.detector.warmup_frames + 1)
        if detections is None:
            det = self.detector(frame_bgr, pred_box[slow] if slow.any() else None, pred_box[spare])
        else:  # given detections: their boxes are the blobs (no feedback to a background model)
            det = boxes_to_blobs(detections, self.camera, self.ground)
        self._frame += 1
        det_box = det.bbox_px.copy()
        n_det = len(det)

        # 3. fragments → one blob per confirmed track
        alive = np.ones(n_det, dtype=bool)
        if n_det and confirmed.any():
            inside = box_overlap_fraction(det_box, pred_box) >= 0.6  # (D, T) blob mostly inside a prediction
            inside[:, ~confirmed] = False
            single = inside.sum(1) == 1
            owner = np.where(single, inside.argmax(1), -1)
            for ti in np.nonzero(np.bincount(owner[single], minlength=n_tr) > 1)[0]:
                frag = np.nonzero(owner == ti)[0]
                keep = frag[0]
                det_box[keep] = [det_box[frag, 0].min(), det_box[frag, 1].min(),
                                 det_box[frag, 2].max(), det_box[frag, 3].max()]
                alive[frag[1:]] = False

        # 4. groups: a blob holding ≥ 2 confirmed predictions
        grouped_det = np.zeros(n_det, dtype=bool)
        if n_det and confirmed.sum() >= 2:
            cover = box_overlap_fraction(pred_box, det_box) >= P.group_overlap  # (T, D)
            cover[~confirmed] = False
            cover[:, ~alive] = False
            multi = cover.sum(0) >= 2
            if multi.any():
                grouped_det = multi
                cover[:, ~multi] = False
                g_t = np.nonzero(cover.any(1))[0]
                g_d = cover[g_t].argmax(1)  # a track in two groups takes the first
                self._split_group(g_t, pred_box[g_t], g_d, det_box[g_d], det.labels_work)
                grouped[g_t] = True

        # 5. assignment of the other blobs to the other tracks
        free_t = np.nonzero(~grouped)[0]
        free_d = np.nonzero(alive & ~grouped_det)[0]
        m_t = m_d = np.zeros(0, np.int64)
        if free_t.size and free_d.size:
            Tn, Dn = free_t.size, free_d.size
            feet = self._anchored_feet(pred_box[free_t], det_box[free_d])  # (T, D, 2)
            flat = feet.reshape(-1, 2)
            scale = np.broadcast_to(self._cut_scale(det_box[free_d])[None], (Tn, Dn, 2))
            gg = self.ground.point(flat).reshape(Tn, Dn, 2)
            RR = measurement_noise(self.ground, flat, P.motion, scale.reshape(-1, 2)).reshape(Tn, Dn, 2, 2)
            x_pred, P_pred = self._kf.x[free_t], self._kf.P[free_t]
            # d²_ij = yᵀ S⁻¹ y, y = z_ij − H x_i, S = H P_i Hᵀ + R_ij (the pair's own anchored foot)
            y = gg - x_pred[:, None, :2]
            S = P_pred[:, None, :2, :2] + RR
            with np.errstate(invalid="ignore"):
                sol = np.linalg.solve(S, np.nan_to_num(y)[..., None])[..., 0]
            cost = np.einsum("tdi,tdi->td", y, sol)
            cost[~np.isfinite(cost)] = np.inf
            m, _, _ = assign(cost, P.gate_chi2)
            if m:
                a_i = np.array([a for a, _ in m])
                b_i = np.array([b for _, b in m])
                m_t, m_d = free_t[a_i], free_d[b_i]
                # K = P⁻Hᵀ S⁻¹;  x = x⁻ + K y;  P = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ
                self._kf.update(m_t, gg[a_i, b_i], RR[a_i, b_i])
                self._update_sizes(m_t, pred_box[m_t], det_box[m_d], feet[a_i, b_i])
        matched = np.zeros(n_tr, dtype=bool)
        matched[m_t] = True
        if m_t.size:
            moved = np.linalg.norm(foot_of_box(det_box[m_d]) - self._birth_foot[m_t], axis=1) >= P.min_confirm_motion_px
            for ti, mv in zip(m_t.tolist(), moved.tolist()):
                self._life[ti].hit(self._ids, may_confirm=mv)
        max_hold = int(round(P.stopped_hold_s * self.fps))
        speed = np.hypot(self._kf.x[:, 2], self._kf.x[:, 3])
        for i in np.nonzero(~matched)[0].tolist():
            lc = self._life[i]
            if grouped[i]:
                lc.hit(self._ids)
            elif lc.confirmed and lc.misses == 0 and speed[i] < P.stopped_speed_mps and lc.held < max_hold:
                lc.hold()  # stopped: fading into the background, not gone
                self._kf.x[i, 2:] = 0.0
            else:
                lc.miss()

        # 6. births from blobs no confirmed track claims
        births = alive & ~grouped_det
        births[m_d] = False
        if births.any() and confirmed.any():
            births[births] = box_overlap_fraction(det_box[births], pred_box[confirmed]).max(axis=1) < 0.5
        if births.any():
            self._birth(det_box[births])

        # deaths: too many misses, or the prediction has left the image
        if self._life:
            W, H = self.camera.width, self.camera.height
            uv, z = self.ground.project(self._kf.x[:, :2])
            with np.errstate(invalid="ignore"):
                outside = ~np.all(np.isfinite(uv), axis=1) | (z <= 0) | (uv[:, 0] < -20) | (uv[:, 0] > W + 20) \
                    | (uv[:, 1] > H + 20)
            keep = np.array([not (lc.dead or (lc.misses and out)) for lc, out in zip(self._life, outside.tolist())])
            if not keep.all():
                self._keep(keep)
        return self._output()

    def _keep(self, keep: np.ndarray) -> None:
        self._kf.keep(keep)
        self._life = [lc for lc, k in zip(self._life, keep.tolist()) if k]
        self._size_m, self._birth_foot = self._size_m[keep], self._birth_foot[keep]
        self._birth_frame, self._birth_xy = self._birth_frame[keep], self._birth_xy[keep]

    def _update_sizes(self, rows: np.ndarray, pred_box: np.ndarray, det_box: np.ndarray, feet: np.ndarray) -> None:
        """Smooth the metric sizes of matched tracks ``rows`` towards their blobs' (when the blob
        shows the whole vehicle: not much smaller than predicted, or a young track)."""
        P = self.params
        pw, ph = pred_box[:, 2] - pred_box[:, 0], pred_box[:, 3] - pred_box[:, 1]
        dw, dh = det_box[:, 2] - det_box[:, 0], det_box[:, 3] - det_box[:, 1]
        young = np.array([self._life[i].age < P.size_free_s * self.fps for i in rows.tolist()], dtype=bool)
        consistent = ((dw >= P.anchor_ratio * pw) & (dh >= P.anchor_ratio * ph)) | young
        s_old = self._size_m[rows]
        s_new = self._metric_size(det_box, feet)
        # a blob cut by the border shows only part of the vehicle: the size may only grow
        s_new = np.where(self._cut_scale(det_box) > 1, np.maximum(s_new, s_old), s_new)
        ok = consistent & np.all(np.isfinite(s_new), axis=1)
        # s = (1 − a) s + a s_new
        self._size_m[rows[ok]] = (1 - P.size_smoothing) * s_old[ok] + P.size_smoothing * s_new[ok]

    def _split_group(self, rows: np.ndarray, pred_box: np.ndarray, det_idx: np.ndarray, group_box: np.ndarray,
                     labels_work: np.ndarray) -> None:
        """Split merged blobs among the tracks ``rows`` (M,) they hold: one pseudo-measurement each.

        ``pred_box`` (M, 4) the tracks' predicted boxes, ``det_idx`` (M,) the blob each is in,
        ``group_box`` (M, 4) that blob's box, ``labels_work`` the detector's label image (blob i
        has label i + 1).  In a group the track with the lowest predicted foot (largest v) is the
        nearest and is in front: its foot is the bottom of the blob's pixels in its columns.  A
        farther track's bottom may be hidden by it: its foot is the top of the blob's pixels in its
        columns plus its predicted height.  Sideways, the predicted box is pushed inside the blob.
        """
        P = self.params
        w = pred_box[:, 2] - pred_box[:, 0]
        h = pred_box[:, 3] - pred_box[:, 1]
        fits = w <= group_box[:, 2] - group_box[:, 0]
        dx = np.where(fits, np.maximum(group_box[:, 0] - pred_box[:, 0], 0.0)
                      + np.minimum(group_box[:, 2] - pred_box[:, 2], 0.0), 0.0)
        foot = foot_of_box(pred_box + np.stack([dx, np.zeros_like(dx), dx, np.zeros_like(dx)], axis=1))
        # the track in front of each group: largest predicted foot row
        nearest = np.zeros(len(rows), dtype=bool)
        for d in np.unique(det_idx).tolist():
            members = np.nonzero(det_idx == d)[0]
            nearest[members[np.argmax(pred_box[members, 3])]] = True
        # top / bottom of the blob's pixels in each track's columns (working scale → full resolution)
        s = labels_work.shape[1] / self.camera.width
        for m in range(len(rows)):
            gb = group_box[m]
            c1 = int(np.floor(max(pred_box[m, 0] + dx[m], gb[0]) * s))
            c2 = int(np.ceil(min(pred_box[m, 2] + dx[m], gb[2]) * s))
            r1, r2 = int(np.floor(gb[1] * s)), int(np.ceil(gb[3] * s))
            if c2 <= c1 or r2 <= r1:
                continue
            occupied = np.nonzero(np.any(labels_work[r1:r2, c1:c2] == det_idx[m] + 1, axis=1))[0]
            if occupied.size == 0:
                continue
            if nearest[m]:
                foot[m, 1] = (r1 + occupied[-1] + 1) / s - 1  # v = bottom of its pixels
            else:
                foot[m, 1] = (r1 + occupied[0]) / s + h[m] - 1  # v = top of its pixels + predicted h
        g = self.ground.point(foot)
        R = measurement_noise(self.ground, foot, P.motion) * P.group_noise_factor ** 2
        ok = np.all(np.isfinite(g), axis=1)
        # gate: d² = yᵀ S⁻¹ y ≤ χ²,  y = z − H x⁻,  S = H P⁻ Hᵀ + R
        y = np.nan_to_num(g - self._kf.x[rows, :2])
        S = self._kf.P[rows, :2, :2] + R
        d2 = np.einsum("ni,ni->n", y, np.linalg.solve(S, y[..., None])[..., 0])
        ok &= d2 <= P.gate_chi2
        self._kf.update(rows[ok], g[ok], R[ok])

    def _birth(self, bbox: np.ndarray) -> None:
        """Tentative tracks from blobs ``bbox`` (M, 4)."""
        foot = foot_of_box(bbox)
        g = self.ground.point(foot)
        ok = np.all(np.isfinite(g), axis=1)
        if not ok.any():
            return
        bbox, foot, g = bbox[ok], foot[ok], g[ok]
        R = measurement_noise(self.ground, foot, self.params.motion, self._cut_scale(bbox))
        self._kf.add(g, R)
        self._size_m = np.concatenate([self._size_m, self._metric_size(bbox, foot)])
        self._birth_foot = np.concatenate([self._birth_foot, foot])
        self._birth_frame = np.concatenate([self._birth_frame, np.full(len(g), self._frame - 1)])
        self._birth_xy = np.concatenate([self._birth_xy, g])
        self._life += [LifeCycle(self.params.life) for _ in range(len(g))]

    def _output(self) -> list[Track]:
        boxes, _, _ = self._predicted_boxes()
        W, H = self.camera.width, self.camera.height
        boxes = np.column_stack([np.maximum(boxes[:, 0], 0.0), np.maximum(boxes[:, 1], 0.0),
                                 np.minimum(boxes[:, 2], W), np.minimum(boxes[:, 3], H)])
        with np.errstate(invalid="ignore"):
            show = np.all(np.isfinite(boxes), axis=1) & (boxes[:, 2] - boxes[:, 0] >= 1) & (boxes[:, 3] - boxes[:, 1] >= 1)
        out = []
        for i in np.nonzero(show)[0].tolist():
            lc = self._life[i]
            if not lc.confirmed or lc.misses > self.params.output_coast:
                continue
            x = self._kf.x[i]
            out.append(Track(id=lc.id, bbox=tuple(index_box_to_px(boxes[i]).tolist()), ground_xy_m=(x[0], x[1]),
                             velocity_mps=(x[2], x[3])))
        return out


register(Kalman2D)
