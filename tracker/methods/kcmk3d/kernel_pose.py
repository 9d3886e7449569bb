"""One vehicle's kernel measurement in one frame: the fitted model's visible faces as kernels,
tracked by the constrained multiple-kernel optimisation (either form) from the prediction.

Glue between :mod:`.kernels` (histograms, eq. 1), :mod:`.constrained` (eq. 2–3) and
:mod:`.geometry` (projection): the score functions the optimiser calls, the
conversion of the 2-D form's kernel displacement to a ground-plane pose, and the ground
covariance of a pose measured in pixels (:func:`ground_covariance`, every measurement of step 6).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from synth.camera import Camera
from synth.vehicle import KERNELS, vertices_world_batch

from .constrained import ConstrainedParams, KernelLayout, layout_is_stale, make_layout, track_kernels_2d, \
    track_pose_3d
from .geometry import project_models
from .kernels import KernelParams, face_polygons, kernel_histograms, kl_similarity

__all__ = ["KernelMeasurement", "in_image", "image_scale", "ground_covariance", "reference_histograms", "measure_pose",
           "similarities"]


@dataclass(frozen=True)
class KernelMeasurement:
    """The outcome of one vehicle's kernel tracking in one frame.

    pose : (3,) x, y, yaw found (metres, radians)
    simi : (11,) similarity of each kernel at ``pose`` to its reference (0 where not measured)
    measured : (11,) bool — the kernels that took part (visible, unhidden, with a reference)
    layout : the 2-D form's eq. 3 constants after this frame (None for the 3-D form)
    """

    pose: np.ndarray
    simi: np.ndarray
    measured: np.ndarray
    layout: KernelLayout | None


def in_image(uv_px: np.ndarray, width: int, height: int) -> np.ndarray:
    """(..., 11) bool: every vertex of the kernel lies inside the image (a face counts only
    when completely visible in the view)."""
    ok = np.all(np.isfinite(uv_px), axis=-1) & (uv_px[..., 0] >= 0) & (uv_px[..., 0] <= width - 1) \
        & (uv_px[..., 1] >= 0) & (uv_px[..., 1] <= height - 1)  # (..., 16)
    return np.stack([ok[..., list(f)].all(axis=-1) for f in KERNELS], axis=-1)


def image_scale(camera: Camera, shape: np.ndarray, pose: np.ndarray) -> tuple[float, float]:
    """(metres per pixel at the vehicle, half the vehicle's length in pixels) at ``pose``."""
    uv, depth = project_models(camera, shape, pose)
    f = float(camera.K[0, 0])
    z = float(np.nanmean(depth[0])) if np.any(np.isfinite(depth[0])) else 1e3
    m_per_px = max(z, 0.1) / f  # Δx ≈ z Δu / f
    # the front face's and the rear face's mean image point, over their vertices in front of the camera
    ends = uv[0, [0, 3, 4, 7, 1, 2, 5, 6]]
    ok = np.isfinite(ends).all(axis=1)
    if ok[:4].any() and ok[4:].any():
        front, rear = ends[:4][ok[:4]].mean(axis=0), ends[4:][ok[4:]].mean(axis=0)
        half = 0.5 * float(np.linalg.norm(front - rear))
    else:
        half = 1.0
    return m_per_px, max(half, 1.0)


def ground_covariance(camera: Camera, shape: np.ndarray, pose: np.ndarray, std_px: float,
                      step_m: float = 0.05) -> np.ndarray:
    """(2, 2) covariance of a ground position measured from the image with σ = ``std_px`` at the
    model's vertices: R = σ² (mean_i J_iᵀ J_i)⁻¹, J_i = ∂uv_i/∂(x, y) of vertex i at ``pose``
    (central differences of ``step_m``).  Along the line of sight a far vehicle moves little
    in the image, so R is long there (an isotropic σ · z/f would trust its depth as much as its
    side).  Falls back to (σ z/f)² I where the model is not in front of the camera."""
    d = float(step_m)
    poses = np.asarray(pose, float)[None] + np.array([[d, 0, 0], [-d, 0, 0], [0, d, 0], [0, -d, 0]])
    uv, _ = project_models(camera, shape, poses)
    # J_i = [∂uv_i/∂x, ∂uv_i/∂y]  (16, 2, 2)
    J = np.stack([(uv[0] - uv[1]) / (2 * d), (uv[2] - uv[3]) / (2 * d)], axis=-1)
    A = np.einsum("iak,ial->kl", J, J) / len(J) if np.all(np.isfinite(J)) else None
    if A is None or not np.linalg.cond(A) < 1e8:
        with warnings.catch_warnings():  # a model behind the camera has no pixels
            warnings.simplefilter("ignore", RuntimeWarning)
            m_per_px, _ = image_scale(camera, shape, pose)
        return (std_px * m_per_px) ** 2 * np.eye(2)
    return std_px ** 2 * np.linalg.inv(A)


def reference_histograms(bins: np.ndarray, camera: Camera, shape: np.ndarray, pose: np.ndarray,
                         kernels: np.ndarray, params: KernelParams) -> tuple[np.ndarray, np.ndarray]:
    """Histograms (11, n) of the model's kernels at ``pose`` in this frame and which of the
    ``kernels`` (11,) bool had enough pixels."""
    uv, _ = project_models(camera, shape, pose)
    q, has = kernel_histograms(bins, face_polygons(uv), kernels[None], params)
    return q[0], has[0]


def similarities(bins: np.ndarray, camera: Camera, shape: np.ndarray, pose: np.ndarray, q: np.ndarray,
                 kernels: np.ndarray, params: KernelParams) -> np.ndarray:
    """(11,) simi of each kernel of ``kernels`` (11,) bool at ``pose`` (0 elsewhere)."""
    p, has = reference_histograms(bins, camera, shape, pose, kernels, params)
    return np.where(has, kl_similarity(q, p), 0.0)


def measure_pose(bins: np.ndarray, camera: Camera, shape: np.ndarray, pose_pred: np.ndarray, q: np.ndarray,
                 active: np.ndarray, layout: KernelLayout | None, kp: KernelParams,
                 cp: ConstrainedParams) -> KernelMeasurement:
    """Track the ``active`` (11,) kernels of the model ``shape`` (12,) from the predicted pose
    (3,) against the reference histograms ``q`` (11, n), in the form ``cp.form``."""
    act = np.flatnonzero(active)
    m_per_px, half_px = image_scale(camera, shape, pose_pred)
    if act.size == 0:
        return KernelMeasurement(pose_pred.copy(), np.zeros(len(KERNELS)), active.copy(), layout)
    q_act = q[act]

    def simi_of(polys: np.ndarray) -> np.ndarray:  # (B, K, V, 2) → (B, K)
        p, has = kernel_histograms(bins, polys, np.ones(polys.shape[:2], bool), kp)
        return np.where(has, kl_similarity(q_act[None], p), 0.0)

    if cp.form == "pose3d":
        def score(poses: np.ndarray) -> np.ndarray:  # (B, 3) → (B, K)
            uv, _ = project_models(camera, shape, poses)
            return simi_of(face_polygons(uv)[:, act])

        pose, s = track_pose_3d(score, pose_pred, m_per_px, half_px, cp)
        new_layout = None
    else:
        pose, s, new_layout = _measure_2d(camera, shape, pose_pred, act, layout, simi_of, 1.0 / m_per_px, cp)
    simi = np.zeros(len(KERNELS))
    simi[act] = s
    return KernelMeasurement(pose, simi, active.copy(), new_layout)


def _measure_2d(camera: Camera, shape: np.ndarray, pose_pred: np.ndarray, act: np.ndarray,
                layout: KernelLayout | None, simi_of, px_per_m: float,
                cp: ConstrainedParams) -> tuple[np.ndarray, np.ndarray, KernelLayout]:
    """The paper's form: the kernels' image centres under eq. 3, started at the predicted
    model; the reference kernel's displacement moves the pose (its 3-D centroid is
    back-projected onto the plane at its own height; the yaw stays the prediction's)."""
    uv, _ = project_models(camera, shape, pose_pred)
    polys = face_polygons(uv)[0, act]
    if layout is None or layout_is_stale(layout, act, px_per_m, float(pose_pred[2]), cp):
        layout = make_layout(polys, act, px_per_m, float(pose_pred[2]))
    # c⁰: the template translated so that its reference kernel sits on the predicted model's
    ref_now = polys[layout.ref]
    ref_centre = np.unique(np.round(ref_now, 9), axis=0).mean(axis=0)
    c0 = layout.centres + (ref_centre - layout.centres[layout.ref])
    c, s = track_kernels_2d(simi_of, c0, layout, cp)
    delta_px = c[layout.ref] - c0[layout.ref]
    # the reference face's centroid X_ref (world) moves along the plane z = z_ref to the ray through c_ref
    V = vertices_world_batch(np.atleast_2d(shape), np.atleast_2d(pose_pred))[0]
    X_ref = V[list(KERNELS[int(act[layout.ref])])].mean(axis=0)
    uv_ref, _ = camera.project(X_ref[None])
    X_new = camera.ground_point(uv_ref + delta_px, ground_z_m=float(X_ref[2]))[0]
    pose = pose_pred.copy()
    if np.all(np.isfinite(X_new)):
        pose[:2] += X_new[:2] - X_ref[:2]
    return pose, s, layout
