"""Scenario scripts: the dataclasses (this contract) and YAML loading + validation.

A scenario is data, loaded with a safe YAML loader; a bad file raises
:class:`ScenarioError` naming the file, the field path, what was expected and
what was found.  See docs/scenarios.md.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .camera import Camera
from .vehicle import VehicleShape

__all__ = [
    "ScenarioError", "Scenario", "Road", "Occluder", "Lighting", "VehicleSpec", "Trajectory",
    "Waypoint", "OCCLUDER_KINDS", "ROAD_KINDS",
]

ROAD_KINDS = ("straight", "intersection")
OCCLUDER_KINDS = ("sign", "pole", "tree", "wall", "building", "parked_truck")


class ScenarioError(ValueError):
    """A scenario file is malformed.  ``str(err)`` is the whole user-facing message:
    ``<file>: <field.path>: expected <what>, found <what>``."""

    def __init__(self, source: str, field_path: str, expected: str, found: Any):
        self.source, self.field_path, self.expected, self.found = source, field_path, expected, found
        super().__init__(f"{source}: {field_path}: expected {expected}, found {found!r}")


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


@dataclass(frozen=True)
class Occluder:
    """A static occluder.  ``x_m, y_m`` is its footprint's centre on the ground,
    ``yaw_rad`` its heading; sizes in metres (which ones matter depends on kind):

    - ``sign``: a pole of ``height_m`` carrying a plate ``width_m`` × ``panel_height_m``
      at its top (the second paper's road sign);
    - ``pole``: a cylinder of ``width_m`` diameter and ``height_m``;
    - ``tree``: a trunk plus a crown of ``width_m`` diameter, total ``height_m``;
    - ``wall`` / ``building``: a box ``width_m`` (along its yaw) × ``depth_m`` × ``height_m``;
    - ``parked_truck``: the truck model's shape, parked (not a tracked vehicle).
    """

    kind: str
    x_m: float
    y_m: float
    yaw_rad: float = 0.0
    width_m: float = 1.0
    depth_m: float = 0.3
    height_m: float = 3.0
    panel_height_m: float = 1.0
    color_rgb: tuple[float, float, float] = (0.6, 0.6, 0.6)


@dataclass(frozen=True)
class Lighting:
    """``sun_direction`` is the world direction the sunlight travels (pointing down,
    from the sun into the scene), unit length; intensities are pyrender's units."""

    sun_direction: tuple[float, float, float] = (0.3, 0.4, -0.866)
    sun_intensity: float = 4.0
    ambient: float = 0.35
    sky_color_rgb: tuple[float, float, float] = (0.62, 0.72, 0.85)


@dataclass(frozen=True)
class Waypoint:
    """A point of the path (world metres); ``speed_mps`` optional target speed
    there, ``stop_s`` optional dwell time (the vehicle stops at this waypoint)."""

    x_m: float
    y_m: float
    speed_mps: float | None = None
    stop_s: float = 0.0


@dataclass(frozen=True)
class Trajectory:
    """Waypoints joined by a smooth path; ``speed_mps`` the default cruise speed;
    ``start_s`` when the vehicle enters the world (it leaves at the path's end)."""

    waypoints: tuple[Waypoint, ...]
    speed_mps: float = 10.0
    start_s: float = 0.0
    accel_mps2: float = 2.0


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


@dataclass(frozen=True)
class Scenario:
    """A whole scripted scene, validated and resolved (every random choice made
    from ``seed``)."""

    name: str
    seed: int
    fps: float
    duration_s: float
    width: int
    height: int
    camera: Camera
    road: Road
    lighting: Lighting
    occluders: tuple[Occluder, ...]
    vehicles: tuple[VehicleSpec, ...]
    description: str = ""
    source: str = "<memory>"
    resolved: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def n_frames(self) -> int:
        return int(round(self.duration_s * self.fps))
