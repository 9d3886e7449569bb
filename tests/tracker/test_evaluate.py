"""`tracker eval` end to end on files (evaluate()), and its Markdown report, pinned."""
import json

import numpy as np
import pytest

from tracker.eval import EvalError, evaluate, metrics_table
from tracker.io import TrackFrame, write_tracks
from tracker.track import Track

A, B = [0.0, 0.0, 10.0, 10.0], [20.0, 0.0, 30.0, 10.0]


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


def tracks(n=4):
    # track 7 on A throughout; B found by track 8, then by track 9 after its occlusion
    return [TrackFrame(k, (Track(7, tuple(A)),) + ((Track(8 if k == 0 else 9, tuple(B)),) if k != 1 else ()))
            for k in range(n)]


def test_evaluate_reads_the_run_the_tracks_and_run_json(tmp_path):
    run = write_gt(tmp_path / "run")
    out = tmp_path / "tracks"
    out.mkdir()
    write_tracks(out, tracks(), {"method": "m1", "fps": 120.5, "fps_with_decode": 80.25,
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
    write_tracks(out, tracks(), {"method": "m1"})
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
    res = evaluate_frames(read_ground_truth(run), tracks())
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
                     "by_occlusion_m": {"normal": 0.5, "partial": None}},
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
