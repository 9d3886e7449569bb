"""Per-frame matching of tracks to every listed ground-truth vehicle, and the
figures built on it that TrackEval does not compute: re-identification after
total occlusion, the first paper's eq. 6 vertex error, and the occlusion
classifier's confusion matrix.

A vehicle is matched by its visible box, or by its amodal box while totally
occluded (it has no visible box then); Hungarian on IoU ≥ 0.5 per frame.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from synth.vehicle import vertices_world_batch

from ..io import TrackFrame
from ..track import OCCLUSION_STATES
from .groundtruth import GTFrame
from .scoring import IOU_THRESHOLD, _match
from ..association import box_iou

__all__ = ["FrameMatch", "match_frames", "reid_after_total_occlusion", "vertex_error", "occlusion_confusion"]

TOTAL = OCCLUSION_STATES.index("total")


@dataclass(frozen=True)
class FrameMatch:
    """Matches of one frame: ``pairs`` maps (row in the GT frame) → (index in the track frame)."""

    frame: int
    pairs: dict[int, int]
    ious: dict[int, float]


def match_frames(gt_frames: Sequence[GTFrame], track_frames: Sequence[TrackFrame]) -> list[FrameMatch]:
    out = []
    for g, tf in zip(gt_frames, track_frames):
        boxes = g.scoring_boxes()
        ok = np.nonzero(np.all(np.isfinite(boxes), axis=1))[0]
        tb = np.array([t.bbox for t in tf.tracks], dtype=float).reshape(-1, 4)
        sim = box_iou(boxes[ok], tb)
        m = _match(sim, IOU_THRESHOLD)
        out.append(FrameMatch(g.frame, {int(ok[r]): c for r, c in m}, {int(ok[r]): float(sim[r, c]) for r, c in m}))
    return out


def reid_after_total_occlusion(gt_frames: Sequence[GTFrame], track_frames: Sequence[TrackFrame],
                               matches: Sequence[FrameMatch], window: int | None = None) -> dict:
    """For each GT vehicle that goes totally occluded and reappears: did the same track id come back?

    An *episode* is a maximal run of frames in which a vehicle is listed as
    ``total``, with the vehicle not totally occluded in the frames just before
    and just after.  The id *before* is the track matched to it in the last
    matched frame among the ``window`` frames before the episode; the id
    *after*, in the first matched frame among the ``window`` frames after it.
    An episode without an id before is not scored (the tracker never had it);
    one without an id after is a failure.
    """
    # per vehicle: list of (frame, state, track id or None)
    history: dict[int, list[tuple[int, int, int | None]]] = {}
    for g, tf, fm in zip(gt_frames, track_frames, matches):
        for row, vid in enumerate(g.ids):
            tid = tf.tracks[fm.pairs[row]].id if row in fm.pairs else None
            history.setdefault(int(vid), []).append((g.frame, int(g.occlusion[row]), tid))
    episodes = []
    for vid, hist in sorted(history.items()):
        states = np.array([h[1] for h in hist])
        frames = np.array([h[0] for h in hist])
        k = 0
        while k < len(hist):
            if states[k] != TOTAL:
                k += 1
                continue
            start = k
            while k < len(hist) and states[k] == TOTAL:
                k += 1
            end = k  # first index after the run
            if start == 0 or end == len(hist):
                continue  # not seen before, or never seen again
            lo = 0 if window is None else max(0, start - window)
            hi = len(hist) if window is None else end + window
            before = [h[2] for h in hist[lo:start] if h[2] is not None and h[1] != TOTAL]
            after = [h[2] for h in hist[end:hi] if h[2] is not None and h[1] != TOTAL]
            id_before = before[-1] if before else None
            id_after = after[0] if after else None
            if id_before is None:
                outcome = "never tracked before"
            elif id_after is None:
                outcome = "not found after"
            else:
                outcome = "same id" if id_after == id_before else "new id"
            episodes.append({"vehicle": vid, "first_frame": int(frames[start]), "last_frame": int(frames[end - 1]),
                             "id_before": id_before, "id_after": id_after, "outcome": outcome})
    scored = [e for e in episodes if e["id_before"] is not None]
    same = sum(e["outcome"] == "same id" for e in scored)
    return {"episodes": len(episodes), "scored": len(scored), "reidentified": same,
            "rate": same / len(scored) if scored else None, "details": episodes}


#: Bins of a vehicle's size in the image (the long side of its visible box, pixels) for eq. 6.
SIZE_BINS_PX = (0.0, 15.0, 25.0, 40.0, 80.0, np.inf)


#: Their labels, in order: "0–15 px", …, "≥ 80 px".
SIZE_LABELS = tuple(f"{lo:g}–{hi:g} px" if np.isfinite(hi) else f"≥ {lo:g} px"
                    for lo, hi in zip(SIZE_BINS_PX[:-1], SIZE_BINS_PX[1:]))


def _size_bin(box: np.ndarray) -> str:
    """The :data:`SIZE_LABELS` label of a visible box's long side; "hidden" when there is no visible box."""
    if not np.all(np.isfinite(box)):
        return "hidden"
    side = max(box[2] - box[0], box[3] - box[1])
    return SIZE_LABELS[int(np.searchsorted(SIZE_BINS_PX, side, side="right")) - 1]


def _mean_or_none(values: list[float]) -> float | None:
    return float(np.mean(values)) if values else None


