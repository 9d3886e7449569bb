"""Session fixtures for the scenario tests: short low-resolution renders of the
canonical scenarios, made once with the synth CLI and cached by a hash of the
scenario file, the render options and the generator's source under
``.cache/scenario-renders/`` (delete it to force a re-render).

A render that fails because no OpenGL platform works skips the tests with the
generator's message; any other render failure fails them.
"""
from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
import subprocess
from collections import Counter
from pathlib import Path

import pytest

from tracker.bench import synth_command
from tracker.eval import match_frames, read_ground_truth
from tracker.io import Sequence, TrackFrame
from tracker.methods import create_method

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"
CACHE = Path(os.environ.get("SCENARIO_RENDER_CACHE", ROOT / ".cache" / "scenario-renders"))
#: test renders: small and short enough for a test suite
RESOLUTION = os.environ.get("SCENARIO_TEST_RESOLUTION", "320x240")
NO_GL_HINTS = ("opengl", "osmesa", "egl", "gl platform", "no platform", "pyopengl")


def _key(scenario: Path, args: list[str]) -> str:
    h = hashlib.sha256(scenario.read_bytes())
    h.update(repr(args).encode())
    for src in sorted((ROOT / "synth").rglob("*.py")):
        h.update(src.read_bytes())
    return h.hexdigest()[:16]


def render(name: str, duration_s: float | None = None, resolution: str | None = None) -> Path:
    """The cached render of scenario ``name`` at the test resolution, or at ``resolution``
    ("WxH": a test that needs another, e.g. the scenario's own; say why in the test)."""
    scenario = SCENARIOS / f"{name}.yaml"
    if not scenario.is_file():
        pytest.skip(f"{scenario} does not exist yet")
    args = ["--resolution", resolution or RESOLUTION] + (["--duration", str(duration_s)] if duration_s else [])
    out = CACHE / f"{name}-{_key(scenario, args)}"
    if (out / "video.mp4").is_file() and (out / "ground_truth.jsonl").is_file():
        return out
    CACHE.mkdir(parents=True, exist_ok=True)
    # one render of a cache entry at a time: `pytest -n` runs workers side by side (`make test`)
    with open(CACHE / f".{out.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if (out / "video.mp4").is_file() and (out / "ground_truth.jsonl").is_file():
            return out  # another worker made it meanwhile
        tmp = CACHE / f".{out.name}.tmp"
        shutil.rmtree(tmp, ignore_errors=True)
        cmd = synth_command() + ["render", str(scenario), "-o", str(tmp)] + args
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1200)
        if proc.returncode != 0:
            shutil.rmtree(tmp, ignore_errors=True)
            msg = (proc.stderr or proc.stdout).strip()
            last = msg.splitlines()[-1] if msg else f"exit {proc.returncode}"
            if any(h in msg.lower() for h in NO_GL_HINTS) and "Traceback" not in msg:
                pytest.skip(f"rendering is not available here: {last}")
            pytest.fail(f"`{' '.join(cmd)}` failed (exit {proc.returncode}): {last}", pytrace=False)
        os.replace(tmp, out)
        return out


class ScenarioRuns:
    """Renders and tracker outputs of the scenarios, each made once per session."""

    def __init__(self) -> None:
        self._runs: dict[tuple[str, str | None], Path] = {}
        self._tracks: dict[tuple, list[TrackFrame]] = {}

    def run_dir(self, name: str, resolution: str | None = None) -> Path:
        if (name, resolution) not in self._runs:
            self._runs[name, resolution] = render(name, resolution=resolution)
        return self._runs[name, resolution]

    def tracks(self, name: str, method: str, overrides: dict | None = None,
               resolution: str | None = None) -> list[TrackFrame]:
        """The method's tracks of the render (``overrides``: its parameters, as ``tracker run -p``);
        each frame's ``reid`` records kept where the method makes them."""
        key = (name, method, tuple(sorted((overrides or {}).items())), resolution)
        if key not in self._tracks:
            seq = Sequence(self.run_dir(name, resolution))
            m = create_method(method, seq.camera, seq.fps, overrides)
            self._tracks[key] = [TrackFrame(k, tuple(m.update(f)), m.take_reid_records()) for k, f in seq]
        return self._tracks[key]

    def ids_per_vehicle(self, name: str, method: str, overrides: dict | None = None,
                        resolution: str | None = None) -> dict[int, Counter]:
        """GT vehicle id → Counter of the track ids matched to it (IoU ≥ 0.5, per frame)."""
        gt = read_ground_truth(self.run_dir(name, resolution))
        frames = self.tracks(name, method, overrides, resolution)
        out: dict[int, Counter] = {}
        for g, tf, fm in zip(gt.frames, frames, match_frames(gt.frames, frames)):
            for row, ti in fm.pairs.items():
                out.setdefault(int(g.ids[row]), Counter())[tf.tracks[ti].id] += 1
        return out


@pytest.fixture(scope="session")
def scenario_runs() -> ScenarioRuns:
    return ScenarioRuns()
