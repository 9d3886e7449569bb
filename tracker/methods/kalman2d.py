"""``kalman2d``: the baseline — blobs tracked on the road plane with a
constant-velocity Kalman filter per vehicle.

Per frame (top to bottom, SORT-like; the numbers are :meth:`Kalman2D.update`'s
steps):

1. predict every track (F, Q of :mod:`tracker.kalman`) and draw its box;
2. detect blobs (background subtraction, :mod:`tracker.detect`) — or take the
   given detections' boxes as the blobs (``tracker run --detections``); the
   predicted boxes of slow confirmed tracks are kept out of the background
   model (*selective update*);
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
   hidden), the visible edge nearest the prediction fixes the foot; matched
   tracks are updated;
6. life-cycle: matched and grouped tracks are hit (confirmed after ``n_init``
   hits, once the blob has moved: ghosts of vehicles in the first frame do not
   move); a slow confirmed track that lost its blob is held in place
   (:class:`tracker.tracktable.HoldPolicy`); the others miss;
7. birth tentative tracks from the blobs no confirmed track claims;
8. delete after ``max_age`` misses or on leaving the image.

The tracks are a :class:`tracker.tracktable.GroundTrackTable`: the box of a
track is drawn from its state — the foot is the projection of (x, y, 0) and the
size is the track's *metric* size s = size_px · z / f (z = camera depth of the
foot), so boxes shrink and grow with distance.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from synth.camera import Camera

from ..association import GATE_CHI2_2DOF_99, LifeCycleParams, assign
from ..boxes import border_cut, box_from_foot, box_overlap_fraction, box_union, clip_boxes, foot_of_box, \
    px_box_from_index, push_inside
from ..detect import BlobDetector, Detections, DetectorParams
from ..detections import FrameDetections, boxes_to_blobs
from ..ground import GroundPlane
from ..kalman import MotionParams, mahalanobis_sq, measurement_noise
from ..registration import FrameRegistration, RegistrationParams
from ..track import Track
from ..tracktable import GroundTrackTable, HoldPolicy
from . import register
from .base import Method, ParamError

# box_from_foot, foot_of_box and index_box_to_px are tracker.boxes' (re-exported: they were defined here first)
__all__ = ["Kalman2D", "Kalman2DParams", "MovingCameraError", "box_from_foot", "foot_of_box"]

index_box_to_px = px_box_from_index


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
    camera_check : with its own detector, refuse a moving camera (:class:`MovingCameraError`): the
        first ``registration.probe_frames`` frames are registered (:mod:`tracker.registration`,
        ``auto``) and a camera found moving stops the run — background subtraction and the
        fixed road-plane model need a still camera (``features`` and ``klt`` register the frames).
        false: track anyway (the results are not meaningful)
    registration : the probe's parameters (only ``probe_frames``, ``static_px`` and the fit's matter)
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
    camera_check: bool = True
    registration: RegistrationParams = field(default_factory=RegistrationParams)

    def __post_init__(self) -> None:
        for name in ("gate_chi2", "group_overlap", "group_noise_factor", "anchor_ratio", "size_smoothing", "border_noise_factor"):
            if not float(getattr(self, name)) > 0:
                raise ValueError(f"kalman2d {name!r}: expected > 0, found {getattr(self, name)!r}")
        if int(self.output_coast) < 0:
            raise ValueError(f"kalman2d 'output_coast': expected ≥ 0, found {self.output_coast!r}")


class MovingCameraError(ParamError):
    """``kalman2d`` was given a video whose camera moves (it needs a still one)."""


class Kalman2D(Method):
    name = "kalman2d"
    summary = "background-subtraction blobs + ground-plane constant-velocity Kalman filter, Hungarian on Mahalanobis"
    Params = Kalman2DParams
    accepts_detections = True

    def __init__(self, camera: Camera, fps: float, params: Kalman2DParams | None = None):
        super().__init__(camera, fps, params)
        P = self.params
        self.detector = BlobDetector(camera, P.detector, self.fps)  # unused with given detections
        self.ground = GroundPlane(camera)
        self._f = np.array([camera.K[0, 0], camera.K[1, 1]])
        self.tracks = GroundTrackTable(P.life, HoldPolicy.from_seconds(P.stopped_speed_mps, P.stopped_hold_s, self.fps),
                                       self.dt, P.motion, self.ground, self._f)
        self._frame = 0  # the frame of the next update
        self._probe = FrameRegistration(P.registration, camera.width, camera.height) if P.camera_check else None

    # -- the loop ---------------------------------------------------------------
    def update(self, frame_bgr: np.ndarray, detections: FrameDetections | None = None) -> list[Track]:
        """See :meth:`Method.update`: call every frame; returns this frame's confirmed tracks.
        With ``detections`` (given for every frame) their boxes replace the blobs of step 2;
        a merged group is split by its box (the box's pixels stand for the blob's mask).

        The steps (the module's docstring says why):

        1. predict every track and draw its box;
        2. detect the blobs (or take the given boxes), sparing slow tracks' boxes;
        3. merge fragments: one blob per confirmed track;
        4. split merged blobs among the confirmed tracks they hold;
        5. assign the other blobs to the other tracks (Hungarian on Mahalanobis), update those;
        6. life-cycle: hit the matched and grouped, hold the stopped, miss the others;
        7. birth tentative tracks from the blobs nobody claims;
        8. delete the dead and those gone out of the image.
        """
        if detections is None and self._probe is not None:
            self._check_camera(frame_bgr)
        pred_box, confirmed = self._predict()  # 1
        det = self._detect(frame_bgr, detections, pred_box, confirmed)  # 2
        det_box, alive = self._merge_fragments(det.bbox_px.copy(), pred_box, confirmed)  # 3
        grouped, grouped_det = self._split_groups(det, det_box, alive, pred_box, confirmed)  # 4
        m_t, m_d = self._assign(det_box, pred_box, np.nonzero(~grouped)[0], np.nonzero(alive & ~grouped_det)[0])  # 5
        self._life_cycle(m_t, det_box[m_d], grouped)  # 6
        self._births(det_box, alive & ~grouped_det, m_d, pred_box[confirmed])  # 7
        self._deaths()  # 8
        self._frame += 1
        return self._output()

    def _check_camera(self, frame_bgr: np.ndarray) -> None:
        """Register the first frames (``auto``: until the camera is found still) and refuse a moving camera."""
        probe = self._probe
        probe.update(cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2GRAY))
        if probe.moving is False:
            self._probe = None  # still: no more registration
        elif probe.moving:
            raise MovingCameraError(
                f"kalman2d: the camera moves (by frame {self._frame} the image moved {probe.probe_shift_px:.1f} px, "
                f"more than registration.static_px = {probe.params.static_px}); its "
                "background subtraction and road-plane model need a still camera — use --method features or klt "
                "(they register the frames), or --param camera_check=false to track anyway")

    def _predict(self) -> tuple[np.ndarray, np.ndarray]:
        """Step 1: x⁻ = F x;  P⁻ = F P Fᵀ + Q (every track); the predicted boxes (T, 4) and
        which tracks are confirmed (T,) as the frame starts."""
        self.tracks.predict()
        pred_box, _, _ = self.tracks.boxes()
        return pred_box, self.tracks.confirmed

    def _detect(self, frame_bgr: np.ndarray, detections: FrameDetections | None, pred_box: np.ndarray,
                confirmed: np.ndarray) -> Detections:
        """Step 2: the blobs of this frame.  Selective update: slow confirmed vehicles are not
        learnt into the background model."""
        if detections is not None:  # given detections: their boxes are the blobs (no feedback to a background model)
            return boxes_to_blobs(detections, self.camera, self.ground)
        P, tr = self.params, self.tracks
        slow = confirmed & (tr.speed() < P.freeze_speed_mps)
        slow &= np.all(np.isfinite(pred_box), axis=1)
        # … once seen travelling (a track that never went anywhere may be a ghost: freezing it would keep it)
        slow &= np.linalg.norm(tr.x[:, :2] - tr.birth_xy_m, axis=1) >= P.freeze_min_travel_m
        # ghost healing spares confirmed vehicles, except those born on the first frames, whose
        # blobs carry their own ghost (where they stood in the frame that initialised the model)
        spare = confirmed & (tr.birth_frame > P.detector.warmup_frames + 1)
        return self.detector(frame_bgr, pred_box[slow] if slow.any() else None, pred_box[spare])

    def _merge_fragments(self, det_box: np.ndarray, pred_box: np.ndarray,
                         confirmed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Step 3: blobs mostly inside one confirmed track's predicted box (and no other's)
        become one blob, their union.  Returns the boxes (D, 4) and which blobs remain (D,)."""
        alive = np.ones(len(det_box), dtype=bool)
        if not (len(det_box) and confirmed.any()):
            return det_box, alive
        inside = box_overlap_fraction(det_box, pred_box) >= 0.6  # (D, T) blob mostly inside a prediction
        inside[:, ~confirmed] = False
        single = inside.sum(1) == 1
        owner = np.where(single, inside.argmax(1), -1)
        for ti in np.nonzero(np.bincount(owner[single], minlength=len(pred_box)) > 1)[0]:
            frag = np.nonzero(owner == ti)[0]
            det_box[frag[0]] = box_union(det_box[frag])
            alive[frag[1:]] = False
        return det_box, alive

    def _split_groups(self, det: Detections, det_box: np.ndarray, alive: np.ndarray, pred_box: np.ndarray,
                      confirmed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Step 4: blobs holding ≥ 2 confirmed predictions are split among them
        (:meth:`_split_group`).  Returns which tracks (T,) and which blobs (D,) were grouped."""
        grouped = np.zeros(len(pred_box), dtype=bool)
        grouped_det = np.zeros(len(det_box), dtype=bool)
        if not (len(det_box) and confirmed.sum() >= 2):
            return grouped, grouped_det
        cover = box_overlap_fraction(pred_box, det_box) >= self.params.group_overlap  # (T, D)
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
        return grouped, grouped_det

    def _assign(self, det_box: np.ndarray, pred_box: np.ndarray, free_t: np.ndarray,
                free_d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Step 5: Hungarian assignment of blobs ``free_d`` to tracks ``free_t`` on the squared
        Mahalanobis distance of the pair's anchored foot, gated; the matched tracks are updated
        and their sizes smoothed.  Returns the matched tracks and blobs (M,), (M,)."""
        P, tr = self.params, self.tracks
        if not (free_t.size and free_d.size):
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        Tn, Dn = free_t.size, free_d.size
        feet = self._anchored_feet(pred_box[free_t], det_box[free_d])  # (T, D, 2)
        flat = feet.reshape(-1, 2)
        scale = np.broadcast_to(self._cut_scale(det_box[free_d])[None], (Tn, Dn, 2))
        gg = self.ground.point(flat).reshape(Tn, Dn, 2)
        RR = measurement_noise(self.ground, flat, P.motion, scale.reshape(-1, 2)).reshape(Tn, Dn, 2, 2)
        # d²_ij = yᵀ S⁻¹ y, y = z_ij − H x_i, S = H P_i Hᵀ + R_ij (the pair's own anchored foot)
        cost = mahalanobis_sq(tr.x[free_t], tr.P[free_t], gg, RR)
        cost[~np.isfinite(cost)] = np.inf
        m, _, _ = assign(cost, P.gate_chi2)
        if not m:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        a_i = np.array([a for a, _ in m])
        b_i = np.array([b for _, b in m])
        m_t, m_d = free_t[a_i], free_d[b_i]
        # K = P⁻Hᵀ S⁻¹;  x = x⁻ + K y;  P = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ
        tr.update(m_t, gg[a_i, b_i], RR[a_i, b_i])
        self._update_sizes(m_t, pred_box[m_t], det_box[m_d], feet[a_i, b_i])
        return m_t, m_d

    def _life_cycle(self, m_t: np.ndarray, matched_box: np.ndarray, grouped: np.ndarray) -> None:
        """Step 6: the matched tracks ``m_t`` (their blobs ``matched_box``) are hit — confirmed
        only once the blob's foot has moved from their birth; the grouped are hit; the others
        are held (stopped vehicles) or miss."""
        tr = self.tracks
        moved = np.linalg.norm(foot_of_box(matched_box) - tr.birth_px[m_t], axis=1) >= self.params.min_confirm_motion_px
        tr.hit(m_t, may_confirm=moved)
        unmatched = np.ones(len(tr), dtype=bool)
        unmatched[m_t] = False
        tr.hit(np.nonzero(unmatched & grouped)[0])  # split from a merged blob: seen, though not alone
        coasting = np.nonzero(unmatched & ~grouped)[0]
        tr.coast(coasting, tr.speed()[coasting])

    def _births(self, det_box: np.ndarray, free: np.ndarray, m_d: np.ndarray, confirmed_box: np.ndarray) -> None:
        """Step 7: tentative tracks from the blobs ``free`` (D,) bool that were not matched
        (``m_d``), unless one lies half inside a confirmed track's predicted box (``confirmed_box``)."""
        births = free.copy()
        births[m_d] = False
        if births.any() and len(confirmed_box):
            births[births] = box_overlap_fraction(det_box[births], confirmed_box).max(axis=1) < 0.5
        if not births.any():
            return
        bbox = det_box[births]
        foot = foot_of_box(bbox)
        g = self.ground.point(foot)
        ok = np.all(np.isfinite(g), axis=1)
        if not ok.any():
            return
        bbox, foot, g = bbox[ok], foot[ok], g[ok]
        R = measurement_noise(self.ground, foot, self.params.motion, self._cut_scale(bbox))
        self.tracks.add(self._frame, foot, g, R, self._metric_size(bbox, foot))

    def _deaths(self) -> None:
        """Step 8: delete after too many misses, or once a coasting prediction has left the image."""
        if not len(self.tracks):
            return
        W, H = self.camera.width, self.camera.height
        uv, z = self.ground.project(self.tracks.x[:, :2])
        with np.errstate(invalid="ignore"):
            outside = ~np.all(np.isfinite(uv), axis=1) | (z <= 0) | (uv[:, 0] < -20) | (uv[:, 0] > W + 20) \
                | (uv[:, 1] > H + 20)
        self.tracks.bury(outside)

    def _output(self) -> list[Track]:
        boxes, _, _ = self.tracks.boxes()
        boxes = clip_boxes(boxes, self.camera.width, self.camera.height)
        with np.errstate(invalid="ignore"):
            show = np.all(np.isfinite(boxes), axis=1) & (boxes[:, 2] - boxes[:, 0] >= 1) & (boxes[:, 3] - boxes[:, 1] >= 1)
        show &= self.tracks.reported(self.params.output_coast)
        bbox_px, x = px_box_from_index(boxes), self.tracks.x
        return [Track(id=self.tracks.life[i].id, bbox=tuple(bbox_px[i].tolist()), ground_xy_m=(x[i, 0], x[i, 1]),
                      velocity_mps=(x[i, 2], x[i, 3])) for i in np.nonzero(show)[0].tolist()]

    # -- geometry -------------------------------------------------------------
    def _metric_size(self, bbox: np.ndarray, foot_px: np.ndarray) -> np.ndarray:
        """(N, 2) metric sizes of boxes with feet ``foot_px``:  s = (w, h) · z / f."""
        z = self.ground.depth(foot_px)
        wh = np.column_stack([bbox[:, 2] - bbox[:, 0], bbox[:, 3] - bbox[:, 1]])
        return wh * z[:, None] / self._f

    def _cut_scale(self, det_box: np.ndarray) -> np.ndarray:
        """(D, 2) pixel-noise scale (s_u, s_v) of each blob's foot: ``border_noise_factor``
        on an axis whose edge is cut by the image border (left/right: u; bottom: v)."""
        return np.where(border_cut(det_box, self.camera.width, self.camera.height), self.params.border_noise_factor, 1.0)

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

    def _update_sizes(self, rows: np.ndarray, pred_box: np.ndarray, det_box: np.ndarray, feet: np.ndarray) -> None:
        """Smooth the metric sizes of matched tracks ``rows`` towards their blobs' (when the blob
        shows the whole vehicle: not much smaller than predicted, or a young track)."""
        P, tr = self.params, self.tracks
        pw, ph = pred_box[:, 2] - pred_box[:, 0], pred_box[:, 3] - pred_box[:, 1]
        dw, dh = det_box[:, 2] - det_box[:, 0], det_box[:, 3] - det_box[:, 1]
        young = tr.age[rows] < P.size_free_s * self.fps
        consistent = ((dw >= P.anchor_ratio * pw) & (dh >= P.anchor_ratio * ph)) | young
        s_old = tr.size_m[rows]
        s_new = self._metric_size(det_box, feet)
        # a blob cut by the border shows only part of the vehicle: the size may only grow
        s_new = np.where(self._cut_scale(det_box) > 1, np.maximum(s_new, s_old), s_new)
        ok = consistent & np.all(np.isfinite(s_new), axis=1)
        # s = (1 − a) s + a s_new
        tr.size_m[rows[ok]] = (1 - P.size_smoothing) * s_old[ok] + P.size_smoothing * s_new[ok]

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
        P, tr = self.params, self.tracks
        pushed = push_inside(pred_box, group_box)
        foot = foot_of_box(pushed)
        # the track in front of each group: largest predicted foot row
        nearest = np.zeros(len(rows), dtype=bool)
        for d in np.unique(det_idx).tolist():
            members = np.nonzero(det_idx == d)[0]
            nearest[members[np.argmax(pred_box[members, 3])]] = True
        foot[:, 1] = self._group_foot_rows(pushed, pred_box[:, 3] - pred_box[:, 1], det_idx, group_box, nearest,
                                           labels_work, foot[:, 1])
        g = self.ground.point(foot)
        R = measurement_noise(self.ground, foot, P.motion) * P.group_noise_factor ** 2
        # gate: d² = yᵀ S⁻¹ y ≤ χ²,  y = z − H x⁻,  S = H P⁻ Hᵀ + R  (one measurement per track)
        d2 = mahalanobis_sq(tr.x[rows], tr.P[rows], g[:, None], R[:, None])[:, 0]
        ok = np.all(np.isfinite(g), axis=1) & (d2 <= P.gate_chi2)
        tr.update(rows[ok], g[ok], R[ok])

    def _group_foot_rows(self, box: np.ndarray, h: np.ndarray, det_idx: np.ndarray, group_box: np.ndarray,
                         nearest: np.ndarray, labels_work: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(M,) the foot row v of each grouped track from the blob's pixels in its columns of
        ``box`` (M, 4): the bottom of them for the ``nearest``, their top plus the track's height
        ``h`` for the others; ``v`` where the track's columns hold none of its blob."""
        v = v.copy()
        s = labels_work.shape[1] / self.camera.width  # working scale → full resolution
        for m in range(len(box)):
            gb = group_box[m]
            c1 = int(np.floor(max(box[m, 0], gb[0]) * s))
            c2 = int(np.ceil(min(box[m, 2], gb[2]) * s))
            r1, r2 = int(np.floor(gb[1] * s)), int(np.ceil(gb[3] * s))
            if c2 <= c1 or r2 <= r1:
                continue
            occupied = np.nonzero(np.any(labels_work[r1:r2, c1:c2] == det_idx[m] + 1, axis=1))[0]
            if occupied.size == 0:
                continue
            if nearest[m]:
                v[m] = (r1 + occupied[-1] + 1) / s - 1  # v = bottom of its pixels
            else:
                v[m] = (r1 + occupied[0]) / s + h[m] - 1  # v = top of its pixels + predicted h
        return v


register(Kalman2D)
