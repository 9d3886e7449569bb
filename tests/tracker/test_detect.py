"""Blobs from background subtraction on a synthetic run."""
import json

import numpy as np
import pytest

from tracker.association import box_iou
from tracker.detect import BlobDetector
from tracker.io import Sequence


def test_blobs_match_visible_boxes(passing_run):
    seq = Sequence(passing_run)
    gt = [json.loads(l) for l in (passing_run / "ground_truth.jsonl").read_text().splitlines()]
    det = BlobDetector(seq.camera)
    ious = []
    for k, frame in seq:
        d = det(frame)
        if k == 15:  # both vehicles separate and fully visible
            boxes = np.array([v["bbox_visible"] for v in gt[k]["vehicles"]])
            assert len(d) == 2
            ious = box_iou(boxes, d.bbox_px).max(axis=1)
            g = d.ground_xy_m
    assert np.all(ious > 0.75)
    # feet back-project onto the near sides of the two lanes (y ≈ −2.9 and +1.1)
    assert np.allclose(sorted(g[:, 1]), [-2.9, 1.1], atol=0.5)


def test_merged_blob_is_reported_as_one(passing_run):
    seq = Sequence(passing_run)
    det = BlobDetector(seq.camera)
    counts = {k: len(det(frame)) for k, frame in seq}
    assert counts[25] == 1  # the passing vehicles touch: one blob, left to the trackers


def _still_square_frames(n=75):
    """A textured road, then from frame 1 a uniform square that never moves again (a stopped vehicle)."""
    rng = np.random.default_rng(0)
    bg = np.clip(rng.normal(100, 6, (240, 320, 3)), 0, 255).astype(np.uint8)
    frames = [bg]
    for _ in range(n - 1):
        f = bg.copy()
        f[180:220, 140:200] = (30, 30, 200)
        frames.append(f)
    return frames


@pytest.mark.parametrize("freeze, still_detected", [
    (False, False),  # the plain model absorbs a still vehicle within ~0.1 · adapt_time_s
    (True, True),  # selective update: a box the tracker freezes is not learnt
])
def test_selective_update_keeps_a_stopped_vehicle(freeze, still_detected):
    from _synthetic_run import make_camera
    det = BlobDetector(make_camera(320, 240), fps=30.0)
    box = np.array([[135.0, 175.0, 205.0, 225.0]])
    for f in _still_square_frames():
        d = det(f, box if freeze else None)
    assert (len(d) == 1) is still_detected


@pytest.mark.parametrize("ratio, still_detected", [
    (0.9, False),  # OpenCV's T_B: a colour seen for a tenth of the history is background
    (0.3, True),  # a single mode: the road stays the background while the square has been there less
])
def test_a_small_background_ratio_keeps_a_stopped_vehicle(ratio, still_detected):
    from _synthetic_run import make_camera
    from tracker.detect import DetectorParams
    det = BlobDetector(make_camera(320, 240), DetectorParams(background_ratio=ratio), fps=30.0)
    for f in _still_square_frames():
        d = det(f)
    assert (len(d) == 1) is still_detected


@pytest.mark.parametrize("ratio", [0.0, 1.5, -0.1])
def test_the_background_ratio_is_a_fraction(ratio):
    from tracker.detect import DetectorParams
    with pytest.raises(ValueError, match="background_ratio"):
        DetectorParams(background_ratio=ratio)
    with pytest.raises(ValueError, match="background_ratio.*knn"):
        DetectorParams(method="knn", background_ratio=0.5)
