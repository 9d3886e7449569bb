"""Frame-to-frame registration: the homography that maps the previous frame onto this one.

A moving camera (an aerial platform) moves the whole image between frames, so change
detection and motion prediction first bring the previous frames into the current one
(Roberts 2008 §1: "three-frame change detection to the registered images").  The
homography is fitted to background corners: Shi–Tomasi corners of the previous frame
are followed into this one by pyramidal Lucas–Kanade, and RANSAC keeps the consensus
of the background (moving vehicles are its outliers).

``mode``: ``"on"`` registers every frame; ``"off"`` never (a static camera);
``"auto"`` (the default) probes the first ``probe_frames`` frames and registers from
then on only if the background moved more than ``static_px`` in one of them, from the frame
before or from the probe's first frame (:func:`background_motion_px`: the lower decile of
the corners' motion, which a still camera's vehicles do not pull) — a slow drift
(``aerial_turning``'s camera, ≈ 0.1 px a frame) adds up against the first frame.  A still
camera costs nothing after the probe and gets exactly the unregistered result.

:class:`FrameRegistration` is shared by the methods (``features``, ``klt``).
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["RegistrationParams", "FrameRegistration", "estimate_homography", "corner_shift_px", "background_motion_px", "warp_to"]

MODES = ("auto", "on", "off")


@dataclass(frozen=True)
class RegistrationParams:
    """Parameters of frame-to-frame registration.

    Attributes
    ----------
    mode : ``"auto"`` (probe, then register only a moving camera), ``"on"`` or ``"off"``
    probe_frames : frames ``auto`` watches before it calls the camera still
    static_px : background motion (px, :func:`background_motion_px`) up to this is no camera motion;
        once moving, a homography that moves no image corner more than this is none
    max_corners, quality, min_distance_px : the Shi–Tomasi background corners
    win_px, max_level : the Lucas–Kanade window and pyramid levels that follow them (the largest
        frame-to-frame shift followed is about win_px · 2^max_level / 2)
    ransac_px : RANSAC reprojection threshold
    min_inliers : fewer RANSAC inliers than this: the frame is not registered (identity)
    """

    mode: str = "auto"
    probe_frames: int = 10
    static_px: float = 0.3
    max_corners: int = 150
    quality: float = 0.01
    min_distance_px: int = 8
    ransac_px: float = 1.0
    win_px: int = 15
    max_level: int = 3
    min_inliers: int = 15

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"registration 'mode': expected one of {', '.join(MODES)}, found {self.mode!r}")
        if int(self.win_px) < 3:  # OpenCV's calcOpticalFlowPyrLK needs a window over 2 px
            raise ValueError(f"registration 'win_px': expected ≥ 3 (the Lucas–Kanade window), found {self.win_px!r}")
        if int(self.max_level) < 0:
            raise ValueError(f"registration 'max_level': expected ≥ 0 (pyramid levels above the base), found {self.max_level!r}")
        for name in ("probe_frames", "max_corners", "min_distance_px", "min_inliers"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"registration {name!r}: expected ≥ 1, found {getattr(self, name)!r}")
        for name in ("static_px", "quality", "ransac_px"):
            if not float(getattr(self, name)) > 0:
                raise ValueError(f"registration {name!r}: expected > 0, found {getattr(self, name)!r}")


def estimate_homography(prev_grey: np.ndarray, grey: np.ndarray, params: RegistrationParams = RegistrationParams()
                        ) -> tuple[np.ndarray | None, int]:
    """The homography ``H_cur_from_prev`` (3, 3) that maps pixels of ``prev_grey`` onto
    ``grey`` (both (h, w) uint8), and its RANSAC inlier count; None when too few corners agree.

    x_cur ~ H x_prev, fitted by RANSAC to corners x_prev followed into ``grey`` by Lucas–Kanade.
    """
    P = params
    p0 = cv2.goodFeaturesToTrack(prev_grey, P.max_corners, P.quality, P.min_distance_px, blockSize=5)
    if p0 is None or len(p0) < P.min_inliers:
        return None, 0
    p1, st, _ = cv2.calcOpticalFlowPyrLK(prev_grey, grey, p0, None, winSize=(P.win_px, P.win_px), maxLevel=P.max_level)
    ok = st.ravel() == 1
    if np.count_nonzero(ok) < P.min_inliers:
        return None, 0
    H, inl = cv2.findHomography(p0[ok], p1[ok], cv2.RANSAC, P.ransac_px)
    n = int(inl.sum()) if inl is not None else 0
    if H is None or n < P.min_inliers:
        return None, n
    return H, n


def background_motion_px(prev_grey: np.ndarray, grey: np.ndarray, params: RegistrationParams = RegistrationParams(),
                         quantile: float = 0.1) -> float:
    """The lower decile (``quantile``) of the displacements ‖x_cur − x_prev‖ of the corners of
    ``prev_grey`` followed into ``grey`` by Lucas–Kanade (pixels; 0 without corners): a moving
    camera moves every background corner, a still one leaves still the tenth of them that is
    background at least — unlike a homography's corner shift, which a still camera's vehicles pull
    (measured at 320×240: 1.3 px on highway_multi, 0.7 px on dense_50, both still)."""
    P = params
    p0 = cv2.goodFeaturesToTrack(prev_grey, P.max_corners, P.quality, P.min_distance_px, blockSize=5)
    if p0 is None:
        return 0.0
    p1, st, _ = cv2.calcOpticalFlowPyrLK(prev_grey, grey, p0, None, winSize=(P.win_px, P.win_px), maxLevel=P.max_level)
    ok = st.ravel() == 1
    return float(np.quantile(np.linalg.norm((p1 - p0).reshape(-1, 2)[ok], axis=1), quantile)) if ok.any() else 0.0


def corner_shift_px(H: np.ndarray, width: int, height: int) -> float:
    """The largest displacement ‖H x − x‖ of the four image corners (pixels)."""
    c = np.array([[0, 0], [width - 1, 0], [0, height - 1], [width - 1, height - 1]], np.float64)
    # x' = H x  (homogeneous), dehomogenised
    q = np.c_[c, np.ones(4)] @ H.T
    q = q[:, :2] / q[:, 2:3]
    return float(np.linalg.norm(q - c, axis=1).max())


def warp_to(image: np.ndarray, H_cur_from_img: np.ndarray | None, size: tuple[int, int]) -> np.ndarray:
    """``image`` resampled into the current frame's pixels (``size`` = (w, h)); None: as it is."""
    if H_cur_from_img is None:
        return image
    return cv2.warpPerspective(image, H_cur_from_img, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


class FrameRegistration:
    """Registers each frame to the previous one; call :meth:`update` once per frame, in order.

    :meth:`update` returns ``H_cur_from_prev`` (3, 3), or None where there is no camera
    motion to undo (the first frame, a still camera, a frame that could not be registered):
    callers then use the frames as they are, so a still camera's results are unchanged.
    """

    def __init__(self, params: RegistrationParams, width: int, height: int):
        self.params, self.width, self.height = params, int(width), int(height)
        self._prev: np.ndarray | None = None
        self._first: np.ndarray | None = None  # the probe's first frame (auto, while probing)
        self._frame = 0
        #: True: the camera moves (registering); False: still (not registering); None: still probing
        self.moving: bool | None = {"on": True, "off": False}.get(params.mode)
        self.last_shift_px = 0.0
        #: while probing: the larger image motion, from the frame before or from the first frame (px)
        self.probe_shift_px = 0.0

    @property
    def active(self) -> bool:
        """Whether frames are still being registered (on, or auto before or after finding motion)."""
        return self.moving is not False

    def update(self, grey: np.ndarray) -> np.ndarray | None:
        """Register ``grey`` (h, w) uint8 to the previous frame; returns H_cur_from_prev or None."""
        prev, self._prev = self._prev, grey
        if self.moving is None and self._first is None:
            self._first = grey
        self._frame += 1
        if prev is None or not self.active:
            return None
        H, _ = estimate_homography(prev, grey, self.params)
        self.last_shift_px = corner_shift_px(H, self.width, self.height) if H is not None else 0.0
        if self.moving is None:
            # the background's motion from the frame before, and since the probe's first frame (a drift
            # too slow to see frame to frame: aerial_turning's camera, ≈ 0.1 px a frame)
            since_first = background_motion_px(self._first, grey, self.params) if self._frame > 2 else 0.0
            self.probe_shift_px = max(background_motion_px(prev, grey, self.params), since_first)
            if self.probe_shift_px > self.params.static_px:
                self.moving = True
            elif self._frame > self.params.probe_frames:
                self.moving = False
            if self.moving is not None:
                self._first = None
        moved = self.last_shift_px > self.params.static_px
        # once moving, every frame is registered: even a sub-pixel shift leaves strong edges in a difference
        return H if (H is not None and (moved or self.moving)) else None
