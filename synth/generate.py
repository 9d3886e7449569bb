"""Render a scenario into a run directory: video, camera, exact ground truth.

The frame loop: world state → render (pinhole, then lens distortion) → ground
truth from the world and the label buffers → writers.  Everything is written
into a hidden directory that is moved into place only when complete.
"""
from __future__ import annotations

import os
import queue
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml

from . import __version__, interrupts
from .assets import Part, PartCode, occluder_parts, road_parts, vehicle_parts
from .camera import Camera
from .groundtruth import SceneObject, frame_ground_truth, project_static
from .lens import render_camera_for
from .renderer import Renderer, RendererFactory, open_gl_renderer
from .scenario import Scenario
from .vehicle import EDGES
from .outputs import OutputDir
from .world import simulate
from .run import JsonlWriter, KittiCalib, SeqInfo, VideoWriter, gt_rows, label_rows, write_json, write_mask
from .run import layout as L
from .run.kitti import seqmap_text

__all__ = ["RenderOptions", "ScenePipeline", "FrameOutput", "RunWriter", "render_scenario", "parts_triangles"]


@dataclass(frozen=True)
class RenderOptions:
    """What to write besides the always-written outputs."""

    frames_png: bool = False
    preview: bool = False
    platform: str | None = None
    progress: bool = True
    crf: int = 18


def parts_triangles(parts: tuple[Part, ...]) -> np.ndarray:
    """(M, 3, 3) triangles of the parts (their local frame)."""
    tris = [p.mesh.vertices[p.mesh.faces] for p in parts]
    return np.concatenate(tris, axis=0) if tris else np.zeros((0, 3, 3))


def _draw_preview(rgb: np.ndarray, frame_gt: dict) -> np.ndarray:
    """Ground-truth wireframes, ids and plates over the frame (BGR for OpenCV drawing)."""
    img = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    for v in frame_gt["vehicles"]:
        uv = v["vertices_image"]
        vis = v["vertex_visible"]
        colour = {"normal": (60, 220, 60), "partial": (0, 200, 255), "total": (60, 60, 255)}[v["occlusion"]]
        for a, b in EDGES:
            if uv[a][0] is None or uv[b][0] is None:
                continue
            pa = (int(round(uv[a][0] * 16)), int(round(uv[a][1] * 16)))
            pb = (int(round(uv[b][0] * 16)), int(round(uv[b][1] * 16)))
            solid = vis[a] and vis[b]
            cv2.line(img, pa, pb, colour if solid else (150, 150, 150), 1 if not solid else 2, cv2.LINE_AA, shift=4)
        box = v["bbox_amodal"]
        if box is not None:
            label = f"{v['id']} {v['plate']} {v['occlusion']}"
            cv2.putText(img, label, (int(box[0]), max(10, int(box[1]) - 3)), cv2.FONT_HERSHEY_SIMPLEX, 0.4,
                        colour, 1, cv2.LINE_AA)
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


@dataclass(frozen=True)
class FrameOutput:
    """One processed frame: the image as the camera sees it, its instance ids and ground truth."""

    color: np.ndarray  # (H, W, 3) uint8 RGB
    vehicle_id: np.ndarray  # (H, W) uint16
    depth_m: np.ndarray  # (H, W) float32 camera z, 0 where nothing
    part: np.ndarray  # (H, W) uint8 part code (synth.assets.PartCode)
    ground_truth: dict  # FrameGT.to_json_dict()
    camera: Camera | None = None  # the frame's camera (None: the run's one, static camera)


