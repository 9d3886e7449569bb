"""Plate localisation: from a fitted 3-D model to a view-normalised plate image (Lee 2013 §3.3).

1. The plate quads of the model (``synth.vehicle.plate_corners_world``, the same
   geometry the ground truth uses) projected with the calibrated camera; the
   visible one is the plate whose face normal n points at the camera,
   cos θ = n · (c − x) / ‖c − x‖ > 0 (c the camera centre, x the plate centre);
   of the front and rear plates the one facing the camera more.
2. Location in the image (:func:`locate_plate`): the projected quad is
   translated to where its border's contrast is strongest on all four edges,
   then (:func:`refine_corners`) each edge is moved along its normal to the
   strongest step across it within a pixel or two; the corners are the
   intersections of the moved edge lines.
3. The homography H that maps the four corners to a fixed rectangle of
   ``PlateCanvas.width_px × height_px`` pixels, with a margin of the surrounding
   face around it (the self-similarity regions of border pixels reach into it);
   the source is low-passed first when the plate is larger than the rectangle.

Corners are ordered top-left, top-right, bottom-right, bottom-left as seen
facing the plate (synth.vehicle, ground truth); a plate corner maps to the
rectangle's outer pixel corner (pixel centres are integers, OpenCV).
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from synth.camera import Camera
from synth.vehicle import KERNELS, Pose, VehicleShape, face_normals_vehicle, plate_corners_world

__all__ = ["PlateCanvas", "PlateView", "plate_view", "refine_corners", "locate_plate", "warp_plate", "SEARCH_FRACTION", "to_grey", "plate_sharpness",
           "plate_length_px"]

#: How far the image search for a model's plate reaches, as a fraction of the plate's length
#: (±0.52 m on the plate for a 0.52 m plate): farther model errors are not recovered.  Measured on
#: plates_10 (tracker mode on ground-truth tracks with pose noise, docs/plates.md): ±25 % recovers
#: σ 5 cm / 1°, not σ 20 cm / 3° (rank-1 50 %); ±100 % does.
SEARCH_FRACTION = 1.0
#: the coarse search's steps on each side of the model's plate (then every pixel around the best)
COARSE_STEPS = 16
#: the fine search's reach around the coarse best, in coarse steps (the coarse stage's blur merges a
#: border with a band beside it, e.g. an EU plate's blue band; 3 was measured worse on plates_10)
FINE_REACH = 2

#: Kernels holding the plates: K1 front (index 0), K7 rear (index 6).
_FACE = {"front": 0, "rear": 6}
assert KERNELS[0] == (0, 4, 7, 3) and KERNELS[6] == (1, 2, 6, 5)


@dataclass(frozen=True)
class PlateCanvas:
    """The view-normalised plate: ``width_px × height_px`` (the plate's aspect,
    0.52 m × 0.11 m) inside a margin of ``margin_px`` on each side."""

    width_px: int = 128
    height_px: int = 27
    margin_px: int = 12

    def __post_init__(self) -> None:
        for name in ("width_px", "height_px"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 8):
                raise ValueError(f"{name}: expected a whole number ≥ 8, found {v!r}")
        if not (isinstance(self.margin_px, int) and self.margin_px >= 0):
            raise ValueError(f"margin_px: expected a whole number ≥ 0, found {self.margin_px!r}")

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols) of the whole canvas, margin included."""
        return self.height_px + 2 * self.margin_px, self.width_px + 2 * self.margin_px

    def corners_px(self) -> np.ndarray:
        """(4, 2) the plate corners on the canvas (TL, TR, BR, BL), at pixel edges."""
        m, W, H = self.margin_px - 0.5, self.width_px, self.height_px
        return np.array([[m, m], [m + W, m], [m + W, m + H], [m, m + H]], dtype=np.float64)

    def plate_slice(self) -> tuple[slice, slice]:
        """The plate's pixels on the canvas (without the margin)."""
        m = self.margin_px
        return slice(m, m + self.height_px), slice(m, m + self.width_px)


@dataclass(frozen=True)
class PlateView:
    """The plate a model shows the camera.

    side : "front" or "rear"
    corners_px : (4, 2) image pixels, TL TR BR BL (lens distortion applied)
    facing_cos : cos θ between the face normal and the ray to the camera (> 0: facing)
    in_image : all four corners inside the image
    """

    side: str
    corners_px: np.ndarray
    facing_cos: float
    in_image: bool

    @property
    def length_px(self) -> float:
        return plate_length_px(self.corners_px)


