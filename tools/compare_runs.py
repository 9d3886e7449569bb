"""Compare two run directories (``synth render`` outputs): the first difference, or none.

    python tools/compare_runs.py RUN_A RUN_B

Byte-for-byte: ground_truth.jsonl, camera.json, scenario.resolved.yaml, seqinfo.ini,
masks/, gt/, kitti/ (and frames/ when both have it); video.mp4 by its decoded
frames (the container may differ, e.g. in the encoder's tag).  run.json and
manifest.json are not compared (wall time, sizes).  Exit 0 when identical, 1 with
the first difference printed, 2 on a usage error.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

#: Files and folders compared byte for byte.
BYTE_ITEMS = ("ground_truth.jsonl", "camera.json", "scenario.resolved.yaml", "seqinfo.ini",
              "masks", "gt", "kitti", "frames")


def _files(root: Path, item: str) -> list[str]:
    p = root / item
    if p.is_file():
        return [item]
    if p.is_dir():
        return sorted(str(f.relative_to(root)) for f in p.rglob("*") if f.is_file())
    return []


def _first_byte_difference(a: Path, b: Path) -> str | None:
    for item in BYTE_ITEMS:
        fa, fb = _files(a, item), _files(b, item)
        if fa != fb:
            only = sorted(set(fa) ^ set(fb))
            return f"{item}: file lists differ ({len(fa)} vs {len(fb)}; e.g. {only[:3]})"
        for rel in fa:
            da, db = (a / rel).read_bytes(), (b / rel).read_bytes()
            if da != db:
                at = next((i for i, (x, y) in enumerate(zip(da, db)) if x != y), min(len(da), len(db)))
                line = da[:at].count(b"\n") + 1
                return f"{rel}: differs at byte {at} (line {line}; sizes {len(da)} vs {len(db)})"
    return None


def _frames(path: Path):
    import av

    with av.open(str(path)) as container:
        for frame in container.decode(video=0):
            yield frame.to_ndarray(format="rgb24")


def _first_video_difference(a: Path, b: Path, name: str = "video.mp4") -> str | None:
    va, vb = a / name, b / name
    if va.exists() != vb.exists():
        return f"{name}: present in only one run"
    if not va.exists():
        return None
    fa, fb = _frames(va), _frames(vb)
    k = 0
    while True:
        x, y = next(fa, None), next(fb, None)
        if x is None or y is None:
            return None if x is None and y is None else f"{name}: frame counts differ (from frame {k})"
        if x.shape != y.shape or not np.array_equal(x, y):
            n = int(np.count_nonzero(np.any(x != y, axis=-1))) if x.shape == y.shape else -1
            return f"{name}: decoded frame {k} differs ({n} pixels)"
        k += 1


def compare_runs(a: Path, b: Path) -> str | None:
    """The first difference between two run directories, or None."""
    return _first_byte_difference(a, b) or _first_video_difference(a, b) or _first_video_difference(a, b, "preview.mp4")


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2 or not all(Path(p).is_dir() for p in args):
        print(__doc__.strip(), file=sys.stderr)
        return 2
    diff = compare_runs(Path(args[0]), Path(args[1]))
    if diff is not None:
        print(f"DIFFERENT: {diff}")
        return 1
    print(f"identical: {args[0]} {args[1]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
