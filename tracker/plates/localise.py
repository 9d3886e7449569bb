"""Plate localisation: from a fitted 3-D model to a view-normalised plate image (Lee 2013 §3.3).

1. The plate quads of the model (``synth.vehicle.plate_corners_world``, the same
   geometry the ground truth uses) projected with the calibrated camera; the
   visible one is the plate whose face normal n points at the camera,
   cos θ = n · (c − x) / ‖c − x‖ > 0 (c the camera centre, x the plate centre);
   of the front and rear plates the one facing the camera more.
2. Refinement in the image (:func:`refine_corners`): each plate edge is moved
   along its normal, each half-edge on its own, to where the image gradient
   across it is strongest (the plate's border against the bumper), within a few
   pixels; the corners are the intersections of the refined edge lines.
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

__all__ = ["PlateCanvas", "PlateView", "plate_view", "refine_corners", "warp_plate", "to_grey", "plate_sharpness",
           "plate_length_px"]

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
    """Bilinear samples of ``img`` at (..., 2) pixel coordinates (x, y)."""
    flat = xy.reshape(-1, 2).astype(np.float32)
    out = cv2.remap(img.astype(np.float32), flat[:, 0].reshape(-1, 1), flat[:, 1].reshape(-1, 1),
                    cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return out.reshape(xy.shape[:-1]).astype(np.float64)


def refine_corners(grey: np.ndarray, corners_px: np.ndarray, search_px: float = 2.5, step_px: float = 0.25,
                   n_samples: int = 12) -> np.ndarray:
    """Corners moved onto the plate's edges in the image.

    Each edge (TL–TR, TR–BR, BR–BL, BL–TL) is cut into two halves; for each half
    the offset o ∈ [−search, +search] along the edge's normal n maximises
    E(o) = |mean_s ∂I/∂n (x_s + o n)| over ``n_samples`` points x_s of the half
    (the plate's border is a step in brightness).  The two halves' best points
    define the refined line; corner k is the intersection of its two edges'
    lines.  A refinement that moves a corner by more than ``2 × search_px`` is
    rejected (the given corner is kept).

    grey : (H, W) float image; corners_px : (4, 2); returns (4, 2).
    """
    c = np.asarray(corners_px, dtype=np.float64)
    gy, gx = np.gradient(cv2.GaussianBlur(grey.astype(np.float32), (0, 0), 0.8).astype(np.float64))
    offsets = np.arange(-search_px, search_px + 1e-9, step_px)
    a, b = c, np.roll(c, -1, axis=0)  # edge k runs from corner k to corner k + 1
    # fractions along the edge of the two halves' samples, kept off the corners: (2, S)
    halves = np.stack([np.linspace(0.08, 0.45, n_samples), np.linspace(0.55, 0.92, n_samples)])
    d = b - a
    n = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.linalg.norm(d, axis=1, keepdims=True)  # (4, 2) edge normals
    # points x(k, h, s, o) = a_k + t_hs d_k + o n_k : (4, 2, S, O, 2)
    pts = (a[:, None, None, None] + halves[None, :, :, None, None] * d[:, None, None, None]
           + offsets[None, None, None, :, None] * n[:, None, None, None])
    # ∂I/∂n = ∇I · n at every point
    dn = _sample(gx, pts) * n[:, None, None, None, 0] + _sample(gy, pts) * n[:, None, None, None, 1]
    energy = np.abs(dn.mean(axis=2))  # (4, 2, O)
    best = offsets[np.argmax(energy, axis=-1)]  # (4, 2)
    # the refined line of edge k through its two halves' midpoints moved by their best offsets
    mid = a[:, None] + halves.mean(axis=1)[None, :, None] * d[:, None]  # (4, 2, 2)
    p = mid + best[..., None] * n[:, None]
    refined = np.empty_like(c)
    for k in range(4):  # corner k: the end of edge k − 1 meets the start of edge k (4 corners, not pixels)
        refined[k] = _intersect(p[k - 1], p[k])
    moved = np.linalg.norm(refined - c, axis=1)
    return np.where((np.isfinite(refined).all(axis=1) & (moved <= 2 * search_px))[:, None], refined, c)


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