class ScenePipeline:
    """Renders world states of one scenario and computes their ground truth.

    Owns the (one per process) GL renderer: vehicles' meshes are uploaded once.
    A moving camera (``scenario.camera_moves``) is posed for each frame: the
    renderer's (``set_camera_pose``), the static occluders' projection and the
    ground truth follow it, and each frame's record holds its camera.  Use as a
    context manager, or call :meth:`close`.
    """

    def __init__(self, scenario: Scenario, platform: str | None = None, renderer_factory: RendererFactory | None = None):
        self.scenario = scenario
        self.camera: Camera = scenario.camera
        render_camera, self._remap = render_camera_for(self.camera)
        occluders = [occluder_parts(o) for o in scenario.occluders]
        static_all = tuple(road_parts(scenario.road)) + tuple(p for ps in occluders for p in ps)
        self._occluder_objects = [SceneObject(0, parts_triangles(ps)) for ps in occluders]
        self._static_objects = project_static(self.camera, self._occluder_objects)
        factory = renderer_factory or open_gl_renderer
        self.renderer: Renderer = factory(render_camera, static_all, scenario.lighting, platform=platform)
        try:
            self._tris_local: dict[int, np.ndarray] = {}
            self._self_blockers: dict[int, int] = {}
            camera_z = float(self.camera.center_world[2])
            if scenario.camera_moves:  # the lowest the camera gets
                R_all, t_all = scenario.camera_poses()
                camera_z = min(camera_z, float(np.min(-np.einsum("fji,fj->fi", R_all, t_all)[:, 2])))
            for spec in scenario.vehicles:
                parts = vehicle_parts(spec.shape, spec.color_rgb, spec.plate_text, spec.plate_style)
                self.renderer.add_vehicle(spec.id, parts)
                body = parts_triangles(tuple(p for p in parts if p.code != PartCode.WHEEL))
                wheels = parts_triangles(tuple(p for p in parts if p.code == PartCode.WHEEL))
                self._tris_local[spec.id] = np.concatenate([body, wheels])
                # A vehicle's own wheels cannot hide its own model vertices from a camera
                # above the wheel tops: below the body's bottom plane (z = clearance) a
                # segment descending from such a camera to a vertex (z ≥ clearance) never
                # goes, and above it the wheels are inside the closed body, whose faces
                # are tested.  So only the leading (non-wheel) triangles are its self-blockers.
                wheel_top = float(wheels[..., 2].max()) if len(wheels) else -np.inf
                self._self_blockers[spec.id] = len(body) if camera_z > wheel_top else len(body) + len(wheels)
        except BaseException:
            self.renderer.close()
            raise

    @property
    def platform(self) -> str:
        return self.renderer.platform

    def _render_ids(self, vehicle_ids) -> np.ndarray:
        """(H, W) uint16 ids of only these vehicles drawn (output image, distortion applied)."""
        ids_img = self.renderer.render_ids(vehicle_ids)
        return self._remap.labels(ids_img) if self._remap is not None else ids_img

    def _camera_of(self, frame: int) -> tuple[Camera, list]:
        """The camera of ``frame`` and the static occluders projected with it; a moving
        camera is posed in the renderer too."""
        if not self.scenario.camera_moves:
            return self.camera, self._static_objects
        camera = self.scenario.camera_at(frame)
        self.renderer.set_camera_pose(camera.R, camera.t)  # the render camera: same pose, K with the lens margin
        return camera, project_static(camera, self._occluder_objects)

    def frame(self, world) -> FrameOutput:
        """Render one ``WorldState`` and compute its ground truth."""
        camera, static_objects = self._camera_of(world.frame)
        poses = {v.id: v.pose.T_world_from_vehicle() for v in world.vehicles}
        buf = self.renderer.render(poses)
        color, vid, part, depth = buf.color, buf.vehicle_id, buf.part, buf.depth_m
        if self._remap is not None:
            color, vid, part = self._remap.color(color), self._remap.labels(vid), self._remap.labels(part)
            depth = self._remap.labels(depth)
        moves = self.scenario.camera_moves
        fgt = frame_ground_truth(world.frame, world.time_s, world.vehicles, self._tris_local, static_objects,
                                 camera, vid, part, self._render_ids, self._self_blockers, record_camera=moves)
        return FrameOutput(color, vid, depth, part, fgt.to_json_dict(), camera if moves else None)

    def close(self) -> None:
        self.renderer.close()

    def __enter__(self) -> "ScenePipeline":
        return self

    def __exit__(self, *exc) -> None:
        with interrupts.shielded():  # releasing the GL context must finish, even on a second Ctrl-C
            self.close()


