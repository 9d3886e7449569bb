"""A moving camera's scripted path: where the camera is, and how it is turned, at time t.

Pure numpy, no OpenGL.  A :class:`CameraPath` starts from the scenario camera's
pose at t = 0 (``position``, ``look_at``, ``up``) and moves it one of two ways:

- **keyframes**: later poses (``time_s``, ``position``, ``look_at``) joined by a
  cubic Hermite spline through the poses (Catmull-Rom tangents at inner
  keyframes, zero velocity at the first and the last: the camera eases out of
  its start and into its end, C¹ throughout), and held after the last;
- **pass**: a straight pass at ``speed_mps`` along ``heading_deg`` (counter-clockwise
  from the world x axis, like a vehicle's yaw) at the start's height, the
  viewing direction kept.

Either may carry a :class:`CameraJitter`: a small, smooth, seeded shake of the
camera's centre (world metres) and of its orientation (about its own axes), as
from a hovering platform or a pole in the wind.  A path with no movement but a
jitter is a hovering camera.

Conventions as :mod:`synth.camera`: ``x_cam = R x_world + t``, OpenCV axes, world
z up, metres, seconds; frame k is at t = k / fps.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["CameraPathError", "CameraKeyframe", "CameraJitter", "CameraPath", "look_at_rotations",
           "rotations_from_vectors", "JITTER_COMPONENTS"]

#: Sinusoids summed per jitter channel (3 of the centre, 3 of the orientation).
JITTER_COMPONENTS = 3
#: The jitter's random stream: ``default_rng([seed, JITTER_STREAM])`` (vehicles draw from 3-element seeds).
JITTER_STREAM = 0xCA3


class CameraPathError(ValueError):
    """A camera path cannot be built or evaluated (bad times, a view along ``up`` …)."""


def _vec3(name: str, value) -> np.ndarray:
    a = np.asarray(value, dtype=np.float64)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise CameraPathError(f"camera path {name!r}: expected 3 finite numbers, found {np.asarray(value).tolist()}")
    a.setflags(write=False)
    return a


def look_at_rotations(position_world: np.ndarray, target_world: np.ndarray, up_world: np.ndarray) -> np.ndarray:
    """(F, 3, 3) R (world → camera) of cameras at (F, 3) positions looking at (F, 3) targets.

    z_c = (target − position)/‖·‖;  x_c = z_c × up / ‖·‖;  y_c = z_c × x_c
    (:func:`synth.camera.look_at_rotation`, vectorised).
    """
    z = np.asarray(target_world, np.float64) - np.asarray(position_world, np.float64)
    nz = np.linalg.norm(z, axis=-1, keepdims=True)
    if np.any(nz < 1e-9):
        raise CameraPathError("camera path: the camera's position and look_at coincide at some time")
    z = z / nz
    x = np.cross(z, np.asarray(up_world, np.float64))
    nx = np.linalg.norm(x, axis=-1, keepdims=True)
    if np.any(nx < 1e-6):
        raise CameraPathError("camera path: the viewing direction is parallel to camera.up at some time "
                              "(a camera looking straight down needs another 'up', e.g. [0, 1, 0])")
    x = x / nx
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-2)


def rotations_from_vectors(omega: np.ndarray) -> np.ndarray:
    """(F, 3, 3) rotations of (F, 3) rotation vectors (axis × angle, radians), Rodrigues:

    θ = ‖ω‖, k = ω/θ;  R = I + sin θ [k]× + (1 − cos θ) [k]×²
    """
    w = np.asarray(omega, np.float64)
    theta = np.linalg.norm(w, axis=-1)
    k = w / np.where(theta > 0, theta, 1.0)[..., None]
    Kx = np.zeros(w.shape[:-1] + (3, 3))
    Kx[..., 0, 1], Kx[..., 0, 2], Kx[..., 1, 2] = -k[..., 2], k[..., 1], -k[..., 0]
    Kx[..., 1, 0], Kx[..., 2, 0], Kx[..., 2, 1] = k[..., 2], -k[..., 1], k[..., 0]
    s, c = np.sin(theta)[..., None, None], np.cos(theta)[..., None, None]
    return np.eye(3) + s * Kx + (1.0 - c) * (Kx @ Kx)


@dataclass(frozen=True, eq=False)
class CameraKeyframe:
    """The camera's pose at ``time_s``: its centre and the point it looks at (world metres)."""

    time_s: float
    position: np.ndarray
    look_at: np.ndarray

    def __post_init__(self) -> None:
        if not (isinstance(self.time_s, (int, float)) and math.isfinite(self.time_s) and self.time_s >= 0):
            raise CameraPathError(f"camera keyframe 'time_s': expected a finite number ≥ 0, found {self.time_s!r}")
        object.__setattr__(self, "time_s", float(self.time_s))
        object.__setattr__(self, "position", _vec3("position", self.position))
        object.__setattr__(self, "look_at", _vec3("look_at", self.look_at))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, CameraKeyframe):
            return NotImplemented
        return self.time_s == other.time_s and np.array_equal(self.position, other.position) \
            and np.array_equal(self.look_at, other.look_at)

    __hash__ = object.__hash__

    def as_dict(self) -> dict:
        return {"time_s": self.time_s, "position": self.position.tolist(), "look_at": self.look_at.tolist()}


