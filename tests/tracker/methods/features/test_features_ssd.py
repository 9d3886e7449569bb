"""SSD tracking (Roberts 2008 eq. 3): a known shift is recovered inside the search area."""
import numpy as np
import pytest

from tracker.methods.features import ssd_search


def textured(seed=3, shape=(90, 110)):
    rng = np.random.default_rng(seed)
    img = rng.uniform(0, 255, shape).astype(np.float32)
    import cv2
    return cv2.GaussianBlur(img, (0, 0), 1.2)


@pytest.mark.parametrize("shift", [(3, -2), (0, 0), (-4, 5)])
def test_integer_shift_is_recovered(shift):
    a = textured()
    b = np.roll(a, shift[::-1], axis=(0, 1))  # I_{t+1}(x + Δ) = I_t(x)
    xy = np.array([[40, 30], [60, 50], [30.0, 60]], np.float32)
    new, E = ssd_search(a, b, xy, xy, radius_px=6)
    # the integer minimum is exact (E = 0); the parabola moves it by a few hundredths at most
    assert np.allclose(new, xy + np.array(shift, np.float32), atol=0.1)
    assert np.all(E < 1e-3)


def test_search_is_centred_on_the_prediction():
    a = textured()
    b = np.roll(a, (0, 9), axis=(0, 1))  # 9 px to the right: outside a radius of 3 around x
    xy = np.array([[40.0, 40.0]], np.float32)
    far, E_far = ssd_search(a, b, xy, xy, radius_px=3)
    near, E_near = ssd_search(a, b, xy, xy + [8, 0], radius_px=3)  # the constant-velocity guess
    assert np.allclose(near, [[49, 40]], atol=0.1) and E_near[0] < 1e-3
    assert E_far[0] > 1000 and not np.allclose(far, [[49, 40]], atol=0.5)


def test_sub_pixel_shift_is_refined():
    import cv2
    a = textured(seed=5)
    M = np.float32([[1, 0, 1.4], [0, 1, -0.7]])
    b = cv2.warpAffine(a, M, (a.shape[1], a.shape[0]), flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT)
    xy = np.array([[50.0, 40.0], [35.0, 55.0]], np.float32)
    new, _ = ssd_search(a, b, xy, xy, radius_px=4)
    assert np.allclose(new - xy, [[1.4, -0.7]] * 2, atol=0.3)


def test_no_points():
    new, E = ssd_search(textured(), textured(), np.zeros((0, 2), np.float32), np.zeros((0, 2)), 3)
    assert new.shape == (0, 2) and E.shape == (0,)
