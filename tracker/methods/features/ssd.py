"""Feature tracking by the sum of squared differences (Roberts 2008 §2.2, eq. 3).

A feature at x in I(·, t) is found in I(·, t + δt) at x + Δ, the displacement inside the
search area centred on the prediction x̂ that minimises

    E(Δ) = Σ_{w ∈ W} [I(x̂ + Δ + w, t + δt) − I(x + w, t)]²,   W the 7×7 window      (eq. 3)

All points are searched at once: their templates and search areas are cut out with one
``cv2.remap`` each and E is evaluated for every point and displacement as one array.
The minimum is refined to a fraction of a pixel by a parabola through its neighbours.
"""
from __future__ import annotations

import cv2
import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

__all__ = ["ssd_search"]


def _cut(image: np.ndarray, centres: np.ndarray, half: int) -> np.ndarray:
    """(N, 2h+1, 2h+1) float32 patches of ``image`` centred on ``centres`` (N, 2) (bilinear, edges replicated)."""
    n, side = len(centres), 2 * half + 1
    off = np.arange(-half, half + 1, dtype=np.float32)
    mx = (centres[:, 0, None, None] + off[None, None, :]).astype(np.float32)
    my = (centres[:, 1, None, None] + off[None, :, None]).astype(np.float32)
    mx, my = np.broadcast_to(mx, (n, side, side)), np.broadcast_to(my, (n, side, side))
    out = cv2.remap(image, np.ascontiguousarray(mx.reshape(n * side, side)),
                    np.ascontiguousarray(my.reshape(n * side, side)), cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_REPLICATE)
    return out.reshape(n, side, side)


def ssd_search(prev: np.ndarray, cur: np.ndarray, xy: np.ndarray, predicted_xy: np.ndarray, radius_px: int,
               window_px: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """Find each point ``xy`` (N, 2) of ``prev`` in ``cur`` (both (h, w) float32 grey) within
    ``radius_px`` of its ``predicted_xy`` (N, 2).

    Returns (new_xy (N, 2) float32, E (N,) float64): the best match and its SSD (eq. 3, grey
    levels² summed over the window).
    """
    n = len(xy)
    if n == 0:
        return np.zeros((0, 2), np.float32), np.zeros(0)
    h, R = int(window_px) // 2, int(radius_px)
    T = _cut(prev, np.asarray(xy, np.float32), h)  # templates I(x + w, t)
    # search areas centred on the integer-rounded prediction
    centre = np.round(np.asarray(predicted_xy, np.float64))
    A = _cut(cur, centre.astype(np.float32), R + h)
    Wv = sliding_window_view(A, (2 * h + 1, 2 * h + 1), axis=(1, 2))  # (N, 2R+1, 2R+1, win, win)
    # E(Δ) = Σ_w [I(x̂ + Δ + w, t + δt) − I(x + w, t)]²
    E = ((Wv - T[:, None, None]) ** 2).sum(axis=(-1, -2), dtype=np.float64)
    side = 2 * R + 1
    flat = E.reshape(n, -1).argmin(axis=1)
    iy, ix = np.divmod(flat, side)
    rows = np.arange(n)
    e0 = E[rows, iy, ix]
    sub = np.zeros((n, 2))
    for axis, (i, j) in enumerate(((iy, ix), (ix, iy))):
        inner = (i > 0) & (i < side - 1)
        ii = np.clip(i, 1, side - 2)
        em = E[rows, ii - 1, j] if axis == 0 else E[rows, j, ii - 1]
        ep = E[rows, ii + 1, j] if axis == 0 else E[rows, j, ii + 1]
        # parabola through (−1, E₋), (0, E₀), (1, E₊): δ = (E₋ − E₊) / (2 (E₋ − 2E₀ + E₊))
        den = em - 2.0 * e0 + ep
        d = np.where(inner & (den > 0), (em - ep) / (2.0 * np.where(den > 0, den, 1.0)), 0.0)
        sub[:, 1 - axis] = np.clip(d, -0.5, 0.5)
    new = centre + np.stack([ix - R, iy - R], axis=1) + sub
    return new.astype(np.float32), e0
