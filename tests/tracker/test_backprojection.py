"""Back-projection of blob feet to the road and the camera-sized morphology."""
import numpy as np

from tracker.detect import BlobDetector, pixels_per_metre
from tracker.methods.kalman2d import box_from_foot, foot_of_box
from _synthetic_run import make_camera


def test_ground_point_inverts_projection():
    cam = make_camera(320, 240)
    P = np.array([[0.0, 0.0, 0.0], [10.0, -3.0, 0.0], [-15.0, 4.0, 0.0]])
    uv, _ = cam.project(P)
    np.testing.assert_allclose(cam.ground_point(uv), P, atol=1e-6)


def test_pixels_per_metre_shrinks_with_distance():
    cam = make_camera(320, 240)
    s = pixels_per_metre(cam, np.array([230.0, 170.0, 120.0]))
    assert s[0] > s[1] > s[2] > 0
    # a 1 m step along x at the row's ground point spans ≈ s pixels
    g = cam.ground_point(np.array([[159.5, 170.0]]))[0]
    a, _ = cam.project(g + [0.5, 0, 0])
    b, _ = cam.project(g - [0.5, 0, 0])
    assert abs(np.linalg.norm(a - b) - s[1]) / s[1] < 0.3


def test_elements_grow_towards_the_camera():
    det = BlobDetector(make_camera(320, 240))
    sizes = [o for o, _ in det.element_sizes_px]
    assert sizes == sorted(sizes) and sizes[-1] > sizes[0]


def test_foot_and_box_round_trip():
    b = np.array([[10.0, 20.0, 30.0, 60.0]])
    f = foot_of_box(b)
    np.testing.assert_allclose(f, [[19.5, 59.0]])
    np.testing.assert_allclose(box_from_foot(f, [[20.0, 40.0]]), b)
