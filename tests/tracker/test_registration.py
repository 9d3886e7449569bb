"""Frame-to-frame registration recovers a known homography; a still camera is left alone."""
import cv2
import numpy as np
import pytest

from tracker.registration import FrameRegistration, RegistrationParams, background_motion_px, corner_shift_px, \
    estimate_homography


def scene(seed=2, shape=(240, 320)):
    rng = np.random.default_rng(seed)
    img = np.full(shape, 90, np.uint8)
    for _ in range(120):  # rectangles of many sizes and greys: plenty of corners
        x, y = rng.integers(0, shape[1] - 20), rng.integers(0, shape[0] - 20)
        w, h = rng.integers(4, 20, 2)
        img[y:y + h, x:x + w] = rng.integers(0, 255)
    return cv2.GaussianBlur(img, (3, 3), 0.8)


H_TRUE = np.array([[1.01, 0.02, 4.0], [-0.015, 0.995, -3.0], [1e-5, -2e-5, 1.0]])


def test_a_known_homography_is_recovered():
    a = scene()
    b = cv2.warpPerspective(a, H_TRUE, (a.shape[1], a.shape[0]), flags=cv2.INTER_LINEAR)
    H, n = estimate_homography(a, b)
    assert H is not None and n >= 50
    # the two maps agree on the image (away from the border the warp filled in)
    pts = np.array([[60, 60], [260, 60], [60, 180], [260, 180], [160, 120]], float)
    h = np.c_[pts, np.ones(5)]
    p_true, p_est = h @ H_TRUE.T, h @ H.T
    err = np.linalg.norm(p_true[:, :2] / p_true[:, 2:] - p_est[:, :2] / p_est[:, 2:], axis=1)
    assert err.max() < 0.3


def test_a_moving_object_does_not_move_the_camera():
    a = scene()
    b = a.copy()
    b[100:140, 100:160] = np.roll(a[100:140, 100:160], 6, axis=1)  # one region moves, the rest is still
    H, _ = estimate_homography(a, b)
    assert H is not None and corner_shift_px(H, 320, 240) < 0.3


def test_auto_mode_probes_then_stops_on_a_still_camera():
    a = scene()
    reg = FrameRegistration(RegistrationParams(mode="auto", probe_frames=3), 320, 240)
    out = [reg.update(a) for _ in range(6)]
    assert all(h is None for h in out) and reg.moving is False and not reg.active


def test_auto_mode_finds_a_moving_camera():
    a = scene()
    reg = FrameRegistration(RegistrationParams(), 320, 240)
    shift = np.array([[1, 0, 3.0], [0, 1, 1.0], [0, 0, 1]])
    frames = [cv2.warpPerspective(a, np.linalg.matrix_power(shift, k), (320, 240)) for k in range(4)]
    out = [reg.update(f) for f in frames]
    assert out[0] is None and reg.moving is True
    assert all(np.allclose(h[:2, 2], [3.0, 1.0], atol=0.2) for h in out[1:])


def test_auto_mode_finds_a_drift_too_slow_to_see_frame_to_frame():
    """0.1 px a frame (aerial_turning's camera): under static_px from frame to frame, over it since the first frame."""
    a = scene()
    reg = FrameRegistration(RegistrationParams(), 320, 240)
    frames = [cv2.warpAffine(a, np.float32([[1, 0, 0.1 * k], [0, 1, 0.0]]), (320, 240)) for k in range(10)]
    moving = []
    for f in frames:
        reg.update(f)
        moving.append(reg.moving)
    assert moving[2] is None and reg.moving is True


def test_a_still_cameras_vehicles_do_not_move_the_background():
    """Large parts of the image moving (a third of it: near vehicles) leave the lower decile of the corners still."""
    a = scene()
    b = a.copy()
    b[:, :100] = np.roll(a[:, :100], 3, axis=1)
    assert background_motion_px(a, b) < 0.05
    assert background_motion_px(a, np.roll(a, 2, axis=1)) > 1.5


def test_off_never_registers_and_bad_modes_are_named():
    reg = FrameRegistration(RegistrationParams(mode="off"), 320, 240)
    a = scene()
    assert reg.update(a) is None and reg.update(np.roll(a, 5, axis=1)) is None
    with pytest.raises(ValueError, match="registration 'mode'"):
        RegistrationParams(mode="sometimes")


@pytest.mark.parametrize("field, value", [("win_px", 1), ("win_px", 2), ("max_level", -1)])
def test_a_lucas_kanade_window_opencv_refuses_is_refused_here(field, value):
    # OpenCV's calcOpticalFlowPyrLK asserts winSize > 2 and maxLevel ≥ 0 (found by the flag fuzzer)
    from tracker.methods.klt import KLTParams
    with pytest.raises(ValueError, match=f"registration '{field}'"):
        RegistrationParams(**{field: value})
    with pytest.raises(ValueError, match=f"klt '{field}'"):
        KLTParams(**{field: value})
    RegistrationParams(win_px=3, max_level=0), KLTParams(win_px=3, max_level=0)
