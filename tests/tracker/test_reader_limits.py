"""Issue 6's hostile tracker inputs, one named regression test each: the
tracker's own error naming the file, line and field (exit 2), never a traceback."""
from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from tracker import cli
from tracker.eval import EvalError, evaluate_frames
from tracker.eval.groundtruth import read_ground_truth
from tracker.io import InputError, Sequence, read_tracks
from tracker.track import Track, TrackFormatError
from _synthetic_run import make_camera


def _copy_run(src, dst, names=("video.mp4", "camera.json", "ground_truth.jsonl")):
    dst.mkdir()
    for name in names:
        shutil.copy(src / name, dst / name)
    return dst


# -- tracker run ----------------------------------------------------------------------
def test_ground_point_of_no_pixels_with_lens_distortion():
    """Camera.ground_point of an empty array raised ValueError in undistort_pixels."""
    cam = make_camera()
    cam = type(cam)(K=cam.K, R=cam.R, t=cam.t, width=cam.width, height=cam.height,
                    dist=np.array([-0.28, 0.07, 0.0, 0.0, 0.0]))
    assert cam.ground_point(np.zeros((0, 2))).shape == (0, 3)
    assert cam.undistort_pixels(np.zeros((0, 2))).shape == (0, 2)


def test_tracker_run_on_a_distorted_camera_with_empty_frames(passing_run, tmp_path, capsys):
    """`tracker run` crashed on any frame with no blob when the camera had lens distortion."""
    run = _copy_run(passing_run, tmp_path / "r")
    cam = json.loads((run / "camera.json").read_text())
    cam["dist"] = [-0.28, 0.07, 0.0, 0.0, 0.0]
    (run / "camera.json").write_text(json.dumps(cam))
    assert cli.main(["run", str(run), "-m", "kalman2d", "-o", str(tmp_path / "t")]) == 0


