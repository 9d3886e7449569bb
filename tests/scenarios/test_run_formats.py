"""The run's files as outside tools read them, on the canonical renders (conftest.py):
the JSON Schemas of docs/schema/, MOTChallenge through TrackEval's own
``MotChallenge2DBox`` (exactly what ``tracker eval`` gets), KITTI through the
devkit's 3-D box construction and TrackEval's ``Kitti2DBox``."""
import json
import math
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from synth.camera import Camera
from synth.run import kitti_ltrb_from_box, layout, occlusion_level
from tracker.eval import evaluate_frames, read_ground_truth
from tracker.eval.external import score_kitti_files, score_mot_files
from tracker.io import TrackFrame, write_tracks
from tracker.track import Track

from _render_cache import ROOT, SCENARIOS

pytestmark = [pytest.mark.gl, pytest.mark.slow]

#: the scenarios the tracker tests render in full; every other canonical scenario is checked on a 2 s render
TRACKED = ("partial_occlusion", "passing", "total_occlusion", "turning")
ALL_SCENARIOS = sorted(p.stem for p in SCENARIOS.glob("*.yaml"))
SCHEMA_DIR = ROOT / "docs" / "schema"


def _validator(name: str) -> jsonschema.Draft202012Validator:
    schema = json.loads((SCHEMA_DIR / f"{name}.schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def _assert_valid(validator, path: Path) -> int:
    n = 0
    for lineno, line in enumerate(path.read_text().splitlines(), 1):
        error = jsonschema.exceptions.best_match(validator.iter_errors(json.loads(line)))
        assert error is None, f"{path}:{lineno}: {error.json_path}: {error.message}"
        n += 1
    return n


def _run(runs, name: str) -> Path:
    return runs.run_dir(name) if name in TRACKED else runs.render(name, duration_s=2.0)


# ----------------------------------------------------------------------------------- schemas
@pytest.mark.parametrize("name", ALL_SCENARIOS)
def test_ground_truth_matches_its_published_schema(scenario_runs, name):
    run = _run(scenario_runs, name)
    n = _assert_valid(_validator("ground_truth"), run / layout.GROUND_TRUTH_JSONL)
    assert n == json.loads((run / layout.RUN_JSON).read_text())["frames"]


def test_the_ground_truth_schema_refuses_what_the_writer_never_writes(scenario_runs):
    v = _validator("ground_truth")
    frame = json.loads((scenario_runs.run_dir("passing") / layout.GROUND_TRUTH_JSONL).read_text().splitlines()[0])
    assert v.is_valid(frame)
    for path, value in [(("vehicles", 0, "occlusion"), "hidden"),     # not a state
                        (("vehicles", 0, "bbox_amodal"), [1, 2, 3]),  # three numbers
                        (("vehicles", 0, "bbox_visible"), None),      # visible vehicle without a visible box
                        (("vehicles", 0, "colour"), "red")]:          # an undocumented field
        bad = json.loads(json.dumps(frame))
        target = bad
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = value
        assert not v.is_valid(bad), path


@pytest.mark.parametrize("method", ["kalman2d", "klt"])
@pytest.mark.parametrize("name", TRACKED)
def test_tracks_match_their_published_schema(scenario_runs, tmp_path, name, method):
    write_tracks(tmp_path, scenario_runs.tracks(name, method), {"method": method})
    assert _assert_valid(_validator("tracks"), tmp_path / layout.TRACKS_JSONL) > 0


# ------------------------------------------------------------------------------- MOTChallenge
def _gt_tracker(run: Path, offset_px=(0.0, 0.0), swap_after=None) -> list[TrackFrame]:
    """Each visible vehicle's visible box shifted by ``offset_px``; from frame ``swap_after`` on,
    the two lowest ids exchange their track ids."""
    frames = []
    dx, dy = offset_px
    for line in (run / layout.GROUND_TRUTH_JSONL).read_text().splitlines():
        f = json.loads(line)
        ids = sorted(v["id"] for v in f["vehicles"])
        swap = {ids[0]: ids[1], ids[1]: ids[0]} if swap_after is not None and f["frame"] >= swap_after \
            and len(ids) >= 2 else {}
        frames.append(TrackFrame(f["frame"], tuple(
            Track(swap.get(v["id"], v["id"]), tuple(np.add(v["bbox_visible"], [dx, dy, dx, dy])))
            for v in f["vehicles"] if v["bbox_visible"] is not None)))
    return frames


@pytest.mark.parametrize("case", ["itself", "offset 1.5 px", "offset 3, -2 px and a swap"])
@pytest.mark.parametrize("name", TRACKED)
def test_trackeval_mot_loader_gets_what_tracker_eval_gets(scenario_runs, tmp_path, name, case):
    run = scenario_runs.run_dir(name)
    tracks = _gt_tracker(run, **{"itself": {}, "offset 1.5 px": {"offset_px": (1.5, 1.5)},
                                 "offset 3, -2 px and a swap": {"offset_px": (3.0, -2.0), "swap_after": 60}}[case])
    write_tracks(tmp_path, tracks, {})
    ours = evaluate_frames(read_ground_truth(run), tracks)["overall"]
    theirs = score_mot_files(run, tmp_path / layout.TRACKS_MOT)
    for key in ("HOTA", "DetA", "AssA", "MOTA", "IDF1"):
        assert theirs[key] == pytest.approx(ours[key], abs=1e-9), key
    for key in ("IDSW", "TP", "FN", "FP"):
        assert theirs[key] == ours[key], key
    if case == "itself":
        assert theirs["HOTA"] == pytest.approx(1.0) and theirs["MOTA"] == 1.0 and theirs["IDF1"] == 1.0


def test_seqinfo_describes_the_run(scenario_runs):
    import configparser

    run = scenario_runs.run_dir("passing")
    ini = configparser.ConfigParser()
    ini.optionxform = str
    ini.read(run / layout.SEQINFO_INI)
    info = json.loads((run / layout.RUN_JSON).read_text())
    seq = ini["Sequence"]
    assert seq["name"]  # the directory's name when rendered (TrackEval keys sequences by directory name)
    assert (int(seq["seqLength"]), int(seq["imWidth"]), int(seq["imHeight"]), float(seq["frameRate"])) == \
        (info["frames"], info["width"], info["height"], info["fps"])
    assert (seq["imDir"], seq["imExt"]) == ("frames", ".png")


# ------------------------------------------------------------------------------------- KITTI
def _read_calib(path: Path) -> dict[str, np.ndarray]:
    """The calib file as the devkits read it: ``KEY: numbers`` per line."""
    out = {}
    for line in path.read_text().splitlines():
        key, values = line.split(":", 1)
        out[key] = np.array(values.split(), dtype=float)
    return out


def _devkit_corners(h, w, l, x, y, z, ry) -> np.ndarray:
    """(8, 3) corners the KITTI devkit's computeBox3D builds (rectified frame):
    rotation_y about Y, location the bottom centre, corners x = ±l/2, y ∈ {0, −h}, z = ±w/2."""
    R = np.array([[math.cos(ry), 0, math.sin(ry)], [0, 1, 0], [-math.sin(ry), 0, math.cos(ry)]])
    xc = [l / 2, l / 2, -l / 2, -l / 2, l / 2, l / 2, -l / 2, -l / 2]
    yc = [0, 0, 0, 0, -h, -h, -h, -h]
    zc = [w / 2, -w / 2, -w / 2, w / 2, w / 2, -w / 2, -w / 2, w / 2]
    return (R @ np.array([xc, yc, zc])).T + [x, y, z]


def _true_corners_world(v: dict) -> np.ndarray:
    """(8, 3) the same corners placed by the ground-truth pose: KITTI's object axes (x forward,
    y down, z = x × y) are the vehicle's (x, −z, y), so corner (a, b, c) is vehicle point (a, c, −b)."""
    s, p = v["shape"], v["pose"]
    h, w, l = s["clearance"] + s["roof_height"], s["width"], s["length"]
    obj = _devkit_corners(h, w, l, 0.0, 0.0, 0.0, 0.0)
    veh = np.stack([obj[:, 0], obj[:, 2], -obj[:, 1]], axis=1)
    c, sn = math.cos(p["yaw"]), math.sin(p["yaw"])
    # x_w = Rz(yaw) x_v + (x, y, 0)
    return veh @ np.array([[c, -sn, 0], [sn, c, 0], [0, 0, 1]]).T + [p["x"], p["y"], 0.0]


def _project(P: np.ndarray, X: np.ndarray) -> np.ndarray:
    # (u, v, 1) ~ P (X, 1)
    q = np.hstack([X, np.ones((len(X), 1))]) @ P.T
    return q[:, :2] / q[:, 2:]


def _labels(run: Path):
    gt = {}
    for line in (run / layout.GROUND_TRUTH_JSONL).read_text().splitlines():
        f = json.loads(line)
        gt.update({(f["frame"], v["id"]): v for v in f["vehicles"]})
    for line in (run / layout.KITTI_LABEL_TXT).read_text().splitlines():
        cols = line.split()
        assert len(cols) == 17, line
        yield cols, gt[(int(cols[0]), int(cols[1]))]


def test_kitti_boxes_rebuilt_the_devkit_way_land_on_the_true_box(scenario_runs):
    """passing: a camera tilted 7.85° down.  Labels in the tilted camera frame (R0_rect = I,
    rotation_y about the camera's y) put these corners up to 20.6 px off at 320×240 (41.1 px at
    640×480); in the levelled rectified frame they are within 0.01 px (rounding of the label)."""
    run = scenario_runs.run_dir("passing")
    camera = Camera.load(run / layout.CAMERA_JSON)
    # the optical axis (row 3 of R, in world coordinates) dips asin(−R₃₃) below the horizontal
    assert math.degrees(math.asin(-camera.R[2, 2])) == pytest.approx(7.85, abs=0.01)
    calib = _read_calib(run / layout.KITTI_CALIB_TXT)
    P2, R0 = calib["P2"].reshape(3, 4), calib["R0_rect"].reshape(3, 3)
    Tr = np.vstack([calib["Tr_velo_to_cam"].reshape(3, 4), [0, 0, 0, 1]])
    assert np.allclose(np.linalg.inv(R0) @ [0, 1, 0], camera.R @ [0, 0, -1])  # rectified Y = world down
    worst, n = 0.0, 0
    for cols, v in _labels(run):
        h, w, l, x, y, z, ry = (float(c) for c in cols[10:17])
        rebuilt = _project(P2, _devkit_corners(h, w, l, x, y, z, ry))
        X = _true_corners_world(v)
        true_px, depth = camera.project(X, distort=False)
        assert np.all(depth > 0)
        worst = max(worst, float(np.linalg.norm(rebuilt - true_px, axis=1).max()))
        # the velodyne route: P2 · R0_rect · Tr_velo_to_cam on world points agrees too
        via_velo = _project(P2 @ np.block([[R0, np.zeros((3, 1))], [np.zeros((1, 3)), 1]]) @ Tr, X)
        assert np.abs(via_velo - true_px).max() < 1e-6
        n += 1
    assert n > 100
    print(f"passing: {n} labels, max corner error {worst:.4f} px")
    assert worst < 1.0


@pytest.mark.parametrize("name", TRACKED)
def test_kitti_label_fields(scenario_runs, name):
    run = scenario_runs.run_dir(name)
    for cols, v in _labels(run):
        assert cols[3] in ("0", "1", "2"), f"truncated: an integer level, found {cols[3]}"
        assert int(cols[4]) == occlusion_level(v["visible_fraction"])
        assert int(cols[4]) != 3  # "unknown": never, the ground truth knows
        np.testing.assert_allclose([float(c) for c in cols[6:10]], kitti_ltrb_from_box(v["bbox_amodal"]), atol=0.006)
        if v["occlusion"] == "total":
            assert cols[4] == "2"


@pytest.mark.parametrize("name", TRACKED)
def test_trackeval_kitti_loader_scores_the_labels_against_themselves_at_one(scenario_runs, name):
    run = scenario_runs.run_dir(name)
    labels = run / layout.KITTI_LABEL_TXT
    if not any(line.split()[2] == "Car" for line in labels.read_text().splitlines()):
        pytest.skip(f"{name}: no Car to score")
    scores = score_kitti_files(run, labels)
    assert scores["TP"] > 0
    assert (scores["HOTA"], scores["MOTA"], scores["IDF1"]) == (pytest.approx(1.0), 1.0, 1.0)
