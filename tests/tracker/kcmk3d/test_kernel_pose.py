"""kernel_pose: the ground covariance of an image measurement of a pose."""
import numpy as np

from synth.vehicle import preset
from tracker.methods.kcmk3d.kernel_pose import ground_covariance, image_scale

from _frames import camera  # tests/tracker/kcmk3d/_frames.py


def _major_axis(R):
    w, V = np.linalg.eigh(R)
    return np.sqrt(w), V[:, 1]


def test_the_covariance_is_long_along_the_line_of_sight_and_grows_with_range():
    cam = camera()
    P = preset("sedan").as_array()
    c = cam.center_world[:2]
    sig = {}
    for d in (20.0, 60.0):
        # a vehicle d metres from the camera along the ground direction the camera looks
        look = cam.R[2, :2] / np.linalg.norm(cam.R[2, :2])
        pose = np.array([*(c + d * look), 0.3])
        R = ground_covariance(cam, P, pose, 1.0)
        np.testing.assert_allclose(R, R.T)
        s, axis = _major_axis(R)
        assert abs(axis @ look) > 0.9  # the long axis is the depth
        assert s[1] > 2 * s[0]
        sig[d] = s
        # the side is about one pixel at the vehicle: σ z/f
        m_per_px, _ = image_scale(cam, P, pose)
        assert 0.3 * m_per_px < s[0] < 3 * m_per_px
        # σ scales R by σ²
        np.testing.assert_allclose(ground_covariance(cam, P, pose, 2.0), 4 * R, rtol=1e-9)
    assert sig[60.0][1] > 4 * sig[20.0][1]  # depth σ grows faster than range


def test_a_model_behind_the_camera_falls_back_to_an_isotropic_sigma():
    cam = camera()
    P = preset("sedan").as_array()
    c = cam.center_world[:2]
    look = cam.R[2, :2] / np.linalg.norm(cam.R[2, :2])
    R = ground_covariance(cam, P, np.array([*(c - 30 * look), 0.0]), 1.0)
    assert np.all(np.isfinite(R)) and R[0, 1] == 0 and R[0, 0] == R[1, 1] > 0
