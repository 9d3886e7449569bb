"""The road plane z = 0 seen by a calibrated camera: pixels ↔ ground points.

For a camera without lens distortion the map is a homography, so the
back-projection of a pixel and its Jacobian are closed forms (no per-call
undistortion, no finite differences) — the trackers call them for every blob
and every track-blob pair each frame.  A camera with distortion falls back on
:meth:`synth.camera.Camera.ground_point` and central differences.

    d = M (u, v, 1)ᵀ,  M = Rᵀ K⁻¹          (ray direction in the world)
    g = C + λ d,  λ = −C_z / d_z            (meets z = 0; valid when λ > 0)
    ∂g/∂p_j = λ (m_j − d · m_zj / d_z)      (m_j: column j of M, p = (u, v))
"""
from __future__ import annotations

import numpy as np

from synth.camera import Camera

__all__ = ["GroundPlane"]


class GroundPlane:
    """Pixel ↔ road-plane geometry of one camera (z = 0, world metres)."""

    def __init__(self, camera: Camera):
        self.camera = camera
        self.width, self.height = camera.width, camera.height
        self.distorted = bool(camera.has_distortion)
        self._C = np.asarray(camera.center_world, dtype=np.float64)
        self._M = np.asarray(camera.R, dtype=np.float64).T @ np.linalg.inv(camera.K)  # M = Rᵀ K⁻¹
        self._R, self._t, self._K = camera.R, camera.t, camera.K

    def point(self, uv_px: np.ndarray) -> np.ndarray:
        """(..., 2) pixels → (..., 2) ground (x, y) metres; NaN where the ray misses the road in front."""
        uv = np.asarray(uv_px, dtype=np.float64)
        if self.distorted:
            return self.camera.ground_point(uv)[..., :2]
        M = self._M
        # d = M (u, v, 1)ᵀ
        d = uv[..., 0, None] * M[:, 0] + uv[..., 1, None] * M[:, 1] + M[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = -self._C[2] / d[..., 2]  # λ = −C_z / d_z
        lam = np.where(lam > 0, lam, np.nan)
        return self._C[:2] + lam[..., None] * d[..., :2]

    def jacobian(self, uv_px: np.ndarray, h_px: float = 0.5) -> np.ndarray:
        """J = ∂(x, y)_ground / ∂(u, v), (N, 2, 2) for (N, 2) pixels (NaN where the ray misses)."""
        uv = np.atleast_2d(np.asarray(uv_px, dtype=np.float64))
        if self.distorted:
            J = np.empty((uv.shape[0], 2, 2))
            for j in range(2):
                e = np.zeros(2)
                e[j] = h_px
                # ∂g/∂u_j ≈ (g(uv + h e_j) − g(uv − h e_j)) / 2h
                J[:, :, j] = (self.point(uv + e) - self.point(uv - e)) / (2 * h_px)
            return J
        M = self._M
        d = uv[:, 0, None] * M[:, 0] + uv[:, 1, None] * M[:, 1] + M[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = -self._C[2] / d[:, 2]
            lam = np.where(lam > 0, lam, np.nan)
            # ∂g/∂p_j = λ (m_j − d m_zj / d_z), x and y rows
            r = d[:, :2] / d[:, 2, None]  # (N, 2)
        J = lam[:, None, None] * (M[None, :2, :2] - r[:, :, None] * M[None, 2, :2][:, None, :])
        return J

    def project(self, xy_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 2) ground points → (N, 2) pixels and (N,) camera depths (NaN pixels behind the camera)."""
        xy = np.asarray(xy_m, dtype=np.float64).reshape(-1, 2)
        if self.distorted:
            return self.camera.project(np.column_stack([xy, np.zeros(len(xy))]))
        # X_c = R (x, y, 0)ᵀ + t;  u = K X_c / z
        Xc = xy @ self._R[:, :2].T + self._t
        z = Xc[:, 2]
        K = self._K
        with np.errstate(divide="ignore", invalid="ignore"):
            x, y = Xc[:, 0] / z, Xc[:, 1] / z
        ok = z > 1e-9
        u = np.where(ok, K[0, 0] * x + K[0, 1] * y + K[0, 2], np.nan)
        v = np.where(ok, K[1, 1] * y + K[1, 2], np.nan)
        return np.stack([u, v], axis=1), z

    def depth(self, uv_px: np.ndarray) -> np.ndarray:
        """(N,) camera depth z of the ground point under each pixel (N, 2) (NaN where none)."""
        g = self.point(uv_px)
        Xc = g @ self._R[:, :2].T + self._t
        return Xc[..., 2]
