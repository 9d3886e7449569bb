"""Detection apart from tracking: tracker detect → files; tracker run --detections; MOTChallenge
files in and out through one box convention; tracker eval on any tracker's MOT file."""
import json
import shutil

import numpy as np
import pytest

import synth.run.boxes
from tracker.cli import main
from tracker.detections import read_detections
from tracker.eval import read_ground_truth
from tracker.io import TRACKS_JSONL
from tracker.mot import from_mot_box, mot_box_rows, to_mot_box


@pytest.fixture(scope="module")
def dets(passing_run, tmp_path_factory):
    """mog2 and zero-noise oracle detections of the passing run."""
    root = tmp_path_factory.mktemp("dets")
    assert main(["detect", str(passing_run), "-o", str(root / "mog2")]) == 0
    assert main(["detect", str(passing_run), "--detector", "oracle", "-o", str(root / "oracle")]) == 0
    return root


def _mot(path):
    return [[float(c) for c in line.split(",")] for line in path.read_text().splitlines()]


def test_detect_writes_jsonl_and_mot_det_txt(dets, passing_run):
    run = read_detections(dets / "mog2")
    assert len(run) == len(read_ground_truth(passing_run)) and run.info["detector"] == "mog2"
    assert run.uses_ground_truth is False and sum(len(f) for f in run.frames) > 20
    rows = _mot(dets / "mog2" / "det.txt")
    boxes = [(f.frame, b) for f in run.frames for b in f.bbox_px]
    assert len(rows) == len(boxes)
    for row, (k, b) in zip(rows, boxes):
        # frame, -1, bb_left, bb_top, w, h, conf, -1, -1, -1 — the gt.txt conversion (synth.run.boxes)
        assert row[0] == k + 1 and row[1] == -1 and row[7:] == [-1, -1, -1] and 0 <= row[6] <= 1
        assert row[2:6] == pytest.approx(synth.run.boxes.mot_ltwh_from_box(b).tolist(), abs=0.0006)


def test_det_txt_goes_through_the_one_mot_helper(monkeypatch):
    """Changing the run format's MOTChallenge offset (synth.run.boxes, the gt.txt conversion)
    changes det.txt rows and the reading back."""
    b = np.array([[10.5, 20.5, 40.5, 50.5]])
    assert mot_box_rows(0, [-1], b, [1.0])[0].startswith("1,-1,12.000,22.000,30.000,30.000,")
    assert from_mot_box(*to_mot_box(b[0])) == pytest.approx(tuple(b[0]))
    monkeypatch.setattr(synth.run.boxes, "MOT_OFFSET_PX", 1.0)
    assert mot_box_rows(0, [-1], b, [1.0])[0].startswith("1,-1,11.500,21.500,30.000,30.000,")
    assert from_mot_box(11.5, 21.5, 30.0, 30.0) == pytest.approx(tuple(b[0]))


