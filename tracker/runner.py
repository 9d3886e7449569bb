"""Run one method over one run directory and write its tracks (atomically)."""
from __future__ import annotations

import datetime as _dt
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from synth.outputs import OutputDir

from .io import RUN_JSON, TRACKS_JSONL, TRACKS_MOT, Sequence, TrackFrame, write_tracks
from .methods import create_method, params_as_dict

__all__ = ["RunResult", "track_sequence"]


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
                   overrides: Mapping[str, Any] | None = None, overwrite: bool = False) -> RunResult:
    """Track ``run_dir``'s video with ``method`` and write tracks.jsonl, tracks.txt
    and run.json into ``out_dir`` (default ``run_dir/tracks/<method>``).

    All checks (input, parameters, the output directory) happen before anything
    is written, and the output appears only when complete.  An existing output is
    replaced only if it is a previous tracks output holding nothing else (its
    metrics go with it), or with ``overwrite`` (then only the tracker's own files
    are replaced); anything else is refused (:class:`synth.outputs.OutputDir`).
    """
    seq = Sequence(run_dir)
    tracker = create_method(method, seq.camera, seq.fps, overrides)
    out = Path(out_dir) if out_dir is not None else seq.run_dir / "tracks" / method
    output = OutputDir(out, "tracker-tracks", overwrite=overwrite, planned=(TRACKS_JSONL, TRACKS_MOT, RUN_JSON),
                       replaces=("tracker-tracks", "tracker-metrics"))
    frames: list[TrackFrame] = []
    t_update = 0.0
    t0 = time.perf_counter()
    for k, frame in seq:
        t1 = time.perf_counter()
        tracks = tracker.update(frame)
        t_update += time.perf_counter() - t1
        frames.append(TrackFrame(k, tuple(tracks)))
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
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }
    with output as tmp:
        write_tracks(tmp, frames, info)
    return RunResult(out, method, n, fps, fps_all, tuple(frames))
