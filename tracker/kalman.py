"""Ground-plane constant-velocity Kalman model on filterpy.

State (world metres, metres per second)::

    x = [x, y, vx, vy]ᵀ

Measurement: the ground-contact point of a blob, back-projected through the
calibrated camera onto the road (Camera.ground_point), z = [x, y]ᵀ.  Its noise
is a pixel noise carried through the back-projection's Jacobian, so a far
vehicle (many metres per pixel) is trusted less than a near one.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter

from synth.camera import Camera

from .ground import GroundPlane

__all__ = [
    "MotionParams", "transition_matrix", "process_noise", "measurement_matrix", "measurement_noise",
    "ground_jacobian", "make_filter", "mahalanobis_sq", "KalmanBank",
]


@dataclass(frozen=True)
class MotionParams:
    """Noise levels of the constant-velocity model.

    Attributes
    ----------
    accel_std_mps2 : σ_a, white acceleration noise (m/s²)
    pixel_std_px : σ_px, noise of the measured ground-contact pixel (px, each axis)
    min_measurement_std_m : floor on the ground noise (metres) for near vehicles
    init_speed_std_mps : prior σ of each velocity component at birth (m/s)
    """

    accel_std_mps2: float = 3.0
    pixel_std_px: float = 2.0
    min_measurement_std_m: float = 0.15
    init_speed_std_mps: float = 10.0

    def __post_init__(self) -> None:
        for name in ("accel_std_mps2", "pixel_std_px", "min_measurement_std_m", "init_speed_std_mps"):
            if not float(getattr(self, name)) > 0:
                raise ValueError(f"motion {name!r}: expected > 0, found {getattr(self, name)!r}")


def transition_matrix(dt: float) -> np.ndarray:
    """F (4×4): constant velocity over dt seconds.

    x_{k+1} = x_k + dt·vx_k;  y_{k+1} = y_k + dt·vy_k;  v_{k+1} = v_k
    F = [[I, dt·I], [0, I]]
    """
    F = np.eye(4)
    F[0, 2] = F[1, 3] = dt
    return F


def process_noise(dt: float, accel_std_mps2: float) -> np.ndarray:
    """Q (4×4): discrete white-noise acceleration, independent in x and y.

    w ~ N(0, σ_a² I₂) acts through G = [[dt²/2 · I], [dt · I]];  Q = σ_a² G Gᵀ
    (Bar-Shalom, "discretised white noise acceleration" in its piecewise-constant form)
    """
    G = np.vstack([0.5 * dt * dt * np.eye(2), dt * np.eye(2)])
    return accel_std_mps2 ** 2 * (G @ G.T)


def measurement_matrix() -> np.ndarray:
    """H (2×4): the position is observed.  z = H x = [x, y]ᵀ"""
    return np.hstack([np.eye(2), np.zeros((2, 2))])


def _ground(camera: Camera | GroundPlane) -> GroundPlane:
    return camera if isinstance(camera, GroundPlane) else GroundPlane(camera)


def ground_jacobian(camera: Camera | GroundPlane, uv_px: np.ndarray, h_px: float = 0.5) -> np.ndarray:
    """J = ∂(x, y)_ground / ∂(u, v) at each pixel, (N, 2, 2): closed form for a camera without
    distortion, central differences of ``h_px`` otherwise (:class:`tracker.ground.GroundPlane`)."""
    return _ground(camera).jacobian(uv_px, h_px)


def measurement_noise(camera: Camera | GroundPlane, uv_px: np.ndarray, params: MotionParams = MotionParams(),
                      pixel_scale: np.ndarray | None = None) -> np.ndarray:
    """R (N, 2, 2) of ground-contact measurements at pixels ``uv_px`` (N, 2).

    R = J Σ_px Jᵀ + σ_min² I,  Σ_px = σ_px² diag(s_u², s_v²)   (first-order propagation of the pixel noise)

    ``pixel_scale`` (N, 2) = (s_u, s_v) inflates an axis the pixel does not
    measure (a blob cut by the image border); default 1.
    """
    J = _ground(camera).jacobian(uv_px)
    s = np.ones((J.shape[0], 2)) if pixel_scale is None else np.asarray(pixel_scale, dtype=float).reshape(-1, 2)
    Js = J * (params.pixel_std_px * s)[:, None, :]  # J · diag(σ s)
    R = np.einsum("nij,nkj->nik", Js, Js)
    R += params.min_measurement_std_m ** 2 * np.eye(2)
    # above the horizon the Jacobian is NaN: make such a measurement useless, not fatal
    bad = ~np.all(np.isfinite(R), axis=(1, 2))
    R[bad] = 1e6 * np.eye(2)
    return R


def make_filter(xy_m: np.ndarray, R: np.ndarray, dt: float, params: MotionParams = MotionParams()) -> KalmanFilter:
    """A filterpy KalmanFilter started at the ground point ``xy_m`` (2,) with zero velocity.

    x₀ = [x, y, 0, 0]ᵀ;  P₀ = blockdiag(R, σ_v² I)
    """
    kf = KalmanFilter(dim_x=4, dim_z=2)
    kf.F = transition_matrix(dt)
    kf.Q = process_noise(dt, params.accel_std_mps2)
    kf.H = measurement_matrix()
    kf.R = np.array(R, dtype=float)
    kf.x = np.array([xy_m[0], xy_m[1], 0.0, 0.0], dtype=float).reshape(4, 1)
    P = np.zeros((4, 4))
    P[:2, :2] = R
    P[2:, 2:] = params.init_speed_std_mps ** 2 * np.eye(2)
    kf.P = P
    return kf


def mahalanobis_sq(x_pred: np.ndarray, P_pred: np.ndarray, z: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Squared Mahalanobis distances of measurements to predicted tracks.

    Parameters
    ----------
    x_pred : (T, 4) predicted states;  P_pred : (T, 4, 4) their covariances
    z : (D, 2) measured ground points, or (T, D, 2) one per pair (a measurement that
        depends on the track it is compared with, e.g. a foot anchored on the prediction)
    R : (D, 2, 2) their noise, or (T, D, 2, 2) one per pair

    Returns
    -------
    (T, D): d² = yᵀ S⁻¹ y with y = z − H x, S = H P Hᵀ + R; not finite where z is not
    """
    z, R = np.asarray(z, dtype=np.float64), np.asarray(R, dtype=np.float64)
    T, D = x_pred.shape[0], z.shape[-2]
    if T == 0 or D == 0:
        return np.zeros((T, D))
    y = (z if z.ndim == 3 else z[None, :, :]) - x_pred[:, None, :2]  # y = z − H x
    S = P_pred[:, None, :2, :2] + (R if R.ndim == 4 else R[None, :, :, :])  # S = H P Hᵀ + R
    with np.errstate(invalid="ignore"):
        # S⁻¹ y: a non-finite y (a ray above the horizon) is solved as 0 and gives a non-finite d²
        sol = np.linalg.solve(S, np.nan_to_num(y)[..., None])[..., 0]
        return np.einsum("tdi,tdi->td", y, sol)


