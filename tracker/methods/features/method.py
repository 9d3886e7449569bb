"""``features``: the feature-point vehicle tracker of Roberts 2008 (§2, Fig. 1).

Per frame t (the numbers are :meth:`Features.update`'s steps):

1. register the frame to the previous one (:mod:`tracker.registration`; a still camera skips it);
2. three-frame change detection on I_{t−2}, I_{t−1}, I_t registered to I_{t−1}, cleaned by
   morphology sized from the expected vehicle size: the moving regions of frame t−1
   (:mod:`.change`);
3. which vehicles own which regions, by the regions under their points (:mod:`.grouping`);
4. feature (re)selection on I_{t−1} (§2.1, §2.3): on the first frame with a mask and every
   ``reselect_every`` frames, each vehicle alone in its region recovers as many points as it
   lost (Harris quality over 5×5 above ``tau_c``, ``spacing_px`` apart, inside the region,
   ``margin_px`` from the border: :mod:`.harris`); a region no vehicle owns is re-acquired by
   a coasting vehicle whose predicted box it overlaps, or becomes a new vehicle;
5. SSD tracking of every point from I_{t−1} into I_t (§2.2, :mod:`.ssd`): 7×7 window, the
   search area centred on the constant-velocity prediction (the camera's motion undone):
   ``search_first_px`` for a point without history, ``search_px`` after; a point whose best
   SSD exceeds ``tau_ssd`` is dropped;
6. each vehicle moves by its points' median displacement; points moving unlike it are dropped;
7. boxes: a vehicle alone in its regions takes their box (moved on by its motion, t−1 → t);
   in a merged region (vehicles passing) its own box moved by its points, pushed inside the
   region; without a region (a stopped vehicle) its box moved by its points;
8. life-cycle: a vehicle with ``min_points`` points is hit, one without misses and coasts;
   the dead and those that left the image are deleted.

Ids: a vehicle gets its id when confirmed (``life.n_init`` frames with points) and keeps it
while it has points (or coasts, up to ``life.max_age`` frames).
"""
from __future__ import annotations

from collections import Counter

import cv2
import numpy as np

from synth.camera import Camera

from ...association import assign
from ...boxes import box_centre, box_iou, clip_boxes, foot_of_box, px_box_from_index, push_inside
from ...registration import FrameRegistration, warp_to
from ...track import Track
from ...tracktable import BoxTrackTable, HoldPolicy
from .. import register
from ..base import Method
from .change import ChangeMask, ChangeRegions, three_frame_change
from .grouping import FeaturePoints, coherent_motion, ownership
from .harris import harris_quality, select_features
from .params import FeaturesParams
from .slow import SlowChange
from .ssd import ssd_search

__all__ = ["Features", "FeaturesParams"]

#: the slow movers' change stays this fraction of ``vehicle_size_m`` away from tracked vehicles' boxes
#: (:mod:`.slow`): the place a car just left touches its box; a vehicle in the next lane is further
OCCUPIED_PAD_FRACTION = 0.2


