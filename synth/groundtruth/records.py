"""The ground-truth records of a frame (``FrameGT``, ``VehicleGT``, their JSON
form) and the occlusion rule (docs/ground-truth.md)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..assets import PartCode
from ..camera import Camera
from ..vehicle import Pose, VehicleShape

__all__ = ["OCCLUSION_STATES", "NORMAL_MIN_VISIBLE_FRACTION", "occlusion_state", "VehicleGT", "FrameGT",
           "PART_PLATE_FRONT", "PART_PLATE_REAR"]

OCCLUSION_STATES = ("normal", "partial", "total")
#: A vehicle is "normal" when at least this fraction of its in-image silhouette is visible.
NORMAL_MIN_VISIBLE_FRACTION = 0.9
#: Part codes of the plates in the renderer's part buffer.
PART_PLATE_FRONT = int(PartCode.PLATE_FRONT)
PART_PLATE_REAR = int(PartCode.PLATE_REAR)


def occlusion_state(visible_px: int, amodal_px: int) -> str:
    """The ground-truth occlusion rule.

    total: no pixel visible; normal: visible_px / amodal_px ≥ 0.9; partial otherwise.
    Both counts are of pixels inside the image, so leaving the frame is not occlusion.
    """
    if amodal_px <= 0:
        raise ValueError("occlusion_state: the vehicle covers no pixel of the image")
    if visible_px == 0:
        return "total"
    if visible_px >= NORMAL_MIN_VISIBLE_FRACTION * amodal_px:
        return "normal"
    return "partial"


@dataclass(frozen=True)
class VehicleGT:
    id: int
    vehicle_type: str
    plate: str
    shape: VehicleShape
    pose: Pose
    speed_mps: float
    vertices_world: np.ndarray  # (16, 3) m
    vertices_image: np.ndarray  # (16, 2) px, distortion applied; NaN behind the camera
    vertex_depth_m: np.ndarray  # (16,) camera z
    vertex_visible: np.ndarray  # (16,) bool
    kernel_visible_fraction: np.ndarray  # (11,)
    bbox_visible: tuple[float, float, float, float] | None
    bbox_amodal: tuple[float, float, float, float] | None
    visible_px: int
    amodal_px: int
    occlusion: str
    occluded_by: tuple[int, ...]
    plate_corners_image: Mapping[str, np.ndarray]  # "front"/"rear" → (4, 2) px
    plate_visible_fraction: Mapping[str, float]

    @property
    def visible_fraction(self) -> float:
        return self.visible_px / self.amodal_px

    def to_json_dict(self) -> dict:
        def pts(a: np.ndarray, nd: int) -> list:
            rows = np.round(a, nd).tolist()
            if np.all(np.isfinite(a)):
                return rows
            return [[x if np.isfinite(x) else None for x in row] for row in rows]  # behind the camera

        return {
            "id": self.id,
            "type": self.vehicle_type,
            "plate": self.plate,
            "shape": {k: round(v, 6) for k, v in self.shape.as_dict().items()},
            "pose": {k: round(v, 6) for k, v in self.pose.as_dict().items()},
            "speed_mps": round(self.speed_mps, 6),
            "vertices_world": pts(self.vertices_world, 6),
            "vertices_image": pts(self.vertices_image, 4),
            "vertex_visible": [bool(b) for b in self.vertex_visible],
            "kernel_visible_fraction": np.round(self.kernel_visible_fraction, 6).tolist(),
            "bbox_visible": None if self.bbox_visible is None else list(self.bbox_visible),
            "bbox_amodal": None if self.bbox_amodal is None else list(self.bbox_amodal),
            "visible_px": self.visible_px,
            "amodal_px": self.amodal_px,
            "visible_fraction": round(self.visible_fraction, 6),
            "occlusion": self.occlusion,
            "occluded_by": list(self.occluded_by),
            "plate_corners_image": {
                side: {"corners": pts(self.plate_corners_image[side], 4),
                       "visible_fraction": round(self.plate_visible_fraction[side], 6)}
                for side in ("front", "rear")
            },
        }


@dataclass(frozen=True)
class FrameGT:
    """One frame's records; ``camera`` the frame's camera where it moves (None: static)."""

    frame: int
    time_s: float
    vehicles: tuple[VehicleGT, ...]
    camera: Camera | None = None

    def to_json_dict(self) -> dict:
        out: dict = {"frame": self.frame, "time_s": round(self.time_s, 9)}
        if self.camera is not None:  # a moving camera: its exact pose (x_cam = R x_world + t), unrounded
            out["camera"] = {"R": self.camera.R.tolist(), "t": self.camera.t.tolist()}
        out["vehicles"] = [v.to_json_dict() for v in self.vehicles]
        return out
