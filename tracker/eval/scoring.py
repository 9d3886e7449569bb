"""HOTA, CLEAR and Identity metrics from TrackEval, on box IoU.

TrackEval's metric classes are called directly on one per-sequence data dict
(``num_timesteps``, ``num_gt_ids``, ``num_tracker_ids``, ``gt_ids``,
``tracker_ids``, ``similarity_scores``, ``num_gt_dets``, ``num_tracker_dets``).

Which ground-truth boxes are scored (docs/evaluation.md):

- a vehicle whose occlusion state is in ``scope`` is an expected detection,
  scored against ``bbox_visible`` (``bbox_amodal`` for a totally occluded one,
  which has no visible box) — the default scope is {normal, partial};
- every other listed vehicle is *don't care*: a track box matching it
  (Hungarian on IoU ≥ 0.5, as MOTChallenge treats distractors) is removed
  before scoring, so reporting a hidden vehicle where it is is never a false
  positive, and missing it is never a miss.

Which track boxes are scored: every track's, except — where the scope leaves totally occluded
vehicles out — a track whose own ``occlusion`` is ``"total"``: a method that says it sees
nothing of the vehicle claims no visible box (its box is where it predicts the hidden vehicle,
scored in the ``total`` split); it is neither a false positive where it is wrong nor a hit
where a part of the vehicle shows (a miss).  tracks.txt leaves those rows out too
(:func:`tracker.io.write_tracks`), so TrackEval reads the same boxes.
"""
from __future__ import annotations

import contextlib
import io
from typing import Iterable, Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..association import box_iou
from ..io import TrackFrame
from ..track import OCCLUSION_STATES, claims_visible_box
from .groundtruth import GTFrame

with contextlib.redirect_stdout(io.StringIO()):  # TrackEval prints about optional datasets on import
    from trackeval.metrics import CLEAR, HOTA, Identity

__all__ = ["IOU_THRESHOLD", "sequence_data", "trackeval_metrics", "DEFAULT_SCOPE"]

IOU_THRESHOLD = 0.5
DEFAULT_SCOPE: tuple[str, ...] = ("normal", "partial")


def _match(sim: np.ndarray, threshold: float) -> list[tuple[int, int]]:
    """Hungarian maximum-similarity matching keeping pairs with sim ≥ threshold."""
    if sim.size == 0:
        return []
    rows, cols = linear_sum_assignment(-np.where(sim >= threshold, sim, 0.0))
    return [(int(r), int(c)) for r, c in zip(rows, cols) if sim[r, c] >= threshold]


def sequence_data(gt_frames: Sequence[GTFrame], track_frames: Sequence[TrackFrame],
                  scope: Iterable[str] = DEFAULT_SCOPE, min_visible_fraction: float = 0.0) -> dict:
    """The TrackEval per-sequence data dict for the vehicles whose state is in ``scope``.

    ``min_visible_fraction``: a vehicle in scope but less visible than this is
    don't care too (0 keeps every visible one).
    """
    scope_codes = [OCCLUSION_STATES.index(s) for s in scope]
    claims_box = (lambda t: True) if "total" in scope else claims_visible_box
    gt_ids_t, tr_ids_t, sims = [], [], []
    for g, tf in zip(gt_frames, track_frames):
        tracks = [t for t in tf.tracks if claims_box(t)]
        boxes = g.scoring_boxes()
        has_box = np.all(np.isfinite(boxes), axis=1)
        in_scope = np.isin(g.occlusion, scope_codes) & has_box
        in_scope &= ~(g.visible_fraction < min_visible_fraction)
        dont_care = has_box & ~in_scope
        tb = np.array([t.bbox for t in tracks], dtype=float).reshape(-1, 4)
        tids = np.array([t.id for t in tracks], dtype=np.int64)
        # remove track boxes matched to don't-care vehicles (matched jointly with the scored ones)
        cand = np.nonzero(in_scope | dont_care)[0]
        sim_all = box_iou(boxes[cand], tb)
        drop = [c for r, c in _match(sim_all, IOU_THRESHOLD) if dont_care[cand[r]]]
        keep = np.setdiff1d(np.arange(len(tids)), drop)
        sel = np.nonzero(in_scope)[0]
        gt_ids_t.append(g.ids[sel])
        tr_ids_t.append(tids[keep])
        sims.append(box_iou(boxes[sel], tb[keep]))
    # TrackEval wants ids 0 … n−1
    gt_u = np.unique(np.concatenate(gt_ids_t)) if gt_ids_t else np.zeros(0, np.int64)
    tr_u = np.unique(np.concatenate(tr_ids_t)) if tr_ids_t else np.zeros(0, np.int64)
    return {
        "num_timesteps": len(gt_ids_t),
        "num_gt_ids": int(gt_u.size),
        "num_tracker_ids": int(tr_u.size),
        "gt_ids": [np.searchsorted(gt_u, a).astype(int) for a in gt_ids_t],
        "tracker_ids": [np.searchsorted(tr_u, a).astype(int) for a in tr_ids_t],
        "similarity_scores": sims,
        "num_gt_dets": int(sum(a.size for a in gt_ids_t)),
        "num_tracker_dets": int(sum(a.size for a in tr_ids_t)),
        "gt_id_values": gt_u,
        "tracker_id_values": tr_u,
        "seq": "sequence",
    }


def _f(x) -> float:
    return float(np.mean(x))


def trackeval_metrics(data: dict) -> dict:
    """HOTA (averaged over TrackEval's α thresholds), CLEAR and Identity of one sequence."""
    quiet = {"PRINT_CONFIG": False, "THRESHOLD": IOU_THRESHOLD}
    hota = HOTA().eval_sequence(data)
    clear = CLEAR(dict(quiet)).eval_sequence(data)
    ident = Identity(dict(quiet)).eval_sequence(data)
    return {
        "HOTA": _f(hota["HOTA"]), "DetA": _f(hota["DetA"]), "AssA": _f(hota["AssA"]), "LocA": _f(hota["LocA"]),
        "DetRe": _f(hota["DetRe"]), "DetPr": _f(hota["DetPr"]),
        "MOTA": float(clear["MOTA"]), "MOTP": float(clear["MOTP"]), "IDSW": int(clear["IDSW"]),
        "Frag": int(clear["Frag"]), "MT": int(clear["MT"]), "PT": int(clear["PT"]), "ML": int(clear["ML"]),
        "TP": int(clear["CLR_TP"]), "FN": int(clear["CLR_FN"]), "FP": int(clear["CLR_FP"]),
        "recall": float(clear["CLR_Re"]), "precision": float(clear["CLR_Pr"]),
        "IDF1": float(ident["IDF1"]), "IDR": float(ident["IDR"]), "IDP": float(ident["IDP"]),
        "gt_dets": data["num_gt_dets"], "tracker_dets": data["num_tracker_dets"], "gt_ids": data["num_gt_ids"],
        "tracker_ids": data["num_tracker_ids"],
    }
