"""Interrupts: SIGINT / SIGTERM stop a command with one line and 130 / 143, leaving
no partial output and the previous output intact; a SIGKILL's leftovers are removed
by the next run.  Real subprocesses, signals at several moments."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "scenarios" / "demo.yaml"
ENV = dict(os.environ, PYTHONPATH=str(ROOT), PYOPENGL_PLATFORM=os.environ.get("PYOPENGL_PLATFORM", "egl"))


def cli(prog: str) -> list[str]:
    """The console script beside this Python (``python -m`` where there is none)."""
    exe = Path(sys.executable).parent / prog
    return [str(exe)] if exe.is_file() else [sys.executable, "-m", f"{prog}.cli"]


def handlers_installed(pid: int) -> bool:
    """SIGTERM caught: the command's handlers are in place (Python alone leaves SIGTERM at its default)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    caught = int(next(line.split()[1] for line in status.splitlines() if line.startswith("SigCgt:")), 16)
    return bool(caught >> (signal.SIGTERM - 1) & 1)


def wait_for(pred, proc: subprocess.Popen, timeout_s: float = 60.0) -> None:
    t0 = time.monotonic()
    while not pred():
        assert proc.poll() is None, f"exited {proc.returncode} before the moment to signal: {proc.communicate()}"
        assert time.monotonic() - t0 < timeout_s, "timed out waiting for the moment to signal"
        time.sleep(0.005)


def signal_at(cmd: list[str], cwd: Path, sig: int, moment, delay_s: float = 0.0) -> tuple[int, str, float]:
    """Start ``cmd``, wait for ``moment(proc)``, sleep ``delay_s``, send ``sig``; (exit status, stderr, seconds to exit)."""
    proc = subprocess.Popen(cmd, cwd=cwd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: moment(proc), proc)
        time.sleep(delay_s)
        t = time.monotonic()
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        return proc.returncode, err, time.monotonic() - t
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def started(proc):
    return handlers_installed(proc.pid)


def tree(root: Path) -> dict[str, int]:
    """Every path under root (hidden included) → size (directories −1)."""
    return {str(p.relative_to(root)): (p.stat().st_size if p.is_file() else -1) for p in sorted(root.rglob("*"))}


def assert_stopped(rc: int, err: str, took_s: float, sig: int, prog: str) -> None:
    assert rc == 128 + sig, err
    lines = err.strip().splitlines()
    assert lines == [f"{prog}: interrupted by {signal.Signals(sig).name}; stopped (no partial output left)"], err
    assert took_s < 10, f"took {took_s:.1f} s to stop"


# ----------------------------------------------------------- the module itself
_SWALLOWED = textwrap.dedent("""
    import os, signal, sys, time
    from synth import interrupts
    from synth.outputs import OutputDir

    def main(argv):
        with OutputDir(sys.argv[1], "synth-run") as tmp:
            (tmp / "run.json").write_text("{}")
            try:  # what trimesh does around its optional imports
                os.kill(os.getpid(), signal.SIG%s)
                time.sleep(5)
            except BaseException:
                pass
        print("committed anyway")
        return 0

    sys.exit(interrupts.run_command("demo", main, None))
""")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_swallowed_signal_still_stops_the_command_before_its_commit(tmp_path, sig):
    code = _SWALLOWED % signal.Signals(sig).name[3:]
    p = subprocess.run([sys.executable, "-c", code, str(tmp_path / "out")], env=ENV, capture_output=True, text=True,
                       timeout=60)
    assert_stopped(p.returncode, p.stderr, 0, sig, "demo")
    assert "committed" not in p.stdout and os.listdir(tmp_path) == []


_DEFERRED = textwrap.dedent("""
    import os, signal, sys
    from synth import interrupts

    def main(argv):
        with interrupts.deferred():
            os.kill(os.getpid(), signal.SIGINT)
            print("the deferred block ran to its end", flush=True)
        print("not reached", flush=True)
        return 0

    sys.exit(interrupts.run_command("demo", main, None))
""")