def plate_length_px(corners_px: np.ndarray) -> float:
    """The plate's long-edge length in the image: mean of the top and bottom edges (px)."""
    c = np.asarray(corners_px, dtype=np.float64)
    return float(0.5 * (np.linalg.norm(c[1] - c[0]) + np.linalg.norm(c[2] - c[3])))


def plate_view(camera: Camera, shape: VehicleShape, pose: Pose) -> PlateView | None:
    """The plate of the model facing the camera, or None when neither faces it."""
    corners_w = plate_corners_world(shape, pose)
    R = pose.T_world_from_vehicle()[:3, :3]
    normals_w = face_normals_vehicle(shape) @ R.T
    c = camera.center_world
    best = None
    for side, k in _FACE.items():
        centre = corners_w[side].mean(axis=0)
        ray = c - centre
        # cos θ = n · (c − x) / ‖c − x‖
        cos = float(normals_w[k] @ ray / np.linalg.norm(ray))
        if best is None or cos > best[1]:
            best = (side, cos)
    side, cos = best
    if cos <= 0:
        return None
    uv, depth = camera.project(corners_w[side])
    if not np.all(np.isfinite(uv)) or np.any(depth <= 0):
        return None
    inside = bool(np.all((uv >= -0.5) & (uv <= np.array([camera.width, camera.height]) - 0.5)))
    return PlateView(side, uv, cos, inside)


def to_grey(image: np.ndarray) -> np.ndarray:
    """(H, W) float64 grey in [0, 1] from a BGR uint8 (or already grey) image."""
    img = np.asarray(image)
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    img = img.astype(np.float64)
    return img / 255.0 if np.asarray(image).dtype == np.uint8 else img


