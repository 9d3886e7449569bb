"""Scoring a run's standard files with TrackEval's own dataset loaders.

``tracker eval`` scores ``tracks.jsonl`` against ``ground_truth.jsonl``.  The
same run also holds MOTChallenge (``seqinfo.ini``, ``gt/gt.txt``) and
KITTI-tracking (``kitti/``) ground truth for outside tools.  This module is the
executable form of the TrackEval configurations documented in docs/evaluation.md
("Scoring with TrackEval's own loaders"): it lays the files out as TrackEval
expects (symbolic links in a temporary folder, removed afterwards) and runs
TrackEval's ``Evaluator`` with ``MotChallenge2DBox`` or ``Kitti2DBox`` — the path
a user of TrackEval takes.  Nothing is written beside the inputs.
"""
from __future__ import annotations

import contextlib
import io
import os
import tempfile
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from synth.run import layout

with contextlib.redirect_stdout(io.StringIO()):  # TrackEval prints about optional datasets on import
    import trackeval

__all__ = ["mot_trackeval_config", "kitti_trackeval_config", "score_mot_files", "score_kitti_files"]

#: The figures returned (HOTA averaged over TrackEval's α thresholds, as ``tracker eval`` reports it).
FIGURES = ("HOTA", "DetA", "AssA", "MOTA", "IDF1", "IDSW", "TP", "FN", "FP")


def mot_trackeval_config(gt_folder: str | os.PathLike[str], trackers_folder: str | os.PathLike[str],
                         sequences: Iterable[str], trackers: Sequence[str] | None = None) -> dict[str, Any]:
    """TrackEval ``MotChallenge2DBox`` configuration for vehicles.

    ``gt_folder`` holds run directories named by ``sequences`` (each a
    MOTChallenge sequence: ``seqinfo.ini`` and ``gt/gt.txt``);
    ``trackers_folder/TRACKER/SEQUENCE.txt`` is each tracker's ``tracks.txt``.

    ``DO_PREPROC`` is off: TrackEval's preprocessing keeps only class 1
    (pedestrian) and would score every vehicle (class 3) as absent — HOTA 0,
    silently.  Without it every gt row with consider flag 1 is scored (the boxes
    ``tracker eval`` scores) and the flag-0 rows (totally occluded vehicles)
    are dropped; TrackEval then cannot remove a track box that matches such a
    vehicle (its distractor removal is part of that preprocessing) and counts it
    as a false positive, where ``tracker eval`` ignores it.
    """
    return {
        "GT_FOLDER": str(gt_folder),
        "TRACKERS_FOLDER": str(trackers_folder),
        "TRACKERS_TO_EVAL": None if trackers is None else list(trackers),
        "SEQ_INFO": {s: None for s in sequences},  # None: seqLength from each seqinfo.ini
        "SKIP_SPLIT_FOL": True,  # no BENCHMARK-SPLIT folder level
        "TRACKER_SUB_FOLDER": "",
        "GT_LOC_FORMAT": "{gt_folder}/{seq}/gt/gt.txt",
        "DO_PREPROC": False,
        "BENCHMARK": "MOT17",
        "CLASSES_TO_EVAL": ["pedestrian"],  # the only name it accepts; without preprocessing the class column is unread
        "PRINT_CONFIG": False,
    }


def kitti_trackeval_config(gt_folder: str | os.PathLike[str], trackers_folder: str | os.PathLike[str],
                           trackers: Sequence[str] | None = None) -> dict[str, Any]:
    """TrackEval ``Kitti2DBox`` configuration: ``gt_folder`` is a run's ``kitti/``
    (``label_02/0000.txt`` and ``evaluate_tracking.seqmap.training``);
    ``trackers_folder/TRACKER/data/0000.txt`` each tracker's KITTI results.
    Class ``car`` (KITTI's Car; Van is its distractor, Truck and Misc are not scored)."""
    return {
        "GT_FOLDER": str(gt_folder),
        "TRACKERS_FOLDER": str(trackers_folder),
        "TRACKERS_TO_EVAL": None if trackers is None else list(trackers),
        "CLASSES_TO_EVAL": ["car"],
        "SPLIT_TO_EVAL": "training",
        "TRACKER_SUB_FOLDER": "data",
        "PRINT_CONFIG": False,
    }


