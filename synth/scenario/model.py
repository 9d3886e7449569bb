"""The scenario model: frozen dataclasses of a whole scripted scene, fully
resolved (every default and random choice made), and their plain-data form.

The plain form (:meth:`Scenario.as_dict`, also :attr:`Scenario.resolved`) is what
``scenario.resolved.yaml`` holds: it is derived from the model, never kept beside
it, and :func:`synth.scenario.scenario_from_dict` reads it back to an equal
``Scenario``.  Units as in the files: metres, seconds, degrees; radians only
where a name says so (``yaw_rad``).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..camera import Camera
from ..camera_path import CameraPath
from ..vehicle import VehicleShape

__all__ = [
    "Scenario", "Road", "Occluder", "Lighting", "VehicleSpec", "Trajectory", "Waypoint", "CameraSpec",
    "OCCLUDER_KINDS", "ROAD_KINDS", "DIRECTIONS", "ROUTE_KINDS", "COLOR_PALETTE", "OCCLUDER_SIZE_DEFAULTS",
    "OCCLUDER_COLORS", "to_plain",
]

ROAD_KINDS = ("straight", "intersection")
OCCLUDER_KINDS = ("sign", "pole", "tree", "wall", "building", "overpass", "parked_truck")
#: Travel directions on the road, as world unit vectors.
DIRECTIONS: dict[str, tuple[float, float]] = {
    "east": (1.0, 0.0), "west": (-1.0, 0.0), "north": (0.0, 1.0), "south": (0.0, -1.0),
}
#: Trajectory shorthands that expand to waypoints on the road.
ROUTE_KINDS = ("straight", "lane_change", "right_turn", "left_turn")
#: Named colours (linear-ish RGB in 0..1) for vehicles and occluders.
COLOR_PALETTE: dict[str, tuple[float, float, float]] = {
    "white": (0.92, 0.92, 0.90), "black": (0.05, 0.05, 0.06), "silver": (0.70, 0.71, 0.73),
    "grey": (0.42, 0.43, 0.45), "red": (0.65, 0.06, 0.06), "blue": (0.10, 0.22, 0.60),
    "dark_blue": (0.05, 0.08, 0.25), "green": (0.10, 0.35, 0.15), "yellow": (0.90, 0.75, 0.10),
    "orange": (0.90, 0.40, 0.05), "brown": (0.35, 0.22, 0.12), "beige": (0.80, 0.74, 0.60),
}
#: The size keys each occluder kind takes, with their defaults (metres).
OCCLUDER_SIZE_DEFAULTS: dict[str, dict[str, float]] = {
    "sign": {"width_m": 1.2, "depth_m": 0.08, "height_m": 2.8, "panel_height_m": 0.9},
    "pole": {"width_m": 0.3, "height_m": 6.0},
    "tree": {"width_m": 4.0, "height_m": 7.0},
    "wall": {"width_m": 10.0, "depth_m": 0.3, "height_m": 2.5},
    "building": {"width_m": 12.0, "depth_m": 8.0, "height_m": 8.0},
    "overpass": {"width_m": 30.0, "depth_m": 10.0, "height_m": 7.0, "panel_height_m": 1.2},
    "parked_truck": {},
}
#: Each occluder kind's colour when the file gives none.
OCCLUDER_COLORS: dict[str, tuple[float, float, float]] = {
    "sign": (0.10, 0.30, 0.65), "pole": (0.45, 0.45, 0.47), "tree": (0.18, 0.38, 0.14),
    "wall": (0.70, 0.68, 0.62), "building": (0.72, 0.66, 0.58), "overpass": (0.62, 0.62, 0.60),
    "parked_truck": (0.85, 0.85, 0.82),
}


def to_plain(value: Any) -> Any:
    """Plain Python data (dict, list, str, int, float, bool, None): numpy scalars
    become floats and ints, so the result dumps as JSON and as safe YAML."""
    if isinstance(value, dict):
        return {str(k): to_plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_plain(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    return value


@dataclass(frozen=True)
class Road:
    """Road layout in the world (z = 0).

    ``straight``: a road along the world x axis centred on y = 0, from
    x = -length_m/2 to +length_m/2, ``lanes_per_direction`` lanes each way
    (traffic drives on the right: +x-bound lanes at y < 0), each
    ``lane_width_m`` wide, dashed lane markings between lanes of one
    direction, a solid centre line, solid edge lines.
    ``intersection``: the same road plus a crossing road along the world y
    axis (same lane count and width), meeting at the origin, with stop lines.
    """

    kind: str = "straight"
    lanes_per_direction: int = 2
    lane_width_m: float = 3.5
    length_m: float = 200.0
    shoulder_m: float = 2.0

    def lane_center_offset_m(self, lane: int) -> float:
        """Signed lateral offset (metres, to the right of the direction of travel is
        positive) of lane ``lane`` (0 = next to the centre line) from the road's axis."""
        return (lane + 0.5) * self.lane_width_m

    @property
    def half_width_m(self) -> float:
        return self.lanes_per_direction * self.lane_width_m

    def as_dict(self) -> dict:
        return {"kind": self.kind, "lanes_per_direction": self.lanes_per_direction,
                "lane_width_m": self.lane_width_m, "length_m": self.length_m, "shoulder_m": self.shoulder_m}


