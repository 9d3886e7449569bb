"""Time the FES of a population, numpy against numba (docs/kcmk3d.md, "Speed").

    python -m tracker.methods.kcmk3d.speed RUN_DIR [--frame K] [--repeats R]

Reads frame K of a run and the *first listed* vehicle's true shape and pose from its
ground truth (a measurement tool, like ``tracker eval``: no tracker reads it), draws
populations of 100, 500 and 2000 hypotheses around that pose (σ 0.5 m, 0.5 m,
10°) and prints the best of R timings in ms: the hidden-line test alone, the
rectangles and lookups alone, and the whole FES, per backend.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from synth.vehicle import VehicleShape

from ...io import Sequence
from . import compiled
from .fes import FESParams, fes_scores, frame_features
from .geometry import model_visibility


def _best_ms(fn, repeats: int) -> float:
    fn()  # compile / warm caches
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return 1e3 * best


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tracker.methods.kcmk3d.speed", description=__doc__.split("\n")[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--frame", type=int, default=None, help="frame (default: the first with a vehicle)")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    gt = [json.loads(line) for line in (args.run_dir / "ground_truth.jsonl").read_text().splitlines() if line]
    k = args.frame if args.frame is not None else next(g["frame"] for g in gt if g["vehicles"])
    vehicle = gt[k]["vehicles"][0]
    seq = Sequence(args.run_dir)
    img = next(im for i, im in seq if i == k)
    P = VehicleShape.from_dict(vehicle["shape"]).as_array()
    X = np.array([vehicle["pose"][a] for a in ("x", "y", "yaw")])
    rng = np.random.default_rng(0)
    backends = ["numpy"] + (["numba"] if compiled.AVAILABLE else [])
    print(f"{args.run_dir} frame {k}, vehicle {vehicle['id']} ({vehicle['type']}), {seq.camera.width}x{seq.camera.height}")
    print("backend  N     visibility_ms  lookups_ms  fes_ms")
    for backend in backends:
        F = frame_features(img, FESParams(backend=backend))
        for n in (100, 500, 2000):
            poses = X + rng.normal(0, [0.5, 0.5, np.radians(10)], (n, 3))
            shapes = np.repeat(P[None], n, axis=0)
            vis = model_visibility(seq.camera, shapes, poses, backend)[0]
            t_vis = _best_ms(lambda: model_visibility(seq.camera, shapes, poses, backend), args.repeats)
            t_look = _best_ms(lambda: fes_scores(F, seq.camera, shapes, poses, visible=vis), args.repeats)
            t_all = _best_ms(lambda: fes_scores(F, seq.camera, shapes, poses), args.repeats)
            print(f"{backend:7s} {n:5d} {t_vis:13.1f} {t_look:11.1f} {t_all:7.1f}")
    t_feat = _best_ms(lambda: frame_features(img), args.repeats)
    print(f"frame_features: {t_feat:.1f} ms per frame")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
