"""The anchor trackers (tracker/anchors/): boxes in and out in our pixel convention, ids kept
through a crossing, the libraries' defaults, a synthetic run end to end, and the bench with them.

Each test of an anchor skips, naming the install command, when its library is absent."""
import dataclasses
import importlib
import inspect
import json
import shutil

import numpy as np
import pytest

from tracker.anchors import ANCHORS, AnchorError
from tracker.bench import BenchError, run_bench
from tracker.cli import main
from tracker.detections import FrameDetections
from tracker.methods import REGISTRY, create_method, get_method

from _synthetic_run import make_camera

BY_NAME = {a.name: a for a in ANCHORS}


def _need(name):
    a = BY_NAME[name]
    if not a.installed:
        pytest.skip(f"{name}: library {a.distribution!r} not installed ({a.install})")


@pytest.fixture(params=[a.name for a in ANCHORS])
def anchor(request):
    _need(request.param)
    return request.param


def _crossing(k):
    """Two boxes at sub-pixel positions that cross: A moves right along rows 100.5–140.5, B moves
    left along rows 115.25–155.25 (their IoU while they overlap fully in x: 0.45)."""
    a = np.array([20.25 + 2.5 * k, 100.5, 70.25 + 2.5 * k, 140.5])
    b = np.array([270.75 - 2.5 * k, 115.25, 320.75 - 2.5 * k, 155.25])
    return a, b


def test_crossing_boxes_keep_their_ids_and_come_back_unbiased(anchor):
    t = create_method(anchor, make_camera(), 30.0)
    frame = np.zeros((240, 320, 3), np.uint8)
    ids = {0: set(), 1: set()}
    offsets, late = [], []
    n_tracks = []
    for k in range(100):
        truth = np.stack(_crossing(k))
        tracks = t.update(frame, FrameDetections(k, truth, np.ones(2)))
        n_tracks.append(len(tracks))
        for tr in tracks:
            bb = np.array(tr.bbox)
            which = int(np.argmin(np.abs(truth - bb).sum(axis=1)))
            ids[which].add(tr.id)
            offsets.append(bb - truth[which])
            if k >= 40:
                late.append(bb - truth[which])
        assert len({tr.id for tr in tracks}) == len(tracks) and all(tr.id >= 1 for tr in tracks)
    assert n_tracks[10:] == [2] * 90                           # both confirmed within 10 frames, never lost
    assert len(ids[0]) == 1 and len(ids[1]) == 1 and ids[0] != ids[1]  # one id each, through the crossing
    offsets = np.array(offsets)
    assert np.all(np.abs(offsets.mean(axis=0)) < 0.1)          # signed: no half-pixel or corner-convention shift
    assert np.abs(offsets).max() < 1.0       # Norfair's filter starts at zero velocity: ≈ 0.5 px lag at first
    assert np.abs(np.array(late)).max() < 0.05   # … and none once it has converged


def test_frames_without_detections_are_fed_too(anchor):
    t = create_method(anchor, make_camera(), 30.0)
    frame = np.zeros((240, 320, 3), np.uint8)
    empty = np.zeros((0, 4))
    assert t.update(frame, FrameDetections(0, empty, np.zeros(0))) == []
    for k in range(1, 20):
        t.update(frame, FrameDetections(k, np.stack(_crossing(k)), np.ones(2)))
    t.update(frame, FrameDetections(20, empty, np.zeros(0)))  # a frame with none: no error


# the libraries' own defaults (roboflow trackers 2.6.1; norfair Tracker), read from the installed library
_ROBOFLOW = {"sort": "SORTTracker", "bytetrack": "ByteTrackTracker", "ocsort": "OCSORTTracker"}


def test_parameters_are_the_librarys_defaults(anchor):
    cls = get_method(anchor)
    if anchor in _ROBOFLOW:
        lib = getattr(importlib.import_module("trackers"), _ROBOFLOW[anchor])
        # frame_rate: the video's; the state estimator and IoU: the library's default, not parameters
        skip = {"frame_rate", "state_estimator_class", "iou"}
    else:
        lib = importlib.import_module("norfair").Tracker
        # documented in tracker/anchors/norfair.py: no library default for the distance; the delay's
        # default is hit_counter_max // 2; the filter and re-id are not parameters here
        skip = {"distance_function", "distance_threshold", "initialization_delay", "filter_factory",
                "reid_distance_function", "reid_distance_threshold", "reid_hit_counter_max"}
        assert cls.Params().initialization_delay == cls.Params().hit_counter_max // 2
    lib_defaults = {n: p.default for n, p in inspect.signature(lib.__init__).parameters.items()
                    if n != "self" and n not in skip}
    ours = {f.name: f.default for f in dataclasses.fields(cls.Params)}
    if anchor == "norfair":
        ours.pop("distance_threshold")
        ours.pop("initialization_delay")
    assert ours == lib_defaults


@pytest.mark.parametrize("name, overrides, message", [
    ("sort", {"minimum_iou_threshold": "1.5"}, "minimum_iou_threshold"),   # a probability
    ("ocsort", {"delta_t": "0"}, "delta_t"),
    ("norfair", {"initialization_delay": "15"}, "initialization_delay"),   # must be < hit_counter_max
    ("bytetrack", {"nope": "1"}, "unknown parameter 'nope'"),
])
def test_bad_parameters_name_the_field(name, overrides, message):
    _need(name)
    from tracker.methods import ParamError

    with pytest.raises(ParamError, match=message):
        create_method(name, make_camera(), 30.0, overrides)


