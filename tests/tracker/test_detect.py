"""Blobs from background subtraction on a synthetic run."""
import json

import numpy as np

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
