"""``tracker plates RUN_DIR -o DIR``: Table I of a run, in two modes (docs/plates.md).

* ``ground-truth`` — plates cut at the ground truth's corners: the descriptor
  alone (an evaluation mode: it reads ground_truth.jsonl);
* ``tracker`` (with ``--tracks``) — plates localised from a 3-D method's
  tracks.jsonl (pose + shape per track and frame) and refined in the image: the
  whole pipeline.  Each ground-truth vehicle is represented by the track matched
  to it most often (box IoU, as ``tracker eval`` matches); the rows are still
  the ground-truth vehicles, so a row is right when its plate is re-identified.

Writes ``plates.json`` (every matrix, rank-1, margins, the frames and plate
sizes used), ``plates.md`` (the paper's Table I layout) and ``plates.png``
(first and second view of every plate, side by side, per mode).
"""
from __future__ import annotations

import os
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from synth.outputs import OutputDir
from synth.run import write_json
from synth.run.layout import GROUND_TRUTH_JSONL

from ..eval import match_frames, read_ground_truth
from ..eval.groundtruth import EvalError
from ..io import InputError, Sequence, iter_frame_objects, read_tracks
from .extract import ViewRule, choose_views, cut_plates, gt_sightings, track_sightings
from .similarity import PlateMatchParams
from .table import METHODS, similarity_table, table_markdown

__all__ = ["PlatesReport", "plates_report"]

PLANNED = ("plates.json", "plates.md", "plates.png")


@dataclass
class PlatesReport:
    out_dir: Path
    summary: list[dict] = field(default_factory=list)


def _views(run_dir: Path, mode: str, tracks_dir: Path | None, frames, rule: ViewRule, seq: Sequence) -> dict:
    """{GT vehicle id: (first sighting, second sighting)} for the mode."""
    gt_path = run_dir / GROUND_TRUTH_JSONL
    if mode == "ground-truth":
        objs = (o for _, _, o in iter_frame_objects(gt_path, "vehicles", EvalError))
        return choose_views(gt_sightings(objs, seq.camera, rule), rule)
    gt = read_ground_truth(run_dir)
    if len(frames) != len(gt.frames):
        raise InputError(f"{tracks_dir}: {len(frames)} frames of tracks, the run has {len(gt.frames)}")
    owner: dict[int, Counter] = {}
    for g, fm, tf in zip(gt.frames, match_frames(gt.frames, frames), frames):
        for row, col in fm.pairs.items():
            owner.setdefault(int(g.ids[row]), Counter())[tf.tracks[col].id] += 1
    track_of = {vid: c.most_common(1)[0][0] for vid, c in owner.items()}
    if not any(t.pose is not None and t.shape is not None for tf in frames for t in tf.tracks):
        raise InputError(f"{tracks_dir}: no track has 'pose' and 'shape' (tracker mode needs a 3-D method's tracks)")
    by_track = choose_views(track_sightings(frames, seq.camera, rule, ids=track_of.values()), rule)
    return {vid: by_track[tid] for vid, tid in sorted(track_of.items()) if tid in by_track}


def _montage(plates_by_mode: dict[str, dict]) -> np.ndarray:
    blocks = []
    for pairs in plates_by_mode.values():
        rows = [np.hstack([a, np.ones((a.shape[0], 4)), b]) for a, b in pairs.values()]
        blocks.append(np.vstack([np.vstack([r, np.ones((3, r.shape[1]))]) for r in rows]))
    width = max(b.shape[1] for b in blocks)
    blocks = [np.pad(b, ((0, 12), (0, width - b.shape[1])), constant_values=1.0) for b in blocks]
    return (np.clip(np.vstack(blocks), 0, 1) * 255).astype(np.uint8)


