"""The evaluation wrapper on tiny hand-scored sequences; `tracker eval` on files and its report."""
import json

import numpy as np
import pytest

from tracker.eval import EvalError, evaluate, evaluate_frames, metrics_table, sequence_data, trackeval_metrics
from tracker.eval.groundtruth import GroundTruth, GTFrame
from tracker.eval.matching import match_frames, occlusion_confusion, reid_after_total_occlusion, vertex_error
from tracker.io import TrackFrame, write_tracks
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


def test_a_track_that_says_its_vehicle_is_totally_hidden_claims_no_box():
    # frame 1: the method says vehicle 1 is totally hidden, with its predicted box elsewhere (FP's place);
    # frame 2: it says so of a vehicle that shows — a miss, not a hit
    gt = [gt_frame(0, [(1, A, A, "normal")]), gt_frame(1, [(1, None, A, "total")]), gt_frame(2, [(1, A, A, "normal")])]
    tr = [TrackFrame(0, (Track(1, tuple(A), occlusion="normal"),)), TrackFrame(1, (Track(1, tuple(FP), occlusion="total"),)),
          TrackFrame(2, (Track(1, tuple(A), occlusion="total"),))]
    m = trackeval_metrics(sequence_data(gt, tr))
    assert (m["gt_dets"], m["TP"], m["FP"], m["FN"]) == (2, 1, 0, 1)
    # the same boxes without the claim: a false positive in frame 1, a hit in frame 2
    plain = trackeval_metrics(sequence_data(gt, frames_of([[(1, A)], [(1, FP)], [(1, A)]])))
    assert (plain["TP"], plain["FP"], plain["FN"]) == (2, 1, 0)
    # the total split scores the predicted box of the hidden vehicle
    at_a = [tr[0], TrackFrame(1, (Track(1, tuple(A), occlusion="total"),)), tr[2]]
    assert trackeval_metrics(sequence_data(gt, at_a, scope=("total",)))["TP"] == 1
    assert trackeval_metrics(sequence_data(gt, tr, scope=("total",)))["TP"] == 0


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


def _true_vehicle():
    from synth.vehicle import Pose, preset, vertices_world
    shape, pose = preset("sedan"), Pose(3.0, -1.75, 0.3)
    return shape, pose, vertices_world(shape, pose)


def test_vertex_error_splits_into_its_pose_and_shape_parts():
    from dataclasses import replace
    from synth.vehicle import Pose, vertices_world
    shape, pose, G = _true_vehicle()
    g = gt_frame(0, [(1, A, A, "normal")])
    g.vertices_world[0] = G
    g = replace(g, poses=np.array([[pose.x, pose.y, pose.yaw]]), shapes=shape.as_array()[None])
    moved = Pose(pose.x + 0.1, pose.y, pose.yaw)  # the pose 0.1 m off, the true shape
    longer = replace(shape, length=1.1 * shape.length)  # the shape off, the true pose
    for track_shape, track_pose, pose_part, shape_part in ((shape, moved, 1.6, 0.0), (longer, pose, 0.0, None)):
        V = vertices_world(track_shape, track_pose)
        tr = [TrackFrame(0, (Track(1, tuple(A), pose=track_pose, shape=track_shape, vertices_world=V),))]
        v = vertex_error([g], tr, match_frames([g], tr))
        e = float(np.linalg.norm(V - G, axis=1).sum())
        assert v["pose_part_by_vehicle_m"]["1"] == pytest.approx(pose_part, abs=1e-9)
        assert v["shape_part_by_vehicle_m"]["1"] == pytest.approx(e if shape_part is None else shape_part, abs=1e-9)
        assert v["by_vehicle_m"]["1"] == pytest.approx(e)
    assert e > 0.1  # the longer shape is off by more than nothing


