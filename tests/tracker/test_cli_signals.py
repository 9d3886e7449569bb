"""`tracker run / eval / bench` interrupted: SIGINT → 130, SIGTERM → 143, one line,
no partial output, the previous output intact.  Real subprocesses."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from _synthetic_run import SynthVehicle, make_run

ROOT = Path(__file__).resolve().parents[2]
ENV = dict(os.environ, PYTHONPATH=str(ROOT), PYOPENGL_PLATFORM=os.environ.get("PYOPENGL_PLATFORM", "egl"))
SIGNALS = pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])


def cli(prog: str) -> list[str]:
    exe = Path(sys.executable).parent / prog
    return [str(exe)] if exe.is_file() else [sys.executable, "-m", f"{prog}.cli"]


def handlers_installed(proc) -> bool:
    """SIGTERM caught: the command's handlers are in place (Python alone leaves it at its default)."""
    try:
        status = Path(f"/proc/{proc.pid}/status").read_text()
    except OSError:
        return False
    caught = int(next(line.split()[1] for line in status.splitlines() if line.startswith("SigCgt:")), 16)
    return bool(caught >> (signal.SIGTERM - 1) & 1)


def has_open(name: str):
    """The process has a file called ``name`` open (the video being tracked)."""
    def moment(proc) -> bool:
        try:
            return any(os.readlink(f"/proc/{proc.pid}/fd/{fd}").endswith(name) for fd in os.listdir(f"/proc/{proc.pid}/fd"))
        except OSError:
            return False
    return moment


def signal_at(cmd, cwd, sig, moment, delay_s=0.0):
    proc = subprocess.Popen(cmd, cwd=cwd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.monotonic()
        while not moment(proc):
            assert proc.poll() is None, f"exited {proc.returncode} before the moment to signal: {proc.communicate()}"
            assert time.monotonic() - t0 < 60
            time.sleep(0.005)
        time.sleep(delay_s)
        t = time.monotonic()
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        return proc.returncode, err, time.monotonic() - t
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def tree(root: Path) -> dict[str, int]:
    return {str(p.relative_to(root)): (p.stat().st_size if p.is_file() else -1) for p in sorted(root.rglob("*"))}


def assert_stopped(rc, err, took_s, sig):
    assert rc == 128 + sig, err
    assert err.strip().splitlines() == [
        f"tracker: interrupted by {signal.Signals(sig).name}; stopped (no partial output left)"], err
    assert took_s < 10, f"took {took_s:.1f} s to stop"


@pytest.fixture(scope="module")
def long_run(tmp_path_factory) -> Path:
    """A 400-frame run (a few seconds of tracking) with a previous tracks output and its metrics."""
    d = tmp_path_factory.mktemp("long")
    run = make_run(d / "long", [SynthVehicle(1, -25.0, -2.0, 0.0, 1.5)], n_frames=400)
    subprocess.run(cli("tracker") + ["run", str(run), "-m", "kalman2d"], env=ENV, check=True, capture_output=True)
    subprocess.run(cli("tracker") + ["eval", str(run), str(run / "tracks" / "kalman2d")], env=ENV, check=True,
                   capture_output=True)
    return run


@SIGNALS
@pytest.mark.parametrize("when", ["imports", "imports+0.3s", "tracking"])
def test_run_interrupted(long_run, sig, when):
    before = tree(long_run.parent)
    moment = has_open("video.mp4") if when == "tracking" else handlers_installed
    delay = 0.3 if when != "imports" else 0.0
    rc, err, took = signal_at(cli("tracker") + ["run", str(long_run), "-m", "kalman2d"], long_run.parent, sig,
                              moment, delay)
    assert_stopped(rc, err, took, sig)
    assert tree(long_run.parent) == before


@SIGNALS
@pytest.mark.parametrize("delay_s", [0.0, 0.8])
def test_eval_interrupted(long_run, sig, delay_s):
    before = tree(long_run.parent)
    rc, err, took = signal_at(cli("tracker") + ["eval", str(long_run), str(long_run / "tracks" / "kalman2d")],
                              long_run.parent, sig, handlers_installed, delay_s)
    assert_stopped(rc, err, took, sig)
    assert tree(long_run.parent) == before


@SIGNALS
def test_bench_interrupted_while_tracking(long_run, tmp_path, sig):
    report = tmp_path / "report"
    report.mkdir()
    (report / "keep.txt").write_text("not the bench's")
    cmd = cli("tracker") + ["bench", "--scenarios", "long", "--runs", str(long_run.parent), "--methods", "kalman2d",
                            "--no-overlays", "-o", str(report), "--overwrite"]
    rc, err, took = signal_at(cmd, tmp_path, sig, has_open("video.mp4"), 0.3)
    assert_stopped(rc, err, took, sig)
    assert tree(report) == {"keep.txt": 15} and os.listdir(tmp_path) == ["report"]


def test_bench_stops_its_synth_child_which_leaves_no_partial_run(tmp_path):
    from synth.gl import GLUnavailableError, select_platform

    try:
        select_platform(None)
    except GLUnavailableError as exc:
        pytest.skip(f"no OpenGL platform: {exc}")
    runs = tmp_path / "runs"
    cmd = cli("tracker") + ["bench", "--scenarios", "demo", "--scenario-dir", str(ROOT / "scenarios"), "--runs",
                            str(runs), "--methods", "kalman2d", "--no-overlays", "--render-arg=--resolution=320x240",
                            "--render-arg=--duration=3", "-o", str(tmp_path / "report")]

    def rendering(proc) -> bool:
        return any((p / "masks" / "000003.png").exists() for p in runs.glob(".demo.partial-*"))

    rc, err, took = signal_at(cmd, tmp_path, signal.SIGTERM, rendering)
    assert_stopped(rc, err, took, signal.SIGTERM)
    assert os.listdir(runs) == [] and os.listdir(tmp_path) == ["runs"]