class RunWriter:
    """Writes one run's per-frame outputs into a directory (the hidden one of an
    :class:`~synth.outputs.OutputDir`): video, ground truth, masks, MOT and
    KITTI rows, optional PNG frames and preview.  Streams: memory stays flat.

    The writes run on one background thread, in frame order, while the caller
    renders the next frame (the encoder and the PNG writer release the GIL); at
    most ``queue_frames`` frames wait.  An error on that thread is raised by the
    next :meth:`write` or by :meth:`close`.  :meth:`abort` (on an error or an
    interrupt in the caller's thread) drops what is queued and stops the thread.
    """

    def __init__(self, directory: Path, camera: Camera, fps: float, options: RenderOptions = RenderOptions(),
                 queue_frames: int = 3):
        self.dir, self.camera, self.options = directory, camera, options
        self._calib = KittiCalib.from_camera(camera)
        (directory / L.MASKS_DIR).mkdir()
        (directory / L.MOT_GT_DIR).mkdir()
        for name in (L.KITTI_LABEL_TXT, L.KITTI_CALIB_TXT):
            (directory / name).parent.mkdir(parents=True, exist_ok=True)
        (directory / L.KITTI_CALIB_TXT).write_text(self._calib.to_text())
        if options.frames_png:
            (directory / L.FRAMES_DIR).mkdir()
        self._files: list = []
        self._error: BaseException | None = None
        self._aborted = False
        self.frames = 0
        try:
            self._video = self._track(VideoWriter(directory / L.VIDEO_MP4, camera.width, camera.height, fps,
                                                  crf=options.crf))
            self._preview = self._track(VideoWriter(directory / L.PREVIEW_MP4, camera.width, camera.height, fps)) \
                if options.preview else None
            self._gt = self._track(JsonlWriter(directory / L.GROUND_TRUTH_JSONL))
            self._mot = self._track(open(directory / L.MOT_GT_TXT, "w"))
            self._kitti = self._track(open(directory / L.KITTI_LABEL_TXT, "w"))
        except BaseException:
            self._close_files()
            raise
        self._queue: queue.Queue = queue.Queue(maxsize=queue_frames)
        self._thread = threading.Thread(target=self._work, name="synth-writer", daemon=True)
        self._thread.start()

    def _track(self, f):
        self._files.append(f)
        return f

    def _work(self) -> None:
        while True:
            out = self._queue.get()
            if out is None:
                return
            if self._error is None and not self._aborted:
                try:
                    self._write_now(out)
                except BaseException as exc:  # handed to the caller's thread
                    self._error = exc

    def _write_now(self, out: FrameOutput) -> None:
        fgt = out.ground_truth
        k = fgt["frame"]
        self._gt.write(fgt)
        self._video.write(out.color)
        write_mask(self.dir / L.mask_name(k), out.vehicle_id)
        if self.options.frames_png:
            cv2.imwrite(str(self.dir / L.frame_name(k)), cv2.cvtColor(out.color, cv2.COLOR_RGB2BGR))
        if self._preview is not None:
            self._preview.write(_draw_preview(out.color, fgt))
        self._mot.writelines(r + "\n" for r in gt_rows(fgt))
        # a moving camera: the frame's camera, turned by the run's (frame 0's) R0_rect (docs/ground-truth.md)
        camera = self.camera if out.camera is None else out.camera
        self._kitti.writelines(r + "\n" for r in label_rows(fgt, camera, self._calib))
        self.frames += 1

    def _raise_pending(self) -> None:
        if self._error is not None:
            err, self._error = self._error, None
            raise err

    def write(self, out: FrameOutput) -> None:
        """Queue one frame's outputs (blocks while ``queue_frames`` are waiting)."""
        self._raise_pending()
        self._queue.put(out)

    def _close_files(self) -> None:
        files, self._files = self._files, []
        for f in files:
            f.close()

    def close(self) -> None:
        """Write what is queued, finish every file (flush the encoders); idempotent."""
        if self._thread is not None:
            try:
                self._queue.put(None)
                self._thread.join()
            except BaseException:  # an interrupt while the last frames are written
                self.abort()
                raise
            self._thread = None
        try:
            self._raise_pending()
        finally:
            self._close_files()

    def abort(self) -> None:
        """Stop now: drop the queued frames, let the thread finish the frame in hand
        and end, close the files (their content is discarded with the partial run)."""
        with interrupts.shielded():
            self._aborted = True
            if self._thread is not None:
                while True:
                    try:
                        self._queue.get_nowait()
                    except queue.Empty:
                        break
                self._queue.put(None)
                self._thread.join()
                self._thread = None
            self._error = None
            try:
                self._close_files()
            except Exception:  # a half-written encoder may fail to flush: the files are discarded anyway
                pass


