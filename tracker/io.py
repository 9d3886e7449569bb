"""Input and output of the tracker: the :class:`Sequence` a method reads (video +
camera) and the tracks files it writes (docs/tracks-format.md).

This is the only tracker module that reads video (OpenCV's FFmpeg reader); file
names, the box conventions and the writers of the run format come from
:mod:`synth.run`, shared with the generator.  Every user-facing failure raises
:class:`InputError` naming the file and the problem; outputs are written through :class:`synth.outputs.OutputDir` (atomic,
never deleting what the tool did not write).
"""
from __future__ import annotations

import itertools
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Sequence as SequenceT

import cv2
import numpy as np

from synth.camera import Camera, CameraError, read_json_file
from synth.run import JsonlWriter, track_rows, write_json
from synth.run.layout import CAMERA_JSON as CAMERA_NAME
from synth.run.layout import RUN_JSON, TRACKS_JSONL, TRACKS_MOT
from synth.run.layout import VIDEO_MP4 as VIDEO_NAME

from .track import Track, TrackFormatError, claims_visible_box

__all__ = [
    "InputError", "Sequence", "TrackFrame", "write_tracks", "read_tracks",
    "VIDEO_NAME", "CAMERA_NAME", "TRACKS_JSONL", "TRACKS_MOT", "RUN_JSON",
]

#: A sequence needs at least this many frames (background subtraction and any
#: motion model need a previous frame).
MIN_FRAMES = 2


class InputError(ValueError):
    """A user's input (run directory, video, camera, tracks file) is unusable.
    ``str(err)`` names the file and what is wrong with it."""


