"""``kalman2d``: the baseline — blobs tracked on the road plane with a
constant-velocity Kalman filter per vehicle.

Per frame (top to bottom, SORT-like):

1. detect blobs (background subtraction, :mod:`tracker.detect`);
2. predict every track (F, Q of :mod:`tracker.kalman`);
3. merge *fragments*: blobs lying mostly inside one confirmed track's predicted
   box and no other's are one vehicle split by an occluder;
4. find *groups*: a blob covering the predicted boxes of two or more confirmed
   tracks holds touching vehicles; each such track is updated by its own
   predicted box pushed inside the blob, with inflated noise (the blob's
   outer edges still steer the vehicles at its ends), never by the blob's foot;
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
from ..detect import BlobDetector, Detections, DetectorParams
from ..kalman import MotionParams, make_filter, mahalanobis_sq, measurement_noise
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
        for up to ``stopped_hold_s`` (then deleted) instead of coasting to deletion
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
    stopped_hold_s: float = 20.0

    def __post_init__(self) -> None:
        for name in ("gate_chi2", "group_overlap", "group_noise_factor", "anchor_ratio", "size_smoothing", "border_noise_factor"):
            if not float(getattr(self, name)) > 0:
                raise ValueError(f"kalman2d {name!r}: expected > 0, found {getattr(self, name)!r}")
        if int(self.output_coast) < 0:
            raise ValueError(f"kalman2d 'output_coast': expected ≥ 0, found {self.output_coast!r}")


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


@dataclass
class _Track:
    kf: object
    life: LifeCycle
    size_m: np.ndarray  # (w, h) · z / f, metres at unit depth
    birth_foot_px: np.ndarray  # where it was born (confirmation needs motion)
    grouped: bool = False


class Kalman2D(Method):
    name = "kalman2d"
    summary = "background-subtraction blobs + ground-plane constant-velocity Kalman filter, Hungarian on Mahalanobis"
    Params = Kalman2DParams

    def __init__(self, camera: Camera, fps: float, params: Kalman2DParams | None = None):
        super().__init__(camera, fps, params)
        self.detector = BlobDetector(camera, self.params.detector, self.fps)
        self._ids = IdCounter()
        self._tracks: list[_Track] = []
        self._f = np.array([camera.K[0, 0], camera.K[1, 1]])

    # -- geometry -------------------------------------------------------------
    def _predicted_boxes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Boxes, feet (px) and depths of the current track states."""
        if not self._tracks:
            return np.zeros((0, 4)), np.zeros((0, 2)), np.zeros(0)
        xy = np.array([t.kf.x[:2, 0] for t in self._tracks])
        uv, z = self.camera.project(np.column_stack([xy, np.zeros(len(xy))]))
        size_m = np.array([t.size_m for t in self._tracks])
        with np.errstate(invalid="ignore", divide="ignore"):
            size_px = size_m * self._f / z[:, None]
        return box_from_foot(uv, size_px), uv, z

    def _metric_size(self, bbox: np.ndarray, foot_px: np.ndarray) -> np.ndarray:
        g = self.camera.ground_point(foot_px)
        z = self.camera.world_to_camera(g)[..., 2]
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
    def update(self, frame_bgr: np.ndarray) -> list[Track]:
        """See :meth:`Method.update`: call every frame; returns this frame's confirmed tracks."""
        P = self.params
        det = self.detector(frame_bgr)
        for t in self._tracks:
            t.kf.predict()  # x⁻ = F x;  P⁻ = F P Fᵀ + Q
            t.grouped = False
        pred_box, pred_foot, pred_z = self._predicted_boxes()
        confirmed = np.array([t.life.confirmed for t in self._tracks], dtype=bool)
        det_box = det.bbox_px.copy()
        n_det = len(det)

        # 3. fragments → one blob per confirmed track
        alive = np.ones(n_det, dtype=bool)
        if n_det and confirmed.any():
            inside = box_overlap_fraction(det_box, pred_box) >= 0.6  # (D, T) blob mostly inside a prediction
            inside[:, ~confirmed] = False
            for ti in np.nonzero(confirmed)[0]:
                frag = np.nonzero(inside[:, ti] & (inside.sum(1) == 1) & alive)[0]
                if frag.size > 1:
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
            pairs = []
            for di in np.nonzero(cover.sum(0) >= 2)[0]:
                grouped_det[di] = True
                for ti in np.nonzero(cover[:, di])[0]:
                    if ti not in {p[0] for p in pairs}:
                        pairs.append((int(ti), int(di)))
            if pairs:
                self._update_grouped([self._tracks[ti] for ti, _ in pairs], pred_box[[ti for ti, _ in pairs]],
                                     det_box[[di for _, di in pairs]])

        # 5. assignment of the other blobs to the other tracks
        free_t = [i for i, t in enumerate(self._tracks) if not t.grouped]
        free_d = np.nonzero(alive & ~grouped_det)[0]
        matches: list[tuple[int, int]] = []
        feet = np.zeros((0, 0, 2))
        if free_t and free_d.size:
            feet = self._anchored_feet(pred_box[free_t], det_box[free_d])  # (T, D, 2)
            flat = feet.reshape(-1, 2)
            g = self.camera.ground_point(flat)[:, :2]
            scale = np.broadcast_to(self._cut_scale(det_box[free_d])[None], (len(free_t), free_d.size, 2))
            R = measurement_noise(self.camera, flat, P.motion, scale.reshape(-1, 2))
            x_pred = np.array([self._tracks[i].kf.x[:, 0] for i in free_t])
            P_pred = np.array([self._tracks[i].kf.P for i in free_t])
            Tn, Dn = len(free_t), free_d.size
            # d²_ij = yᵀ S⁻¹ y, with the pair's own anchored foot
            cost = np.empty((Tn, Dn))
            gg, RR = g.reshape(Tn, Dn, 2), R.reshape(Tn, Dn, 2, 2)
            for a in range(Tn):
                cost[a] = mahalanobis_sq(x_pred[a:a + 1], P_pred[a:a + 1], gg[a], RR[a])[0]
            cost[~np.isfinite(cost)] = np.inf
            m, _, _ = assign(cost, P.gate_chi2)
            for a, b in m:
                ti, di = free_t[a], int(free_d[b])
                matches.append((ti, di))
                tr = self._tracks[ti]
                tr.kf.update(gg[a, b].reshape(2, 1), R=RR[a, b])  # K = P⁻Hᵀ S⁻¹; x = x⁻ + K y; P = (I − K H) P⁻
                dbox = det_box[di:di + 1]
                pw, ph = pred_box[ti, 2] - pred_box[ti, 0], pred_box[ti, 3] - pred_box[ti, 1]
                dw, dh = dbox[0, 2] - dbox[0, 0], dbox[0, 3] - dbox[0, 1]
                consistent = (dw >= P.anchor_ratio * pw and dh >= P.anchor_ratio * ph) or tr.life.hits < P.life.n_init + 2
                s_new = self._metric_size(dbox, feet[a, b][None])[0]
                cut = self._cut_scale(dbox)[0] > 1
                # a blob cut by the border shows only part of the vehicle: the size may only grow
                s_new = np.where(cut, np.maximum(s_new, tr.size_m), s_new)
                if consistent and np.all(np.isfinite(s_new)):
                    tr.size_m = (1 - P.size_smoothing) * tr.size_m + P.size_smoothing * s_new
        matched_t = {ti for ti, _ in matches}
        matched_d = {di for _, di in matches}
        for ti, di in matches:
            t = self._tracks[ti]
            moved = np.linalg.norm(foot_of_box(det_box[di:di + 1])[0] - t.birth_foot_px) >= P.min_confirm_motion_px
            t.life.hit(self._ids, may_confirm=bool(moved))
        max_hold = int(round(P.stopped_hold_s * self.fps))
        for i, t in enumerate(self._tracks):
            if t.grouped:
                t.life.hit(self._ids)
            elif i not in matched_t:
                speed = float(np.hypot(t.kf.x[2, 0], t.kf.x[3, 0]))
                if t.life.confirmed and t.life.misses == 0 and speed < P.stopped_speed_mps and t.life.held < max_hold:
                    t.life.hold()  # stopped: fading into the background, not gone
                    t.kf.x[2:, 0] = 0.0
                else:
                    t.life.miss()

        # 6. births from blobs no confirmed track claims
        births = [di for di in np.nonzero(alive & ~grouped_det)[0] if di not in matched_d]
        if births and confirmed.any():
            claimed = box_overlap_fraction(det_box[births], pred_box[confirmed]).max(axis=1) >= 0.5
            births = [di for di, c in zip(births, claimed) if not c]
        for di in births:
            self._birth(det, det_box[di], di)

        # deaths: too many misses, or the prediction has left the image
        W, H = self.camera.width, self.camera.height
        if self._tracks:
            xy = np.array([t.kf.x[:2, 0] for t in self._tracks])
            uv, z = self.camera.project(np.column_stack([xy, np.zeros(len(xy))]))
            with np.errstate(invalid="ignore"):
                outside = ~np.all(np.isfinite(uv), axis=1) | (z <= 0) | (uv[:, 0] < -20) | (uv[:, 0] > W + 20) \
                    | (uv[:, 1] > H + 20)
            self._tracks = [t for t, out in zip(self._tracks, outside) if not t.life.dead and not (t.life.misses and out)]
        return self._output()

    def _update_grouped(self, tracks: list[_Track], pred_box: np.ndarray, group_box: np.ndarray) -> None:
        """Pseudo-measurements (one per track): its predicted box pushed sideways inside its group's blob."""
        w = pred_box[:, 2] - pred_box[:, 0]
        fits = w <= group_box[:, 2] - group_box[:, 0]
        # sideways only: an occluder hiding the blob's bottom must not lift the vehicle
        dx = np.where(fits, np.maximum(group_box[:, 0] - pred_box[:, 0], 0.0)
                      + np.minimum(group_box[:, 2] - pred_box[:, 2], 0.0), 0.0)
        foot = foot_of_box(pred_box + np.stack([dx, np.zeros_like(dx), dx, np.zeros_like(dx)], axis=1))
        g = self.camera.ground_point(foot)[:, :2]
        R = measurement_noise(self.camera, foot, self.params.motion) * self.params.group_noise_factor ** 2
        for tr, gi, Ri in zip(tracks, g, R):
            if np.all(np.isfinite(gi)):
                tr.kf.update(gi.reshape(2, 1), R=Ri)
            tr.grouped = True

    def _birth(self, det: Detections, bbox: np.ndarray, di: int) -> None:
        foot = foot_of_box(bbox)
        g = self.camera.ground_point(foot)[0, :2]
        if not np.all(np.isfinite(g)):
            return
        R = measurement_noise(self.camera, foot, self.params.motion, self._cut_scale(bbox[None]))[0]
        size = self._metric_size(bbox[None], foot)[0]
        life = LifeCycle(self.params.life)
        self._tracks.append(_Track(make_filter(g, R, self.dt, self.params.motion), life, size, foot[0]))

    def _output(self) -> list[Track]:
        boxes, _, _ = self._predicted_boxes()
        out = []
        W, H = self.camera.width, self.camera.height
        for t, b in zip(self._tracks, boxes):
            if not t.life.confirmed or t.life.misses > self.params.output_coast or not np.all(np.isfinite(b)):
                continue
            b = np.array([max(b[0], 0.0), max(b[1], 0.0), min(b[2], W), min(b[3], H)])
            if b[2] - b[0] < 1 or b[3] - b[1] < 1:
                continue
            x = t.kf.x[:, 0]
            out.append(Track(id=t.life.id, bbox=tuple(b), ground_xy_m=(x[0], x[1]), velocity_mps=(x[2], x[3])))
        return out


register(Kalman2D)