#: The top-level names a run holds (``frames/``, ``preview.mp4`` only with their options).
RUN_NAMES = L.RUN_NAMES


def render_scenario(scenario: Scenario, out_dir: str | Path, options: RenderOptions = RenderOptions(),
                    renderer_factory: RendererFactory | None = None, overwrite: bool = False) -> Path:
    """Render ``scenario`` into ``out_dir`` (atomically) and return the path.

    Writes video.mp4, camera.json, ground_truth.jsonl, masks/NNNNNN.png,
    seqinfo.ini and gt/gt.txt (MOTChallenge), kitti/label_02/0000.txt,
    kitti/calib/0000.txt and kitti/evaluate_tracking.seqmap.training (KITTI
    tracking), scenario.resolved.yaml, run.json, manifest.json; optionally
    frames/NNNNNN.png and preview.mp4 (docs/ground-truth.md).

    An existing ``out_dir`` is refused unless it is empty or a previous run holding
    nothing else but nested outputs (``tracks/``), which are kept; ``overwrite``
    replaces only synth's own files and keeps the others (:class:`synth.outputs.OutputDir`).
    """
    camera = scenario.camera
    planned = RUN_NAMES + ((f"{L.FRAMES_DIR}/",) if options.frames_png else ()) + \
        ((L.PREVIEW_MP4,) if options.preview else ())
    atomic = OutputDir(out_dir, "synth-run", overwrite=overwrite, planned=planned)
    t_start = time.perf_counter()
    with atomic as tmp:
        camera_json = camera.to_json_dict(fps=scenario.fps)
        if scenario.camera_moves:  # frame 0's camera; each frame's R, t in ground_truth.jsonl
            camera_json["moves"] = True
        write_json(tmp / L.CAMERA_JSON, camera_json)
        (tmp / L.SCENARIO_RESOLVED).write_text(
            f"# resolved by synth {__version__} from {scenario.source} (seed {scenario.seed}):\n"
            "# every default and random choice written out; rendering this file gives the same run\n"
            + yaml.safe_dump(scenario.resolved, sort_keys=False))
        with ScenePipeline(scenario, options.platform, renderer_factory) as pipeline:
            writer = RunWriter(tmp, camera, scenario.fps, options)
            try:
                frames_iter = simulate(scenario)
                if options.progress:
                    from tqdm import tqdm
                    frames_iter = tqdm(frames_iter, total=scenario.n_frames, desc=f"render {scenario.name}",
                                       unit="frame", disable=None, leave=False)
                for world in frames_iter:
                    writer.write(pipeline.frame(world))
            except BaseException:
                writer.abort()
                raise
            else:
                writer.close()
            platform = pipeline.platform
        # the run directory is a MOTChallenge sequence (named as the directory) and kitti/ a KITTI-tracking folder
        name = Path(os.path.realpath(atomic.target)).name or scenario.name
        (tmp / L.SEQINFO_INI).write_text(SeqInfo(name=name, im_dir=L.FRAMES_DIR, frame_rate=scenario.fps,
                                                 seq_length=writer.frames, im_width=camera.width,
                                                 im_height=camera.height, im_ext=".png").to_ini())
        (tmp / L.KITTI_SEQMAP).write_text(seqmap_text(writer.frames))
        write_json(tmp / L.RUN_JSON, {
            "synth_version": __version__,
            "scenario": scenario.name,
            "source": scenario.source,
            "seed": scenario.seed,
            "frames": scenario.n_frames,
            "fps": scenario.fps,
            "width": camera.width,
            "height": camera.height,
            "platform": platform,
            "wall_s": round(time.perf_counter() - t_start, 3),
        })
    return atomic.target