# --------------------------------------------------------------------------- input
class Sequence:
    """The frames and the calibrated camera of one run directory.

    Needs only ``video.mp4`` and ``camera.json`` in ``run_dir``.  Iterating
    yields ``(k, frame_bgr)`` with ``k`` the 0-based frame index (= the ground
    truth's frame) and ``frame_bgr`` a ``(height, width, 3) uint8`` image.

    Raises :class:`InputError` when a file is missing or unreadable, the camera
    is malformed, the video's size differs from the camera's, or the video has
    fewer than two frames.
    """

    def __init__(self, run_dir: str | os.PathLike[str]):
        self.run_dir = Path(run_dir)
        if not self.run_dir.is_dir():
            raise InputError(f"{self.run_dir}: not a directory (expected a run directory holding "
                             f"{VIDEO_NAME} and {CAMERA_NAME})")
        self.video_path = self.run_dir / VIDEO_NAME
        self.camera_path = self.run_dir / CAMERA_NAME
        self.camera, self._camera_fps = _load_camera(self.camera_path)
        if not self.video_path.is_file():
            raise InputError(f"{self.video_path}: file not found")
        cap = cv2.VideoCapture(str(self.video_path))
        try:
            if not cap.isOpened():
                raise InputError(f"{self.video_path}: not a readable video")
            n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
            w, h = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
            video_fps = float(cap.get(cv2.CAP_PROP_FPS))
            ok, _ = cap.read()
            if not ok:
                raise InputError(f"{self.video_path}: no decodable frame (empty or corrupt video)")
        finally:
            cap.release()
        if (w, h) != (self.camera.width, self.camera.height):
            raise InputError(f"{self.video_path}: frames are {w}×{h} but {self.camera_path.name} says "
                             f"{self.camera.width}×{self.camera.height}")
        if n < MIN_FRAMES:
            raise InputError(f"{self.video_path}: {n} frame(s); a sequence needs at least {MIN_FRAMES}")
        self.n_frames = n
        self.fps = self._camera_fps if self._camera_fps else (video_fps if video_fps > 0 else 25.0)

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) in pixels."""
        return self.camera.width, self.camera.height

    def __len__(self) -> int:
        return self.n_frames

    def __iter__(self) -> Iterator[tuple[int, np.ndarray]]:
        cap = cv2.VideoCapture(str(self.video_path))
        if not cap.isOpened():
            raise InputError(f"{self.video_path}: not a readable video")
        try:
            for k in range(self.n_frames):
                ok, frame = cap.read()
                if not ok:
                    raise InputError(f"{self.video_path}: frame {k} of {self.n_frames} cannot be decoded "
                                     "(truncated or corrupt video)")
                yield k, frame
        finally:
            cap.release()


#: The highest frame rate camera.json may give (frames per second).
MAX_FPS = 1000.0


def _load_camera(path: Path) -> tuple[Camera, float | None]:
    data = read_json_file(path, CAMERA_NAME, InputError)  # one strict read: size, UTF-8, no NaN, depth
    try:
        camera = Camera.from_json_dict(data, source=str(path))
    except CameraError as exc:
        msg = str(exc)
        raise InputError(msg if str(path) in msg else f"{path}: {msg}") from None
    fps = data.get("fps")
    if fps is not None:
        if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not 0 < fps <= MAX_FPS:
            raise InputError(f"{path}: 'fps': expected a number in (0, {MAX_FPS:g}], found {str(fps)[:60]}")
        fps = float(fps)
    return camera, fps


# -------------------------------------------------------------------------- output
@dataclass(frozen=True)
class TrackFrame:
    """The tracks of one frame: ``frame`` is the 0-based video frame; ``reid``: the
    re-identification records decided in it (docs/tracks-format.md), written only when any."""

    frame: int
    tracks: tuple[Track, ...]
    reid: tuple[dict[str, Any], ...] = ()


def write_tracks(out_dir: Path, frames: SequenceT[TrackFrame], run_info: dict[str, Any]) -> None:
    """Write ``tracks.jsonl``, ``tracks.txt`` (MOTChallenge) and ``run.json`` into
    ``out_dir`` (the partial directory of a :class:`synth.outputs.OutputDir`)."""
    out_dir = Path(out_dir)
    with JsonlWriter(out_dir / TRACKS_JSONL) as fj, open(out_dir / TRACKS_MOT, "w") as fm:
        for tf in frames:
            fj.write({"frame": tf.frame, "tracks": [t.to_json_dict() for t in tf.tracks],
                      **({"reid": list(tf.reid)} if tf.reid else {})})
            # MOTChallenge rows in the ground truth's pixel convention (synth.run.boxes), of the boxes
            # a method claims visible (not those of the vehicles it says are totally hidden)
            fm.writelines(r + "\n" for r in track_rows(tf.frame, [t for t in tf.tracks if claims_visible_box(t)]))
    write_json(out_dir / RUN_JSON, run_info)


#: The longest line a JSONL frame file may have (bytes): a frame of a thousand
#: vehicles with every ground-truth field is about 3 MB.
MAX_LINE_BYTES = 64 << 20


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not JSON (write a finite number, or null)")


def iter_frame_objects(path: Path, list_key: str, error: type[Exception], missing_hint: str = ""):
    """The per-frame objects of a JSONL file of frames (ground truth, tracks).

    Yields ``(where, frame, obj)`` — ``where`` is ``file:line`` for messages — after
    checking that the file exists, each line is JSON, an object with ``frame`` and a
    ``list_key`` list, and that frames run consecutively from 0; any violation raises
    ``error`` naming the file and line.
    """
    if not path.is_file():
        raise error(f"{path}: file not found{missing_hint}")
    expected = 0
    try:
        fh = open(path, "rb")
    except OSError as exc:
        raise error(f"{path}: cannot be read ({exc.strerror or exc})") from None
    with fh:
        for lineno in itertools.count(1):
            raw = fh.readline(MAX_LINE_BYTES + 1)
            if not raw:
                break
            where = f"{path}:{lineno}"
            if len(raw) > MAX_LINE_BYTES:
                raise error(f"{where}: a line longer than {MAX_LINE_BYTES} bytes (expected one frame per line)")
            try:
                line = raw.decode("utf-8")
            except UnicodeDecodeError as exc:
                raise error(f"{where}: not UTF-8 text (undecodable byte at column {exc.start + 1})") from None
            if not line.strip():
                continue
            try:
                obj = json.loads(line, parse_constant=_reject_constant)
            except json.JSONDecodeError as exc:
                raise error(f"{where}: not valid JSON ({exc.msg})") from None
            except ValueError as exc:  # NaN / Infinity, or an integer of thousands of digits
                raise error(f"{where}: not valid JSON ({exc})") from None
            except RecursionError:
                raise error(f"{where}: not valid JSON here (nested too deeply)") from None
            if not isinstance(obj, dict) or "frame" not in obj or list_key not in obj:
                raise error(f"{where}: expected an object with 'frame' and '{list_key}'")
            k = obj["frame"]
            if isinstance(k, bool) or not isinstance(k, int) or k != expected:
                raise error(f"{where}: 'frame': expected {expected} (frames consecutive from 0), found {str(k)[:60]}")
            if not isinstance(obj[list_key], list):
                raise error(f"{where}: '{list_key}': expected a list")
            expected += 1
            yield where, k, obj


def read_tracks(path: str | os.PathLike[str]) -> list[TrackFrame]:
    """Read a ``tracks.jsonl`` (or the directory holding one).

    Frames must be consecutive from 0 and ids unique within a frame; any
    violation raises :class:`InputError` naming the file and line.
    """
    path = Path(path)
    if path.is_dir():
        path = path / TRACKS_JSONL
    frames: list[TrackFrame] = []
    for where, k, obj in iter_frame_objects(path, "tracks", InputError):
        try:
            tracks = tuple(Track.from_json_dict(t) for t in obj["tracks"])
        except TrackFormatError as exc:
            raise InputError(f"{where}: {exc}") from None
        ids = [t.id for t in tracks]
        if len(set(ids)) != len(ids):
            raise InputError(f"{where}: a track id occurs twice in frame {k}: {sorted(ids)}")
        reid = obj.get("reid", [])  # optional (older files have none)
        if not isinstance(reid, list) or not all(isinstance(r, dict) for r in reid):
            raise InputError(f"{where}: 'reid': expected a list of objects (re-identification records)")
        frames.append(TrackFrame(k, tracks, tuple(reid)))
    if not frames:
        raise InputError(f"{path}: no frames")
    return frames