def _sample(img: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Bilinear samples of ``img`` at (..., 2) pixel coordinates (x, y), clamped to the image."""
    H, W = img.shape
    x = np.clip(xy[..., 0], 0, W - 1.001)
    y = np.clip(xy[..., 1], 0, H - 1.001)
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = x - x0, y - y0
    # I(x, y) = Σ over the 4 neighbours of the bilinear weights × values
    return ((1 - fy) * ((1 - fx) * img[y0, x0] + fx * img[y0, x0 + 1])
            + fy * ((1 - fx) * img[y0 + 1, x0] + fx * img[y0 + 1, x0 + 1]))


def refine_corners(grey: np.ndarray, corners_px: np.ndarray, search_px: float = 2.5, step_px: float = 0.25,
                   n_samples: int = 16) -> np.ndarray:
    """Corners moved onto the plate's border in the image.

    Each edge k (TL–TR, TR–BR, BR–BL, BL–TL) is shifted along its outward normal
    n_k by the offset o_k ∈ [−search, +search] that maximises
    E_k(o) = |mean_j ∂I/∂n_k (x_kj + o n_k)| over ``n_samples`` points x_kj of
    the edge (kept off the corners); each edge's polarity is its own (a plate's
    coloured band turns its edge's step).  Corner k is the intersection of the
    shifted edges k − 1 and k; a result that moves a corner by more than
    2 × search is refused (the given corners come back).

    grey : (H, W) float image; corners_px : (4, 2) TL TR BR BL; returns (4, 2).
    """
    c = np.asarray(corners_px, dtype=np.float64)
    gy, gx = np.gradient(cv2.GaussianBlur(grey.astype(np.float32), (0, 0), 0.8).astype(np.float64))
    offsets = np.arange(-search_px, search_px + 1e-9, step_px)
    a, d = c, np.roll(c, -1, axis=0) - c  # edge k runs from corner k to corner k + 1
    # TL TR BR BL run clockwise in the image (y down): the outward normal of d = (dx, dy) is (dy, −dx)
    n = np.stack([d[:, 1], -d[:, 0]], axis=1) / np.linalg.norm(d, axis=1, keepdims=True)
    t = np.linspace(0.1, 0.9, n_samples)
    # points x(k, j, o) = a_k + t_j d_k + o n_k : (4, S, O, 2)
    pts = a[:, None, None] + t[None, :, None, None] * d[:, None, None] + offsets[None, None, :, None] * n[:, None, None]
    # ∂I/∂n = ∇I · n, averaged along the edge: (4, O)
    dn = (_sample(gx, pts) * n[:, None, None, 0] + _sample(gy, pts) * n[:, None, None, 1]).mean(axis=1)
    best = offsets[np.argmax(np.abs(dn), axis=1)]  # (4,)
    p0, p1 = a + best[:, None] * n, a + d + best[:, None] * n
    refined = np.array([_intersect((p0[k - 1], p1[k - 1]), (p0[k], p1[k])) for k in range(4)])  # 4 corners
    moved = np.linalg.norm(refined - c, axis=1)
    ok = np.isfinite(refined).all(axis=1) & (moved <= 2 * search_px)
    return refined if ok.all() else c


def locate_plate(grey: np.ndarray, corners_px: np.ndarray, search_px: float, step_px: float = 1.0,
                 n_samples: int = 16) -> np.ndarray:
    """The model's plate quad translated (τ ∈ [−search, +search]²) to where it best looks
    like a plate, then :func:`refine_corners`.

    E(τ) = (Σ_k |g_k(τ)| + 4 min_k |g_k(τ)|) · t(τ) · p(τ), g_k(τ) the mean gradient across edge
    k of the translated quad — a border shows on all four edges, a character's stroke on one
    or two; each edge's own polarity is free (a plate's coloured band, e.g. the EU's blue one,
    turns its edge's step) — t(τ) the mean gradient along the plate's long axis inside it (the
    characters' strokes across the plate: a light plate on a light body has weak borders, and
    a quad on the body's lower edge over the road strong ones but no strokes inside; a product,
    not a sum: measured on plates_10 with σ 20 cm / 3° pose noise, rank-1 90 % as a sum with
    weight 4, 100 % as the product), and p(τ) = exp(−½ ‖τ‖² / (search / 2)²) the prior that the
    model's plate is nearer than far (the coarse stage only).  Coarse to fine: every
    max(``step_px``, search / :data:`COARSE_STEPS`) pixels over the whole area, then every
    ``step_px`` within :data:`FINE_REACH` coarse steps of the best.  For model poses a few tens of centimetres off, which move a
    near plate by up to a plate's length.
    """
    c_full = np.asarray(corners_px, dtype=np.float64)
    coarse = max(step_px, search_px / COARSE_STEPS)
    # work on the search area only: the quad's box ± search (+ room for the blur), image coordinates − o
    pad = search_px + 4 * max(1.0, coarse / 2) + 2
    x0, y0 = np.maximum(np.floor(c_full.min(axis=0) - pad), 0).astype(int)
    x1, y1 = np.ceil(c_full.max(axis=0) + pad).astype(int) + 1
    grey = np.asarray(grey)[y0:y1, x0:x1]
    origin = np.array([x0, y0], np.float64)
    if grey.shape[0] < 3 or grey.shape[1] < 3:
        return c_full
    c = c_full - origin
    lo, hi = c.min(axis=0), c.max(axis=0)
    inner = np.r_[lo + (hi - lo) / 6, hi - (hi - lo) / 6]  # the quad's inner box, a sixth in from each side
    d = np.roll(c, -1, axis=0) - c
    n = np.stack([d[:, 1], -d[:, 0]], axis=1) / np.linalg.norm(d, axis=1, keepdims=True)
    t = np.linspace(0.1, 0.9, n_samples)
    edge = c[:, None] + t[None, :, None] * d[:, None]  # (4, S, 2)

    def scorer(sigma: float, with_prior: bool = True):
        gy, gx = np.gradient(cv2.GaussianBlur(grey.astype(np.float32), (0, 0), sigma).astype(np.float64))
        # ∫|∇I · û|, û along the plate's long edges: the characters' strokes across the plate (a body's
        # or a wheel's edges run along it); the interior term from box sums
        u = d[0] / np.linalg.norm(d[0])
        integral = cv2.integral(np.abs(gx * u[0] + gy * u[1]))

        def score(tau: np.ndarray) -> np.ndarray:
            pts = edge[None] + tau[:, None, None]  # (T, 4, S, 2)
            dn = (_sample(gx, pts) * n[None, :, None, 0] + _sample(gy, pts) * n[None, :, None, 1]).mean(axis=2)
            mag = np.abs(dn)  # (T, 4)
            # E(τ) = (Σ_k |∂I/∂n_k| + 4 min_k |∂I/∂n_k|) · t(τ), times the prior exp(−½ ‖τ‖² / σ_τ²), σ_τ = search / 2
            e = (mag.sum(axis=1) + 4 * mag.min(axis=1)) * _box_mean(integral, inner[None] + np.c_[tau, tau])
            return e * np.exp(-0.5 * (np.linalg.norm(tau, axis=1) / (0.5 * search_px)) ** 2) if with_prior else e
        return score

    # coarse: every `coarse` px on gradients blurred to that scale (a border's peak as wide as the step)
    o = np.arange(-search_px, search_px + 1e-9, coarse)
    tau = np.stack(np.meshgrid(o, o, indexing="ij"), axis=-1).reshape(-1, 2)  # (T, 2)
    best = tau[np.argmax(scorer(max(1.0, coarse / 2))(tau))]
    if coarse > step_px:  # fine: every step_px within FINE_REACH coarse steps of the best, the prior's pull left out
        fine = scorer(1.0, with_prior=False)
        f = np.arange(-FINE_REACH * coarse, FINE_REACH * coarse + 1e-9, step_px)
        tau = best + np.stack(np.meshgrid(f, f, indexing="ij"), axis=-1).reshape(-1, 2)
        best = tau[np.argmax(fine(tau))]
    return refine_corners(grey, c + best, search_px=max(1.5, step_px * 1.5)) + origin


def _box_mean(integral: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """(T,) mean of the image under each box (T, 4) x1 y1 x2 y2 (pixels, clipped), from its integral image."""
    H, W = integral.shape[0] - 1, integral.shape[1] - 1
    b = np.round(boxes).astype(int)
    x1, x2 = np.clip(b[:, 0], 0, W), np.clip(b[:, 2], 0, W)
    y1, y2 = np.clip(b[:, 1], 0, H), np.clip(b[:, 3], 0, H)
    area = np.maximum((x2 - x1) * (y2 - y1), 1)
    # Σ = S(y2, x2) − S(y1, x2) − S(y2, x1) + S(y1, x1)
    total = integral[y2, x2] - integral[y1, x2] - integral[y2, x1] + integral[y1, x1]
    return np.where((x2 > x1) & (y2 > y1), total / area, 0.0)


def _intersect(l1: np.ndarray, l2: np.ndarray) -> np.ndarray:
    """Intersection of the lines through l1[0], l1[1] and l2[0], l2[1] (NaN if parallel)."""
    # homogeneous: line = p × q; point = line1 × line2
    h = lambda p: np.array([p[0], p[1], 1.0])  # noqa: E731
    x = np.cross(np.cross(h(l1[0]), h(l1[1])), np.cross(h(l2[0]), h(l2[1])))
    return x[:2] / x[2] if abs(x[2]) > 1e-12 else np.full(2, np.nan)


def warp_plate(grey: np.ndarray, corners_px: np.ndarray, canvas: PlateCanvas = PlateCanvas()) -> np.ndarray:
    """The view-normalised plate: (rows, cols) = ``canvas.shape`` float64, the plate
    homography-warped from ``grey`` (H, W float) at ``corners_px`` (4, 2: TL TR BR BL)."""
    src = np.asarray(corners_px, dtype=np.float64)
    if src.shape != (4, 2) or not np.all(np.isfinite(src)):
        raise ValueError(f"corners_px: expected (4, 2) finite pixels, found {np.asarray(corners_px).shape}")
    # H: canvas ← image, from the four correspondences
    H = cv2.getPerspectiveTransform(src.astype(np.float32), canvas.corners_px().astype(np.float32))
    # scale s = image px per canvas px along the plate; low-pass σ = 0.5 √(s² − 1) before resampling
    s = plate_length_px(src) / canvas.width_px
    img = grey.astype(np.float32)
    if s > 1.2:
        x0, y0 = np.floor(src.min(axis=0) - 4 * s * canvas.margin_px).astype(int)
        x1, y1 = np.ceil(src.max(axis=0) + 4 * s * canvas.margin_px).astype(int)
        x0, y0 = max(x0, 0), max(y0, 0)
        x1, y1 = min(x1, img.shape[1]), min(y1, img.shape[0])
        if x1 > x0 and y1 > y0:  # blur only the plate's surroundings
            img = img.copy()
            img[y0:y1, x0:x1] = cv2.GaussianBlur(img[y0:y1, x0:x1], (0, 0), 0.5 * np.sqrt(s * s - 1))
    rows, cols = canvas.shape
    out = cv2.warpPerspective(img, H, (cols, rows), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return out.astype(np.float64)


def plate_sharpness(plate: np.ndarray, canvas: PlateCanvas = PlateCanvas()) -> float:
    """Sharpness of a view-normalised plate: std(∇²I) / std(I) over the plate (margin excluded).

    Scale-free in intensity; a blurred or up-sampled (small) plate scores low.
    """
    ys, xs = canvas.plate_slice()
    lap = cv2.Laplacian(plate.astype(np.float32), cv2.CV_32F, ksize=3)[ys, xs]
    sd = float(plate[ys, xs].std())
    return float(lap.std() / sd) if sd > 1e-6 else 0.0
