"""The 16-vertex, 12-shape-parameter deformable vehicle model.

The one definition of the model (``../shared/design/vehicle-model.md``), used by the
renderer for ground truth and by the trackers for fitting, kernels and plate
localisation.

Frames
------
Vehicle frame: origin on the ground under the centre of the body box, x forward,
y left, z up, metres.  World frame: z up, road plane z = 0.  A pose ``(x, y, yaw)``
places the vehicle frame on the ground: ``T_world_from_vehicle``.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

__all__ = [
    "SHAPE_PARAMETERS",
    "VEHICLE_TYPES",
    "EDGES",
    "KERNELS",
    "KERNEL_NAMES",
    "GLASS_KERNELS",
    "N_VERTICES",
    "N_KERNELS",
    "ShapeError",
    "VehicleShape",
    "Pose",
    "preset",
    "sample_shape",
    "vertices_vehicle",
    "vertices_world",
    "vertices_world_batch",
    "plate_corners_vehicle",
    "plate_corners_world",
    "face_normals_vehicle",
    "PLATE_WIDTH_M",
    "PLATE_HEIGHT_M",
]

#: The 12 shape parameters, in the order of the literature (metres).
SHAPE_PARAMETERS: tuple[str, ...] = (
    "length",  # L
    "width",  # W1
    "roof_width",  # W2
    "clearance",  # Ta
    "rear_height",  # H1
    "front_height",  # H2
    "belt_height",  # H3
    "roof_height",  # H4
    "windscreen_x",  # X1
    "rear_window_x",  # X2
    "roof_front_x",  # X3
    "roof_rear_x",  # X4
)

N_VERTICES = 16
N_KERNELS = 11

#: The 26 edges of the wireframe, as vertex-index pairs.
EDGES: tuple[tuple[int, int], ...] = (
    (0, 1), (0, 3), (0, 4), (1, 2), (1, 5), (2, 3), (2, 6), (3, 7), (4, 7),
    (4, 8), (5, 6), (5, 9), (6, 10), (7, 11), (8, 9), (8, 11), (8, 12), (9, 10),
    (9, 13), (10, 11), (10, 14), (11, 15), (12, 13), (12, 15), (13, 14), (14, 15),
)

#: The 11 faces = kernels K1..K11, counter-clockwise seen from outside.
KERNELS: tuple[tuple[int, ...], ...] = (
    (0, 4, 7, 3),  # K1 front
    (4, 8, 11, 7),  # K2 bonnet
    (8, 12, 15, 11),  # K3 windscreen
    (12, 13, 14, 15),  # K4 roof
    (9, 10, 14, 13),  # K5 rear window
    (5, 6, 10, 9),  # K6 boot
    (1, 2, 6, 5),  # K7 rear
    (0, 1, 5, 9, 8, 4),  # K8 left side (lower)
    (3, 7, 11, 10, 6, 2),  # K9 right side (lower)
    (8, 9, 13, 12),  # K10 left window
    (10, 11, 15, 14),  # K11 right window
)
KERNEL_NAMES: tuple[str, ...] = (
    "front", "bonnet", "windscreen", "roof", "rear_window", "boot", "rear",
    "left_side", "right_side", "left_window", "right_window",
)
#: Kernel indices (0-based) drawn as glass.
GLASS_KERNELS: tuple[int, ...] = (2, 4, 9, 10)
#: The bottom face, which closes the surface (not a kernel).
BOTTOM_FACE: tuple[int, ...] = (0, 3, 2, 1)

#: European plate size (metres); the plate quad of the model.
PLATE_WIDTH_M = 0.52
PLATE_HEIGHT_M = 0.11
#: Height of the plate's bottom edge above the clearance (metres).
PLATE_LIFT_M = 0.06
#: Plates stand this far proud of their face so they never z-fight it (metres).
PLATE_OFFSET_M = 0.005

_PRESETS: dict[str, tuple[float, ...]] = {
    #            L     W1    W2    Ta    H1    H2    H3    H4    X1     X2     X3    X4
    "sedan": (4.70, 1.80, 1.40, 0.20, 0.75, 0.55, 0.78, 1.25, 0.90, -1.30, 0.30, -0.75),
    "hatchback": (4.10, 1.75, 1.35, 0.18, 0.70, 0.58, 0.78, 1.30, 0.85, -1.95, 0.20, -1.50),
    "suv": (4.70, 1.90, 1.55, 0.30, 0.80, 0.70, 0.90, 1.40, 1.05, -2.25, 0.40, -2.10),
    "minivan": (5.00, 1.95, 1.70, 0.18, 0.80, 0.65, 0.85, 1.55, 1.55, -2.45, 0.85, -2.35),
    "van": (5.90, 2.00, 1.90, 0.30, 0.75, 0.75, 0.85, 2.25, 2.20, -2.95, 1.80, -2.95),
    "pickup": (5.80, 2.00, 1.65, 0.35, 0.85, 0.80, 0.90, 1.50, 1.30, -0.65, 0.75, -0.55),
    # Box body: the design table's H1 = 2.80 folds the boot over the rear face
    # (H1 > H3); here the rear face stops just under the belt and the rear
    # window, 5 cm in, carries the box's back up to the roof.
    "truck": (7.50, 2.45, 2.45, 0.45, 1.05, 0.90, 1.10, 2.90, 3.45, -3.70, 2.60, -3.70),
    "bus": (12.0, 2.55, 2.50, 0.30, 0.75, 0.75, 0.85, 2.70, 5.95, -6.00, 5.90, -5.95),
}
#: The eight vehicle types of the paper's Figure 1(b).
VEHICLE_TYPES: tuple[str, ...] = tuple(_PRESETS)


class ShapeError(ValueError):
    """A shape parameter set violates the model's validity rules."""


