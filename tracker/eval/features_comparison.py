"""The comparison of Roberts 2008 §3 on the bench's scenarios: ``features`` against the
``klt`` baseline run with the same parameters.

Per scenario (:func:`paper_comparison`):

- *vehicles found*: in each frame, the vehicles present (any pixel visible, not totally
  occluded) and those found — holding at least one of the method's feature points inside
  their visible box (the paper, §3.1: "8 out of 9 vehicles in the scene are identified by
  feature points"); reported as found/present at the frame with the most vehicles present
  (after the first ``WARMUP_FRAMES``), the most found at once, the mean fraction over frames
  and the share of frames in which every vehicle present is found;
- the same for the vehicles *counted*: present, at most half outside the image (τ < ½, τ the
  fraction of the box of its 16 projected model vertices outside the image: the KITTI export's
  "largely outside" level) and moving or having moved (speed ≥ :data:`MOVING_MPS` in this or an
  earlier frame).  Change detection finds moving vehicles: a car parked since the first frame
  is background to it (the paper's dark, slow vehicles "only start moving about halfway
  through"), and a car entering with a sliver in view has nothing to find; a car that stops
  after driving still counts.  Also: the most vehicles counted in a frame where every one of
  them is found (the target: all, at least 12 at once);
- *features kept through the turn* (scenarios with a turning vehicle, id 1): the method's
  points inside the turning vehicle's visible box at the start of the turn and at its end,
  and the fewest during it, with feature reselection off (the paper, §3.2: features selected
  once; KLT "lost all feature points as soon as the vehicle began to change direction");
- each method's frames per second (its ``update`` only).

HOTA and IDF1 of every method come from the bench's own results.  Only evaluation reads the
ground truth; the methods see the video and the camera.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from tabulate import tabulate

from ..io import Sequence as VideoSequence
from ..methods import create_method
from .groundtruth import GroundTruth, read_ground_truth

__all__ = ["SAME_PARAMS", "NO_RESELECTION", "run_with_points", "vehicles_found", "counted_vehicles", "turn_window",
           "points_on_vehicle", "paper_comparison", "comparison_markdown"]

#: klt run "with the same parameters" as features (§3.2: "All the tracking parameters were held
#: constant for both algorithms"): its window the SSD window, the spacing, the points per vehicle
#: and the reselection interval of features.
SAME_PARAMS: dict[str, dict[str, str]] = {
    "features": {},
    "klt": {"win_px": "7", "min_distance_px": "3", "max_points": "30", "reseed_every": "5"},
}
#: … and with no reselection (points are selected once per vehicle), for the turn.
NO_RESELECTION: dict[str, dict[str, str]] = {
    "features": {"refill": "false"},
    "klt": {**SAME_PARAMS["klt"], "reseed_every": "1000000"},
}
TURNING_VEHICLE = 1
#: frames left out of "vehicles found": three-frame change detection has its first mask on frame 2
WARMUP_FRAMES = 3
TURN_DEG = 10.0
#: a vehicle counts from the first frame it moves at least this fast (m/s: a creep of a few cm a frame)
MOVING_MPS = 0.5
#: … and while at most this fraction of its projected model's box is outside the image
MAX_TRUNCATION = 0.5


def run_with_points(run_dir: Path, method: str, overrides: Mapping[str, str] | None = None
                    ) -> tuple[list[np.ndarray], float]:
    """Run ``method`` on ``run_dir``; (each frame's feature points (N, 2), frames per second of
    its ``update`` calls).  The method must have ``feature_points_px()``."""
    seq = VideoSequence(run_dir)
    m = create_method(method, seq.camera, seq.fps, dict(overrides or {}))
    points, t = [], 0.0
    for _, frame in seq:
        t0 = time.perf_counter()
        m.update(frame)
        t += time.perf_counter() - t0
        points.append(m.feature_points_px())
    return points, (len(points) / t if t > 0 else float("inf"))


def _inside(points: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """(B, P) bool: point p inside box b (boxes in OpenCV pixel coordinates, NaN rows: none)."""
    if not len(points) or not len(boxes):
        return np.zeros((len(boxes), len(points)), dtype=bool)
    x, y = points[None, :, 0], points[None, :, 1]
    b = boxes[:, :, None]
    return (x >= b[:, 0]) & (x <= b[:, 2]) & (y >= b[:, 1]) & (y <= b[:, 3])


def vehicles_found(gt: GroundTruth, points: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(present (K,), found (K,)) per frame: vehicles with a visible box that are not totally
    occluded, and those of them holding at least one point."""
    present, found = np.zeros(len(points), np.int64), np.zeros(len(points), np.int64)
    for k, (g, p) in enumerate(zip(gt.frames, points)):
        ok = np.isfinite(g.bbox_visible[:, 0]) & (g.occlusion < 2)
        present[k] = int(ok.sum())
        found[k] = int(_inside(p, g.bbox_visible[ok]).any(axis=1).sum())
    return present, found