def test_vertex_error_by_size_bins_the_visible_box_long_side():
    g = gt_frame(0, [(1, [0, 0, 10, 5], [0, 0, 10, 5], "normal"), (2, [50, 50, 80, 100], [50, 50, 80, 100], "normal"),
                     (3, None, [200, 0, 300, 50], "total")])
    g.vertices_world[:] = 0.0
    off = np.zeros((16, 3)) + [0.1, 0, 0]
    tr = [TrackFrame(0, tuple(Track(i, tuple(b), vertices_world=off) for i, b in
                              ((1, [0, 0, 10, 5]), (2, [50, 50, 80, 100]), (3, [200, 0, 300, 50]))))]
    v = vertex_error([g], tr, match_frames([g], tr))
    assert list(v["by_size_m"]) == ["0–15 px", "40–80 px", "hidden"]  # long sides 10 and 50 px; 3 has no visible box
    assert all(b["pairs"] == 1 and b["mean_m"] == pytest.approx(1.6) for b in v["by_size_m"].values())
    assert v["pose_part_by_vehicle_m"] == {"1": None, "2": None, "3": None}  # no true pose and shape given


def test_ground_truth_pose_and_shape_are_read_and_checked(tmp_path):
    from tracker.eval.groundtruth import read_ground_truth
    shape, pose, G = _true_vehicle()
    veh = {"id": 1, "bbox_visible": A, "occlusion": "normal", "pose": {"x": pose.x, "y": pose.y, "yaw": pose.yaw},
           "shape": {k: getattr(shape, k) for k in shape.__dataclass_fields__}}
    (tmp_path / "ground_truth.jsonl").write_text(json.dumps({"frame": 0, "vehicles": [veh, {**veh, "id": 2, "pose": None,
                                                                                             "shape": None}]}) + "\n")
    g = read_ground_truth(tmp_path).frames[0]
    assert np.allclose(g.poses[0], [pose.x, pose.y, pose.yaw]) and np.allclose(g.shapes[0], shape.as_array())
    assert np.isnan(g.poses[1]).all() and np.isnan(g.shapes[1]).all()
    bad = {**veh, "shape": {k: v for k, v in veh["shape"].items() if k != "roof_height"}}
    (tmp_path / "ground_truth.jsonl").write_text(json.dumps({"frame": 0, "vehicles": [bad]}) + "\n")
    with pytest.raises(EvalError, match=r"ground_truth.jsonl.*vehicles\[0\]\.shape.*roof_height"):
        read_ground_truth(tmp_path)
    (tmp_path / "ground_truth.jsonl").write_text(json.dumps({"frame": 0, "vehicles": [{**veh, "pose": [1, 2]}]}) + "\n")
    with pytest.raises(EvalError, match=r"vehicles\[0\]\.pose: expected \{x, y, yaw\}"):
        read_ground_truth(tmp_path)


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


@pytest.mark.parametrize("track_box, iou, matched", [
    ([0, 0, 10, 4.5], 0.45, False),  # below the threshold: one miss and one false positive
    ([0, 0, 10, 5.0], 0.50, True),  # at the threshold: a match (IoU ≥ 0.5)
    ([0, 0, 10, 5.5], 0.55, True),  # above it
    ([0, 0, 10, 4.9], 0.49, False),  # just below
])
def test_iou_near_the_threshold(track_box, iou, matched):
    gt = [gt_frame(0, [(1, A, A, "normal")])]
    tr = frames_of([[(1, track_box)]])
    m = trackeval_metrics(sequence_data(gt, tr))
    assert (m["TP"], m["FN"], m["FP"]) == ((1, 0, 0) if matched else (0, 1, 1))
    (fm,) = match_frames(gt, tr)
    assert fm.pairs == ({0: 0} if matched else {})
    if matched:
        assert fm.ious[0] == pytest.approx(iou)
        assert m["MOTP"] == pytest.approx(iou) and m["LocA"] > 0
    res = evaluate_frames(GroundTruth("gt", tuple(gt)), tr)
    assert res["per_frame"]["matched"] == [int(matched)]
    assert res["per_frame"]["mean_iou"] == ([pytest.approx(iou)] if matched else [None])


