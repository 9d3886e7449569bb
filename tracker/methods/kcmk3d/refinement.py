"""Step 6's per-frame pose refinement of one track on the FES (the fitted 3-D model of this
frame), and, with ``refine.occluded=mask``, of a track that other tracked models partly hide:
refined on what it shows, the pixels of the models in front of it neutral
(docs/kcmk3d-tracking.md, "A partly hidden vehicle refined on what it shows")."""
from __future__ import annotations

import math

import cv2
import numpy as np

from synth.camera import Camera

from ...boxes import box_iou
from .emna import PoseRefineParams, refine_pose
from .fes import FESParams, FrameFeatures, fes_scores, neutral_where, visible_rectangles
from .kalman3d import pose_R
from .kernel_pose import ground_covariance, image_scale
from .lifecycle import model_boxes, silhouette_mask
from .occlusion import in_front

__all__ = ["reports_refined", "models_in_front", "occluder_mask", "grid_start", "refine_track_pose", "crowded",
           "image_spread", "fes_information", "curvature_R", "static_edge_mask", "static_edges"]


def reports_refined(camera: Camera, shape: np.ndarray, pose: np.ndarray, rp: PoseRefineParams) -> bool:
    """Whether a track with a refined pose this frame reports it (``rp.report``): "refined" always,
    "filter" never, "large" where its model at ``pose`` (the filter's) is at least ``rp.report_min_px``
    long in the image (the long side of its projected box)."""
    if rp.report != "large":
        return rp.report == "refined"
    x1, y1, x2, y2 = model_boxes(camera, shape, pose[None])[0]
    return max(x2 - x1, y2 - y1) >= rp.report_min_px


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


def grid_start(features: FrameFeatures, camera: Camera, shape: np.ndarray, start: np.ndarray, radius_m: float,
               n: int) -> np.ndarray:
    """The best by FES of ``start`` (3,) and the n × n ground positions within ± ``radius_m`` of it
    (its yaw): where the EMNA begins (``refine.grid_m``)."""
    # candidates c_ij = start + (g_i, g_j, 0),  g = linspace(−r, r, n);  the start itself kept
    g = np.linspace(-radius_m, radius_m, n)
    gx, gy = np.meshgrid(g, g)
    cand = np.empty((gx.size + 1, 3))
    cand[0] = start
    cand[1:, 0], cand[1:, 1], cand[1:, 2] = start[0] + gx.ravel(), start[1] + gy.ravel(), start[2]
    scores = fes_scores(features, camera, np.repeat(np.asarray(shape, float)[None], len(cand), axis=0), cand)
    return cand[int(np.argmax(scores))]


def refine_track_pose(camera: Camera, features: FrameFeatures, shape: np.ndarray, start: np.ndarray,
                      P_pred: np.ndarray, uv_pred: np.ndarray, pose_pred: np.ndarray, mask: np.ndarray | None,
                      rp: PoseRefineParams, fes: FESParams, rng: np.random.Generator,
                      noise_factor: float = 1.0, crowded: bool = False,
                      static: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray] | None:
    """One track's pose refined on the FES from ``start`` (3,) over the filter's predicted spread
    (``P_pred`` its (6, 6) predicted covariance) with its (3, 3) noise as a measurement of the filter
    (``rp.noise``: "fixed" — σ = ``noise_factor`` × ``rp.std_px`` at the vertices mapped to the ground,
    σ_ψ = ``noise_factor`` × ``rp.yaw_std_rad``; "curvature" — :func:`curvature_R` × ``noise_factor``²),
    or None: its predicted model (``uv_pred`` (16, 2),
    ``pose_pred``) not inside the image, the fit explaining no edges (support < ``rp.min_support``),
    or — a partly hidden track, ``mask`` the pixels of the models in front of it — more than
    ``rp.max_hidden_fraction`` of its predicted silhouette under the mask or fewer than
    ``rp.min_visible_rects`` of its rectangles outside it.  ``mask`` None: nothing hides it.  ``static``
    ((H, W) bool or None, :func:`static_edge_mask`): the background's edges, neutral too; a model at the
    start or refined pose with under ``rp.static_min_fraction`` of its rectangles off them: None."""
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
    if static is not None:
        if not _shows_enough(camera, shape, start, static, mask, rp, fes):
            return None
        features = neutral_where(features, static)
    if rp.grid_m > 0:
        start = grid_start(features, camera, shape, start, rp.grid_m, rp.grid_n)
    # refine.spread=image where no other tracked model is near (:func:`crowded`): a long search
    # along the line of sight reaches the vehicle ahead or behind
    L = image_spread(camera, shape, start, P_pred, rp) if rp.spread == "image" and not crowded else None
    pose, support = refine_pose(features, camera, shape, start, s_xy, s_yaw, rp, rng, L)
    if support < rp.min_support and rp.retry_sigma_m > s_xy:  # lost: a wider search, once
        pose, support = refine_pose(features, camera, shape, start, rp.retry_sigma_m, s_yaw, rp, rng)
    if support < rp.min_support or (static is not None
                                    and not _shows_enough(camera, shape, pose, static, mask, rp, fes)):
        return None  # … or found where the background's edges are
    if rp.noise == "curvature":
        return pose, noise_factor ** 2 * curvature_R(features, camera, shape, pose, rp)
    k = noise_factor
    return pose, pose_R(ground_covariance(camera, shape, pose, k * rp.std_px), k * rp.yaw_std_rad)


