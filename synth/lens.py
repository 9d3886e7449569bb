"""Lens distortion applied to rendered buffers.

The renderer draws an ideal pinhole image; a camera with non-zero distortion
sees it through :class:`DistortionRemap`: the pinhole image is rendered on a
canvas enlarged by a margin (same focal length) so every distorted pixel has a
source, then resampled at the undistorted location of each output pixel.
"""
from __future__ import annotations

import math

import cv2
import numpy as np

from .camera import Camera, CameraError

__all__ = ["DistortionRemap", "render_camera_for"]


def render_camera_for(camera: Camera) -> tuple[Camera, "DistortionRemap | None"]:
    """The pinhole camera to render for ``camera`` and the remap to apply (None if
    ``camera`` has no distortion)."""
    if not camera.has_distortion:
        return camera, None
    remap = DistortionRemap(camera)
    return remap.render_camera, remap


class DistortionRemap:
    """Maps buffers rendered by ``render_camera`` to the distorted output image."""

    def __init__(self, camera: Camera):
        H, W = camera.height, camera.width
        v, u = np.mgrid[0:H, 0:W].astype(np.float64)
        # x_n = undistort(K⁻¹ (u, v, 1)): where each output pixel looks
        xy = camera.undistort_pixels(np.stack([u, v], axis=-1))
        K = camera.K
        # u_r = fx x_n + s y_n + cx,  v_r = fy y_n + cy (pinhole, before the margin)
        ur = K[0, 0] * xy[..., 0] + K[0, 1] * xy[..., 1] + K[0, 2]
        vr = K[1, 1] * xy[..., 1] + K[1, 2]
        if not (np.all(np.isfinite(ur)) and np.all(np.isfinite(vr))):
            raise CameraError("camera 'dist': the distortion model cannot be inverted over the whole image")
        mx = int(math.ceil(max(0.0, -ur.min(), ur.max() - (W - 1)))) + 2
        my = int(math.ceil(max(0.0, -vr.min(), vr.max() - (H - 1)))) + 2
        if mx > 2 * W or my > 2 * H:
            raise CameraError(f"camera 'dist': the distortion is too strong (needs a {mx}×{my} px render margin)")
        Kr = K.copy()
        Kr[0, 2] += mx
        Kr[1, 2] += my
        self.margin_px = (mx, my)
        self.render_camera = Camera(K=Kr, R=camera.R, t=camera.t, width=W + 2 * mx, height=H + 2 * my)
        self._map_x = (ur + mx).astype(np.float32)
        self._map_y = (vr + my).astype(np.float32)
        # Nearest-neighbour maps for label buffers (ids, parts, depth): exact values, no blending
        self._map_x_nn = np.rint(self._map_x).astype(np.float32)
        self._map_y_nn = np.rint(self._map_y).astype(np.float32)

    def color(self, image: np.ndarray) -> np.ndarray:
        """(Hr, Wr, 3) uint8 → (H, W, 3), bilinear."""
        return cv2.remap(image, self._map_x, self._map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)

    def labels(self, buffer: np.ndarray) -> np.ndarray:
        """Label or depth buffer (Hr, Wr) → (H, W), nearest neighbour (values kept exactly)."""
        if buffer.dtype == np.bool_:
            return self.labels(buffer.view(np.uint8)).astype(bool)
        return cv2.remap(buffer, self._map_x_nn, self._map_y_nn, cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE)
