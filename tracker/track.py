"""The common currency of every method: one :class:`Track` per confirmed vehicle per frame.

A 2-D method fills ``id`` and ``bbox`` (and, when it knows it, the ground-contact
point); a 3-D method adds ``pose``, ``shape`` and ``vertices_world``; a method
that classifies occlusion adds ``occlusion``.  docs/tracks-format.md is the
file form of this value.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from synth.vehicle import SHAPE_PARAMETERS, VEHICLE_TYPES, Pose, VehicleShape

__all__ = ["Track", "OCCLUSION_STATES", "TrackFormatError", "claims_visible_box"]

#: The occlusion classes of the ground truth and of Lee 2013 §3.2, in order.
OCCLUSION_STATES: tuple[str, ...] = ("normal", "partial", "total")


class TrackFormatError(ValueError):
    """A track (or its JSON form) is malformed; the message names the field."""


#: The largest track id (ids are written as int64).
MAX_TRACK_ID = 2 ** 63 - 1


def _shown(value: Any, limit: int = 60) -> str:
    """A value for a message, cut to ``limit`` characters (never the whole of a huge one)."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 200:
        return "a whole number of more than 60 digits"
    if isinstance(value, (list, tuple, dict, str)) and len(value) > limit:
        value = value[:limit] if not isinstance(value, dict) else dict(list(value.items())[:8])
        text = repr(value)
        return (text[:limit] + " ...") if len(text) > limit else text + " ..."
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + " ..."


def _finite_tuple(name: str, value: Any, n: int) -> tuple[float, ...]:
    try:
        items = None if isinstance(value, (str, bytes, dict)) else list(value)
    except TypeError:
        items = None
    if items is None or len(items) != n or any(isinstance(v, (bool, str, bytes)) for v in items):
        raise TrackFormatError(f"track {name!r}: expected {n} numbers, found {_shown(value)}")
    try:
        out = tuple(float(v) for v in items)
    except (TypeError, ValueError, OverflowError):
        raise TrackFormatError(f"track {name!r}: expected {n} numbers, found {_shown(value)}") from None
    if not all(math.isfinite(v) for v in out):
        raise TrackFormatError(f"track {name!r}: expected {n} finite numbers, found {_shown(value)}")
    return out