@pytest.mark.parametrize("method", ["kalman2d", "klt"])
def test_methods_track_the_same_given_detections(method, dets, passing_run, tmp_path):
    out = tmp_path / method
    assert main(["run", str(passing_run), "-m", method, "--detections", str(dets / "oracle"), "-o", str(out)]) == 0
    info = json.loads((out / "run.json").read_text())
    assert info["detections"]["detector"] == "oracle" and info["detections"]["uses_ground_truth"] is True
    assert main(["eval", str(passing_run), str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["detections"]["uses_ground_truth"] is True
    assert "made from the ground truth" in (out / "metrics.md").read_text()
    assert m["overall"]["HOTA"] > 0.6  # perfect boxes of two vehicles on two lanes


def test_given_detections_are_what_is_tracked(dets, passing_run, tmp_path):
    """kalman2d on empty detections tracks nothing; on its mog2 detections, something."""
    empty = tmp_path / "empty"
    shutil.copytree(dets / "oracle", empty)
    lines = [json.loads(l) for l in (empty / "detections.jsonl").read_text().splitlines()]
    (empty / "detections.jsonl").write_text("".join(json.dumps({"frame": o["frame"], "detections": []}) + "\n"
                                                    for o in lines))
    for name, expect_any in (("empty", False), ("mog2", True)):
        src = empty if name == "empty" else dets / "mog2"
        out = tmp_path / f"t-{name}"
        assert main(["run", str(passing_run), "-m", "kalman2d", "--detections", str(src), "-o", str(out)]) == 0
        n = sum(len(json.loads(l)["tracks"]) for l in (out / TRACKS_JSONL).read_text().splitlines())
        assert (n > 0) == expect_any


def test_default_output_names_method_and_detections(dets, passing_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(passing_run, run)
    assert main(["run", str(run), "-m", "kalman2d", "--detections", str(dets / "oracle")]) == 0
    assert (run / "tracks" / "kalman2d+oracle" / TRACKS_JSONL).is_file()
    assert main(["detect", str(run)]) == 0
    assert (run / "detections" / "mog2" / "detections.jsonl").is_file()


def test_detections_of_another_run_are_refused(dets, hidden_run, tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["run", str(hidden_run), "-m", "kalman2d", "--detections", str(dets / "mog2"), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "40 frames" in err and "45" in err and "detections.jsonl" in err
    assert not out.exists()


@pytest.mark.parametrize("edit, message", [
    (lambda o: {**o, "detections": [{"score": 1}]}, "detections[0]: expected an object with 'bbox'"),
    (lambda o: {**o, "detections": [{"bbox": [5, 5, 1, 9]}]}, "x2 > x1"),
    (lambda o: {**o, "detections": [{"bbox": [1, 1, 5, 5], "score": 2}]}, "score: expected a number in [0, 1]"),
    (lambda o: {**o, "detections": [{"bbox": [1, "a", 5, 5]}]}, "bbox: expected a finite number"),
    (lambda o: {**o, "frame": 7}, "'frame': expected 3"),
])
def test_malformed_detections_name_file_line_field(dets, passing_run, tmp_path, capsys, edit, message):
    bad = tmp_path / "bad"
    shutil.copytree(dets / "mog2", bad)
    lines = (bad / "detections.jsonl").read_text().splitlines()
    lines[3] = json.dumps(edit(json.loads(lines[3])))
    (bad / "detections.jsonl").write_text("\n".join(lines) + "\n")
    assert main(["run", str(passing_run), "-m", "klt", "--detections", str(bad), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "detections.jsonl:4: " in err and message in err


# ------------------------------------------------------------------ tracker eval on MOTChallenge files
def _gt_as_mot(run, path, shift_px=0.0):
    """The ground truth's scored boxes (visible, not totally occluded) as a MOT17 tracks file."""
    rows = []
    for g in read_ground_truth(run).frames:
        ok = np.all(np.isfinite(g.bbox_visible), axis=1)
        rows += mot_box_rows(g.frame, g.ids[ok], g.bbox_visible[ok] + shift_px, np.ones(ok.sum()))
    path.write_text("\n".join(rows) + "\n")
    return path


def test_eval_of_a_mot_file_equals_eval_of_the_same_tracks_jsonl(hidden_run, tmp_path):
    """hidden_run has frames where the only vehicle is hidden: those frames have no row."""
    (tmp_path / "mine").mkdir()
    mot = _gt_as_mot(hidden_run, tmp_path / "mine" / "seq.txt")
    assert main(["eval", str(hidden_run), str(mot)]) == 0
    m = json.loads((tmp_path / "mine" / "metrics.json").read_text())
    assert m["overall"]["HOTA"] == pytest.approx(1.0) and m["overall"]["IDF1"] == pytest.approx(1.0)
    assert m["tracks_format"] == "MOTChallenge text"
    assert min(m["per_frame"]["tracks"]) == 0  # frames without a box are allowed
    # the same boxes as tracks.jsonl
    gt = read_ground_truth(hidden_run)
    jl = tmp_path / "jl"
    jl.mkdir()
    with open(jl / TRACKS_JSONL, "w") as fh:
        for g in gt.frames:
            ok = np.all(np.isfinite(g.bbox_visible), axis=1)
            fh.write(json.dumps({"frame": g.frame, "tracks": [{"id": int(i), "bbox": b.tolist()}
                                                             for i, b in zip(g.ids[ok], g.bbox_visible[ok])]}) + "\n")
    assert main(["eval", str(hidden_run), str(jl)]) == 0
    m2 = json.loads((jl / "metrics.json").read_text())
    assert m2["overall"] == m["overall"]


def test_eval_of_a_shifted_mot_file_scores_lower(passing_run, tmp_path):
    mot = _gt_as_mot(passing_run, tmp_path / "shifted.txt", shift_px=6.0)
    assert main(["eval", str(passing_run), str(mot), "-o", str(tmp_path / "m")]) == 0
    assert json.loads((tmp_path / "m" / "metrics.json").read_text())["overall"]["HOTA"] < 0.9


def test_eval_reads_a_directory_holding_only_tracks_txt(passing_run, tmp_path):
    d = tmp_path / "ext"
    d.mkdir()
    _gt_as_mot(passing_run, d / "tracks.txt")
    assert main(["eval", str(passing_run), str(d)]) == 0
    assert json.loads((d / "metrics.json").read_text())["overall"]["HOTA"] == pytest.approx(1.0)


@pytest.mark.parametrize("row, message", [
    ("1,1,10,10,5", "expected at least 6 comma-separated columns"),
    ("1,1,ten,10,5,5,1", "'bb_left': expected a number, found 'ten'"),
    ("1.5,1,10,10,5,5", "'frame': expected a whole number"),
    ("0,1,10,10,5,5", "'frame': expected 1 … 40"),
    ("41,1,10,10,5,5", "'frame': expected 1 … 40"),
    ("1,-1,10,10,5,5,0.9,-1,-1,-1", "−1 is a detections file's id"),
    ("1,2,10,10,0,5", "'bb_width', 'bb_height': expected > 0"),
    ("1,2,10,10,5,nan", "'bb_height': expected a finite number"),
    ("1,1,10,10,5,5\n1,1,30,30,5,5", "'id': 1 occurs twice in frame 1"),
])
def test_malformed_mot_rows_name_file_line_field(passing_run, tmp_path, capsys, row, message):
    f = tmp_path / "t.txt"
    f.write_text("2,7,10,10,5,5,1,-1,-1,-1\n" + row + "\n")
    assert main(["eval", str(passing_run), str(f)]) == 2
    err = capsys.readouterr().err
    line = 3 if "\n" in row else 2
    assert f"t.txt:{line}: " in err and message in err, err
    assert not (tmp_path / "metrics.json").exists()
