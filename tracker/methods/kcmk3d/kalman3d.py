"""The Kalman filter of a kcmk3d track: the ground-plane pose with constant velocity, on filterpy.

State (world metres, radians, per second)::

    x = [x, y, yaw, vx, vy, ω]ᵀ,    x_{k+1} = F x_k + w,   F = [[I₃, dt I₃], [0, I₃]]

With ``turn_model="ct"`` (coordinated turn) the velocity turns with the yaw rate over the step,
an extended Kalman prediction (θ = ω dt, p the position, v the velocity)::

    p_{k+1} = p_k + A(ω) v_k,   A(ω) = [[sin θ, −(1 − cos θ)], [1 − cos θ, sin θ]] / ω   (→ dt I as ω → 0)
    v_{k+1} = Rot(θ) v_k,       yaw_{k+1} = yaw_k + θ,   ω_{k+1} = ω_k
    P⁻ = J P Jᵀ + Q,            J = ∂f/∂x at x_k

Measurement: the pose found by constrained multiple-kernel tracking,
z = [x, y, yaw]ᵀ = H x + v.  Yaw is an angle: the measured yaw is wrapped to
within π of the prediction before the update (y = z − H x stays small).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter

__all__ = ["PoseMotionParams", "make_pose_filter", "predict_pose", "wrap_angle", "measure", "measure_heading", "pose_R"]

_TURN_MODELS = ("cv", "ct")
_HEADINGS = ("yaw", "constraint")


@dataclass(frozen=True)
class PoseMotionParams:
    """Noise of the pose model.

    Attributes
    ----------
    accel_std_mps2 : σ_a, white acceleration noise of x and y (m/s²)
    yaw_accel_std_radps2 : σ_α, white angular acceleration noise (rad/s²)
    init_speed_std_mps : prior σ of vx, vy at birth (m/s)
    init_yaw_rate_std_radps : prior σ of ω at birth (rad/s)
    turn_model : "cv" — x, y, yaw each at constant rate (the velocity keeps its direction);
        "ct" — the coordinated turn: the velocity turns with ω (the module docstring)
    heading : the velocity-heading pseudo-measurement (:func:`measure_heading`): "yaw" — the
        velocity's direction measures the yaw; "constraint" — yaw − atan2(v_y, v_x) = 0 measured,
        which moves the velocity's direction towards the yaw as well as the yaw towards it
    """

    accel_std_mps2: float = 3.0
    yaw_accel_std_radps2: float = 0.3
    init_speed_std_mps: float = 8.0
    init_yaw_rate_std_radps: float = 0.3
    turn_model: str = "cv"
    heading: str = "yaw"

    def __post_init__(self) -> None:
        if self.turn_model not in _TURN_MODELS:
            raise ValueError(f"motion 'turn_model': expected one of {_TURN_MODELS}, found {self.turn_model!r}")
        if self.heading not in _HEADINGS:
            raise ValueError(f"motion 'heading': expected one of {_HEADINGS}, found {self.heading!r}")
        for name in ("accel_std_mps2", "yaw_accel_std_radps2", "init_speed_std_mps", "init_yaw_rate_std_radps"):
            if not float(getattr(self, name)) > 0:
                raise ValueError(f"motion {name!r}: expected > 0, found {getattr(self, name)!r}")


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """a mapped to [−π, π)."""
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def make_pose_filter(pose: np.ndarray, R: np.ndarray, dt: float, params: PoseMotionParams = PoseMotionParams(),
                     velocity_mps: np.ndarray | None = None) -> KalmanFilter:
    """A filterpy KalmanFilter started at ``pose`` (3,) with noise ``R`` (3, 3), at rest unless
    ``velocity_mps`` (2,) is given.  x₀ = [pose, v, 0]ᵀ;  P₀ = blockdiag(R, σ_v² I₂, σ_ω²)."""
    kf = KalmanFilter(dim_x=6, dim_z=3)
    F = np.eye(6)
    F[0, 3] = F[1, 4] = F[2, 5] = dt  # x += dt vx;  y += dt vy;  yaw += dt ω
    kf.F = F
    # Q = G diag(σ_a², σ_a², σ_α²) Gᵀ, G = [[dt²/2 I₃], [dt I₃]]  (discretised white-noise acceleration)
    G = np.vstack([0.5 * dt * dt * np.eye(3), dt * np.eye(3)])
    kf.Q = G @ np.diag([params.accel_std_mps2 ** 2] * 2 + [params.yaw_accel_std_radps2 ** 2]) @ G.T
    kf.H = np.hstack([np.eye(3), np.zeros((3, 3))])  # z = H x = [x, y, yaw]ᵀ
    kf.R = np.array(R, dtype=float)
    v = np.zeros(2) if velocity_mps is None else np.asarray(velocity_mps, float)
    kf.x = np.array([pose[0], pose[1], pose[2], v[0], v[1], 0.0]).reshape(6, 1)
    P = np.zeros((6, 6))
    P[:3, :3] = R
    P[3, 3] = P[4, 4] = params.init_speed_std_mps ** 2
    P[5, 5] = params.init_yaw_rate_std_radps ** 2
    kf.P = P
    return kf


def _turn_matrices(w: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """A(ω) and Rot(ω dt) of the coordinated turn (the module docstring); A → dt I as ω → 0."""
    th = w * dt
    c, s = math.cos(th), math.sin(th)
    rot = np.array([[c, -s], [s, c]])
    if abs(th) < 1e-6:
        # sin θ / ω ≈ dt (1 − θ²/6),  (1 − cos θ) / ω ≈ dt θ / 2
        a, b = dt * (1 - th * th / 6), dt * th / 2
    else:
        a, b = s / w, (1 - c) / w
    return np.array([[a, -b], [b, a]]), rot


def predict_pose(kf: KalmanFilter, dt: float, params: PoseMotionParams = PoseMotionParams()) -> None:
    """One prediction step: filterpy's x⁻ = F x, P⁻ = F P Fᵀ + Q for ``turn_model="cv"``; the
    coordinated turn's extended prediction (module docstring) for ``"ct"``."""
    if params.turn_model == "cv":
        kf.predict()
        return
    x = kf.x[:, 0]
    w, v = float(x[5]), x[3:5]
    A, rot = _turn_matrices(w, dt)
    x_new = x.copy()
    x_new[0:2] = x[0:2] + A @ v
    x_new[3:5] = rot @ v
    x_new[2] = x[2] + w * dt
    # J = ∂f/∂x: ∂p/∂v = A, ∂v/∂v = Rot, ∂yaw/∂ω = dt, and ∂p/∂ω, ∂v/∂ω by central differences
    J = np.eye(6)
    J[0:2, 3:5] = A
    J[3:5, 3:5] = rot
    J[2, 5] = dt
    h = 1e-4
    Ap, Rp = _turn_matrices(w + h, dt)
    Am, Rm = _turn_matrices(w - h, dt)
    J[0:2, 5] = (Ap - Am) @ v / (2 * h)
    J[3:5, 5] = (Rp - Rm) @ v / (2 * h)
    kf.x = x_new.reshape(6, 1)
    kf.P = J @ kf.P @ J.T + kf.Q
    kf.x_prior, kf.P_prior = kf.x.copy(), kf.P.copy()


