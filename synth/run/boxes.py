"""The one box convention of the run formats, and its conversions.

The project's box is ``[x1, y1, x2, y2]`` in continuous OpenCV pixel
coordinates (docs/conventions.md): pixel (i, j) has its centre at (i, j) and
spans [i − ½, i + ½] × [j − ½, j + ½], so a box covering pixel columns a … b
(0-based) has ``x1 = a − ½`` and ``x2 = b + ½``.  Ground truth
(``bbox_visible``, ``bbox_amodal``), tracks and detections all use it.

The standard formats count pixels differently:

* MOTChallenge: ``bb_left``, ``bb_top`` are the 1-based index of the first
  column / row covered, ``bb_width``, ``bb_height`` the number of pixels covered:
  column a (0-based) is column a + 1, so ``bb_left = a + 1 = x1 + 3/2`` and
  ``bb_width = b − a + 1 = x2 − x1``.
* KITTI: ``left top right bottom`` are the 0-based coordinates of the centres of
  the first and last pixels covered: ``left = a = x1 + ½``, ``right = b = x2 − ½``
  (KITTI's P matrices put pixel centres at integers, as OpenCV does).

Every function takes and returns ``(..., 4)`` arrays (one box or many).
"""
from __future__ import annotations

import numpy as np

__all__ = ["MOT_OFFSET_PX", "mot_ltwh_from_box", "box_from_mot_ltwh", "kitti_ltrb_from_box", "box_from_kitti_ltrb"]

#: bb_left − x1 (and bb_top − y1): MOTChallenge's 1-based index of a box's first pixel minus its left edge.
MOT_OFFSET_PX = 1.5


def _boxes(box) -> np.ndarray:
    b = np.asarray(box, dtype=np.float64)
    if b.shape[-1:] != (4,):
        raise ValueError(f"box: expected [..., 4] numbers, found shape {b.shape}")
    return b


def mot_ltwh_from_box(box_px) -> np.ndarray:
    """``[x1, y1, x2, y2]`` (OpenCV centres) → MOTChallenge ``[bb_left, bb_top, bb_width, bb_height]``."""
    b = _boxes(box_px)
    # bb_left = x1 + 3/2;  bb_width = x2 − x1  (likewise for y)
    left_top = b[..., :2] + MOT_OFFSET_PX
    size = b[..., 2:] - b[..., :2]
    return np.concatenate([left_top, size], axis=-1)


def box_from_mot_ltwh(ltwh) -> np.ndarray:
    """MOTChallenge ``[bb_left, bb_top, bb_width, bb_height]`` → ``[x1, y1, x2, y2]`` (OpenCV centres)."""
    m = _boxes(ltwh)
    # x1 = bb_left − 3/2;  x2 = x1 + bb_width
    x1y1 = m[..., :2] - MOT_OFFSET_PX
    return np.concatenate([x1y1, x1y1 + m[..., 2:]], axis=-1)


def kitti_ltrb_from_box(box_px) -> np.ndarray:
    """``[x1, y1, x2, y2]`` (OpenCV centres) → KITTI ``[left, top, right, bottom]`` (first and last pixel centres)."""
    b = _boxes(box_px)
    # left = x1 + ½;  right = x2 − ½
    return np.concatenate([b[..., :2] + 0.5, b[..., 2:] - 0.5], axis=-1)


def box_from_kitti_ltrb(ltrb) -> np.ndarray:
    """KITTI ``[left, top, right, bottom]`` → ``[x1, y1, x2, y2]`` (OpenCV centres)."""
    k = _boxes(ltrb)
    # x1 = left − ½;  x2 = right + ½
    return np.concatenate([k[..., :2] - 0.5, k[..., 2:] + 0.5], axis=-1)