@dataclass(frozen=True)
class Occluder:
    """A static occluder.  ``x_m, y_m`` is its footprint's centre on the ground,
    ``yaw_deg`` its heading (degrees, as in the file); sizes in metres (which
    ones matter depends on kind):

    - ``sign``: a pole of ``height_m`` carrying a plate ``width_m`` × ``panel_height_m``
      at its top (the second paper's road sign);
    - ``pole``: a cylinder of ``width_m`` diameter and ``height_m``;
    - ``tree``: a trunk plus a crown of ``width_m`` diameter, total ``height_m``;
    - ``wall`` / ``building``: a box ``width_m`` (along its yaw) × ``depth_m`` × ``height_m``;
    - ``overpass``: a deck ``width_m`` long (its span, along its yaw) × ``depth_m`` wide,
      ``panel_height_m`` thick, its top at ``height_m``, on a pier at each end of the span;
    - ``parked_truck``: the truck model's shape, parked (not a tracked vehicle).
    """

    kind: str
    x_m: float
    y_m: float
    yaw_deg: float = 0.0
    width_m: float = 1.0
    depth_m: float = 0.3
    height_m: float = 3.0
    panel_height_m: float = 1.0
    color_rgb: tuple[float, float, float] = (0.6, 0.6, 0.6)

    @property
    def yaw_rad(self) -> float:
        return math.radians(self.yaw_deg)

    def as_dict(self) -> dict:
        """The file's keys: only the size keys of this kind (a parked truck has none)."""
        sizes = {k: getattr(self, k) for k in OCCLUDER_SIZE_DEFAULTS[self.kind]}
        return {"kind": self.kind, "position": [self.x_m, self.y_m], "yaw_deg": self.yaw_deg, **sizes,
                "color": list(self.color_rgb)}


@dataclass(frozen=True)
class Lighting:
    """``sun_direction`` is the world direction the sunlight travels (pointing down,
    from the sun into the scene), unit length; intensities are pyrender's units."""

    sun_direction: tuple[float, float, float] = (0.3, 0.4, -0.866)
    sun_intensity: float = 4.0
    ambient: float = 0.35
    sky_color_rgb: tuple[float, float, float] = (0.62, 0.72, 0.85)

    def as_dict(self) -> dict:
        return {"sun_direction": list(self.sun_direction), "sun_intensity": self.sun_intensity,
                "ambient": self.ambient, "sky_color": list(self.sky_color_rgb)}


@dataclass(frozen=True)
class CameraSpec:
    """The camera as a scenario places it: world position and target (metres),
    up direction, intrinsics ``K`` (3×3 px) and OpenCV distortion (k1 k2 p1 p2 k3);
    ``motion`` the path of a moving camera (:class:`synth.camera_path.CameraPath`,
    starting from this pose at t = 0), None for a static one."""

    position: tuple[float, float, float]
    look_at: tuple[float, float, float]
    up: tuple[float, float, float]
    K: tuple[tuple[float, float, float], ...]
    dist: tuple[float, ...]
    motion: CameraPath | None = None

    def build(self, width: int, height: int) -> Camera:
        """The calibrated :class:`~synth.camera.Camera` (at t = 0 for a moving one; raises ``CameraError``)."""
        if self.motion is None:
            return Camera.look_at(list(self.position), list(self.look_at), width, height, K=np.array(self.K),
                                  dist=np.array(self.dist), up_world=list(self.up))
        R, t = self.motion.poses_at(np.zeros(1))
        return self.posed(width, height, R[0], t[0])

    def posed(self, width: int, height: int, R: np.ndarray, t: np.ndarray) -> Camera:
        """This camera's intrinsics and distortion at the pose ``x_cam = R x_world + t``."""
        return Camera(K=np.array(self.K), R=R, t=t, width=width, height=height, dist=np.array(self.dist))

    def as_dict(self) -> dict:
        out = {"position": list(self.position), "look_at": list(self.look_at), "up": list(self.up),
               "K": [list(row) for row in self.K], "dist": list(self.dist)}
        if self.motion is not None:
            out["motion"] = self.motion.as_dict()
        return out


