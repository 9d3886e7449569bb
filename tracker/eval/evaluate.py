"""``tracker eval``: score one tracks file against its run's ground truth."""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
from tabulate import tabulate

from synth.outputs import OutputDir

from ..io import RUN_JSON, TRACKS_JSONL, TRACKS_MOT, InputError, TrackFrame, read_tracks
from ..mot import looks_like_jsonl, read_mot_tracks
from ..track import OCCLUSION_STATES
from .groundtruth import EvalError, GroundTruth, read_ground_truth
from .matching import match_frames, occlusion_confusion, reid_after_total_occlusion, type_accuracy, vertex_error
from .scoring import DEFAULT_SCOPE, IOU_THRESHOLD, sequence_data, trackeval_metrics

__all__ = ["evaluate", "evaluate_frames", "write_metrics", "metrics_table", "METRICS_JSON", "METRICS_MD"]

METRICS_JSON = "metrics.json"
METRICS_MD = "metrics.md"

#: Figures reported per occlusion state (read recall and identity, not precision: see docs/evaluation.md).
STATE_FIELDS = ("gt_dets", "recall", "IDSW", "Frag", "IDR", "DetRe", "AssA")


def _check_fraction(f: Any) -> None:
    if isinstance(f, bool) or not isinstance(f, (int, float)) or not 0.0 <= f <= 1.0:  # NaN fails too
        raise EvalError(f"--min-visible-fraction: expected a number in [0, 1], found {str(f)[:60]}")


def evaluate_frames(gt: GroundTruth, tracks: list[TrackFrame], tracks_name: str = "tracks",
                    min_visible_fraction: float = 0.0, reid_window: int | None = None) -> dict[str, Any]:
    """All metrics of one sequence (see docs/evaluation.md for each figure)."""
    _check_fraction(min_visible_fraction)
    if len(tracks) != len(gt):
        raise EvalError(f"{tracks_name}: {len(tracks)} frames, but {gt.path} has {len(gt)}: "
                        "the tracks were not made from this run's video")
    frames = gt.frames
    overall = trackeval_metrics(sequence_data(frames, tracks, DEFAULT_SCOPE, min_visible_fraction))
    by_state = {}
    for s in OCCLUSION_STATES:
        d = sequence_data(frames, tracks, (s,), min_visible_fraction)
        m = trackeval_metrics(d) if d["num_gt_dets"] else None
        by_state[s] = {k: m[k] for k in STATE_FIELDS} if m else {"gt_dets": 0}
    matches = match_frames(frames, tracks)
    per_frame_iou, per_frame_gt, per_frame_matched, per_frame_tracks = [], [], [], []
    for g, tf, fm in zip(frames, tracks, matches):
        vis_rows = [r for r in range(len(g.ids)) if g.occlusion[r] != OCCLUSION_STATES.index("total")]
        ious = [fm.ious[r] for r in vis_rows if r in fm.ious]
        per_frame_gt.append(len(vis_rows))
        per_frame_matched.append(len(ious))
        per_frame_tracks.append(len(tf.tracks))
        per_frame_iou.append(float(np.mean(ious)) if ious else None)
    verr = vertex_error(frames, tracks, matches)
    result = {
        "ground_truth": str(gt.path),
        "tracks": tracks_name,
        "frames": len(gt),
        "scoring": {
            "similarity": "box IoU", "iou_threshold": IOU_THRESHOLD,
            "scored_states": list(DEFAULT_SCOPE), "scored_box": "bbox_visible",
            "dont_care": "totally occluded vehicles (bbox_amodal) and vehicles below min_visible_fraction",
            "min_visible_fraction": min_visible_fraction,
            "library": "TrackEval 1.3.0 (HOTA, CLEAR, Identity)",
        },
        "overall": overall,
        "by_occlusion": by_state,
        "reid_after_total_occlusion": reid_after_total_occlusion(frames, tracks, matches, reid_window),
        "vertex_error": verr,
        "occlusion_confusion": occlusion_confusion(frames, tracks, matches),
        "type_accuracy": type_accuracy(frames, tracks, matches),
        "per_frame": {"gt_visible": per_frame_gt, "matched": per_frame_matched, "tracks": per_frame_tracks,
                      "mean_iou": per_frame_iou,
                      "vertex_error_m": verr["per_frame_m"] if verr else None},
    }
    return result


