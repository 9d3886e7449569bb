"""Cached renders of the canonical scenarios for the test suite (tests/scenarios/conftest.py,
tests/tracker/plates/conftest.py): made once with the synth CLI, kept under
$SCENARIO_RENDER_CACHE (default ``.cache/scenario-renders/``) by a hash of the scenario file,
the render options and the generator's source; delete the folder to force a re-render.

A render that fails because no OpenGL platform works skips the test with the generator's
message; any other render failure fails it."""
from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from tracker.bench import synth_command

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
CACHE = Path(os.environ.get("SCENARIO_RENDER_CACHE", ROOT / ".cache" / "scenario-renders"))
NO_GL_HINTS = ("opengl", "osmesa", "egl", "gl platform", "no platform", "pyopengl")


def cache_key(scenario: Path, args: list[str]) -> str:
    h = hashlib.sha256(scenario.read_bytes())
    h.update(repr(args).encode())
    for src in sorted((ROOT / "synth").rglob("*.py")):
        h.update(src.read_bytes())
    return h.hexdigest()[:16]


def _done(out: Path) -> bool:
    return (out / "video.mp4").is_file() and (out / "ground_truth.jsonl").is_file()


def cached_render(name: str, args: list[str]) -> Path:
    """The render of ``scenarios/NAME.yaml`` with the synth CLI options ``args``, from the cache
    or made now (skips when the scenario does not exist)."""
    scenario = SCENARIOS / f"{name}.yaml"
    if not scenario.is_file():
        pytest.skip(f"{scenario} does not exist yet")
    out = CACHE / f"{name}-{cache_key(scenario, args)}"
    if _done(out):
        return out
    CACHE.mkdir(parents=True, exist_ok=True)
    # one render of a cache entry at a time: `pytest -n` runs workers side by side (`make test`)
    with open(CACHE / f".{out.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if _done(out):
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
