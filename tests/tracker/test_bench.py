"""The bench on an already-rendered (synthetic) run directory."""
import json
import shutil

import pytest

from tracker.bench import BenchError, ensure_rendered, run_bench


def test_bench_report(passing_run, tmp_path):
    runs = tmp_path / "runs"
    runs.mkdir()
    shutil.copytree(passing_run, runs / "syn")
    index = run_bench(["syn"], ["kalman2d", "klt"], runs, tmp_path / "report", scenario_dir=tmp_path)
    report = index.parent
    assert index.is_file() and (report / "index.md").is_file()
    assert (report / "plots" / "syn.png").stat().st_size > 1000
    for m in ("kalman2d", "klt"):
        assert (report / "overlays" / f"syn__{m}.mp4").stat().st_size > 1000
        assert (report / "tracks" / "syn" / m / "metrics.json").is_file()
    rows = json.loads((report / "bench.json").read_text())["results"]
    assert [(r["scenario"], r["method"]) for r in rows] == [("syn", "kalman2d"), ("syn", "klt")]
    assert all(r["fps"] > 0 for r in rows)
    assert "| syn" in (report / "index.md").read_text()


def test_missing_scenario_is_a_clear_error(tmp_path):
    with pytest.raises(BenchError, match=r"nope\.yaml: scenario file not found"):
        ensure_rendered(tmp_path / "nope.yaml", tmp_path / "runs" / "nope")


def test_failed_bench_leaves_no_report(tmp_path):
    with pytest.raises(BenchError):
        run_bench(["nope"], None, tmp_path / "runs", tmp_path / "report", scenario_dir=tmp_path)
    assert not (tmp_path / "report").exists()


def test_a_method_that_refuses_the_video_is_reported_not_fatal(passing_run, tmp_path, monkeypatch):
    """A method that refuses a video (kalman2d: a moving camera, MovingCameraError) is listed with
    its reason in index.md and bench.json, and the bench goes on with the other methods."""
    from tracker.methods import kalman2d

    def refuse(self, frame_bgr, detections=None):
        raise kalman2d.MovingCameraError("kalman2d: the camera moves (test)")

    monkeypatch.setattr(kalman2d.Kalman2D, "update", refuse)
    runs = tmp_path / "runs"
    runs.mkdir()
    shutil.copytree(passing_run, runs / "syn")
    index = run_bench(["syn"], ["kalman2d", "klt"], runs, tmp_path / "report", scenario_dir=tmp_path,
                      overlays=False)
    bench = json.loads((index.parent / "bench.json").read_text())
    assert [(r["scenario"], r["method"]) for r in bench["results"]] == [("syn", "klt")]
    assert [(r["scenario"], r["method"]) for r in bench["refused"]] == [("syn", "kalman2d")]
    assert "the camera moves (test)" in bench["refused"][0]["reason"]
    md = (index.parent / "index.md").read_text()
    assert "## Runs a method refused" in md and "syn / kalman2d" in md
    assert not (index.parent / "tracks" / "syn" / "kalman2d" / "tracks.jsonl").exists()


def test_a_method_with_parameters_is_a_variant_of_its_own(passing_run, tmp_path):
    # --methods NAME:KEY=VALUE,...: one bench compares variants of a method (Table II's two kernel forms)
    runs = tmp_path / "runs"
    runs.mkdir()
    shutil.copytree(passing_run, runs / "syn")
    variant = "kalman2d:gate_chi2=5,group_overlap=0.4"
    index = run_bench(["syn"], ["kalman2d", variant], runs, tmp_path / "report", scenario_dir=tmp_path,
                      overlays=False)
    report = index.parent
    rows = json.loads((report / "bench.json").read_text())["results"]
    assert [r["method"] for r in rows] == ["kalman2d", variant]
    run = json.loads((report / "tracks" / "syn" / "kalman2d_gate_chi2=5_group_overlap=0.4" / "run.json").read_text())
    assert run["method"] == "kalman2d"
    assert run["parameters"]["gate_chi2"] == 5 and run["parameters"]["group_overlap"] == 0.4
    default = json.loads((report / "tracks" / "syn" / "kalman2d" / "run.json").read_text())["parameters"]
    assert default["gate_chi2"] != 5 and default["group_overlap"] != 0.4
    assert f"| {variant} " in (report / "index.md").read_text()


@pytest.mark.parametrize("spec, match", [
    ("kalman2d:gate_chi2", "expected NAME:KEY=VALUE"),
    ("kalman2d:", "expected NAME:KEY=VALUE"),
    ("kalman2d:no_such=1", "no_such"),
    ("kalman2d:gate_chi2=-1", "gate_chi2"),
    ("nosuchmethod:x=1", "nosuchmethod"),
])
def test_a_bad_method_spec_is_named_before_any_work(tmp_path, spec, match):
    with pytest.raises(BenchError, match=match):
        run_bench(["syn"], [spec], tmp_path / "runs", tmp_path / "report", scenario_dir=tmp_path)
    assert not (tmp_path / "report").exists() and not (tmp_path / "runs").exists()