def counted_vehicles(run_dir: Path, gt: GroundTruth) -> list[np.ndarray]:
    """Per frame, (N,) bool over ``gt``'s rows: in view (τ < :data:`MAX_TRUNCATION`) and moving or
    having moved (speed ≥ :data:`MOVING_MPS` in this or an earlier frame).  Reads the projected
    vertices and speeds of ground_truth.jsonl (evaluation: it may)."""
    import json

    cam = json.loads((Path(run_dir) / "camera.json").read_text())
    W, H = float(cam["width"]), float(cam["height"])
    moved: set[int] = set()
    out = []
    with open(Path(run_dir) / "ground_truth.jsonl") as f:
        for g, line in zip(gt.frames, f):
            rec = {int(v["id"]): v for v in json.loads(line)["vehicles"]}
            flags = np.zeros(len(g.ids), bool)
            for i, vid in enumerate(g.ids.tolist()):
                v = rec.get(int(vid), {})
                if float(v.get("speed_mps", 0.0)) >= MOVING_MPS:
                    moved.add(int(vid))
                uv = np.asarray(v.get("vertices_image") or np.zeros((0, 2)), float).reshape(-1, 2)
                if int(vid) not in moved or not len(uv) or not np.isfinite(uv).all():
                    continue
                # τ = 1 − |box ∩ image| / |box|, box of the projected vertices, image [−½, W − ½] × [−½, H − ½]
                (x1, y1), (x2, y2) = uv.min(axis=0), uv.max(axis=0)
                area = max((x2 - x1) * (y2 - y1), 1e-9)
                inside = max(0.0, min(x2, W - 0.5) - max(x1, -0.5)) * max(0.0, min(y2, H - 0.5) - max(y1, -0.5))
                flags[i] = 1.0 - inside / area < MAX_TRUNCATION
            out.append(flags)
    return out


def _summary(present: np.ndarray, found: np.ndarray, prefix: str = "") -> dict[str, Any]:
    """found/present at the frame with the most present (after the warm-up), the most found at
    once, the mean found fraction, the share of frames all found, and the most present in a
    frame where all were found."""
    k = WARMUP_FRAMES + int(np.argmax(present[WARMUP_FRAMES:])) if len(present) > WARMUP_FRAMES else 0
    with_any = present > 0
    with_any[:WARMUP_FRAMES] = False
    all_found = with_any & (found == present)
    return {
        f"{prefix}max_present": int(present.max(initial=0)),
        f"{prefix}found_at_max": f"{int(found[k])}/{int(present[k])}" if len(present) else "–",
        f"{prefix}frame_at_max": k, f"{prefix}max_found": int(found.max(initial=0)),
        f"{prefix}mean_found_fraction": round(float((found[with_any] / present[with_any]).mean()), 3) if with_any.any() else None,
        f"{prefix}frames_all_found": round(float(all_found[with_any].mean()), 3) if with_any.any() else None,
        f"{prefix}most_all_found": int(present[all_found].max(initial=0)),
    }


def _centroids(gt: GroundTruth, vid: int) -> tuple[np.ndarray, np.ndarray]:
    frames, xy = [], []
    for g in gt.frames:
        row = np.nonzero(g.ids == vid)[0]
        if row.size and g.vertices_world is not None:
            frames.append(g.frame)
            xy.append(g.vertices_world[row[0], :, :2].mean(axis=0))
    return np.asarray(frames, np.int64), np.asarray(xy).reshape(-1, 2)


def turn_window(gt: GroundTruth, vid: int = TURNING_VEHICLE, turn_deg: float = TURN_DEG) -> tuple[int, int] | None:
    """(first, last) frame of vehicle ``vid``'s turn: its heading (of its ground motion) first
    more than ``turn_deg`` from its initial heading, and first within ``turn_deg`` of its final
    one; None if it does not turn by more than 2 · ``turn_deg``."""
    frames, xy = _centroids(gt, vid)
    if len(frames) < 3:
        return None
    step = np.diff(xy, axis=0)
    moving = np.linalg.norm(step, axis=1) > 1e-3
    if moving.sum() < 3:
        return None
    heading = np.degrees(np.unwrap(np.arctan2(step[moving, 1], step[moving, 0])))
    f = frames[1:][moving]
    if abs(heading[-1] - heading[0]) < 2 * turn_deg:
        return None
    start = int(np.argmax(np.abs(heading - heading[0]) > turn_deg))
    end = start + int(np.argmax(np.abs(heading[start:] - heading[-1]) < turn_deg))
    return int(f[start]), int(f[end])


