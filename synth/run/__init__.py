"""The run format, shared by ``synth`` (which writes runs) and ``tracker`` (which reads
them and writes tracks): file names, the box convention and its conversions, the
video writer, JSON/JSONL/mask writers, MOTChallenge and KITTI files.
docs/ground-truth.md and docs/tracks-format.md describe the files;
docs/schema/ holds the JSON Schemas of ground_truth.jsonl and tracks.jsonl.
"""
from . import layout
from .boxes import MOT_OFFSET_PX, box_from_kitti_ltrb, box_from_mot_ltwh, kitti_ltrb_from_box, mot_ltwh_from_box
from .kitti import KITTI_TYPES, KittiCalib, label_rows, occlusion_level, rectifying_rotation, truncation_level
from .mot import MOT_CLASS_CAR, SeqInfo, box_rows, gt_rows, track_rows, trackeval_config
from .records import JsonlWriter, write_json, write_mask
from .video import VideoWriter, read_video_frames

__all__ = [
    "layout", "MOT_OFFSET_PX", "box_from_kitti_ltrb", "box_from_mot_ltwh", "kitti_ltrb_from_box",
    "mot_ltwh_from_box", "KITTI_TYPES", "KittiCalib", "label_rows", "occlusion_level", "rectifying_rotation",
    "truncation_level", "MOT_CLASS_CAR", "SeqInfo", "box_rows", "gt_rows", "track_rows", "trackeval_config",
    "JsonlWriter", "write_json", "write_mask", "VideoWriter", "read_video_frames",
]
