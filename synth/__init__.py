"""Synthetic traffic scenes with exact 3-D ground truth.

The pure core (importable without OpenGL): :mod:`synth.vehicle`,
:mod:`synth.camera`, :mod:`synth.scenario`, :mod:`synth.motion`,
:mod:`synth.world`, :mod:`synth.groundtruth`.  Rendering lives in
:mod:`synth.render` alone.
"""
__version__ = "0.1.0"

from .camera import Camera, CameraError
from .vehicle import (EDGES, KERNELS, SHAPE_PARAMETERS, VEHICLE_TYPES, Pose, ShapeError, VehicleShape, preset,
                      sample_shape, vertices_world)

__all__ = ["__version__", "Camera", "CameraError", "EDGES", "KERNELS", "SHAPE_PARAMETERS", "VEHICLE_TYPES", "Pose",
           "ShapeError", "VehicleShape", "preset", "sample_shape", "vertices_world"]
