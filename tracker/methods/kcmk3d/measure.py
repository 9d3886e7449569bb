"""Measure the fitting side on a rendered run (docs/kcmk3d.md, "Measured").

    python -m tracker.methods.kcmk3d.measure speed RUN_DIR [--frame K] [--repeats R]
    python -m tracker.methods.kcmk3d.measure pose RUN_DIR [--frames A:B:STEP] [--vehicle ID]

A measurement tool, like ``tracker eval``: it reads the run's ground truth (no
tracker does).  ``speed``: frame K and its first listed vehicle's true shape and
pose; populations of 100, 500 and 2000 hypotheses around that pose (σ 0.5 m,
0.5 m, 10°); the best of R timings in ms of the hidden-line test alone, the
rectangles and lookups alone, and the whole FES, per backend.  ``pose``: in each
chosen frame, each vehicle's pose refined (:func:`.emna.fit_pose`, default
settings) with its true shape from 3 starts 0.5 m and 10° off (a random direction
in (x, y, yaw) scaled to that norm); eq. 6 error median and max, ms per fit.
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
from synth.vehicle import vertices_world_batch

from .emna import EMNASettings, fit_pose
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


def _ground_truth(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in (run_dir / "ground_truth.jsonl").read_text().splitlines() if line]


def _truth(vehicle: dict) -> tuple[np.ndarray, np.ndarray]:
    return (VehicleShape.from_dict(vehicle["shape"]).as_array(),
            np.array([vehicle["pose"][a] for a in ("x", "y", "yaw")]))


def pose_accuracy(run_dir: Path, frames: range, vehicle_id: int | None, starts: int = 3, seed: int = 0) -> None:
    gt = _ground_truth(run_dir)
    wanted = set(frames)
    rng = np.random.default_rng(seed)
    errors, times = [], []
    seq = Sequence(run_dir)
    camera = seq.camera
    for k, img in seq:
        if k > max(wanted):
            break
        if k not in wanted:
            continue
        F = frame_features(img)
        for v in gt[k]["vehicles"]:
            if (vehicle_id is not None and v["id"] != vehicle_id) or v["occlusion"] != "normal":
                continue
            P, X = _truth(v)
            for _ in range(starts):
                d = rng.standard_normal(3)
                start = X + np.array([0.5, 0.5, np.radians(10)]) * d / np.linalg.norm(d)
                t = time.perf_counter()
                fit = fit_pose(F, camera, P, start, EMNASettings(), rng)
                times.append(time.perf_counter() - t)
                # eq. 6: Σ_i ‖x_i − g_i‖
                e = np.linalg.norm(vertices_world_batch(P[None], fit.x[None]) - vertices_world_batch(P[None], X[None]),
                                   axis=-1).sum()
                errors.append(float(e))
    if not errors:
        print("no fully visible vehicle in those frames")
        return
    print(f"{run_dir}: {len(errors)} pose fits, eq. 6 median {np.median(errors):.2f} m, max {np.max(errors):.2f} m, "
          f"{1e3 * np.median(times):.0f} ms per fit (median)")


def speed(args) -> None:
    gt = _ground_truth(args.run_dir)
    k = args.frame if args.frame is not None else next(g["frame"] for g in gt if g["vehicles"])
    vehicle = gt[k]["vehicles"][0]
    seq = Sequence(args.run_dir)
    img = next(im for i, im in seq if i == k)
    P, X = _truth(vehicle)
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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tracker.methods.kcmk3d.measure", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="what", required=True)
    sp = sub.add_parser("speed", help="time the FES, numpy against numba")
    sp.add_argument("run_dir", type=Path)
    sp.add_argument("--frame", type=int, default=None, help="frame (default: the first with a vehicle)")
    sp.add_argument("--repeats", type=int, default=5)
    pp = sub.add_parser("pose", help="eq. 6 error of pose refinement with the true shape")
    pp.add_argument("run_dir", type=Path)
    pp.add_argument("--frames", default="0:300:30", help="A:B:STEP (default 0:300:30)")
    pp.add_argument("--vehicle", type=int, default=None)
    args = ap.parse_args(argv)
    if args.what == "speed":
        speed(args)
    else:
        a, b, c = (int(x) for x in args.frames.split(":"))
        pose_accuracy(args.run_dir, range(a, b, c), args.vehicle)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
