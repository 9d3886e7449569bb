"""The `synth` command line: list, overrides, argument errors; output safety of `render` (those need GL)."""
import os
from pathlib import Path

import numpy as np
import pytest

from synth.cli import apply_overrides, main
from synth.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def test_list_names_every_canonical_scenario(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    names = [line.split()[0] for line in out.splitlines()]
    for name in ("demo", "partial_occlusion", "total_occlusion", "sign_occlusion", "turning", "passing",
                 "highway_multi", "dense_50", "plates_10", "aerial_multi", "aerial_turning", "aerial_passing",
                 "aerial_sign"):
        assert name in names


def test_resolution_override_scales_K_and_keeps_the_view():
    sc = load_scenario(SCENARIOS / "demo.yaml")
    small = apply_overrides(sc, (320, 240), 1.0)
    assert (small.width, small.height, small.duration_s) == (320, 240, 1.0)
    assert small.n_frames == 30
    P = np.array([[10.0, -3.0, 0.5], [30.0, 2.0, 1.0]])
    uv, _ = sc.camera.project(P)
    uv_small, _ = small.camera.project(P)
    # same view at half the size: (u + ½)/2 − ½
    np.testing.assert_allclose(uv_small, (uv + 0.5) / 2 - 0.5, atol=1e-9)
    assert small.resolved["resolution"] == [320, 240]


@pytest.mark.parametrize("argv", [
    ["render", "x.yaml"],  # no -o
    ["render", "x.yaml", "-o", "out", "--resolution", "321"],  # not WxH (an odd size is checked like the file: test_scenario_limits.py)
    ["render", "x.yaml", "-o", "out", "--platform", "vulkan"],  # unknown platform
])
def test_argument_errors_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as err:
        main(argv)
    assert err.value.code == 2


# ------------------------------------------- outputs: a re-render never deletes what synth did not write
def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


_SMALL = ["--resolution", "320x240", "--duration", "0.2", "-q"]


def test_rerender_keeps_tracks_and_refuses_over_a_users_file(gl_platform, tmp_path, monkeypatch, capsys):
    from tracker.cli import main as tracker_main

    run = tmp_path / "R"
    render = ["render", str(SCENARIOS / "demo.yaml"), "-o", str(run), *_SMALL]
    assert main(render) == 0
    assert tracker_main(["run", str(run), "-m", "kalman2d"]) == 0  # R/tracks/kalman2d, as the README shows
    tracks = _tree(run / "tracks")
    assert main(render) == 0  # its own run, plus a nested output: replaced, the tracks kept
    assert _tree(run / "tracks") == tracks
    (run / "tracks" / "notes.txt").write_text("mine")
    before = _tree(run)
    capsys.readouterr()
    assert main(render) == 2
    assert "tracks/notes.txt" in capsys.readouterr().err and _tree(run) == before
    assert main(render + ["--overwrite"]) == 0  # synth's own files replaced, the others kept
    assert (run / "tracks" / "notes.txt").read_text() == "mine" and _tree(run / "tracks") == {
        k[len("tracks/"):]: v for k, v in before.items() if k.startswith("tracks/")}
    assert sorted(os.listdir(tmp_path)) == ["R"]
    # the current directory: written in place, no stray partial beside it
    cwd = tmp_path / "here"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    assert main(["render", str(SCENARIOS / "demo.yaml"), "-o", ".", *_SMALL]) == 0
    assert (cwd / "run.json").is_file() and sorted(os.listdir(tmp_path)) == ["R", "here"]


@pytest.mark.parametrize("case", ["empty path", "dangling symlink", "a user's file", "a user's directory"])
def test_render_refuses_outputs_that_are_not_its_own(tmp_path, case, capsys):
    (tmp_path / "afile").write_text("mine")
    (tmp_path / "keep").mkdir()
    (tmp_path / "keep" / "run.json").write_text("a file of the user's that happens to be called run.json")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    out = {"empty path": "", "dangling symlink": str(tmp_path / "dangling"), "a user's file": str(tmp_path / "afile"),
           "a user's directory": str(tmp_path / "keep")}[case]
    before = _tree(tmp_path)
    assert main(["render", str(SCENARIOS / "demo.yaml"), "-o", out, *_SMALL]) == 2
    assert "synth: error:" in capsys.readouterr().err
    assert _tree(tmp_path) == before and sorted(os.listdir(tmp_path)) == ["afile", "dangling", "keep"]