@dataclass(frozen=True)
class CameraJitter:
    """A smooth, bounded, seeded shake.

    Each of six channels — the centre's x, y, z (world, metres) and the rotation
    about the camera's x, y, z axes (tilt, pan, roll; radians inside) — is
    a(t) = A Σ_j w_j sin(2π f_j t + φ_j),  Σ_j w_j = 1,  so |a(t)| ≤ A,
    with ``JITTER_COMPONENTS`` frequencies f_j drawn in [½, 1½] × ``frequency_hz``,
    phases φ_j in [0, 2π) and weights w_j from ``default_rng([seed, JITTER_STREAM])``.
    """

    position_m: float = 0.0
    rotation_deg: float = 0.0
    frequency_hz: float = 0.5
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("position_m", "rotation_deg"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise CameraPathError(f"camera jitter {name!r}: expected a finite number ≥ 0, found {v!r}")
        if not (math.isfinite(self.frequency_hz) and self.frequency_hz > 0):
            raise CameraPathError(f"camera jitter 'frequency_hz': expected a number > 0, found {self.frequency_hz!r}")

    def _waves(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(6, J) frequencies (Hz), phases (rad), weights (each row sums to 1)."""
        rng = np.random.default_rng([int(self.seed), JITTER_STREAM])
        f = self.frequency_hz * rng.uniform(0.5, 1.5, size=(6, JITTER_COMPONENTS))
        phi = rng.uniform(0.0, 2.0 * math.pi, size=(6, JITTER_COMPONENTS))
        w = rng.uniform(0.2, 1.0, size=(6, JITTER_COMPONENTS))
        return f, phi, w / w.sum(axis=1, keepdims=True)

    def offsets(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(F, 3) centre offsets (world metres) and (F, 3) rotation vectors (camera axes, radians)."""
        t = np.asarray(times_s, np.float64)
        f, phi, w = self._waves()
        # a_c(t) = Σ_j w_cj sin(2π f_cj t + φ_cj), one row per channel c
        a = np.einsum("cj,fcj->fc", w, np.sin(2.0 * math.pi * f[None] * t[:, None, None] + phi[None]))
        return a[:, :3] * self.position_m, a[:, 3:] * math.radians(self.rotation_deg)

    def as_dict(self) -> dict:
        return {"position_m": self.position_m, "rotation_deg": self.rotation_deg,
                "frequency_hz": self.frequency_hz, "seed": self.seed}


def _hermite(times: np.ndarray, keys_t: np.ndarray, keys_p: np.ndarray) -> np.ndarray:
    """(F, 3) cubic Hermite spline through (N, 3) points at the (N,) times, held outside.

    Tangents: m_0 = m_{N−1} = 0;  m_i = (p_{i+1} − p_{i−1}) / (t_{i+1} − t_{i−1}).
    On [t_i, t_{i+1}], h = t_{i+1} − t_i, s = (t − t_i)/h:
    p(t) = (2s³ − 3s² + 1) p_i + (s³ − 2s² + s) h m_i + (−2s³ + 3s²) p_{i+1} + (s³ − s²) h m_{i+1}
    """
    n = len(keys_t)
    m = np.zeros_like(keys_p)
    if n > 2:
        m[1:-1] = (keys_p[2:] - keys_p[:-2]) / (keys_t[2:] - keys_t[:-2])[:, None]
    tc = np.clip(times, keys_t[0], keys_t[-1])
    i = np.clip(np.searchsorted(keys_t, tc, side="right") - 1, 0, n - 2)
    h = keys_t[i + 1] - keys_t[i]
    s = ((tc - keys_t[i]) / h)[:, None]
    h = h[:, None]
    s2, s3 = s * s, s * s * s
    return ((2 * s3 - 3 * s2 + 1) * keys_p[i] + (s3 - 2 * s2 + s) * h * m[i]
            + (-2 * s3 + 3 * s2) * keys_p[i + 1] + (s3 - s2) * h * m[i + 1])


@dataclass(frozen=True, eq=False)
class CameraPath:
    """A moving camera (module docstring).

    Parameters
    ----------
    position, look_at, up : the pose at t = 0 (world metres; ``up`` a direction)
    keyframes : later poses, times strictly increasing and > 0 (may be empty)
    pass_speed_mps, pass_heading_deg : a straight pass (None: no pass); not with keyframes
    jitter : the shake (None: none)
    """

    position: np.ndarray
    look_at: np.ndarray
    up: np.ndarray
    keyframes: tuple[CameraKeyframe, ...] = ()
    pass_speed_mps: float | None = None
    pass_heading_deg: float = 0.0
    jitter: CameraJitter | None = None
    _keys: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("position", "look_at", "up"):
            object.__setattr__(self, name, _vec3(name, getattr(self, name)))
        keys = tuple(self.keyframes)
        if not all(isinstance(k, CameraKeyframe) for k in keys):
            raise CameraPathError("camera path 'keyframes': expected CameraKeyframe entries")
        object.__setattr__(self, "keyframes", keys)
        times = [0.0] + [k.time_s for k in keys]
        if any(b <= a for a, b in zip(times, times[1:])):
            raise CameraPathError(f"camera path 'keyframes': expected times strictly increasing after 0, "
                                  f"found {times[1:]}")
        if self.pass_speed_mps is not None:
            if keys:
                raise CameraPathError("camera path: give keyframes or a pass, not both")
            if not (math.isfinite(self.pass_speed_mps) and self.pass_speed_mps >= 0):
                raise CameraPathError(f"camera pass 'speed_mps': expected a number ≥ 0, found {self.pass_speed_mps!r}")
            if not math.isfinite(self.pass_heading_deg):
                raise CameraPathError(f"camera pass 'heading_deg': expected a finite number, "
                                      f"found {self.pass_heading_deg!r}")
        P = np.stack([self.position] + [k.position for k in keys])
        L = np.stack([self.look_at] + [k.look_at for k in keys])
        object.__setattr__(self, "_keys", (np.array(times), P, L))
        look_at_rotations(P, L, self.up)  # every keyframe's view is valid

    @property
    def moves(self) -> bool:
        """Whether the pose changes with time at all (a still path is a static camera)."""
        jitters = self.jitter is not None and (self.jitter.position_m > 0 or self.jitter.rotation_deg > 0)
        return bool(self.keyframes) or bool(self.pass_speed_mps) or jitters

    def centres_and_targets(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(F, 3) camera centres and (F, 3) look-at points before the jitter."""
        t = np.asarray(times_s, np.float64).reshape(-1)
        keys_t, P, L = self._keys
        if self.pass_speed_mps is not None:
            h = math.radians(self.pass_heading_deg)
            # C(t) = C₀ + v t (cos h, sin h, 0); the target moves with it
            d = self.pass_speed_mps * t[:, None] * np.array([math.cos(h), math.sin(h), 0.0])
            return self.position + d, self.look_at + d
        if len(keys_t) == 1:
            return np.repeat(P, len(t), axis=0), np.repeat(L, len(t), axis=0)
        return _hermite(t, keys_t, P), _hermite(t, keys_t, L)

    def poses_at(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(F, 3, 3) R and (F, 3) t (``x_cam = R x_world + t``) at the times (seconds).

        R = exp([δθ]×) R_look-at(C, L, up);  C' = C + δC;  t = −R C'
        (δC, δθ: the jitter; none without one).  Raises CameraPathError where
        the view is undefined (along ``up``, or position = look_at).
        """
        C, L = self.centres_and_targets(times_s)
        R = look_at_rotations(C, L, self.up)
        if self.jitter is not None:
            dC, dtheta = self.jitter.offsets(np.asarray(times_s, np.float64).reshape(-1))
            C = C + dC
            R = rotations_from_vectors(dtheta) @ R
        t = -np.einsum("fij,fj->fi", R, C)
        return R, t

    def as_dict(self) -> dict:
        """The file's ``camera.motion`` mapping (the pose at t = 0 is the camera's own keys)."""
        out: dict = {}
        if self.keyframes:
            out["keyframes"] = [k.as_dict() for k in self.keyframes]
        if self.pass_speed_mps is not None:
            out["pass"] = {"speed_mps": self.pass_speed_mps, "heading_deg": self.pass_heading_deg}
        if self.jitter is not None:
            out["jitter"] = self.jitter.as_dict()
        return out

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, CameraPath):
            return NotImplemented
        return self.as_dict() == other.as_dict() and all(
            np.array_equal(getattr(self, n), getattr(other, n)) for n in ("position", "look_at", "up"))

    __hash__ = object.__hash__
