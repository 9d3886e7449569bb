"""Generator benchmark: end-to-end frames per second and memory.

    python -m synth.bench [--scenario scenarios/highway_multi.yaml] [--resolutions 640x480 1280x720]
                          [--frames 120] [--memory-frames 2000] [--platform egl|osmesa]

For each resolution, over the same frames and in one run (the machine may be
shared: only figures of one run are comparable), it times

- ``bare``: a plain pyrender render of the same scene (colour + depth; see
  :class:`synth.gl.bare.BarePyrender`), before and after the end-to-end
  phase (median of both);
- ``end to end``: ``ScenePipeline.frame`` (colour + label passes, lens, exact
  ground truth) plus every write of ``synth render`` (H.264 encode, 16-bit mask PNG,
  JSONL, MOT and KITTI rows, on the writer thread) into a scratch run directory:
  the wall time of the whole phase, writer drained, per frame;

and reports ms per frame, fps and the ratio.  Then it runs ``--memory-frames`` frames
end to end at the first resolution (cycling through the scenario's frames) and
samples the resident set size, to show whether memory stays flat.
"""
from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from .assets import occluder_parts, road_parts, vehicle_parts
from .cli import _parse_resolution, apply_overrides
from .generate import RenderOptions, RunWriter, ScenePipeline
from .scenario import load_scenario
from .world import World

__all__ = ["main", "rss_mib"]

DEFAULT_SCENARIO = Path(__file__).resolve().parent.parent / "scenarios" / "highway_multi.yaml"


def rss_mib() -> float:
    """Resident set size of this process now, MiB (Linux /proc)."""
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2 ** 20


def _bench_resolution(scenario, frames: int, platform: str | None) -> dict:
    from .gl.bare import BarePyrender

    static = tuple(road_parts(scenario.road)) + tuple(p for o in scenario.occluders for p in occluder_parts(o))
    vparts = {s.id: vehicle_parts(s.shape, s.color_rgb, s.plate_text, s.plate_style) for s in scenario.vehicles}
    world = World(scenario)
    ks = np.unique(np.linspace(0, scenario.n_frames - 1, max(2, frames)).round().astype(int))
    states = [world.at(int(k)) for k in ks]
    scratch = Path(tempfile.mkdtemp(prefix="synth-bench-"))
    bare = BarePyrender(scenario, static, vparts, platform)
    poses = [{v.id: v.pose.T_world_from_vehicle() for v in st.vehicles} for st in states]
    seen = [0]

    def bare_phase() -> list[float]:
        out = []
        for p in poses:
            t0 = time.perf_counter()
            bare.render(p)
            out.append(1000 * (time.perf_counter() - t0))
        return out

    try:
        bare.render(poses[0])  # uploads and shader compiles
        bare_ms = bare_phase()
        with ScenePipeline(scenario, platform) as pipe:
            pipe.frame(states[0])
            writer = RunWriter(scratch, scenario.camera, scenario.fps, RenderOptions())
            # Throughput: the writer works on its own thread, so time the whole phase, close included
            t0 = time.perf_counter()
            try:
                for st in states:
                    out = pipe.frame(st)
                    writer.write(out)
                    seen.append(len(out.ground_truth["vehicles"]))
            finally:
                writer.close()
            e2e_ms = 1000 * (time.perf_counter() - t0) / len(states)
            platform_used = pipe.platform
        bare_ms += bare_phase()  # A-B-A: the bare baseline before and after
    finally:
        bare.close()
        shutil.rmtree(scratch, ignore_errors=True)
    bare_med = float(np.median(bare_ms))
    return {"platform": platform_used, "frames": len(states), "vehicles_in_view": float(np.median(seen[1:])),
            "bare_ms": bare_med, "end_to_end_ms": e2e_ms, "ratio": e2e_ms / bare_med}


def _bench_memory(scenario, n_frames: int, platform: str | None) -> dict:
    world = World(scenario)
    states = [world.at(k) for k in range(scenario.n_frames)]
    scratch = Path(tempfile.mkdtemp(prefix="synth-bench-mem-"))
    samples: list[tuple[int, float]] = []
    t0 = time.perf_counter()
    try:
        with ScenePipeline(scenario, platform) as pipe:
            writer = RunWriter(scratch, scenario.camera, scenario.fps, RenderOptions())
            try:
                for k in range(n_frames):
                    st = states[k % len(states)]
                    out = pipe.frame(st)
                    writer.write(out)
                    if k % 100 == 0 or k == n_frames - 1:
                        samples.append((k, rss_mib()))
                    if k % 500 == 499:  # keep the scratch disk small: masks are the bulk
                        for m in (scratch / "masks").iterdir():
                            m.unlink()
            finally:
                writer.close()
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    wall = time.perf_counter() - t0
    rss = np.array([r for _, r in samples])
    after_warmup = rss[len(rss) // 10:]
    return {"frames": n_frames, "wall_s": wall, "fps": n_frames / wall, "rss_first_mib": float(rss[0]),
            "rss_last_mib": float(rss[-1]), "rss_peak_mib": float(rss.max()),
            "rss_growth_after_warmup_mib": float(after_warmup[-1] - after_warmup[0]), "samples": samples}


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m synth.bench", description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default=str(DEFAULT_SCENARIO))
    ap.add_argument("--resolutions", nargs="+", type=_parse_resolution, default=[(640, 480), (1280, 720)])
    ap.add_argument("--frames", type=int, default=120, help="frames timed per resolution (spread over the clip)")
    ap.add_argument("--memory-frames", type=int, default=2000, help="frames of the memory run (0: skip)")
    ap.add_argument("--platform", choices=("egl", "osmesa"), default=None)
    args = ap.parse_args(argv)

    base = load_scenario(args.scenario)
    rows = []
    for res in args.resolutions:
        sc = apply_overrides(base, res)
        r = _bench_resolution(sc, args.frames, args.platform)
        rows.append((res, r))
        print(f"{res[0]}x{res[1]}: {r}", flush=True)
    print()
    print(f"scenario {base.name} ({len(base.vehicles)} vehicles), platform {rows[0][1]['platform']}, "
          f"{rows[0][1]['frames']} frames per resolution")
    print("| resolution | vehicles in view | bare pyrender ms (median) | end-to-end ms (wall / frames) | end-to-end fps | ratio to bare |")
    print("|---|---|---|---|---|---|")
    for (w, h), r in rows:
        print(f"| {w}×{h} | {r['vehicles_in_view']:.0f} | {r['bare_ms']:.1f} | {r['end_to_end_ms']:.1f} | "
              f"{1000 / r['end_to_end_ms']:.1f} | {r['ratio']:.2f}× |")
    if args.memory_frames > 0:
        sc = apply_overrides(base, args.resolutions[0])
        m = _bench_memory(sc, args.memory_frames, args.platform)
        print()
        print(f"memory over {m['frames']} frames at {args.resolutions[0][0]}×{args.resolutions[0][1]} "
              f"({m['fps']:.1f} fps overall): RSS first {m['rss_first_mib']:.0f} MiB, last "
              f"{m['rss_last_mib']:.0f} MiB, peak {m['rss_peak_mib']:.0f} MiB, growth after warm-up "
              f"{m['rss_growth_after_warmup_mib']:+.1f} MiB")
        print("RSS samples (frame: MiB):", ", ".join(f"{k}: {r:.0f}" for k, r in m["samples"]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
