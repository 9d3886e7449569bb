"""Slow movers: change over a stride of k frames, for the vehicles one frame's change misses.

Roberts 2008, §3.1: "the algorithm has some difficulty tracking the darker, slower moving
vehicles, which only start moving about halfway through the video".  A vehicle moving a
pixel a frame or less changes, between consecutive frames, only in slivers at its ends
(a flat-shaded body has no texture inside), which the morphology and the smallest-region
rule drop.  Over k frames it has moved k times as far.  With I_{t−1−k} and I_{t−1−2k}
registered to I_{t−1} through the chain of frame-to-frame homographies,

    H_{t−1 ← j} = H_{t−1 ← t−2} ··· H_{j+1 ← j},
    S_{t−1}(x) = [ |I_{t−1}(x) − I_{t−1−k}(x)| > τ_d ] ∧ [ |I_{t−1}(x) − I_{t−1−2k}(x)| > τ_d ],

the three-frame rule at stride k, looking back from the newest frame: a pixel of a vehicle's
place at t−1 differs from both older frames, while the place a fast vehicle had at t−1−k
(road at t−1 and at t−1−2k) does not — S holds no ghost of where a vehicle was (colour
frames differ where any channel does).  S also holds every fast vehicle, which the
one-frame mask D already holds: a component of the cleaned S is added to D only where D
covers less than ``max_overlap`` of it, only when it covers at most ``max_area_m2`` of road
(a few vehicles, not a strip of lane marks re-aliased by registration error, which would
join the vehicles of two lanes), and only away from the vehicles already tracked (``occupied``):
S is for finding the vehicles nobody follows.  Next to a tracked vehicle it holds the place
that vehicle just left, as much as the place it just took (a stopped car driving off: its
old place differs from both older frames too), and a vehicle born there would be a ghost.

Registration error and the parallax of what stands above the ground (buildings) grow with
the camera's travel: S is made only while the camera moved at most ``max_shift_px`` (the
largest displacement of an image corner under H_{t−1 ← t−1−2k}) over the 2k frames — a still
or hovering camera; a camera on its way gets D alone.
"""
from __future__ import annotations

from collections import deque
from typing import Callable

import cv2
import numpy as np

from ...registration import warp_to
from .change import ChangeRegions

__all__ = ["SlowChange"]


class SlowChange:
    """The frames of the last ``stride`` + 1 steps and the change over the stride.

    Call :meth:`push` once per frame, after the frame's one-frame change is made, with the
    frame as change detection compares it and ``H_cur_from_prev``; :meth:`add` then joins
    the slow movers of frame t−1 to its one-frame change.
    """

    def __init__(self, stride: int, ppm_row: np.ndarray, max_area_m2: float, max_overlap: float = 0.5,
                 max_shift_px: float = 3.0):
        if int(stride) < 1:
            raise ValueError(f"features 'slow_stride': expected ≥ 1 frames, found {stride!r}")
        if not 0.0 < float(max_overlap) <= 1.0:
            raise ValueError(f"features 'slow_max_overlap': expected in (0, 1], found {max_overlap!r}")
        self.stride, self.max_overlap = int(stride), float(max_overlap)
        self.ppm_row, self.max_area_m2 = np.asarray(ppm_row, np.float64), float(max_area_m2)
        self.max_shift_px = float(max_shift_px)
        # (frame, H_{i ← i−1} or None), oldest first: frames t−1−2k … t−1 once full
        self._past: deque[tuple[np.ndarray, np.ndarray | None]] = deque(maxlen=2 * self.stride + 1)

    def push(self, frame: np.ndarray, H_cur_from_prev: np.ndarray | None) -> None:
        """Remember ``frame`` (as change detection compares it); frames of another kind
        (grey after colour, or the other way round) restart the history."""
        if self._past and self._past[-1][0].shape != frame.shape:
            self._past.clear()
        self._past.append((frame, H_cur_from_prev))

    def reset(self) -> None:
        """Forget the history (the frames compared changed kind: smoothed, colour)."""
        self._past.clear()

    def ready(self) -> bool:
        return len(self._past) == 2 * self.stride + 1

    def change(self, tau_d: float) -> np.ndarray | None:
        """S_{t−1}: (h, w) bool; None until 2 ``stride`` + 1 frames are held or while the camera
        moved more than ``max_shift_px`` over them."""
        if not self.ready():
            return None
        past = list(self._past)
        cur = past[-1][0]
        h, w = cur.shape[:2]
        # H_{t−1 ← j} = Π H_{i ← i−1}, i = j+1 … t−1 (None: identity), newest first
        H, Hs = np.eye(3), {}
        for j in range(len(past) - 1, 0, -1):
            if past[j][1] is not None:
                H = H @ past[j][1]
            Hs[j - 1] = H.copy()
        corners = np.array([[0, 0, 1], [w, 0, 1], [0, h, 1], [w, h, 1]], np.float64)
        q = corners @ Hs[0].T
        if np.abs(q[:, :2] / q[:, 2:3] - corners[:, :2]).max() > self.max_shift_px:
            return None
        out = np.ones((h, w), bool)
        for j in (0, self.stride):  # I_{t−1−2k}, I_{t−1−k}
            moved = not np.allclose(Hs[j], np.eye(3))
            old = warp_to(past[j][0], Hs[j] if moved else None, (w, h))
            d = cv2.absdiff(np.asarray(cur, np.float32), np.asarray(old, np.float32))
            if d.ndim == 3:  # |ΔI| = max_c |ΔI_c|
                d = np.maximum(np.maximum(d[..., 0], d[..., 1]), d[..., 2:].max(axis=2))
            out &= d > tau_d
        return out

    def add(self, one_frame: np.ndarray, tau_d: float, clean: Callable[[np.ndarray], ChangeRegions],
            regions: ChangeRegions, occupied: np.ndarray | None = None) -> np.ndarray:
        """D ∪ (S within the components of clean(S) that D's cleaned ``regions`` cover less than
        ``max_overlap`` of, of at most ``max_area_m2`` and touching no pixel of ``occupied``
        ((h, w) bool: the tracked vehicles' places)); ``one_frame`` is D (h, w) bool.
        Returns D unchanged until ready."""
        slow = self.change(tau_d)
        if slow is None or not slow.any():
            return one_frame
        s = clean(slow)
        n = len(s)
        if n == 0:
            return one_frame
        # per slow component: its area and the part of it D's cleaned regions cover
        area = np.bincount(s.labels.ravel(), minlength=n + 1)[1:]
        covered = np.bincount(s.labels[regions.mask > 0], minlength=n + 1)[1:]
        # road area at each component's foot row: pixels / ppm²
        foot = np.clip(s.bbox_px[:, 3].astype(int) - 1, 0, len(self.ppm_row) - 1)
        small = area <= self.max_area_m2 * self.ppm_row[foot] ** 2
        ok = (covered < self.max_overlap * np.maximum(area, 1)) & small
        if occupied is not None and occupied.any():
            ok &= np.bincount(s.labels[occupied], minlength=n + 1)[1:] == 0
        new = np.r_[False, ok]
        return one_frame | (slow & new[s.labels])
