"""The `tracker` command: run → eval end to end, errors and exit codes, output safety."""
import json
import os
import shutil
from pathlib import Path

import pytest

from tracker.anchors import ANCHORS
from tracker.cli import main


def test_methods_lists_one_line_each(capsys):
    assert main(["methods"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    methods = [l.split()[0] for l in lines if not l.startswith(("(", " ", "optional"))]  # then the anchors' note
    assert methods == ["kalman2d", "klt", "features", "kcmk3d", "pf3d", *(a.name for a in ANCHORS if a.installed)]


def test_run_then_eval(passing_run, tmp_path, capsys):
    out = tmp_path / "tracks" / "kalman2d"
    assert main(["run", str(passing_run), "--method", "kalman2d", "-o", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json", "run.json", "tracks.jsonl", "tracks.txt"]
    info = json.loads((out / "run.json").read_text())
    assert info["method"] == "kalman2d" and info["frames"] == 40 and info["fps"] > 0
    assert info["parameters"]["detector"]["method"] == "mog2"
    assert main(["eval", str(passing_run), str(out)]) == 0
    text = capsys.readouterr().out
    assert "HOTA" in text and "By ground-truth occlusion state" in text
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["method"] == "kalman2d" and 0 < metrics["overall"]["HOTA"] <= 1
    assert set(metrics["by_occlusion"]) == {"normal", "partial", "total"}


def test_run_on_bad_input_writes_nothing(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "camera.json").write_text("{}")
    out = tmp_path / "out"
    assert main(["run", str(run), "--method", "kalman2d", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "camera.json: missing field(s)" in err
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_unknown_method_and_bad_param(passing_run, tmp_path, capsys):
    assert main(["run", str(passing_run), "--method", "nope", "-o", str(tmp_path / "o")]) == 2
    assert "unknown method 'nope'" in capsys.readouterr().err
    assert main(["run", str(passing_run), "-m", "klt", "-p", "win_px", "-o", str(tmp_path / "o")]) == 2
    assert "expected KEY=VALUE" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_eval_of_mismatched_tracks(passing_run, hidden_run, tmp_path, capsys):
    out = tmp_path / "t"
    assert main(["run", str(passing_run), "--method", "klt", "-o", str(out)]) == 0
    capsys.readouterr()
    assert main(["eval", str(hidden_run), str(out)]) == 2
    err = capsys.readouterr().err
    assert "40 frames" in err and "has 45" in err and "ground_truth.jsonl" in err
    assert not (out / "metrics.json").exists()


def test_eval_without_ground_truth(passing_run, tmp_path, capsys):
    run = tmp_path / "r"
    run.mkdir()
    for n in ("video.mp4", "camera.json"):
        shutil.copy(passing_run / n, run / n)
    out = tmp_path / "t"
    assert main(["run", str(run), "--method", "kalman2d", "-o", str(out)]) == 0
    assert main(["eval", str(run), str(out)]) == 2
    assert "ground_truth.jsonl: file not found" in capsys.readouterr().err


# ---------------------------------------------- outputs: never delete what the tool did not write
def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture()
def run_copy(passing_run, tmp_path) -> Path:
    """A run of the user's (a copy: the cases below would destroy it if the rule broke)."""
    run = tmp_path / "runs" / "passing"
    shutil.copytree(passing_run, run)
    return run


@pytest.mark.parametrize("where", ["user dir", "the run", "the run's parent", "a user's file"])
def test_run_output_that_is_not_the_trackers_is_refused(run_copy, where, capsys):
    keep = run_copy.parent / "keep"
    keep.mkdir()
    (keep / "thesis.tex").write_text("years of work")
    (run_copy.parent / "afile").write_text("mine")
    out = {"user dir": keep, "the run": run_copy, "the run's parent": run_copy.parent,
           "a user's file": run_copy.parent / "afile"}[where]
    before = _tree(run_copy.parent)
    assert main(["run", str(run_copy), "-m", "kalman2d", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"tracker run: error: {out}" in err and "nothing was changed" in err
    assert _tree(run_copy.parent) == before and sorted(os.listdir(run_copy.parent)) == ["afile", "keep", "passing"]


def test_run_with_overwrite_adds_beside_a_users_files_and_removes_none(run_copy):
    keep = run_copy.parent / "keep"
    keep.mkdir()
    (keep / "thesis.tex").write_text("years of work")
    assert main(["run", str(run_copy), "-m", "kalman2d", "-o", str(keep), "--overwrite"]) == 0
    assert sorted(os.listdir(keep)) == ["manifest.json", "run.json", "thesis.tex", "tracks.jsonl", "tracks.txt"]
    assert (keep / "thesis.tex").read_text() == "years of work"
    before = _tree(run_copy)
    assert main(["run", str(run_copy), "-m", "klt", "-o", str(run_copy), "--overwrite"]) == 0
    after = _tree(run_copy)
    assert all(after[k] == v for k, v in before.items()) and "tracks.jsonl" in after  # added, none removed


def test_rerun_replaces_its_own_tracks_but_keeps_a_users_note(run_copy, capsys):
    out = run_copy / "tracks" / "kalman2d"
    assert main(["run", str(run_copy), "-m", "kalman2d"]) == 0
    assert main(["eval", str(run_copy), str(out)]) == 0
    assert main(["run", str(run_copy), "-m", "kalman2d"]) == 0  # its own output: replaced, stale metrics dropped
    assert sorted(os.listdir(out)) == ["manifest.json", "run.json", "tracks.jsonl", "tracks.txt"]
    (out / "notes.txt").write_text("mine")
    capsys.readouterr()
    assert main(["run", str(run_copy), "-m", "kalman2d"]) == 2
    assert "notes.txt" in capsys.readouterr().err
    assert main(["run", str(run_copy), "-m", "kalman2d", "--overwrite"]) == 0
    assert (out / "notes.txt").read_text() == "mine"


def test_eval_output_rules(run_copy, tmp_path, capsys):
    out = run_copy / "tracks" / "kalman2d"
    assert main(["run", str(run_copy), "-m", "kalman2d"]) == 0
    keep = tmp_path / "keep"
    keep.mkdir()
    (keep / "metrics.json").write_text("a user's metrics")
    for extra in ([], ["--overwrite"]):
        assert main(["eval", str(run_copy), str(out), "-o", str(keep), *extra]) == 2
    assert _tree(keep) == {"metrics.json": b"a user's metrics"}
    # beside a foreign tracker's files (no manifest): the default output, the tracks directory, is fine
    theirs = tmp_path / "theirs"
    theirs.mkdir()
    shutil.copy(out / "tracks.jsonl", theirs / "tracks.jsonl")
    assert main(["eval", str(run_copy), str(theirs)]) == 0
    assert main(["eval", str(run_copy), str(theirs)]) == 0  # its own metrics: replaced
    assert sorted(os.listdir(theirs)) == ["manifest.json", "metrics.json", "metrics.md", "tracks.jsonl"]


def test_bench_into_a_users_directory_is_refused_before_any_work(run_copy, tmp_path, capsys):
    keep = tmp_path / "keep"
    keep.mkdir()
    (keep / "index.html").write_text("my site")
    argv = ["bench", "--scenarios", "passing", "--runs", str(run_copy.parent), "--methods", "kalman2d",
            "--no-overlays", "-o", str(keep)]
    assert main(argv) == 2
    assert "holds files tracker bench did not write (index.html)" in capsys.readouterr().err
    assert main(argv + ["--overwrite"]) == 2  # index.html is the user's: never written over
    assert _tree(keep) == {"index.html": b"my site"}
    report = tmp_path / "report"
    assert main(argv[:-1] + [str(report)]) == 0
    assert main(argv[:-1] + [str(report)]) == 0  # its own report: replaced
    assert (report / "manifest.json").is_file() and not [n for n in os.listdir(tmp_path) if n.startswith(".")]
