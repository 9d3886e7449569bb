"""Renderer benchmark: ms per frame of a bare pyrender render and of :class:`synth.gl.GLRenderer`.

    python -m synth.render_bench [--scenario scenarios/highway_multi.yaml] [--frames N]
                                 [--resolution WxH] [--platform egl|osmesa] [--pipeline]

Over ``N`` frames spread across the scenario, and interleaved frame by frame (the
machine may be shared: only figures from one run are comparable), it times

- ``bare``: a plain ``pyrender.Scene`` holding the same meshes (each vehicle's
  parts merged per material, the static scene likewise), one
  ``OffscreenRenderer.render`` call: colour + depth, no segmentation.  pyrender
  as shipped, with only the import fixes of :mod:`synth.gl.compat`
  (:class:`synth.gl.bare.BarePyrender`);
- ``render``: :meth:`GLRenderer.render` (colour, depth, vehicle ids, parts);
- ``render_ids``: :meth:`GLRenderer.render_ids` of one group of vehicles whose
  projected boxes do not overlap (the ground truth's amodal pass);
- ``render_alone``: :meth:`GLRenderer.render_alone` of one vehicle;
- with ``--pipeline``: ``ScenePipeline.frame`` (render + ground truth, end to end).

and prints the medians.  It imports no pyrender itself: both renderers come from
:mod:`synth.gl`.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from .assets import occluder_parts, road_parts, vehicle_parts
from .scenario import load_scenario
from .vehicle import vertices_world
from .world import World

__all__ = ["disjoint_group", "main"]

DEFAULT_SCENARIO = Path(__file__).resolve().parent.parent / "scenarios" / "highway_multi.yaml"


def disjoint_group(camera, world_vehicles) -> list[int]:
    """Greedily, vehicles in front of the camera whose projected 3-D boxes do not
    overlap (nearest first): one group of a :meth:`GLRenderer.render_ids` call."""
    boxes = []
    for v in world_vehicles:
        uv, z = camera.project(vertices_world(v.shape, v.pose))
        if np.all(z > 0):
            b = np.array([uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max()])
            if b[2] > 0 and b[3] > 0 and b[0] < camera.width and b[1] < camera.height:
                boxes.append((float(z.min()), v.id, b))
    group, taken = [], []
    for _, vid, b in sorted(boxes, key=lambda e: e[0]):
        if all(b[2] + 2 < o[0] or o[2] + 2 < b[0] or b[3] + 2 < o[1] or o[3] + 2 < b[1] for o in taken):
            group.append(vid)
            taken.append(b)
    return group


def _time(fn: Callable[[], object]) -> float:
    t = time.perf_counter()
    fn()
    return 1000.0 * (time.perf_counter() - t)


def main(argv: Sequence[str] | None = None) -> int:
    from .cli import _parse_resolution, apply_overrides
    from .gl import GLRenderer
    from .gl.bare import BarePyrender

    ap = argparse.ArgumentParser(prog="python -m synth.render_bench", description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default=str(DEFAULT_SCENARIO))
    ap.add_argument("--frames", type=int, default=30, help="frames timed (spread over the scenario)")
    ap.add_argument("--resolution", type=_parse_resolution, default=(640, 480), help="WxH (default 640x480)")
    ap.add_argument("--platform", choices=("egl", "osmesa"), default=None)
    ap.add_argument("--pipeline", action="store_true", help="also time ScenePipeline.frame (render + ground truth)")
    args = ap.parse_args(argv)

    sc = apply_overrides(load_scenario(args.scenario), args.resolution)
    if sc.camera.has_distortion:
        raise SystemExit("render_bench: the scenario's camera has lens distortion; use a pinhole one")
    static = tuple(road_parts(sc.road)) + tuple(p for o in sc.occluders for p in occluder_parts(o))
    vparts = {s.id: vehicle_parts(s.shape, s.color_rgb, s.plate_text, s.plate_style) for s in sc.vehicles}
    world = World(sc)
    frames = np.unique(np.linspace(0, sc.n_frames - 1, max(1, args.frames)).round().astype(int))
    states = [world.at(int(k)) for k in frames]

    bare = BarePyrender(sc, static, vparts, args.platform)
    r = GLRenderer(sc.camera, static, sc.lighting, platform=args.platform)
    for vid, parts in vparts.items():
        r.add_vehicle(vid, parts)
    pipeline = None
    if args.pipeline:
        from .generate import ScenePipeline
        pipeline = ScenePipeline(sc, platform=args.platform)

    def ids(group):
        return r.render_ids(group)

    times: dict[str, list[float]] = {k: [] for k in ("bare", "render", "render_ids", "render_alone", "frame")}
    seen, sizes = [], []
    for i, st in enumerate([states[0]] + states):  # the first frame warms up (uploads, shader compiles)
        poses = {v.id: v.pose.T_world_from_vehicle() for v in st.vehicles}
        group = disjoint_group(sc.camera, st.vehicles)
        t = {"bare": _time(lambda: bare.render(poses))}
        buf = []
        t["render"] = _time(lambda: buf.append(r.render(poses)))
        if group:
            t["render_ids"] = _time(lambda: ids(group))
            t["render_alone"] = _time(lambda: r.render_alone(group[0]))
        if pipeline is not None:
            t["frame"] = _time(lambda: pipeline.frame(st))
        if i:
            for k, v in t.items():
                times[k].append(v)
            seen.append(len(np.unique(buf[0].vehicle_id)) - 1)
            sizes.append(len(group))
    bare.close()
    r.close()
    if pipeline is not None:
        pipeline.close()

    print(f"{sc.name} {sc.width}x{sc.height}, platform {r.platform}, {len(sc.vehicles)} vehicles, "
          f"{len(states)} frames; median {np.median(seen):.0f} vehicles seen, render_ids group of "
          f"median {np.median(sizes):.0f}")
    print("| | ms/frame (median) | vs bare |")
    print("|---|---|---|")
    b = float(np.median(times["bare"]))
    for k, label in (("bare", "bare pyrender (colour + depth)"), ("render", "GLRenderer.render()"),
                     ("render_ids", "render_ids(group)"), ("render_alone", "render_alone(id)"),
                     ("frame", "ScenePipeline.frame")):
        if times[k]:
            m = float(np.median(times[k]))
            print(f"| {label} | {m:.1f} | {m / b:.2f}× |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