def _shows_enough(camera: Camera, shape: np.ndarray, pose: np.ndarray, static: np.ndarray, mask: np.ndarray | None,
                  rp: PoseRefineParams, fes: FESParams) -> bool:
    """Whether the model at ``pose`` has at least ``rp.static_min_fraction`` of its rectangles (in the
    image, outside ``mask``) off the background's edges ``static``."""
    free = np.zeros_like(static) if mask is None else mask
    n = visible_rectangles(camera, shape, pose, free, fes)
    return n > 0 and visible_rectangles(camera, shape, pose, static | free, fes) >= rp.static_min_fraction * n


def crowded(boxes: np.ndarray, i: int) -> bool:
    """Whether another of the model boxes ``boxes`` (T, 4) px touches box ``i`` widened by its own
    width and height on each side."""
    b = np.asarray(boxes, float).reshape(-1, 4)
    w, h = b[i, 2] - b[i, 0], b[i, 3] - b[i, 1]
    wide = b[i] + [-w, -h, w, h]
    return bool((box_iou(wide, np.delete(b, i, axis=0)) > 0).any())


def image_spread(camera: Camera, shape: np.ndarray, start: np.ndarray, P_pred: np.ndarray,
                 rp: PoseRefineParams) -> np.ndarray:
    """(2, 2) L, L Lᵀ = C: the start spread of ``refine.spread=image`` — ``rp.sigma_px`` at the model's
    vertices mapped to the ground plus the filter's predicted covariance of the position (its axes' σ
    at most ``rp.max_sigma_m``, as in "ground": a track that coasted does not search wide across the
    line of sight), each axis's σ clipped to [``rp.min_sigma_m``, ``rp.max_spread_m``]."""
    # P' = V diag(min(μ, σ_max²)) Vᵀ of P⁻_xy = V diag(μ) Vᵀ
    P_xy = np.asarray(P_pred, float)[:2, :2]
    mu, V = np.linalg.eigh(0.5 * (P_xy + P_xy.T))
    P_xy = (V * np.clip(np.nan_to_num(mu, nan=0.0), 0.0, rp.max_sigma_m ** 2)) @ V.T
    # C = σ_px² (mean_i J_iᵀ J_i)⁻¹ + P';  C = U diag(λ) Uᵀ, λ clipped;  L = U diag(√λ)
    C = ground_covariance(camera, shape, start, rp.sigma_px) + P_xy
    lam, U = np.linalg.eigh(0.5 * (C + C.T))
    lam = np.clip(np.nan_to_num(lam, nan=rp.max_spread_m ** 2), rp.min_sigma_m ** 2, rp.max_spread_m ** 2)
    return U * np.sqrt(lam)


def fes_information(features: FrameFeatures, camera: Camera, shape: np.ndarray, pose: np.ndarray,
                    step: np.ndarray) -> np.ndarray:
    """(3, 3) I = −∂²FES/∂θ² of one model at ``pose`` θ = (x, y, ψ), central differences of
    ``step`` (h_x, h_y, h_ψ), the 19 poses in one vectorised FES call:

        I_ii = −(f(θ + h_i) − 2 f(θ) + f(θ − h_i)) / h_i²
        I_ij = −(f(θ + h_i + h_j) − f(θ + h_i − h_j) − f(θ − h_i + h_j) + f(θ − h_i − h_j)) / (4 h_i h_j)"""
    h = np.asarray(step, dtype=np.float64)
    E = np.diag(h)
    pairs = [(i, j) for i in range(3) for j in range(i + 1, 3)]
    poses = [pose] + [pose + sgn * E[i] for i in range(3) for sgn in (1, -1)]
    poses += [pose + a * E[i] + b * E[j] for i, j in pairs for a, b in ((1, 1), (1, -1), (-1, 1), (-1, -1))]
    f = fes_scores(features, camera, shape, np.asarray(poses))
    info = np.empty((3, 3))
    for i in range(3):
        info[i, i] = -(f[1 + 2 * i] - 2 * f[0] + f[2 + 2 * i]) / h[i] ** 2
    for k, (i, j) in enumerate(pairs):
        q = f[7 + 4 * k: 11 + 4 * k]
        info[i, j] = info[j, i] = -(q[0] - q[1] - q[2] + q[3]) / (4 * h[i] * h[j])
    return info


