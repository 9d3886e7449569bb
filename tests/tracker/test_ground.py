"""The closed-form road-plane geometry against the camera's own back-projection."""
import numpy as np

from synth.camera import Camera
from tracker.ground import GroundPlane
from _synthetic_run import make_camera


def _pixels():
    # rows below the horizon of the test camera, across the image
    u, v = np.meshgrid(np.linspace(0, 319, 7), np.linspace(150, 239, 5))
    return np.stack([u.ravel(), v.ravel()], axis=1)


def test_point_matches_the_camera_ray_intersection():
    cam = make_camera(320, 240)
    uv = _pixels()
    np.testing.assert_allclose(GroundPlane(cam).point(uv), cam.ground_point(uv)[:, :2], atol=1e-9)


def test_point_is_nan_above_the_horizon():
    cam = make_camera(320, 240)
    g = GroundPlane(cam).point(np.array([[160.0, 0.0]]))
    assert np.all(np.isnan(g)) and np.all(np.isnan(cam.ground_point(np.array([[160.0, 0.0]]))))


def test_jacobian_matches_central_differences():
    cam = make_camera(320, 240)
    uv = _pixels()
    J = GroundPlane(cam).jacobian(uv)
    h = 1e-3
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        # ∂g/∂u_j ≈ (g(uv + h e_j) − g(uv − h e_j)) / 2h
        num = (cam.ground_point(uv + e)[:, :2] - cam.ground_point(uv - e)[:, :2]) / (2 * h)
        np.testing.assert_allclose(J[:, :, j], num, rtol=1e-5, atol=1e-9)


def test_project_and_depth_invert_point():
    cam = make_camera(320, 240)
    gp = GroundPlane(cam)
    xy = np.array([[0.0, 0.0], [10.0, -3.0], [-15.0, 4.0]])
    uv, z = gp.project(xy)
    uv_ref, z_ref = cam.project(np.column_stack([xy, np.zeros(3)]))
    np.testing.assert_allclose(uv, uv_ref, atol=1e-9)
    np.testing.assert_allclose(z, z_ref, atol=1e-9)
    np.testing.assert_allclose(gp.point(uv), xy, atol=1e-6)
    np.testing.assert_allclose(gp.depth(uv), z, atol=1e-6)


def test_distorted_camera_falls_back_on_the_camera():
    c = make_camera(320, 240)
    cam = Camera(K=c.K, R=c.R, t=c.t, width=c.width, height=c.height, dist=np.array([-0.1, 0.01, 0.0, 0.0, 0.0]))
    uv = _pixels()
    gp = GroundPlane(cam)
    assert gp.distorted
    np.testing.assert_allclose(gp.point(uv), cam.ground_point(uv)[:, :2], atol=1e-9)
    xy = gp.point(uv[:3])
    np.testing.assert_allclose(gp.project(xy)[0], uv[:3], atol=1e-6)
