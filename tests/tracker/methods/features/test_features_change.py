"""Three-frame change detection of three synthetic frames, and its cleaning."""
import numpy as np
import pytest

from synth.camera import Camera
from tracker.methods.features import ChangeMask, three_frame_change


def frames_with_a_moving_textured_square(step=4):
    rng = np.random.default_rng(1)
    tex = rng.choice([60, 220], size=(12, 12)).astype(np.uint8)
    out = []
    for k in range(3):
        img = np.full((60, 80), 120, np.uint8)
        x = 20 + step * k
        img[20:32, x:x + 12] = tex
        out.append(img)
    return out


def test_and_rule_marks_the_middle_frames_object_only():
    f0, f1, f2 = frames_with_a_moving_textured_square()
    D = three_frame_change(f0, f1, f2, 10, "and")
    ys, xs = np.nonzero(D)
    # the object at t−1 spans x ∈ [24, 36), y ∈ [20, 32); nothing outside it
    assert xs.min() >= 24 and xs.max() < 36 and ys.min() >= 20 and ys.max() < 32
    assert D[20:32, 24:36].mean() > 0.3
    # the place it left (t−2 only) and the place it enters (t only) are not marked
    assert not D[:, 20:24].any() and not D[:, 36:40].any()


def test_or_rule_marks_the_swept_region():
    f0, f1, f2 = frames_with_a_moving_textured_square()
    D = three_frame_change(f0, f1, f2, 10, "or")
    ys, xs = np.nonzero(D)
    assert xs.min() >= 20 and xs.max() < 40 and D[:, 20:24].any() and D[:, 36:40].any()


def test_a_colour_change_at_the_roads_grey_level_is_seen_in_colour_only():
    """A red car whose grey level is the road's (aerial_turning's: 65 against 78): grey frames show
    no change, colour frames (any channel) show its swept ends (a flat body changes only there)."""
    import cv2
    road, red = (78, 78, 78), (20, 20, 190)  # BGR; grey 0.114 B + 0.587 G + 0.299 R ≈ 71 and 78
    frames = []
    for k in range(3):
        img = np.full((60, 80, 3), road, np.float32)
        img[20:28, 20 + 4 * k:36 + 4 * k] = red
        frames.append(img)
    grey = [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) for f in frames]
    assert not three_frame_change(*grey, 10, "or").any()
    D = three_frame_change(*frames, 10, "or")
    ys, xs = np.nonzero(D)
    assert (ys.min(), ys.max() + 1, xs.min(), xs.max() + 1) == (20, 28, 20, 44)


def test_a_still_scene_has_no_change():
    f = frames_with_a_moving_textured_square()[0]
    assert not three_frame_change(f, f, f, 1).any()
    with pytest.raises(ValueError, match="'and' or 'or'"):
        three_frame_change(f, f, f, 1, "xor")


def top_down_camera():
    # 10 m up looking straight down: a uniform scale of road at every row
    return Camera.look_at((0.0, 0.0, 10.0), (0.0, 0.0, 0.0), 80, 60, hfov_deg=60.0, up_world=(0.0, 1.0, 0.0))


def test_cleaning_joins_an_outline_and_drops_specks():
    cam = top_down_camera()
    D = np.zeros((60, 80), bool)
    D[20, 20:40] = D[35, 20:40] = True  # the outline of a flat vehicle: two edges 15 px apart
    D[20:36, 20] = D[20:36, 39] = True
    D[50, 70] = True  # a speck
    R = ChangeMask(cam, 0.0, 2.5, 0.5).clean(D)  # ≈ 6.9 px/m: a 17 px closing, 24 px² smallest
    assert len(R) == 1
    assert np.allclose(R.bbox_px[0], [20, 20, 40, 36])
    assert R.labels[28, 30] == 1  # the inside is filled
    assert R.labels[50, 70] == 0


@pytest.mark.parametrize("open_m, close_m", [(0.3, 2.0), (0.45, 2.3), (0.6, 1.5)])
def test_cleaning_does_not_move_a_region(open_m, close_m):
    """Even elements open and close in place (OpenCV's morphologyEx by one moves the mask a pixel
    right and down per operation): the cleaned mask of a solid block is the block (but for the
    corners an elliptic opening rounds), on every side alike."""
    cam = top_down_camera()
    D = np.zeros((60, 80), bool)
    D[18:38, 22:52] = True
    M = ChangeMask(cam, open_m, close_m, 0.5)
    assert any(o.shape[0] % 2 == 0 or c.shape[0] % 2 == 0 for _, _, o, c, _ in M._bands)
    R = M.clean(D)
    assert len(R) == 1
    assert (R.mask[19:37, 23:51] == 255).all()
    np.testing.assert_array_equal(R.bbox_px[0], [22, 18, 52, 38])
    ys, xs = np.nonzero(R.mask)
    assert (xs.min(), xs.max(), ys.min(), ys.max()) == (22, 51, 18, 37)
