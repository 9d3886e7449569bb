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


@pytest.mark.parametrize("kernel_m", [0.3, 0.5, 0.8, 1.2])
def test_the_cleaning_does_not_move_a_blob(kernel_m):
    """A square moving over a textured road is found where it is, whatever the elements' sizes
    (OpenCV's opening and closing by an even element move the mask a pixel right and down each)."""
    from _synthetic_run import make_camera
    from tracker.detect import DetectorParams
    cam = make_camera(320, 240)
    det = BlobDetector(cam, DetectorParams(kernel_m=kernel_m), fps=30.0)
    rng = np.random.default_rng(1)
    bg = np.clip(rng.normal(100, 6, (240, 320, 3)), 0, 255).astype(np.uint8)
    sizes = {s for pair in det.element_sizes_px for s in pair}
    assert any(s % 2 == 0 for s in sizes) or kernel_m == 0.3, sizes  # even elements are tested
    for k in range(30):  # frame 0 is the empty road
        f = bg.copy()
        x0 = 60 + 4 * k
        if k:
            f[150:186, x0:x0 + 48] = (30, 30, 200)
        d = det(f)
    assert len(d) == 1
    # the square's pixels x0 … x0 + 47, rows 150 … 185 (the detector's boxes: pixel indices, ends exclusive)
    np.testing.assert_array_equal(d.bbox_px[0], [x0, 150, x0 + 48, 186])


@pytest.mark.parametrize("k", [2, 3, 4, 5, 6, 9, 10])
def test_centred_opening_and_closing(k):
    """An opening lies inside the mask and a closing holds it (anchor-free, as in the
    definitions; OpenCV's by an even element are a pixel off and break both); a rectangle wider
    than the element keeps its box; by odd elements they are OpenCV's morphologyEx."""
    import cv2
    from tracker.detect import centred_morphology
    m = np.zeros((61, 61), np.uint8)
    m[20:41, 14:47] = 255  # a 33 × 21 rectangle
    m[30, 8] = m[30, 52] = 255  # specks an opening removes
    m[44:47, 30:32] = 255  # a stub below it, a 2-pixel gap away (a closing by 3 or more fills the gap)
    e = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
    opened = centred_morphology(m, cv2.MORPH_OPEN, e)
    closed = centred_morphology(m, cv2.MORPH_CLOSE, e)
    assert np.all(opened <= m) and np.all(closed >= m)
    ys, xs = np.nonzero(opened)
    assert (xs.min(), xs.max(), ys.min(), ys.max()) == (14, 46, 20, 40 + 6 * (k <= 2))
    if k % 2:
        np.testing.assert_array_equal(opened, cv2.morphologyEx(m, cv2.MORPH_OPEN, e))
        np.testing.assert_array_equal(closed, cv2.morphologyEx(m, cv2.MORPH_CLOSE, e))


def test_the_opencv_cleaning_stays_selectable():
    """``morphology=opencv`` (every method's default until 2026-12-18, kcmk3d's and pf3d's until the
    thirteenth session) is cv2.morphologyEx: the moving square's box comes back a pixel or two right
    of and below it."""
    from _synthetic_run import make_camera
    from tracker.detect import DetectorParams
    from tracker.methods.kcmk3d.method import KCMK3DParams
    from tracker.methods.pf3d import PF3DParams
    assert DetectorParams().morphology == "centred"
    assert KCMK3DParams().detector == DetectorParams() and PF3DParams().detector == DetectorParams()
    with pytest.raises(ValueError, match="morphology"):
        DetectorParams(morphology="scipy")
    det = BlobDetector(make_camera(320, 240), DetectorParams(kernel_m=0.5, morphology="opencv"), fps=30.0)
    rng = np.random.default_rng(1)
    bg = np.clip(rng.normal(100, 6, (240, 320, 3)), 0, 255).astype(np.uint8)
    for k in range(30):
        f = bg.copy()
        x0 = 60 + 4 * k
        if k:
            f[150:186, x0:x0 + 48] = (30, 30, 200)
        d = det(f)
    shift = d.bbox_px[0] - [x0, 150, x0 + 48, 186]
    assert np.all(shift >= 0) and shift.max() >= 1, shift


def test_the_background_image_is_the_models_at_the_working_scale():
    # None before the first frame; then the model's image at work_width_px (what kcmk3d's
    # refine.static_edges reads): the road, and once the stopped square is a background mode, the
    # modes' weighted mean (OpenCV's MOG2: measured 119 of road 100 and square 200 after 2.5 s)
    from _synthetic_run import make_camera
    from tracker.detect import DetectorParams
    det = BlobDetector(make_camera(640, 480), DetectorParams(work_width_px=320), fps=30.0)
    assert det.background_image() is None
    frames = [np.kron(f, np.ones((2, 2, 1), np.uint8)) for f in _still_square_frames()]  # 640 × 480
    det(frames[0])
    first = det.background_image()
    assert first.shape == (240, 320, 3) and abs(float(first[200, 170, 2]) - 100) < 20  # road under the square
    for f in frames[1:]:
        det(f)
    assert float(det.background_image()[200, 170, 2]) > 110  # the square, absorbed
    assert abs(float(det.background_image()[100, 100, 2]) - 100) < 20  # the road beside it
