"""The evaluation wrapper on tiny hand-scored sequences."""
import numpy as np
import pytest

from tracker.eval import EvalError, evaluate_frames, sequence_data, trackeval_metrics
from tracker.eval.groundtruth import GroundTruth, GTFrame
from tracker.eval.matching import match_frames, occlusion_confusion, reid_after_total_occlusion, vertex_error
from tracker.io import TrackFrame
from tracker.track import Track

A, B, FP = [0, 0, 10, 10], [20, 0, 30, 10], [50, 50, 60, 60]
STATE = {"normal": 0, "partial": 1, "total": 2}


def gt_frame(k, vehicles):
    """vehicles: list of (id, visible box or None, amodal box, state)."""
    n = len(vehicles)
    nan4 = [np.nan] * 4
    return GTFrame(k, np.array([v[0] for v in vehicles], dtype=np.int64),
                   np.array([v[1] if v[1] is not None else nan4 for v in vehicles], float).reshape(n, 4),
                   np.array([v[2] for v in vehicles], float).reshape(n, 4),
                   np.array([STATE[v[3]] for v in vehicles], dtype=np.int64),
                   np.ones(n), np.full((n, 16, 3), np.nan))


def frames_of(lists):
    return [TrackFrame(k, tuple(Track(i, tuple(b)) for i, b in ts)) for k, ts in enumerate(lists)]


def toy():
    """2 vehicles A, B over 5 frames; tracks 1 ↔ A and 2 ↔ B for frames 0–2, swapped in
    frames 3–4; B missed in frame 4, where track 3 is a false positive."""
    gt = [gt_frame(k, [(1, A, A, "normal"), (2, B, B, "normal")]) for k in range(5)]
    tr = frames_of([[(1, A), (2, B)]] * 3 + [[(1, B), (2, A)], [(2, A), (3, FP)]])
    return gt, tr


def test_hand_scored_toy_sequence():
    # Worked by hand (every matched IoU is exactly 1, so every α threshold agrees):
    #   GT dets 10, tracker dets 10, TP 9, FN 1 (B, frame 4), FP 1 (track 3).
    #   CLEAR: IDSW 2 (both vehicles change track in frame 3);
    #          MOTA = 1 − (FN + FP + IDSW)/GT = 1 − 4/10 = 0.6.
    #   Identity: pair counts (A,1)=3 (A,2)=2 (B,2)=3 (B,1)=1; best one-to-one A↔1, B↔2
    #          → IDTP 6; IDF1 = 2·6 / (10 + 10) = 0.6.
    #   HOTA: DetA = TP / (TP + FN + FP) = 9/11.
    #     A(c) = TPA / (TPA + FNA + FPA) for each TP's pair (|A| = |B| = 5 dets, |1| = 4, |2| = 5):
    #       (A,1): 3/(3+2+1) = 1/2 ×3 TPs;  (B,2): 3/(3+2+2) = 3/7 ×3;
    #       (B,1): 1/(1+4+3) = 1/8 ×1;     (A,2): 2/(2+3+3) = 1/4 ×2.
    #     AssA = (3/2 + 9/7 + 1/8 + 1/2) / 9 = 0.378968;  HOTA = √(9/11 · 0.378968) = 0.556835.
    gt, tr = toy()
    m = trackeval_metrics(sequence_data(gt, tr))
    assert (m["TP"], m["FN"], m["FP"], m["IDSW"]) == (9, 1, 1, 2)
    assert m["MOTA"] == pytest.approx(0.6)
    assert m["IDF1"] == pytest.approx(0.6)
    assert m["DetA"] == pytest.approx(9 / 11)
    assert m["AssA"] == pytest.approx((3 / 2 + 9 / 7 + 1 / 8 + 1 / 2) / 9)
    assert m["HOTA"] == pytest.approx(np.sqrt(9 / 11 * (3 / 2 + 9 / 7 + 1 / 8 + 1 / 2) / 9))
    assert m["HOTA"] == pytest.approx(0.556835, abs=1e-6)


def test_totally_occluded_vehicle_is_dont_care():
    # A is totally occluded in frame 1. A track reported at its amodal box there is
    # not a false positive; not reporting it is not a miss.
    gt = [gt_frame(0, [(1, A, A, "normal")]), gt_frame(1, [(1, None, A, "total")]), gt_frame(2, [(1, A, A, "normal")])]
    with_box = trackeval_metrics(sequence_data(gt, frames_of([[(1, A)], [(1, A)], [(1, A)]])))
    without = trackeval_metrics(sequence_data(gt, frames_of([[(1, A)], [], [(1, A)]])))
    for m in (with_box, without):
        assert (m["gt_dets"], m["TP"], m["FP"], m["FN"], m["MOTA"]) == (2, 2, 0, 0, 1.0)
    # a box elsewhere is still a false positive
    m = trackeval_metrics(sequence_data(gt, frames_of([[(1, A)], [(1, FP)], [(1, A)]])))
    assert m["FP"] == 1


