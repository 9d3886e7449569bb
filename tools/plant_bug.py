"""Plant one bug in a throw-away copy of the tree and run tests against it.

    python tools/plant_bug.py FILE OLD NEW [pytest args …]

Copies the working tree (without .git, mutants/, .cache/) to a temporary directory,
replaces the one occurrence of the text OLD in FILE by NEW there, runs pytest with the
given arguments in that copy and prints KILLED (some test failed) or SURVIVED.  The
working tree itself is never modified.  docs/testing.md lists the bugs planted this way.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SKIP = {".git", "mutants", ".cache", ".venv", "runs", "report", ".pytest_cache", ".hypothesis", "__pycache__"}


def main(argv: list[str]) -> int:
    if len(argv) < 3:
        print(__doc__, file=sys.stderr)
        return 2
    rel, old, new, *pytest_args = argv
    with tempfile.TemporaryDirectory(prefix="plant-") as tmp:
        copy = Path(tmp) / "tree"
        shutil.copytree(ROOT, copy, ignore=lambda d, names: [n for n in names if n in SKIP])
        target = copy / rel
        text = target.read_text()
        if text.count(old) != 1:
            print(f"{rel}: the text to replace occurs {text.count(old)} times (expected once)", file=sys.stderr)
            return 2
        target.write_text(text.replace(old, new))
        env = dict(os.environ, PYTHONPATH=str(copy))
        r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *pytest_args],
                           cwd=copy, env=env, capture_output=True, text=True)
        summary = [ln for ln in r.stdout.splitlines() if ln.startswith("FAILED") or " passed" in ln or " failed" in ln]
        print("KILLED" if r.returncode else "SURVIVED", "|", "; ".join(summary[-2:]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
