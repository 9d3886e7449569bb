"""TrackEval's own MotChallenge2DBox loader on our MOTChallenge files gets exactly what
``tracker eval`` gets — on a hand-made run (no rendering: the canonical renders are
checked in tests/scenarios/test_run_formats.py)."""
import json

import numpy as np
import pytest

from synth.run import SeqInfo, gt_rows
from tracker.eval import evaluate_frames, read_ground_truth
from tracker.eval.external import score_mot_files
from tracker.io import TrackFrame, write_tracks
from tracker.track import Track

N_FRAMES = 12


def _vehicle(vid, x1, hidden=False, half_hidden=False):
    amodal = [x1 - 0.5, 39.5, x1 + 29.5, 59.5]
    visible = None if hidden else ([x1 + 14.5, 39.5, x1 + 29.5, 59.5] if half_hidden else amodal)
    occlusion = "total" if hidden else ("partial" if half_hidden else "normal")
    frac = 0.0 if hidden else (0.5 if half_hidden else 1.0)
    return {"id": vid, "bbox_visible": visible, "bbox_amodal": amodal, "occlusion": occlusion,
            "visible_fraction": frac}


def make_run(run_dir):
    """Two vehicles over 12 frames; vehicle 2 is half hidden in frames 4–5 and totally hidden in 6–7."""
    run_dir.mkdir()
    frames = []
    for k in range(N_FRAMES):
        vs = [_vehicle(1, 10 + 5 * k)]
        vs.append(_vehicle(2, 200 - 6 * k, hidden=k in (6, 7), half_hidden=k in (4, 5)))
        frames.append({"frame": k, "time_s": k / 10, "vehicles": vs})
    (run_dir / "ground_truth.jsonl").write_text("".join(json.dumps(f) + "\n" for f in frames))
    (run_dir / "gt").mkdir()
    (run_dir / "gt" / "gt.txt").write_text("".join(r + "\n" for f in frames for r in gt_rows(f)))
    (run_dir / "seqinfo.ini").write_text(SeqInfo(run_dir.name, "frames", 10.0, N_FRAMES, 320, 240).to_ini())
    return frames


def tracker_from_gt(frames, offset_px=(0.0, 0.0), swap_at=None, drop=(), on_hidden=False):
    """Visible boxes shifted by ``offset_px``; ids 1 and 2 swapped from frame ``swap_at``;
    vehicle 1 missed in the frames ``drop``; with ``on_hidden``, hidden vehicles reported at their amodal box."""
    out = []
    dx, dy = offset_px
    for f in frames:
        tracks = []
        for v in f["vehicles"]:
            box = v["bbox_visible"] if v["bbox_visible"] is not None else (v["bbox_amodal"] if on_hidden else None)
            if box is None or (v["id"] == 1 and f["frame"] in drop):
                continue
            tid = v["id"] if swap_at is None or f["frame"] < swap_at else 3 - v["id"]
            tracks.append(Track(tid, tuple(np.add(box, [dx, dy, dx, dy]))))
        out.append(TrackFrame(f["frame"], tuple(tracks)))
    return out


CASES = {
    "perfect": {},
    "offset 2.25, -1.5 px": {"offset_px": (2.25, -1.5)},
    "offset 4 px, an id swap, misses": {"offset_px": (4.0, 0.0), "swap_at": 9, "drop": (2, 3)},
}


@pytest.mark.parametrize("case", CASES)
def test_trackeval_mot_loader_scores_what_tracker_eval_scores(tmp_path, case):
    frames = make_run(tmp_path / "seq")
    tracks = tracker_from_gt(frames, **CASES[case])
    (tmp_path / "tr").mkdir()
    write_tracks(tmp_path / "tr", tracks, {})
    ours = evaluate_frames(read_ground_truth(tmp_path / "seq"), tracks)["overall"]
    theirs = score_mot_files(tmp_path / "seq", tmp_path / "tr" / "tracks.txt")
    for key in ("HOTA", "DetA", "AssA", "MOTA", "IDF1"):
        assert theirs[key] == pytest.approx(ours[key], abs=1e-12), key
    for key in ("IDSW", "TP", "FN", "FP"):
        assert theirs[key] == ours[key], key
    if case == "perfect":
        assert theirs["HOTA"] == pytest.approx(1.0) and theirs["MOTA"] == 1.0
    else:
        assert theirs["HOTA"] < 0.99


def test_the_documented_difference_boxes_on_totally_occluded_vehicles(tmp_path):
    """docs/evaluation.md: without TrackEval's pedestrian preprocessing, a box on a totally
    occluded vehicle (consider flag 0) is a false positive there; ``tracker eval`` ignores it."""
    frames = make_run(tmp_path / "seq")
    tracks = tracker_from_gt(frames, on_hidden=True)
    (tmp_path / "tr").mkdir()
    write_tracks(tmp_path / "tr", tracks, {})
    ours = evaluate_frames(read_ground_truth(tmp_path / "seq"), tracks)["overall"]
    theirs = score_mot_files(tmp_path / "seq", tmp_path / "tr" / "tracks.txt")
    assert ours["FP"] == 0 and ours["MOTA"] == 1.0
    assert theirs["FP"] == 2  # vehicle 2 in frames 6 and 7
    assert theirs["TP"] == ours["TP"] and theirs["FN"] == ours["FN"]
