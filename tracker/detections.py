"""Detections apart from tracking: the per-frame boxes a detector hands a tracker,
and their files (``tracker detect`` output, docs/tracks-format.md "Detections").

A detections directory holds ``detections.jsonl`` (one object per video frame,
boxes in the project's pixel convention), ``det.txt`` (MOTChallenge detections),
``detect.json`` (detector, parameters, whether it read the ground truth) and
``manifest.json``.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .boxes import foot_of_box, index_box_from_px
from .io import InputError, iter_frame_objects
from .mot import mot_box_rows

__all__ = ["FrameDetections", "DetectionsRun", "write_detections", "read_detections", "boxes_to_blobs",
           "DETECTIONS_JSONL", "DETECTIONS_MOT", "DETECT_JSON"]

DETECTIONS_JSONL = "detections.jsonl"
DETECTIONS_MOT = "det.txt"
DETECT_JSON = "detect.json"


@dataclass(frozen=True, eq=False)
class FrameDetections:
    """The detections of one frame, struct of arrays over N boxes.

    Attributes
    ----------
    frame : 0-based video frame (= the ground truth's ``frame``)
    bbox_px : (N, 4) float64 ``x1, y1, x2, y2`` in OpenCV pixel coordinates (pixel i
        spans [i − ½, i + ½]; ``x2, y2`` the far edges, as the ground truth's boxes)
    score : (N,) float64 confidence in [0, 1] (1 where the detector has none)
    gt_ids : for oracle detections only: per box the tuple of ground-truth vehicle ids
        it was made from (two or more: a merge; none: a false positive); None otherwise
    fragment : for oracle detections only: (N,) bool, the box is one half of a split vehicle
    """

    frame: int
    bbox_px: np.ndarray
    score: np.ndarray
    gt_ids: tuple[tuple[int, ...], ...] | None = None
    fragment: np.ndarray | None = None

    def __post_init__(self) -> None:
        if isinstance(self.frame, bool) or not isinstance(self.frame, (int, np.integer)) or self.frame < 0:
            raise ValueError(f"detections 'frame': expected a whole number ≥ 0, found {self.frame!r}")
        b = np.asarray(self.bbox_px, dtype=np.float64).reshape(-1, 4)
        if not np.all(np.isfinite(b)) or np.any(b[:, 2] <= b[:, 0]) or np.any(b[:, 3] <= b[:, 1]):
            raise ValueError(f"detections of frame {self.frame} 'bbox_px': expected finite boxes with x2 > x1 and "
                             f"y2 > y1, found {b.tolist()}")
        s = np.asarray(self.score, dtype=np.float64).reshape(-1)
        if s.shape != (len(b),) or not np.all((s >= 0) & (s <= 1)):
            raise ValueError(f"detections of frame {self.frame} 'score': expected {len(b)} numbers in [0, 1], "
                             f"found {s.tolist()}")
        if self.gt_ids is not None and len(self.gt_ids) != len(b):
            raise ValueError(f"detections of frame {self.frame} 'gt_ids': expected {len(b)} entries, "
                             f"found {len(self.gt_ids)}")
        if self.fragment is not None:
            f = np.asarray(self.fragment, dtype=bool).reshape(-1)
            if f.shape != (len(b),):
                raise ValueError(f"detections of frame {self.frame} 'fragment': expected {len(b)} flags")
            f.setflags(write=False)
            object.__setattr__(self, "fragment", f)
        b.setflags(write=False)
        s.setflags(write=False)
        object.__setattr__(self, "frame", int(self.frame))
        object.__setattr__(self, "bbox_px", b)
        object.__setattr__(self, "score", s)

    def __len__(self) -> int:
        return int(self.bbox_px.shape[0])

    def to_json_dict(self) -> dict[str, Any]:
        dets = []
        for i in range(len(self)):
            d: dict[str, Any] = {"bbox": [round(float(v), 3) for v in self.bbox_px[i]],
                                 "score": round(float(self.score[i]), 4)}
            if self.gt_ids is not None:
                d["gt_ids"] = list(self.gt_ids[i])
            if self.fragment is not None:
                d["fragment"] = bool(self.fragment[i])
            dets.append(d)
        return {"frame": self.frame, "detections": dets}


@dataclass(frozen=True)
class DetectionsRun:
    """A detections directory read back: every frame's detections and ``detect.json``."""

    path: Path
    frames: tuple[FrameDetections, ...]
    info: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.frames)

    @property
    def uses_ground_truth(self) -> bool:
        return bool(self.info.get("uses_ground_truth", False))

    def summary(self) -> dict[str, Any]:
        """What run.json and metrics.json record of the detections a method tracked."""
        return {"dir": str(self.path), "detector": self.info.get("detector"),
                "uses_ground_truth": self.uses_ground_truth, "parameters": self.info.get("parameters")}


def write_detections(out_dir: Path, frames: Sequence[FrameDetections], info: dict[str, Any]) -> None:
    """Write detections.jsonl, det.txt (MOTChallenge) and detect.json into ``out_dir``
    (the partial directory of a :class:`synth.outputs.OutputDir`)."""
    out_dir = Path(out_dir)
    with open(out_dir / DETECTIONS_JSONL, "w") as fj, open(out_dir / DETECTIONS_MOT, "w") as fm:
        for fd in frames:
            fj.write(json.dumps(fd.to_json_dict(), separators=(",", ":")) + "\n")
            # MOTChallenge det.txt: frame (1-based), -1, bb_left, bb_top, bb_width, bb_height, conf, -1, -1, -1
            for row in mot_box_rows(fd.frame, [-1] * len(fd), fd.bbox_px, fd.score):
                fm.write(row + "\n")
    (out_dir / DETECT_JSON).write_text(json.dumps(info, indent=2) + "\n")


def _number(value: Any, where: str, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"{where}: {name}: expected a finite number, found {value!r}")
    return float(value)


def read_detections(path: str | os.PathLike[str]) -> DetectionsRun:
    """Read a detections directory (or its ``detections.jsonl``).

    Frames must run consecutively from 0; every detection needs a ``bbox``
    ``[x1, y1, x2, y2]`` with x2 > x1, y2 > y1, and a ``score`` in [0, 1] where
    given (default 1).  Unknown fields are ignored.  Any violation raises
    :class:`InputError` naming the file, line and field.
    """
    path = Path(path)
    directory = path if path.is_dir() else path.parent
    jsonl = path / DETECTIONS_JSONL if path.is_dir() else path
    hint = f" (expected a detections directory written by `tracker detect`, holding {DETECTIONS_JSONL})"
    frames: list[FrameDetections] = []
    for where, k, obj in iter_frame_objects(jsonl, "detections", InputError, missing_hint=hint):
        boxes, scores = [], []
        for j, d in enumerate(obj["detections"]):
            name = f"detections[{j}]"
            if not isinstance(d, dict) or "bbox" not in d:
                raise InputError(f"{where}: {name}: expected an object with 'bbox'")
            b = d["bbox"]
            if not isinstance(b, list) or len(b) != 4:
                raise InputError(f"{where}: {name}.bbox: expected [x1, y1, x2, y2], found {b!r}")
            b = [_number(v, where, f"{name}.bbox") for v in b]
            if not (b[2] > b[0] and b[3] > b[1]):
                raise InputError(f"{where}: {name}.bbox: expected x2 > x1 and y2 > y1, found {b}")
            s = _number(d.get("score", 1.0), where, f"{name}.score")
            if not 0 <= s <= 1:
                raise InputError(f"{where}: {name}.score: expected a number in [0, 1], found {s!r}")
            boxes.append(b)
            scores.append(s)
        frames.append(FrameDetections(k, np.array(boxes, dtype=np.float64).reshape(-1, 4), np.array(scores)))
    if not frames:
        raise InputError(f"{jsonl}: no frames")
    info: dict[str, Any] = {}
    meta = directory / DETECT_JSON
    if meta.is_file():
        try:
            info = json.loads(meta.read_text())
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise InputError(f"{meta}: not valid JSON ({exc})") from None
        if not isinstance(info, dict):
            raise InputError(f"{meta}: expected a JSON object")
    return DetectionsRun(directory, tuple(frames), info)


def boxes_to_blobs(dets: FrameDetections, camera, ground) -> "Any":
    """Given detections as the blobs (:class:`tracker.detect.Detections`) the built-in
    methods consume: boxes in pixel-index form (pixel i spans [i, i + 1): b_index = b_px + ½,
    clipped to the image), each box's pixels as its blob (a full-resolution label image,
    larger boxes drawn first so that a small box inside a large one keeps its pixels), the
    area its box's, the foot its bottom centre on the road (``ground``: a
    :class:`tracker.ground.GroundPlane`)."""
    from .detect import Detections

    W, H = camera.width, camera.height
    b = index_box_from_px(dets.bbox_px)
    b = np.column_stack([np.clip(b[:, 0], 0, W), np.clip(b[:, 1], 0, H), np.clip(b[:, 2], 0, W),
                         np.clip(b[:, 3], 0, H)])
    keep = (b[:, 2] - b[:, 0] >= 1) & (b[:, 3] - b[:, 1] >= 1)
    b = b[keep]
    labels = np.zeros((H, W), np.int32)
    ib = np.column_stack([np.floor(b[:, :2]), np.ceil(b[:, 2:])]).astype(int)
    area = (ib[:, 2] - ib[:, 0]) * (ib[:, 3] - ib[:, 1])
    for i in np.argsort(-area, kind="stable").tolist():
        x1, y1, x2, y2 = ib[i]
        labels[y1:y2, x1:x2] = i + 1
    foot = foot_of_box(b)
    g = ground.point(foot) if len(b) else np.zeros((0, 2))
    return Detections(b, foot, g, area.astype(np.int64), labels, (W, H), np.ones(len(b)))
