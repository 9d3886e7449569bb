"""Run one method — or one detector — over one run directory and write its tracks
(or detections), atomically."""
from __future__ import annotations

import datetime as _dt
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from synth.outputs import OutputDir

from .detections import DETECT_JSON, DETECTIONS_JSONL, DETECTIONS_MOT, FrameDetections, read_detections, \
    write_detections
from .io import RUN_JSON, TRACKS_JSONL, TRACKS_MOT, InputError, Sequence, TrackFrame, _load_camera, write_tracks
from .methods import ParamError, create_method, params_as_dict

__all__ = ["RunResult", "track_sequence", "DetectResult", "detect_sequence"]


@dataclass(frozen=True)
class RunResult:
    """What :func:`track_sequence` did.

    ``fps`` counts only the method's ``update`` calls; ``fps_with_decode``
    includes reading and decoding the video.
    """

    out_dir: Path
    method: str
    n_frames: int
    fps: float
    fps_with_decode: float
    frames: tuple[TrackFrame, ...]


def track_sequence(run_dir: str | os.PathLike[str], method: str, out_dir: str | os.PathLike[str] | None = None,
                   overrides: Mapping[str, Any] | None = None, overwrite: bool = False,
                   detections: str | os.PathLike[str] | None = None,
                   detections_as: str | os.PathLike[str] | None = None) -> RunResult:
    """Track ``run_dir``'s video with ``method`` and write tracks.jsonl, tracks.txt
    and run.json into ``out_dir`` (default ``run_dir/tracks/<method>``, or
    ``run_dir/tracks/<method>+<detections dir name>`` with ``detections``).

    ``detections``: a detections directory (``tracker detect``) of this run; the
    method tracks its boxes instead of detecting by itself (it must accept
    detections), and run.json records which detections they were.
    ``detections_as``: the directory run.json names for them (default ``detections``
    itself) — where they will be once their writer is done (the bench: in its report,
    not its partial directory).

    All checks (input, parameters, the output directory) happen before anything
    is written, and the output appears only when complete.  An existing output is
    replaced only if it is a previous tracks output holding nothing else (its
    metrics go with it), or with ``overwrite`` (then only the tracker's own files
    are replaced); anything else is refused (:class:`synth.outputs.OutputDir`).
    """
    seq = Sequence(run_dir)
    tracker = create_method(method, seq.camera, seq.fps, overrides)
    dets = None
    if detections is not None:
        if not tracker.accepts_detections:
            raise ParamError(f"{method}: does not track given detections (--detections); it detects by itself")
        dets = read_detections(detections)
        if len(dets) != len(seq):
            raise InputError(f"{dets.path / DETECTIONS_JSONL}: {len(dets)} frames, but {seq.video_path} has "
                             f"{len(seq)}: the detections were not made from this run's video")
        size = (dets.info.get("width"), dets.info.get("height"))
        if None not in size and size != seq.size:
            raise InputError(f"{dets.path / DETECT_JSON}: detections of {size[0]}×{size[1]} frames, but "
                             f"{seq.camera_path} says {seq.size[0]}×{seq.size[1]}")
    elif tracker.needs_detections:
        raise ParamError(f"{method}: tracks given detections only; pass --detections DETS_DIR "
                         "(made by `tracker detect RUN_DIR -o DETS_DIR`)")
    default_name = method if dets is None else f"{method}+{Path(os.path.abspath(dets.path)).name}"
    out = Path(out_dir) if out_dir is not None else seq.run_dir / "tracks" / default_name
    output = OutputDir(out, "tracker-tracks", overwrite=overwrite, planned=(TRACKS_JSONL, TRACKS_MOT, RUN_JSON),
                       replaces=("tracker-tracks", "tracker-metrics"))
    frames: list[TrackFrame] = []
    t_update = 0.0
    t0 = time.perf_counter()
    for k, frame in seq:
        t1 = time.perf_counter()
        try:
            tracks = tracker.update(frame) if dets is None else tracker.update(frame, dets.frames[k])
        except ParamError as exc:  # a method refusing this video (kalman2d: a moving camera): nothing is written
            raise ParamError(f"{seq.run_dir}: {exc}") from None
        t_update += time.perf_counter() - t1
        frames.append(TrackFrame(k, tuple(tracks), tracker.take_reid_records()))
    t_total = time.perf_counter() - t0
    n = len(frames)
    fps = n / t_update if t_update > 0 else float("inf")
    fps_all = n / t_total if t_total > 0 else float("inf")
    info = {
        "method": method,
        "parameters": params_as_dict(tracker.params),
        "overrides": dict(overrides or {}),
        "run_dir": str(seq.run_dir),
        "frames": n,
        "width": seq.camera.width,
        "height": seq.camera.height,
        "video_fps": seq.fps,
        "fps": round(fps, 2),
        "fps_with_decode": round(fps_all, 2),
        "outputs_3d": tracker.outputs_3d,
        **tracker.provenance(),
        **({"detections": _recorded(dets, detections_as)} if dets is not None else {}),
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }
    with output as tmp:
        write_tracks(tmp, frames, info)
    return RunResult(out, method, n, fps, fps_all, tuple(frames))


