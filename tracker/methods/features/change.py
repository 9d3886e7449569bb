"""Three-frame change detection (Roberts 2008 §2.1): the moving regions of a frame.

With the frames I_{t−2}, I_{t−1}, I_t registered to I_{t−1} (a still camera needs no
registration), the change mask of the middle frame is

    D_{t−1}(x) = [|I_{t−1}(x) − I_{t−2}(x)| > τ_d] ∧ [|I_t(x) − I_{t−1}(x)| > τ_d]

— a pixel the object covers at t−1 differs from both neighbours, while the place it has
just left (or is about to enter) differs from only one.  That holds for a textured object;
a flat-shaded one (the rendered vehicles) differs only where its silhouette moves, and the
AND keeps almost nothing of it (measured on ``turning``: a 1-pixel outline of the SUV).  The
``"or"`` rule keeps either difference,

    D_{t−1}(x) = [|I_{t−1}(x) − I_{t−2}(x)| > τ_d] ∨ [|I_t(x) − I_{t−1}(x)| > τ_d],

the region swept from t−2 to t (one frame's motion larger than the vehicle at t−1 on each
side), which the closing fills.  The mask is then denoised
(an opening) and its pieces joined into vehicles (a closing), with elements sized from
the expected vehicle size at each image band (the paper: "morphological filters, whose
parameters are determined from the average size of vehicles").  A flat-shaded vehicle
changes only along its edges; the closing fills it.  Components smaller than
``min_area_m2`` of road are dropped.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

from synth.camera import Camera

from ...detect import centred_morphology, pixels_per_metre

__all__ = ["three_frame_change", "ChangeMask", "ChangeRegions", "ChangeDetector"]


RULES = ("and", "or")


def three_frame_change(g_prev2: np.ndarray, g_prev: np.ndarray, g_cur: np.ndarray, tau_d: float,
                       rule: str = "and") -> np.ndarray:
    """D_{t−1} of the three registered frames (each (h, w) grey or (h, w, c) colour); (h, w) bool.
    ``rule``: ``"and"`` (both differences, the classic three-frame rule) or ``"or"`` (either).
    Colour frames differ where any channel does: |ΔI| = max_c |ΔI_c| (a red car whose grey
    level is the road's still differs in its red channel)."""
    if rule not in RULES:
        raise ValueError(f"change rule: expected 'and' or 'or', found {rule!r}")
    a, b, c = (np.asarray(g, dtype=np.float32) for g in (g_prev2, g_prev, g_cur))
    d_back, d_fwd = cv2.absdiff(b, a), cv2.absdiff(c, b)
    if d_back.ndim == 3:  # |ΔI| = max_c |ΔI_c| (channel by channel: numpy's max over a short last axis is slow)
        d_back, d_fwd = (np.maximum(np.maximum(d[..., 0], d[..., 1]), d[..., 2:].max(axis=2)) for d in (d_back, d_fwd))
    d_back, d_fwd = d_back > tau_d, d_fwd > tau_d
    # D = [|I_{t−1} − I_{t−2}| > τ_d] ∧ (or ∨) [|I_t − I_{t−1}| > τ_d]
    return (d_back & d_fwd) if rule == "and" else (d_back | d_fwd)


@dataclass(frozen=True)
class ChangeRegions:
    """The cleaned change mask of one frame and its components.

    Attributes
    ----------
    mask : (h, w) uint8 cleaned mask (255 = moving), the closing included
    labels : (h, w) int32, component i has label i + 1, background 0
    bbox_px : (N, 4) float64 ``x1, y1, x2, y2`` (exclusive) of the raw changed pixels of each
        component (the closing's fill is not counted: a box hugs what moved)
    """

    mask: np.ndarray
    labels: np.ndarray
    bbox_px: np.ndarray

    def __len__(self) -> int:
        return int(self.bbox_px.shape[0])


class ChangeMask:
    """The cleaning of :func:`three_frame_change` masks, sized for one camera.

    ``open_m`` and ``close_m`` are the element sizes in metres of road at each band's
    nearest row, ``min_area_m2`` the smallest component (metres² at its lowest row).
    """

    def __init__(self, camera: Camera, open_m: float, close_m: float, min_area_m2: float, n_bands: int = 4):
        H = camera.height
        ppm = pixels_per_metre(camera, np.arange(H, dtype=float))
        finite = np.isfinite(ppm) & (ppm > 0)
        self._ppm_row = np.where(finite, ppm, float(ppm[finite].min()) if finite.any() else 1.0)
        self.min_area_m2 = float(min_area_m2)
        self.ppm_row = self._ppm_row  # (h,) pixels per metre of road at each row
        edges = np.linspace(0, H, int(n_bands) + 1).round().astype(int)
        self._bands = []
        for a, b in zip(edges[:-1], edges[1:]):
            s = float(self._ppm_row[b - 1])
            k_open = int(np.clip(round(open_m * s), 1, 15))
            k_close = int(np.clip(round(close_m * s), 1, 81))
            self._bands.append((a, b, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k_open, k_open)),
                                cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k_close, k_close)), k_close))

    def clean(self, change: np.ndarray) -> ChangeRegions:
        """Open and close ``change`` ((h, w) bool) band by band, label its components."""
        raw = change.astype(np.uint8) * 255
        opened = np.zeros_like(raw)
        closed = np.zeros_like(raw)
        H = raw.shape[0]
        for a, b, k_open, k_close, pad in self._bands:
            lo, hi = max(0, a - pad), min(H, b + pad)  # each band sees its neighbours' rows
            o = centred_morphology(raw[lo:hi], cv2.MORPH_OPEN, k_open)
            opened[a:b] = o[a - lo:b - lo]
        for a, b, k_open, k_close, pad in self._bands:
            lo, hi = max(0, a - pad), min(H, b + pad)
            c = centred_morphology(opened[lo:hi], cv2.MORPH_CLOSE, k_close)
            closed[a:b] = c[a - lo:b - lo]
        n, labels = cv2.connectedComponents(closed, connectivity=8)
        return self._components(opened, closed, labels.astype(np.int32), n - 1)

    def _components(self, opened: np.ndarray, closed: np.ndarray, labels: np.ndarray, n: int) -> ChangeRegions:
        """Boxes of each component's opened pixels; small components are dropped and the rest relabelled."""
        if n == 0:
            return ChangeRegions(closed, labels, np.zeros((0, 4)))
        # each component's box of its opened (raw) pixels: find_objects of the labels on them
        slices = ndimage.find_objects(np.where(opened > 0, labels, 0), max_label=n)
        x1 = np.full(n, np.inf); y1 = np.full(n, np.inf); x2 = np.full(n, -np.inf); y2 = np.full(n, -np.inf)
        for i, sl in enumerate(slices):  # one per component (a few per frame), not per pixel
            if sl is not None:
                y1[i], y2[i], x1[i], x2[i] = sl[0].start, sl[0].stop, sl[1].start, sl[1].stop
        area = np.bincount(labels.ravel(), minlength=n + 1)[1:]
        rows = np.clip(np.nan_to_num(y2, neginf=0).astype(int) - 1, 0, len(self._ppm_row) - 1)
        keep = np.isfinite(x1) & (area >= self.min_area_m2 * self._ppm_row[rows] ** 2)
        # relabel: kept component i → its rank among the kept (+1), the others → 0
        new = np.zeros(n + 1, np.int32)
        new[1:][keep] = np.arange(1, int(keep.sum()) + 1, dtype=np.int32)
        labels = new[labels]
        bbox = np.stack([x1, y1, x2, y2], axis=1)[keep]
        return ChangeRegions(np.where(labels > 0, closed, 0).astype(np.uint8), labels, bbox)


