"""Reading the generator's ``ground_truth.jsonl`` (docs/ground-truth.md) for evaluation.

Only the fields evaluation needs are read: ``id``, ``bbox_visible``,
``bbox_amodal``, ``occlusion``, ``visible_fraction`` and, where present,
``vertices_world``, ``type``, ``pose`` and ``shape`` (the last two split eq. 6 into
its pose and shape parts).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from synth.vehicle import VehicleShape

from ..io import iter_frame_objects
from ..track import OCCLUSION_STATES

__all__ = ["EvalError", "GTFrame", "GroundTruth", "read_ground_truth", "GT_NAME"]

GT_NAME = "ground_truth.jsonl"
#: Vehicle ids are 16-bit (the generator's masks are 16-bit PNGs of them).
MAX_VEHICLE_ID = 65535
#: The 12 shape parameters in the model's order (vehicle-model.md).
SHAPE_FIELDS = tuple(VehicleShape.__dataclass_fields__)


class EvalError(ValueError):
    """Evaluation inputs are unusable or inconsistent; the message names the file."""


@dataclass(frozen=True, eq=False)
class GTFrame:
    """The ground truth of one frame, struct of arrays over its N listed vehicles.

    Attributes
    ----------
    frame : 0-based frame index
    ids : (N,) int64 vehicle ids (≥ 1)
    bbox_visible : (N, 4) float64 px, NaN rows where no pixel is visible
    bbox_amodal : (N, 4) float64 px, NaN rows where absent
    occlusion : (N,) int64 index into :data:`~tracker.track.OCCLUSION_STATES`
    visible_fraction : (N,) float64
    vertices_world : (N, 16, 3) float64 metres, NaN where absent
    types : (N,) the vehicle types (str, "" where absent)
    poses : (N, 3) x_m, y_m, yaw_rad, NaN rows where absent (None: not read)
    shapes : (N, 12) the shape parameters, NaN rows where absent (None: not read)
    """

    frame: int
    ids: np.ndarray
    bbox_visible: np.ndarray
    bbox_amodal: np.ndarray
    occlusion: np.ndarray
    visible_fraction: np.ndarray
    vertices_world: np.ndarray
    types: tuple[str, ...] = ()
    poses: np.ndarray | None = None
    shapes: np.ndarray | None = None

    def scoring_boxes(self) -> np.ndarray:
        """(N, 4) the box each vehicle is matched by: visible box, amodal when totally occluded."""
        return np.where(np.isnan(self.bbox_visible), self.bbox_amodal, self.bbox_visible)


@dataclass(frozen=True)
class GroundTruth:
    path: Path
    frames: tuple[GTFrame, ...]

    def __len__(self) -> int:
        return len(self.frames)


def _shown(value) -> str:
    text = repr(value) if not isinstance(value, (list, dict, str)) or len(value) <= 20 else \
        f"{type(value).__name__} of {len(value)} entries"
    return text if len(text) <= 60 else text[:57] + "..."


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _box(value, where: str, field: str) -> list[float]:
    if value is None:
        return [np.nan] * 4
    if not isinstance(value, list) or len(value) != 4 or not all(_is_number(v) for v in value):
        raise EvalError(f"{where}: {field}: expected [x1, y1, x2, y2] (numbers) or null, found {_shown(value)}")
    b = [float(v) for v in value]  # JSON numbers here are finite: NaN/Infinity are refused when the line is read
    if not (b[2] >= b[0] and b[3] >= b[1]):
        raise EvalError(f"{where}: {field}: expected x2 ≥ x1 and y2 ≥ y1, found {_shown(value)}")
    return b


def _vertices(value, where: str, field: str) -> np.ndarray:
    if value is None:
        return np.full((16, 3), np.nan)
    ok = isinstance(value, list) and len(value) == 16 and all(
        isinstance(row, list) and len(row) == 3 and all(_is_number(c) for c in row) for row in value)
    if not ok:
        raise EvalError(f"{where}: {field}: expected 16 [x, y, z] rows of numbers (metres) or null, "
                        f"found {_shown(value)}")
    return np.array(value, dtype=float)


def _pose(value, where: str, field: str) -> list[float]:
    if value is None:
        return [np.nan] * 3
    if not isinstance(value, dict) or not all(_is_number(value.get(k)) for k in ("x", "y", "yaw")):
        raise EvalError(f"{where}: {field}: expected {{x, y, yaw}} (numbers: metres, radians) or absent, "
                        f"found {_shown(value)}")
    return [float(value["x"]), float(value["y"]), float(value["yaw"])]


def _shape(value, where: str, field: str) -> list[float]:
    if value is None:
        return [np.nan] * len(SHAPE_FIELDS)
    if not isinstance(value, dict) or not all(_is_number(value.get(k)) for k in SHAPE_FIELDS):
        missing = [k for k in SHAPE_FIELDS if not (isinstance(value, dict) and _is_number(value.get(k)))]
        raise EvalError(f"{where}: {field}: expected the 12 shape parameters as numbers (metres) or absent, "
                        f"found {_shown(value)} (missing or not numbers: {', '.join(missing[:4])})")
    return [float(value[k]) for k in SHAPE_FIELDS]


def _vehicle(v, where: str, j: int) -> tuple:
    """One vehicle of a frame: (id, bbox_visible, bbox_amodal, occlusion index, visible_fraction, vertices,
    type, pose, shape)."""
    path = f"vehicles[{j}]"
    if not isinstance(v, dict):
        raise EvalError(f"{where}: {path}: expected an object with id, bbox_visible, occlusion, found {_shown(v)}")
    for key in ("id", "bbox_visible", "occlusion"):
        if key not in v:
            raise EvalError(f"{where}: {path}: missing field {key!r}")
    vid = v["id"]
    if isinstance(vid, bool) or not isinstance(vid, int) or not 1 <= vid <= MAX_VEHICLE_ID:
        raise EvalError(f"{where}: {path}.id: expected a whole number in [1, {MAX_VEHICLE_ID}], found {_shown(vid)}")
    occ = v["occlusion"]
    if not isinstance(occ, str) or occ not in OCCLUSION_STATES:
        raise EvalError(f"{where}: {path}.occlusion: expected one of {', '.join(OCCLUSION_STATES)}, found {_shown(occ)}")
    frac = v.get("visible_fraction")
    if frac is not None and not (_is_number(frac) and 0.0 <= frac <= 1.0):
        raise EvalError(f"{where}: {path}.visible_fraction: expected a number in [0, 1] or null, found {_shown(frac)}")
    return (vid, _box(v["bbox_visible"], where, f"{path}.bbox_visible"),
            _box(v.get("bbox_amodal"), where, f"{path}.bbox_amodal"), OCCLUSION_STATES.index(occ),
            np.nan if frac is None else float(frac), _vertices(v.get("vertices_world"), where, f"{path}.vertices_world"),
            v["type"] if isinstance(v.get("type"), str) else "", _pose(v.get("pose"), where, f"{path}.pose"),
            _shape(v.get("shape"), where, f"{path}.shape"))


def read_ground_truth(path: str | os.PathLike[str]) -> GroundTruth:
    """Read ``ground_truth.jsonl`` (or the run directory holding it).

    Raises :class:`EvalError` naming the file and line for a missing file,
    invalid JSON, non-consecutive frames or a missing field.
    """
    path = Path(path)
    if path.is_dir():
        path = path / GT_NAME
    frames: list[GTFrame] = []
    hint = f" (evaluation needs the generator's {GT_NAME})"
    for where, _, obj in iter_frame_objects(path, "vehicles", EvalError, missing_hint=hint):
        rows = [_vehicle(v, where, j) for j, v in enumerate(obj["vehicles"])]
        ids, vis, amo, occ, frac, verts, types, poses, shapes = (list(c) for c in zip(*rows)) if rows else ([],) * 9
        if len(set(ids)) != len(ids):
            raise EvalError(f"{where}: a vehicle id occurs twice in frame {obj['frame']}: {sorted(ids)[:20]}")
        n = len(ids)
        frames.append(GTFrame(
            frame=obj["frame"], ids=np.array(ids, dtype=np.int64),
            bbox_visible=np.array(vis, dtype=float).reshape(n, 4), bbox_amodal=np.array(amo, dtype=float).reshape(n, 4),
            occlusion=np.array(occ, dtype=np.int64), visible_fraction=np.array(frac, dtype=float),
            vertices_world=np.array(verts, dtype=float).reshape(n, 16, 3), types=tuple(types),
            poses=np.array(poses, dtype=float).reshape(n, 3),
            shapes=np.array(shapes, dtype=float).reshape(n, len(SHAPE_FIELDS))))
    if not frames:
        raise EvalError(f"{path}: no frames")
    return GroundTruth(path, tuple(frames))