def _recorded(dets, detections_as: str | os.PathLike[str] | None) -> dict[str, Any]:
    """What run.json records of the detections tracked: their summary, named where they will be."""
    summary = dets.summary()
    if detections_as is not None:
        summary["dir"] = str(detections_as)
    return summary


@dataclass(frozen=True)
class DetectResult:
    """What :func:`detect_sequence` did (``fps``: the detector's ``detect`` calls only)."""

    out_dir: Path
    detector: str
    n_frames: int
    n_detections: int
    fps: float
    uses_ground_truth: bool
    frames: tuple[FrameDetections, ...]


def detect_sequence(run_dir: str | os.PathLike[str], detector: str = "mog2",
                    out_dir: str | os.PathLike[str] | None = None, overrides: Mapping[str, Any] | None = None,
                    overwrite: bool = False) -> DetectResult:
    """Run ``detector`` over ``run_dir`` and write detections.jsonl, det.txt and detect.json
    into ``out_dir`` (default ``run_dir/detections/<detector>``).

    A detector that needs the video reads it like a method (:class:`tracker.io.Sequence`);
    one that does not (``oracle``) reads only camera.json and what it reads itself.
    Same output rules as :func:`track_sequence` (kind ``tracker-detections``).
    """
    from .detectors import create_detector, get_detector

    run_dir = Path(run_dir)
    seq = None
    if not run_dir.is_dir():
        raise InputError(f"{run_dir}: not a directory (expected a run directory)")
    if get_detector(detector).needs_video:
        seq = Sequence(run_dir)
        camera, fps = seq.camera, seq.fps
    else:
        camera, cam_fps = _load_camera(run_dir / "camera.json")
        fps = cam_fps or 25.0
    det = create_detector(detector, camera, fps, overrides, run_dir=run_dir)
    out = Path(out_dir) if out_dir is not None else run_dir / "detections" / detector
    output = OutputDir(out, "tracker-detections", overwrite=overwrite,
                       planned=(DETECTIONS_JSONL, DETECTIONS_MOT, DETECT_JSON))
    frames: list[FrameDetections] = []
    t_detect = 0.0
    source = seq if seq is not None else ((k, None) for k in range(det.n_frames()))
    for k, frame in source:
        t1 = time.perf_counter()
        frames.append(det.detect(k, frame))
        t_detect += time.perf_counter() - t1
    n = len(frames)
    fps_det = n / t_detect if t_detect > 0 else float("inf")
    info = {
        "detector": detector,
        "summary": det.summary,
        "uses_ground_truth": det.uses_ground_truth,
        **({"note": "an evaluation tool: made from the run's ground truth (ground_truth.jsonl), not from the "
                    "video; trackers fed these detections are scored on association given detections of a "
                    "known quality"} if det.uses_ground_truth else {}),
        "parameters": params_as_dict(det.params),
        "overrides": {k: v for k, v in (overrides or {}).items()},
        "run_dir": str(run_dir),
        "frames": n,
        "width": camera.width,
        "height": camera.height,
        "video_fps": fps,
        "detections": sum(len(f) for f in frames),
        "fps": round(fps_det, 2) if n else None,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }
    with output as tmp:
        write_detections(tmp, frames, info)
    return DetectResult(out, detector, n, info["detections"], fps_det, det.uses_ground_truth, tuple(frames))
