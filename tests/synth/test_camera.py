"""The calibrated camera: analytic projection, OpenCV agreement, back-projection, JSON."""
import json

import cv2
import numpy as np
import pytest

from synth.camera import Camera, CameraError, intrinsics_from_fov, look_at_rotation


def _camera(dist=(0, 0, 0, 0, 0)):
    return Camera.look_at([0.0, -20.0, 8.0], [0.0, 10.0, 0.0], 640, 480, hfov_deg=60.0, dist=dist)


def test_known_point_projects_to_known_pixel():
    # Camera at the origin looking along world +y, level: a point 10 m ahead, 1 m right, 2 m up
    cam = Camera.look_at([0, 0, 0], [0, 10, 0], 640, 480, K=np.array([[500, 0, 319.5], [0, 500, 239.5], [0, 0, 1.0]]))
    uv, z = cam.project(np.array([[1.0, 10.0, 2.0]]))
    # u = f x/z + cx = 500·1/10 + 319.5;  v = f y/z + cy with camera y down = −2
    np.testing.assert_allclose(uv[0], [369.5, 139.5])
    assert z[0] == pytest.approx(10.0)
    np.testing.assert_allclose(cam.center_world, 0.0, atol=1e-12)


def test_fov_intrinsics():
    K = intrinsics_from_fov(640, 480, 90.0)
    assert K[0, 0] == pytest.approx(320.0) and K[0, 2] == pytest.approx(319.5) and K[1, 2] == pytest.approx(239.5)


@pytest.mark.parametrize("dist", [(0, 0, 0, 0, 0), (-0.25, 0.08, 0.001, -0.002, -0.01)])
def test_agrees_with_opencv_and_inverts(dist):
    cam = _camera(dist)
    P = np.random.default_rng(0).uniform([-8, 0, 0], [8, 40, 3], (200, 3))
    uv, depth = cam.project(P)
    rvec, _ = cv2.Rodrigues(cam.R)
    uv_cv, _ = cv2.projectPoints(P, rvec, cam.t, cam.K, cam.dist)
    np.testing.assert_allclose(uv, uv_cv[:, 0], atol=1e-9)
    np.testing.assert_allclose(cam.back_project(uv, depth), P, atol=1e-8)
    ground = P * [1, 1, 0]
    np.testing.assert_allclose(cam.ground_point(cam.project(ground)[0]), ground, atol=1e-8)


def test_behind_camera_is_nan_and_sky_misses_ground():
    cam = _camera()
    uv, z = cam.project(np.array([[0.0, -40.0, 0.0]]))
    assert z[0] < 0 and np.isnan(uv).all()
    assert np.isnan(cam.ground_point(np.array([[320.0, 0.0]]))).all()  # the top row looks above the horizon


def test_look_at_rotation_is_proper():
    R = look_at_rotation(np.array([1.0, 2.0, 9.0]), np.array([4.0, 30.0, 0.0]))
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    assert R[1] @ np.array([0, 0, 1.0]) < 0  # image y runs down


@pytest.mark.parametrize("change, message", [
    (dict(K=np.zeros((3, 3))), "'K'"),  # singular K
    (dict(K=np.diag([500.0, -500.0, 1.0])), "non-positive focal"),  # negative focal length
    (dict(R=np.diag([1.0, 1.0, -1.0])), "'R': expected a rotation"),  # a reflection
    (dict(t=[0.0, np.inf, 1.0]), "finite"),  # non-finite translation
    (dict(width=0), "'width'"),  # empty image
    (dict(dist=[0.1, 0.2]), "'dist': expected shape"),  # short distortion vector
])
def test_bad_cameras_are_named(change, message):
    base = dict(K=np.diag([500.0, 500.0, 1.0]), R=np.eye(3), t=np.zeros(3), width=64, height=48)
    with pytest.raises(CameraError, match=message):
        Camera(**{**base, **change})


def test_look_at_degenerate():
    with pytest.raises(CameraError, match="parallel"):
        Camera.look_at([0, 0, 10], [0, 0, 0], 64, 48, hfov_deg=60)


def test_json_round_trip_and_file_errors(tmp_path):
    cam = _camera((-0.1, 0.01, 0, 0, 0))
    path = tmp_path / "camera.json"
    path.write_text(json.dumps(cam.to_json_dict(fps=30)))
    back = Camera.load(path)
    np.testing.assert_array_equal(back.K, cam.K)
    np.testing.assert_array_equal(back.dist, cam.dist)
    data = cam.to_json_dict()
    del data["R"]
    path.write_text(json.dumps(data))
    with pytest.raises(CameraError, match=r"camera.json: missing field\(s\) R"):
        Camera.load(path)
    path.write_text("{not json")
    with pytest.raises(CameraError, match="not valid JSON"):
        Camera.load(path)
    with pytest.raises(CameraError, match="file not found"):
        Camera.load(tmp_path / "nope.json")
    data = cam.to_json_dict()
    data["K"] = [[0, 0, 0], [0, 0, 0], [0, 0, 1]]
    path.write_text(json.dumps(data))
    with pytest.raises(CameraError, match=str(path)):
        Camera.load(path)


def test_equality_compares_the_arrays():
    a, b = _camera(), _camera()
    assert a == b and a != _camera((0.1, 0, 0, 0, 0))
