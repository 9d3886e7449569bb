"""The kernels of KCMK tracking (Lee 2013 §2.1, §3.1): the faces K1–K11 of the
fitted 3-D model projected into the frame.

A kernel's appearance is an HSV histogram of the pixels inside its projected
polygon, each pixel weighted by the *roof* kernel profile (the paper's §4, after
Chu et al. 2011): a hip roof over the polygon, rising linearly from 0 on its
boundary to 1 at its ridge,

    k(p) = d(p, ∂K) / max_{p' ∈ K} d(p', ∂K)        (p inside K, else 0).

Histograms: 8 bins per channel, joint (8 × 8 × 8 = 512 bins), a tiny constant in
every bin, normalised (the lab code).  Similarity from the K-L distance,

    simi = 1 / (1 + D_KL(q ‖ p)),   D_KL(q ‖ p) = Σ_u q_u log(q_u / p_u),

q the reference (previous frame), p the candidate.  Cost (eq. 1)

    J = Σ_i w_i (1 − simi_i),   w_i = γ · simi_i,

γ normalising the weights of the active kernels to Σ w = K_v (lab code); a
kernel that is not completely visible, or that another vehicle hides, weighs 0.

Everything is batched: ``B`` candidate placements × ``F`` faces, rasterised at
once on a sample grid over their common bounding box (no loops over pixels).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from synth.vehicle import KERNELS

from . import compiled

__all__ = ["KernelParams", "MAX_FACE_VERTICES", "hsv_bin_image", "face_polygons", "sample_grid", "inside_polygons",
           "face_areas_px2", "roof_profile", "kernel_histograms", "kl_similarity", "kernel_cost"]

#: The most vertices of a face (K8, K9 are hexagons); shorter faces are padded.
MAX_FACE_VERTICES = max(len(f) for f in KERNELS)
_FACE_INDEX = np.array([list(f) + [f[-1]] * (MAX_FACE_VERTICES - len(f)) for f in KERNELS])  # (11, 6)


@dataclass(frozen=True)
class KernelParams:
    """Appearance of the kernels.

    Attributes
    ----------
    bins : histogram bins per HSV channel (joint histogram of bins³ cells)
    tiny : constant added to every bin before normalising (no empty bin: D_KL stays finite)
    max_samples : the most pixel samples per vehicle (the grid's stride grows to keep to it)
    min_weight : a kernel whose roof weights sum below this (pixel samples) has no histogram
    joint : the joint H×S×V histogram (bins³ cells); False (default): the three channels'
        histograms side by side (3 · bins cells, each channel a third of the mass), whose K-L
        distance is the mean of the channels' — stable on the few dozen pixels of a small face
        where a 512-cell joint histogram is mostly noise
    """

    bins: int = 8
    tiny: float = 1e-4
    max_samples: int = 2048
    min_weight: float = 3.0
    joint: bool = False

    def __post_init__(self) -> None:
        if not (isinstance(self.bins, (int, np.integer)) and 2 <= self.bins <= 32):
            raise ValueError(f"kernels 'bins': expected an int in [2, 32], found {self.bins!r}")
        for name in ("tiny", "max_samples", "min_weight"):
            if not float(getattr(self, name)) > 0:
                raise ValueError(f"kernels {name!r}: expected > 0, found {getattr(self, name)!r}")

    @property
    def n_cells(self) -> int:
        return int(self.bins) ** 3 if self.joint else 3 * int(self.bins)


def hsv_bin_image(frame_bgr: np.ndarray, bins: int = 8) -> np.ndarray:
    """(H, W) int32 joint HSV bin of every pixel, ``b = (h·n/180)·n² + (s·n/256)·n + v·n/256``
    (OpenCV's 8-bit HSV: H in [0, 180), S and V in [0, 256)); computed once per frame."""
    hsv = cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2HSV)
    if compiled.AVAILABLE:  # the same integers in one compiled pass
        return compiled.hsv_bins(hsv, np.int32(bins))
    hsv = hsv.astype(np.int32)
    h = np.minimum(hsv[..., 0] * bins // 180, bins - 1)
    s = hsv[..., 1] * bins // 256
    v = hsv[..., 2] * bins // 256
    return (h * bins + s) * bins + v


def face_polygons(uv_px: np.ndarray) -> np.ndarray:
    """(..., 16, 2) projected model vertices → (..., 11, 6, 2) face polygons K1..K11 in the
    order of :data:`synth.vehicle.KERNELS`; a four-sided face repeats its last vertex (a
    zero-length edge changes neither the inside test nor the distance to the boundary)."""
    return np.asarray(uv_px, dtype=np.float64)[..., _FACE_INDEX, :]


def face_areas_px2(uv_px: np.ndarray) -> np.ndarray:
    """(..., 16, 2) projected model vertices → (..., 11) areas (px²) of the face polygons K1..K11."""
    P = face_polygons(uv_px)
    x, y = P[..., 0], P[..., 1]
    # shoelace: A = ½ |Σ_i x_i y_{i+1} − x_{i+1} y_i|  (a repeated vertex adds nothing)
    return 0.5 * np.abs(np.sum(x * np.roll(y, -1, axis=-1) - np.roll(x, -1, axis=-1) * y, axis=-1))


def sample_grid(polys: np.ndarray, active: np.ndarray, width: int, height: int,
                max_samples: int) -> tuple[np.ndarray, float]:
    """Integer pixel centres (P, 2) on a regular grid over the bounding box of the ``active``
    polygons (clipped to the image), stride s ≥ 1 chosen so that P ≤ ``max_samples``;
    returns the grid and the area one sample stands for (s², pixels)."""
    pts = polys[active].reshape(-1, 2)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if pts.size == 0:
        return np.zeros((0, 2)), 1.0
    u0, v0 = np.maximum(np.floor(pts.min(0)), 0)
    u1, v1 = np.minimum(np.ceil(pts.max(0)), [width - 1, height - 1])
    if u1 < u0 or v1 < v0:
        return np.zeros((0, 2)), 1.0
    area = (u1 - u0 + 1) * (v1 - v0 + 1)
    # s = ⌈√(area / P_max)⌉
    stride = max(1, math.ceil(math.sqrt(area / max_samples)))
    uu, vv = np.meshgrid(np.arange(u0, u1 + 1, stride), np.arange(v0, v1 + 1, stride))
    return np.column_stack([uu.ravel(), vv.ravel()]).astype(np.float64), float(stride * stride)


def inside_polygons(polys: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """(..., V, 2) polygons, (P, 2) points → (..., P) bool: even-odd crossing rule
    (a horizontal ray to +u crosses the boundary an odd number of times)."""
    a = polys[..., :, None, :]  # (..., V, 1, 2) edge starts
    b = np.roll(polys, -1, axis=-2)[..., :, None, :]  # edge ends
    pu, pv = pts[:, 0], pts[:, 1]
    straddle = (a[..., 1] > pv) != (b[..., 1] > pv)
    with np.errstate(divide="ignore", invalid="ignore"):
        # u at which edge a→b meets the row v: u = a_u + (v − a_v)(b_u − a_u)/(b_v − a_v)
        u_cross = a[..., 0] + (pv - a[..., 1]) * (b[..., 0] - a[..., 0]) / (b[..., 1] - a[..., 1])
    crossings = (straddle & (pu < u_cross)).sum(axis=-2)
    return (crossings % 2) == 1


def roof_profile(polys: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """(..., V, 2) polygons, (P, 2) points → (..., P) roof kernel weights in [0, 1]:
    k(p) = d(p, ∂K) / max d inside the polygon, 0 outside.  d is the distance to the nearest
    edge line, |e × (p − a)| / ‖e‖ — the distance to the boundary for a convex face (every
    face of a valid model seen from outside but the two sides, whose notch is shallow)."""
    a = polys[..., :, None, :]
    e = np.roll(polys, -1, axis=-2)[..., :, None, :] - a  # edge vectors b − a
    length = np.hypot(e[..., 0], e[..., 1])  # (..., V, 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        # d_e(p) = |e_u (p_v − a_v) − e_v (p_u − a_u)| / ‖e‖
        d = np.abs(e[..., 0] * (pts[:, 1] - a[..., 1]) - e[..., 1] * (pts[:, 0] - a[..., 0])) / length
    d = np.where(length > 0, d, np.inf).min(axis=-2)
    d = np.where(inside_polygons(polys, pts), d, 0.0)
    peak = d.max(axis=-1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(peak > 0, d / peak, 0.0)


def _aligned_empty(shape: tuple[int, int], dtype, align: int = 64) -> np.ndarray:
    """An uninitialised C-contiguous array whose first element sits on an ``align``-byte boundary."""
    dtype = np.dtype(dtype)
    n = int(np.prod(shape)) * dtype.itemsize
    raw = np.empty(n + align, np.uint8)
    start = (-raw.ctypes.data) % align
    return raw[start:start + n].view(dtype).reshape(shape)


def _tile_weights(polys: np.ndarray, active: np.ndarray, origin: np.ndarray, stride: int,
                  tile_hw: tuple[int, int]) -> np.ndarray:
    """(B, F, th, tw) roof weights of every polygon on the sample grid ``origin + stride·(j, i)``:
    the polygons are filled into one mosaic of non-overlapping tiles (one cv2.fillPoly call,
    8 sub-pixel bits) and one distance transform gives every pixel's distance to its polygon's
    boundary; each tile is then divided by its peak (the roof profile k of the module)."""
    B, F = active.shape
    th, tw = tile_hw
    rows, cols = B, F
    mosaic = np.zeros((rows * (th + 2), cols * (tw + 2)), np.uint8)
    b_idx, f_idx = np.nonzero(active)
    # tile (b, f) starts at (1 + f (tw + 2), 1 + b (th + 2)); sample (j, i) ↔ pixel origin + stride (j, i)
    offs = np.stack([1 + f_idx * (tw + 2), 1 + b_idx * (th + 2)], axis=1).astype(np.float64)
    P = (polys[b_idx, f_idx] - origin) / stride + offs[:, None, :]  # (A, V, 2) mosaic coordinates
    good = np.all(np.isfinite(P), axis=(1, 2))
    if good.any():
        cv2.fillPoly(mosaic, list(np.round(P[good] * 256).astype(np.int32)), 1, lineType=cv2.LINE_8, shift=8)
    # into a 64-byte-aligned buffer: OpenCV's precise distance transform gives results that differ in
    # the last bits with the alignment of its output (measured: 6 different outputs over 16 offsets),
    # which made kcmk3d's runs differ from one another (docs/kcmk3d-tracking.md, "Reproducibility")
    dist = _aligned_empty(mosaic.shape, np.float32)
    cv2.distanceTransform(mosaic, cv2.DIST_L2, cv2.DIST_MASK_PRECISE, dst=dist)
    tiles = dist.reshape(rows, th + 2, cols, tw + 2)[:, 1:-1, :, 1:-1].transpose(0, 2, 1, 3)  # (B, F, th, tw)
    tiles = tiles * active[..., None, None]
    peak = tiles.max(axis=(-2, -1), keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(peak > 0, tiles / peak, 0.0)


def kernel_histograms(bin_img: np.ndarray, polys: np.ndarray, active: np.ndarray,
                      params: KernelParams = KernelParams()) -> tuple[np.ndarray, np.ndarray]:
    """Roof-weighted HSV histograms of every kernel of every candidate.

    Parameters
    ----------
    bin_img : (H, W) int joint HSV bins of the frame (:func:`hsv_bin_image`)
    polys : (B, F, V, 2) kernel polygons in pixels (B candidates, F faces)
    active : (B, F) bool — kernels to measure (completely visible, not hidden)

    Returns
    -------
    hist : (B, F, bins³) float64, each row normalised (tiny constant in every bin);
        rows of kernels without enough samples are uniform
    has : (B, F) bool — the kernel is active and covered at least ``min_weight`` samples

    The samples are the grid of :func:`sample_grid` over the active polygons' common box; the
    weights come from one rasterisation of all polygons (:func:`_tile_weights`), the histograms
    from one ``bincount``.
    """
    B, F = active.shape
    n = params.n_cells
    H, W = bin_img.shape
    pts, area = sample_grid(polys, active, W, H, params.max_samples)
    if len(pts) == 0:
        return np.full((B, F, n), 1.0 / n), np.zeros((B, F), bool)
    stride = int(round(math.sqrt(area)))
    origin = pts.min(axis=0)
    tw = int(round((pts[:, 0].max() - origin[0]) / stride)) + 1
    th = int(round((pts[:, 1].max() - origin[1]) / stride)) + 1
    k = _tile_weights(polys, active, origin, stride, (th, tw)).reshape(B * F, th * tw)
    grid_bins = bin_img[int(origin[1]):int(origin[1]) + th * stride:stride,
                        int(origin[0]):int(origin[0]) + tw * stride:stride].ravel()
    bf, p = np.nonzero(k > 0)
    # h_{bf, u} = Σ_{p: b(p) = u} k_bf(p)   — one bincount for all kernels of all candidates
    if params.joint:
        hist = np.bincount(bf * n + grid_bins[p], weights=k[bf, p], minlength=B * F * n)
    else:  # cells (h, s, v) → h, n_b + s, 2 n_b + v: the three channels side by side
        nb = int(params.bins)
        b = grid_bins[p]
        cells = np.concatenate([b // (nb * nb), nb + (b // nb) % nb, 2 * nb + b % nb])
        hist = np.bincount(np.tile(bf * n, 3) + cells, weights=np.tile(k[bf, p], 3), minlength=B * F * n)
    hist = hist.reshape(B, F, n)
    has = active & (k.sum(-1).reshape(B, F) >= params.min_weight)
    # q_u = (h_u + ε) / Σ (h + ε)
    hist = hist * has[..., None] + params.tiny
    return hist / hist.sum(-1, keepdims=True), has


def kl_similarity(q: np.ndarray, p: np.ndarray) -> np.ndarray:
    """simi = 1 / (1 + D_KL(q ‖ p)), D_KL = Σ_u q_u log(q_u / p_u), over the last axis
    (q the reference, p the candidate; both normalised, no empty bin)."""
    d_kl = np.sum(q * (np.log(q) - np.log(p)), axis=-1)
    return 1.0 / (1.0 + np.maximum(d_kl, 0.0))


def kernel_cost(simi: np.ndarray, active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 1 over the last axis: J = Σ w_i (1 − simi_i), w_i = γ simi_i with γ = K_v / Σ simi
    (Σ w = K_v over the active kernels; inactive kernels weigh 0).  Returns (J (...,), w (..., F))."""
    s = np.where(active, simi, 0.0)
    k_v = active.sum(-1, keepdims=True)
    total = s.sum(-1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        gamma = np.where(total > 0, k_v / total, 0.0)
    w = gamma * s  # w_i = γ · simi_i
    J = np.sum(w * (1.0 - s), axis=-1)  # J = Σ w_i (1 − simi_i)
    return J, w

