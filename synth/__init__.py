"""Synthetic traffic scenes with exact 3-D ground truth.

The pure core (importable without OpenGL): :mod:`synth.vehicle`,
:mod:`synth.camera`, :mod:`synth.scenario`, :mod:`synth.motion`,
:mod:`synth.world`, :mod:`synth.groundtruth`.  Rendering goes through the
:class:`synth.renderer.Renderer` protocol; its OpenGL implementation,
:mod:`synth.gl`, is the only package that imports pyrender or OpenGL.
"""
__version__ = "0.1.0"

# The re-exports load on first use (PEP 562): ``import synth.cli`` must reach its
# signal handlers (synth.interrupts) before numpy loads.
_EXPORTS = {"Camera": "camera", "CameraError": "camera", "EDGES": "vehicle", "KERNELS": "vehicle",
            "SHAPE_PARAMETERS": "vehicle", "VEHICLE_TYPES": "vehicle", "Pose": "vehicle", "ShapeError": "vehicle",
            "VehicleShape": "vehicle", "preset": "vehicle", "sample_shape": "vehicle", "vertices_world": "vehicle"}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str):
    if name in _EXPORTS:
        import importlib

        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
