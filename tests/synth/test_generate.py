"""End to end: ground truth against the render, determinism, atomic output, the CLI.

Rendering tests need an OpenGL platform (EGL or OSMesa); they skip with the
reason where none works.  Clips are short and small.
"""
import json
import re
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from synth.assets import PartCode
from synth.camera import Camera
from synth.cli import apply_overrides, main
from synth.scenario import load_scenario
from synth.vehicle import KERNELS
from synth.world import simulate

pytestmark = pytest.mark.gl
SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def _load(name, resolution=(320, 240), duration=None):
    return apply_overrides(load_scenario(SCENARIOS / f"{name}.yaml"), resolution, duration)


def _pipeline_frames(gl_platform, scenario, every=1):
    from synth.generate import ScenePipeline

    with ScenePipeline(scenario, gl_platform) as pipe:
        for world in simulate(scenario):
            if world.frame % every == 0:
                yield world, pipe.frame(world)


def _face_silhouette(camera, vertices_world):
    """Pixel-centre sampling of the union of the model's projected faces (no GL):
    the silhouette the renderer must draw, with the same sampling rule."""
    from matplotlib.path import Path as MplPath

    uv, _ = camera.project(np.asarray(vertices_world))
    v, u = np.mgrid[0:camera.height, 0:camera.width]
    centres = np.stack([u.ravel(), v.ravel()], axis=1).astype(float)
    mask = np.zeros(centres.shape[0], bool)
    for face in KERNELS + ((0, 3, 2, 1),):
        mask |= MplPath(uv[list(face)]).contains_points(centres)
    return mask.reshape(camera.height, camera.width)


def _check_against_the_render(scenario, frames):
    """The exactness checks of a render's ground truth, each frame against its own camera:
    visible boxes and pixel counts are the masks', visible vertices lie on their masks at
    their depth, unhidden silhouettes have no offset and unhidden roofs their area.
    Returns (vertices checked at depth, roofs checked, silhouette centroid offsets)."""
    checked_vertices = 0
    centroid_offsets = []
    roofs_checked = 0
    for world, out in frames:
        camera = scenario.camera_at(world.frame)
        if scenario.camera_moves:  # the record holds the frame's exact camera
            assert out.ground_truth["camera"] == {"R": camera.R.tolist(), "t": camera.t.tolist()}
            assert out.camera == camera
        else:
            assert "camera" not in out.ground_truth and out.camera is None
        for v in out.ground_truth["vehicles"]:
            mask = out.vehicle_id == v["id"]
            # bbox_visible is the mask's box
            if v["bbox_visible"] is None:
                assert not mask.any()
            else:
                ys, xs = np.nonzero(mask)
                assert v["bbox_visible"] == [xs.min() - 0.5, ys.min() - 0.5, xs.max() + 0.5, ys.max() + 0.5]
                assert v["visible_px"] == mask.sum()
            # the image points are the world points projected with this frame's camera
            uv, _ = camera.project(np.array(v["vertices_world"]))
            assert np.abs(uv - np.array(v["vertices_image"], dtype=float)).max() < 1e-4
            # each visible vertex lies on its own mask, at its own camera depth (where the
            # vehicle is large enough for its faces to be resolved: ≥ 40 px tall)
            big = v["bbox_amodal"][3] - v["bbox_amodal"][1] >= 40
            for i in range(16):
                if not v["vertex_visible"][i]:
                    continue
                u, vv = v["vertices_image"][i]
                x0, y0 = int(np.floor(u)), int(np.floor(vv))
                win = (slice(max(y0 - 2, 0), y0 + 4), slice(max(x0 - 2, 0), x0 + 4))
                own = out.vehicle_id[win] == v["id"]
                assert own.any(), f"frame {world.frame} vehicle {v['id']} vertex {i} not on its mask"
                z = camera.world_to_camera(np.array(v["vertices_world"][i]))[2]
                if not big:
                    continue
                d = np.where(own, out.depth_m[win], np.nan)
                # within the depth its faces span around it (large for faces seen edge-on)
                spread = float(np.nanmax(d) - np.nanmin(d))
                dz = float(np.nanmin(np.abs(d - z)))
                assert dz < 0.01 * z + 0.02 + spread, f"vertex {i}: depth {z:.3f} m, render {dz:.3f} m off"
                checked_vertices += 1
            # silhouette of an unoccluded, untruncated vehicle: no systematic offset
            if v["occlusion"] == "normal" and v["visible_fraction"] == 1.0 and v["bbox_amodal"][0] > 2 \
                    and v["bbox_amodal"][1] > 2 and v["bbox_amodal"][2] < scenario.width - 3 \
                    and v["bbox_amodal"][3] < scenario.height - 3:
                body = mask & (out.part != PartCode.WHEEL)  # wheels show below the model's body
                poly = _face_silhouette(camera, v["vertices_world"])
                if poly.sum() > 400:
                    assert (poly & body).sum() / (poly | body).sum() > 0.97
                    ys, xs = np.nonzero(body)
                    ys2, xs2 = np.nonzero(poly)
                    centroid_offsets.append((xs.mean() - xs2.mean(), ys.mean() - ys2.mean()))
                    # the roof (K4), highest face, hidden by nothing of its own body: its visible
                    # pixels match its projected area (up to rasterisation at its edges)
                    uv_v = np.array(v["vertices_image"])
                    roof = uv_v[[12, 13, 14, 15]]
                    area = 0.5 * abs(np.dot(roof[:, 0], np.roll(roof[:, 1], -1))
                                     - np.dot(np.roll(roof[:, 0], -1), roof[:, 1]))
                    if area > 150:
                        roof_px = ((out.vehicle_id == v["id"]) & (out.part == 4)).sum()
                        assert v["kernel_visible_fraction"][3] == pytest.approx(min(1.0, roof_px / area), abs=1e-4)
                        assert v["kernel_visible_fraction"][3] > 0.85
                        roofs_checked += 1
    return checked_vertices, roofs_checked, centroid_offsets


