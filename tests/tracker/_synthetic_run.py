"""A tiny stand-in for the generator: run directories drawn with OpenCV.

Vehicles are the 16-vertex model (synth.vehicle) filled face by face (painter's
algorithm, back faces culled) over a textured road, seen by a hand-made
calibrated camera; an optional wall occludes them.  The run directory has the
documented layout (video.mp4 H.264 via PyAV, camera.json, ground_truth.jsonl)
with the fields evaluation reads, so tests exercise the real file paths fast.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import av
import cv2
import numpy as np

from synth.camera import Camera
from synth.vehicle import KERNELS, Pose, face_normals_vehicle, preset, vertices_world

__all__ = ["SynthVehicle", "Wall", "make_camera", "make_run", "write_video"]


@dataclass(frozen=True)
class SynthVehicle:
    """A vehicle on a constant-speed, constant-yaw-rate path (world metres, s)."""

    id: int
    x0: float
    y0: float
    yaw0: float = 0.0
    speed_mps: float = 10.0
    yaw_rate: float = 0.0
    type: str = "sedan"
    color_bgr: tuple[int, int, int] = (40, 40, 200)
    t_start: float = 0.0  # appears (enters the world) at this time

    def pose(self, t: float) -> Pose:
        """Pose at time t (unicycle model integrated in closed form)."""
        if abs(self.yaw_rate) < 1e-9:
            return Pose(self.x0 + self.speed_mps * t * math.cos(self.yaw0),
                        self.y0 + self.speed_mps * t * math.sin(self.yaw0), self.yaw0)
        w, v = self.yaw_rate, self.speed_mps
        yaw = self.yaw0 + w * t
        return Pose(self.x0 + v / w * (math.sin(yaw) - math.sin(self.yaw0)),
                    self.y0 - v / w * (math.cos(yaw) - math.cos(self.yaw0)), yaw)


@dataclass(frozen=True)
class Wall:
    """A vertical wall on the ground from (x1, y1) to (x2, y2), ``height_m`` tall."""

    x1: float
    y1: float
    x2: float
    y2: float
    height_m: float = 3.0
    color_bgr: tuple[int, int, int] = (150, 160, 150)

    def corners_world(self) -> np.ndarray:
        h = self.height_m
        return np.array([[self.x1, self.y1, 0], [self.x2, self.y2, 0], [self.x2, self.y2, h], [self.x1, self.y1, h]],
                        dtype=float)


def make_camera(width: int = 320, height: int = 240) -> Camera:
    """A camera 12 m up, 25 m back from the road (along −y), looking down the road's middle."""
    return Camera.look_at((0.0, -25.0, 12.0), (0.0, 5.0, 0.0), width, height, hfov_deg=60.0)


def _background(camera: Camera, rng: np.random.Generator) -> np.ndarray:
    h, w = camera.height, camera.width
    noise = rng.normal(0, 1, (h, w)).astype(np.float32)
    noise = cv2.GaussianBlur(noise, (0, 0), 1.5)
    img = np.clip(110 + 18 * noise / noise.std(), 0, 255).astype(np.uint8)
    bg = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    # lane lines along world x at y = −3.5, 0, 3.5
    for y in (-7.0, -3.5, 0.0, 3.5, 7.0):
        xs = np.linspace(-60, 60, 200)
        P = np.stack([xs, np.full_like(xs, y), np.zeros_like(xs)], axis=1)
        uv, z = camera.project(P)
        ok = z > 0.5
        pts = uv[ok].round().astype(np.int32)
        cv2.polylines(bg, [pts], False, (220, 220, 220), 1, cv2.LINE_AA)
    return bg


def _polys_of(camera: Camera, veh: SynthVehicle, pose: Pose):
    shape = preset(veh.type)
    V = vertices_world(shape, pose)
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    normals = face_normals_vehicle(shape) @ Rz.T
    C = camera.center_world
    out = []
    for k, face in enumerate(KERNELS):
        P = V[list(face)]
        centre = P.mean(axis=0)
        if np.dot(normals[k], C - centre) <= 0:  # back face
            continue
        uv, z = camera.project(P)
        if np.any(z < 0.5):
            continue
        shade = 0.55 + 0.45 * abs(normals[k][2]) if k != 3 else 1.0
        colour = tuple(int(min(255, ch * shade + (30 if k in (2, 4, 9, 10) else 0))) for ch in veh.color_bgr)
        out.append((float(np.linalg.norm(centre - C)), uv, colour))
    return V, shape, out


