"""Measure the fitting side on a rendered run (docs/kcmk3d.md, "Measured").

    python -m tracker.methods.kcmk3d.measure speed RUN_DIR [--frame K] [--repeats R]
    python -m tracker.methods.kcmk3d.measure pose RUN_DIR [--frames A:B:STEP] [--vehicle ID]
    python -m tracker.methods.kcmk3d.measure peak RUN_DIR [RUN_DIR ...] [--frames A:B:STEP]

A measurement tool, like ``tracker eval``: it reads the run's ground truth (no
tracker does).  ``speed``: frame K and its first listed vehicle's true shape and
pose; populations of 100, 500 and 2000 hypotheses around that pose (σ 0.5 m,
0.5 m, 10°); the best of R timings in ms of the hidden-line test alone, the
rectangles and lookups alone, and the whole FES, per backend.  ``pose``: in each
chosen frame, each vehicle's pose refined (:func:`.emna.fit_pose`, default
settings) with its true shape from 3 starts 0.5 m and 10° off (a random direction
in (x, y, yaw) scaled to that norm); eq. 6 error median and max, ms per fit.
``peak``: where the FES itself peaks — in each chosen frame, up to 3 fully visible
vehicles (normal, visible fraction > 0.99), their true shape scored on a grid around
the true pose (±0.6 m along the vehicle's axis at 0.05 m, ±0.3 m across at 0.05 m, ±3°
at 0.5°: 4225 poses, the truth among them); eq. 6 of the grid's best, by the vehicle's
size in the image (the long side of its visible box), and how many peaks lie on the
grid's edge (the peak is further off).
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


#: size classes of ``peak`` (long side of the visible box, px)
PEAK_SIZES_PX = ((0, 40), (40, 80), (80, None))


def fes_peaks(run_dir: Path, frames: range, per_frame: int = 3) -> list[dict]:
    """The FES's peak on a grid around each fully visible vehicle's true pose, its true shape
    (see the module docstring, ``peak``): one dict per vehicle and frame."""
    gt = _ground_truth(run_dir)
    # the grid in the vehicle's frame: along a, across b, yaw w (the truth at a = b = w = 0)
    a, b, w = np.linspace(-0.6, 0.6, 25), np.linspace(-0.3, 0.3, 13), np.radians(np.linspace(-3, 3, 13))
    A, B, Wy = (g.ravel() for g in np.meshgrid(a, b, w, indexing="ij"))
    wanted = set(frames)
    seq = Sequence(run_dir)
    out = []
    for k, img in seq:
        if k > max(wanted):
            break
        if k not in wanted:
            continue
        vehicles = [v for v in gt[k]["vehicles"] if v["occlusion"] == "normal" and v["visible_fraction"] > 0.99]
        if not vehicles:
            continue
        F = frame_features(img)
        for v in vehicles[:per_frame]:
            P, X = _truth(v)
            c, s = np.cos(X[2]), np.sin(X[2])
            # (x, y) = (X_x, X_y) + Rz(ψ) (a, b);  yaw = ψ + w
            cand = np.stack([X[0] + c * A - s * B, X[1] + s * A + c * B, X[2] + Wy], axis=1)
            i = int(np.argmax(fes_scores(F, seq.camera, np.repeat(P[None], len(cand), axis=0), cand)))
            # eq. 6: Σ_i ‖x_i − g_i‖ of the peak's vertices against the truth's
            V = vertices_world_batch(np.repeat(P[None], 2, axis=0), np.stack([cand[i], X]))
            x1, y1, x2, y2 = v["bbox_visible"]
            out.append({"frame": k, "vehicle": v["id"], "size_px": float(max(x2 - x1, y2 - y1)),
                        "eq6_m": float(np.linalg.norm(V[0] - V[1], axis=-1).sum()),
                        "edge": bool(abs(A[i]) >= a[-1] or abs(B[i]) >= b[-1] or abs(Wy[i]) >= w[-1] - 1e-12)})
    return out


def peak(args) -> None:
    a, b, c = (int(x) for x in args.frames.split(":"))
    rows = [r for run in args.run_dir for r in fes_peaks(run, range(a, b, c))]
    if not rows:
        print("no fully visible vehicle in those frames")
        return
    print(f"{len(rows)} vehicles in {', '.join(str(r) for r in args.run_dir)}, frames {args.frames}")
    print("size (px)   n    eq. 6 at the FES peak: median  mean   peaks on the grid's edge")
    for lo, hi in PEAK_SIZES_PX:
        sel = [r for r in rows if r["size_px"] >= lo and (hi is None or r["size_px"] < hi)]
        if sel:
            e = np.array([r["eq6_m"] for r in sel])
            label = f"{lo}–{hi}" if hi is not None else f"≥ {lo}"
            print(f"{label:10s} {len(sel):3d}    {np.median(e):6.2f} m {e.mean():6.2f} m   {sum(r['edge'] for r in sel)}")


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
    kp = sub.add_parser("peak", help="where the FES peaks around the true pose, by image size")
    kp.add_argument("run_dir", type=Path, nargs="+")
    kp.add_argument("--frames", default="20:100000:40", help="A:B:STEP (default 20:100000:40)")
    args = ap.parse_args(argv)
    if args.what == "speed":
        speed(args)
    elif args.what == "peak":
        peak(args)
    else:
        a, b, c = (int(x) for x in args.frames.split(":"))
        pose_accuracy(args.run_dir, range(a, b, c), args.vehicle)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
