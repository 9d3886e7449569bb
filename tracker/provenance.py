"""Where a result came from: package versions, the command, the machine, the source commit.

:func:`run_metadata` is what ``tracker bench`` writes into ``bench.json`` and
shows on its report page, so that a figure can be traced to the code and the
machine that made it.  Every probe is best-effort: one that cannot answer
(no git, no ``/proc``) gives ``None``, never an error.
"""
from __future__ import annotations

import datetime as _dt
import os
import platform
import shlex
import subprocess
import sys
from importlib import metadata
from pathlib import Path
from typing import Any, Sequence

import synth

__all__ = ["DISTRIBUTIONS", "run_metadata", "package_versions", "machine", "git_commit", "command_line"]

#: The distributions whose versions decide the figures (ours first).
DISTRIBUTIONS = ("traffic-synth", "numpy", "scipy", "opencv-python-headless", "av", "trackeval", "filterpy",
                 "matplotlib", "pyrender", "PyOpenGL", "tqdm", "trackers", "supervision", "norfair-enough")

_SOURCE_ROOT = Path(__file__).resolve().parent.parent


def package_versions(names: Sequence[str] = DISTRIBUTIONS) -> dict[str, str | None]:
    """``{distribution: version}`` (None where not installed), plus ``python``."""
    out: dict[str, str | None] = {"python": platform.python_version()}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = synth.__version__ if name == "traffic-synth" else None
    return out


def _field(path: str, key: str, sep: str) -> str | None:
    """The value of the first ``key SEP value`` line of a text file (``/proc/cpuinfo``, ``/etc/os-release``)."""
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            for line in f:
                name, found, value = line.partition(sep)
                if found and name.strip() == key:
                    return value.strip().strip('"') or None
    except OSError:
        return None
    return None


def machine() -> dict[str, Any]:
    """CPU model, core counts (logical, and usable by this process), memory, OS, kernel, Python."""
    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        usable = os.cpu_count()
    mem_kb = _field("/proc/meminfo", "MemTotal", ":")
    mem_gib = round(int(mem_kb.split()[0]) / 2**20, 1) if mem_kb and mem_kb.split()[0].isdigit() else None
    return {
        "cpu": _field("/proc/cpuinfo", "model name", ":") or platform.processor() or None,
        "cores_logical": os.cpu_count(),
        "cores_usable": usable,
        "memory_gib": mem_gib,
        "os": _field("/etc/os-release", "PRETTY_NAME", "=") or platform.system(),
        "kernel": f"{platform.system()} {platform.release()}",
        "arch": platform.machine(),
        "python": f"{platform.python_implementation()} {platform.python_version()}",
    }


def git_commit(root: Path = _SOURCE_ROOT) -> dict[str, Any] | None:
    """The commit of the source tree this code runs from (None outside a git work tree):
    ``{"commit", "dirty"}`` — dirty when tracked files differ from the commit."""
    def git(*args: str) -> str | None:
        try:
            r = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10)
        except (OSError, subprocess.TimeoutExpired):
            return None
        return r.stdout.strip() if r.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    if not commit:
        return None
    status = git("status", "--porcelain", "--untracked-files=no")
    return {"commit": commit, "dirty": bool(status) if status is not None else None}


def command_line(argv: Sequence[str] | None, prog: str) -> str:
    """The command as a shell would take it back: ``prog`` and ``argv`` quoted."""
    return shlex.join([prog, *argv]) if argv is not None else shlex.join([Path(sys.argv[0]).name, *sys.argv[1:]])


def run_metadata(command: str | None = None) -> dict[str, Any]:
    """Everything above, with the start time (UTC, ISO 8601) and the working directory."""
    return {
        "command": command,
        "cwd": os.getcwd(),
        "started": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "git": git_commit(),
        "versions": package_versions(),
        "machine": machine(),
    }
