"""Output directories: atomic, and never deleting what the tool did not write (no GL)."""
import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from synth.outputs import MANIFEST, OutputDir, OutputError, read_manifest


def _write(target, files, kind="synth-run", **kw) -> Path:
    with OutputDir(target, kind, **kw) as tmp:
        for rel, text in files.items():
            (tmp / rel).parent.mkdir(parents=True, exist_ok=True)
            (tmp / rel).write_text(text)
    return Path(target)


def _listing(root: Path) -> dict[str, str]:
    """Every file under root (hidden ones included) → content."""
    return {str(p.relative_to(root)): p.read_text() for p in sorted(root.rglob("*")) if p.is_file()}


def test_a_new_output_appears_whole_with_its_manifest(tmp_path):
    _write(tmp_path / "run", {"run.json": "{}", "masks/000000.png": "m"})
    assert sorted(os.listdir(tmp_path)) == ["run"]  # no partial, no lock left
    m = read_manifest(tmp_path / "run")
    assert m["synth-run"].complete and m["synth-run"].files == {"run.json": 2, "masks/000000.png": 1}
    assert m["synth-run"].dirs == ("masks",)
    assert (tmp_path / "run").stat().st_mode & 0o777 != 0o700  # not mkdtemp's private mode


def test_an_error_inside_leaves_nothing(tmp_path):
    with pytest.raises(RuntimeError):
        with OutputDir(tmp_path / "run", "synth-run") as tmp:
            (tmp / "half.txt").write_text("x")
            raise RuntimeError("boom")
    assert os.listdir(tmp_path) == []


def test_an_error_inside_an_existing_output_leaves_it_as_it_was(tmp_path):
    run = _write(tmp_path / "run", {"run.json": "old"})
    before = _listing(run)
    with pytest.raises(KeyboardInterrupt):
        with OutputDir(run, "synth-run") as tmp:
            (tmp / "run.json").write_text("new")
            raise KeyboardInterrupt
    assert _listing(run) == before


def test_replaces_its_own_output_and_removes_only_its_old_files(tmp_path):
    run = _write(tmp_path / "run", {"run.json": "1", "preview.mp4": "p", "frames/000000.png": "f"})
    _write(run, {"run.json": "2"})
    assert _listing(run).keys() == {"run.json", MANIFEST}
    assert (run / "run.json").read_text() == "2" and sorted(os.listdir(tmp_path)) == ["run"]


def test_a_users_directory_is_refused_and_untouched(tmp_path):
    keep = tmp_path / "keep"
    keep.mkdir()
    (keep / "thesis.tex").write_text("years of work")
    with pytest.raises(OutputError, match=r"keep: exists and holds files synth render did not write \(thesis.tex\)"):
        _write(keep, {"run.json": "{}"})
    assert _listing(keep) == {"thesis.tex": "years of work"} and os.listdir(tmp_path) == ["keep"]
    # --overwrite only adds beside them
    _write(keep, {"run.json": "{}"}, overwrite=True)
    assert _listing(keep).keys() == {"thesis.tex", "run.json", MANIFEST}
    assert (keep / "thesis.tex").read_text() == "years of work"