def test_a_partial_vehicle_is_scored_by_its_visible_box():
    # half of a 25-px-long vehicle is hidden: visible box [0, 0, 10, 10], amodal [0, 0, 25, 10]
    # (IoU between them 0.4, below the threshold).  A track at the visible box is a hit; one
    # at the amodal box is a miss and a false positive.
    amodal = [0, 0, 25, 10]
    gt = [gt_frame(k, [(1, A, amodal, "partial")]) for k in range(2)]
    at_visible = trackeval_metrics(sequence_data(gt, frames_of([[(1, A)]] * 2)))
    at_amodal = trackeval_metrics(sequence_data(gt, frames_of([[(1, amodal)]] * 2)))
    assert (at_visible["TP"], at_visible["FN"], at_visible["FP"]) == (2, 0, 0)
    assert (at_amodal["TP"], at_amodal["FN"], at_amodal["FP"]) == (0, 2, 2)
    fm = match_frames(gt, frames_of([[(1, A)]] * 2))
    assert [f.pairs for f in fm] == [{0: 0}, {0: 0}]
    assert match_frames(gt, frames_of([[(1, amodal)]] * 2))[0].pairs == {}
    # a totally occluded vehicle has no visible box: it is matched by its amodal one
    hidden = [gt_frame(0, [(1, None, amodal, "total")])]
    assert match_frames(hidden, frames_of([[(1, amodal)]]))[0].pairs == {0: 0}


def test_reid_id_before_is_the_last_matched_id():
    # the vehicle is tracked as 5, then as 7 (an id switch before the occlusion), hidden,
    # then seen again as 7: re-identified, with 7 as the id before
    states = ["normal", "normal", "normal", "normal", "total", "total", "normal", "normal"]
    gt = [gt_frame(k, [(1, None if s == "total" else A, A, s)]) for k, s in enumerate(states)]
    tr = frames_of([[(5, A)], [(5, A)], [(7, A)], [(7, A)], [], [], [(7, A)], [(7, A)]])
    r = reid_after_total_occlusion(gt, tr, match_frames(gt, tr))
    (e,) = r["details"]
    assert (e["id_before"], e["id_after"], e["outcome"]) == (7, 7, "same id")
    assert (r["scored"], r["reidentified"], r["rate"]) == (1, 1, 1.0)
    # and after the occlusion it is the first matched id that counts
    tr2 = frames_of([[(5, A)], [(5, A)], [(7, A)], [(7, A)], [], [], [(9, A)], [(7, A)]])
    (e2,) = reid_after_total_occlusion(gt, tr2, match_frames(gt, tr2))["details"]
    assert (e2["id_before"], e2["id_after"], e2["outcome"]) == (7, 9, "new id")


def test_vertex_error_per_vehicle_state_and_frame():
    # two vehicles over two frames; errors summed over the 16 vertices (eq. 6), averaged
    # per vehicle, then over vehicles; frames without a 3-D pair read None
    g0 = gt_frame(0, [(1, A, A, "normal"), (2, B, B, "partial")])
    g1 = gt_frame(1, [(1, A, A, "partial"), (2, B, B, "partial")])
    g2 = gt_frame(2, [(1, A, A, "normal")])
    for g in (g0, g1, g2):
        g.vertices_world[:] = 0.0
    off = lambda d: np.zeros((16, 3)) + [d, 0, 0]  # noqa: E731
    tr = [TrackFrame(0, (Track(1, tuple(A), vertices_world=off(0.1)), Track(2, tuple(B), vertices_world=off(0.2)))),
          TrackFrame(1, (Track(1, tuple(A), vertices_world=off(0.3)), Track(2, tuple(B)))),
          TrackFrame(2, (Track(1, tuple(A)),))]
    v = vertex_error([g0, g1, g2], tr, match_frames([g0, g1, g2], tr))
    e1, e2 = 16 * (0.1 + 0.3) / 2, 16 * 0.2  # vehicle means
    assert v["by_vehicle_m"] == {"1": pytest.approx(e1), "2": pytest.approx(e2)}
    assert v["mean_per_vehicle_m"] == pytest.approx((e1 + e2) / 2)
    assert (v["vehicles"], v["pairs"]) == (2, 3)
    assert v["by_occlusion_m"] == {"normal": pytest.approx(1.6), "partial": pytest.approx((3.2 + 4.8) / 2),
                                   "total": None}
    assert v["per_frame_m"] == [pytest.approx((1.6 + 3.2) / 2), pytest.approx(4.8), None]


def test_occlusion_confusion_absent_without_states():
    gt, tr = toy()
    assert occlusion_confusion(gt, tr, match_frames(gt, tr)) is None