@dataclass(frozen=True)
class VehicleShape:
    """The 12 shape parameters (metres), validated on construction.

    Validity (vehicle-model.md): ``L/2 ≥ X1 ≥ X3 > X4 ≥ X2 ≥ −L/2``,
    ``0 < W2 ≤ W1``, ``H1, H2 ≤ H3 < H4``, every length and height > 0,
    clearance ≥ 0.  (The truck keeps these rules: see the preset's note.)
    """

    length: float
    width: float
    roof_width: float
    clearance: float
    rear_height: float
    front_height: float
    belt_height: float
    roof_height: float
    windscreen_x: float
    rear_window_x: float
    roof_front_x: float
    roof_rear_x: float

    def __post_init__(self) -> None:
        for name in SHAPE_PARAMETERS:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise ShapeError(f"shape parameter {name!r}: expected a number (metres), found {value!r}")
            if not math.isfinite(float(value)):
                raise ShapeError(f"shape parameter {name!r}: expected a finite number, found {value!r}")
            object.__setattr__(self, name, float(value))
        for name in ("length", "width", "roof_width", "rear_height", "front_height", "belt_height", "roof_height"):
            if getattr(self, name) <= 0:
                raise ShapeError(f"shape parameter {name!r}: expected > 0, found {getattr(self, name)!r}")
        if self.clearance < 0:
            raise ShapeError(f"shape parameter 'clearance': expected ≥ 0, found {self.clearance!r}")
        half = self.length / 2
        checks = [
            ("windscreen_x", self.windscreen_x <= half, f"≤ length/2 = {half:g}"),
            ("roof_front_x", self.roof_front_x <= self.windscreen_x, f"≤ windscreen_x = {self.windscreen_x:g}"),
            ("roof_rear_x", self.roof_rear_x < self.roof_front_x, f"< roof_front_x = {self.roof_front_x:g}"),
            ("rear_window_x", self.rear_window_x <= self.roof_rear_x, f"≤ roof_rear_x = {self.roof_rear_x:g}"),
            ("rear_window_x", self.rear_window_x >= -half, f"≥ -length/2 = {-half:g}"),
            ("roof_width", self.roof_width <= self.width, f"≤ width = {self.width:g}"),
            ("front_height", self.front_height <= self.belt_height, f"≤ belt_height = {self.belt_height:g}"),
            ("belt_height", self.belt_height < self.roof_height, f"< roof_height = {self.roof_height:g}"),
        ]
        checks.append(("rear_height", self.rear_height <= self.belt_height, f"≤ belt_height = {self.belt_height:g}"))
        for name, ok, expected in checks:
            if not ok:
                raise ShapeError(f"shape parameter {name!r}: expected {expected}, found {getattr(self, name):g}")

    # -- conversions -------------------------------------------------------
    def as_array(self) -> np.ndarray:
        """(12,) float64 in the order of :data:`SHAPE_PARAMETERS`."""
        return np.array([getattr(self, n) for n in SHAPE_PARAMETERS], dtype=np.float64)

    def as_dict(self) -> dict[str, float]:
        """The 12 parameters under their names (metres)."""
        return {n: getattr(self, n) for n in SHAPE_PARAMETERS}

    @classmethod
    def from_array(cls, values: np.ndarray) -> "VehicleShape":
        values = np.asarray(values, dtype=np.float64).reshape(-1)
        if values.shape != (12,):
            raise ShapeError(f"shape array: expected 12 values, found {values.shape[0]}")
        return cls(**dict(zip(SHAPE_PARAMETERS, (float(v) for v in values))))

    @classmethod
    def from_dict(cls, values: Mapping[str, float]) -> "VehicleShape":
        missing = [n for n in SHAPE_PARAMETERS if n not in values]
        if missing:
            raise ShapeError(f"shape: missing parameter(s) {', '.join(missing)}")
        unknown = sorted(set(values) - set(SHAPE_PARAMETERS))
        if unknown:
            raise ShapeError(f"shape: unknown parameter(s) {', '.join(unknown)}; expected {', '.join(SHAPE_PARAMETERS)}")
        return cls(**{n: values[n] for n in SHAPE_PARAMETERS})

    def replace(self, **overrides: float) -> "VehicleShape":
        unknown = sorted(set(overrides) - set(SHAPE_PARAMETERS))
        if unknown:
            raise ShapeError(f"shape: unknown parameter(s) {', '.join(unknown)}; expected {', '.join(SHAPE_PARAMETERS)}")
        return dataclasses.replace(self, **overrides)

    def vertices(self) -> np.ndarray:
        """(16, 3) float64 vertices in the vehicle frame (metres)."""
        return vertices_vehicle(self)