class Features(Method):
    name = "features"
    summary = "Roberts 2008: Harris features in a three-frame change mask, SSD-tracked, grouped into vehicles"
    Params = FeaturesParams

    def __init__(self, camera: Camera, fps: float, params: FeaturesParams | None = None):
        super().__init__(camera, fps, params)
        P = self.params
        L = P.vehicle_size_m
        self.registration = FrameRegistration(P.registration, camera.width, camera.height)
        self.change = ChangeMask(camera, P.open_fraction * L, P.close_fraction * L, P.min_area_fraction * L * L)
        self.change_moving = ChangeMask(camera, P.open_fraction * L, P.close_fraction_moving * L,
                                        P.min_area_fraction * L * L)
        self.slow = (SlowChange(P.slow_stride, self.change.ppm_row, P.split_area_fraction * L * L, P.slow_max_overlap)
                     if P.slow_stride > 0 else None)
        self.tracks = BoxTrackTable(P.life, HoldPolicy(0.0, 0))
        self.points = FeaturePoints()
        self._off_mask_frames = int(round(P.off_mask_s * self.fps))
        self._stopped_frames = int(round(P.stopped_hold_s * self.fps))
        self._target: dict[int, int] = {}  # vehicle key → the points it had at its last (re)selection
        self._grey: list[np.ndarray] = []  # I_{t−2}, I_{t−1} (float32, as given: feature selection)
        self._H_prev: np.ndarray | None = None  # H_{t−1 ← t−2}
        self._H_now: np.ndarray | None = None  # H_{t ← t−1}
        self._frame = 0
        self._seen: list[np.ndarray] = []  # the same two frames as compared (smoothed when moving)
        self._seen_smoothed = False
        self._colour: list[np.ndarray] = []  # the same two frames in colour (change detection; [] if grey)
        self._raw_colour: list[np.ndarray] = []  # … unsmoothed (re-smoothed when the camera is found moving)
        self._selected_once = False
        self.regions: ChangeRegions | None = None  # frame t−1's regions (for inspection)
        self.dropped: Counter = Counter()  # points dropped, by reason (for inspection)

    def feature_points_px(self) -> np.ndarray:
        """(N, 2) float32: this frame's feature points (x, y), every vehicle's."""
        return self.points.xy.copy()

    # -- the loop -------------------------------------------------------------------
    def update(self, frame_bgr: np.ndarray, detections=None) -> list[Track]:
        """See :meth:`Method.update`: call every frame, in order; returns this frame's confirmed vehicles.

        1. register; 2. change regions of t−1; 3. ownership; 4. (re)selection on I_{t−1};
        5. SSD tracking into I_t; 6. coherent motion; 7. boxes; 8. life-cycle and deaths.
        """
        grey = cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2GRAY).astype(np.float32)
        H = self.registration.update(grey.astype(np.uint8))  # 1: H_{t ← t−1} (None: no motion)
        self._H_now = H
        seen = self._smooth(grey)
        use_colour = self.params.change_colour and self.registration.moving is True  # a moving camera's
        colour = self._smooth(frame_bgr.astype(np.float32)) if use_colour else None
        if self._seen and (self.registration.moving is True) != self._seen_smoothed:
            self._seen = [self._smooth(g) for g in self._grey]  # the camera was just found moving
            self._colour = [self._smooth(c.astype(np.float32)) for c in self._raw_colour] if use_colour else []
            if self.slow is not None:
                self.slow.reset()
        self._seen_smoothed = self.registration.moving is True
        if len(self._grey) == 2:
            regions = self._regions(seen if colour is None else colour, H)  # 2
            self.regions = regions
            rows = self.tracks.rows_of(self.points.owner)
            labels = self.points.labels_under(regions.labels)
            # a point off the mask while its vehicle's other points are on it has slid onto the background
            # (dropped after off_mask_s); a vehicle with every point off the mask has stopped: its points
            # track by SSD alone (§2.2 needs no change), for up to stopped_hold_s
            on = labels > 0
            seen_moving = np.isin(self.points.owner, self.points.owner[on])
            self.points.off = np.where(on, 0, self.points.off + seen_moving)
            self.points.still = np.where(on, 0, self.points.still + ~seen_moving)
            keep = (self.points.off <= self._off_mask_frames) & (self.points.still <= self._stopped_frames)
            self.dropped["off_mask"] += int(np.count_nonzero(~keep))
            self.points.keep(keep)
            rows, labels = rows[keep], labels[keep]
            owns = ownership(rows, labels, len(self.tracks), len(regions), self.params.min_points,
                             self.params.own_fraction)  # 3
            if self.params.split_area_fraction > 0:
                owns = self._split(rows, labels, owns, regions)
            if self.params.join_gap_fraction > 0:
                owns = self._join(regions, owns)
            owns = self._reselect(regions, owns)  # 4
            self._track_points(seen, H)  # 5
            vel = self._motion()  # 6
            hit = self._boxes(regions, owns, vel)  # 7
            self._life_cycle(hit)  # 8
        elif self._grey:
            self._track_points(seen, H)
        self._H_prev = H
        self._grey = (self._grey + [grey])[-2:]
        self._seen = (self._seen + [seen])[-2:]
        self._raw_colour = (self._raw_colour + [frame_bgr.copy()])[-2:]
        if colour is not None:
            self._colour = (self._colour + [colour])[-2:]
        if self.slow is not None:
            self.slow.push(seen if colour is None else colour, H)
        self._frame += 1
        return self._output()

    def _regions(self, grey: np.ndarray, H: np.ndarray | None) -> ChangeRegions:
        """Step 2: D_{t−1} from I_{t−2}, I_{t−1}, I_t, the outer two registered to I_{t−1}
        (colour frames with ``change_colour``)."""
        g2, g1 = self._seen if grey.ndim == 2 else self._colour
        size = (self.camera.width, self.camera.height)
        a = warp_to(g2, self._H_prev, size)  # I_{t−2} → t−1:  H_{t−1←t−2}
        c = warp_to(grey, None if H is None else np.linalg.inv(H), size)  # I_t → t−1:  H_{t←t−1}⁻¹
        tau_d = self.params.tau_d_moving if self.registration.moving else self.params.tau_d
        clean = self.change_moving.clean if self.registration.moving else self.change.clean
        one_frame = three_frame_change(a, g1, c, tau_d, self.params.change_rule)
        regions = clean(one_frame)
        if self.slow is None:
            return regions
        both = self.slow.add(one_frame, tau_d, clean, regions, self._occupied())  # the slow movers (:mod:`.slow`)
        return regions if both is one_frame else clean(both)

    def _occupied(self) -> np.ndarray:
        """(h, w) bool: the vehicles' boxes at t−1, each grown by :data:`OCCUPIED_PAD_FRACTION` · L."""
        W, H = self.camera.width, self.camera.height
        out = np.zeros((H, W), bool)
        b = self.tracks.box
        if not len(b):
            return out
        pad = (OCCUPIED_PAD_FRACTION * self.params.vehicle_size_m * self._ppm_at(b[:, 3]))[:, None]
        g = np.c_[np.floor(b[:, :2] - pad), np.ceil(b[:, 2:] + pad)]
        g = np.clip(g, 0, [W, H, W, H]).astype(int)
        for x1, y1, x2, y2 in g:  # one per vehicle
            out[y1:y2, x1:x2] = True
        return out

    def _smooth(self, grey: np.ndarray) -> np.ndarray:
        """The frame change detection and SSD compare: a moving camera's Gaussian-smoothed by ``blur_px``."""
        s = self.params.blur_px
        return cv2.GaussianBlur(grey, (0, 0), s) if s > 0 and self.registration.moving else grey

    def _split(self, rows: np.ndarray, labels: np.ndarray, owns: np.ndarray, regions: ChangeRegions) -> np.ndarray:
        """A vehicle owning several regions whose union covers more than ``split_area_fraction`` · L²
        of road holds two vehicles (born together from one merged region: two cars entering side by
        side): it keeps the region with most of its points and lets go of its points in the others,
        which are then free to be born as their own vehicles.  (A near vehicle whose change region
        falls in two pieces, front and back, covers less and is left whole.)"""
        many = np.nonzero(owns.sum(axis=1) > 1)[0]
        if not many.size:
            return owns
        # the union box of each vehicle's regions, in metres² of road at its foot row
        L = self.params.vehicle_size_m
        many = many[self._area_m2(owned_union(owns[many], regions.bbox_px)) > self.params.split_area_fraction * L * L]
        if not many.size:
            return owns
        counts = np.zeros((owns.shape[0], owns.shape[1] + 1), np.int64)  # n(v, c), label 0: off the mask
        np.add.at(counts, (rows, labels), 1)
        best = np.argmax(np.where(owns, counts[:, 1:], -1), axis=1)  # (V,) each vehicle's main region
        # a point of a multi-region vehicle on the mask outside its vehicle's main region lets go
        drop = np.isin(rows, many) & (labels > 0) & (labels - 1 != best[rows])
        self.dropped["split"] += int(np.count_nonzero(drop))
        self.points.keep(~drop)
        owns = owns.copy()
        owns[many] = False
        owns[many, best[many]] = True
        return owns

    def _join(self, regions: ChangeRegions, owns: np.ndarray) -> np.ndarray:
        """A flat-shaded vehicle moving along its length changes only at its two ends: its change
        region falls in two pieces, and its points hold one.  A region nobody owns within
        ``join_gap_fraction`` · L of a vehicle's own regions joins them when together they cover at
        most ``split_area_fraction`` · L² of road (a vehicle's size, not two): the per-vehicle closing
        the mask's own (smaller on a moving camera) does not do."""
        solo = np.nonzero(owns.any(axis=1))[0]
        free = np.nonzero(~owns.any(axis=0))[0]
        if not solo.size or not free.size:
            return owns
        rb = regions.bbox_px
        o = owns[solo]
        # each vehicle's union box u (S, 4) and every free region f (F, 4)
        u = owned_union(o, rb)
        f = rb[free]
        # the gap between boxes: max over axes of max(0, f₁ − u₂, u₁ − f₂)
        gap = np.maximum(np.maximum(0, np.maximum(f[None, :, 0] - u[:, None, 2], u[:, None, 0] - f[None, :, 2])),
                         np.maximum(0, np.maximum(f[None, :, 1] - u[:, None, 3], u[:, None, 1] - f[None, :, 3])))
        merged = np.stack([np.minimum(u[:, None, 0], f[None, :, 0]), np.minimum(u[:, None, 1], f[None, :, 1]),
                           np.maximum(u[:, None, 2], f[None, :, 2]), np.maximum(u[:, None, 3], f[None, :, 3])], axis=2)
        L = self.params.vehicle_size_m
        ppm = self._ppm_at(merged[..., 3])
        ok = (gap <= self.params.join_gap_fraction * L * ppm) & (self._area_m2(merged) <= self.params.split_area_fraction * L * L)
        # each free region joins at most one vehicle (the nearest)
        ok &= gap == np.where(ok, gap, np.inf).min(axis=0, keepdims=True)
        ok &= np.cumsum(ok, axis=0) == 1
        owns = owns.copy()
        si, fi = np.nonzero(ok)
        owns[solo[si], free[fi]] = True
        return owns

    def _ppm_at(self, y2: np.ndarray) -> np.ndarray:
        """Pixels per metre of road at the rows above the exclusive bottoms ``y2`` (a box's foot)."""
        return self.change.ppm_row[np.clip(np.asarray(y2).astype(int) - 1, 0, self.camera.height - 1)]

    def _area_m2(self, boxes: np.ndarray) -> np.ndarray:
        """(…,) the road area of boxes (…, 4) in metres², at each box's foot row: w h / ppm²."""
        return (boxes[..., 2] - boxes[..., 0]) * (boxes[..., 3] - boxes[..., 1]) / self._ppm_at(boxes[..., 3]) ** 2

    def _reselect(self, regions: ChangeRegions, owns: np.ndarray) -> np.ndarray:
        """Step 4: on the first frame with a mask and every ``reselect_every`` frames, recover lost
        points in regions a vehicle owns alone; then and every ``births_every`` frames, re-acquire
        or give birth from unowned regions.
        Returns the ownership with the new owners (a row per vehicle born)."""
        P = self.params
        first = not self._selected_once
        refill = first or (P.reselect_every > 0 and self._frame % P.reselect_every == 0)
        births = refill or (P.births_every > 0 and self._frame % P.births_every == 0)
        n_owners = owns.sum(axis=0)
        if not len(regions) or not (refill or (births and not n_owners.all())):
            return owns
        self._selected_once = True
        C = harris_quality(self._grey[1].astype(np.uint8), P.harris_window_px, P.harris_k)
        # every candidate of the mask at once, best first; each region takes its best ones
        cand = select_features(C, P.tau_c, P.spacing_px, P.margin_px, regions.labels > 0, self.points.xy)
        ij = cand.astype(np.int64)
        cand_label = regions.labels[ij[:, 1], ij[:, 0]] if len(cand) else np.zeros(0, np.int32)
        keys = self.tracks.key
        for r, c in zip(*np.nonzero(owns & (n_owners == 1)[None, :] & (P.refill and refill))):
            self._select_into(cand[cand_label == c + 1], int(keys[r]))
        free = np.nonzero(n_owners == 0)[0]
        if free.size:
            owns = self._reacquire_or_birth(cand, cand_label, regions, owns, free)
        return owns

    def _select_into(self, cand: np.ndarray, key: int) -> int:
        """Give vehicle ``key`` its best candidates ``cand`` (M, 2), up to as many points as it
        lost since its last selection (the paper's "recover as many features as we lost");
        returns how many."""
        have = int(np.count_nonzero(self.points.owner == key))
        want = self._target.get(key, self.params.max_points) - have
        if want <= 0 or not len(cand):
            return 0
        self.points.add(cand[:want], key)
        return min(want, len(cand))

    def _reacquire_or_birth(self, cand: np.ndarray, cand_label: np.ndarray, regions: ChangeRegions,
                            owns: np.ndarray, free: np.ndarray) -> np.ndarray:
        """Unowned regions: a vehicle owning no region (coasting, or its points off the mask) whose predicted box overlaps one
        takes it (IoU, Hungarian) and new points in it; a region with ``min_points`` candidates
        and no taker is born as a tentative vehicle."""
        P, tr = self.params, self.tracks
        # takers: the vehicles that own no region (coasting, or their points off the mask)
        coasting = np.nonzero(~owns.any(axis=1))[0]
        taken: dict[int, int] = {}
        if coasting.size:
            iou = box_iou(tr.predicted_boxes()[coasting], regions.bbox_px[free])
            m, _, _ = assign(1.0 - iou, 1.0 - P.reacquire_iou)
            taken = {int(free[b]): int(coasting[a]) for a, b in m}
        for c in free.tolist():
            mine = cand[cand_label == c + 1]
            if len(mine) < P.min_points:
                continue
            if c not in taken:
                taken[c] = int(tr.add(self._frame, regions.bbox_px[c:c + 1])[0])
                owns = np.vstack([owns, np.zeros((1, owns.shape[1]), dtype=bool)])
            key = int(tr.key[taken[c]])
            self._target[key] = P.max_points
            self._select_into(mine, key)
            owns[taken[c], c] = True
        return owns

    def _track_points(self, grey: np.ndarray, H: np.ndarray | None) -> None:
        """Step 5: SSD search of every point of I_{t−1} in I_t around its prediction
        x̂ = H x + d (d: its last own motion; none yet: its vehicle's, and the large search area);
        drop those whose best E exceeds ``tau_ssd`` or that leave the image's margin."""
        P, pts = self.params, self.points
        if not len(pts):
            return
        prev = self._seen[-1]
        # x_H = H_{t←t−1} x  (the camera's motion undone)
        xh = pts.xy.astype(np.float64)
        if H is not None:
            q = np.c_[xh, np.ones(len(xh))] @ H.T
            xh = q[:, :2] / q[:, 2:3]
        fresh = ~np.isfinite(pts.disp[:, 0])
        vel = self.tracks.vel_px[self.tracks.rows_of(pts.owner)]
        d = np.where(fresh[:, None], vel, pts.disp)
        pred = xh + d
        new = np.zeros_like(pts.xy)
        E = np.zeros(len(pts))
        for sel, radius in ((fresh, P.search_first_px), (~fresh, P.search_px)):
            if sel.any():
                new[sel], E[sel] = ssd_search(prev, grey, pts.xy[sel], pred[sel], radius, P.ssd_window_px)
        d_new = new.astype(np.float64) - xh  # own motion: x_t − H x_{t−1}
        # constant velocity: ‖d_t − d_{t−1}‖ ≤ max(max_accel_px, ½ ‖d_{t−1}‖), else it jumped to another surface
        jump = ~fresh & (np.linalg.norm(d_new - pts.disp, axis=1)
                         > np.maximum(P.max_accel_px, 0.5 * np.linalg.norm(np.nan_to_num(pts.disp), axis=1)))
        pts.disp, pts.xy, pts.ssd = d_new, new, E
        W, Hh, m = self.camera.width, self.camera.height, P.margin_px
        inside = (new[:, 0] >= m) & (new[:, 0] <= W - 1 - m) & (new[:, 1] >= m) & (new[:, 1] <= Hh - 1 - m)
        ok = (E <= P.tau_ssd) & inside & ~jump
        self.dropped["ssd"] += int(np.count_nonzero(E > P.tau_ssd))
        self.dropped["jump"] += int(np.count_nonzero(jump & (E <= P.tau_ssd)))
        self.dropped["border"] += int(np.count_nonzero(~inside & (E <= P.tau_ssd) & ~jump))
        pts.keep(ok)

    def _motion(self) -> np.ndarray:
        """Step 6: (V, 2) each vehicle's displacement t−1 → t in image pixels (the median of its
        points', camera motion included); its points moving unlike it are dropped."""
        tr, pts = self.tracks, self.points
        rows = tr.rows_of(pts.owner)
        own, has, outlier = coherent_motion(rows, pts.disp, len(tr), self.params.outlier_px)
        pts.keep(~outlier)
        self.dropped["outlier"] += int(np.count_nonzero(outlier))
        tr.vel_px[has] = own[has]
        # a box's image motion: its own plus the camera's at its centre, H c − c
        c = box_centre(tr.box)
        if self._H_now is None or not len(c):
            return tr.vel_px.copy()
        q = np.c_[c, np.ones(len(c))] @ self._H_now.T
        return tr.vel_px + (q[:, :2] / q[:, 2:3] - c)

    def _boxes(self, regions: ChangeRegions, owns: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """Step 7: this frame's box of every vehicle; returns (V,) bool: hit (has ``min_points`` points)."""
        tr = self.tracks
        shift = np.concatenate([vel, vel], axis=1)
        n_owners = owns.sum(axis=0)
        pred = tr.box + shift
        for r in range(len(tr)):
            mine = np.nonzero(owns[r])[0]
            if not mine.size:
                tr.box[r] = pred[r]
                continue
            rb = regions.bbox_px[mine]
            union = np.array([rb[:, 0].min(), rb[:, 1].min(), rb[:, 2].max(), rb[:, 3].max()])
            if self.params.change_rule == "or":  # the region swept t−2 … t: the box at t−1 grown by |d|
                union += np.r_[self._sweep(r), -self._sweep(r)]
            union += shift[r]
            shared = mine[n_owners[mine] >= 2]
            tr.box[r] = push_inside(pred[r], union)[0] if shared.size else self._settled(pred[r], union)
        hit = self.points.count(tr.key) >= self.params.min_points
        if self.params.point_pad_fraction > 0:
            self._hug_points(hit)
        return hit

    def _hug_points(self, hit: np.ndarray) -> None:
        """A box reaches at most ``point_pad_fraction`` of a vehicle length (``vehicle_size_m`` in
        pixels at the box's foot) past its vehicle's points on each side: a box grown over a
        neighbour or a trail of false change (a moving camera's lane marks) comes back to its vehicle.
            b = b ∩ [min p − pad, max p + pad],  pad = f · L · ppm(y₂)"""
        tr, pts = self.tracks, self.points
        rows = tr.rows_of(pts.owner)
        n = len(tr)
        lo = np.full((n, 2), np.inf); hi = np.full((n, 2), -np.inf)
        np.minimum.at(lo, rows, pts.xy.astype(np.float64)); np.maximum.at(hi, rows, pts.xy.astype(np.float64))
        ok = hit & np.isfinite(lo[:, 0])
        if not ok.any():
            return
        b = tr.box[ok]
        pad = (self.params.point_pad_fraction * self.params.vehicle_size_m * self._ppm_at(b[:, 3]))[:, None]
        lo, hi = lo[ok] - pad, hi[ok] + 1 + pad
        new = np.c_[np.maximum(b[:, :2], lo), np.minimum(b[:, 2:], hi)]
        empty = np.any(new[:, 2:] <= new[:, :2], axis=1)  # the box had left its points: take their extent
        new[empty] = np.c_[lo, hi][empty]
        tr.box[ok] = new

    def _settled(self, pred: np.ndarray, region: np.ndarray) -> np.ndarray:
        """A vehicle's box from its own region ``region`` and its box moved by its points
        ``pred``: a region much smaller than the box (a slowing vehicle changes only at its
        ends) keeps the moved box; a smaller one shrinks the box only gradually,
        s = s⁻ + β (s_region − s⁻) with β = ``shrink_rate``; a larger one is taken as it is."""
        ws, wr = pred[2:] - pred[:2], region[2:] - region[:2]
        if np.any(wr < self.params.min_region_fraction * ws):
            return pred
        L = self.params.vehicle_size_m
        if self._area_m2(region) > self.params.split_area_fraction * L * L:  # more than a vehicle: stay inside it
            return push_inside(pred, region)[0]
        size = np.where(wr >= ws, wr, ws + self.params.shrink_rate * (wr - ws))
        c = 0.5 * (region[:2] + region[2:])
        return np.r_[c - size / 2, c + size / 2]

    def _sweep(self, r: int) -> np.ndarray:
        """(2,) how far the "or" rule's region reaches past vehicle ``r``'s box at t−1 on each
        side: one frame's own motion |d| per axis, at most a quarter of the region."""
        return np.abs(self.tracks.vel_px[r])

    def _life_cycle(self, hit: np.ndarray) -> None:
        """Step 8: hit vehicles with points, coast the others; bury the dead and those out of the image."""
        tr = self.tracks
        rows = np.nonzero(hit)[0]
        moved = np.linalg.norm(box_centre(tr.box[rows]) - tr.birth_px[rows], axis=1) >= self.params.min_confirm_motion_px
        tr.hit(rows, may_confirm=moved)
        tr.coast(np.nonzero(~hit)[0], tr.speed()[~hit])
        b, W, H = tr.box, self.camera.width, self.camera.height
        tr.bury((b[:, 2] < 0) | (b[:, 0] > W) | (b[:, 3] < 0) | (b[:, 1] > H))
        self.points.keep(np.isin(self.points.owner, tr.key))
        self._target = {k: v for k, v in self._target.items() if k in set(tr.key.tolist())}

    def _output(self) -> list[Track]:
        tr = self.tracks
        rows = np.nonzero(tr.reported(self.params.output_coast))[0]
        if not rows.size:
            return []
        boxes = clip_boxes(tr.box[rows], self.camera.width, self.camera.height)
        ok = (boxes[:, 2] - boxes[:, 0] >= 1) & (boxes[:, 3] - boxes[:, 1] >= 1)
        rows, boxes = rows[ok], boxes[ok]
        ground = self.camera.ground_point(foot_of_box(boxes))[:, :2] if len(boxes) else np.zeros((0, 2))
        return [Track(id=tr.life[r].id, bbox=tuple(px_box_from_index(b).tolist()),
                      ground_xy_m=tuple(g) if np.all(np.isfinite(g)) else None)
                for r, b, g in zip(rows.tolist(), boxes, ground)]


def owned_union(owns: np.ndarray, bbox: np.ndarray) -> np.ndarray:
    """(V, 4) the union box of the regions each vehicle owns (``owns`` (V, N), ``bbox`` (N, 4))."""
    lo = np.where(owns[..., None], bbox[None, :, :2], np.inf).min(axis=1)
    hi = np.where(owns[..., None], bbox[None, :, 2:], -np.inf).max(axis=1)
    return np.concatenate([lo, hi], axis=1)


register(Features)
