"""Feature selection (Roberts 2008 §2.1): Harris corner quality over a 5×5 window,
a threshold, a minimum spacing, a mask and a boundary margin.

C(x) = det(G) − k · trace(G)²,  G = Σ_{5×5} [[I_x², I_x I_y], [I_x I_y, I_y²]]      (eq. 1–2)

(the paper's text prints eq. 1 with "+ k"; a plus would reward edges, so the usual Harris
sign is used).  Intensities are scaled to [0, 1], so the threshold ``tau_c`` does not
depend on the video's bit depth.
"""
from __future__ import annotations

import cv2
import numpy as np

__all__ = ["harris_quality", "select_features"]


def harris_quality(grey: np.ndarray, window_px: int = 5, k: float = 0.04) -> np.ndarray:
    """C(x) of eq. 1 for every pixel of ``grey`` ((h, w) uint8); (h, w) float32.

    The gradients I_x, I_y are 3×3 Sobel derivatives of I / 255; G sums them over a
    ``window_px`` square."""
    img = grey.astype(np.float32) * (1.0 / 255.0)
    return cv2.cornerHarris(img, int(window_px), 3, float(k))


def _disk(radius: int) -> np.ndarray:
    r = max(0, int(radius))
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))


def select_features(quality: np.ndarray, tau_c: float, spacing_px: int, margin_px: int,
                    mask: np.ndarray | None = None, existing_xy: np.ndarray | None = None,
                    max_count: int | None = None) -> np.ndarray:
    """Feature points: pixels whose quality C exceeds ``tau_c``, each the largest C within
    ``spacing_px`` (so chosen points are at least that far apart), inside ``mask`` ((h, w),
    nonzero = allowed), at least ``margin_px`` from the image border and ``spacing_px``
    from every ``existing_xy`` (M, 2) point; the best ``max_count`` of them.

    Returns (N, 2) float32 pixel coordinates (x, y), best first.
    """
    h, w = quality.shape
    # a tie-break below any real difference keeps a plateau from giving adjacent maxima
    ramp = np.arange(h * w, dtype=np.float64).reshape(h, w) * (1e-12 / (h * w))
    C = quality.astype(np.float64) + ramp
    # x is kept ⇔ C(x) = max_{‖y − x‖ ≤ spacing} C(y)  ∧  C(x) > τ_c
    keep = (C >= cv2.dilate(C, _disk(spacing_px))) & (C > tau_c)
    m = int(margin_px)
    if m > 0:
        keep[:m, :] = keep[-m:, :] = False
        keep[:, :m] = keep[:, -m:] = False
    if mask is not None:
        keep &= mask.astype(bool)
    if existing_xy is not None and len(existing_xy):
        taken = np.zeros((h, w), np.uint8)
        ij = np.round(np.asarray(existing_xy)).astype(int)
        ok = (ij[:, 0] >= 0) & (ij[:, 0] < w) & (ij[:, 1] >= 0) & (ij[:, 1] < h)
        taken[ij[ok, 1], ij[ok, 0]] = 1
        keep &= cv2.dilate(taken, _disk(spacing_px)) == 0
    ys, xs = np.nonzero(keep)
    order = np.argsort(-C[ys, xs], kind="stable")
    if max_count is not None:
        order = order[:max(0, int(max_count))]
    return np.stack([xs[order], ys[order]], axis=1).astype(np.float32)