def tracks_file(tracks: str | os.PathLike[str]) -> tuple[Path, str]:
    """The file a TRACKS argument names and its format (``"jsonl"`` or ``"mot"``): a directory
    → its tracks.jsonl (else its tracks.txt); a file → JSONL if named ``.jsonl`` or starting
    with ``{``, else MOTChallenge text."""
    path = Path(tracks)
    if path.is_dir():
        if (path / TRACKS_JSONL).is_file() or not (path / TRACKS_MOT).is_file():
            return path / TRACKS_JSONL, "jsonl"
        return path / TRACKS_MOT, "mot"
    if not path.is_file():
        raise EvalError(f"{path}: not found (expected a tracks directory, a {TRACKS_JSONL} or a MOTChallenge "
                        "text file)")
    return path, "jsonl" if looks_like_jsonl(path) else "mot"


def evaluate(run_dir: str | os.PathLike[str], tracks: str | os.PathLike[str], **kwargs) -> dict[str, Any]:
    """Evaluate ``tracks`` — a tracks directory, a tracks.jsonl or a MOTChallenge text file
    (:func:`tracks_file`) — against ``run_dir/ground_truth.jsonl``."""
    _check_fraction(kwargs.get("min_visible_fraction", 0.0))  # before reading anything
    gt = read_ground_truth(Path(run_dir))
    path, fmt = tracks_file(tracks)
    try:
        frames = read_tracks(path) if fmt == "jsonl" else read_mot_tracks(path, len(gt))
    except InputError as exc:
        raise EvalError(str(exc)) from None
    result = evaluate_frames(gt, frames, str(tracks), **kwargs)
    result["tracks_format"] = {"jsonl": "tracks.jsonl", "mot": "MOTChallenge text"}[fmt]
    run_json = path.parent / RUN_JSON
    if run_json.is_file():
        try:
            info = json.loads(run_json.read_text())
        except ValueError:
            info = None
        if isinstance(info, dict):
            result["method"] = info.get("method")
            result["fps"] = info.get("fps")
            result["fps_with_decode"] = info.get("fps_with_decode")
            if info.get("detections"):
                result["detections"] = info["detections"]
    return result


def _fmt(v: Any) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.3f}"
    return str(v)


def _detections_line(result: dict[str, Any]) -> list[str]:
    d = result.get("detections")
    if not d:
        return []
    gt = (" — **made from the ground truth** (oracle: an evaluation tool; these figures measure tracking "
          "given detections of a known quality)") if d.get("uses_ground_truth") else ""
    return [f"tracked on the detections of `{d.get('detector')}` in `{d.get('dir')}`{gt}", ""]