def test_a_signal_inside_deferred_is_raised_when_the_block_ends():
    p = subprocess.run([sys.executable, "-c", _DEFERRED], env=ENV, capture_output=True, text=True, timeout=60)
    assert p.returncode == 130 and p.stdout == "the deferred block ran to its end\n", (p.stdout, p.stderr)


def test_run_command_in_a_library_restores_the_handlers():
    from synth import interrupts

    before = {s: signal.getsignal(s) for s in interrupts.SIGNALS}
    assert interrupts.run_command("demo", lambda argv: 7, None) == 7
    assert {s: signal.getsignal(s) for s in interrupts.SIGNALS} == before and interrupts.pending() is None


# ------------------------------------------------------------------ synth render
@pytest.fixture(scope="module")
def previous_run(tmp_path_factory, gl_platform) -> Path:
    """A finished run, with tracks of a tracker nested in it, that no interrupt may change."""
    d = tmp_path_factory.mktemp("interrupted")
    subprocess.run(cli("synth") + ["render", str(SCENARIO), "-o", "R", "--resolution", "320x240", "--duration",
                                   "0.3", "-q"], cwd=d, env=ENV, check=True, capture_output=True, timeout=300)
    subprocess.run(cli("tracker") + ["run", "R", "-m", "kalman2d"], cwd=d, env=ENV, check=True, capture_output=True,
                   timeout=300)
    return d / "R"


def _render_cmd(duration_s: float = 2.0) -> list[str]:
    return cli("synth") + ["render", str(SCENARIO), "-o", "R", "--resolution", "320x240", "--duration",
                           str(duration_s), "-q"]


def _mid_render(run: Path):
    """The render is under way: its partial directory holds the first masks."""
    return lambda proc: any((p / "masks" / "000003.png").exists() for p in run.glob(".partial-*") if p.is_dir())


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("when", ["imports", "imports+0.15s", "imports+0.4s", "mid-render"])
def test_render_interrupted_leaves_the_previous_run_intact(previous_run, sig, when):
    before = tree(previous_run)
    moment = _mid_render(previous_run) if when == "mid-render" else started
    delay = float(when.split("+")[1][:-1]) if "+" in when else 0.0
    rc, err, took = signal_at(_render_cmd(), previous_run.parent, sig, moment, delay)
    assert_stopped(rc, err, took, sig, "synth")
    assert tree(previous_run) == before
    assert sorted(os.listdir(previous_run.parent)) == ["R"]


def test_render_killed_leaves_a_partial_the_next_render_removes(previous_run, tmp_path):
    work = tmp_path / "w"
    work.mkdir()
    # a fresh target: the partial is a hidden sibling
    rc, _, _ = signal_at(_render_cmd(), work, signal.SIGKILL,
                         lambda proc: any((p / "masks" / "000003.png").exists() for p in work.glob(".R.partial-*")))
    assert rc == -signal.SIGKILL
    left = sorted(os.listdir(work))
    assert len(left) == 2 and left[0].startswith(".R.partial-") and left[1] == left[0] + ".lock"
    p = subprocess.run(_render_cmd(0.2), cwd=work, env=ENV, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert sorted(os.listdir(work)) == ["R"]


_DURING_INSTALL = textwrap.dedent("""
    import os, signal, sys
    from synth import interrupts
    real = signal.signal
    def arrives_right_after(s, h):  # SIGTERM comes the moment its own handler is in
        old = real(s, h)
        if s == signal.SIGTERM:
            os.kill(os.getpid(), signal.SIGTERM)
        return old
    signal.signal = arrives_right_after
    interrupts.install_for_console("__main__", "demo")
    signal.signal = real
    print("installed")
    sys.exit(interrupts.run_command("demo", lambda argv: 0, []))
""")


def test_a_signal_while_the_handlers_go_in_is_reported_not_raised():
    """The command defers before it installs its handlers: a SIGTERM between the two is recorded and
    reported by run_command (143, one line), not raised from inside the install (a traceback, 1)."""
    p = subprocess.run([sys.executable, "-c", _DURING_INSTALL], env=ENV, capture_output=True, text=True, timeout=60)
    assert p.returncode == 143 and p.stdout == "installed\n" and "Traceback" not in p.stderr, (p.returncode, p.stderr)
