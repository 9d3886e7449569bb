"""The `tracker` command: run → eval end to end, errors and exit codes."""
import json
import shutil

from tracker.cli import main


def test_methods_lists_one_line_each(capsys):
    assert main(["methods"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert [l.split()[0] for l in lines] == ["kalman2d", "klt"]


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
