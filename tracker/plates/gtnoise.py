"""An EVALUATION TOOL: 3-D tracks made from the ground truth with seeded noise.

No 3-D method (kcmk3d, pf3d) exists yet; to build and test the tracker mode of
``tracker plates`` a tracks.jsonl of the 3-D methods' form (pose + shape per
track and frame) is made from ground_truth.jsonl, every visible vehicle one
track (id = the vehicle id), with noise:

* pose: x, y ~ N(0, σ_xy) per frame (metres), yaw ~ N(0, σ_yaw);
* shape: every parameter × (1 + N(0, σ_shape)) once per vehicle (one fitted
  shape per track), kept only where the result is a valid shape.

    python -m tracker.plates.gtnoise RUN_DIR -o TRACKS_DIR [--xy 0.05] [--yaw-deg 1] [--shape 0.02] [--seed 0]

Its run.json says ``uses_ground_truth: true``.
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass

import numpy as np

from synth.outputs import OutputDir, OutputError
from synth.vehicle import Pose, ShapeError, VehicleShape, vertices_world

from ..io import InputError, TrackFrame, write_tracks
from ..track import Track

__all__ = ["PoseNoise", "noisy_tracks", "main"]


@dataclass(frozen=True)
class PoseNoise:
    xy_m: float = 0.05
    yaw_deg: float = 1.0
    shape_frac: float = 0.02
    seed: int = 0


def _noisy_shape(shape: VehicleShape, rng: np.random.Generator, frac: float) -> VehicleShape:
    for _ in range(20):
        try:
            return VehicleShape.from_array(shape.as_array() * (1 + rng.normal(0, frac, 12)))
        except ShapeError:
            continue
    return shape


def noisy_tracks(gt_objects, noise: PoseNoise = PoseNoise()) -> list[TrackFrame]:
    """TrackFrames from ground_truth.jsonl's objects (vehicles with a visible box)."""
    rng = np.random.default_rng(noise.seed)
    shapes: dict[int, VehicleShape] = {}
    out = []
    for obj in gt_objects:
        tracks = []
        for v in obj["vehicles"]:
            if v.get("bbox_visible") is None:
                continue
            vid = int(v["id"])
            if vid not in shapes:
                shapes[vid] = _noisy_shape(VehicleShape.from_dict(v["shape"]), rng, noise.shape_frac)
            p = v["pose"]
            dx, dy = rng.normal(0, noise.xy_m, 2)
            pose = Pose(p["x"] + dx, p["y"] + dy, p["yaw"] + np.deg2rad(rng.normal(0, noise.yaw_deg)))
            tracks.append(Track(vid, tuple(v["bbox_visible"]), 1.0, pose=pose, shape=shapes[vid],
                                vertices_world=vertices_world(shapes[vid], pose), occlusion=v.get("occlusion")))
        out.append(TrackFrame(int(obj["frame"]), tuple(tracks)))
    return out


def main(argv: list[str] | None = None) -> int:
    from ..eval.groundtruth import EvalError
    from ..io import iter_frame_objects

    ap = argparse.ArgumentParser(prog="python -m tracker.plates.gtnoise", description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir")
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--xy", type=float, default=0.05, help="σ of x and y (m)")
    ap.add_argument("--yaw-deg", type=float, default=1.0, help="σ of yaw (degrees)")
    ap.add_argument("--shape", type=float, default=0.02, help="relative σ of each shape parameter")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--overwrite", action="store_true")
    a = ap.parse_args(argv)
    noise = PoseNoise(a.xy, a.yaw_deg, a.shape, a.seed)
    try:
        objs = [o for _, _, o in iter_frame_objects(__import__("pathlib").Path(a.run_dir) / "ground_truth.jsonl",
                                                    "vehicles", EvalError)]
        frames = noisy_tracks(objs, noise)
        with OutputDir(a.output, "tracker-tracks", overwrite=a.overwrite) as tmp:
            write_tracks(tmp, frames, {"method": "gtnoise", "uses_ground_truth": True, "params": noise.__dict__,
                                       "frames": len(frames)})
    except (EvalError, InputError, OutputError) as exc:
        print(f"gtnoise: error: {exc}", file=sys.stderr)
        return 2
    print(f"gtnoise: {len(frames)} frames (made from the GROUND TRUTH) → {a.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
