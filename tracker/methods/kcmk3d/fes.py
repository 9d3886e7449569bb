"""The fitness evaluation score (FES) of model hypotheses against a frame.

Lee 2013 §2.2 after Zhang et al. 2012 (../shared/design/algorithms.md §1): project
the 16-vertex model, keep its visible edges (hidden-line test,
:mod:`.geometry`), cut each visible projected edge into rectangles
``rect_length_px`` long, score in each the image gradient's component normal to the
edge, |∂I/∂n| = |∇I · n|, over pixels with |∇I| above a threshold and weighted by a
Gaussian of the distance from the edge, and sum the logs over the rectangles:

    FES(θ) = Σ_e Σ_r log((g_r + g_floor) / g_ref)

The per-frame work is done once (:func:`frame_features`): ``n_orientations``
channels c_k = G_σ ∗ (|∇I · n_k| · [|∇I| > τ]) for the normals n_k at angles kπ/K.
The Gaussian blur G_σ is the weighting across the edge (σ = ``sigma_px``, the
rectangle's width); a rectangle's score g_r is then one bilinear lookup of the
channel nearest the edge's normal at the rectangle's centre.  ``g_ref`` splits
the terms: a rectangle on a real edge adds (g_r > g_ref), one over blank road
costs (log(g_floor / g_ref) < 0), so a model that grows over empty image loses.

Vectorised over the population: one projection of all N hypotheses, one padded
(N, 26, S) grid of rectangle centres, one lookup each — in numpy, or in the
numba kernel of :mod:`.compiled` (``backend``; measured in docs/kcmk3d.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from synth.camera import Camera
from synth.vehicle import vertices_world_batch

from . import compiled
from .geometry import EDGE_INDEX, as_population, model_visibility, outline_edges, resolve_backend, world_vertices

#: OpenCV's most channels of one image (CV_CN_MAX): more orientations are blurred one by one.
_CV_MAX_CHANNELS = 512

__all__ = ["FESParams", "FrameFeatures", "frame_features", "fes_scores", "rectangle_samples", "edge_support",
           "neutral_where", "visible_rectangles"]


@dataclass(frozen=True)
class FESParams:
    """Parameters of the FES.

    Attributes
    ----------
    grad_threshold : τ, pixels with |∇I| ≤ τ (grey levels per pixel, Sobel/8) add nothing
        (the paper's 4)
    n_orientations : K orientation channels of |∇I · n_k|
    sigma_px : σ of the Gaussian weighting across the edge (the rectangle's width)
    rect_length_px : length of a rectangle along the edge (lab code: 3 px)
    max_rects_per_edge : an edge longer than this many rectangles is sampled at this
        many, each weighted by (its rectangles / samples), so the sum is unchanged in
        expectation
    g_floor, g_ref : a rectangle adds log((g_r + g_floor) / g_ref)
    outline_min_support : :func:`edge_support` takes the outline's mean support per rectangle
        where it is at least this (a dark vehicle's outline seen clearly; 10, above any mean: never)
    backend : "auto" (numba where installed), "numba" or "numpy"
    """

    grad_threshold: float = 4.0
    n_orientations: int = 8
    sigma_px: float = 1.0
    rect_length_px: float = 3.0
    max_rects_per_edge: int = 32
    g_floor: float = 1.0
    g_ref: float = 8.0
    outline_min_support: float = 0.5
    backend: str = "auto"

    def __post_init__(self) -> None:
        for name in ("sigma_px", "rect_length_px", "g_floor", "g_ref"):
            if not float(getattr(self, name)) > 0:
                raise ValueError(f"FESParams.{name}: expected > 0, found {getattr(self, name)!r}")
        if not math.isfinite(float(self.outline_min_support)):
            raise ValueError(f"FESParams.outline_min_support: expected a finite number, found "
                             f"{self.outline_min_support!r}")
        if not self.grad_threshold >= 0:
            raise ValueError(f"FESParams.grad_threshold: expected ≥ 0, found {self.grad_threshold!r}")
        for name in ("n_orientations", "max_rects_per_edge"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"FESParams.{name}: expected an int ≥ 1, found {v!r}")
        resolve_backend(self.backend)


@dataclass(frozen=True, eq=False)
class FrameFeatures:
    """The per-frame channels the FES reads.

    Attributes
    ----------
    channels : (H, W, K) float32 — c_k = G_σ ∗ (|∇I · n_k| · [|∇I| > τ]), levels per pixel
        (∇I of the colour channel with the largest |∇I| at each pixel)
    params : the :class:`FESParams` they were made with
    origin_px : (x0, y0) the frame pixel of ``channels[0, 0]`` (a crop, :meth:`crop`)
    frame_size : (W, H) of the whole frame
    """

    channels: np.ndarray
    params: FESParams
    origin_px: tuple[int, int] = (0, 0)
    frame_size: tuple[int, int] | None = None

    def __post_init__(self) -> None:
        if self.frame_size is None:
            object.__setattr__(self, "frame_size", (int(self.channels.shape[1]), int(self.channels.shape[0])))

    def crop(self, box_px, margin_px: int = 8) -> "FrameFeatures":
        """The channels inside ``box_px`` (x1, y1, x2, y2, frame pixels) plus a margin:
        a small copy to keep for later fits (a track's shape frames)."""
        x1, y1, x2, y2 = box_px
        ox, oy = self.origin_px
        H, W = self.channels.shape[:2]
        a = int(np.clip(np.floor(x1) - margin_px - ox, 0, W - 2))
        b = int(np.clip(np.ceil(x2) + margin_px - ox, a + 2, W))
        c = int(np.clip(np.floor(y1) - margin_px - oy, 0, H - 2))
        d = int(np.clip(np.ceil(y2) + margin_px - oy, c + 2, H))
        return FrameFeatures(self.channels[c:d, a:b].copy(), self.params, (ox + a, oy + c), self.frame_size)

    @property
    def height(self) -> int:
        return int(self.channels.shape[0])

    @property
    def width(self) -> int:
        return int(self.channels.shape[1])


def frame_features(frame_bgr: np.ndarray, params: FESParams = FESParams()) -> FrameFeatures:
    """The orientation channels of one frame (``(H, W, 3)`` uint8 BGR or ``(H, W)`` grey)."""
    img = np.asarray(frame_bgr)
    if img.ndim == 2:
        img = img[..., None]
    if img.ndim != 3 or img.shape[2] not in (1, 3):
        raise ValueError(f"frame: expected (H, W, 3) BGR or (H, W) grey, found shape {img.shape}")
    img = img.astype(np.float32)
    # ∇I by Sobel per colour channel, scaled to levels per pixel (Sobel / 8); at each
    # pixel the channel of the largest |∇I| (a red car on a grey road has little grey edge)
    sx = [cv2.Sobel(img[..., c], cv2.CV_32F, 1, 0, ksize=3) for c in range(img.shape[2])]
    sy = [cv2.Sobel(img[..., c], cv2.CV_32F, 0, 1, ksize=3) for c in range(img.shape[2])]
    K = params.n_orientations
    theta = np.arange(K) * np.pi / K
    if resolve_backend(params.backend) == "numba" and K <= _CV_MAX_CHANNELS:
        # the same arithmetic in one pass (compiled.gradient_channels), and one blur of the K
        # channels together (OpenCV filters each channel alike: the same result, measured)
        c = compiled.gradient_channels(np.stack(sx), np.stack(sy), float(params.grad_threshold),
                                       np.array([np.cos(a) for a in theta]), np.array([np.sin(a) for a in theta]))
        blurred = cv2.GaussianBlur(c, (0, 0), params.sigma_px)
        return FrameFeatures(blurred.reshape(c.shape).astype(np.float32), params)
    gx = np.stack(sx, axis=-1) / 8.0
    gy = np.stack(sy, axis=-1) / 8.0
    pick = np.argmax(gx * gx + gy * gy, axis=-1)[..., None]
    gx = np.take_along_axis(gx, pick, axis=-1)[..., 0]
    gy = np.take_along_axis(gy, pick, axis=-1)[..., 0]
    strong = np.hypot(gx, gy) > params.grad_threshold
    channels = np.empty(gx.shape + (K,), dtype=np.float32)
    for k in range(K):  # K channels (8), not pixels
        # c_k = G_σ ∗ (|∇I · n_k| [|∇I| > τ]),  n_k = (cos θ_k, sin θ_k)
        c = np.abs(gx * np.cos(theta[k]) + gy * np.sin(theta[k])) * strong
        channels[..., k] = cv2.GaussianBlur(c, (0, 0), params.sigma_px)
    return FrameFeatures(channels, params)


def neutral_where(features: FrameFeatures, mask: np.ndarray) -> FrameFeatures:
    """The features with the pixels of ``mask`` ((H, W) bool over the whole frame) neutral: every
    channel there is g_ref − g_floor, so a rectangle centred there adds log((g_ref − g_floor +
    g_floor) / g_ref) = 0 — neither support nor cost (what another model hides says nothing of the
    vehicle behind it).  A copy: ``features`` is unchanged."""
    W, H = features.frame_size
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != (H, W):
        raise ValueError(f"neutral_where: expected a ({H}, {W}) mask of the frame, found shape {mask.shape}")
    ox, oy = features.origin_px
    sub = mask[oy:oy + features.height, ox:ox + features.width]
    channels = features.channels.copy()
    channels[sub] = np.float32(features.params.g_ref - features.params.g_floor)
    return FrameFeatures(channels, features.params, features.origin_px, features.frame_size)


def visible_rectangles(camera: Camera, shape_params: np.ndarray, pose: np.ndarray, mask: np.ndarray,
                       params: FESParams = FESParams()) -> float:
    """The FES rectangles of one model's visible edges whose centres fall inside the image and
    outside ``mask`` ((H, W) bool: what other models hide) — how much edge the vehicle shows."""
    uv, _, w = rectangle_samples(camera, shape_params, pose, params)
    uv, w = uv.reshape(-1, 2), w.reshape(-1)
    H, W = mask.shape
    with np.errstate(invalid="ignore"):
        c, r = np.rint(uv[:, 0]), np.rint(uv[:, 1])
        live = (w > 0) & np.isfinite(c) & np.isfinite(r) & (c >= 0) & (r >= 0) & (c <= W - 1) & (r <= H - 1)
    c, r = c[live].astype(np.int64), r[live].astype(np.int64)
    return float(w[live][~mask[r, c]].sum())


def _pixels(camera: Camera, xy_n: np.ndarray) -> np.ndarray:
    """Normalised undistorted coordinates (..., 2) → pixels with the lens distortion."""
    if camera.has_distortion:
        xy_n = camera.distort_normalized(xy_n)
    K = camera.K
    # u = fx x + s y + cx;  v = fy y + cy
    return np.stack([K[0, 0] * xy_n[..., 0] + K[0, 1] * xy_n[..., 1] + K[0, 2],
                     K[1, 1] * xy_n[..., 1] + K[1, 2]], axis=-1)


def rectangle_samples(camera: Camera, shape_params: np.ndarray, poses: np.ndarray, params: FESParams = FESParams(),
                      visible: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres of the rectangles along the visible edges of a population.

    Returns
    -------
    uv_px : (N, 26, S) × 2 as an (N, 26, S, 2) float64 array of rectangle centres (pixels)
    channel : (N, 26, S) int — the orientation channel nearest each edge's normal
    weight : (N, 26, S) float64 — rectangles each sample stands for (0: padding,
        hidden edge or behind the camera)
    """
    P, X = as_population(shape_params, poses)
    if visible is None:
        visible = model_visibility(camera, P, X, params.backend)[0]
    V = vertices_world_batch(P, X)
    Xc = camera.world_to_camera(V)
    with np.errstate(divide="ignore", invalid="ignore"):
        xy = Xc[..., :2] / Xc[..., 2:3]  # (N, 16, 2) undistorted, normalised
    a, b = xy[:, EDGE_INDEX[:, 0]], xy[:, EDGE_INDEX[:, 1]]  # (N, 26, 2)
    ua, ub = _pixels(camera, a), _pixels(camera, b)
    d = ub - ua
    length = np.hypot(d[..., 0], d[..., 1])  # (N, 26) pixels
    S = params.max_rects_per_edge
    # n_e = max(1, ⌊len_e / rect⌋) rectangles, sampled at min(n_e, S) centres t_j = (j + ½) / m_e
    n_rect = np.maximum(1.0, np.floor(np.nan_to_num(length) / params.rect_length_px))
    m = np.minimum(n_rect, S)
    j = np.arange(S)
    t = (j[None, None, :] + 0.5) / m[..., None]  # (N, 26, S)
    live = (j[None, None, :] < m[..., None]) & visible[..., None] & np.isfinite(length)[..., None]
    # straight lines stay straight before the distortion: interpolate there, then distort
    xy_s = a[:, :, None] + np.minimum(t, 1.0)[..., None] * (b - a)[:, :, None]
    uv = _pixels(camera, xy_s)
    # the edge's normal angle φ = atan2(dv, du) + π/2; channel k = round(φ K / π) mod K
    K = params.n_orientations
    phi = np.arctan2(d[..., 1], d[..., 0]) + np.pi / 2
    k = np.mod(np.rint(np.nan_to_num(phi) * K / np.pi).astype(np.int64), K)
    channel = np.broadcast_to(k[..., None], t.shape)
    weight = np.where(live, (n_rect / m)[..., None], 0.0)
    return uv, channel, weight


def _lookup_numpy(channels: np.ndarray, uv: np.ndarray, k: np.ndarray, w: np.ndarray,
                  params: FESParams) -> tuple[np.ndarray, np.ndarray]:
    """Σ_r w_r log((g_r + g_floor) / g_ref) and Σ_r w_r (inside the image) per hypothesis, in numpy."""
    H, W, K = channels.shape
    u, v = uv[..., 0], uv[..., 1]
    inside = (w > 0) & (u >= 0) & (v >= 0) & (u <= W - 1) & (v <= H - 1)
    u = np.where(inside, u, 0.0)
    v = np.where(inside, v, 0.0)
    x0 = np.minimum(u.astype(np.int64), W - 2)
    y0 = np.minimum(v.astype(np.int64), H - 2)
    fx, fy = u - x0, v - y0
    flat = channels.reshape(-1)
    base = (y0 * W + x0) * K + k
    # bilinear: g = Σ (1−fx|fx)(1−fy|fy) c_k
    g = ((1 - fx) * (1 - fy) * flat[base] + fx * (1 - fy) * flat[base + K]
         + (1 - fx) * fy * flat[base + W * K] + fx * fy * flat[base + W * K + K])
    term = np.log((g + params.g_floor) / params.g_ref)
    N = len(uv)
    return np.where(inside, w * term, 0.0).reshape(N, -1).sum(axis=1), np.where(inside, w, 0.0).reshape(N, -1).sum(axis=1)


def fes_scores(features: FrameFeatures, camera: Camera, shape_params: np.ndarray, poses: np.ndarray,
               visible: np.ndarray | None = None, with_count: bool = False):
    """FES of every hypothesis, (N,) float64 (higher fits better).

    ``shape_params`` (N, 12) or (12,), ``poses`` (N, 3) ``x_m, y_m, yaw_rad``;
    ``visible`` (N, 26) the visible edges if already known (else the hidden-line test
    runs here).  The camera must match the frame the features came from.
    ``with_count``: also return the rectangles scored (inside the image), (N,) —
    FES / count is the mean log-support per rectangle, comparable across sizes.
    """
    params = features.params
    if (camera.width, camera.height) != tuple(features.frame_size):
        raise ValueError(f"fes: camera is {camera.width}x{camera.height}, features are of a "
                         f"{features.frame_size[0]}x{features.frame_size[1]} frame")
    ox, oy = features.origin_px
    if resolve_backend(params.backend) == "numba":
        P, X = as_population(shape_params, poses)
        V = world_vertices(P, X)
        Xc = camera.world_to_camera(V)
        if visible is None:
            visible = model_visibility(camera, P, X, "numba", vertices=V, camera_xyz=Xc, faces=False)[0]
        with np.errstate(divide="ignore", invalid="ignore"):
            xy = Xc[..., :2] / Xc[..., 2:3]  # (N, 16, 2) undistorted, normalised
        score, count = compiled.fes_edges(features.channels, float(ox), float(oy), np.ascontiguousarray(xy),
                                          EDGE_INDEX, np.ascontiguousarray(visible), camera.K, camera.dist,
                                          camera.has_distortion, float(params.rect_length_px),
                                          float(params.max_rects_per_edge), float(params.g_floor),
                                          float(params.g_ref))
    else:
        uv, k, w = rectangle_samples(camera, shape_params, poses, params, visible)
        uv = uv - np.array([ox, oy], dtype=np.float64)
        score, count = _lookup_numpy(features.channels, uv, k, w, params)
    return (score, count) if with_count else score


def edge_support(features: FrameFeatures, camera: Camera, shape_params: np.ndarray, pose: np.ndarray) -> float:
    """How well one model's edges are seen: the mean FES per rectangle over all its visible edges,
    or over the visible edges of its outline alone where that is at least
    ``outline_min_support`` and higher; −inf with no rectangle.

    A dark or road-coloured vehicle shows its outline against the road but little of its inner
    edges (the black SUV of turning at its true pose and shape, 640×480: −0.53 over all edges,
    +0.95 over the outline; a sedan 1.38 and 1.47; bare road −1.8 and −1.7).  The outline alone
    must be seen clearly: with any outline counted, a preset misplaced on the blob of sign_occlusion's
    grey car was born at +0.06."""
    P, X = as_population(shape_params, pose)
    visible = model_visibility(camera, P, X, features.params.backend)[0]
    s, n = fes_scores(features, camera, P, X, visible=visible, with_count=True)
    so, no = fes_scores(features, camera, P, X, visible=visible & outline_edges(camera, P, X), with_count=True)
    every = float(s[0] / n[0]) if n[0] > 0 else -np.inf
    outline = float(so[0] / no[0]) if no[0] > 0 else -np.inf
    return max(every, outline) if outline >= features.params.outline_min_support else every