def curvature_R(features: FrameFeatures, camera: Camera, shape: np.ndarray, pose: np.ndarray,
                rp: PoseRefineParams) -> np.ndarray:
    """(3, 3) noise of a refined pose from the FES's curvature there (a Laplace approximation with
    the FES as a log-likelihood at temperature T = ``rp.curvature_temperature``): in units of the
    steps h (``rp.curvature_step_px`` pixels at the vehicle: h_xy = that × metres per pixel, h_ψ =
    that / half the length in pixels), I_s = D I D (D = diag h, :func:`fes_information`), its
    eigenvalues clipped to [T / s_max², T / s_min²] (s = ``rp.curvature_min_px``,
    ``rp.curvature_max_px`` over the step), R = D (T I_s⁻¹) D.  A direction the image does not fix
    (a partly hidden vehicle sliding under the models in front, a head-on vehicle's depth) gets a
    long R; a well-placed edge a short one."""
    m_per_px, half_px = image_scale(camera, shape, pose)
    px = float(rp.curvature_step_px)
    D = np.diag([px * m_per_px, px * m_per_px, px / half_px])
    I_s = D @ fes_information(features, camera, shape, pose, np.diag(D)) @ D
    I_s = 0.5 * (I_s + I_s.T)
    T = float(rp.curvature_temperature)
    w, U = np.linalg.eigh(I_s)
    # σ in steps within [s_min, s_max]: λ ∈ [T / s_max², T / s_min²]
    s_min, s_max = rp.curvature_min_px / px, rp.curvature_max_px / px
    w = np.clip(np.nan_to_num(w, nan=0.0), T / s_max ** 2, T / s_min ** 2)
    return D @ (U @ np.diag(T / w) @ U.T) @ D


def static_edge_mask(background_bgr: np.ndarray, size: tuple[int, int], rp: PoseRefineParams) -> np.ndarray:
    """(H, W) bool of ``size`` (W, H): the pixels within ``rp.static_edge_px`` of an edge of the
    background model's image ``background_bgr`` (any scale) — |∇B| > ``rp.static_threshold``
    (grey levels per pixel, Sobel / 8, at full resolution), B the background's grey image
    brought to ``size``.  What stands still there (an untracked occluder's outline, a kerb) is no
    vehicle's edge; a vehicle's edge is not in the background unless it stood still."""
    W, H = size
    grey = cv2.cvtColor(np.asarray(background_bgr), cv2.COLOR_BGR2GRAY).astype(np.float32)
    if grey.shape != (H, W):
        grey = cv2.resize(grey, (W, H), interpolation=cv2.INTER_LINEAR)
    # |∇B| = √(Sx² + Sy²) / 8
    gx, gy = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3), cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3)
    edge = (np.hypot(gx, gy) / 8.0 > rp.static_threshold).astype(np.uint8)
    r = int(rp.static_edge_px)
    if r > 0:
        edge = cv2.dilate(edge, cv2.getStructuringElement(cv2.MORPH_RECT, (2 * r + 1, 2 * r + 1)))
    return edge.astype(bool)


def static_edges(detector, rp: PoseRefineParams, foreground: np.ndarray) -> np.ndarray | None:
    """(H, W) bool: the background's edges that the frame shows — :func:`static_edge_mask` of
    ``detector``'s (:class:`~tracker.detect.BlobDetector`) background model, at its camera's resolution,
    outside this frame's ``foreground`` ((H, W) bool: where a vehicle covers a lane mark the mark is not
    seen); None with ``rp.static_edges`` false or before the first frame."""
    bg = detector.background_image() if rp.static_edges else None
    if bg is None:
        return None
    fg = np.asarray(foreground, np.uint8)
    e = int(rp.static_inside_px)
    if e > 0:  # the foreground's rim stays static: the vehicle's side of an occluder's outline
        fg = cv2.erode(fg, cv2.getStructuringElement(cv2.MORPH_RECT, (2 * e + 1, 2 * e + 1)))
    return static_edge_mask(bg, (detector.camera.width, detector.camera.height), rp) & (fg == 0)
