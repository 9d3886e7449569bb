"""What a frame says of a tracked model, for the deaths step (:meth:`KCMK3D._deaths`) and the
boxes of models: its edges' FES support, the foreground under its box, the box itself."""
from __future__ import annotations

import numpy as np

from synth.camera import Camera

from .fes import FrameFeatures, fes_scores
from .geometry import project_models
from .vehicles import Vehicle

__all__ = ["box_cover", "fes_support", "fg_cover", "model_boxes"]


def fes_support(features: FrameFeatures, camera: Camera, v: Vehicle) -> float:
    """Mean FES support per rectangle of ``v``'s model at its pose (a vehicle's edges: > 0)."""
    s, n = fes_scores(features, camera, v.shape, v.pose, with_count=True)
    return float(s[0] / n[0]) if n[0] > 0 else -np.inf


def fg_cover(integral: np.ndarray, v: Vehicle, camera: Camera) -> float:
    """The fraction of foreground pixels in ``v``'s projected model box (``integral``: of the mask)."""
    uv, _ = project_models(camera, v.shape, v.pose)
    b = model_boxes(uv, camera.width, camera.height)[0]
    if not np.all(np.isfinite(b)):
        return 0.0
    x1, y1, x2, y2 = int(b[0]), int(b[1]), int(b[2]) + 1, int(b[3]) + 1
    area = (x2 - x1) * (y2 - y1)
    inside = integral[y2, x2] - integral[y1, x2] - integral[y2, x1] + integral[y1, x1]
    return float(inside) / area if area > 0 else 0.0


def box_cover(integral: np.ndarray, boxes_px: np.ndarray) -> np.ndarray:
    """(T,) the fraction of foreground pixels in each of the boxes (T, 4) px (``integral``: of the mask,
    (H + 1, W + 1)); 0 for a box that is not finite or empty."""
    b = np.asarray(boxes_px, dtype=np.float64).reshape(-1, 4)
    ok = np.all(np.isfinite(b), axis=1)
    H, W = integral.shape[0] - 1, integral.shape[1] - 1
    # pixel columns x1 … x2 and rows y1 … y2 inclusive: the integral at (y2 + 1, x2 + 1) minus …
    x1 = np.clip(np.where(ok, b[:, 0], 0), 0, W).astype(np.intp)
    y1 = np.clip(np.where(ok, b[:, 1], 0), 0, H).astype(np.intp)
    x2 = np.clip(np.where(ok, b[:, 2], -1) + 1, 0, W).astype(np.intp)
    y2 = np.clip(np.where(ok, b[:, 3], -1) + 1, 0, H).astype(np.intp)
    area = (x2 - x1) * (y2 - y1)
    inside = integral[y2, x2] - integral[y1, x2] - integral[y2, x1] + integral[y1, x1]
    return np.where(ok & (area > 0), inside / np.maximum(area, 1), 0.0)


def model_boxes(uv: np.ndarray, width: int, height: int) -> np.ndarray:
    """(T, 4) boxes of projected models (T, 16, 2), clipped to the image (px)."""
    with np.errstate(invalid="ignore"):
        lo = np.clip(np.nanmin(uv, axis=1), 0, [width - 1, height - 1])
        hi = np.clip(np.nanmax(uv, axis=1), 0, [width - 1, height - 1])
    return np.concatenate([lo, hi], axis=1)