def _assert_no_offset(centroid_offsets):
    if centroid_offsets:
        off = np.mean(centroid_offsets, axis=0)
        assert np.all(np.abs(off) < 0.1), f"systematic silhouette offset {off} px"


def test_ground_truth_agrees_with_the_render(gl_platform):
    scenario = _load("partial_occlusion", duration=3.0)
    checked_vertices, roofs_checked, offsets = _check_against_the_render(
        scenario, _pipeline_frames(gl_platform, scenario, every=6))
    assert checked_vertices > 30 and roofs_checked > 3
    _assert_no_offset(offsets)


def _moving(name, motion, resolution=(320, 240), duration=3.0):
    """The canonical scenario ``name`` with ``camera.motion`` set."""
    from synth.scenario import scenario_from_dict

    data = dict(load_scenario(SCENARIOS / f"{name}.yaml").resolved)
    data["camera"] = {**data["camera"], "motion": motion}
    scenario = apply_overrides(scenario_from_dict(data, f"{name}+motion"), resolution, duration)
    assert scenario.camera_moves
    return scenario


#: partial_occlusion's camera (at [-18, -14, 6.5]) drifting and turning, shaken
MOVING = {"keyframes": [{"time_s": 1.5, "position": [-14.0, -16.0, 7.5], "look_at": [6.0, 1.0, 0.5]},
                        {"time_s": 3.0, "position": [-9.0, -15.0, 6.0], "look_at": [10.0, 0.0, 0.5]}],
          "jitter": {"position_m": 0.15, "rotation_deg": 0.3, "frequency_hz": 1.0}}


def test_moving_camera_ground_truth_agrees_with_the_render(gl_platform):
    scenario = _moving("partial_occlusion", MOVING)
    checked_vertices, roofs_checked, offsets = _check_against_the_render(
        scenario, _pipeline_frames(gl_platform, scenario, every=6))
    assert checked_vertices > 30 and roofs_checked > 3
    _assert_no_offset(offsets)


def test_aerial_passing_ground_truth_agrees_with_the_render(gl_platform):
    scenario = _load("aerial_passing", duration=2.0)
    assert scenario.camera_moves
    _check_against_the_render(scenario, _pipeline_frames(gl_platform, scenario, every=5))


def test_total_occlusion_has_an_empty_mask(gl_platform):
    scenario = _load("total_occlusion", resolution=(160, 120))
    states = {}
    for world, out in _pipeline_frames(gl_platform, scenario):
        for v in out.ground_truth["vehicles"]:
            states.setdefault(v["id"], []).append(v["occlusion"])
            if v["occlusion"] == "total":
                assert not (out.vehicle_id == v["id"]).any()
                assert v["bbox_visible"] is None
                # A vertex may still be seen on a sub-pixel sliver beside the hider's edge (no
                # pixel centre of the vehicle is covered): then the hider is right next to it.
                for i in np.flatnonzero(v["vertex_visible"]):
                    x, y = (int(round(c)) for c in v["vertices_image"][i])
                    win = (slice(max(y - 1, 0), y + 2), slice(max(x - 1, 0), x + 2))
                    hider = (out.part[win] == PartCode.OCCLUDER) | ((out.vehicle_id[win] != 0)
                                                                   & (out.vehicle_id[win] != v["id"]))
                    assert hider.any(), f"frame {world.frame}: vertex {i} visible on a totally hidden vehicle"
    # some vehicle goes normal → total → visible again
    def reappears(seq):
        return re.search(r"n[np]*t+[np]", "".join(x[0] for x in seq)) is not None
    assert any(reappears(seq) for seq in states.values()), states


def _render_cli(out, *extra):
    return main(["render", str(SCENARIOS / "demo.yaml"), "-o", str(out), "--resolution", "160x120",
                 "--duration", "1.0", "-q", *extra])