def metrics_table(result: dict[str, Any]) -> str:
    """The Markdown summary of one evaluation."""
    o = result["overall"]
    keys = ("HOTA", "DetA", "AssA", "MOTA", "IDF1", "IDSW", "Frag", "recall", "precision", "FP", "FN")
    lines = [f"# Evaluation of {result.get('method') or result['tracks']}", "",
             f"ground truth: `{result['ground_truth']}`, {result['frames']} frames; scored states "
             f"{', '.join(result['scoring']['scored_states'])} (totally occluded = don't care)", "",
             *_detections_line(result),
             tabulate([[_fmt(o[k]) for k in keys]], headers=keys, tablefmt="github"), "",
             "## By ground-truth occlusion state", ""]
    rows = [[s] + [_fmt(result["by_occlusion"][s].get(k)) for k in STATE_FIELDS] for s in OCCLUSION_STATES]
    lines += [tabulate(rows, headers=("state",) + STATE_FIELDS, tablefmt="github"), ""]
    r = result["reid_after_total_occlusion"]
    lines += ["## Re-identification after total occlusion", "",
              f"{r['episodes']} episode(s), {r['scored']} scored, {r['reidentified']} with the same id back "
              f"(rate {_fmt(r['rate'])})", ""]
    if r["details"]:
        lines += [tabulate([[e["vehicle"], e["first_frame"], e["last_frame"], _fmt(e["id_before"]), _fmt(e["id_after"]),
                             e["outcome"]] for e in r["details"]],
                           headers=("vehicle", "first", "last", "id before", "id after", "outcome"), tablefmt="github"), ""]
    v = result["vertex_error"]
    lines += ["## Eq. 6 vertex error (sum over 16 vertices, metres)", ""]
    if v:
        lines += [f"mean per vehicle {v['mean_per_vehicle_m']:.3f} m over {v['vehicles']} vehicles "
                  f"({v['pairs']} matched frames); by state: "
                  + ", ".join(f"{s} {_fmt(x)}" for s, x in v["by_occlusion_m"].items()), ""]
        pp, sp = v.get("pose_part_by_vehicle_m") or {}, v.get("shape_part_by_vehicle_m") or {}
        if v.get("by_vehicle_m"):
            lines += ["Per vehicle, with its pose part (the true shape at the track's pose) and its shape part "
                      "(the track's shape at the true pose):", "",
                      tabulate([[k, _fmt(x), _fmt(pp.get(k)), _fmt(sp.get(k))] for k, x in v["by_vehicle_m"].items()],
                               headers=("vehicle", "eq. 6 (m)", "pose part (m)", "shape part (m)"), tablefmt="github",
                               disable_numparse=True),
                      ""]
        if v.get("by_size_m"):
            lines += ["By the vehicle's size in the image (the long side of its visible box):", "",
                      tabulate([[lab, b["pairs"], _fmt(b["mean_m"])] for lab, b in v["by_size_m"].items()],
                               headers=("size", "matched frames", "eq. 6 (m)"), tablefmt="github",
                               disable_numparse=True), ""]
    else:
        lines += ["not applicable (the method outputs no 3-D vertices)", ""]
    c = result["occlusion_confusion"]
    lines += ["## Occlusion classifier", ""]
    if c:
        lines += [tabulate([[c["labels"][i]] + row for i, row in enumerate(c["matrix"])],
                           headers=["GT \\ method"] + c["labels"], tablefmt="github"), "",
                  f"accuracy {c['accuracy']:.3f}", ""]
    else:
        lines += ["not applicable (the method does not classify occlusion)", ""]
    ta = result.get("type_accuracy")
    if ta:  # only for the methods that estimate the type (3-D methods)
        lines += ["## Vehicle type", "", f"accuracy {ta['accuracy']:.3f} over {ta['pairs']} matched frames; "
                  f"{ta['vehicles_right']} of {ta['vehicles']} vehicles given their type most often", ""]
    if result.get("fps") is not None:
        lines += [f"speed: {result['fps']:.1f} frames/s (method only), {result.get('fps_with_decode') or 0:.1f} with decoding", ""]
    return "\n".join(lines)


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x


def write_metrics(result: dict[str, Any], out_dir: str | os.PathLike[str], overwrite: bool = False,
                  beside_tracks: bool = True) -> Path:
    """Write metrics.json and metrics.md into ``out_dir`` (both appear together or not at all).

    ``beside_tracks``: ``out_dir`` is the tracks directory they score, and its
    other files (those of another tracker, too) do not block them; otherwise
    ``out_dir`` must be new, empty or a previous metrics output.  A previous
    metrics.json / metrics.md is replaced only if this tool wrote it; a user's is
    refused (:class:`synth.outputs.OutputDir`).
    """
    out = Path(out_dir)
    with OutputDir(out, "tracker-metrics", overwrite=overwrite, planned=(METRICS_JSON, METRICS_MD),
                   beside_others=beside_tracks) as tmp:
        (tmp / METRICS_JSON).write_text(json.dumps(_jsonable(result), indent=1) + "\n")
        (tmp / METRICS_MD).write_text(metrics_table(result) + "\n")
    return out / METRICS_JSON
