"""Moving-vehicle detection: background subtraction → morphology sized from the
camera geometry → connected blobs → :class:`Detections`.

Blobs of touching vehicles merge; that is expected and left to the trackers
(they see it as one detection overlapping several predicted tracks).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np

from synth.camera import Camera

from .boxes import foot_of_box
from .ground import GroundPlane

__all__ = ["DetectorParams", "Detections", "BlobDetector", "pixels_per_metre"]


@dataclass(frozen=True)
class DetectorParams:
    """Background subtraction and blob parameters.

    Attributes
    ----------
    method : ``"mog2"`` or ``"knn"`` (OpenCV background subtractors)
    history : frames of history of the background model (KNN; MOG2 uses ``adapt_time_s``)
    adapt_time_s : time constant of the background model: learning rate = 1 / (adapt_time_s · fps)
        from the second frame on (the first frame initialises the model).  A pixel covered by a
        uniform vehicle is absorbed, and a ghost left by a vehicle present in the first frame
        fades, after about 0.1 · adapt_time_s (MOG2's background ratio 0.9)
    var_threshold : MOG2 squared Mahalanobis threshold (KNN: squared distance)
    background_ratio : MOG2's background ratio T_B (MOG2 only: KNN has none): the strongest mixture components whose weights
        sum past it are the background (OpenCV's 0.9: any colour seen for a tenth of the recent
        history is background; a small ratio keeps one mode, the colour seen most, so what stood or
        passed for a while is still foreground against it)
    detect_shadows : model shadows (marked 127 by OpenCV) and drop them from the mask
    kernel_m : size (metres on the road) of the opening/closing element at each image band
    close_factor : the closing element is this multiple of the opening element
    n_bands : horizontal image bands, each with its own element size
    min_area_m2 : smallest blob kept, in square metres of road at the blob's foot
    merge_gap_m : blobs nearer than this (metres of road at their foot) are one blob
    work_width_px : background subtraction and morphology run on the frame scaled down to this
        width (never up); boxes come back in full-resolution pixels
    warmup_frames : frames during which the model only learns (no detections)
    motion_threshold : grey-level change (working scale) that counts a pixel as changed since the
        previous frame, for :attr:`Detections.moving_fraction`
    ghost_window_s, ghost_static_s, ghost_min_px, heal_rate : *ghost healing*.  The first frame
        initialises the model, so a vehicle standing there leaves a ghost (road taken for
        foreground) once it drives off.  Off by default (``ghost_window_s = 0``): measured on the
        640×480 runs, kalman2d with ``ghost_window_s=3, ghost_spare_tracks=false`` lifts
        partial_occlusion (HOTA 0.22 → 0.42, no IDSW, partial recall 0 → 0.33) but eats parts of
        vehicles whose colour matches the road-and-lane-mark mean beside them (passing 0.63 → 0.52,
        turning 0.80 → 0.57; sparing the tracks' boxes protects them and loses the gain; docs/results.md).
        During the first ``ghost_window_s`` a foreground pixel
        that has not changed for ``ghost_static_s`` and differs from the first frame is a ghost
        pixel if it also looks like the background around it (every channel within
        ``ghost_colour_tol`` of the mean of the background pixels in a ``ghost_context_px``
        square, working scale: revealed road matches it, a vehicle does not) and differs from the
        first frame by more than twice that; when there are at least ``ghost_min_px`` (working scale) they are
        taken out of this frame's mask and taught to the model at ``heal_rate``.  With
        ``ghost_spare_tracks`` the colour test spares the boxes the tracker passes (confirmed tracks).  A changed
        foreground pixel unchanged for ``ghost_still_s`` outside the frozen boxes is a ghost pixel
        whatever its colour
    morphology : the opening and closing: "centred" (:func:`centred_morphology`, as defined) or
        "opencv" (``cv2.morphologyEx``, which an even element moves a pixel right and down per
        operation: every method's until 2026-12-18, kcmk3d's and pf3d's until the thirteenth session —
        docs/results.md, "The blob detector's cleaning moved every blob")
    """

    method: str = "mog2"
    history: int = 300
    adapt_time_s: float = 10.0
    var_threshold: float = 25.0
    background_ratio: float = 0.9
    detect_shadows: bool = True
    kernel_m: float = 0.5
    close_factor: float = 1.5
    n_bands: int = 4
    min_area_m2: float = 1.5
    merge_gap_m: float = 0.6
    work_width_px: int = 320
    warmup_frames: int = 1
    motion_threshold: float = 10.0
    ghost_window_s: float = 0.0
    ghost_static_s: float = 0.15
    ghost_context_px: int = 15
    ghost_still_s: float = 0.6
    ghost_colour_tol: float = 15.0
    ghost_min_px: int = 20
    heal_rate: float = 0.5
    ghost_spare_tracks: bool = True
    morphology: str = "centred"

    def __post_init__(self) -> None:
        if self.morphology not in ("centred", "opencv"):
            raise ValueError(f"detector 'morphology': expected 'centred' or 'opencv', found {self.morphology!r}")
        if self.method not in ("mog2", "knn"):
            raise ValueError(f"detector 'method': expected 'mog2' or 'knn', found {self.method!r}")
        for name in ("history", "n_bands", "work_width_px"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"detector {name!r}: expected ≥ 1, found {getattr(self, name)!r}")
        if not 0.0 < float(self.background_ratio) <= 1.0:
            raise ValueError(f"detector 'background_ratio': expected in (0, 1], found {self.background_ratio!r}")
        if self.method == "knn" and self.background_ratio != 0.9:
            raise ValueError(f"detector 'background_ratio': MOG2's parameter, not KNN's; found "
                             f"{self.background_ratio!r} with method 'knn'")
        for name in ("var_threshold", "kernel_m", "close_factor", "min_area_m2", "adapt_time_s"):
            if not float(getattr(self, name)) > 0:
                raise ValueError(f"detector {name!r}: expected > 0, found {getattr(self, name)!r}")


@dataclass(frozen=True, eq=False)
class Detections:
    """The blobs of one frame, struct of arrays (N blobs).

    Attributes
    ----------
    bbox_px : (N, 4) float64 ``x1, y1, x2, y2`` (x2, y2 exclusive: one past the last pixel)
    foot_px : (N, 2) float64, bottom centre of the box: the ground-contact point in the image
    ground_xy_m : (N, 2) float64 world metres of ``foot_px`` on the road plane (NaN above the horizon)
    area_px : (N,) int64 foreground pixels of each blob
    labels_work : (h, w) int32 label image at the detector's working scale: blob i has label
        i + 1, background 0 (merged fragments share a label)
    image_size : (W, H) of the full-resolution frame
    moving_fraction : (N,) float64 fraction of each blob's pixels that changed since the
        previous frame (a ghost left in the background model does not change)
    """

    bbox_px: np.ndarray
    foot_px: np.ndarray
    ground_xy_m: np.ndarray
    area_px: np.ndarray
    labels_work: np.ndarray
    image_size: tuple[int, int]
    moving_fraction: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.bbox_px.shape[0])

    @cached_property
    def labels(self) -> np.ndarray:
        """(H, W) int32 label image at full resolution (made on first use)."""
        W, H = self.image_size
        if self.labels_work.shape == (H, W):
            return self.labels_work
        return cv2.resize(self.labels_work, (W, H), interpolation=cv2.INTER_NEAREST)

    @cached_property
    def mask(self) -> np.ndarray:
        """(H, W) uint8 cleaned foreground mask (255 foreground), full resolution."""
        return np.where(self.labels > 0, np.uint8(255), np.uint8(0))

    def subset(self, keep: np.ndarray) -> "Detections":
        """The detections at indices ``keep`` (labels renumbered to match)."""
        keep = np.asarray(keep, dtype=np.int64)
        lut = np.zeros(len(self) + 1, np.int32)
        lut[keep + 1] = np.arange(1, keep.size + 1, dtype=np.int32)
        mf = None if self.moving_fraction is None else self.moving_fraction[keep]
        return Detections(self.bbox_px[keep], self.foot_px[keep], self.ground_xy_m[keep], self.area_px[keep],
                          lut[self.labels_work], self.image_size, mf)


def pixels_per_metre(camera: Camera, v_px: np.ndarray, u_px: float | None = None) -> np.ndarray:
    """Image scale of the road at image rows ``v_px``: pixels per metre of road
    (mean of the world x and y directions) at column ``u_px`` (default: centre).
    NaN for rows above the horizon.

    g = ground_point(u, v);  s = ½ (‖π(g + ½ eₓ) − π(g − ½ eₓ)‖ + ‖π(g + ½ e_y) − π(g − ½ e_y)‖)
    """
    v = np.asarray(v_px, dtype=np.float64)
    u = np.full_like(v, (camera.width - 1) / 2 if u_px is None else u_px)
    g = camera.ground_point(np.stack([u, v], axis=-1))
    scale = np.zeros_like(v)
    for axis in (0, 1):
        d = np.zeros(3)
        d[axis] = 0.5
        a, _ = camera.project(g + d)
        b, _ = camera.project(g - d)
        scale += 0.5 * np.linalg.norm(a - b, axis=-1)
    return scale


def centred_morphology(mask: np.ndarray, op: int, element: np.ndarray) -> np.ndarray:
    """The opening (``op`` = cv2.MORPH_OPEN) or closing (cv2.MORPH_CLOSE) of ``mask`` by
    ``element`` B as defined, A ∘ B = (A ⊖ B) ⊕ B and A • B = (A ⊕ B) ⊖ B: an opening lies
    inside A, a closing holds it, wherever B's anchor is.  OpenCV's erosion with anchor a is
    the erosion by B − a, but its dilation is the dilation by the reflected set a − B, so its
    morphologyEx with an even element (anchor k // 2, not a centre) moves the mask one pixel
    right and down per operation: the blobs' boxes came out 1–2 working pixels off (2–4 px of a
    640×480 frame).  The dilation by B − a is OpenCV's dilation by the flipped element with
    anchor (k − 1 − a); for an odd symmetric element this is morphologyEx."""
    h, w = element.shape
    a, r = (w // 2, h // 2), (w - 1 - w // 2, h - 1 - h // 2)
    flipped = np.ascontiguousarray(element[::-1, ::-1])
    if op == cv2.MORPH_OPEN:
        return cv2.dilate(cv2.erode(mask, element, anchor=a), flipped, anchor=r)
    if op == cv2.MORPH_CLOSE:
        return cv2.erode(cv2.dilate(mask, flipped, anchor=r), element, anchor=a)
    raise ValueError(f"centred_morphology 'op': expected cv2.MORPH_OPEN or cv2.MORPH_CLOSE, found {op!r}")


class BlobDetector:
    """Background subtraction → cleaned mask → blobs.

    Call once per frame, every frame, in order (the background model learns
    from each).  The morphology works in ``params.n_bands`` horizontal bands;
    in each the elements are ``kernel_m`` of road at the band's lowest row
    (the nearest, largest scale), so the cleaning scales with the distance.
    """

    def __init__(self, camera: Camera, params: DetectorParams = DetectorParams(), fps: float = 25.0):
        self.camera, self.params = camera, params
        self._learning_rate = 1.0 / (params.adapt_time_s * fps)
        if params.method == "mog2":
            self._bg = cv2.createBackgroundSubtractorMOG2(params.history, params.var_threshold, params.detect_shadows)
            self._bg.setBackgroundRatio(params.background_ratio)
        else:
            self._bg = cv2.createBackgroundSubtractorKNN(params.history, params.var_threshold, params.detect_shadows)
        H, W = camera.height, camera.width
        # background subtraction and morphology run on a frame scaled to work_width_px
        self._scale = min(1.0, params.work_width_px / W)
        self._small_size = (max(1, int(round(W * self._scale))), max(1, int(round(H * self._scale))))
        Hs = self._small_size[1]
        ppm = pixels_per_metre(camera, np.arange(H, dtype=float))
        finite = np.isfinite(ppm) & (ppm > 0)
        ppm_min = float(ppm[finite].min()) if finite.any() else 1.0
        self._ppm_row = np.where(finite, ppm, ppm_min)  # above the horizon: the farthest scale
        rows_full = np.clip((np.arange(Hs) / self._scale).astype(int), 0, H - 1)
        ppm_small = self._ppm_row[rows_full] * self._scale
        edges = np.linspace(0, Hs, params.n_bands + 1).round().astype(int)
        self._bands = []
        for a, b in zip(edges[:-1], edges[1:]):
            s = float(ppm_small[b - 1])
            k_open = int(np.clip(round(params.kernel_m * s), 1, 41))
            k_close = int(np.clip(round(params.kernel_m * params.close_factor * s), 1, 61))
            self._bands.append((a, b, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k_open, k_open)),
                                cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k_close, k_close)), max(k_open, k_close)))
        self._n_seen = 0
        self._ground = GroundPlane(camera)
        self._grey: np.ndarray | None = None
        self._grey_prev: np.ndarray | None = None
        self._fps = float(fps)

    def _merge_groups(self, bbox: np.ndarray) -> np.ndarray:
        """Group index of each box: boxes closer than ``merge_gap_m`` (at their foot's scale) join."""
        n = bbox.shape[0]
        if n == 0:
            return np.zeros(0, np.int64)
        rows = np.clip(bbox[:, 3].astype(int) - 1, 0, len(self._ppm_row) - 1)
        gap = np.maximum(1.0, self.params.merge_gap_m * self._ppm_row[rows])
        e = bbox + np.stack([-gap, -gap, gap, gap], axis=1) / 2
        touch = ((e[:, None, 0] < e[None, :, 2]) & (e[None, :, 0] < e[:, None, 2])
                 & (e[:, None, 1] < e[None, :, 3]) & (e[None, :, 1] < e[:, None, 3]))
        parent = np.arange(n)

        def find(i: int) -> int:
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        for i, j in zip(*np.nonzero(np.triu(touch, 1))):
            ri, rj = find(int(i)), find(int(j))
            if ri != rj:
                parent[max(ri, rj)] = min(ri, rj)
        roots = np.array([find(i) for i in range(n)])
        _, group = np.unique(roots, return_inverse=True)
        return group

    @property
    def element_sizes_px(self) -> list[tuple[int, int]]:
        """(opening, closing) element sizes of each band, top to bottom (working-scale pixels)."""
        return [(o.shape[0], c.shape[0]) for _, _, o, c, _ in self._bands]

    def foreground(self, frame_bgr: np.ndarray, freeze_boxes_px: np.ndarray | None = None,
                   track_boxes_px: np.ndarray | None = None) -> np.ndarray:
        """Update the background model with the frame; return the cleaned mask (uint8, 255 = moving)
        at the working scale (``work_width_px`` wide).

        ``freeze_boxes_px`` (M, 4), full-resolution boxes: *selective update* — the model does not
        learn what is inside them (a stopped vehicle under a track is not absorbed).  The mask is
        taken from the frame as it is (learning rate 0), then the model learns from the frame with
        those boxes replaced by its own background image.  ``track_boxes_px`` (the boxes of
        confirmed vehicles) are spared by the colour test of ghost healing when
        ``params.ghost_spare_tracks``.
        """
        if self._scale < 1.0:
            frame_bgr = cv2.resize(frame_bgr, self._small_size, interpolation=cv2.INTER_AREA)
        self._grey_prev, self._grey = self._grey, cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2GRAY)
        P = self.params
        if self._n_seen == 0:
            # the first frame initialises the model (rate 1)
            raw = self._bg.apply(frame_bgr, learningRate=1.0)
            self._grey0 = self._anchor = self._grey
            self._frame0 = frame_bgr.copy()
            self._static = np.zeros(self._grey.shape, np.uint16)
            return self._clean(raw)
        # then a fixed rate (not OpenCV's 1/n schedule, which absorbs uniformly coloured
        # vehicles within a few frames)
        rate = self._learning_rate
        boxes = np.zeros((0, 4)) if freeze_boxes_px is None else np.asarray(freeze_boxes_px, float).reshape(-1, 4)
        frozen = None
        bg = None
        if len(boxes):
            raw = self._bg.apply(frame_bgr, learningRate=0.0)
            bg = self._bg.getBackgroundImage()
            frozen = self._box_mask(boxes)
            # the model learns the frame with the frozen boxes replaced by its own background
            self._bg.apply(np.where(frozen[..., None], bg, frame_bgr), learningRate=rate)
        else:
            raw = self._bg.apply(frame_bgr, learningRate=rate)
        if self._n_seen < P.ghost_window_s * self._fps:
            # static counter: frames since each pixel last moved more than motion_threshold away
            # from its value then (anchored, so that slow sub-pixel motion is not "still")
            moved = cv2.absdiff(self._grey, self._anchor) > P.motion_threshold
            self._anchor = np.where(moved, self._grey, self._anchor)
            self._static = np.where(moved, 0, self._static + 1).astype(np.uint16)
            changed = (raw == 255) & (cv2.absdiff(self._grey, self._grey0) > P.motion_threshold)
            ghost = changed & (self._static >= P.ghost_static_s * self._fps)
            if P.ghost_spare_tracks and track_boxes_px is not None and len(track_boxes_px):
                ghost &= ~self._box_mask(track_boxes_px)
            if np.count_nonzero(ghost) >= P.ghost_min_px:
                # … and looks like the background around it: mean of the nearby background pixels,
                # m = box(I · b) / box(b), b = not foreground (the revealed road matches it, a vehicle does not)
                b = (raw == 0).astype(np.float32)
                k = (P.ghost_context_px, P.ghost_context_px)
                den = cv2.boxFilter(b, -1, k, normalize=False)
                num = cv2.boxFilter(frame_bgr.astype(np.float32) * b[..., None], -1, k, normalize=False)
                with np.errstate(invalid="ignore", divide="ignore"):
                    dev = np.abs(frame_bgr - num / den[..., None]).max(axis=2)
                # … and differs from the first frame far more than from its surroundings (a vehicle
                # close to the road's colour is not taken for revealed road)
                d0 = cv2.absdiff(frame_bgr, self._frame0).max(axis=2)
                ghost &= (den > 0) & (dev < P.ghost_colour_tol) & (d0 > 2 * P.ghost_colour_tol)
            # … or, outside the frozen boxes, has not changed for a long time (what the colour
            # test misses: revealed lane marks, ghosts inside a track's box; a stopped vehicle
            # under a track is not a ghost)
            still = changed & (self._static >= P.ghost_still_s * self._fps)
            ghost |= still if frozen is None else still & ~frozen
            if np.count_nonzero(ghost) >= P.ghost_min_px:
                if bg is None:
                    bg = self._bg.getBackgroundImage()
                # teach the ghost pixels fast; elsewhere the frame, its foreground replaced by the background
                teach = np.where(ghost[..., None], frame_bgr, np.where((raw > 0)[..., None], bg, frame_bgr))
                self._bg.apply(teach, learningRate=P.heal_rate)
                raw = np.where(ghost, np.uint8(0), raw)
        return self._clean(raw)

    def background_image(self) -> np.ndarray | None:
        """The background model's image (BGR, working scale), None before the first frame."""
        return None if self._n_seen == 0 else self._bg.getBackgroundImage()

    def _box_mask(self, boxes_px: np.ndarray) -> np.ndarray:
        """(h, w) bool working-scale mask of full-resolution boxes (M, 4)."""
        m = np.zeros(self._grey.shape, bool)
        w, h = self._small_size
        b = np.round(np.asarray(boxes_px, float).reshape(-1, 4) * self._scale)
        b = np.nan_to_num(b, nan=0.0)
        b[:, [0, 2]] = np.clip(b[:, [0, 2]], 0, w)
        b[:, [1, 3]] = np.clip(b[:, [1, 3]], 0, h)
        for x1, y1, x2, y2 in b.astype(int).tolist():
            m[y1:y2, x1:x2] = True
        return m

    def _clean(self, raw: np.ndarray) -> np.ndarray:
        """Confident foreground of a raw MOG2/KNN mask, opened and closed band by band."""
        # shadows are 127 in OpenCV's masks: keep only the confident foreground (255)
        _, fg = cv2.threshold(raw, 200, 255, cv2.THRESH_BINARY)
        out = np.empty_like(fg)
        H = fg.shape[0]
        clean = centred_morphology if self.params.morphology == "centred" else cv2.morphologyEx
        for a, b_, k_open, k_close, pad in self._bands:
            a0, b0 = max(0, a - pad), min(H, b_ + pad)
            band = clean(fg[a0:b0], cv2.MORPH_OPEN, k_open)
            band = clean(band, cv2.MORPH_CLOSE, k_close)
            out[a:b_] = band[a - a0:b_ - a0]
        return out

    def __call__(self, frame_bgr: np.ndarray, freeze_boxes_px: np.ndarray | None = None,
                 track_boxes_px: np.ndarray | None = None) -> Detections:
        """Detect the moving blobs of this frame (the boxes: see :meth:`foreground`)."""
        mask = self.foreground(frame_bgr, freeze_boxes_px, track_boxes_px)
        self._n_seen += 1
        if self._n_seen <= self.params.warmup_frames:
            mask[:] = 0
        n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8, ltype=cv2.CV_32S)
        stats = stats[1:]
        x, y, w, h, area = (stats[:, i].astype(np.float64) for i in range(5))
        # pixels that changed since the previous frame, per component
        if self._grey_prev is not None and n > 1:
            moving = cv2.absdiff(self._grey, self._grey_prev) > self.params.motion_threshold
            n_moving = np.bincount(labels[moving], minlength=n)[1:].astype(np.float64)
        else:
            n_moving = np.zeros(n - 1)
        # back to full-resolution pixels
        k = 1.0 / self._scale
        bbox = np.stack([x * k, y * k, (x + w) * k, (y + h) * k], axis=1)
        bbox = np.minimum(bbox, [self.camera.width, self.camera.height] * 2)
        # fragments of one vehicle (glass and body, split by a thin occluder) lie within
        # merge_gap_m of each other: merge their boxes (union-find over expanded boxes)
        group = self._merge_groups(bbox)
        n_g = int(group.max()) + 1 if group.size else 0
        gbox = np.zeros((n_g, 4))
        gbox[:, :2], gbox[:, 2:] = np.inf, -np.inf
        np.minimum.at(gbox[:, 0], group, bbox[:, 0])
        np.minimum.at(gbox[:, 1], group, bbox[:, 1])
        np.maximum.at(gbox[:, 2], group, bbox[:, 2])
        np.maximum.at(gbox[:, 3], group, bbox[:, 3])
        garea_work = np.bincount(group, weights=area, minlength=n_g)
        gmoving = np.bincount(group, weights=n_moving, minlength=n_g)
        garea = np.round(garea_work * k * k).astype(np.int64)
        foot = foot_of_box(gbox)
        # area threshold: min_area_m2 · (pixels per metre at the foot's row)²
        ppm = self._ppm_row[np.clip(foot[:, 1].astype(int), 0, self.camera.height - 1)]
        keep = np.nonzero(garea >= self.params.min_area_m2 * ppm ** 2)[0]
        ground = self._ground.point(foot[keep])
        lut_g = np.zeros(n_g, np.int32)
        lut_g[keep] = np.arange(1, keep.size + 1, dtype=np.int32)
        lut = np.zeros(n, np.int32)
        lut[1:] = lut_g[group] if n_g else 0
        with np.errstate(invalid="ignore", divide="ignore"):
            moving_fraction = np.where(garea_work > 0, gmoving / garea_work, 0.0)
        return Detections(gbox[keep], foot[keep], ground, garea[keep], lut[labels],
                          (self.camera.width, self.camera.height), moving_fraction[keep])
