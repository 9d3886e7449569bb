"""The interface every tracking method implements, and parameter parsing.

A method is constructed once per sequence from the calibrated camera, the
frame rate and a frozen ``Params`` dataclass, and is then fed every frame in
order through :meth:`Method.update`.  A method that can track given detections
(``tracker run --detections DETS_DIR``, made by ``tracker detect``) sets
``accepts_detections`` and takes them as ``update(frame_bgr, detections)``; one
that tracks only given detections also sets ``needs_detections``.  3-D methods (kcmk3d, pf3d, plates,
features) plug in behind the same interface: :class:`~tracker.track.Track`
carries pose, shape, vertices and an occlusion class.
"""
from __future__ import annotations

import abc
import dataclasses
import math
import typing
from typing import Any, ClassVar, Mapping

import numpy as np

from synth.camera import Camera

from ..track import Track

if typing.TYPE_CHECKING:
    from ..detections import FrameDetections

__all__ = ["Method", "ParamError", "checked_fps_and_params", "parse_params", "params_as_dict"]


class ParamError(ValueError):
    """A method parameter is unknown or has a bad value; the message names it."""



def checked_fps_and_params(name: str, fps: Any, params: Any, Params: type) -> tuple[float, Any]:
    """A method's or detector's construction arguments, checked the same way: ``fps`` a
    positive number, ``params`` an instance of its ``Params`` (None: the defaults)."""
    if not (isinstance(fps, (int, float)) and fps > 0):
        raise ParamError(f"{name}: 'fps': expected a positive frame rate, found {fps!r}")
    if params is None:
        params = Params()
    if not isinstance(params, Params):
        raise ParamError(f"{name}: 'params': expected {Params.__name__}, found {type(params).__name__}")
    return float(fps), params


class Method(abc.ABC):
    """Base class of the tracking methods.

    Subclasses set the class attributes ``name`` (the registry key),
    ``summary`` (one line for ``tracker methods``), ``outputs_3d`` and
    ``Params`` (a frozen dataclass whose defaults are the method's defaults);
    ``accepts_detections`` (it can track given detections) and
    ``needs_detections`` (it tracks nothing else: it has no detector of its own).
    """

    name: ClassVar[str]
    summary: ClassVar[str]
    Params: ClassVar[type]
    outputs_3d: ClassVar[bool] = False
    outputs_occlusion: ClassVar[bool] = False
    accepts_detections: ClassVar[bool] = False
    needs_detections: ClassVar[bool] = False

    def provenance(self) -> dict[str, Any]:
        """What run.json records of the code behind the method beyond its parameters (an
        adapter: the wrapped library and its version); empty for the built-in methods."""
        return {}

    def __init__(self, camera: Camera, fps: float, params: Any = None):
        self.fps, self.params = checked_fps_and_params(self.name, fps, params, self.Params)
        self.camera = camera
        self.dt = 1.0 / self.fps

    @abc.abstractmethod
    def update(self, frame_bgr: np.ndarray, detections: "FrameDetections | None" = None) -> list[Track]:
        """Advance the tracker by one frame.

        Contract: call once for every frame of the video, in order, starting at
        frame 0, even when nothing moves (the background model and the motion
        model advance with each call); ``frame_bgr`` is ``(height, width, 3)
        uint8`` matching the camera.  ``detections``: this frame's given
        detections (:class:`tracker.detections.FrameDetections`), passed only
        to a method with ``accepts_detections``, for every frame or for none —
        then the method tracks them instead of running its own detector; None:
        the method detects by itself (a ``needs_detections`` method is never
        called without them).  Returns the confirmed tracks of *this*
        frame (possibly empty), ids unique within the frame and stable over a
        track's life.  Tentative tracks are never returned.
        """

    def take_reid_records(self) -> tuple[dict[str, Any], ...]:
        """The ``reid`` records (docs/tracks-format.md) of the frame just updated, once each;
        () for a method that does not re-identify."""
        return ()


def params_as_dict(params: Any) -> dict[str, Any]:
    """A parameters dataclass as nested plain data (for run.json)."""
    return dataclasses.asdict(params)


def _convert(value: Any, annotation: Any, where: str) -> Any:
    if not isinstance(value, str):
        return value
    if annotation in (bool, "bool"):
        low = value.strip().lower()
        if low in ("1", "true", "yes", "on"):
            return True
        if low in ("0", "false", "no", "off"):
            return False
        raise ParamError(f"{where}: expected true or false, found {value!r}")
    for kind in (int, float):
        if annotation in (kind, kind.__name__):
            try:
                out = kind(value)
            except ValueError:
                raise ParamError(f"{where}: expected a {kind.__name__}, found {value[:60]!r}") from None
            # the values reach OpenCV as C ints and doubles: finite, and ints within 32 bits
            if kind is float and not math.isfinite(out) or kind is int and not -2 ** 31 < out < 2 ** 31:
                bound = "a finite float" if kind is float else "an int in (−2^31, 2^31)"
                raise ParamError(f"{where}: expected {bound}, found {value[:60]!r}")
            return out
    return value


def parse_params(cls: type, overrides: Mapping[str, Any], method: str = "method") -> Any:
    """Build ``cls`` (a frozen, possibly nested dataclass) from defaults plus
    ``overrides`` given as ``{"field": value}`` or ``{"sub.field": value}``;
    string values are converted to the field's type."""
    nested: dict[str, dict[str, Any]] = {}
    flat: dict[str, Any] = {}
    fields = {f.name: f for f in dataclasses.fields(cls)}
    hints = typing.get_type_hints(cls)
    for key, value in overrides.items():
        head, _, rest = key.partition(".")
        if head not in fields:
            raise ParamError(f"{method}: unknown parameter {key!r}; known: {', '.join(sorted(_all_keys(cls)))}")
        if rest:
            if not dataclasses.is_dataclass(hints[head]):
                raise ParamError(f"{method}: parameter {head!r} has no field {rest!r}")
            nested.setdefault(head, {})[rest] = value
        else:
            if dataclasses.is_dataclass(hints[head]):
                raise ParamError(f"{method}: parameter {key!r} is a group; set its fields as {key}.NAME=VALUE")
            flat[head] = _convert(value, hints[head], f"{method}: parameter {key!r}")
    for head, sub in nested.items():
        flat[head] = parse_params(hints[head], sub, f"{method}: {head}")
    try:
        return cls(**flat)
    except (TypeError, ValueError) as exc:
        raise ParamError(f"{method}: {exc}") from None


def _all_keys(cls: type, prefix: str = "") -> list[str]:
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        if dataclasses.is_dataclass(hints[f.name]):
            out += _all_keys(hints[f.name], f"{prefix}{f.name}.")
        else:
            out.append(prefix + f.name)
    return out
