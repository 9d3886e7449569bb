"""Meshes and textures: vehicle bodies with glass, wheels and licence plates;
road with lane markings; static occluders.  Pure trimesh/numpy/cv2, no GL.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np
import trimesh


class PartCode(IntEnum):
    """What a rendered pixel belongs to.  1..11 are the model's kernels K1..K11."""

    NONE = 0
    # 1..11: kernel faces K1..K11 (see synth.vehicle.KERNELS)
    PLATE_FRONT = 12
    PLATE_REAR = 13
    WHEEL = 14
    BOTTOM = 15
    ROAD = 20
    MARKING = 21
    OCCLUDER = 30


@dataclass(frozen=True)
class Material:
    """Surface appearance.  ``base_color_rgba`` in 0..1; ``texture`` an (H, W, 3)
    uint8 RGB image mapped through the mesh's UVs (then base colour is white)."""

    base_color_rgba: tuple[float, float, float, float] = (0.8, 0.8, 0.8, 1.0)
    metallic: float = 0.0
    roughness: float = 0.8
    texture: np.ndarray | None = None
    double_sided: bool = False


@dataclass(frozen=True)
class Part:
    """One drawable piece: a mesh in its owner's local frame (vehicle frame for a
    vehicle's parts, world frame for static parts), its material and part code."""

    name: str
    mesh: trimesh.Trimesh
    material: Material
    code: int