@dataclass(frozen=True, eq=False)
class Track:
    """One confirmed track in one frame.

    Attributes
    ----------
    id : int ≥ 1, stable over the track's life; unique within a frame
    bbox : (x1, y1, x2, y2) float pixels, OpenCV pixel centres, x2 > x1, y2 > y1
    score : confidence in [0, 1] (1 where a method has none)
    ground_xy_m : (x, y) world metres of the ground-contact point a 2-D method
        tracks (the back-projected bottom centre of the vehicle's blob), or None
    velocity_mps : (vx, vy) world metres per second, or None
    pose : ground-plane pose of the 16-vertex model's origin (3-D methods)
    shape : the 12 named shape parameters (3-D methods)
    vertices_world : (16, 3) float64 metres (3-D methods)
    occlusion : one of :data:`OCCLUSION_STATES` where the method classifies it
    type : the vehicle type (one of :data:`synth.vehicle.VEHICLE_TYPES`, the nearest
        preset) where the method estimates it (3-D methods)
    """

    id: int
    bbox: tuple[float, float, float, float]
    score: float = 1.0
    ground_xy_m: tuple[float, float] | None = None
    velocity_mps: tuple[float, float] | None = None
    pose: Pose | None = None
    shape: VehicleShape | None = None
    vertices_world: np.ndarray | None = None
    occlusion: str | None = None
    type: str | None = None

    def __post_init__(self) -> None:
        if isinstance(self.id, bool) or not isinstance(self.id, (int, np.integer)) or not 1 <= self.id <= MAX_TRACK_ID:
            raise TrackFormatError(f"track 'id': expected a whole number in [1, 2^63 − 1], found {_shown(self.id)}")
        object.__setattr__(self, "id", int(self.id))
        bbox = _finite_tuple("bbox", self.bbox, 4)
        if not (bbox[2] > bbox[0] and bbox[3] > bbox[1]):
            raise TrackFormatError(f"track {self.id} 'bbox': expected x2 > x1 and y2 > y1, found {list(bbox)}")
        object.__setattr__(self, "bbox", bbox)
        score = self.score
        if isinstance(score, bool) or not isinstance(score, (int, float, np.integer, np.floating)) \
                or not 0.0 <= float(score) <= 1.0:
            raise TrackFormatError(f"track {self.id} 'score': expected a number in [0, 1], found {_shown(score)}")
        object.__setattr__(self, "score", float(score))
        for name in ("ground_xy_m", "velocity_mps"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, _finite_tuple(name, v, 2))
        if self.vertices_world is not None:
            try:
                V = np.asarray(self.vertices_world, dtype=np.float64)
            except (TypeError, ValueError, OverflowError):
                raise TrackFormatError(f"track {self.id} 'vertices_world': expected (16, 3) finite metres, found "
                                       f"{_shown(self.vertices_world)}") from None
            if V.shape != (16, 3) or not np.all(np.isfinite(V)):
                raise TrackFormatError(f"track {self.id} 'vertices_world': expected (16, 3) finite metres, found shape {V.shape}")
            V.setflags(write=False)
            object.__setattr__(self, "vertices_world", V)
        if self.occlusion is not None and not (isinstance(self.occlusion, str) and self.occlusion in OCCLUSION_STATES):
            raise TrackFormatError(f"track {self.id} 'occlusion': expected one of {', '.join(OCCLUSION_STATES)}, "
                                   f"found {_shown(self.occlusion)}")
        if self.type is not None and not (isinstance(self.type, str) and self.type in VEHICLE_TYPES):
            raise TrackFormatError(f"track {self.id} 'type': expected one of {', '.join(VEHICLE_TYPES)}, "
                                   f"found {_shown(self.type)}")

    # -- JSON -----------------------------------------------------------------
    def to_json_dict(self) -> dict[str, Any]:
        """The JSON object of docs/tracks-format.md (absent fields left out)."""
        out: dict[str, Any] = {"id": self.id, "bbox": [round(v, 3) for v in self.bbox], "score": round(self.score, 4)}
        if self.ground_xy_m is not None:
            out["ground_xy_m"] = [round(v, 4) for v in self.ground_xy_m]
        if self.velocity_mps is not None:
            out["velocity_mps"] = [round(v, 4) for v in self.velocity_mps]
        if self.pose is not None:
            out["pose"] = self.pose.as_dict()
        if self.shape is not None:
            out["shape"] = self.shape.as_dict()
        if self.vertices_world is not None:
            out["vertices_world"] = np.round(self.vertices_world, 4).tolist()
        if self.occlusion is not None:
            out["occlusion"] = self.occlusion
        if self.type is not None:
            out["type"] = self.type
        return out

    @classmethod
    def from_json_dict(cls, data: Mapping[str, Any]) -> "Track":
        """Inverse of :meth:`to_json_dict`; raises :class:`TrackFormatError` naming the field."""
        if not isinstance(data, Mapping):
            raise TrackFormatError(f"track: expected a JSON object, found {type(data).__name__}")
        for key in ("id", "bbox"):
            if key not in data:
                raise TrackFormatError(f"track: missing field {key!r}")
        pose = shape = None
        try:
            if data.get("pose") is not None:
                p = data["pose"]
                pose = Pose(float(p["x"]), float(p["y"]), float(p["yaw"]))
            if data.get("shape") is not None:
                unknown = set(data["shape"]) - set(SHAPE_PARAMETERS)
                if unknown:
                    raise TrackFormatError(f"track 'shape': unknown parameter(s) {sorted(unknown)}")
                shape = VehicleShape.from_dict(data["shape"])
        except (KeyError, TypeError, ValueError, OverflowError) as exc:
            if isinstance(exc, TrackFormatError):
                raise
            raise TrackFormatError(f"track {_shown(data.get('id'))} 'pose'/'shape': {str(exc)[:200]}") from None
        return cls(id=data["id"], bbox=data["bbox"], score=data.get("score", 1.0),
                   ground_xy_m=data.get("ground_xy_m"), velocity_mps=data.get("velocity_mps"),
                   pose=pose, shape=shape, vertices_world=data.get("vertices_world"),
                   occlusion=data.get("occlusion"), type=data.get("type"))


def claims_visible_box(track: Track) -> bool:
    """Whether a track's box is a claim that the vehicle shows there: every track but one whose method
    says the vehicle is totally hidden (``occlusion == "total"``: its box is where the method predicts
    the hidden vehicle).  The box metrics and tracks.txt take these only (docs/evaluation.md)."""
    return track.occlusion != "total"
