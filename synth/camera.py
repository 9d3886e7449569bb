"""The calibrated pinhole camera with lens distortion.

Conventions (docs/conventions.md): OpenCV camera axes (x right, y down, z
forward), ``x_cam = R · x_world + t``, ``K`` in pixels with pixel (i, j)'s centre
at (i, j), distortion ``(k1, k2, p1, p2, k3)`` in OpenCV's model.  World: z up,
metres, road plane z = 0.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

__all__ = ["Camera", "CameraError", "look_at_rotation", "intrinsics_from_fov", "read_json_file"]


class CameraError(ValueError):
    """A camera is malformed (singular K, bad R, missing field …)."""


#: The largest image side a camera may have (pixels).
MAX_IMAGE_SIDE_PX = 65536
#: The largest JSON file :func:`read_json_file` reads (bytes); camera.json is about 1 kB.
MAX_JSON_BYTES = 1 << 20


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not JSON (write a finite number)")


def read_json_file(path: Path, what: str, error: type[Exception], max_bytes: int = MAX_JSON_BYTES) -> Any:
    """The JSON value of a small file (camera.json, run.json), strictly: UTF-8, at
    most ``max_bytes``, no NaN/Infinity, no nesting past Python's recursion limit.
    Any failure raises ``error`` naming the file."""
    try:
        with open(path, "rb") as fh:
            raw = fh.read(max_bytes + 1)
    except FileNotFoundError:
        raise error(f"{path}: file not found") from None
    except IsADirectoryError:
        raise error(f"{path}: a directory (expected the {what} file)") from None
    except OSError as exc:
        raise error(f"{path}: cannot be read ({exc.strerror or exc})") from None
    if len(raw) > max_bytes:
        raise error(f"{path}: larger than {max_bytes} bytes (expected a small {what} file)")
    try:
        return json.loads(raw.decode("utf-8"), parse_constant=_reject_constant)
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text (undecodable byte at offset {exc.start})") from None
    except json.JSONDecodeError as exc:
        raise error(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno}, column {exc.colno})") from None
    except ValueError as exc:  # NaN / Infinity
        raise error(f"{path}: not valid JSON ({exc})") from None
    except RecursionError:
        raise error(f"{path}: not valid JSON here (nested too deeply)") from None


def _shown(value: Any, limit: int = 80) -> str:
    """``repr(value)`` cut to ``limit`` characters for a message."""
    try:
        text = repr(value)
    except ValueError:  # an int of more than 4300 digits
        text = "<a huge number>"
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _as_array(name: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise CameraError(f"camera {name!r}: expected numbers of shape {shape}, found {_shown(value)}") from None
    if arr.shape != shape:
        raise CameraError(f"camera {name!r}: expected shape {shape}, found {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise CameraError(f"camera {name!r}: expected finite numbers, found {arr.tolist()}")
    return arr


def intrinsics_from_fov(width: int, height: int, hfov_deg: float) -> np.ndarray:
    """(3, 3) K for a horizontal field of view, square pixels, centred principal point.

    f = (W / 2) / tan(hfov / 2);  c = ((W − 1) / 2, (H − 1) / 2) (OpenCV pixel centres)
    """
    if not 0.0 < hfov_deg < 180.0:
        raise CameraError(f"camera 'hfov_deg': expected 0 < hfov < 180, found {hfov_deg!r}")
    f = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
    return np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]])


def look_at_rotation(position_world: np.ndarray, target_world: np.ndarray,
                     up_world: np.ndarray = np.array([0.0, 0.0, 1.0])) -> np.ndarray:
    """R (world → camera) of a camera at ``position_world`` looking at ``target_world``.

    z_c = (target − position)/‖·‖;  x_c = z_c × up / ‖·‖;  y_c = z_c × x_c
    (OpenCV axes: the image's y runs down, against ``up``).
    """
    p = np.asarray(position_world, dtype=np.float64)
    z = np.asarray(target_world, dtype=np.float64) - p
    nz = np.linalg.norm(z)
    if nz < 1e-9:
        raise CameraError("camera look-at: position and target coincide")
    z = z / nz
    x = np.cross(z, np.asarray(up_world, dtype=np.float64))
    nx = np.linalg.norm(x)
    if nx < 1e-9:
        raise CameraError("camera look-at: viewing direction is parallel to 'up'; pick another target or up")
    x = x / nx
    y = np.cross(z, x)
    return np.stack([x, y, z])


@dataclass(frozen=True, eq=False)
class Camera:
    """A calibrated camera.

    Attributes
    ----------
    K : (3, 3) float64, pixels
    dist : (5,) float64, ``k1 k2 p1 p2 k3``
    R : (3, 3) float64, rotation world → camera
    t : (3,) float64, metres; ``x_cam = R x_world + t``
    width, height : image size, pixels
    """

    K: np.ndarray
    R: np.ndarray
    t: np.ndarray
    width: int
    height: int
    dist: np.ndarray = field(default_factory=lambda: np.zeros(5))

    def __post_init__(self) -> None:
        K = _as_array("K", self.K, (3, 3))
        R = _as_array("R", self.R, (3, 3))
        t = _as_array("t", self.t, (3,))
        dist = _as_array("dist", self.dist, (5,))
        for name in ("width", "height"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 0 < v <= MAX_IMAGE_SIDE_PX:
                shown = v if not isinstance(v, (int, np.integer)) or abs(v) < 10 ** 30 else "a huge number"
                raise CameraError(f"camera {name!r}: expected a whole number of pixels in [1, {MAX_IMAGE_SIDE_PX}], "
                                  f"found {str(shown)[:60]!r}")
            object.__setattr__(self, name, int(v))
        if abs(K[2, 0]) > 1e-12 or abs(K[2, 1]) > 1e-12 or abs(K[2, 2] - 1.0) > 1e-12 or abs(K[1, 0]) > 1e-12:
            raise CameraError(f"camera 'K': expected an upper-triangular matrix with K[2] = [0, 0, 1], found {K.tolist()}")
        if K[0, 0] <= 0 or K[1, 1] <= 0 or abs(np.linalg.det(K)) < 1e-9:
            raise CameraError(f"camera 'K': singular or non-positive focal length (fx = {K[0, 0]:g}, fy = {K[1, 1]:g})")
        with np.errstate(over="ignore", invalid="ignore"):  # a huge entry: not a rotation, said below
            not_rotation = not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0
        if not_rotation:
            raise CameraError(f"camera 'R': expected a rotation (R Rᵀ = I, det R = +1), found {R.tolist()}")
        for name, arr in (("K", K), ("R", R), ("t", t), ("dist", dist)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Camera):
            return NotImplemented
        return (self.width, self.height) == (other.width, other.height) and all(
            np.array_equal(getattr(self, n), getattr(other, n)) for n in ("K", "R", "t", "dist"))

    __hash__ = object.__hash__

    # -- construction -------------------------------------------------------
    @classmethod
    def look_at(cls, position_world, target_world, width: int, height: int, *, hfov_deg: float | None = None,
                K: np.ndarray | None = None, dist=None, up_world=(0.0, 0.0, 1.0)) -> "Camera":
        """A camera at ``position_world`` (metres) looking at ``target_world``.

        Give either ``hfov_deg`` or ``K``.
        """
        if (hfov_deg is None) == (K is None):
            raise CameraError("camera: give exactly one of 'hfov_deg' or 'K'")
        if K is None:
            K = intrinsics_from_fov(width, height, hfov_deg)
        R = look_at_rotation(np.asarray(position_world, float), np.asarray(target_world, float), np.asarray(up_world, float))
        # x_cam = R (x_world − C)  ⇒  t = −R C
        t = -R @ np.asarray(position_world, dtype=np.float64)
        return cls(K=K, R=R, t=t, width=width, height=height, dist=np.zeros(5) if dist is None else dist)

    @property
    def center_world(self) -> np.ndarray:
        """(3,) camera centre in the world: C = −Rᵀ t."""
        return -self.R.T @ self.t

    @property
    def has_distortion(self) -> bool:
        return bool(np.any(self.dist != 0.0))

    # -- projection -----------------------------------------------------------
    def world_to_camera(self, xyz_world: np.ndarray) -> np.ndarray:
        """(..., 3) world points → (..., 3) camera-frame points (metres)."""
        return np.asarray(xyz_world, dtype=np.float64) @ self.R.T + self.t

    def distort_normalized(self, xy_n: np.ndarray) -> np.ndarray:
        """Apply OpenCV's distortion to (..., 2) normalised image coordinates.

        r² = x² + y²;  radial = 1 + k1 r² + k2 r⁴ + k3 r⁶
        x_d = x·radial + 2 p1 x y + p2 (r² + 2x²);  y_d = y·radial + p1 (r² + 2y²) + 2 p2 x y
        """
        k1, k2, p1, p2, k3 = self.dist
        x, y = xy_n[..., 0], xy_n[..., 1]
        r2 = x * x + y * y
        radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        return np.stack([xd, yd], axis=-1)

    def project(self, xyz_world: np.ndarray, distort: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Project world points to pixels.

        Parameters
        ----------
        xyz_world : (..., 3) metres
        distort : apply the lens distortion (as the frames show it)

        Returns
        -------
        uv_px : (..., 2) float64 pixels (OpenCV centres); NaN behind the camera
        depth_m : (..., ) float64 camera z (metres)
        """
        Xc = self.world_to_camera(xyz_world)
        z = Xc[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            xy = Xc[..., :2] / z[..., None]
        xy = np.where((z > 1e-9)[..., None], xy, np.nan)
        if distort and self.has_distortion:
            xy = self.distort_normalized(xy)
        # u = fx x + s y + cx;  v = fy y + cy
        K = self.K
        u = K[0, 0] * xy[..., 0] + K[0, 1] * xy[..., 1] + K[0, 2]
        v = K[1, 1] * xy[..., 1] + K[1, 2]
        return np.stack([u, v], axis=-1), z

    def undistort_pixels(self, uv_px: np.ndarray) -> np.ndarray:
        """Distorted pixels (..., 2) → normalised undistorted coordinates (..., 2)."""
        uv = np.asarray(uv_px, dtype=np.float64)
        K = self.K
        # x_d = K⁻¹ (u, v, 1)
        yd = (uv[..., 1] - K[1, 2]) / K[1, 1]
        xd = (uv[..., 0] - K[0, 2] - K[0, 1] * yd) / K[0, 0]
        xy_d = np.stack([xd, yd], axis=-1)
        if not self.has_distortion or xy_d.size == 0:  # no points: nothing to iterate (nanmax of none fails)
            return xy_d
        # Fixed-point / Newton iteration: find x with distort(x) = x_d.
        xy = xy_d.copy()
        for _ in range(50):
            err = self.distort_normalized(xy) - xy_d
            # numerical Jacobian of distort, 2×2 per point
            h = 1e-7
            J = np.empty(xy.shape + (2,))
            for j in range(2):
                d = np.zeros(2)
                d[j] = h
                J[..., :, j] = (self.distort_normalized(xy + d) - self.distort_normalized(xy)) / h
            try:
                step = np.linalg.solve(J, err[..., None])[..., 0]
            except np.linalg.LinAlgError:  # a singular J somewhere (a fold of the lens model): NaN there
                with np.errstate(divide="ignore", invalid="ignore"):
                    det = J[..., 0, 0] * J[..., 1, 1] - J[..., 0, 1] * J[..., 1, 0]
                    step = np.stack([J[..., 1, 1] * err[..., 0] - J[..., 0, 1] * err[..., 1],
                                     J[..., 0, 0] * err[..., 1] - J[..., 1, 0] * err[..., 0]], axis=-1) / det[..., None]
                    step = np.where(np.isfinite(step), step, np.nan)
            xy = xy - step
            with np.errstate(invalid="ignore"):
                if not np.any(np.abs(step) >= 1e-12):  # converged (or NaN) everywhere
                    break
        return xy

    def pixel_rays_world(self, uv_px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Back-project pixels to rays: returns (origin (3,), unit directions (..., 3)) in the world.

        d_cam = (x_n, y_n, 1);  d_world = Rᵀ d_cam / ‖·‖
        """
        xy = self.undistort_pixels(uv_px)
        d_cam = np.concatenate([xy, np.ones(xy.shape[:-1] + (1,))], axis=-1)
        d_world = d_cam @ self.R
        d_world /= np.linalg.norm(d_world, axis=-1, keepdims=True)
        return self.center_world, d_world

    def back_project(self, uv_px: np.ndarray, depth_m: np.ndarray) -> np.ndarray:
        """Pixels and camera depth z → (..., 3) world points.  x_w = Rᵀ (z · (x_n, y_n, 1) − t)"""
        xy = self.undistort_pixels(uv_px)
        z = np.asarray(depth_m, dtype=np.float64)[..., None]
        Xc = np.concatenate([xy * z, z], axis=-1)
        return (Xc - self.t) @ self.R

    def ground_point(self, uv_px: np.ndarray, ground_z_m: float = 0.0) -> np.ndarray:
        """Intersect pixel rays with the plane z = ``ground_z_m``: (..., 3) world points.

        C + λ d with (C + λ d)_z = z0  ⇒  λ = (z0 − C_z) / d_z; NaN where the ray
        does not meet the plane in front of the camera.
        """
        C, d = self.pixel_rays_world(uv_px)
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = (ground_z_m - C[2]) / d[..., 2]
        lam = np.where(lam > 0, lam, np.nan)
        return C + lam[..., None] * d

    # -- serialisation --------------------------------------------------------
    def to_json_dict(self, fps: float | None = None) -> dict[str, Any]:
        out: dict[str, Any] = {
            "width": self.width,
            "height": self.height,
            "K": self.K.tolist(),
            "dist": self.dist.tolist(),
            "R": self.R.tolist(),
            "t": self.t.tolist(),
        }
        if fps is not None:
            out["fps"] = float(fps)
        return out

    @classmethod
    def from_json_dict(cls, data: Mapping[str, Any], source: str = "camera.json") -> "Camera":
        """Build from a camera.json mapping; errors name ``source`` and the field."""
        if not isinstance(data, Mapping):
            raise CameraError(f"{source}: expected a JSON object, found {type(data).__name__}")
        missing = [k for k in ("width", "height", "K", "R", "t") if k not in data]
        if missing:
            raise CameraError(f"{source}: missing field(s) {', '.join(missing)}")
        try:
            return cls(K=data["K"], R=data["R"], t=data["t"], width=data["width"], height=data["height"],
                       dist=data.get("dist", [0.0] * 5))
        except CameraError as exc:
            raise CameraError(f"{source}: {exc}") from None

    @classmethod
    def load(cls, path: str | Path) -> "Camera":
        """Read camera.json (errors name the file and the field)."""
        path = Path(path)
        return cls.from_json_dict(read_json_file(path, "camera.json", CameraError), source=str(path))