def test_evaluation_result_table_and_files(tmp_path):

    from tracker.eval import metrics_table, write_metrics

    gt, tr = toy()
    res = evaluate_frames(GroundTruth("gt.jsonl", tuple(gt)), tr, "toy", min_visible_fraction=0.0)
    assert res["frames"] == 5 and res["tracks"] == "toy" and res["ground_truth"] == "gt.jsonl"
    assert res["scoring"]["iou_threshold"] == 0.5 and res["scoring"]["scored_box"] == "bbox_visible"
    assert res["overall"]["MOTA"] == pytest.approx(0.6)
    assert res["by_occlusion"]["normal"]["gt_dets"] == 10 and res["by_occlusion"]["partial"] == {"gt_dets": 0}
    assert set(res["by_occlusion"]["normal"]) == {"gt_dets", "recall", "IDSW", "Frag", "IDR", "DetRe", "AssA"}
    assert res["per_frame"] == {"gt_visible": [2] * 5, "matched": [2, 2, 2, 2, 1], "tracks": [2, 2, 2, 2, 2],
                                "mean_iou": [1.0] * 5, "vertex_error_m": None}
    assert res["vertex_error"] is None and res["occlusion_confusion"] is None
    table = metrics_table(res)
    assert table.startswith("# Evaluation of toy\n")
    assert "| 0.600 |" in table and "5 frames" in table and "not applicable (the method outputs no 3-D" in table
    assert "0 episode(s), 0 scored, 0 with the same id back (rate –)" in table
    out = write_metrics(dict(res, extra=float("nan"), n=np.int64(3)), tmp_path / "m")
    back = json.loads(out.read_text())
    assert out.name == "metrics.json" and back["extra"] is None and back["n"] == 3
    assert back["overall"]["MOTA"] == pytest.approx(0.6)
    assert (tmp_path / "m" / "metrics.md").read_text() == metrics_table(dict(res, extra=None, n=3)) + "\n"
    assert sorted(p.name for p in (tmp_path / "m").iterdir()) == ["manifest.json", "metrics.json", "metrics.md"]


def test_min_visible_fraction_makes_faint_vehicles_dont_care():
    # B is barely visible (fraction 0.1): with min_visible_fraction 0.2 it is don't care,
    # so missing it is no miss and a box on it no false positive
    gt = [GTFrame(0, np.array([1, 2]), np.array([A, B], float), np.array([A, B], float), np.array([0, 1]),
                  np.array([1.0, 0.1]), np.full((2, 16, 3), np.nan))]
    missed = frames_of([[(1, A)]])
    hit = frames_of([[(1, A), (2, B)]])
    for tr in (missed, hit):
        m = trackeval_metrics(sequence_data(gt, tr, min_visible_fraction=0.2))
        assert (m["gt_dets"], m["TP"], m["FN"], m["FP"]) == (1, 1, 0, 0)
    m = trackeval_metrics(sequence_data(gt, missed))
    assert (m["gt_dets"], m["TP"], m["FN"]) == (2, 1, 1)
    res = evaluate_frames(GroundTruth("gt", tuple(gt)), missed, min_visible_fraction=0.2)
    assert res["overall"]["recall"] == 1.0 and res["scoring"]["min_visible_fraction"] == 0.2


# -- `tracker eval` end to end on files (evaluate()), and its Markdown report, pinned --------


def write_gt(run, n=4):
    """Vehicles 1 (box A) and 2 (box B) in every frame; 2 totally occluded in frame 1."""
    run.mkdir()
    with open(run / "ground_truth.jsonl", "w") as f:
        for k in range(n):
            hidden = k == 1
            f.write(json.dumps({"frame": k, "vehicles": [
                {"id": 1, "bbox_visible": A, "bbox_amodal": A, "occlusion": "normal", "visible_fraction": 1.0},
                {"id": 2, "bbox_visible": None if hidden else B, "bbox_amodal": B,
                 "occlusion": "total" if hidden else "normal", "visible_fraction": 0.0 if hidden else 1.0},
            ]}) + "\n")
    return run


def run_tracks(n=4):
    # track 7 on A throughout; B found by track 8, then by track 9 after its occlusion
    return [TrackFrame(k, (Track(7, tuple(A)),) + ((Track(8 if k == 0 else 9, tuple(B)),) if k != 1 else ()))
            for k in range(n)]


