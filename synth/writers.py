"""Output writers: H.264 video, JSONL ground truth,
16-bit instance masks, MOTChallenge and KITTI-tracking labels.

The only module that touches codecs.
"""
from __future__ import annotations

import json
import math
from fractions import Fraction
from pathlib import Path
from typing import IO, Any

import cv2
import numpy as np

from .outputs import OutputError  # re-exported: the writers raise it too

__all__ = ["OutputError", "VideoWriter", "JsonlWriter", "write_mask", "mot_rows", "kitti_rows",
           "write_json", "RUN_MARKER", "KITTI_TYPES", "read_video_frames"]

#: The file that marks a finished run directory.
RUN_MARKER = "run.json"
#: Vehicle type → KITTI object type.
KITTI_TYPES = {"sedan": "Car", "hatchback": "Car", "suv": "Car", "pickup": "Car", "minivan": "Van",
               "van": "Van", "truck": "Truck", "bus": "Misc"}
#: MOTChallenge class of every vehicle ("car").
MOT_CLASS_CAR = 3


def write_json(path: Path, data: Any) -> None:
    path.write_text(json.dumps(data, indent=2, sort_keys=False) + "\n")


class VideoWriter:
    """H.264 (libx264, yuv420p) MP4 through PyAV; readable by cv2.VideoCapture.

    Parameters
    ----------
    path : output file
    width, height : frame size, pixels (even: yuv420p halves the chroma)
    fps : frames per second
    crf : x264 constant rate factor (lower = better; 18 ≈ visually lossless)
    """

    def __init__(self, path: Path, width: int, height: int, fps: float, crf: int = 18, preset: str = "veryfast"):
        import av  # local: only this module touches codecs

        if width % 2 or height % 2:
            raise OutputError(f"{path}: H.264 (yuv420p) needs an even frame size, found {width}×{height}")
        self._container = av.open(str(path), mode="w")
        rate = Fraction(fps).limit_denominator(1001)
        self._stream = self._container.add_stream("libx264", rate=rate)
        self._stream.width, self._stream.height = width, height
        self._stream.pix_fmt = "yuv420p"
        # Frame threads off: x264's output is then bit-identical run to run.
        self._stream.options = {"crf": str(crf), "preset": preset, "threads": "1"}
        self._av = av
        self.frames = 0

    def write(self, rgb: np.ndarray) -> None:
        """Append one (H, W, 3) uint8 RGB frame."""
        frame = self._av.VideoFrame.from_ndarray(np.ascontiguousarray(rgb), format="rgb24")
        for packet in self._stream.encode(frame):
            self._container.mux(packet)
        self.frames += 1

    def close(self) -> None:
        for packet in self._stream.encode():
            self._container.mux(packet)
        self._container.close()


def read_video_frames(path: Path) -> list[np.ndarray]:
    """All frames of a video as (H, W, 3) uint8 RGB (for tests and previews)."""
    cap = cv2.VideoCapture(str(path))
    frames = []
    while True:
        ok, bgr = cap.read()
        if not ok:
            break
        frames.append(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
    cap.release()
    return frames


class JsonlWriter:
    """One compact JSON object per line."""

    def __init__(self, path: Path):
        self._f: IO[str] = open(path, "w", encoding="utf-8")

    def write(self, obj: Any) -> None:
        self._f.write(json.dumps(obj, separators=(",", ":")) + "\n")

    def close(self) -> None:
        self._f.close()


def write_mask(path: Path, vehicle_id_px: np.ndarray) -> None:
    """16-bit PNG instance mask: 0 = background, value = vehicle id (lossless)."""
    if not cv2.imwrite(str(path), vehicle_id_px.astype(np.uint16)):
        raise OutputError(f"{path}: could not write the mask")


def _mot_box(b: list | tuple) -> tuple[float, float, float, float]:
    # Our boxes are continuous OpenCV coordinates (pixel i spans [i − ½, i + ½]);
    # MOTChallenge counts pixels from 1: left = x1 + 1.5, width = x2 − x1.
    x1, y1, x2, y2 = b
    return x1 + 1.5, y1 + 1.5, x2 - x1, y2 - y1


def mot_rows(frame_gt: dict) -> list[str]:
    """MOTChallenge gt.txt rows of one frame (frame numbers 1-based).

    ``frame, id, bb_left, bb_top, bb_width, bb_height, conf, class, visibility`` with
    the amodal box (in the image); conf 0 marks a totally occluded vehicle (ignored
    by MOT evaluation), visibility = visible_fraction.
    """
    rows = []
    for v in frame_gt["vehicles"]:
        box = v["bbox_amodal"]
        if box is None:
            continue
        left, top, w, h = _mot_box(box)
        conf = 0 if v["occlusion"] == "total" else 1
        rows.append(f"{frame_gt['frame'] + 1},{v['id']},{left:.2f},{top:.2f},{w:.2f},{h:.2f},{conf},"
                    f"{MOT_CLASS_CAR},{v['visible_fraction']:.4f}")
    return rows


def kitti_rows(frame_gt: dict, R: np.ndarray, t: np.ndarray, width: int, height: int) -> list[str]:
    """KITTI-tracking label rows of one frame (17 columns, frame numbers 0-based).

    ``frame id type truncated occluded alpha x1 y1 x2 y2 h w l x y z rotation_y``:
    the 3-D box is the model's body box (height clearance + roof, width W1,
    length L); location is its bottom centre in camera coordinates; rotation_y
    the heading about the camera's y axis (KITTI assumes a level camera: for a
    tilted one it is the heading projected on the camera's x–z plane).
    truncated = fraction of the 16 model vertices outside the image; occluded
    0 normal, 1 partial with ≥ 50 % visible, 2 less, 3 totally hidden.
    """
    rows = []
    for v in frame_gt["vehicles"]:
        box = v["bbox_amodal"]
        if box is None:
            continue
        s, p = v["shape"], v["pose"]
        loc_world = np.array([p["x"], p["y"], 0.0])
        loc_cam = R @ loc_world + t
        heading_cam = R @ np.array([math.cos(p["yaw"]), math.sin(p["yaw"]), 0.0])
        # KITTI: direction (cos ry, 0, −sin ry)  ⇒  ry = atan2(−d_z, d_x)
        ry = math.atan2(-heading_cam[2], heading_cam[0])
        # alpha = ry − atan2(x, z) (observation angle)
        alpha = (ry - math.atan2(loc_cam[0], loc_cam[2]) + math.pi) % (2 * math.pi) - math.pi
        uv = np.array([[np.nan if c is None else c for c in row] for row in v["vertices_image"]], dtype=float)
        inside = (uv[:, 0] >= -0.5) & (uv[:, 0] < width - 0.5) & (uv[:, 1] >= -0.5) & (uv[:, 1] < height - 0.5)
        truncated = 1.0 - float(np.mean(inside))
        occ = {"normal": 0, "total": 3}.get(v["occlusion"], 1 if v["visible_fraction"] >= 0.5 else 2)
        h3 = s["clearance"] + s["roof_height"]
        x1, y1, x2, y2 = box
        rows.append(f"{frame_gt['frame']} {v['id']} {KITTI_TYPES[v['type']]} {truncated:.2f} {occ} {alpha:.4f} "
                    f"{x1 + 0.5:.2f} {y1 + 0.5:.2f} {x2 - 0.5:.2f} {y2 - 0.5:.2f} "
                    f"{h3:.3f} {s['width']:.3f} {s['length']:.3f} "
                    f"{loc_cam[0]:.3f} {loc_cam[1]:.3f} {loc_cam[2]:.3f} {ry:.4f}")
    return rows
