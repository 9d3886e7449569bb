"""Reading the generator's ``ground_truth.jsonl`` (docs/ground-truth.md) for evaluation.

Only the fields evaluation needs are read: ``id``, ``bbox_visible``,
``bbox_amodal``, ``occlusion``, ``visible_fraction`` and, where present,
``vertices_world``.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..io import iter_frame_objects
from ..track import OCCLUSION_STATES

__all__ = ["EvalError", "GTFrame", "GroundTruth", "read_ground_truth", "GT_NAME"]

GT_NAME = "ground_truth.jsonl"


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
    """

    frame: int
    ids: np.ndarray
    bbox_visible: np.ndarray
    bbox_amodal: np.ndarray
    occlusion: np.ndarray
    visible_fraction: np.ndarray
    vertices_world: np.ndarray

    def scoring_boxes(self) -> np.ndarray:
        """(N, 4) the box each vehicle is matched by: visible box, amodal when totally occluded."""
        return np.where(np.isnan(self.bbox_visible), self.bbox_amodal, self.bbox_visible)


@dataclass(frozen=True)
class GroundTruth:
    path: Path
    frames: tuple[GTFrame, ...]

    def __len__(self) -> int:
        return len(self.frames)


def _box(value, where: str, field: str) -> list[float]:
    if value is None:
        return [np.nan] * 4
    try:
        b = [float(v) for v in value]
    except (TypeError, ValueError):
        raise EvalError(f"{where}: {field!r}: expected [x1, y1, x2, y2] or null, found {value!r}") from None
    if len(b) != 4:
        raise EvalError(f"{where}: {field!r}: expected [x1, y1, x2, y2] or null, found {value!r}")
    return b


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
        ids, vis, amo, occ, frac, verts = [], [], [], [], [], []
        for j, v in enumerate(obj["vehicles"]):
            try:
                ids.append(int(v["id"]))
                vis.append(_box(v["bbox_visible"], where, f"vehicles[{j}].bbox_visible"))
                amo.append(_box(v.get("bbox_amodal"), where, f"vehicles[{j}].bbox_amodal"))
                if v["occlusion"] not in OCCLUSION_STATES:
                    raise EvalError(f"{where}: vehicles[{j}].occlusion: expected one of "
                                    f"{', '.join(OCCLUSION_STATES)}, found {v['occlusion']!r}")
                occ.append(OCCLUSION_STATES.index(v["occlusion"]))
                frac.append(float(v.get("visible_fraction", np.nan)))
                vw = v.get("vertices_world")
                verts.append(np.asarray(vw, dtype=float) if vw is not None else np.full((16, 3), np.nan))
            except KeyError as exc:
                raise EvalError(f"{where}: vehicles[{j}]: missing field {exc.args[0]!r}") from None
            if verts[-1].shape != (16, 3):
                raise EvalError(f"{where}: vehicles[{j}].vertices_world: expected 16×3, found {verts[-1].shape}")
        n = len(ids)
        frames.append(GTFrame(
            frame=obj["frame"], ids=np.array(ids, dtype=np.int64),
            bbox_visible=np.array(vis, dtype=float).reshape(n, 4), bbox_amodal=np.array(amo, dtype=float).reshape(n, 4),
            occlusion=np.array(occ, dtype=np.int64), visible_fraction=np.array(frac, dtype=float),
            vertices_world=np.array(verts, dtype=float).reshape(n, 16, 3)))
    if not frames:
        raise EvalError(f"{path}: no frames")
    return GroundTruth(path, tuple(frames))