def test_split_by_state_scores_only_that_state():
    gt = [gt_frame(0, [(1, A, A, "normal"), (2, B, B, "partial")]),
          gt_frame(1, [(1, A, A, "normal"), (2, B, B, "partial")])]
    tr = frames_of([[(1, A)], [(1, A)]])  # B never found
    res = evaluate_frames(GroundTruth("gt", tuple(gt)), tr)
    assert res["by_occlusion"]["normal"]["recall"] == 1.0
    assert res["by_occlusion"]["partial"]["recall"] == 0.0
    assert res["by_occlusion"]["total"] == {"gt_dets": 0}


@pytest.mark.parametrize("ids_after, outcome", [
    (7, "same id"),  # the id came back
    (8, "new id"),  # a new track took over
    (None, "not found after"),  # nothing matched after the episode
])
def test_reid_after_total_occlusion(ids_after, outcome):
    states = ["normal", "normal", "total", "total", "normal", "normal"]
    gt = [gt_frame(k, [(1, None if s == "total" else A, A, s)]) for k, s in enumerate(states)]
    lists = [[(7, A)], [(7, A)], [], [], [], []]
    if ids_after is not None:
        lists[4] = lists[5] = [(ids_after, A)]
    tr = frames_of(lists)
    r = reid_after_total_occlusion(gt, tr, match_frames(gt, tr))
    assert r["episodes"] == 1 and r["scored"] == 1
    assert r["details"][0]["outcome"] == outcome
    assert r["details"][0]["first_frame"] == 2 and r["details"][0]["last_frame"] == 3
    assert r["reidentified"] == (1 if outcome == "same id" else 0)


def test_occlusion_at_the_start_is_not_an_episode():
    states = ["total", "normal", "normal"]
    gt = [gt_frame(k, [(1, None if s == "total" else A, A, s)]) for k, s in enumerate(states)]
    tr = frames_of([[(1, A)]] * 3)
    assert reid_after_total_occlusion(gt, tr, match_frames(gt, tr))["episodes"] == 0


def test_vertex_error_is_a_sum_over_vertices():
    g = gt_frame(0, [(1, A, A, "normal")])
    G = np.zeros((16, 3))
    g.vertices_world[0] = G
    # every vertex 0.1 m off along x → eq. 6: 16 × 0.1 = 1.6 m
    tr = [TrackFrame(0, (Track(1, tuple(A), vertices_world=G + [0.1, 0, 0]),))]
    v = vertex_error([g], tr, match_frames([g], tr))
    assert v["mean_per_vehicle_m"] == pytest.approx(1.6)
    assert v["by_occlusion_m"]["normal"] == pytest.approx(1.6) and v["by_occlusion_m"]["total"] is None


def test_vertex_error_absent_for_2d_tracks():
    gt, tr = toy()
    assert vertex_error(gt, tr, match_frames(gt, tr)) is None


def test_occlusion_confusion_matrix():
    gt = [gt_frame(0, [(1, A, A, "normal"), (2, B, B, "partial")]), gt_frame(1, [(1, None, A, "total")])]
    tr = [TrackFrame(0, (Track(1, tuple(A), occlusion="normal"), Track(2, tuple(B), occlusion="normal"))),
          TrackFrame(1, (Track(1, tuple(A), occlusion="total"),))]
    c = occlusion_confusion(gt, tr, match_frames(gt, tr))
    assert c["matrix"] == [[1, 0, 0], [1, 0, 0], [0, 0, 1]]
    assert c["accuracy"] == pytest.approx(2 / 3)


def test_frame_count_mismatch_is_an_error():
    gt, tr = toy()
    with pytest.raises(EvalError, match=r"tracks.jsonl: 4 frames, but gt has 5"):
        evaluate_frames(GroundTruth("gt", tuple(gt)), tr[:4], "tracks.jsonl")


def test_reid_looks_back_past_unmatched_partial_frames():
    # matched as id 7 in frame 0, unmatched while fading (partial), hidden, then matched as 7 again
    states = ["normal", "partial", "partial", "total", "partial", "normal"]
    gt = [gt_frame(k, [(1, None if s == "total" else A, A, s)]) for k, s in enumerate(states)]
    tr = frames_of([[(7, A)], [], [], [], [], [(7, A)]])
    r = reid_after_total_occlusion(gt, tr, match_frames(gt, tr))
    assert (r["scored"], r["reidentified"]) == (1, 1)
    assert reid_after_total_occlusion(gt, tr, match_frames(gt, tr), window=1)["scored"] == 0
