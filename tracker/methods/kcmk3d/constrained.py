"""Constrained multiple-kernel tracking (Lee 2013 eq. 2–3; Chu et al. 2011):

    x̂ = argmin J(x)  subject to  C(x) = 0,          (eq. 2)

J the weighted kernel cost of eq. 1, started from the Kalman prediction.  Two
forms, chosen by :attr:`ConstrainedParams.form`:

``"kernel2d"`` — the paper's form.  x stacks the image centres (x_k, y_k) of the
visible kernels; C(x) keeps each at its distance L_k and angle φ_k from the
reference kernel K{IV} (the roof when visible; eq. 3):

    (x_k − x_IV)² + (y_k − y_IV)² = L_k²,   (y_k − y_IV) cos φ_k − (x_k − x_IV) sin φ_k = 0

(the paper's ``(y_k − y_IV)/(x_k − x_IV) = tan φ_k`` multiplied out, defined at
φ = ±90°; the first divided by 2 L_k, same zero set, both rows in pixels).  Each
iteration takes a descent step projected on the constraints' tangent space and a
Gauss–Newton return onto C = 0:

    Δx = −α (I − C_x (C_xᵀ C_x)⁻¹ C_xᵀ) ∇J,    then   Δx = −C_x (C_xᵀ C_x)⁻¹ C(x)  until ‖C‖ ≤ tol,

C_x = ∂Cᵀ/∂x (n × m, one column per constraint).  L_k and φ_k come from the
model projected at the prediction, renewed (:func:`layout_is_stale`) when the
vehicle's image scale or heading has changed past a threshold.

``"pose3d"`` — the natural 3-D form: x = (x, y, yaw) on the ground plane; every
kernel is the model's face projected at that pose, so the kernels keep their
3-D layout and C(x) = 0 holds by construction; the step is a plain descent.

In both, ∇J comes from central differences of the kernels' similarities (one
batch of shifted candidates) with the weights w_i of eq. 1 held at the current
iterate (re-weighted each iteration), and the step length from a batched line
search that keeps only a step that lowers J.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

__all__ = ["FORMS", "ConstrainedParams", "KernelLayout", "make_layout", "layout_is_stale", "constraints",
           "constraint_jacobian", "tangent_projection", "restore", "projected_step", "track_kernels_2d",
           "track_pose_3d", "ROOF_KERNEL"]

FORMS: tuple[str, ...] = ("pose3d", "kernel2d")
#: K{IV}, the reference kernel of eq. 3 (0-based index of K4, the roof).
ROOF_KERNEL = 3
#: simi(polygons (B, K, V, 2)) → (B, K) similarities of the candidates' kernels.
KernelScore = Callable[[np.ndarray], np.ndarray]
#: simi(poses (B, 3)) → (B, K) similarities of the kernels of the model at each pose.
PoseScore = Callable[[np.ndarray], np.ndarray]
_STEPS = np.array([1.0, 0.5, 0.25])  # the line search's fractions of the full step


@dataclass(frozen=True)
class ConstrainedParams:
    """Parameters of the constrained optimisation.

    Attributes
    ----------
    form : ``"pose3d"`` (ground-plane pose) or ``"kernel2d"`` (the paper's image kernels, eq. 3)
    max_iterations : projected-gradient iterations per frame (lab code: at most 5)
    step_px : largest image displacement of one descent step (pixels; pose3d: at the vehicle)
    diff_px : finite-difference step of ∇J (pixels; pose3d: at the vehicle)
    constraint_tol_px : the Gauss–Newton return stops at ‖C(x)‖_∞ ≤ this (pixels)
    max_restore : most Gauss–Newton iterations of one return
    scale_threshold : relative change of the kernels' image scale that renews L_k, φ_k
    heading_threshold_rad : change of the vehicle's heading that renews L_k, φ_k
    """

    form: str = "pose3d"
    max_iterations: int = 5
    step_px: float = 3.0
    diff_px: float = 1.5
    constraint_tol_px: float = 1e-6
    max_restore: int = 20
    scale_threshold: float = 0.1
    heading_threshold_rad: float = math.radians(10.0)

    def __post_init__(self) -> None:
        if self.form not in FORMS:
            raise ValueError(f"constrained 'form': expected one of {', '.join(FORMS)}, found {self.form!r}")
        for name in ("max_iterations", "max_restore"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and v >= 1):
                raise ValueError(f"constrained {name!r}: expected an int ≥ 1, found {v!r}")
        for name in ("step_px", "diff_px", "constraint_tol_px", "scale_threshold", "heading_threshold_rad"):
            if not float(getattr(self, name)) > 0:
                raise ValueError(f"constrained {name!r}: expected > 0, found {getattr(self, name)!r}")


@dataclass(frozen=True)
class KernelLayout:
    """The constants of eq. 3 for one vehicle: the template of its visible kernels.

    Attributes
    ----------
    kernels : (K,) indices of the visible kernels (0-based K1..K11)
    ref : position of K{IV} in ``kernels``
    polys : (K, V, 2) the kernels' polygons when the constants were set (pixels)
    centres : (K, 2) their centres (pixels)
    L : (K,) distances L_k,IV (pixels; 0 for the reference)
    phi : (K,) angles φ_k,IV of the axis to the reference from the image u axis (radians)
    scale : the image scale then (pixels per metre at the vehicle)
    heading_rad : the vehicle's heading then
    """

    kernels: np.ndarray
    ref: int
    polys: np.ndarray
    centres: np.ndarray
    L: np.ndarray
    phi: np.ndarray
    scale: float
    heading_rad: float


def make_layout(polys: np.ndarray, kernels: np.ndarray, scale: float, heading_rad: float) -> KernelLayout:
    """The eq. 3 constants of the kernels ``kernels`` (K,) with polygons ``polys`` (K, V, 2):
    centres c_k = mean of the distinct vertices, L_k = ‖c_k − c_IV‖, φ_k = atan2(Δy, Δx)."""
    kernels = np.asarray(kernels, dtype=np.int64)
    hits = np.nonzero(kernels == ROOF_KERNEL)[0]
    centres = np.array([_centre(p) for p in polys]).reshape(-1, 2)
    if hits.size:
        ref = int(hits[0])
    else:  # no roof in view: the largest visible kernel is the reference
        ref = int(np.argmax([_area(p) for p in polys]))
    d = centres - centres[ref]
    return KernelLayout(kernels, ref, np.asarray(polys, float), centres, np.hypot(d[:, 0], d[:, 1]),
                        np.arctan2(d[:, 1], d[:, 0]), float(scale), float(heading_rad))


def layout_is_stale(layout: KernelLayout, kernels: np.ndarray, scale: float, heading_rad: float,
                    params: ConstrainedParams) -> bool:
    """The constants must be renewed: other kernels are visible, or |s / s₀ − 1| > threshold,
    or the heading moved more than its threshold."""
    if not np.array_equal(layout.kernels, np.asarray(kernels)):
        return True
    d_heading = abs((heading_rad - layout.heading_rad + math.pi) % (2 * math.pi) - math.pi)
    return abs(scale / layout.scale - 1.0) > params.scale_threshold or d_heading > params.heading_threshold_rad


def _centre(poly: np.ndarray) -> np.ndarray:
    return np.unique(np.round(poly, 9), axis=0).mean(axis=0)


def _area(poly: np.ndarray) -> float:
    # shoelace: A = ½ |Σ (u_i v_{i+1} − u_{i+1} v_i)|
    return 0.5 * abs(float(np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1])))


def constraints(c: np.ndarray, layout: KernelLayout) -> np.ndarray:
    """C(x), (2(K − 1),) pixels, for kernel centres ``c`` (K, 2) (eq. 3, rows per non-reference kernel:
    (‖c_k − c_IV‖² − L_k²) / (2 L_k) and (y_k − y_IV) cos φ_k − (x_k − x_IV) sin φ_k)."""
    others = _others(layout)
    d = c[others] - c[layout.ref]
    L, phi = layout.L[others], layout.phi[others]
    c1 = ((d ** 2).sum(1) - L ** 2) / (2 * L)
    c2 = d[:, 1] * np.cos(phi) - d[:, 0] * np.sin(phi)
    return np.column_stack([c1, c2]).ravel()


def constraint_jacobian(c: np.ndarray, layout: KernelLayout) -> np.ndarray:
    """C_x = ∂Cᵀ/∂x, (2K, 2(K − 1)): row 2k + j is ∂/∂(coordinate j of kernel k), one column
    per constraint of :func:`constraints`."""
    K = len(c)
    others = _others(layout)
    d = c[others] - c[layout.ref]
    L, phi = layout.L[others], layout.phi[others]
    Cx = np.zeros((2 * K, 2 * len(others)))
    r = 2 * layout.ref
    for m, k in enumerate(others):
        g1 = d[m] / L[m]  # ∂c1/∂c_k = (c_k − c_IV) / L_k
        g2 = np.array([-math.sin(phi[m]), math.cos(phi[m])])  # ∂c2/∂c_k
        Cx[2 * k:2 * k + 2, 2 * m], Cx[r:r + 2, 2 * m] = g1, -g1
        Cx[2 * k:2 * k + 2, 2 * m + 1], Cx[r:r + 2, 2 * m + 1] = g2, -g2
    return Cx


def _others(layout: KernelLayout) -> np.ndarray:
    return np.array([k for k in range(len(layout.kernels)) if k != layout.ref], dtype=np.int64)


def tangent_projection(Cx: np.ndarray) -> np.ndarray:
    """P = I − C_x (C_xᵀ C_x)⁻¹ C_xᵀ, the projector onto the tangent space of C = 0."""
    n = Cx.shape[0]
    if Cx.shape[1] == 0:
        return np.eye(n)
    return np.eye(n) - Cx @ np.linalg.solve(Cx.T @ Cx, Cx.T)


def restore(c: np.ndarray, layout: KernelLayout, params: ConstrainedParams) -> np.ndarray:
    """Gauss–Newton return onto C = 0: x ← x − C_x (C_xᵀ C_x)⁻¹ C(x) until ‖C‖_∞ ≤ tol."""
    c = np.array(c, dtype=np.float64)
    if len(c) < 2:
        return c
    for _ in range(params.max_restore):
        C = constraints(c, layout)
        if np.max(np.abs(C)) <= params.constraint_tol_px:
            break
        Cx = constraint_jacobian(c, layout)
        # Δx = −C_x (C_xᵀ C_x)⁻¹ C(x)
        c = c - (Cx @ np.linalg.solve(Cx.T @ Cx, C)).reshape(-1, 2)
    return c


def projected_step(c: np.ndarray, grad: np.ndarray, alpha: float, layout: KernelLayout,
                   params: ConstrainedParams) -> np.ndarray:
    """One projected-gradient step from feasible centres ``c`` (K, 2) along ∇J ``grad`` (K, 2):
    Δx = −α P ∇J, then the Gauss–Newton return onto C = 0."""
    P = tangent_projection(constraint_jacobian(c, layout))
    c_new = c - alpha * (P @ grad.ravel()).reshape(-1, 2)  # Δx = −α (I − C_x (C_xᵀ C_x)⁻¹ C_xᵀ) ∇J
    return restore(c_new, layout, params)


def _weights(simi: np.ndarray) -> np.ndarray:
    """w_i = γ simi_i, Σ w = K (eq. 1), held fixed while a step is chosen."""
    total = simi.sum()
    return simi * (len(simi) / total) if total > 0 else np.zeros_like(simi)


def track_kernels_2d(score: KernelScore, c0: np.ndarray, layout: KernelLayout,
                     params: ConstrainedParams) -> tuple[np.ndarray, np.ndarray]:
    """The paper's form: minimise J over the kernel centres from the predicted ``c0`` (K, 2)
    subject to eq. 3.  ``score`` maps kernel polygons (B, K, V, 2) to similarities (B, K).
    Returns the centres (K, 2), feasible, and their similarities (K,)."""
    h = params.diff_px
    shifts = np.array([[h, 0.0], [-h, 0.0], [0.0, h], [0.0, -h]])

    def polys_at(centres: np.ndarray) -> np.ndarray:  # (B, K, 2) → (B, K, V, 2): the template translated
        return layout.polys[None] + (centres - layout.centres[None])[:, :, None, :]

    c = restore(c0, layout, params)
    simi = score(polys_at(c[None]))[0]
    for _ in range(params.max_iterations):
        w = _weights(simi)
        s = score(polys_at(c[None] + shifts[:, None, :]))  # (4, K)
        # ∂J/∂c_k = −w_k ∂simi_k/∂c_k, central differences
        grad = -w[:, None] * np.column_stack([s[0] - s[1], s[2] - s[3]]) / (2 * h)
        if not np.any(grad):
            break
        P = tangent_projection(constraint_jacobian(c, layout)) if len(c) > 1 else np.eye(2)
        g = (P @ grad.ravel()).reshape(-1, 2)
        peak = np.max(np.linalg.norm(g, axis=1))
        if peak == 0:
            break
        cand = np.array([restore(c - t * params.step_px * g / peak, layout, params) for t in _STEPS])
        s_c = score(polys_at(cand))
        J_c = np.sum(w * (1 - s_c), axis=1)  # J = Σ w_i (1 − simi_i), w fixed
        best = int(np.argmin(J_c))
        if J_c[best] >= np.sum(w * (1 - simi)):
            break
        c, simi = cand[best], s_c[best]
    return c, simi


def track_pose_3d(score: PoseScore, pose0: np.ndarray, metres_per_px: float, half_length_px: float,
                  params: ConstrainedParams) -> tuple[np.ndarray, np.ndarray]:
    """The 3-D form: minimise J over the pose (x, y, yaw) from the predicted ``pose0`` (3,).
    ``score`` maps poses (B, 3) to the similarities (B, K) of the model's kernels there;
    ``metres_per_px`` and ``half_length_px`` (the vehicle's half length in the image) convert
    the pixel steps to metres and radians.  Returns the pose (3,) and its similarities (K,)."""
    # δ: a pixel step at the vehicle in each coordinate — (m/px, m/px, rad/px)
    unit = np.array([metres_per_px, metres_per_px, 1.0 / max(half_length_px, 1.0)])
    delta = params.diff_px * unit
    x = np.asarray(pose0, dtype=np.float64).copy()
    simi = score(x[None])[0]
    for _ in range(params.max_iterations):
        w = _weights(simi)
        cand = x[None] + np.vstack([np.diag(delta), -np.diag(delta)])
        s = score(cand)  # (6, K)
        # ∂J/∂x_j = −Σ_i w_i ∂simi_i/∂x_j, central differences; in pixel units g_j = ∂J/∂x_j · δ_j/diff_px
        dJ = -(s[:3] - s[3:]) @ w / (2 * delta)
        g = dJ * unit
        norm = np.linalg.norm(g)
        if norm == 0:
            break
        step = -params.step_px * (g / norm) * unit  # Δx = −α ∇J in pixel-scaled coordinates
        trial = x[None] + _STEPS[:, None] * step[None]
        s_t = score(trial)
        J_t = np.sum(w * (1 - s_t), axis=1)
        best = int(np.argmin(J_t))
        if J_t[best] >= np.sum(w * (1 - simi)):
            break
        x, simi = trial[best], s_t[best]
    return x, simi
