"""MOTChallenge files: ``seqinfo.ini``, ``gt/gt.txt`` (MOT17 columns) and a tracker's ``tracks.txt``.

A run directory is a MOTChallenge sequence directory (``seqinfo.ini`` beside
``gt/gt.txt``, as in MOT17), so TrackEval's ``MotChallenge2DBox`` reads it with
the configuration of :func:`trackeval_config` (docs/evaluation.md, "Scoring with
TrackEval's own loaders").

Boxes are converted by :func:`synth.run.boxes.mot_ltwh_from_box` in both files —
ground truth and tracks in the same pixel convention.

gt.txt holds the boxes ``tracker eval`` scores: the **visible** box of every
vehicle with a visible pixel (consider flag 1), and the amodal box of a totally
occluded one with consider flag 0 (MOTChallenge's "ignore").
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

from .boxes import mot_ltwh_from_box

__all__ = ["MOT_CLASS_CAR", "GT_COLUMNS", "TRACK_COLUMNS", "SeqInfo", "gt_rows", "box_rows", "track_rows",
           "trackeval_config"]

#: MOTChallenge class of every vehicle ("car" in MOT17's label list).
MOT_CLASS_CAR = 3
GT_COLUMNS = ("frame", "id", "bb_left", "bb_top", "bb_width", "bb_height", "consider", "class", "visibility")
TRACK_COLUMNS = ("frame", "id", "bb_left", "bb_top", "bb_width", "bb_height", "conf", "x", "y", "z")
#: Decimals of the box columns: tracks.jsonl keeps 3, so tracks.txt loses nothing.
_BOX_DECIMALS = 3


@dataclass(frozen=True)
class SeqInfo:
    """The ``[Sequence]`` section of a MOTChallenge ``seqinfo.ini``.

    Attributes
    ----------
    name : sequence name (the run directory's name: TrackEval's sequence key)
    im_dir : folder of the frames, relative to the sequence directory
    frame_rate : frames per second
    seq_length : number of frames
    im_width, im_height : frame size, pixels
    im_ext : file extension of the frames, with its dot
    """

    name: str
    im_dir: str
    frame_rate: float
    seq_length: int
    im_width: int
    im_height: int
    im_ext: str = ".png"

    def __post_init__(self) -> None:
        for name in ("name", "im_dir"):
            v = getattr(self, name)
            if not isinstance(v, str) or not v or any(c in v for c in "\n\r="):
                raise ValueError(f"seqinfo {name!r}: expected a non-empty one-line name, found {v!r}")
        if not self.im_ext.startswith("."):
            raise ValueError(f"seqinfo 'im_ext': expected an extension with its dot ('.png'), found {self.im_ext!r}")
        if not (isinstance(self.frame_rate, (int, float)) and math.isfinite(self.frame_rate) and self.frame_rate > 0):
            raise ValueError(f"seqinfo 'frame_rate': expected a positive number, found {self.frame_rate!r}")
        for name in ("seq_length", "im_width", "im_height"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v <= 0:
                raise ValueError(f"seqinfo {name!r}: expected a positive whole number, found {v!r}")

    def to_ini(self) -> str:
        """The file's text (MOT17's key names and order)."""
        rate = f"{self.frame_rate:g}"
        return ("[Sequence]\n"
                f"name={self.name}\nimDir={self.im_dir}\nframeRate={rate}\nseqLength={self.seq_length}\n"
                f"imWidth={self.im_width}\nimHeight={self.im_height}\nimExt={self.im_ext}\n")


def _ltwh_text(box_px: Sequence[float]) -> str:
    return ",".join(f"{v:.{_BOX_DECIMALS}f}" for v in mot_ltwh_from_box(box_px))


def gt_rows(frame_gt: Mapping[str, Any]) -> list[str]:
    """gt.txt rows of one ground-truth frame (a ``ground_truth.jsonl`` object).

    ``frame`` 1-based; the visible box and consider flag 1 for a vehicle with a
    visible pixel, the amodal box and consider flag 0 for a totally occluded
    one; class 3 (car); visibility = ``visible_fraction``.
    """
    rows = []
    for v in frame_gt["vehicles"]:
        hidden = v["bbox_visible"] is None
        box = v["bbox_amodal"] if hidden else v["bbox_visible"]
        rows.append(f"{frame_gt['frame'] + 1},{v['id']},{_ltwh_text(box)},{0 if hidden else 1},{MOT_CLASS_CAR},"
                    f"{v['visible_fraction']:.4f}")
    return rows


def box_rows(frame: int, ids: Iterable[int], boxes_px: Iterable[Sequence[float]],
             scores: Iterable[float]) -> list[str]:
    """MOTChallenge result rows (``frame`` 0-based here, written 1-based); ``x y z`` are −1."""
    return [f"{frame + 1},{i},{_ltwh_text(b)},{s:.4f},-1,-1,-1" for i, b, s in zip(ids, boxes_px, scores)]


def track_rows(frame: int, tracks: Iterable[Any]) -> list[str]:
    """tracks.txt rows of one frame's tracks (objects with ``id``, ``bbox``, ``score``)."""
    tracks = list(tracks)
    return box_rows(frame, (t.id for t in tracks), (t.bbox for t in tracks), (t.score for t in tracks))


def trackeval_config(gt_folder: str, trackers_folder: str, sequences: Iterable[str],
                     trackers: Sequence[str] | None = None) -> dict[str, Any]:
    """The configuration of TrackEval's ``MotChallenge2DBox`` for these runs (docs/evaluation.md).

    ``gt_folder`` holds the run directories named by ``sequences`` (each with
    ``seqinfo.ini`` and ``gt/gt.txt``); ``trackers_folder/TRACKER/SEQUENCE.txt``
    holds each tracker's ``tracks.txt`` under the sequence's name.

    ``DO_PREPROC`` is off: TrackEval's preprocessing keeps only class 1
    (pedestrian) and would silently score every vehicle (class 3) as absent.
    Without it TrackEval scores every row whose consider flag is 1 — the boxes
    ``tracker eval`` scores — and drops the flag-0 rows (totally occluded
    vehicles); unlike ``tracker eval`` it cannot then remove a track box that
    matches such a vehicle, which it counts as a false positive.
    """
    return {
        "GT_FOLDER": str(gt_folder),
        "TRACKERS_FOLDER": str(trackers_folder),
        "TRACKERS_TO_EVAL": None if trackers is None else list(trackers),
        "SEQ_INFO": {s: None for s in sequences},  # None: seqLength from each seqinfo.ini
        "SKIP_SPLIT_FOL": True,
        "TRACKER_SUB_FOLDER": "",
        "GT_LOC_FORMAT": "{gt_folder}/{seq}/gt/gt.txt",
        "DO_PREPROC": False,
        "BENCHMARK": "MOT17",
        "CLASSES_TO_EVAL": ["pedestrian"],  # the only name TrackEval accepts; without preprocessing the class column is not read
        "PRINT_CONFIG": False,
    }