def test_evaluate_reads_the_run_the_tracks_and_run_json(tmp_path):
    run = write_gt(tmp_path / "run")
    out = tmp_path / "tracks"
    out.mkdir()
    write_tracks(out, run_tracks(), {"method": "m1", "fps": 120.5, "fps_with_decode": 80.25,
                                 "detections": {"detector": "oracle", "dir": "d", "uses_ground_truth": True}})
    for given, fmt in ((out, "tracks.jsonl"), (out / "tracks.jsonl", "tracks.jsonl"),
                       (out / "tracks.txt", "MOTChallenge text")):
        res = evaluate(run, given)
        assert res["tracks_format"] == fmt and res["tracks"] == str(given)
        assert res["ground_truth"] == str(run / "ground_truth.jsonl") and res["frames"] == 4
        assert (res["method"], res["fps"], res["fps_with_decode"]) == ("m1", 120.5, 80.25)
        assert res["detections"] == {"detector": "oracle", "dir": "d", "uses_ground_truth": True}
        # 7 visible boxes, all found; B's id changes across its occlusion
        assert (res["overall"]["TP"], res["overall"]["FP"], res["overall"]["FN"]) == (7, 0, 0)
        reid = res["reid_after_total_occlusion"]
        assert (reid["episodes"], reid["scored"], reid["reidentified"]) == (1, 1, 0)
        assert res["per_frame"]["gt_visible"] == [2, 1, 2, 2] and res["per_frame"]["tracks"] == [2, 1, 2, 2]
    # keyword arguments reach the evaluation
    assert evaluate(run, out, min_visible_fraction=0.5)["scoring"]["min_visible_fraction"] == 0.5


def test_evaluate_without_run_json_or_with_a_broken_one(tmp_path):
    run = write_gt(tmp_path / "run")
    out = tmp_path / "tracks"
    out.mkdir()
    write_tracks(out, run_tracks(), {"method": "m1"})
    res = evaluate(run, out)
    assert res["method"] == "m1" and res["fps"] is None and "detections" not in res
    (out / "run.json").write_text("{broken")
    assert "method" not in evaluate(run, out)
    (out / "run.json").write_text("[1, 2]")
    assert "method" not in evaluate(run, out)
    (out / "run.json").unlink()
    assert "method" not in evaluate(run, out) and "fps" not in evaluate(run, out)
    (out / "run.json").write_text(json.dumps({"method": "m", "detections": {}}))
    assert "detections" not in evaluate(run, out)


def test_evaluate_checks_the_fraction_before_reading_and_names_bad_tracks(tmp_path):
    with pytest.raises(EvalError, match="--min-visible-fraction"):
        evaluate(tmp_path / "nothing", tmp_path / "nothing", min_visible_fraction=1.5)
    run = write_gt(tmp_path / "run")
    bad = tmp_path / "t.jsonl"
    bad.write_text('{"frame": 3, "tracks": []}\n')
    with pytest.raises(EvalError, match="t.jsonl"):
        evaluate(run, bad)
    with pytest.raises(EvalError, match="not found"):
        evaluate(run, tmp_path / "missing.txt")
    # a MOT file is read with the ground truth's frame count: a row past it is an error
    mot = tmp_path / "t.txt"
    mot.write_text("5,1,1,1,10,10,1,-1,-1,-1\n")
    with pytest.raises(EvalError, match="t.txt"):
        evaluate(run, mot)


def test_default_min_visible_fraction_scores_every_visible_vehicle(tmp_path):
    from tracker.eval import evaluate_frames
    from tracker.eval.groundtruth import read_ground_truth
    run = write_gt(tmp_path / "run")
    res = evaluate_frames(read_ground_truth(run), run_tracks())
    assert res["scoring"]["min_visible_fraction"] == 0.0 and res["tracks"] == "tracks"
    assert res["scoring"] == {
        "similarity": "box IoU", "iou_threshold": 0.5, "scored_states": ["normal", "partial"],
        "scored_box": "bbox_visible",
        "dont_care": "totally occluded vehicles (bbox_amodal) and vehicles below min_visible_fraction",
        "min_visible_fraction": 0.0, "library": "TrackEval 1.3.0 (HOTA, CLEAR, Identity)"}


