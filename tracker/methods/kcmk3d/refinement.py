"""Step 6's per-frame pose refinement of one track on the FES (the fitted 3-D model of this
frame), and, with ``refine.occluded=mask``, of a track that other tracked models partly hide:
refined on what it shows, the pixels of the models in front of it neutral
(docs/kcmk3d-tracking.md, "A partly hidden vehicle refined on what it shows")."""
from __future__ import annotations

import math

import cv2
import numpy as np

from synth.camera import Camera

from .emna import PoseRefineParams, refine_pose
from .fes import FESParams, FrameFeatures, neutral_where, visible_rectangles
from .kernel_pose import image_scale
from .lifecycle import silhouette_mask
from .occlusion import in_front

__all__ = ["models_in_front", "occluder_mask", "refine_track_pose"]


def models_in_front(camera: Camera, V: np.ndarray, boxes: np.ndarray, i: int) -> list[int]:
    """The tracks (indices into ``V`` (T, 16, 3) world vertices, ``boxes`` (T, 4) px) in front of
    track ``i`` — mean camera depth smaller — whose boxes touch its box."""
    return in_front(camera.world_to_camera(V)[..., 2].mean(axis=1), boxes, i)  # mean depth of each model


def occluder_mask(camera: Camera, shapes: np.ndarray, poses: np.ndarray, margin_px: int) -> np.ndarray:
    """(H, W) bool: the silhouettes of the models ``shapes`` (M, 12) at ``poses`` (M, 3), widened by
    ``margin_px``: what they hide of a vehicle behind them, and their own edges beside it, which would
    pull its fit."""
    if len(poses) == 0:
        return np.zeros((camera.height, camera.width), bool)
    mask = silhouette_mask(camera, shapes, poses)
    if margin_px > 0:
        mask = cv2.dilate(mask.astype(np.uint8), np.ones((2 * margin_px + 1, 2 * margin_px + 1), np.uint8)) > 0
    return mask


def refine_track_pose(camera: Camera, features: FrameFeatures, shape: np.ndarray, start: np.ndarray,
                      P_pred: np.ndarray, uv_pred: np.ndarray, pose_pred: np.ndarray, mask: np.ndarray | None,
                      rp: PoseRefineParams, fes: FESParams, rng: np.random.Generator) -> np.ndarray | None:
    """One track's pose refined on the FES from ``start`` (3,) over the filter's predicted spread
    (``P_pred`` its (6, 6) predicted covariance), or None: its predicted model (``uv_pred`` (16, 2),
    ``pose_pred``) not inside the image, the fit explaining no edges (support < ``rp.min_support``),
    or — a partly hidden track, ``mask`` the pixels of the models in front of it — more than
    ``rp.max_hidden_fraction`` of its predicted silhouette under the mask or fewer than
    ``rp.min_visible_rects`` of its rectangles outside it.  ``mask`` None: nothing hides it."""
    W, H = camera.width, camera.height
    if not np.all(np.isfinite(uv_pred)) or uv_pred[:, 0].min() < 1 or uv_pred[:, 1].min() < 1 \
            or uv_pred[:, 0].max() > W - 2 or uv_pred[:, 1].max() > H - 2:
        return None
    m_per_px, _ = image_scale(camera, shape, start)
    # σ_xy = clip(max(s_px · z / f, √(½(P⁻_xx + P⁻_yy))), σ_min, σ_max)
    # σ_ψ = clip(√P⁻_ψψ, σ_ψ,min, 0.3)
    s_xy = float(np.clip(max(rp.sigma_px * m_per_px, math.sqrt(0.5 * (P_pred[0, 0] + P_pred[1, 1]))),
                         rp.min_sigma_m, rp.max_sigma_m))
    s_yaw = float(np.clip(math.sqrt(P_pred[2, 2]), rp.yaw_sigma_rad, 0.3))
    if mask is not None:
        sil = silhouette_mask(camera, shape, pose_pred)
        if (mask & sil).sum() > rp.max_hidden_fraction * max(int(sil.sum()), 1) \
                or visible_rectangles(camera, shape, start, mask, fes) < rp.min_visible_rects:
            return None
        features = neutral_where(features, mask)
    pose, support = refine_pose(features, camera, shape, start, s_xy, s_yaw, rp, rng)
    if support < rp.min_support and rp.retry_sigma_m > s_xy:  # lost: a wider search, once
        pose, support = refine_pose(features, camera, shape, start, rp.retry_sigma_m, s_yaw, rp, rng)
    return pose if support >= rp.min_support else None