def vertex_error(gt_frames: Sequence[GTFrame], track_frames: Sequence[TrackFrame],
                 matches: Sequence[FrameMatch]) -> dict | None:
    """Lee 2013 eq. 6: e = Σ_{i=1}^{16} ‖x_i − g_i‖ (metres, a sum over the vertices)
    for every matched pair whose track has vertices; averaged per vehicle, then
    over vehicles.  None when no matched track carries vertices.

    Where the ground truth gives the vehicle's pose and shape and the track its own, eq. 6
    is also split into its **pose part** (the true shape at the track's pose: e_pose =
    Σ ‖V(s_true, p_track)_i − g_i‖) and its **shape part** (the track's shape at the true
    pose: e_shape = Σ ‖V(s_track, p_true)_i − g_i‖), per vehicle; and eq. 6 is binned by
    the vehicle's size in the image (the long side of its visible box, :data:`SIZE_BINS_PX`)."""
    per_vehicle: dict[int, list[float]] = {}
    pose_part: dict[int, list[float]] = {}
    shape_part: dict[int, list[float]] = {}
    per_state: dict[int, list[float]] = {s: [] for s in range(len(OCCLUSION_STATES))}
    per_size: dict[str, list[float]] = {}
    per_frame = []
    for g, tf, fm in zip(gt_frames, track_frames, matches):
        errs = []
        for row, ti in fm.pairs.items():
            t = tf.tracks[ti]
            V = t.vertices_world
            G = g.vertices_world[row]
            if V is None or not np.all(np.isfinite(G)):
                continue
            e = float(np.linalg.norm(V - G, axis=1).sum())  # eq. 6
            vid = int(g.ids[row])
            errs.append(e)
            per_vehicle.setdefault(vid, []).append(e)
            per_state[int(g.occlusion[row])].append(e)
            per_size.setdefault(_size_bin(g.bbox_visible[row]), []).append(e)
            if g.poses is None or g.shapes is None or t.pose is None or t.shape is None:
                continue
            p_true, s_true = g.poses[row], g.shapes[row]
            if not (np.all(np.isfinite(p_true)) and np.all(np.isfinite(s_true))):
                continue
            p_track = np.array([t.pose.x, t.pose.y, t.pose.yaw])
            s_track = t.shape.as_array()
            # V(s_true, p_track) and V(s_track, p_true): each error alone
            Vp, Vs = vertices_world_batch(np.stack([s_true, s_track]), np.stack([p_track, p_true]))
            pose_part.setdefault(vid, []).append(float(np.linalg.norm(Vp - G, axis=1).sum()))
            shape_part.setdefault(vid, []).append(float(np.linalg.norm(Vs - G, axis=1).sum()))
        per_frame.append(float(np.mean(errs)) if errs else None)
    if not per_vehicle:
        return None
    means = [float(np.mean(v)) for v in per_vehicle.values()]
    order = [lab for lab in SIZE_LABELS + ("hidden",) if lab in per_size]
    return {
        "mean_per_vehicle_m": float(np.mean(means)),
        "vehicles": len(means),
        "pairs": int(sum(len(v) for v in per_vehicle.values())),
        "by_vehicle_m": {str(k): float(np.mean(v)) for k, v in sorted(per_vehicle.items())},
        "by_occlusion_m": {OCCLUSION_STATES[s]: (float(np.mean(v)) if v else None) for s, v in per_state.items()},
        "pose_part_by_vehicle_m": {str(k): _mean_or_none(pose_part.get(k, [])) for k in sorted(per_vehicle)},
        "shape_part_by_vehicle_m": {str(k): _mean_or_none(shape_part.get(k, [])) for k in sorted(per_vehicle)},
        "by_size_m": {lab: {"pairs": len(per_size[lab]), "mean_m": float(np.mean(per_size[lab]))} for lab in order},
        "per_frame_m": per_frame,
    }


def type_accuracy(gt_frames: Sequence[GTFrame], track_frames: Sequence[TrackFrame],
                  matches: Sequence[FrameMatch]) -> dict | None:
    """Fraction of the matched pairs whose track's vehicle type is the ground truth's,
    over the pairs whose track states a type (and whose ground truth has one); also
    per vehicle (the type most often given it).  None when no track states a type."""
    right = total = 0
    given: dict[int, dict[str, int]] = {}
    truth: dict[int, str] = {}
    for g, tf, fm in zip(gt_frames, track_frames, matches):
        for row, ti in fm.pairs.items():
            t = getattr(tf.tracks[ti], "type", None)
            gt_type = g.types[row] if row < len(g.types) else ""
            if t is None or not gt_type:
                continue
            total += 1
            right += int(t == gt_type)
            vid = int(g.ids[row])
            truth[vid] = gt_type
            given.setdefault(vid, {})[t] = given.setdefault(vid, {}).get(t, 0) + 1
    if total == 0:
        return None
    majority = {v: max(c, key=c.__getitem__) for v, c in given.items()}
    return {"accuracy": right / total, "pairs": total,
            "vehicles_right": sum(majority[v] == truth[v] for v in majority), "vehicles": len(majority),
            "by_vehicle": {str(v): {"truth": truth[v], "given": majority[v]} for v in sorted(majority)}}


def occlusion_confusion(gt_frames: Sequence[GTFrame], track_frames: Sequence[TrackFrame],
                        matches: Sequence[FrameMatch]) -> dict | None:
    """Confusion matrix (rows: ground truth, columns: method) of the occlusion
    state over matched pairs whose track states one.  None when no track does."""
    n = len(OCCLUSION_STATES)
    M = np.zeros((n, n), dtype=np.int64)
    for g, tf, fm in zip(gt_frames, track_frames, matches):
        for row, ti in fm.pairs.items():
            occ = tf.tracks[ti].occlusion
            if occ is not None:
                M[int(g.occlusion[row]), OCCLUSION_STATES.index(occ)] += 1
    if M.sum() == 0:
        return None
    return {"labels": list(OCCLUSION_STATES), "matrix": M.tolist(), "accuracy": float(np.trace(M) / M.sum())}