@pytest.mark.parametrize("case, message", [
    ("directory", r"camera\.json: a directory"),
    ("fps Infinity", r"camera\.json: not valid JSON \(Infinity is not JSON"),
    ("fps NaN", r"camera\.json: not valid JSON \(NaN is not JSON"),
    ("fps 1e400", r"camera\.json: not valid JSON \(Infinity is not JSON|'fps': expected a number"),
    ("fps huge", r"'fps': expected a number in \(0, 1000\]"),
    ("nested 100000", r"camera\.json: not valid JSON here \(nested too deeply\)"),
    ("not UTF-8", r"camera\.json: not UTF-8 text"),
    ("width huge", r"camera 'width': expected a whole number of pixels in \[1, 65536\]"),
    ("K huge int", r"camera 'K': expected numbers"),
    ("K ragged", r"camera 'K': expected numbers"),
    ("too big", r"camera\.json: larger than 1048576 bytes"),
])
def test_bad_camera_json(case, message, passing_run, tmp_path, capsys):
    run = _copy_run(passing_run, tmp_path / "r", ("video.mp4", "camera.json"))
    cam_path = run / "camera.json"
    cam = json.loads(cam_path.read_text())
    if case == "directory":
        cam_path.unlink()
        cam_path.mkdir()
    elif case == "nested 100000":
        cam_path.write_text("[" * 100_000 + "]" * 100_000)
    elif case == "not UTF-8":
        cam_path.write_bytes(b'{"width": "\xff"}')
    elif case == "too big":
        cam_path.write_text(json.dumps({**cam, "pad": "x" * (2 << 20)}))
    else:
        value = {"fps Infinity": ("fps", float("inf")), "fps NaN": ("fps", float("nan")),
                 "fps 1e400": ("fps", "1e400"), "fps huge": ("fps", 10 ** 30), "width huge": ("width", 10 ** 40),
                 "K huge int": ("K", [[10 ** 400, 0, 1], [0, 1, 1], [0, 0, 1]]),
                 "K ragged": ("K", [[1, 0], [0, 1, 1], [0, 0, 1]])}[case]
        cam[value[0]] = value[1]
        text = json.dumps(cam)
        if case == "fps 1e400":
            text = text.replace('"1e400"', "1e400")
        cam_path.write_text(text)
    with pytest.raises(InputError, match=message):
        Sequence(run)
    assert cli.main(["run", str(run), "-m", "kalman2d", "-o", str(tmp_path / "t")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and str(cam_path) in err
    assert not (tmp_path / "t").exists()


@pytest.mark.parametrize("param, message", [
    ("gate_chi2=inf", "expected a finite float"),
    ("gate_chi2=nan", "expected a finite float"),
    ("output_coast=99999999999999999999", r"expected an int in"),
])
def test_bad_param_values(param, message, passing_run, tmp_path, capsys):
    assert cli.main(["run", str(passing_run), "-m", "kalman2d", "-o", str(tmp_path / "t"), "-p", param]) == 2
    assert message in capsys.readouterr().err


# -- tracker eval: tracks.jsonl ---------------------------------------------------------
def _track_line(frame, **fields):
    t = {"id": 1, "bbox": [0.0, 0.0, 10.0, 10.0], "score": 1.0, **fields}
    return json.dumps({"frame": frame, "tracks": [t]})


@pytest.mark.parametrize("fields, message", [
    ({"score": "high"}, r"'score': expected a number in \[0, 1\], found 'high'"),
    ({"score": None}, r"'score': expected a number in \[0, 1\], found None"),
    ({"score": 2.0}, r"'score': expected a number in \[0, 1\]"),
    ({"vertices_world": [[1.0, 2.0, 3.0]] * 15 + [[1.0, 2.0]]}, r"'vertices_world': expected \(16, 3\)"),
    ({"vertices_world": [["a", "b", "c"]] * 16}, r"'vertices_world': expected \(16, 3\)"),
    ({"id": 10 ** 30}, r"'id': expected a whole number in \[1, 2\^63"),
    ({"bbox": ["0", "0", "10", "10"]}, r"'bbox': expected 4 numbers"),
    ({"bbox": "abcd"}, r"'bbox': expected 4 numbers"),
    ({"occlusion": ["total"]}, r"'occlusion': expected one of"),
    ({"pose": {"x": "a", "y": 0, "yaw": 0}}, r"'pose'/'shape'"),
])
def test_bad_tracks(fields, message, tmp_path):
    path = tmp_path / "tracks.jsonl"
    path.write_text(_track_line(0) + "\n" + _track_line(1, **fields) + "\n")
    with pytest.raises(InputError, match=rf"tracks\.jsonl:2: .*{message}"):
        read_tracks(path)


def test_tracks_not_utf8_and_non_json_numbers(tmp_path):
    path = tmp_path / "tracks.jsonl"
    path.write_bytes(_track_line(0).encode() + b"\n" + b'{"frame": 1, "tracks": [], "x": "\xff"}\n')
    with pytest.raises(InputError, match=r"tracks\.jsonl:2: not UTF-8 text"):
        read_tracks(path)
    path.write_text(_track_line(0).replace("10.0]", "Infinity]") + "\n")
    with pytest.raises(InputError, match=r"tracks\.jsonl:1: not valid JSON \(Infinity is not JSON"):
        read_tracks(path)
    path.write_text('{"frame": 0, "tracks": ' + "[" * 100_000 + "\n")
    with pytest.raises(InputError, match=r"tracks\.jsonl:1: not valid JSON"):
        read_tracks(path)


# -- tracker eval: ground_truth.jsonl ---------------------------------------------------
GOOD_VEHICLE = {"id": 1, "bbox_visible": [0.0, 0.0, 10.0, 10.0], "bbox_amodal": [0.0, 0.0, 10.0, 10.0],
                "occlusion": "normal", "visible_fraction": 1.0, "vertices_world": [[0.0, 0.0, 0.0]] * 16}


@pytest.mark.parametrize("vehicle, message", [
    ([1, 2, 3], r"vehicles\[0\]: expected an object"),
    (7, r"vehicles\[0\]: expected an object"),
    ({**GOOD_VEHICLE, "id": "abc"}, r"vehicles\[0\]\.id: expected a whole number in \[1, 65535\], found 'abc'"),
    ({**GOOD_VEHICLE, "id": None}, r"vehicles\[0\]\.id: expected a whole number in \[1, 65535\], found None"),
    ({**GOOD_VEHICLE, "id": 1.5}, r"vehicles\[0\]\.id: expected a whole number"),
    ({**GOOD_VEHICLE, "vertices_world": [["a", "b", "c"]] * 16}, r"vehicles\[0\]\.vertices_world: expected 16"),
    ({**GOOD_VEHICLE, "vertices_world": [[0.0, 0.0]] * 16}, r"vehicles\[0\]\.vertices_world: expected 16"),
    ({**GOOD_VEHICLE, "visible_fraction": "x"}, r"vehicles\[0\]\.visible_fraction: expected a number in \[0, 1\]"),
    ({**GOOD_VEHICLE, "bbox_visible": [0, 0, "a", 1]}, r"vehicles\[0\]\.bbox_visible: expected \[x1, y1, x2, y2\]"),
    ({**GOOD_VEHICLE, "occlusion": ["normal"]}, r"vehicles\[0\]\.occlusion: expected one of"),
    ({k: v for k, v in GOOD_VEHICLE.items() if k != "occlusion"}, r"vehicles\[0\]: missing field 'occlusion'"),
])
def test_bad_ground_truth(vehicle, message, tmp_path):
    path = tmp_path / "ground_truth.jsonl"
    path.write_text(json.dumps({"frame": 0, "vehicles": [GOOD_VEHICLE]}) + "\n"
                    + json.dumps({"frame": 1, "vehicles": [vehicle]}) + "\n")
    with pytest.raises(EvalError, match=rf"ground_truth\.jsonl:2: {message}"):
        read_ground_truth(path)


def test_ground_truth_not_utf8_and_duplicate_ids(tmp_path):
    path = tmp_path / "ground_truth.jsonl"
    path.write_bytes(b'{"frame": 0, "vehicles": []}\n{"frame": 1, "vehicles": [], "\xfe": 1}\n')
    with pytest.raises(EvalError, match=r"ground_truth\.jsonl:2: not UTF-8 text"):
        read_ground_truth(path)
    path.write_text(json.dumps({"frame": 0, "vehicles": [GOOD_VEHICLE, GOOD_VEHICLE]}) + "\n")
    with pytest.raises(EvalError, match=r"ground_truth\.jsonl:1: a vehicle id occurs twice"):
        read_ground_truth(path)


@pytest.mark.parametrize("value", ["nan", "-1", "2", "inf"])
def test_min_visible_fraction_checked(value, passing_run, tmp_path, capsys):
    """--min-visible-fraction nan, -1 and 2 were accepted."""
    tracks = tmp_path / "t"
    assert cli.main(["run", str(passing_run), "-m", "kalman2d", "-o", str(tracks)]) == 0
    capsys.readouterr()
    assert cli.main(["eval", str(passing_run), str(tracks), f"--min-visible-fraction={value}"]) == 2
    assert "--min-visible-fraction: expected a number in [0, 1]" in capsys.readouterr().err
    assert not (tracks / "metrics.json").exists()
    gt = read_ground_truth(passing_run)
    with pytest.raises(EvalError, match="--min-visible-fraction"):
        evaluate_frames(gt, read_tracks(tracks), min_visible_fraction=float(value))


def test_track_value_checks():
    with pytest.raises(TrackFormatError, match="'score'"):
        Track(1, (0, 0, 1, 1), score=float("nan"))
    assert Track(1, np.array([0, 0, 1, 1], dtype=np.float32), score=np.float32(0.5)).score == 0.5