@dataclass(frozen=True)
class Pose:
    """Ground-plane pose: position ``x``, ``y`` (metres, world) and ``yaw``
    (radians, counter-clockwise from the world x axis)."""

    x: float
    y: float
    yaw: float

    def __post_init__(self) -> None:
        for name in ("x", "y", "yaw"):
            value = float(getattr(self, name))
            if not math.isfinite(value):
                raise ValueError(f"pose {name!r}: expected a finite number, found {value!r}")
            object.__setattr__(self, name, value)

    def T_world_from_vehicle(self) -> np.ndarray:
        """(4, 4) rigid transform taking vehicle-frame points to the world."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        T = np.eye(4)
        # R = Rz(yaw); t = (x, y, 0)
        T[:2, :2] = [[c, -s], [s, c]]
        T[0, 3], T[1, 3] = self.x, self.y
        return T

    def as_dict(self) -> dict[str, float]:
        return {"x": self.x, "y": self.y, "yaw": self.yaw}


def preset(vehicle_type: str) -> VehicleShape:
    """The starting shape of a vehicle type (one of :data:`VEHICLE_TYPES`)."""
    if vehicle_type not in _PRESETS:
        raise ShapeError(f"vehicle type: expected one of {', '.join(VEHICLE_TYPES)}, found {vehicle_type!r}")
    return VehicleShape(*_PRESETS[vehicle_type])


def sample_shape(vehicle_type: str, rng: np.random.Generator, spread: float = 0.06,
                 max_tries: int = 1000) -> VehicleShape:
    """Draw a valid random shape around a type's preset.

    Lengths (L, W1, W2) scale together by one factor ``~ N(1, spread)`` and each
    parameter is then perturbed by its own relative noise ``~ N(0, spread/2)``;
    the draw is rejected until it is valid.

    Parameters
    ----------
    vehicle_type : one of :data:`VEHICLE_TYPES`
    rng : the generator every random number comes from
    spread : relative standard deviation of the overall size
    """
    base = preset(vehicle_type)
    p = base.as_array()
    for _ in range(max_tries):
        # s ~ N(1, spread): overall size; e_i ~ N(0, spread/2): each parameter
        s = 1.0 + spread * rng.standard_normal()
        e = 1.0 + 0.5 * spread * rng.standard_normal(12)
        cand = p * s * e
        try:
            return VehicleShape.from_array(cand)
        except ShapeError:
            continue
    raise ShapeError(f"sample_shape({vehicle_type!r}): no valid shape in {max_tries} draws (spread {spread})")


def _vertices_from_params(P: np.ndarray) -> np.ndarray:
    """(..., 12) parameters → (..., 16, 3) vehicle-frame vertices (vectorised)."""
    L, W1, W2, Ta, H1, H2, H3, H4, X1, X2, X3, X4 = np.moveaxis(P, -1, 0)
    hl, hw, hr = L / 2, W1 / 2, W2 / 2
    zb, zr, zf, zbelt, zroof = Ta, Ta + H1, Ta + H2, Ta + H3, Ta + H4
    x = np.stack([hl, -hl, -hl, hl, hl, -hl, -hl, hl, X1, X2, X2, X1, X3, X4, X4, X3], axis=-1)
    y = np.stack([hw, hw, -hw, -hw, hw, hw, -hw, -hw, hw, hw, -hw, -hw, hr, hr, -hr, -hr], axis=-1)
    z = np.stack([zb, zb, zb, zb, zf, zr, zr, zf, zbelt, zbelt, zbelt, zbelt, zroof, zroof, zroof, zroof], axis=-1)
    return np.stack([x, y, z], axis=-1)


def vertices_vehicle(shape: VehicleShape) -> np.ndarray:
    """(16, 3) float64 model vertices in the vehicle frame (metres)."""
    return _vertices_from_params(shape.as_array())


def vertices_world(shape: VehicleShape, pose: Pose) -> np.ndarray:
    """(16, 3) float64 model vertices in the world frame (metres)."""
    return transform_points(pose.T_world_from_vehicle(), vertices_vehicle(shape))


def vertices_world_batch(params: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """Vertices of a population of candidates, for fitting.

    Parameters
    ----------
    params : (N, 12) shape parameters (metres)
    poses : (N, 3) ``x, y, yaw`` (metres, radians)

    Returns
    -------
    (N, 16, 3) float64 world vertices.  No validity check (the caller's prior
    keeps candidates valid).
    """
    V = _vertices_from_params(np.asarray(params, dtype=np.float64))
    poses = np.asarray(poses, dtype=np.float64)
    c, s = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
    # x_w = Rz(yaw) x_v + (x, y, 0)
    xw = c * V[..., 0] - s * V[..., 1] + poses[:, 0:1]
    yw = s * V[..., 0] + c * V[..., 1] + poses[:, 1:2]
    return np.stack([xw, yw, V[..., 2]], axis=-1)


def transform_points(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a (4, 4) transform to (N, 3) points."""
    return points @ T[:3, :3].T + T[:3, 3]


