"""The CPU stand-in behind the Renderer protocol: the pipeline without GL, and
agreement with the GL backend.

The analytic checks (silhouette, depth planes, occlusion, amodal passes) run on
both backends in test_render.py; here: what the stand-in is for.
"""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from synth.cli import apply_overrides
from synth.cpu_renderer import CpuRenderer
from synth.generate import RenderOptions, ScenePipeline, render_scenario
from synth.renderer import Renderer
from synth.run import layout as L
from synth.scenario import load_scenario
from synth.world import World

ROOT = Path(__file__).resolve().parents[2]


def _load(name, resolution=(160, 120), duration=None):
    return apply_overrides(load_scenario(ROOT / "scenarios" / f"{name}.yaml"), resolution, duration)


def test_is_a_renderer_and_refuses_a_gl_platform():
    sc = _load("demo")
    r = CpuRenderer(sc.camera, (), sc.lighting)
    assert isinstance(r, Renderer) and r.platform == "cpu"
    with pytest.raises(ValueError, match="platform"):
        CpuRenderer(sc.camera, (), sc.lighting, platform="egl")


def test_a_whole_run_without_gl_imports_no_gl(tmp_path):
    # in a fresh interpreter: the pipeline, through the protocol only, never imports the backend
    code = f"""
import sys
from synth.cli import apply_overrides
from synth.cpu_renderer import CpuRenderer
from synth.generate import RenderOptions, render_scenario
from synth.scenario import load_scenario
sc = apply_overrides(load_scenario({str(ROOT / 'scenarios' / 'demo.yaml')!r}), (160, 120), 0.5)
render_scenario(sc, {str(tmp_path / 'run')!r}, RenderOptions(progress=False), renderer_factory=CpuRenderer)
gl = sorted(m for m in sys.modules if m.split('.')[0] in ('OpenGL', 'pyrender') or m.startswith('synth.gl'))
print('GL modules:', gl)
assert not gl
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:] + proc.stdout
    run = tmp_path / "run"
    for name in L.RUN_NAMES:
        assert (run / name.rstrip("/")).exists(), name
    assert json.loads((run / L.RUN_JSON).read_text())
    frames = [json.loads(line) for line in (run / L.GROUND_TRUTH_JSONL).read_text().splitlines()]
    assert len(frames) == 15 and any(f["vehicles"] for f in frames)


def test_interrupted_render_leaves_nothing(tmp_path):
    class Failing(CpuRenderer):
        calls = 0

        def render(self, poses):
            Failing.calls += 1
            if Failing.calls == 5:
                raise RuntimeError("simulated crash mid-render")
            return super().render(poses)

    scenario = _load("demo", duration=0.5)
    with pytest.raises(RuntimeError, match="simulated crash"):
        render_scenario(scenario, tmp_path / "run", RenderOptions(progress=False), renderer_factory=Failing)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.gl
def test_agrees_with_the_gl_backend(gl_platform):
    # highway_multi: many vehicles, occluding one another; ids and depth as GL's
    # except along edges (GL rasterises with its own rules), ground truth the same
    sc = _load("highway_multi", resolution=(320, 240))
    state = World(sc).at(sc.n_frames // 2)
    with ScenePipeline(sc, renderer_factory=CpuRenderer) as cpu, ScenePipeline(sc, gl_platform) as gl:
        a, b = cpu.frame(state), gl.frame(state)
    assert len(np.unique(b.vehicle_id)) > 5
    assert (a.vehicle_id == b.vehicle_id).mean() > 0.995
    assert (a.part == b.part).mean() > 0.99
    both = (a.depth_m > 0) & (b.depth_m > 0)
    rel = np.abs(a.depth_m[both] - b.depth_m[both]) / b.depth_m[both]
    assert ((a.depth_m > 0) == (b.depth_m > 0)).mean() > 0.99 and np.median(rel) < 1e-4
    occ = lambda out: {v["id"]: v["occlusion"] for v in out.ground_truth["vehicles"]}  # noqa: E731
    agree = [occ(a)[k] == occ(b)[k] for k in occ(b)]
    assert set(occ(a)) == set(occ(b)) and np.mean(agree) > 0.9


def test_a_moving_camera_run_records_each_frames_camera(tmp_path):
    # aerial_passing: a straight pass with a shake; the whole run through the CPU stand-in
    import cv2

    from synth.camera import Camera
    from synth.run.kitti import KittiCalib

    sc = _load("aerial_passing", duration=1.0)
    assert sc.camera_moves
    run = render_scenario(sc, tmp_path / "run", RenderOptions(progress=False), renderer_factory=CpuRenderer)
    cam_json = json.loads((run / L.CAMERA_JSON).read_text())
    assert cam_json["moves"] is True
    assert Camera.from_json_dict(cam_json) == sc.camera == sc.camera_at(0)  # frame 0's camera
    frames = [json.loads(line) for line in (run / L.GROUND_TRUTH_JSONL).read_text().splitlines()]
    assert len(frames) == sc.n_frames == 15
    jsonschema = pytest.importorskip("jsonschema")
    schema = json.loads((ROOT / "docs" / "schema" / "ground_truth.schema.json").read_text())
    for fr in frames:  # the per-frame camera is in the schema
        jsonschema.validate(fr, schema)
    calib = KittiCalib.from_camera(sc.camera)
    labels = [line.split() for line in (run / L.KITTI_LABEL_TXT).read_text().splitlines()]
    seen = 0
    for fr in frames:
        k = fr["frame"]
        cam = sc.camera_at(k)
        # each frame's exact pose, read back bit for bit
        assert np.array_equal(fr["camera"]["R"], cam.R) and np.array_equal(fr["camera"]["t"], cam.t)
        mask = cv2.imread(str(run / L.mask_name(k)), cv2.IMREAD_UNCHANGED)
        for v in fr["vehicles"]:
            ys, xs = np.nonzero(mask == v["id"])
            if v["bbox_visible"] is not None:
                assert v["bbox_visible"] == [xs.min() - 0.5, ys.min() - 0.5, xs.max() + 0.5, ys.max() + 0.5]
            uv, _ = cam.project(np.array(v["vertices_world"]))
            assert np.abs(uv - np.array(v["vertices_image"], dtype=float)).max() < 1e-4
            # KITTI: the run's one calibration projects this frame's label onto this frame
            row = next(r for r in labels if int(r[0]) == k and int(r[1]) == v["id"])
            x_rect = np.array([float(c) for c in row[13:16]])
            p = calib.P2 @ np.append(x_rect, 1.0)
            bottom, _ = cam.project(np.array([v["pose"]["x"], v["pose"]["y"], 0.0]), distort=False)
            assert p[:2] / p[2] == pytest.approx(bottom, abs=0.02)  # labels are written to 0.1 mm
            seen += 1
    assert seen >= 20