def test_cli_end_to_end_and_determinism(gl_platform, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    assert _render_cli(a, "--preview", "--frames", "--platform", gl_platform) == 0
    assert _render_cli(b, "--platform", gl_platform) == 0
    for f in ("video.mp4", "camera.json", "ground_truth.jsonl", "gt/gt.txt", "kitti/label_02/0000.txt",
              "scenario.resolved.yaml", "run.json", "preview.mp4", "frames/000000.png", "masks/000000.png"):
        assert (a / f).is_file(), f
    cam = json.loads((a / "camera.json").read_text())
    assert {"width", "height", "K", "dist", "R", "t", "fps"} <= set(cam)
    Camera.from_json_dict(cam)
    lines = (a / "ground_truth.jsonl").read_text().splitlines()
    assert len(lines) == 30 and json.loads(lines[0])["frame"] == 0
    cap = cv2.VideoCapture(str(a / "video.mp4"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 30
    assert int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)) == 160
    mask = cv2.imread(str(a / "masks" / "000010.png"), cv2.IMREAD_UNCHANGED)
    assert mask.dtype == np.uint16 and mask.shape == (120, 160)
    # determinism: byte-identical ground truth, masks and video
    assert (a / "ground_truth.jsonl").read_bytes() == (b / "ground_truth.jsonl").read_bytes()
    assert (a / "video.mp4").read_bytes() == (b / "video.mp4").read_bytes()
    for m in sorted((a / "masks").iterdir()):
        assert m.read_bytes() == (b / "masks" / m.name).read_bytes()
    # the resolved scenario renders the same ground truth again
    c = tmp_path / "c"
    assert main(["render", str(a / "scenario.resolved.yaml"), "-o", str(c), "-q", "--platform", gl_platform]) == 0
    assert (c / "ground_truth.jsonl").read_bytes() == (a / "ground_truth.jsonl").read_bytes()


def test_cli_bad_scenario_exits_2_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nfps: thirty\n")
    proc = subprocess.run([sys.executable, "-m", "synth.cli", "render", str(bad), "-o", str(tmp_path / "out")],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert str(bad) in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "out").exists()


def test_lens_distortion_ground_truth_lands_on_the_distorted_render(gl_platform):
    from synth.scenario import scenario_from_dict

    base = load_scenario(SCENARIOS / "demo.yaml")
    data = dict(base.resolved)
    data["camera"] = {**data["camera"], "dist": [-0.28, 0.08, 0.0005, -0.0005, 0.0]}
    scenario = apply_overrides(scenario_from_dict(data, "demo+distortion"), (320, 240), 3.0)
    assert scenario.camera.has_distortion
    checked = 0
    for world, out in _pipeline_frames(gl_platform, scenario, every=10):
        for v in out.ground_truth["vehicles"]:
            mask = out.vehicle_id == v["id"]
            if v["bbox_visible"] is not None:
                ys, xs = np.nonzero(mask)
                assert v["bbox_visible"] == [xs.min() - 0.5, ys.min() - 0.5, xs.max() + 0.5, ys.max() + 0.5]
            for i in np.flatnonzero(v["vertex_visible"]):
                u, vv = v["vertices_image"][i]
                x0, y0 = int(np.floor(u)), int(np.floor(vv))
                win = (slice(max(y0 - 1, 0), y0 + 3), slice(max(x0 - 1, 0), x0 + 3))
                assert (out.vehicle_id[win] == v["id"]).any(), f"vertex {i} of {v['id']} off its distorted mask"
                checked += 1
    assert checked > 30


def test_moving_camera_with_lens_distortion_lands_on_the_distorted_render(gl_platform):
    from synth.scenario import scenario_from_dict

    data = dict(load_scenario(SCENARIOS / "demo.yaml").resolved)
    data["camera"] = {**data["camera"], "dist": [-0.28, 0.08, 0.0005, -0.0005, 0.0],
                      "motion": {"pass": {"speed_mps": 2.0, "heading_deg": 20.0},
                                 "jitter": {"position_m": 0.1, "rotation_deg": 0.3}}}
    scenario = apply_overrides(scenario_from_dict(data, "demo+distortion+pass"), (320, 240), 3.0)
    assert scenario.camera.has_distortion and scenario.camera_moves
    checked = 0
    for world, out in _pipeline_frames(gl_platform, scenario, every=10):
        camera = scenario.camera_at(world.frame)
        for v in out.ground_truth["vehicles"]:
            mask = out.vehicle_id == v["id"]
            if v["bbox_visible"] is not None:
                ys, xs = np.nonzero(mask)
                assert v["bbox_visible"] == [xs.min() - 0.5, ys.min() - 0.5, xs.max() + 0.5, ys.max() + 0.5]
            uv, _ = camera.project(np.array(v["vertices_world"]))  # distortion applied
            assert np.abs(uv - np.array(v["vertices_image"], dtype=float)).max() < 1e-4
            for i in np.flatnonzero(v["vertex_visible"]):
                u, vv = v["vertices_image"][i]
                x0, y0 = int(np.floor(u)), int(np.floor(vv))
                win = (slice(max(y0 - 1, 0), y0 + 3), slice(max(x0 - 1, 0), x0 + 3))
                assert (out.vehicle_id[win] == v["id"]).any(), f"vertex {i} of {v['id']} off its distorted mask"
                checked += 1
    assert checked > 30