class ChangeDetector:
    """Blobs of a moving camera's frames from three-frame change detection on registered
    frames, as :class:`tracker.detect.Detections` in the *current* frame's pixels (klt's
    detector when :mod:`tracker.registration` finds the camera moving: background
    subtraction needs a still camera).

    Call once per frame with the frame and ``H_cur_from_prev`` (None: no motion); the
    regions of t−1 are carried into t by H.
    """

    def __init__(self, camera: Camera, tau_d: float = 8.0, rule: str = "or", vehicle_size_m: float = 4.5,
                 close_fraction: float = 0.35, min_area_fraction: float = 0.05):
        from ...ground import GroundPlane

        self.camera, self.tau_d, self.rule = camera, float(tau_d), rule
        L = float(vehicle_size_m)
        self.clean = ChangeMask(camera, 0.0, close_fraction * L, min_area_fraction * L * L).clean
        self._ground = GroundPlane(camera)
        self._grey: list[np.ndarray] = []
        self._H_prev: np.ndarray | None = None

    def __call__(self, grey: np.ndarray, H_cur_from_prev: np.ndarray | None):
        from ...boxes import foot_of_box
        from ...detect import Detections
        from ...registration import warp_to

        W, Hh = self.camera.width, self.camera.height
        labels = np.zeros((Hh, W), np.int32)
        if len(self._grey) == 2:
            g2, g1 = self._grey
            a = warp_to(g2, self._H_prev, (W, Hh))
            c = warp_to(grey, None if H_cur_from_prev is None else np.linalg.inv(H_cur_from_prev), (W, Hh))
            regions = self.clean(three_frame_change(a, g1, c, self.tau_d, self.rule))
            labels = regions.labels if H_cur_from_prev is None else cv2.warpPerspective(
                regions.labels.astype(np.float32), H_cur_from_prev, (W, Hh), flags=cv2.INTER_NEAREST).astype(np.int32)
        self._grey = (self._grey + [grey])[-2:]
        self._H_prev = H_cur_from_prev
        n = int(labels.max())
        # per label: its box (x1, y1, x2, y2) exclusive and its area
        ys, xs = np.nonzero(labels)
        lab = labels[ys, xs] - 1
        x1 = np.full(n, W, np.float64); y1 = np.full(n, Hh, np.float64); x2 = np.zeros(n); y2 = np.zeros(n)
        np.minimum.at(x1, lab, xs); np.minimum.at(y1, lab, ys); np.maximum.at(x2, lab, xs + 1); np.maximum.at(y2, lab, ys + 1)
        area = np.bincount(lab, minlength=n).astype(np.int64)
        keep = area > 0
        lut = np.zeros(n + 1, np.int32)
        lut[1:][keep] = np.arange(1, int(keep.sum()) + 1, dtype=np.int32)
        b = np.stack([x1, y1, x2, y2], axis=1)[keep]
        foot = foot_of_box(b)
        g = self._ground.point(foot) if len(b) else np.zeros((0, 2))
        return Detections(b, foot, g, area[keep], lut[labels], (W, Hh), np.ones(len(b)))
