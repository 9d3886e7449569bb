"""Compare two run directories (or two folders of run directories) for identity.

    python tools/compare_runs.py BEFORE AFTER

BEFORE and AFTER are run directories written by ``synth render``, or folders whose
sub-folders are (matched by name).  Compared byte for byte: ``ground_truth.jsonl``,
``camera.json``, ``seqinfo.ini``, ``scenario.resolved.yaml``, everything under
``masks/``, ``gt/``, ``kitti/`` and ``frames/``; ``video.mp4`` decoded, frame by
frame (identical arrays: the container's metadata may differ).  ``run.json`` and
``manifest.json`` record times and versions and are not compared.

Prints one line per run and, for a difference, the first differing file (and the
first differing byte or frame); exits 1 if anything differs.  Made for refactors
that must not change an output (issue 8).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

BYTE_FILES = ("ground_truth.jsonl", "camera.json", "seqinfo.ini", "scenario.resolved.yaml")
BYTE_DIRS = ("masks", "gt", "kitti", "frames")
VIDEOS = ("video.mp4", "preview.mp4")


def _first_byte_difference(a: bytes, b: bytes) -> str:
    n = min(len(a), len(b))
    diff = np.flatnonzero(np.frombuffer(a[:n], np.uint8) != np.frombuffer(b[:n], np.uint8))
    if len(diff):
        i = int(diff[0])
        line = a[:i].count(b"\n") + 1
        return f"first difference at byte {i} (line {line})"
    return f"lengths differ ({len(a)} vs {len(b)} bytes)"


def _compare_bytes(rel: str, a: Path, b: Path) -> str | None:
    if a.exists() != b.exists():
        return f"{rel}: only in {'before' if a.exists() else 'after'}"
    if not a.exists():
        return None
    x, y = a.read_bytes(), b.read_bytes()
    return None if x == y else f"{rel}: {_first_byte_difference(x, y)}"


def _decoded_frames(path: Path):
    import av

    with av.open(str(path)) as container:
        for frame in container.decode(video=0):
            yield frame.to_ndarray(format="rgb24")


def _compare_video(rel: str, a: Path, b: Path) -> str | None:
    if a.exists() != b.exists():
        return f"{rel}: only in {'before' if a.exists() else 'after'}"
    if not a.exists():
        return None
    fa, fb = _decoded_frames(a), _decoded_frames(b)
    k = 0
    while True:
        x, y = next(fa, None), next(fb, None)
        if x is None or y is None:
            return None if x is None and y is None else f"{rel}: frame counts differ (from frame {k})"
        if x.shape != y.shape:
            return f"{rel}: frame {k}: shapes differ {x.shape} vs {y.shape}"
        if not np.array_equal(x, y):
            n = int((x != y).any(axis=-1).sum())
            return f"{rel}: frame {k}: {n} pixels differ (max |Δ| {int(np.abs(x.astype(int) - y).max())})"
        k += 1


def compare_run(before: Path, after: Path) -> list[str]:
    """The differences between two run directories (empty: identical outputs)."""
    problems = [p for p in (_compare_bytes(f, before / f, after / f) for f in BYTE_FILES) if p]
    for d in BYTE_DIRS:
        names = sorted({p.relative_to(before).as_posix() for p in (before / d).rglob("*") if p.is_file()}
                       | {p.relative_to(after).as_posix() for p in (after / d).rglob("*") if p.is_file()})
        for rel in names:
            p = _compare_bytes(rel, before / rel, after / rel)
            if p:
                problems.append(p)
                break  # the first differing file of the folder
    problems += [p for p in (_compare_video(v, before / v, after / v) for v in VIDEOS) if p]
    return problems


def _runs(before: Path, after: Path) -> list[tuple[str, Path, Path]]:
    if (before / "ground_truth.jsonl").exists():
        return [(before.name, before, after)]
    names = sorted({p.name for p in before.iterdir() if p.is_dir()} | {p.name for p in after.iterdir() if p.is_dir()})
    return [(n, before / n, after / n) for n in names]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("before", type=Path)
    ap.add_argument("after", type=Path)
    args = ap.parse_args(argv)
    failed = 0
    for name, a, b in _runs(args.before, args.after):
        if not a.is_dir() or not b.is_dir():
            print(f"{name}: DIFFERENT (only in {'before' if a.is_dir() else 'after'})")
            failed += 1
            continue
        problems = compare_run(a, b)
        n_files = sum(1 for d in BYTE_DIRS for p in (a / d).rglob("*") if p.is_file())
        print(f"{name}: " + ("identical" if not problems else "DIFFERENT") + f" ({n_files} files in "
              f"{', '.join(BYTE_DIRS)}, {', '.join(BYTE_FILES)}, video decoded)")
        for p in problems:
            print(f"  {p}")
        failed += bool(problems)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