# -- the Markdown report ---------------------------------------------------------------
FULL = {
    "method": "kalman2d", "tracks": "t", "ground_truth": "runs/x/ground_truth.jsonl", "frames": 12,
    "scoring": {"scored_states": ["normal", "partial"]},
    "detections": {"detector": "oracle", "dir": "runs/x/detections/oracle", "uses_ground_truth": True},
    "overall": {"HOTA": 0.5, "DetA": 0.25, "AssA": 1.0, "MOTA": -0.125, "IDF1": 0.75, "IDSW": 2, "Frag": 1,
                "recall": 0.875, "precision": 1.0, "FP": 0, "FN": 3},
    "by_occlusion": {"normal": {"gt_dets": 9, "recall": 1.0, "IDSW": 0, "Frag": 0, "IDR": 1.0, "DetRe": 1.0,
                                "AssA": 1.0},
                     "partial": {"gt_dets": 3, "recall": 0.5, "IDSW": 2, "Frag": 1, "IDR": 0.25, "DetRe": 0.5,
                                 "AssA": 0.125},
                     "total": {"gt_dets": 0}},
    "reid_after_total_occlusion": {"episodes": 2, "scored": 1, "reidentified": 1, "rate": 1.0, "details": [
        {"vehicle": 3, "first_frame": 4, "last_frame": 6, "id_before": 5, "id_after": 5, "outcome": "same id"},
        {"vehicle": 4, "first_frame": 8, "last_frame": 9, "id_before": None, "id_after": 2,
         "outcome": "not matched before"}]},
    "vertex_error": {"mean_per_vehicle_m": 1.23456, "vehicles": 2, "pairs": 7,
                     "by_occlusion_m": {"normal": 0.5, "partial": None},
                     "by_vehicle_m": {"1": 0.5, "2": 1.96912}, "pose_part_by_vehicle_m": {"1": 0.4, "2": None},
                     "shape_part_by_vehicle_m": {"1": 0.2, "2": None},
                     "by_size_m": {"15–25 px": {"pairs": 3, "mean_m": 1.9}, "≥ 80 px": {"pairs": 4, "mean_m": 0.5}}},
    "occlusion_confusion": {"labels": ["normal", "partial", "total"], "matrix": [[3, 1, 0], [0, 2, 0], [0, 0, 1]],
                            "accuracy": 6 / 7},
    "fps": 250.04, "fps_with_decode": 99.96,
}

FULL_TABLE = """\
# Evaluation of kalman2d

ground truth: `runs/x/ground_truth.jsonl`, 12 frames; scored states normal, partial (totally occluded = don't care)

tracked on the detections of `oracle` in `runs/x/detections/oracle` — **made from the ground truth** (oracle: an evaluation tool; these figures measure tracking given detections of a known quality)

|   HOTA |   DetA |   AssA |   MOTA |   IDF1 |   IDSW |   Frag |   recall |   precision |   FP |   FN |
|--------|--------|--------|--------|--------|--------|--------|----------|-------------|------|------|
|    0.5 |   0.25 |      1 | -0.125 |   0.75 |      2 |      1 |    0.875 |           1 |    0 |    3 |

## By ground-truth occlusion state

| state   |   gt_dets | recall   | IDSW   | Frag   | IDR   | DetRe   | AssA   |
|---------|-----------|----------|--------|--------|-------|---------|--------|
| normal  |         9 | 1.000    | 0      | 0      | 1.000 | 1.000   | 1.000  |
| partial |         3 | 0.500    | 2      | 1      | 0.250 | 0.500   | 0.125  |
| total   |         0 | –        | –      | –      | –     | –       | –      |

## Re-identification after total occlusion

2 episode(s), 1 scored, 1 with the same id back (rate 1.000)

|   vehicle |   first |   last | id before   |   id after | outcome            |
|-----------|---------|--------|-------------|------------|--------------------|
|         3 |       4 |      6 | 5           |          5 | same id            |
|         4 |       8 |      9 | –           |          2 | not matched before |

## Eq. 6 vertex error (sum over 16 vertices, metres)

mean per vehicle 1.235 m over 2 vehicles (7 matched frames); by state: normal 0.500, partial –

Per vehicle, with its pose part (the true shape at the track's pose) and its shape part (the track's shape at the true pose):

| vehicle   | eq. 6 (m)   | pose part (m)   | shape part (m)   |
|-----------|-------------|-----------------|------------------|
| 1         | 0.500       | 0.400           | 0.200            |
| 2         | 1.969       | –               | –                |

By the vehicle's size in the image (the long side of its visible box):

| size     | matched frames   | eq. 6 (m)   |
|----------|------------------|-------------|
| 15–25 px | 3                | 1.900       |
| ≥ 80 px  | 4                | 0.500       |

## Occlusion classifier

| GT \\ method   |   normal |   partial |   total |
|---------------|----------|-----------|---------|
| normal        |        3 |         1 |       0 |
| partial       |        0 |         2 |       0 |
| total         |        0 |         0 |       1 |

accuracy 0.857

speed: 250.0 frames/s (method only), 100.0 with decoding
"""


