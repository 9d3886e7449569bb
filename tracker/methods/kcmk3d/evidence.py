"""What a frame says of a tracked model, for the deaths step (:meth:`KCMK3D._deaths`) and the
boxes of models: its edges' FES support, the foreground under its box, the box itself; and, for the
births, whether a tracked model's silhouette cuts a blob's foot."""
from __future__ import annotations

import cv2
import numpy as np

from synth.camera import Camera

from ...boxes import box_iou

from .fes import FrameFeatures, fes_scores
from .geometry import project_models
from .vehicles import Vehicle

__all__ = ["box_cover", "boxes_inside", "fes_support", "fg_cover", "foot_cut", "model_boxes", "scene_watch"]


def fes_support(features: FrameFeatures, camera: Camera, v: Vehicle) -> float:
    """Mean FES support per rectangle of ``v``'s model at its pose (a vehicle's edges: > 0)."""
    s, n = fes_scores(features, camera, v.shape, v.pose, with_count=True)
    return float(s[0] / n[0]) if n[0] > 0 else -np.inf


def fg_cover(integral: np.ndarray, v: Vehicle, camera: Camera) -> float:
    """The fraction of foreground pixels in ``v``'s projected model box (``integral``: of the mask)."""
    uv, _ = project_models(camera, v.shape, v.pose)
    return float(box_cover(integral, model_boxes(uv, camera.width, camera.height))[0])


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


def foot_cut(boxes_px: np.ndarray, tracked: np.ndarray, band_px: int) -> np.ndarray:
    """(M,) bool: the residual blob's bottom edge lies on a tracked model's silhouette ``tracked`` (H, W)
    bool — the ``band_px`` rows below its box (x1, y1, x2, y2 px, x2/y2 exclusive) hold a tracked pixel
    within its columns: a model in front hides its foot, and the blob's "foot" is that model's outline."""
    b = np.asarray(boxes_px, dtype=np.float64).reshape(-1, 4)
    # the band under each box in box_cover's inclusive pixels: columns x1 … x2 − 1, rows y2 … y2 + band − 1
    band = np.stack([b[:, 0], b[:, 3], b[:, 2] - 1, b[:, 3] + band_px - 1], axis=1)
    return box_cover(cv2.integral(tracked.astype(np.uint8)), band) > 0


def model_boxes(uv: np.ndarray, width: int, height: int) -> np.ndarray:
    """(T, 4) boxes of projected models (T, 16, 2), clipped to the image (px)."""
    with np.errstate(invalid="ignore"):
        lo = np.clip(np.nanmin(uv, axis=1), 0, [width - 1, height - 1])
        hi = np.clip(np.nanmax(uv, axis=1), 0, [width - 1, height - 1])
    return np.concatenate([lo, hi], axis=1)


def boxes_inside(boxes_px: np.ndarray, width: int, height: int) -> np.ndarray:
    """(T,) bool: the (T, 4) boxes (clipped to the image, :func:`model_boxes`) keep 2 px from every border."""
    b = np.asarray(boxes_px, float).reshape(-1, 4)
    return (b[:, 0] >= 2) & (b[:, 1] >= 2) & (b[:, 2] <= width - 3) & (b[:, 3] <= height - 3)


def scene_watch(boxes_px: np.ndarray, blob_boxes_px: np.ndarray, speed_mps: np.ndarray, tracked_hidden: np.ndarray,
                width: int, height: int, min_speed_mps: float, seen_ratio: float) -> tuple[np.ndarray, np.ndarray]:
    """What :func:`.occlusion.scene_occlusion` needs besides the cover, (T,) bool each:

    watched — moving (≥ ``min_speed_mps``), the predicted model box (T, 4) inside the image and
    nothing tracked hiding it (``tracked_hidden``): its foreground cover may say an untracked
    occluder hides it;
    whole_blob — a blob touching the box (IoU > 0) has at least ``seen_ratio`` of its area: a
    vehicle in full view whose model slid off it still has its whole blob beside the model (a
    vehicle going behind something keeps only the blob of the part still in view)."""
    b = np.asarray(boxes_px, float).reshape(-1, 4)
    watched = boxes_inside(b, width, height) & (np.asarray(speed_mps) >= min_speed_mps) & \
        ~np.asarray(tracked_hidden, bool)
    blobs = np.asarray(blob_boxes_px, float).reshape(-1, 4)
    whole = np.zeros(len(b), bool)
    if len(blobs) and len(b):
        touch = box_iou(b, blobs) > 0  # (T, B)
        # the blob's area over the model box's: A_blob / A_model
        ratio = np.prod(blobs[:, 2:] - blobs[:, :2], axis=1)[None] / \
            np.maximum(np.prod(b[:, 2:] - b[:, :2], axis=1), 1.0)[:, None]
        whole = np.any(touch & (ratio >= seen_ratio), axis=1)
    return watched, whole