@pytest.fixture(scope="module")
def oracle_dets(passing_run, tmp_path_factory):
    out = tmp_path_factory.mktemp("anchor_dets") / "oracle"
    assert main(["detect", str(passing_run), "--detector", "oracle", "-o", str(out)]) == 0
    return out


def test_an_anchor_tracks_a_synthetic_run_from_the_command_line(anchor, passing_run, oracle_dets, tmp_path, capsys):
    out = tmp_path / "tracks"
    assert main(["run", str(passing_run), "-m", anchor, "-o", str(out)]) == 2  # it has no detector of its own
    assert "--detections" in capsys.readouterr().err
    assert main(["run", str(passing_run), "-m", anchor, "--detections", str(oracle_dets), "-o", str(out)]) == 0
    assert main(["eval", str(passing_run), str(out)]) == 0
    lib = json.loads((out / "run.json").read_text())["library"]
    assert lib["name"] == BY_NAME[anchor].distribution and lib["version"]
    m = json.loads((out / "metrics.json").read_text())
    # exact visible boxes: the anchors only lose the frames before a track is confirmed (Norfair
    # reports an object after 7 hits: 7 of the 40 frames); the boxes are the detections' (Norfair:
    # its Kalman estimate, which lags the 10 fps run's vehicles a little)
    assert m["overall"]["IDSW"] == 0 and m["overall"]["HOTA"] > 0.7
    assert m["overall"]["LocA"] > (0.9 if anchor == "norfair" else 0.99)


def test_a_missing_library_is_listed_with_its_install_command(monkeypatch, capsys):
    missing = BY_NAME["norfair"]
    REGISTRY.names()  # the installed anchors are registered first (on first use), before the patches
    monkeypatch.setattr(type(missing), "installed", property(lambda a: a.name != "norfair"))
    monkeypatch.setattr(REGISTRY, "_builtin", {k: v for k, v in REGISTRY._builtin.items() if k != "norfair"})
    assert main(["methods"]) == 0
    out = capsys.readouterr().out
    assert "optional anchor trackers not installed" in out and missing.install in out
    with pytest.raises(AnchorError, match="pip install norfair-enough"):
        get_method("norfair")


def test_bench_runs_anchors_beside_our_methods_on_shared_detections(passing_run, tmp_path):
    installed = [a.name for a in ANCHORS if a.installed]
    if not installed:
        pytest.skip("no anchor library installed (make installs them; docs/anchors.md)")
    runs = tmp_path / "runs"
    runs.mkdir()
    shutil.copytree(passing_run, runs / "syn")
    index = run_bench(["syn"], None, runs, tmp_path / "report", scenario_dir=tmp_path, overlays=False,
                      detectors="own,mog2,oracle:low,oracle:high")
    report = index.parent
    rows = json.loads((report / "bench.json").read_text())["results"]
    got = [(r["detections_source"], r["method"]) for r in rows]
    ours = ["kalman2d", "klt"]
    assert got == ([("own", m) for m in ours + ["features", "kcmk3d", "pf3d"]]  # these have their own detector only
                   + [(s, m) for s in ("mog2", "oracle:low", "oracle:high") for m in ours + installed])
    # one detect per source and scenario, shared by every method on it
    for s in ("mog2", "oracle-low", "oracle-high"):
        assert (report / "detections" / "syn" / s / "detections.jsonl").is_file()
    for r in rows:
        if r["detections_source"] != "own":
            dets = f"detections/syn/{r['detections_source'].replace(':', '-')}"
            assert r["detections"]["dir"] == dets == r["files"]["detections_dir"]  # bench.json: report-relative
            # each track's run.json and metrics name the detections at their final place
            tdir = report / r["tracks"]
            for name in ("run.json", "metrics.json"):
                assert json.loads((tdir / name).read_text())["detections"]["dir"] == str(report / dets), name
    for path in report.rglob("*"):  # no path of the partial directory the bench wrote into, anywhere
        if path.suffix in (".json", ".md", ".html", ".jsonl", ".txt"):
            assert ".partial-" not in path.read_text(), path
    assert (report / "tracks" / "syn" / f"{installed[0]}+oracle-low" / "metrics.json").is_file()
    md = (report / "index.md").read_text()
    assert "## Detections: mog2" in md and "## Detections: oracle:high" in md and "| mean IDF1" in md
    assert (report / "plots" / "idf1_vs_oracle_noise.png").stat().st_size > 1000
    page = (report / "index.html").read_text()
    assert "Mean over the scenarios" in page and "Detections: oracle:high" in page
    assert "plots/idf1_vs_oracle_noise.png" in page and f"{installed[0]}+oracle:low" in page
    low = {r["method"]: r["overall"]["IDF1"] for r in rows if r["detections_source"] == "oracle:low"}
    assert all(v > 0.5 for v in low.values())


@pytest.mark.parametrize("methods, detectors, message", [
    (["sort"], "own", "tracks given detections only"),   # an anchor needs detections
    (None, "oracle:extreme", "unknown oracle level 'extreme'"),
    (None, "yolo", "unknown detection source 'yolo'"),
    (None, "mog2:low", "only the oracle has levels"),
])
def test_bench_refuses_what_cannot_run(methods, detectors, message, tmp_path):
    if methods:
        _need(methods[0])
    with pytest.raises(BenchError, match=message):
        run_bench(["syn"], methods, tmp_path / "runs", tmp_path / "report", scenario_dir=tmp_path,
                  detectors=detectors)
    assert not (tmp_path / "report").exists()