def plates_report(run_dir: str | os.PathLike[str], out_dir: str | os.PathLike[str], tracks_dir=None, *,
                  overwrite: bool = False, rule: ViewRule = ViewRule(),
                  params: PlateMatchParams = PlateMatchParams()) -> PlatesReport:
    """Compute Table I of ``run_dir`` (both modes where ``tracks_dir`` is given) into ``out_dir``."""
    run_dir = Path(run_dir)
    seq = Sequence(run_dir)
    output = OutputDir(out_dir, "tracker-plates", overwrite=overwrite, planned=PLANNED)
    modes = ["ground-truth"] + (["tracker"] if tracks_dir is not None else [])
    frames = read_tracks(tracks_dir) if tracks_dir is not None else None  # bad tracks fail before any work
    doc = {"run": str(run_dir), "tracks": str(tracks_dir) if tracks_dir else None,
           "view_rule": {"min_plate_px": rule.min_plate_px, "gap_frames": rule.gap_frames,
                         "border_px": rule.border_px},
           "canvas": {"width_px": params.canvas.width_px, "height_px": params.canvas.height_px}, "modes": {}}
    md = [f"# Table I — {run_dir.name}", "",
          "Rows: each plate's second view (i'), columns: first views; M[i, j] = similarity of i' aligned onto j.",
          "", "| mode | method | rank-1 | worst margin |", "|---|---|---|---|"]
    sections, montage, report = [], {}, PlatesReport(Path(out_dir))
    for mode in modes:
        views = _views(run_dir, mode, Path(tracks_dir) if tracks_dir else None, frames, rule, seq)
        if len(views) < 2:
            raise InputError(f"{run_dir}: {mode} mode found {len(views)} vehicle(s) with two well-visible plate "
                             f"views (plate ≥ {rule.min_plate_px:g} px, wholly visible); Table I needs 2")
        plates = cut_plates(run_dir, [s for pair in views.values() for s in pair], params.canvas)
        pairs = {f"{vid:02d}": (plates[(a.key, a.frame)].canvas, plates[(b.key, b.frame)].canvas)
                 for vid, (a, b) in views.items()}
        montage[mode] = pairs
        entry = {"views": {f"{vid:02d}": [{"frame": s.frame, "key": s.key, "length_px": round(s.length_px, 1),
                                            "sharpness": round(plates[(s.key, s.frame)].sharpness, 3)} for s in pair]
                           for vid, pair in views.items()}, "methods": {}}
        lengths = {f"{vid:02d}": (a.length_px, b.length_px) for vid, (a, b) in views.items()}
        for method in METHODS:
            t = similarity_table(pairs, method, params, lengths)
            entry["methods"][method] = t.to_json_dict()
            md.append(f"| {mode} | {method} | {t.rank1:.0%} | {t.margins.min():+.3f} |")
            sections.append(table_markdown(t, f"{mode} · {method}"))
            report.summary.append({"mode": mode, "method": method, "rank1": t.rank1,
                                   "worst_margin": float(t.margins.min())})
        doc["modes"][mode] = entry
    with output as tmp:
        write_json(tmp / "plates.json", doc)
        (tmp / "plates.md").write_text("\n".join(md + [""] + sections), encoding="utf-8")
        cv2.imwrite(str(tmp / "plates.png"), _montage(montage))
    return report


#: The scenario whose plates the bench tabulates (Table I).
BENCH_SCENARIO = "plates_10"


def bench_section(run_dir: str | os.PathLike[str], out_dir: str | os.PathLike[str], tracks_dir=None,
                  link: str = "plates/plates.md") -> str:
    """Table I of a bench's ``plates_10`` run into ``out_dir`` (ground-truth mode, and tracker
    mode on ``tracks_dir`` — a 3-D method's tracks — when given); the Markdown section of the
    bench's index.md.  Tracker mode that cannot be computed (too few vehicles with two plate
    views in the tracks) is left out and the section says why."""
    note = ""
    try:
        rep = plates_report(run_dir, out_dir, tracks_dir)
    except InputError as exc:
        if tracks_dir is None:
            raise
        rep, note = plates_report(run_dir, out_dir, None), f"Tracker mode left out: {exc}"
    lines = ["", f"## Table I (licence plates, {Path(run_dir).name})", "",
             f"Self-similarity of each plate's two views ([{link}]({link}); docs/plates.md §5)"
             + (f", tracker mode on `{tracks_dir}`" if tracks_dir is not None and not note else "") + ".", "",
             "| mode | method | rank-1 | worst margin |", "|---|---|---|---|"]
    lines += [f"| {s['mode']} | {s['method']} | {s['rank1']:.0%} | {s['worst_margin']:+.3f} |" for s in rep.summary]
    return "\n".join(lines + ([f"", note] if note else []) + [""])