@dataclass(frozen=True)
class Waypoint:
    """A point of the path (world metres); ``speed_mps`` optional target speed
    there, ``stop_s`` optional dwell time (the vehicle stops at this waypoint)."""

    x_m: float
    y_m: float
    speed_mps: float | None = None
    stop_s: float = 0.0

    def as_dict(self) -> dict:
        return {"x": self.x_m, "y": self.y_m, "speed_mps": self.speed_mps, "stop_s": self.stop_s}


@dataclass(frozen=True)
class Trajectory:
    """Waypoints joined by a smooth path; ``speed_mps`` the default cruise speed;
    ``start_s`` when the vehicle enters the world (it leaves at the path's end)."""

    waypoints: tuple[Waypoint, ...]
    speed_mps: float = 10.0
    start_s: float = 0.0
    accel_mps2: float = 2.0

    def as_dict(self) -> dict:
        return {"waypoints": [w.as_dict() for w in self.waypoints], "speed_mps": self.speed_mps,
                "start_s": self.start_s, "accel_mps2": self.accel_mps2}


@dataclass(frozen=True)
class VehicleSpec:
    """One scripted vehicle, fully resolved (type, shape, colour, plate decided)."""

    id: int
    vehicle_type: str
    shape: VehicleShape
    color_rgb: tuple[float, float, float]
    plate_text: str
    plate_style: str
    trajectory: Trajectory

    def as_dict(self) -> dict:
        """The file's keys, the shape written out (so ``random_shape`` is false)."""
        return {"id": self.id, "type": self.vehicle_type, "random_shape": False, "shape": self.shape.as_dict(),
                "color": list(self.color_rgb), "plate": self.plate_text, "plate_style": self.plate_style,
                "trajectory": self.trajectory.as_dict()}


@dataclass(frozen=True)
class Scenario:
    """A whole scripted scene, validated and resolved (every random choice made
    from ``seed``).  Equality ignores ``source``."""

    name: str
    seed: int
    fps: float
    duration_s: float
    width: int
    height: int
    camera_spec: CameraSpec
    road: Road
    lighting: Lighting
    occluders: tuple[Occluder, ...]
    vehicles: tuple[VehicleSpec, ...]
    description: str = ""
    source: str = field(default="<memory>", compare=False)

    @property
    def n_frames(self) -> int:
        return int(round(self.duration_s * self.fps))

    @functools.cached_property
    def camera(self) -> Camera:
        """The calibrated camera of ``camera_spec`` at this resolution (a moving one's at frame 0)."""
        return self.camera_spec.build(self.width, self.height)

    @property
    def camera_moves(self) -> bool:
        """Whether the camera has a path (``camera.motion``): its pose changes from frame to frame."""
        return self.camera_spec.motion is not None

    def camera_poses(self, frames: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(F, 3, 3) R and (F, 3) t of the camera at ``frames`` (default all), frame k at t = k / fps;
        the one pose repeated for a static camera."""
        frames = np.arange(self.n_frames) if frames is None else np.asarray(frames).reshape(-1)
        if self.camera_spec.motion is None:
            cam = self.camera
            return np.repeat(cam.R[None], len(frames), axis=0), np.repeat(cam.t[None], len(frames), axis=0)
        return self.camera_spec.motion.poses_at(frames / self.fps)

    def camera_at(self, frame: int) -> Camera:
        """The calibrated camera of frame ``frame`` (``camera`` itself for a static one)."""
        if self.camera_spec.motion is None:
            return self.camera
        R, t = self.camera_poses(np.array([frame]))
        return self.camera_spec.posed(self.width, self.height, R[0], t[0])

    def as_dict(self) -> dict:
        """Plain data (JSON and safe-YAML writable) with every default and choice
        written out: what ``scenario.resolved.yaml`` holds."""
        return to_plain({
            "name": self.name, "description": self.description, "seed": self.seed, "fps": self.fps,
            "duration_s": self.duration_s, "resolution": [self.width, self.height],
            "camera": self.camera_spec.as_dict(), "road": self.road.as_dict(), "lighting": self.lighting.as_dict(),
            "occluders": [o.as_dict() for o in self.occluders], "vehicles": [v.as_dict() for v in self.vehicles],
        })

    @property
    def resolved(self) -> dict:
        """:meth:`as_dict`: a fresh dict each time, derived from the model."""
        return self.as_dict()
