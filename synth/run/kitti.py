"""KITTI-tracking files: ``kitti/label_02/0000.txt``, ``kitti/calib/0000.txt`` and the sequence map.

Frames (docs/conventions.md, "KITTI"):

* **camera** — ours (OpenCV axes, ``x_cam = R x_world + t``), possibly tilted;
* **rectified** — the KITTI label frame: the camera frame turned by ``R0_rect``
  so that its Y axis is the world's down vertical and its Z axis the camera's
  viewing direction levelled onto the horizontal (X = Y × Z).  Labels
  (``location``, ``rotation_y``) are in this frame, so ``rotation_y`` is a
  rotation about the vertical even for a tilted camera, as KITTI assumes;
* **velodyne** — our world frame (z up, metres): ``Tr_velo_to_cam = [R | t]``,
  ``Tr_imu_to_velo = [I | 0]``.

``P2 = K [R0_rectᵀ | 0]`` maps rectified points to our pixels, so the devkit's
two projections agree with the camera: a label corner X_rect projects to
``P2 · X_rect`` and a world point to ``P2 · R0_rect · Tr_velo_to_cam · X``
(= K (R X + t)).  One camera: P0 … P3 are the same matrix.  KITTI's P has no lens
distortion: for a camera with distortion the 3-D labels and P2 describe the
ideal pinhole image (``Camera.project(distort=False)``), while the 2-D boxes
are those of the frames (docs/ground-truth.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ..camera import Camera
from ..groundtruth import NORMAL_MIN_VISIBLE_FRACTION
from .boxes import kitti_ltrb_from_box
from .layout import KITTI_SEQUENCE

__all__ = ["KITTI_TYPES", "OCCLUDED_PARTLY_MIN_VISIBLE", "TRUNCATED_LARGELY_MIN", "KittiCalib",
           "rectifying_rotation", "truncation_level", "occlusion_level", "label_rows", "seqmap_text"]

#: Vehicle type → KITTI object type.
KITTI_TYPES = {"sedan": "Car", "hatchback": "Car", "suv": "Car", "pickup": "Car", "minivan": "Van",
               "van": "Van", "truck": "Truck", "bus": "Misc"}
#: Occlusion level 1 ("partly occluded") down to this visible fraction; below it level 2 ("largely occluded").
#: Level 0 ("fully visible") is the ground truth's ``normal``: visible fraction ≥ 0.9.
OCCLUDED_PARTLY_MIN_VISIBLE = 0.5
#: Truncation level 2 from this fraction of the vehicle's image box outside the image.
TRUNCATED_LARGELY_MIN = 0.5


def rectifying_rotation(R: np.ndarray) -> np.ndarray:
    """R0_rect (3, 3): camera frame → the levelled rectified frame.

    Rows are the rectified axes in camera coordinates:
    y_r = R · (0, 0, −1)  (the world's down vertical);
    z_r = (e_z − (e_z·y_r) y_r) / ‖·‖  (the optical axis levelled; for a camera
    looking straight down, the image's up direction −e_y levelled instead);
    x_r = y_r × z_r.
    """
    R = np.asarray(R, dtype=np.float64)
    y_r = -R[:, 2]
    for forward in (np.array([0.0, 0.0, 1.0]), np.array([0.0, -1.0, 0.0])):
        z_r = forward - (forward @ y_r) * y_r
        norm = np.linalg.norm(z_r)
        if norm > 1e-6:
            break
    z_r = z_r / norm
    x_r = np.cross(y_r, z_r)
    return np.stack([x_r, y_r, z_r])


def _matrix(name: str, value: Any, shape: tuple[int, int]) -> np.ndarray:
    a = np.array(value, dtype=np.float64)
    if a.shape != shape or not np.all(np.isfinite(a)):
        raise ValueError(f"KITTI calib {name!r}: expected finite numbers of shape {shape}, found {a.shape}")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class KittiCalib:
    """A KITTI calibration (``calib/NNNN.txt``).

    Attributes
    ----------
    P2 : (3, 4) rectified frame → pixels (written as P0 … P3: one camera)
    R0_rect : (3, 3) rotation, camera frame → rectified frame
    Tr_velo_to_cam : (3, 4) world ("velodyne") → camera, ``[R | t]``, metres
    Tr_imu_to_velo : (3, 4) ``[I | 0]`` (no IMU)
    """

    P2: np.ndarray
    R0_rect: np.ndarray
    Tr_velo_to_cam: np.ndarray
    Tr_imu_to_velo: np.ndarray

    def __post_init__(self) -> None:
        for name, shape in (("P2", (3, 4)), ("R0_rect", (3, 3)), ("Tr_velo_to_cam", (3, 4)),
                            ("Tr_imu_to_velo", (3, 4))):
            object.__setattr__(self, name, _matrix(name, getattr(self, name), shape))
        R0 = self.R0_rect
        if not np.allclose(R0 @ R0.T, np.eye(3), atol=1e-9) or np.linalg.det(R0) < 0:
            raise ValueError(f"KITTI calib 'R0_rect': expected a rotation, found {R0.tolist()}")

    @classmethod
    def from_camera(cls, camera: Camera) -> "KittiCalib":
        """The calibration of ``camera`` with the levelled rectified frame."""
        R0 = rectifying_rotation(camera.R)
        # P2 X_rect = K X_cam = K R0ᵀ X_rect  ⇒  P2 = K [R0ᵀ | 0]
        P2 = camera.K @ np.hstack([R0.T, np.zeros((3, 1))])
        return cls(P2=P2, R0_rect=R0, Tr_velo_to_cam=np.hstack([camera.R, camera.t[:, None]]),
                   Tr_imu_to_velo=np.hstack([np.eye(3), np.zeros((3, 1))]))

    def to_text(self) -> str:
        """The file's text: ``KEY: v1 v2 …`` rows, matrices row-major (the KITTI object devkit's key names)."""
        def row(key: str, m: np.ndarray) -> str:
            return f"{key}: " + " ".join(f"{v + 0.0:.12e}" for v in m.reshape(-1)) + "\n"  # + 0.0: no "-0"

        return ("".join(row(f"P{i}", self.P2) for i in range(4)) + row("R0_rect", self.R0_rect)
                + row("Tr_velo_to_cam", self.Tr_velo_to_cam) + row("Tr_imu_to_velo", self.Tr_imu_to_velo))


def truncation_level(vertices_image: list, width: int, height: int) -> int:
    """KITTI-tracking truncation level of a vehicle from its projected model vertices.

    B = the box of the 16 vertices in the image plane, I = the image
    [−½, W − ½] × [−½, H − ½];  τ = 1 − |B ∩ I| / |B|.
    0: τ = 0 (inside the image); 1: 0 < τ < 0.5 (truncated);
    2: τ ≥ 0.5, or a vertex behind the camera (largely outside).
    """
    if any(c is None for p in vertices_image for c in p):
        return 2
    uv = np.asarray(vertices_image, dtype=np.float64)
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    img_lo, img_hi = np.array([-0.5, -0.5]), np.array([width - 0.5, height - 0.5])
    if np.all(lo >= img_lo) and np.all(hi <= img_hi):
        return 0
    # |B ∩ I| / |B| per axis (a degenerate axis counts as inside or out)
    span = hi - lo
    inside = np.clip(np.minimum(hi, img_hi) - np.maximum(lo, img_lo), 0.0, None)
    ratio = np.where(span > 0, inside / np.where(span > 0, span, 1.0), 1.0)
    tau = 1.0 - float(np.prod(ratio))
    return 1 if tau < TRUNCATED_LARGELY_MIN else 2


def occlusion_level(visible_fraction: float) -> int:
    """KITTI occlusion level from the visible fraction f of the vehicle's in-image silhouette.

    0 fully visible: f ≥ 0.9 (the ground truth's ``normal``); 1 partly occluded:
    0.5 ≤ f < 0.9; 2 largely occluded: f < 0.5, totally occluded included.
    (3, "unknown", is never written: the ground truth knows.)
    """
    if visible_fraction >= NORMAL_MIN_VISIBLE_FRACTION:
        return 0
    return 1 if visible_fraction >= OCCLUDED_PARTLY_MIN_VISIBLE else 2


def _wrap(angle: float) -> float:
    """Angle in [−π, π)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def label_rows(frame_gt: Mapping[str, Any], camera: Camera, calib: KittiCalib) -> list[str]:
    """KITTI-tracking label rows of one ground-truth frame (17 columns, frames 0-based).

    ``frame id type truncated occluded alpha left top right bottom h w l x y z rotation_y``:
    the 2-D box is ``bbox_amodal`` (:func:`~synth.run.boxes.kitti_ltrb_from_box`);
    the 3-D box is the model's body box — ``h`` = clearance + roof height (ground
    to roof), ``w`` = width, ``l`` = length — located at its bottom centre in the
    rectified frame, ``rotation_y`` its heading about the rectified (vertical) Y axis.
    """
    R0 = calib.R0_rect
    rows = []
    for v in frame_gt["vehicles"]:
        s, p = v["shape"], v["pose"]
        # X_rect = R0 (R X_world + t), X_world = (x, y, 0): the bottom centre
        loc = R0 @ (camera.R @ np.array([p["x"], p["y"], 0.0]) + camera.t)
        # heading d_rect = R0 R (cos yaw, sin yaw, 0); KITTI's length axis is (cos ry, 0, −sin ry)
        d = R0 @ camera.R @ np.array([math.cos(p["yaw"]), math.sin(p["yaw"]), 0.0])
        ry = math.atan2(-d[2], d[0])
        # alpha = ry − atan2(x, z): the observation angle
        alpha = _wrap(ry - math.atan2(loc[0], loc[2]))
        left, top, right, bottom = kitti_ltrb_from_box(v["bbox_amodal"])
        trunc = truncation_level(v["vertices_image"], camera.width, camera.height)
        occ = occlusion_level(v["visible_fraction"])
        h3 = s["clearance"] + s["roof_height"]
        rows.append(f"{frame_gt['frame']} {v['id']} {KITTI_TYPES[v['type']]} {trunc} {occ} {alpha:.6f} "
                    f"{left:.2f} {top:.2f} {right:.2f} {bottom:.2f} {h3:.4f} {s['width']:.4f} {s['length']:.4f} "
                    f"{loc[0]:.4f} {loc[1]:.4f} {loc[2]:.4f} {ry:.6f}")
    return rows


def seqmap_text(n_frames: int) -> str:
    """``evaluate_tracking.seqmap.training``: ``SEQUENCE empty FIRST_FRAME N_FRAMES`` (the devkit's sequence map)."""
    return f"{KITTI_SEQUENCE} empty 000000 {n_frames:06d}\n"