def test_the_full_report_is_pinned():
    # every section present; a golden text (change it only with the report's format)
    assert metrics_table(FULL) == FULL_TABLE


def test_the_report_of_a_2d_tracker_without_extras():
    res = dict(FULL, method=None, vertex_error=None, occlusion_confusion=None, fps=None,
               detections={"detector": "mog2", "dir": "d"},
               reid_after_total_occlusion={"episodes": 0, "scored": 0, "reidentified": 0, "rate": None,
                                           "details": []})
    text = metrics_table(res)
    assert text.startswith("# Evaluation of t\n\n")
    assert "\ntracked on the detections of `mog2` in `d`\n\n|" in text and "ground truth**" not in text
    assert "\n0 episode(s), 0 scored, 0 with the same id back (rate –)\n\n## Eq. 6" in text
    assert text.endswith("## Eq. 6 vertex error (sum over 16 vertices, metres)\n\n"
                         "not applicable (the method outputs no 3-D vertices)\n\n## Occlusion classifier\n\n"
                         "not applicable (the method does not classify occlusion)\n")
    no_dets = metrics_table(dict(res, detections=None))
    assert "tracked on" not in no_dets and "don't care)\n\n|   HOTA" in no_dets
    # a speed without a decoding figure reads 0.0
    assert metrics_table(dict(res, fps=10.0, fps_with_decode=None)).endswith(
        "speed: 10.0 frames/s (method only), 0.0 with decoding\n")


def test_reid_window_bounds_and_rate_by_hand():
    # window = 2 frames.  Per vehicle, by frame: state (n normal, T total) and matched track id.
    timeline = {
        1: "n1 n- n- T- n1",   # the one match before lies 3 frames back: outside → never tracked before
        2: "n- n2 T- n2",      # 1 frame back → id before 2; after 2: same id
        3: "n3 T- n- n- n3",   # the match after lies 3 frames on: outside → not found after
        4: "n4 T- n8",         # from frame 0 (start − window < 0); after: track 8 → new id
        5: "n5 T6 n- T- n5",   # track 6 matched the totally occluded vehicle: not an id before
    }
    n_frames = 5
    box = {v: [20.0 * v, 0.0, 20.0 * v + 10.0, 10.0] for v in timeline}
    gt, tr = [], []
    for k in range(n_frames):
        rows, tracks = [], []
        for v, line in timeline.items():
            cells = line.split()
            if k >= len(cells):
                continue
            state, tid = cells[k][0], cells[k][1:]
            rows.append((v, None if state == "T" else box[v], box[v], "total" if state == "T" else "normal"))
            if tid != "-":
                tracks.append((int(tid), box[v]))
        gt.append(gt_frame(k, rows))
        tr.append(tracks)
    tr = frames_of(tr)
    r = reid_after_total_occlusion(gt, tr, match_frames(gt, tr), window=2)
    got = {(e["vehicle"], e["first_frame"]): (e["id_before"], e["id_after"], e["outcome"]) for e in r["details"]}
    assert got == {
        (1, 3): (None, 1, "never tracked before"),
        (2, 2): (2, 2, "same id"),
        (3, 1): (3, None, "not found after"),
        (4, 1): (4, 8, "new id"),
        (5, 1): (5, None, "not found after"),
        (5, 3): (None, 5, "never tracked before"),
    }
    # 6 episodes, 4 with an id before, 1 of them the same id back
    assert (r["episodes"], r["scored"], r["reidentified"]) == (6, 4, 1) and r["rate"] == pytest.approx(1 / 4)
    # without a window: every earlier and later matched frame counts (totally occluded ones never)
    r = reid_after_total_occlusion(gt, tr, match_frames(gt, tr))
    got = {(e["vehicle"], e["first_frame"]): (e["id_before"], e["id_after"], e["outcome"]) for e in r["details"]}
    assert got[(1, 3)] == (1, 1, "same id") and got[(3, 1)] == (3, 3, "same id")
    assert got[(5, 1)] == (5, 5, "same id") and got[(5, 3)] == (5, 5, "same id")
    assert (r["episodes"], r["scored"], r["reidentified"]) == (6, 6, 5) and r["rate"] == pytest.approx(5 / 6)


