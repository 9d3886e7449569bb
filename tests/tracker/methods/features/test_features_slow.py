"""The slow movers' change (tracker/methods/features/slow.py) on synthetic frames: a dark,
flat car creeping at 0.6 px a frame, which one frame's change cannot see."""
import numpy as np
import pytest

from tracker.methods.features.change import ChangeMask, three_frame_change
from tracker.methods.features.slow import SlowChange

ROAD, CAR = 78.0, 25.0
PPM = np.full(120, 4.0)  # 4 px per metre of road on every row
STRIDE = 4


def creeping_car(k: int, speed_px: float = 0.6, shift=(0.0, 0.0)) -> np.ndarray:
    """Frame k: a flat dark car 20×8 px at x = 40 + k·speed (area-weighted edges), on a flat road."""
    x0 = 40 + k * speed_px + shift[0]
    xs = np.arange(160, dtype=float)
    cover = np.clip(np.minimum(xs + 1 - x0, x0 + 20 - xs), 0, 1)  # fraction of each column the car covers
    img = np.full((120, 160), ROAD, np.float32)
    img[50:58] = ROAD + (CAR - ROAD) * cover[None, :]
    return img


class Clean:
    """ChangeMask's cleaning with a fixed 4 px/m (no camera needed)."""

    def __init__(self):
        self.mask = ChangeMask.__new__(ChangeMask)
        self.mask._ppm_row = self.mask.ppm_row = PPM
        self.mask.min_area_m2 = 0.05 * 4.5 ** 2  # ≈ 16 px²: features' min_area_fraction · L²
        import cv2
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))
        self.mask._bands = [(0, 120, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (1, 1)), k, 3)]

    def __call__(self, change):
        return self.mask.clean(change)


def run(slow: SlowChange, frames, occupied=None, H=None):
    """Push frames 0..n−2 and make frame n−2's change from the last three frames (as features does)."""
    clean = Clean()
    for f in frames[:-1]:
        slow.push(f, H)
    one = three_frame_change(frames[-3], frames[-2], frames[-1], 15.0, "or")
    regions = clean(one)
    return one, regions, slow.add(one, 15.0, clean, regions, occupied), clean


def test_one_frame_change_misses_a_creeping_car_and_the_stride_finds_it():
    frames = [creeping_car(k) for k in range(2 * STRIDE + 2)]
    one, regions, both, clean = run(SlowChange(STRIDE, PPM, 2 * 4.5 ** 2), frames)
    assert one.any() and len(regions) == 0, "one frame's change of 0.6 px: slivers below the smallest region"
    added = clean(both)
    assert len(added) >= 1
    # the car at t−1 (frame 2k) spans x ∈ [44.8, 64.8), rows 50–57: the regions lie on its two ends
    # (what changed since t−1−2k, and the one-frame mask's sweep to t), none in its flat middle
    x = 40 + 0.6 * 2 * STRIDE
    for x1, y1, x2, y2 in added.bbox_px:
        assert 50 <= y1 and y2 <= 58
        assert (40 - 1 <= x1 and x2 <= x + 2) or (x + 20 - 2.4 - 1 <= x1 and x2 <= x + 20 + 0.6 + 1)


def test_the_place_a_fast_car_left_is_no_slow_region():
    """Three-frame rule at stride k: a car moving 6 px a frame (further than its length over k
    frames) leaves no ghost where it was at t−1−k."""
    frames = [creeping_car(k, speed_px=6.0) for k in range(2 * STRIDE + 2)]
    slow = SlowChange(STRIDE, PPM, 2 * 4.5 ** 2, max_overlap=1.0)
    for f in frames[:-1]:
        slow.push(f, None)
    S = slow.change(15.0)
    t1 = 2 * STRIDE  # the newest frame held: t−1
    x_now = 40 + 6 * t1
    assert S[50:58, x_now:x_now + 20].mean() > 0.9
    x_old = 40 + 6 * (t1 - STRIDE)
    assert not S[:, x_old:x_old + 20].any()


def test_a_region_the_one_frame_mask_holds_is_not_added():
    frames = [creeping_car(k, speed_px=6.0) for k in range(2 * STRIDE + 2)]
    one, regions, both, _ = run(SlowChange(STRIDE, PPM, 2 * 4.5 ** 2), frames)
    assert len(regions) >= 1  # a flat car moving 6 px a frame: its swept ends
    np.testing.assert_array_equal(both, one)


def test_nothing_is_added_next_to_a_tracked_vehicle():
    frames = [creeping_car(k) for k in range(2 * STRIDE + 2)]
    occupied = np.zeros((120, 160), bool)
    occupied[48:60, 30:70] = True
    one, _, both, _ = run(SlowChange(STRIDE, PPM, 2 * 4.5 ** 2), frames, occupied)
    np.testing.assert_array_equal(both, one)


def test_a_region_larger_than_max_area_is_not_added():
    frames = [creeping_car(k) for k in range(2 * STRIDE + 2)]
    one, _, both, _ = run(SlowChange(STRIDE, PPM, max_area_m2=0.5), frames)
    np.testing.assert_array_equal(both, one)


def test_a_camera_that_travels_too_far_gets_no_slow_change():
    """Each frame's homography a 1 px shift: 8 px over 2k = 8 frames, above max_shift_px = 3."""
    H = np.array([[1, 0, 1.0], [0, 1, 0], [0, 0, 1]])
    slow = SlowChange(STRIDE, PPM, 2 * 4.5 ** 2, max_shift_px=3.0)
    for k in range(2 * STRIDE + 1):
        slow.push(creeping_car(k, shift=(k, 0)), H)
    assert slow.ready() and slow.change(15.0) is None
    slow2 = SlowChange(STRIDE, PPM, 2 * 4.5 ** 2, max_shift_px=20.0)
    for k in range(2 * STRIDE + 1):
        slow2.push(creeping_car(k, shift=(k, 0)), H)
    S = slow2.change(15.0)
    # registered through the chain of shifts, the road matches: only the car's ends change
    assert S is not None and not S[:45].any() and not S[60:].any() and S[50:58].any()


def test_history_restarts_when_the_frames_change_kind():
    slow = SlowChange(STRIDE, PPM, 10.0)
    for k in range(2 * STRIDE + 1):
        slow.push(creeping_car(k), None)
    assert slow.ready()
    slow.push(np.zeros((120, 160, 3), np.float32), None)  # colour after grey
    assert not slow.ready()


@pytest.mark.parametrize("kwargs, message", [({"stride": 0}, "slow_stride"), ({"max_overlap": 0.0}, "slow_max_overlap")])
def test_bad_arguments_are_named(kwargs, message):
    args = {"stride": 2, "ppm_row": PPM, "max_area_m2": 10.0, **kwargs}
    with pytest.raises(ValueError, match=message):
        SlowChange(**args)