class KalmanBank:
    """The filters of all tracks of one tracker, batched: row i is track i.

    The same model as :func:`make_filter` (F, Q, H of this module) and the same
    equations as filterpy's ``KalmanFilter.predict`` / ``update`` (Joseph-form
    covariance update), applied to every row at once; tests check the two agree.

    Attributes
    ----------
    x : (N, 4) states [x, y, vx, vy];  P : (N, 4, 4) covariances
    """

    def __init__(self, dt: float, params: MotionParams = MotionParams()):
        self.F = transition_matrix(dt)
        self.Q = process_noise(dt, params.accel_std_mps2)
        self.H = measurement_matrix()
        self.params = params
        self.x = np.zeros((0, 4))
        self.P = np.zeros((0, 4, 4))

    def __len__(self) -> int:
        return int(self.x.shape[0])

    def add(self, xy_m: np.ndarray, R: np.ndarray) -> None:
        """Append filters started at ground points ``xy_m`` (M, 2) with noise ``R`` (M, 2, 2):
        x₀ = [x, y, 0, 0]ᵀ;  P₀ = blockdiag(R, σ_v² I)."""
        xy = np.asarray(xy_m, dtype=np.float64).reshape(-1, 2)
        R = np.asarray(R, dtype=np.float64).reshape(-1, 2, 2)
        x0 = np.zeros((len(xy), 4))
        x0[:, :2] = xy
        P0 = np.zeros((len(xy), 4, 4))
        P0[:, :2, :2] = R
        P0[:, 2, 2] = P0[:, 3, 3] = self.params.init_speed_std_mps ** 2
        self.x = np.concatenate([self.x, x0])
        self.P = np.concatenate([self.P, P0])

    def keep(self, mask: np.ndarray) -> None:
        """Keep only the rows where ``mask`` (N,) is true."""
        self.x, self.P = self.x[mask], self.P[mask]

    def predict(self) -> None:
        """x⁻ = F x;  P⁻ = F P Fᵀ + Q, every row."""
        self.x = self.x @ self.F.T
        self.P = self.F @ self.P @ self.F.T + self.Q

    def update(self, rows: np.ndarray, z: np.ndarray, R: np.ndarray) -> None:
        """Update rows ``rows`` (M,) with ground points ``z`` (M, 2) of noise ``R`` (M, 2, 2)."""
        rows = np.asarray(rows, dtype=np.int64)
        if rows.size == 0:
            return
        x, P = self.x[rows], self.P[rows]
        y = np.asarray(z, dtype=np.float64).reshape(-1, 2) - x[:, :2]  # y = z − H x
        S = P[:, :2, :2] + R  # S = H P Hᵀ + R
        K = P[:, :, :2] @ np.linalg.inv(S)  # K = P Hᵀ S⁻¹
        x = x + np.einsum("nij,nj->ni", K, y)  # x = x⁻ + K y
        I_KH = np.eye(4) - K @ self.H  # P = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ
        P = I_KH @ P @ I_KH.transpose(0, 2, 1) + K @ R @ K.transpose(0, 2, 1)
        self.x[rows], self.P[rows] = x, P