def test_a_users_file_is_refused_not_renamed(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("mine")
    for overwrite in (False, True):
        with pytest.raises(OutputError, match="exists and is not a directory"):
            _write(afile, {"run.json": "{}"}, overwrite=overwrite)
    assert os.listdir(tmp_path) == ["afile"] and afile.read_text() == "mine"


def test_an_output_holding_a_users_file_is_refused_or_with_overwrite_keeps_it(tmp_path):
    run = _write(tmp_path / "run", {"run.json": "1", "masks/000000.png": "m"})
    (run / "masks" / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match=r"holds files synth render did not write \(masks/notes.txt\).*--overwrite"):
        _write(run, {"run.json": "2"})
    assert (run / "run.json").read_text() == "1"
    _write(run, {"run.json": "2"}, overwrite=True)
    assert _listing(run) == {"run.json": "2", "masks/notes.txt": "mine", MANIFEST: (run / MANIFEST).read_text()}


def test_nested_outputs_survive_a_replace(tmp_path):
    run = _write(tmp_path / "run", {"run.json": "1", "video.mp4": "v"})
    tracks = _write(run / "tracks" / "kalman2d", {"tracks.jsonl": "t", "run.json": "{}"}, kind="tracker-tracks")
    _write(tracks, {"metrics.json": "{}"}, kind="tracker-metrics", beside_others=True)
    before = _listing(tracks)
    _write(run, {"run.json": "2", "video.mp4": "w"})
    assert _listing(tracks) == before and (run / "video.mp4").read_text() == "w"


def test_a_file_changed_since_written_is_not_replaced_without_overwrite(tmp_path):
    run = _write(tmp_path / "run", {"ground_truth.jsonl": "exact"})
    (run / "ground_truth.jsonl").write_text("hand-corrected labels")
    with pytest.raises(OutputError, match=r"ground_truth.jsonl: changed since synth render wrote it"):
        _write(run, {"ground_truth.jsonl": "new"})
    assert (run / "ground_truth.jsonl").read_text() == "hand-corrected labels"
    _write(run, {"ground_truth.jsonl": "new"}, overwrite=True)
    assert (run / "ground_truth.jsonl").read_text() == "new"


def test_a_users_file_where_the_output_goes_is_refused_even_with_overwrite(tmp_path):
    keep = tmp_path / "keep"
    keep.mkdir()
    (keep / "run.json").write_text("mine")
    with pytest.raises(OutputError, match=r"keep/run.json: already there and was not written by synth render"):
        OutputDir(keep, "synth-run", overwrite=True, planned=("run.json",))
    with pytest.raises(OutputError, match=r"keep/run.json: already there"):  # found at the commit too
        _write(keep, {"run.json": "new"}, overwrite=True)
    assert _listing(keep) == {"run.json": "mine"}


def test_another_kinds_files_are_never_replaced(tmp_path):
    run = _write(tmp_path / "run", {"run.json": "synth", "video.mp4": "v"})
    before = _listing(run)
    for overwrite in (False, True):
        with pytest.raises(OutputError, match=r"run/run.json: already there and belongs to the synth render output"):
            _write(run, {"run.json": "tracker", "tracks.jsonl": "t"}, kind="tracker-tracks", overwrite=overwrite,
                   planned=("run.json", "tracks.jsonl"))
    assert _listing(run) == before


def test_replacing_tracks_drops_their_metrics_but_nothing_else(tmp_path):
    t = _write(tmp_path / "t", {"tracks.jsonl": "1"}, kind="tracker-tracks")
    _write(t, {"metrics.json": "m"}, kind="tracker-metrics", beside_others=True)
    _write(t, {"tracks.jsonl": "2"}, kind="tracker-tracks", replaces=("tracker-tracks", "tracker-metrics"))
    assert _listing(t).keys() == {"tracks.jsonl", MANIFEST} and set(read_manifest(t)) == {"tracker-tracks"}


def test_metrics_beside_a_foreign_trackers_files(tmp_path):
    t = tmp_path / "theirs"
    t.mkdir()
    (t / "tracks.jsonl").write_text("from another tracker")
    _write(t, {"metrics.json": "1"}, kind="tracker-metrics", beside_others=True)
    _write(t, {"metrics.json": "2"}, kind="tracker-metrics", beside_others=True)
    assert (t / "tracks.jsonl").read_text() == "from another tracker" and (t / "metrics.json").read_text() == "2"
    (t / "metrics.json").unlink()
    (t / "metrics.json").write_text("a user's metrics")  # not ours any more: size differs
    with pytest.raises(OutputError, match="changed since"):
        _write(t, {"metrics.json": "3"}, kind="tracker-metrics", beside_others=True)


@pytest.mark.parametrize("name", ["", "."])
def test_empty_path_refused_and_dot_is_the_current_directory(tmp_path, monkeypatch, name):
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    if name == "":
        with pytest.raises(OutputError, match="output path is empty"):
            OutputDir("", "synth-run")
        return
    _write(".", {"run.json": "1"})
    _write(".", {"run.json": "2"})  # again: replaces its own output in place, the directory stays
    assert _listing(cwd).keys() == {"run.json", MANIFEST}
    assert os.listdir(tmp_path) == ["cwd"]  # no stray partial beside it


def test_symlinks(tmp_path):
    dangling = tmp_path / "dangling"
    dangling.symlink_to(tmp_path / "nowhere")
    with pytest.raises(OutputError, match="symbolic link to .*nowhere, which does not exist"):
        _write(dangling, {"run.json": "1"})
    assert not (tmp_path / "nowhere").exists()
    real = _write(tmp_path / "real", {"run.json": "1"})
    link = tmp_path / "link"
    link.symlink_to(real)
    _write(link, {"run.json": "2"})
    assert link.is_symlink() and (real / "run.json").read_text() == "2"
    assert sorted(os.listdir(tmp_path)) == ["dangling", "link", "real"]  # no .old-* left


def test_a_manifest_that_is_not_ours_is_refused(tmp_path):
    d = tmp_path / "d"
    d.mkdir()
    (d / MANIFEST).write_text('{"name": "my npm-ish project"}')
    with pytest.raises(OutputError, match="manifest.json: not a manifest of this tool"):
        _write(d, {"run.json": "1"}, overwrite=True)
    assert _listing(d) == {MANIFEST: '{"name": "my npm-ish project"}'}


def test_an_interrupted_commit_is_recognised_as_its_own(tmp_path):
    """After a SIGKILL between the journal and the end of a commit, the manifest lists
    the kind as incomplete with every path it may have left: the next write replaces them."""
    run = _write(tmp_path / "run", {"run.json": "1", "old.txt": "o"})
    data = json.loads((run / MANIFEST).read_text())
    data["outputs"]["synth-run"].update(complete=False, files={"run.json": None, "old.txt": None, "new.txt": None})
    (run / MANIFEST).write_text(json.dumps(data))
    (run / "new.txt").write_text("half-moved")
    _write(run, {"run.json": "2"})
    assert _listing(run).keys() == {"run.json", MANIFEST} and read_manifest(run)["synth-run"].complete


_HOLD = textwrap.dedent("""
    import os, sys, time
    from synth.outputs import OutputDir
    with OutputDir(sys.argv[1], "synth-run") as tmp:
        (tmp / "video.mp4").write_text("half")
        print(tmp, flush=True)
        time.sleep(60)
""")


def _holder(target: Path) -> tuple[subprocess.Popen, Path]:
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    p = subprocess.Popen([sys.executable, "-c", _HOLD, str(target)], stdout=subprocess.PIPE, text=True, env=env)
    return p, Path(p.stdout.readline().strip())


@pytest.mark.parametrize("existing", [False, True], ids=["new target", "existing target"])
def test_a_killed_writers_partial_is_removed_by_the_next_write_a_live_one_refuses(tmp_path, existing):
    target = tmp_path / "run"
    if existing:
        _write(target, {"run.json": "1"})
    p, partial = _holder(target)
    try:
        assert partial.is_dir() and Path(f"{partial}.lock").is_file()
        with pytest.raises(OutputError, match=rf"another process \(pid {p.pid}\) is writing"):
            OutputDir(target, "synth-run")
        assert partial.is_dir()
    finally:
        p.send_signal(signal.SIGKILL)
        p.wait()
    assert partial.is_dir()  # SIGKILL: nothing could clean up
    (tmp_path / ".run.partial-not-ours").mkdir()  # a look-alike without our lock file is not touched
    _write(target, {"run.json": "2"})
    assert not partial.exists() and not Path(f"{partial}.lock").exists()
    assert sorted(os.listdir(tmp_path)) == [".run.partial-not-ours", "run"]
    assert _listing(target).keys() == {"run.json", MANIFEST}
