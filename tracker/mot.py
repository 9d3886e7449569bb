"""MOTChallenge text files on the tracker side: det.txt rows written, any tracker's
MOT17-format tracks file read.

One box convention: a box goes to MOTChallenge's 1-based ``bb_left, bb_top,
bb_width, bb_height`` and back only through :mod:`synth.run.boxes` — the
conversions the ground truth's ``gt/gt.txt`` and ``tracks.txt`` are written with.
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from synth.run.boxes import box_from_mot_ltwh, mot_ltwh_from_box
from synth.run.mot import box_rows

from .io import InputError, TrackFrame
from .track import Track, TrackFormatError

__all__ = ["to_mot_box", "from_mot_box", "mot_box_rows", "read_mot_tracks", "looks_like_jsonl"]

#: The columns of a MOT17 tracks / detections row; the first six are required.
MOT_COLUMNS = ("frame", "id", "bb_left", "bb_top", "bb_width", "bb_height", "conf", "x", "y", "z")


def to_mot_box(bbox_px: Sequence[float]) -> tuple[float, float, float, float]:
    """``[x1, y1, x2, y2]`` (OpenCV pixel coordinates) → MOTChallenge ``(bb_left, bb_top, w, h)``,
    exactly as gt.txt is written (:func:`synth.run.boxes.mot_ltwh_from_box`)."""
    return tuple(float(v) for v in mot_ltwh_from_box(bbox_px))


def from_mot_box(left: float, top: float, width: float, height: float) -> tuple[float, float, float, float]:
    """Inverse of :func:`to_mot_box` (:func:`synth.run.boxes.box_from_mot_ltwh`)."""
    return tuple(float(v) for v in box_from_mot_ltwh((left, top, width, height)))


def mot_box_rows(frame: int, ids: Iterable[int], bbox_px: np.ndarray, score: np.ndarray) -> list[str]:
    """MOTChallenge rows ``frame, id, bb_left, bb_top, bb_width, bb_height, conf, -1, -1, -1`` of one
    0-based ``frame`` (written 1-based; :func:`synth.run.mot.box_rows`); ``id`` −1 for detections."""
    boxes = np.asarray(bbox_px, float).reshape(-1, 4)
    scores = np.asarray(score, float).reshape(-1)
    return box_rows(frame, [int(i) for i in ids], boxes, scores.tolist())


def looks_like_jsonl(path: Path) -> bool:
    """A ``.jsonl`` name, or a first non-blank character ``{``."""
    if path.suffix == ".jsonl":
        return True
    with open(path, "rb") as fh:
        head = fh.read(4096).lstrip()
    return head[:1] == b"{"


def _field(where: str, name: str, text: str, kind: type) -> float:
    try:
        value = kind(float(text)) if kind is int and float(text).is_integer() else kind(text)
    except ValueError:
        raise InputError(f"{where}: '{name}': expected {'a whole number' if kind is int else 'a number'}, "
                         f"found {text!r}") from None
    if isinstance(value, float) and not math.isfinite(value):
        raise InputError(f"{where}: '{name}': expected a finite number, found {text!r}")
    return value


def read_mot_tracks(path: str | os.PathLike[str], n_frames: int) -> list[TrackFrame]:
    """Read a MOTChallenge (MOT17) tracks file — ``tracks.txt`` or any tracker's — as ``n_frames``
    frames of tracks.

    Rows ``frame, id, bb_left, bb_top, bb_width, bb_height[, conf, x, y, z]``, comma-separated
    (spaces around values allowed), frames 1-based, in any order; frames without a row have no
    tracks.  ``conf`` becomes the track's score (default 1; −1, MOTChallenge's "none", also 1).
    A malformed row, a frame outside 1 … ``n_frames``, an id below 1 (−1: a detections file) or an
    id twice in one frame raises :class:`InputError` naming the file, line and field.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: file not found")
    per_frame: list[dict[int, Track]] = [{} for _ in range(n_frames)]
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text file (expected MOTChallenge rows or tracks.jsonl)") from None
    for lineno, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        where = f"{path}:{lineno}"
        cols = [c.strip() for c in line.split(",")]
        if len(cols) < 6:
            raise InputError(f"{where}: expected at least 6 comma-separated columns ({', '.join(MOT_COLUMNS[:6])}),"
                             f" found {len(cols)}")
        frame = _field(where, "frame", cols[0], int)
        tid = _field(where, "id", cols[1], int)
        left, top, w, h = (_field(where, MOT_COLUMNS[i], cols[i], float) for i in range(2, 6))
        conf = _field(where, "conf", cols[6], float) if len(cols) > 6 and cols[6] else 1.0
        if not 1 <= frame <= n_frames:
            raise InputError(f"{where}: 'frame': expected 1 … {n_frames} (1-based, the run has {n_frames} frames), "
                             f"found {frame}")
        if tid < 1:
            hint = " (−1 is a detections file's id: track it first)" if tid == -1 else ""
            raise InputError(f"{where}: 'id': expected a whole number ≥ 1{hint}, found {tid}")
        if not (w > 0 and h > 0):
            raise InputError(f"{where}: 'bb_width', 'bb_height': expected > 0, found {w}, {h}")
        if tid in per_frame[frame - 1]:
            raise InputError(f"{where}: 'id': {tid} occurs twice in frame {frame}")
        try:
            per_frame[frame - 1][tid] = Track(id=tid, bbox=from_mot_box(left, top, w, h),
                                              score=1.0 if conf == -1 else conf)
        except TrackFormatError as exc:
            raise InputError(f"{where}: {exc}") from None
    return [TrackFrame(k, tuple(tr[i] for i in sorted(tr))) for k, tr in enumerate(per_frame)]
