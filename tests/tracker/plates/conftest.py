"""Renders for the plate tests: 640×480 (plates at 320×240 are half as long, below what
anything reads), cached like tests/scenarios/conftest.py under $SCENARIO_RENDER_CACHE."""
from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from tracker.bench import synth_command

ROOT = Path(__file__).resolve().parents[3]
CACHE = Path(os.environ.get("SCENARIO_RENDER_CACHE", ROOT / ".cache" / "scenario-renders"))
RESOLUTION = "640x480"


def render_640(name: str) -> Path:
    scenario = ROOT / "scenarios" / f"{name}.yaml"
    args = ["--resolution", RESOLUTION]
    h = hashlib.sha256(scenario.read_bytes())
    h.update(repr(args).encode())
    for src in sorted((ROOT / "synth").rglob("*.py")):
        h.update(src.read_bytes())
    out = CACHE / f"{name}-{h.hexdigest()[:16]}"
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
        proc = subprocess.run(synth_command() + ["render", str(scenario), "-o", str(tmp)] + args,
                              capture_output=True, text=True, timeout=1200)
        if proc.returncode != 0:
            shutil.rmtree(tmp, ignore_errors=True)
            msg = (proc.stderr or proc.stdout).strip()
            if any(k in msg.lower() for k in ("opengl", "osmesa", "egl", "gl platform")) and "Traceback" not in msg:
                pytest.skip(f"rendering is not available here: {msg.splitlines()[-1]}")
            pytest.fail(f"render of {name} failed: {msg.splitlines()[-1] if msg else proc.returncode}", pytrace=False)
        os.replace(tmp, out)
        return out


@pytest.fixture(scope="session")
def plate_runs():
    return render_640