def _evaluate(dataset, tracker: str, seq: str, cls: str) -> dict[str, float]:
    """Run TrackEval's Evaluator (quiet, nothing written) and return :data:`FIGURES` of one sequence and class."""
    evaluator = trackeval.Evaluator({
        "USE_PARALLEL": False, "BREAK_ON_ERROR": True, "LOG_ON_ERROR": None, "PRINT_RESULTS": False,
        "PRINT_CONFIG": False, "TIME_PROGRESS": False, "OUTPUT_SUMMARY": False, "OUTPUT_DETAILED": False,
        "PLOT_CURVES": False})
    metrics = [trackeval.metrics.HOTA(), trackeval.metrics.CLEAR({"PRINT_CONFIG": False, "THRESHOLD": 0.5}),
               trackeval.metrics.Identity({"PRINT_CONFIG": False, "THRESHOLD": 0.5})]
    with contextlib.redirect_stdout(io.StringIO()):
        results, _ = evaluator.evaluate([dataset], metrics)
    r = results[dataset.get_name()][tracker][seq][cls]
    return {"HOTA": float(np.mean(r["HOTA"]["HOTA"])), "DetA": float(np.mean(r["HOTA"]["DetA"])),
            "AssA": float(np.mean(r["HOTA"]["AssA"])), "MOTA": float(r["CLEAR"]["MOTA"]),
            "IDF1": float(r["Identity"]["IDF1"]), "IDSW": int(r["CLEAR"]["IDSW"]), "TP": int(r["CLEAR"]["CLR_TP"]),
            "FN": int(r["CLEAR"]["CLR_FN"]), "FP": int(r["CLEAR"]["CLR_FP"])}


def score_mot_files(run_dir: str | os.PathLike[str], tracks_txt: str | os.PathLike[str]) -> dict[str, float]:
    """Score a MOTChallenge tracks file against ``run_dir``'s ``gt/gt.txt`` through
    TrackEval's ``MotChallenge2DBox`` (:func:`mot_trackeval_config`)."""
    run_dir, tracks_txt = Path(run_dir).resolve(), Path(tracks_txt).resolve()
    seq = run_dir.name
    with tempfile.TemporaryDirectory(prefix="trackeval-mot-") as tmp:
        root = Path(tmp)
        (root / "gt").mkdir()
        (root / "gt" / seq).symlink_to(run_dir, target_is_directory=True)
        (root / "trackers" / "method").mkdir(parents=True)
        (root / "trackers" / "method" / f"{seq}.txt").symlink_to(tracks_txt)
        config = mot_trackeval_config(root / "gt", root / "trackers", [seq], ["method"])
        config["OUTPUT_FOLDER"] = str(root / "out")
        return _evaluate(trackeval.datasets.MotChallenge2DBox(config), "method", seq, "pedestrian")


def score_kitti_files(run_dir: str | os.PathLike[str], results_txt: str | os.PathLike[str]) -> dict[str, float]:
    """Score KITTI-tracking results against ``run_dir``'s ``kitti/label_02/0000.txt``
    through TrackEval's ``Kitti2DBox`` (:func:`kitti_trackeval_config`), class car."""
    kitti_dir = (Path(run_dir) / layout.KITTI_DIR).resolve()
    results_txt = Path(results_txt).resolve()
    with tempfile.TemporaryDirectory(prefix="trackeval-kitti-") as tmp:
        root = Path(tmp)
        data = root / "trackers" / "method" / "data"
        data.mkdir(parents=True)
        (data / f"{layout.KITTI_SEQUENCE}.txt").symlink_to(results_txt)
        config = kitti_trackeval_config(kitti_dir, root / "trackers", ["method"])
        config["OUTPUT_FOLDER"] = str(root / "out")
        return _evaluate(trackeval.datasets.Kitti2DBox(config), "method", layout.KITTI_SEQUENCE, "car")