def points_on_vehicle(gt: GroundTruth, points: Sequence[np.ndarray], vid: int) -> np.ndarray:
    """(K,) the points inside vehicle ``vid``'s visible box in each frame (−1: not visible)."""
    out = np.full(len(points), -1, np.int64)
    for k, (g, p) in enumerate(zip(gt.frames, points)):
        row = np.nonzero(g.ids == vid)[0]
        if row.size and np.isfinite(g.bbox_visible[row[0], 0]):
            out[k] = int(_inside(p, g.bbox_visible[row[:1]]).sum())
    return out


def paper_comparison(run_dir: Path, methods: Sequence[str] = ("features", "klt")) -> dict[str, Any]:
    """The §3 figures of one run for each of ``methods`` (see the module's docstring)."""
    gt = read_ground_truth(run_dir)
    turn = turn_window(gt)
    out: dict[str, Any] = {"turn_frames": turn, "methods": {}}
    # counted: present, in view and moving (bool over each frame's rows; present's rule included)
    counted = [c & np.isfinite(g.bbox_visible[:, 0]) & (g.occlusion < 2)
               for g, c in zip(gt.frames, counted_vehicles(run_dir, gt))]
    for m in methods:
        points, fps = run_with_points(run_dir, m, SAME_PARAMS.get(m))
        present, found = vehicles_found(gt, points)
        row: dict[str, Any] = {"fps": round(fps, 1), **_summary(present, found)}
        c_present = np.array([int(c.sum()) for c in counted], np.int64)
        c_found = np.array([int(_inside(p, g.bbox_visible[c]).any(axis=1).sum()) if c.any() else 0
                            for g, p, c in zip(gt.frames, points, counted)], np.int64)
        row.update(_summary(c_present, c_found, "counted_"))
        if turn is not None:
            pts, _ = run_with_points(run_dir, m, NO_RESELECTION.get(m))
            on = points_on_vehicle(gt, pts, TURNING_VEHICLE)[turn[0]:turn[1] + 1]
            seen = on[on >= 0]
            row["turn_points"] = {"start": int(on[0]), "end": int(on[-1]),
                                  "min": int(seen.min()) if seen.size else None}
        out["methods"][m] = row
    return out


def comparison_markdown(per_scenario: Mapping[str, Mapping[str, Any]], bench_results: Sequence[Mapping[str, Any]]
                        ) -> str:
    """The paper-comparison section of the bench report (GitHub markdown)."""
    scores = {(r["scenario"], r["method"]): r["overall"] for r in bench_results
              if r.get("detections_source", "own") == "own"}
    fps = {(r["scenario"], r["method"]): r.get("fps") for r in bench_results}
    rows = []
    for scen, comp in per_scenario.items():
        for m, c in comp["methods"].items():
            s = scores.get((scen, m), {})
            tp = c.get("turn_points")
            rows.append([scen, m, f"{c['found_at_max']} (frame {c['frame_at_max']})", c["max_found"],
                         c["mean_found_fraction"], c["frames_all_found"],
                         f"{c.get('counted_found_at_max', '–')} (frame {c.get('counted_frame_at_max', '–')})",
                         c.get("counted_mean_found_fraction"), c.get("counted_frames_all_found"),
                         c.get("counted_most_all_found"),
                         "–" if tp is None else f"{tp['start']} → {tp['end']} (min {tp['min']})",
                         _f(s.get("HOTA")), _f(s.get("IDF1")), c["fps"]])
    head = ["scenario", "method", "found/present (most present)", "most found at once", "mean found", "frames all found",
            "found/counted (most counted)", "mean found (counted)", "frames all counted found",
            "most counted, all found", "points on the turning vehicle (start → end of turn)", "HOTA", "IDF1", "fps"]
    others = sorted({(sc, m) for sc, m in scores if m not in ("features", "klt") and sc in per_scenario})
    extra = [[sc, m, _f(scores[(sc, m)].get("HOTA")), _f(scores[(sc, m)].get("IDF1")), fps.get((sc, m))]
             for sc, m in others]
    md = ["## Roberts 2008 §3: features against klt", "",
          "klt with the same parameters (window 7, spacing 3, 30 points, reselection every 5 frames); the turn "
          "counts run both without reselection. A vehicle is found when one of the method's points lies in its "
          "visible box (the paper: 8 of 9 vehicles). *Present*: any pixel visible, not totally occluded; "
          "*counted*: present, at most half outside the image and moving or having moved (≥ 0.5 m/s; change "
          "detection cannot see a car parked since the first frame). *Most counted, all found*: the most "
          "vehicles counted in a frame where every one is found (target: at least 12). fps: the update() calls "
          "only, measured here.", "",
          tabulate(rows, headers=head, tablefmt="github", disable_numparse=True)]
    if extra:
        md += ["", tabulate(extra, headers=["scenario", "method", "HOTA", "IDF1", "fps"], tablefmt="github",
                            disable_numparse=True)]
    return "\n".join(md) + "\n"


def _f(v: Any) -> str:
    return "–" if v is None else f"{v:.3f}"
