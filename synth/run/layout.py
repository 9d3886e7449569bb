"""The names of the files in a run directory and in a tracks directory.

One place for every name (docs/ground-truth.md, docs/tracks-format.md): the
writers of ``synth`` and ``tracker``, their readers and the tests take them from
here.
"""
from __future__ import annotations

__all__ = [
    "CAMERA_JSON", "VIDEO_MP4", "GROUND_TRUTH_JSONL", "MASKS_DIR", "FRAMES_DIR", "PREVIEW_MP4", "SCENARIO_RESOLVED",
    "RUN_JSON", "SEQINFO_INI", "MOT_GT_DIR", "MOT_GT_TXT", "KITTI_DIR", "KITTI_SEQUENCE", "KITTI_LABEL_TXT",
    "KITTI_CALIB_TXT", "KITTI_SEQMAP", "TRACKS_JSONL", "TRACKS_MOT", "RUN_NAMES", "mask_name", "frame_name",
]

#: The calibrated camera (``synth.camera.Camera.to_json_dict``, plus ``fps``).
CAMERA_JSON = "camera.json"
#: The rendered frames, H.264.
VIDEO_MP4 = "video.mp4"
#: One JSON object per frame (docs/schema/ground_truth.schema.json).
GROUND_TRUTH_JSONL = "ground_truth.jsonl"
#: 16-bit instance masks, one PNG per frame (:func:`mask_name`).
MASKS_DIR = "masks"
#: Lossless PNG frames (``--frames``; :func:`frame_name`).
FRAMES_DIR = "frames"
#: Ground-truth wireframes over the frames (``--preview``).
PREVIEW_MP4 = "preview.mp4"
#: The scenario with every default and random choice written out.
SCENARIO_RESOLVED = "scenario.resolved.yaml"
#: What made the output; marks a finished run (and a finished tracks output).
RUN_JSON = "run.json"
#: MOTChallenge sequence description: the run directory is a MOTChallenge sequence directory.
SEQINFO_INI = "seqinfo.ini"
MOT_GT_DIR = "gt"
#: MOTChallenge ground truth (MOT17 columns).
MOT_GT_TXT = f"{MOT_GT_DIR}/gt.txt"
#: KITTI-tracking layout: ``kitti/`` is a KITTI-tracking ground-truth folder of one sequence.
KITTI_DIR = "kitti"
KITTI_SEQUENCE = "0000"
KITTI_LABEL_TXT = f"{KITTI_DIR}/label_02/{KITTI_SEQUENCE}.txt"
KITTI_CALIB_TXT = f"{KITTI_DIR}/calib/{KITTI_SEQUENCE}.txt"
#: The sequence map TrackEval's ``Kitti2DBox`` reads (split "training").
KITTI_SEQMAP = f"{KITTI_DIR}/evaluate_tracking.seqmap.training"
#: A tracker's output (docs/schema/tracks.schema.json) and its MOTChallenge form.
TRACKS_JSONL = "tracks.jsonl"
TRACKS_MOT = "tracks.txt"

#: The top-level names a run always holds (``frames/`` and ``preview.mp4`` only with their options).
RUN_NAMES = (CAMERA_JSON, SCENARIO_RESOLVED, VIDEO_MP4, GROUND_TRUTH_JSONL, RUN_JSON, SEQINFO_INI, f"{MASKS_DIR}/",
             f"{MOT_GT_DIR}/", f"{KITTI_DIR}/")


def mask_name(frame: int) -> str:
    """``masks/NNNNNN.png`` of 0-based ``frame``."""
    return f"{MASKS_DIR}/{frame:06d}.png"


def frame_name(frame: int) -> str:
    """``frames/NNNNNN.png`` of 0-based ``frame``."""
    return f"{FRAMES_DIR}/{frame:06d}.png"
