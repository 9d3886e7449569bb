"""The registry of detectors: name → :class:`~tracker.detectors.base.Detector` subclass.

Built in: ``mog2`` (the default; the background-subtraction blob detector the
methods use) and ``oracle`` (an evaluation tool: degraded ground-truth boxes).
Other packages add detectors through the entry-point group
``traffic_synth.detectors`` (docs/extending.md).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from synth.camera import Camera

from ..methods.base import ParamError, parse_params
from ..plugins import DETECTORS_GROUP, PluginError, Registry
from .base import Detector

__all__ = ["Detector", "ParamError", "PluginError", "register", "detector_names", "get_detector", "create_detector",
           "DEFAULT_DETECTOR", "REGISTRY"]

#: The detector ``tracker detect`` uses without ``--detector``.
DEFAULT_DETECTOR = "mog2"

REGISTRY: Registry = Registry("detector", Detector, DETECTORS_GROUP, ParamError)
register = REGISTRY.register


def detector_names() -> list[str]:
    """Names of the built-in detectors in registration order, then those of installed plugins."""
    return REGISTRY.names()


def get_detector(name: str) -> type[Detector]:
    return REGISTRY.get(name)


def create_detector(name: str, camera: Camera, fps: float, overrides: Mapping[str, Any] | None = None,
                    run_dir: str | Path | None = None) -> Detector:
    """Instantiate detector ``name`` with its default parameters plus ``overrides``
    (``{"field": value}``; strings are converted)."""
    cls = get_detector(name)
    params = parse_params(cls.Params, overrides or {}, name)
    return cls(camera, fps, params, run_dir)


from . import mog2 as _mog2  # noqa: E402,F401  (registers mog2)
from . import oracle as _oracle  # noqa: E402,F401  (registers oracle)