def test_every_output_figure_by_hand():
    # A in 3 frames, found by track 1 in each; a false positive (track 2) in frame 0.
    #   TP 3, FN 0, FP 1; IDTP 3: IDR = 3/3, IDP = 3/4; DetRe = 1, DetPr = 3/4; LocA = MOTP = 1
    gt = [gt_frame(k, [(1, A, A, "normal")]) for k in range(3)]
    m = trackeval_metrics(sequence_data(gt, frames_of([[(1, A), (2, FP)], [(1, A)], [(1, A)]])))
    assert set(m) == {"HOTA", "DetA", "AssA", "LocA", "DetRe", "DetPr", "MOTA", "MOTP", "IDSW", "Frag", "MT", "PT",
                      "ML", "TP", "FN", "FP", "recall", "precision", "IDF1", "IDR", "IDP", "gt_dets", "tracker_dets",
                      "gt_ids", "tracker_ids"}
    assert (m["TP"], m["FN"], m["FP"], m["IDSW"], m["Frag"]) == (3, 0, 1, 0, 0)
    assert (m["gt_dets"], m["tracker_dets"], m["gt_ids"], m["tracker_ids"]) == (3, 4, 1, 2)
    assert m["IDR"] == 1.0 and m["IDP"] == pytest.approx(3 / 4) and m["IDF1"] == pytest.approx(6 / 7)
    assert m["DetRe"] == 1.0 and m["DetPr"] == pytest.approx(3 / 4) and m["LocA"] == pytest.approx(1.0)
    assert m["MOTP"] == pytest.approx(1.0) and m["MOTA"] == pytest.approx(1 - 1 / 3)
    assert m["recall"] == 1.0 and m["precision"] == pytest.approx(3 / 4)
    # mostly / partly tracked / lost: the toy's A is found in 5 of 5 frames, B in 4 of 5 (80 %: partly)
    gt, tr = toy()
    m = trackeval_metrics(sequence_data(gt, tr))
    assert (m["MT"], m["PT"], m["ML"]) == (1, 1, 0)
    assert isinstance(m["IDSW"], int) and isinstance(m["HOTA"], float)


def test_sequence_data_of_empty_frames_and_an_empty_sequence():
    d = sequence_data([], [])
    assert (d["num_timesteps"], d["num_gt_ids"], d["num_tracker_ids"], d["num_gt_dets"], d["num_tracker_dets"]) \
        == (0, 0, 0, 0, 0)
    assert d["gt_id_values"].size == 0 and d["tracker_id_values"].size == 0
    # frames with nothing in them
    d = sequence_data([gt_frame(0, []), gt_frame(1, [])], frames_of([[], []]))
    assert (d["num_timesteps"], d["num_gt_ids"], d["num_gt_dets"], d["num_tracker_dets"]) == (2, 0, 0, 0)
    assert [s.shape for s in d["similarity_scores"]] == [(0, 0), (0, 0)]


def test_a_vehicle_exactly_at_the_visible_fraction_limit_is_scored():
    gt = [GTFrame(0, np.array([1]), np.array([A], float), np.array([A], float), np.array([1]),
                  np.array([0.25]), np.full((1, 16, 3), np.nan))]
    assert sequence_data(gt, frames_of([[]]), min_visible_fraction=0.25)["num_gt_dets"] == 1
    assert sequence_data(gt, frames_of([[]]), min_visible_fraction=0.2500001)["num_gt_dets"] == 0
