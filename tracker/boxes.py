"""The tracker's box helpers: its internal box convention, feet, overlaps, clipping.

Inside the tracker a box is ``[x1, y1, x2, y2]`` in *pixel-index* form: pixel
i spans [i, i + 1), so ``x2``, ``y2`` are one past the last pixel covered and
``x2 − x1`` is the width in pixels (the blob detector's and OpenCV's
``x, y, w, h`` stats read directly).  Everything the tracker writes or reads
(tracks, detections, ground truth) uses the project's box instead, OpenCV
pixel coordinates (pixel i spans [i − ½, i + ½]; docs/conventions.md):

    b_px = b_index − ½            (:func:`px_box_from_index`, :func:`index_box_from_px`)

The conversions to MOTChallenge and KITTI files are the run format's
(:mod:`synth.run.boxes`), not repeated here.

Every function takes ``(N, 4)`` boxes (one box: ``(4,)`` or ``(1, 4)``) and is
vectorised over them.
"""
from __future__ import annotations

import numpy as np

__all__ = [
    "px_box_from_index", "index_box_from_px", "foot_of_box", "box_from_foot", "box_centre", "box_union",
    "clip_boxes", "border_cut", "push_inside", "box_iou", "box_overlap_fraction",
]


def px_box_from_index(bbox: np.ndarray) -> np.ndarray:
    """Pixel-index boxes → OpenCV pixel coordinates (tracks.jsonl, the ground truth):  b_px = b_index − ½."""
    return np.asarray(bbox, dtype=np.float64) - 0.5


def index_box_from_px(bbox_px: np.ndarray) -> np.ndarray:
    """OpenCV pixel coordinates (given detections) → pixel-index boxes:  b_index = b_px + ½."""
    return np.asarray(bbox_px, dtype=np.float64) + 0.5


def foot_of_box(bbox: np.ndarray) -> np.ndarray:
    """(N, 4) boxes (x2, y2 exclusive) → (N, 2) bottom-centre pixels: u = (x1 + x2 − 1)/2, v = y2 − 1."""
    b = np.asarray(bbox, dtype=np.float64).reshape(-1, 4)
    return np.stack([(b[:, 0] + b[:, 2] - 1) / 2, b[:, 3] - 1], axis=1)


def box_from_foot(foot_px: np.ndarray, size_px: np.ndarray) -> np.ndarray:
    """Inverse of :func:`foot_of_box` for boxes of ``size_px`` (N, 2) = (w, h):
    x1 = u − (w − 1)/2,  y2 = v + 1,  x2 = x1 + w,  y1 = y2 − h."""
    f = np.asarray(foot_px, dtype=np.float64).reshape(-1, 2)
    s = np.asarray(size_px, dtype=np.float64).reshape(-1, 2)
    x1 = f[:, 0] - (s[:, 0] - 1) / 2
    y2 = f[:, 1] + 1
    return np.stack([x1, y2 - s[:, 1], x1 + s[:, 0], y2], axis=1)


def box_centre(bbox: np.ndarray) -> np.ndarray:
    """(..., 4) boxes → (..., 2) centres ((x1 + x2)/2, (y1 + y2)/2)."""
    b = np.asarray(bbox, dtype=np.float64)
    return (b[..., :2] + b[..., 2:]) / 2


def box_union(bbox: np.ndarray) -> np.ndarray:
    """(4,) the smallest box holding all boxes ``bbox`` (N ≥ 1, 4)."""
    b = np.asarray(bbox, dtype=np.float64).reshape(-1, 4)
    return np.array([b[:, 0].min(), b[:, 1].min(), b[:, 2].max(), b[:, 3].max()])


def clip_boxes(bbox: np.ndarray, width: int, height: int) -> np.ndarray:
    """(N, 4) boxes cut to the image [0, width] × [0, height] (pixel-index form)."""
    b = np.asarray(bbox, dtype=np.float64).reshape(-1, 4)
    return np.column_stack([np.maximum(b[:, 0], 0.0), np.maximum(b[:, 1], 0.0),
                            np.minimum(b[:, 2], width), np.minimum(b[:, 3], height)])


def border_cut(bbox: np.ndarray, width: int, height: int) -> np.ndarray:
    """(N, 2) bool: is a box's foot cut by the image border — u (its left or right edge is on
    the border), v (its bottom edge is)?  The top edge never holds the foot."""
    b = np.asarray(bbox, dtype=np.float64).reshape(-1, 4)
    return np.stack([(b[:, 0] <= 0) | (b[:, 2] >= width), b[:, 3] >= height], axis=1)


def push_inside(bbox: np.ndarray, outer: np.ndarray) -> np.ndarray:
    """Shift boxes ``bbox`` (N, 4) sideways (not resize them) so that each lies inside its
    ``outer`` (N, 4) where it fits:  dx = max(o₁ − b₁, 0) + min(o₂ − b₂, 0).
    Not vertically: an occluder hiding a blob's bottom would lift the box."""
    b = np.asarray(bbox, dtype=np.float64).reshape(-1, 4)
    o = np.asarray(outer, dtype=np.float64).reshape(-1, 4)
    fits = b[:, 2] - b[:, 0] <= o[:, 2] - o[:, 0]
    dx = np.where(fits, np.maximum(o[:, 0] - b[:, 0], 0.0) + np.minimum(o[:, 2] - b[:, 2], 0.0), 0.0)
    return b + np.stack([dx, np.zeros_like(dx), dx, np.zeros_like(dx)], axis=1)


def box_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(A, B) IoU of boxes ``x1 y1 x2 y2``: |a ∩ b| / |a ∪ b|."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 4)
    iw = np.clip(np.minimum(a[:, None, 2], b[None, :, 2]) - np.maximum(a[:, None, 0], b[None, :, 0]), 0, None)
    ih = np.clip(np.minimum(a[:, None, 3], b[None, :, 3]) - np.maximum(a[:, None, 1], b[None, :, 1]), 0, None)
    inter = iw * ih
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    union = area_a[:, None] + area_b[None, :] - inter
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(union > 0, inter / union, 0.0)


def box_overlap_fraction(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(A, B) fraction of each box of ``a`` inside each box of ``b``: |a ∩ b| / |a|."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 4)
    iw = np.clip(np.minimum(a[:, None, 2], b[None, :, 2]) - np.maximum(a[:, None, 0], b[None, :, 0]), 0, None)
    ih = np.clip(np.minimum(a[:, None, 3], b[None, :, 3]) - np.maximum(a[:, None, 1], b[None, :, 1]), 0, None)
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(area_a[:, None] > 0, iw * ih / area_a[:, None], 0.0)