def write_video(path: Path, frames: list[np.ndarray], fps: float) -> None:
    """H.264 (libx264, yuv420p) mp4 of BGR frames, as the generator writes it."""
    with av.open(str(path), "w") as container:
        stream = container.add_stream("libx264", rate=int(round(fps)))
        stream.width, stream.height = frames[0].shape[1], frames[0].shape[0]
        stream.pix_fmt = "yuv420p"
        stream.options = {"crf": "18", "preset": "veryfast"}
        for f in frames:
            for packet in stream.encode(av.VideoFrame.from_ndarray(f, format="bgr24")):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)


def make_run(run_dir: Path, vehicles: list[SynthVehicle], n_frames: int = 40, fps: float = 10.0,
             walls: tuple[Wall, ...] = (), size: tuple[int, int] = (320, 240), seed: int = 0) -> Path:
    """Draw the scene and write video.mp4, camera.json, ground_truth.jsonl into ``run_dir``."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    camera = make_camera(*size)
    rng = np.random.default_rng(seed)
    bg = _background(camera, rng)
    W, H = size
    frames, gt_lines = [], []
    for k in range(n_frames):
        t = k / fps
        img = bg.copy()
        ids = np.zeros((H, W), np.int32)
        polys, info = [], {}
        for veh in vehicles:
            if t < veh.t_start:
                continue
            pose = veh.pose(t - veh.t_start)
            V, shape, faces = _polys_of(camera, veh, pose)
            info[veh.id] = (veh, pose, V, shape, faces)
            polys += [(d, uv, col, veh.id) for d, uv, col in faces]
        C = camera.center_world
        for wall in walls:
            P = wall.corners_world()
            uv, z = camera.project(P)
            polys.append((float(np.linalg.norm(P.mean(0) - C)), uv, wall.color_bgr, -1))
        for d, uv, col, vid in sorted(polys, key=lambda p: -p[0]):
            pts = uv.round().astype(np.int32)
            cv2.fillPoly(img, [pts], col)
            cv2.fillPoly(ids, [pts], int(vid))
        frames.append(img)
        listed = []
        for vid, (veh, pose, V, shape, faces) in info.items():
            uv_v, _ = camera.project(V)
            x1, y1 = uv_v.min(axis=0)
            x2, y2 = uv_v.max(axis=0)
            if x2 < 0 or y2 < 0 or x1 > W - 1 or y1 > H - 1:
                continue  # outside the field of view: not listed
            solo = np.zeros((H, W), np.uint8)
            for _, uv, _ in faces:
                cv2.fillPoly(solo, [uv.round().astype(np.int32)], 1)
            n_solo = int(solo.sum())
            vis = ids == vid
            n_vis = int(vis.sum())
            if n_vis:
                rows, cols = np.nonzero(np.any(vis, axis=1))[0], np.nonzero(np.any(vis, axis=0))[0]
                # the generator's convention: OpenCV pixel coordinates, pixel i spans [i − ½, i + ½]
                bbox_vis = [cols[0] - 0.5, rows[0] - 0.5, cols[-1] + 0.5, rows[-1] + 0.5]
                bbox_vis = [float(b) for b in bbox_vis]
            else:
                bbox_vis = None
            frac = n_vis / n_solo if n_solo else 0.0
            occlusion = "total" if n_vis == 0 else ("normal" if frac >= 0.9 else "partial")
            amodal = [float(max(x1, -0.5)), float(max(y1, -0.5)), float(min(x2, W - 0.5)), float(min(y2, H - 0.5))]
            listed.append({
                "id": vid, "type": veh.type, "plate": f"T{vid:03d}", "shape": shape.as_dict(),
                "pose": pose.as_dict(), "vertices_world": np.round(V, 4).tolist(),
                "vertices_image": np.round(uv_v, 2).tolist(),
                "bbox_visible": bbox_vis, "bbox_amodal": amodal,
                "visible_fraction": round(frac, 4), "occlusion": occlusion,
            })
        gt_lines.append(json.dumps({"frame": k, "time_s": t, "vehicles": listed}))
    write_video(run_dir / "video.mp4", frames, fps)
    (run_dir / "camera.json").write_text(json.dumps(camera.to_json_dict(fps=fps)))
    (run_dir / "ground_truth.jsonl").write_text("\n".join(gt_lines) + "\n")
    return run_dir