def measure(kf: KalmanFilter, pose: np.ndarray, R: np.ndarray) -> None:
    """Update with a measured pose (3,) of noise ``R`` (3, 3); its yaw is wrapped to the prediction's side.
    K = P⁻Hᵀ(H P⁻ Hᵀ + R)⁻¹;  x = x⁻ + K (z − H x⁻);  P = (I − K H) P⁻ (filterpy)."""
    z = np.asarray(pose, dtype=float).copy()
    z[2] = float(kf.x[2, 0]) + float(wrap_angle(z[2] - kf.x[2, 0]))
    kf.update(z.reshape(3, 1), R=np.asarray(R, dtype=float))


def measure_heading(kf: KalmanFilter, yaw_std_rad: float, min_speed_mps: float, form: str = "yaw") -> bool:
    """A vehicle drives along its x axis: when the speed is at least ``min_speed_mps``,

    ``form="yaw"``: the velocity heading atan2(v_y, v_x) is a pseudo-measurement of the yaw,
    H = [0 0 1 0 0 0], the heading wrapped to the prediction's side;
    ``form="constraint"``: h(x) = yaw − atan2(v_y, v_x) = 0 is measured (extended update),
    H = ∂h/∂x = [0, 0, 1, v_y / s², −v_x / s², 0] (s = |v|), the residual y = −wrap(h(x)).

    Returns whether it was applied."""
    if form not in _HEADINGS:
        raise ValueError(f"measure_heading 'form': expected one of {_HEADINGS}, found {form!r}")
    vx, vy = float(kf.x[3, 0]), float(kf.x[4, 0])
    s2 = vx * vx + vy * vy
    if math.sqrt(s2) < min_speed_mps:
        return False
    yaw = float(kf.x[2, 0])
    H = np.zeros((1, 6))
    H[0, 2] = 1.0
    if form == "yaw":
        z = yaw + float(wrap_angle(math.atan2(vy, vx) - yaw))
    else:
        H[0, 3], H[0, 4] = vy / s2, -vx / s2
        # filterpy forms y = z − H x: z = H x − wrap(h(x)) gives y = −wrap(h(x))
        z = float((H @ kf.x)[0, 0]) - float(wrap_angle(yaw - math.atan2(vy, vx)))
    kf.update(np.array([[z]]), R=np.array([[yaw_std_rad ** 2]]), H=H)
    return True


def pose_R(R_xy: np.ndarray, yaw_std_rad: float) -> np.ndarray:
    """R of a pose measurement [x, y, yaw]: blockdiag(R_xy, σ_ψ²)."""
    R = np.zeros((3, 3))
    R[:2, :2] = R_xy
    R[2, 2] = yaw_std_rad ** 2
    return R