def plate_corners_vehicle(shape: VehicleShape) -> dict[str, np.ndarray]:
    """Front and rear plate corners in the vehicle frame.

    Returns ``{"front": (4, 3), "rear": (4, 3)}``; each quad is ordered
    top-left, top-right, bottom-right, bottom-left as seen when facing the
    plate (the order a texture is mapped in), centred in y, its bottom edge
    ``PLATE_LIFT_M`` above the clearance and standing ``PLATE_OFFSET_M`` proud of
    its face.  The plate is narrowed to fit a small face.
    """
    w = min(PLATE_WIDTH_M, 0.8 * shape.width) / 2
    h = min(PLATE_HEIGHT_M, 0.6 * min(shape.front_height, shape.rear_height))
    z0 = shape.clearance + min(PLATE_LIFT_M, 0.2 * min(shape.front_height, shape.rear_height))
    z1 = z0 + h
    xf = shape.length / 2 + PLATE_OFFSET_M
    xr = -shape.length / 2 - PLATE_OFFSET_M
    # Facing the front plate (looking along -x) its left is the vehicle's -y.
    front = np.array([[xf, -w, z1], [xf, w, z1], [xf, w, z0], [xf, -w, z0]])
    # Facing the rear plate (looking along +x) its left is the vehicle's +y.
    rear = np.array([[xr, w, z1], [xr, -w, z1], [xr, -w, z0], [xr, w, z0]])
    return {"front": front, "rear": rear}


def plate_corners_world(shape: VehicleShape, pose: Pose) -> dict[str, np.ndarray]:
    """Front and rear plate corners in the world frame, ``{"front": (4, 3), "rear": (4, 3)}``."""
    T = pose.T_world_from_vehicle()
    return {k: transform_points(T, v) for k, v in plate_corners_vehicle(shape).items()}


def face_normals_vehicle(shape: VehicleShape) -> np.ndarray:
    """(11, 3) outward unit normals of the kernels K1..K11 in the vehicle frame."""
    V = vertices_vehicle(shape)
    normals = np.zeros((N_KERNELS, 3))
    for k, face in enumerate(KERNELS):
        P = V[list(face)]
        # Newell's method: n = Σ (p_i × p_{i+1}); robust for planar polygons
        n = np.cross(P, np.roll(P, -1, axis=0)).sum(axis=0)
        normals[k] = n / np.linalg.norm(n)
    return normals
