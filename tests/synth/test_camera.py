"""The calibrated camera: analytic projection, OpenCV agreement, back-projection, JSON."""
import json
import warnings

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


# -- the contract, case by case (each case guards one check or one term) ------------
def _base(**change):
    return {**dict(K=np.diag([500.0, 500.0, 1.0]), R=np.eye(3), t=np.zeros(3), width=64, height=48), **change}


def _K(**entries):
    K = np.array([[500.0, 0.0, 31.5], [0.0, 500.0, 23.5], [0.0, 0.0, 1.0]])
    for name, value in entries.items():
        K[int(name[1]), int(name[2])] = value
    return K


@pytest.mark.parametrize("change", [
    dict(K=_K(k20=1e-6)), dict(K=_K(k21=1e-6)), dict(K=_K(k22=1.0 + 1e-6)), dict(K=_K(k10=1e-6)),  # not [0 0 1]/upper
    dict(K=_K(k00=0.0)), dict(K=_K(k11=0.0)), dict(K=_K(k11=-1.0)),  # a focal length not positive
    dict(R=np.diag([1.0, 1.0, 1.001])),  # not orthonormal
    dict(R=-np.eye(3)),  # orthonormal but a reflection (det −1)
    dict(width=65537), dict(height=65537), dict(height=0), dict(width=-3),
    dict(width=True), dict(width=64.0), dict(height="48"),
    dict(K=[[1, 2], [3, 4]]), dict(R="rotation"), dict(t=[0.0, 0.0, np.nan]), dict(dist=np.zeros(4)),
])
def test_every_invalid_camera_is_refused(change):
    with pytest.raises(CameraError):
        Camera(**_base(**change))


def test_limits_and_tiny_errors_are_accepted():
    # the largest side, numpy integers (stored as int), a round-off-sized K[2] and R
    cam = Camera(**_base(width=np.int64(65536), height=1, K=_K(k20=1e-13, k22=1.0 + 1e-13),
                         R=np.diag([1.0, 1.0, 1.0 + 1e-8])))
    assert (cam.width, cam.height) == (65536, 1) and type(cam.width) is int and type(cam.height) is int
    for name in ("K", "R", "t", "dist"):
        arr = getattr(cam, name)
        assert arr.dtype == np.float64 and not arr.flags.writeable
        with pytest.raises(ValueError):
            arr[0] = 1.0
    np.testing.assert_array_equal(cam.dist, np.zeros(5))


def test_camera_error_messages_name_the_field_and_value():
    with pytest.raises(CameraError, match=r"camera 'height': expected a whole number of pixels in \[1, 65536\], "
                                          r"found '70000'"):
        Camera(**_base(height=70000))
    with pytest.raises(CameraError, match="found 'a huge number'"):
        Camera(**_base(width=10 ** 40))
    with pytest.raises(CameraError, match=r"fx = 0, fy = 500"):
        Camera(**_base(K=_K(k00=0.0)))
    with pytest.raises(CameraError) as err:  # a long value is cut to 80 characters
        Camera(**_base(t="x" * 200))
    assert str(err.value) == "camera 't': expected numbers of shape (3,), found '" + "x" * 76 + "..."


def test_equality_needs_every_field():
    cam = Camera(**_base())
    assert cam == Camera(**_base())
    for change in (dict(width=65), dict(height=49), dict(K=_K()), dict(R=look_at_rotation([0, 0, 0], [0, 1, 0])),
                   dict(t=[0.0, 0.0, 1.0]), dict(dist=[0.0, 0.0, 0.0, 0.0, 1e-3])):
        assert cam != Camera(**_base(**change))
    assert cam != "camera" and (cam == "camera") is False


def test_look_at_needs_exactly_one_of_hfov_and_K_and_uses_up():
    with pytest.raises(CameraError, match="exactly one"):
        Camera.look_at([0, -10, 2], [0, 0, 0], 64, 48)
    with pytest.raises(CameraError, match="exactly one"):
        Camera.look_at([0, -10, 2], [0, 0, 0], 64, 48, hfov_deg=60, K=np.eye(3))
    with pytest.raises(CameraError, match="coincide"):
        Camera.look_at([1, 2, 3], [1, 2, 3], 64, 48, hfov_deg=60)
    # up = +x: the image's y axis points along −x
    cam = Camera.look_at([0, 0, 10], [0, 0, 0], 64, 48, hfov_deg=60, up_world=(1.0, 0.0, 0.0))
    np.testing.assert_allclose(cam.R[1], [-1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(cam.center_world, [0.0, 0.0, 10.0], atol=1e-12)
    assert not cam.has_distortion and cam.dist.shape == (5,)
    K = _K()
    assert np.array_equal(Camera.look_at([0, -10, 2], [0, 0, 0], 64, 48, K=K).K, K)


@pytest.mark.parametrize("hfov", [0.0, -5.0, 180.0, 200.0])
def test_field_of_view_outside_0_180_is_refused(hfov):
    with pytest.raises(CameraError, match="hfov"):
        intrinsics_from_fov(64, 48, hfov)


def test_fov_intrinsics_every_entry():
    # f = (W/2) / tan(hfov/2) = 32 / tan(30°);  c = ((W−1)/2, (H−1)/2)
    f = 32.0 / np.tan(np.radians(30.0))
    np.testing.assert_allclose(intrinsics_from_fov(64, 48, 60.0), [[f, 0, 31.5], [0, f, 23.5], [0, 0, 1]], rtol=1e-15)


def test_skew_and_principal_point_enter_projection_and_its_inverse():
    # u = fx x + s y + cx, v = fy y + cy; with a lens, undistortion inverts it to 1e-12
    K = np.array([[400.0, 7.0, 300.0], [0.0, 450.0, 200.0], [0.0, 0.0, 1.0]])
    for dist in ([0.0] * 5, [-0.2, 0.05, 0.002, -0.001, 0.01]):
        cam = Camera(K=K, R=np.eye(3), t=np.zeros(3), width=640, height=480, dist=dist)
        X = np.array([[0.3, -0.2, 2.0], [-0.5, 0.4, 1.0], [0.1, 0.1, 4.0]])
        uv, z = cam.project(X)
        xy = X[:, :2] / X[:, 2:]
        if dist[0]:
            xy = cam.distort_normalized(xy)
        np.testing.assert_allclose(uv, np.stack([400 * xy[:, 0] + 7 * xy[:, 1] + 300, 450 * xy[:, 1] + 200], 1),
                                   rtol=1e-14)
        np.testing.assert_allclose(cam.undistort_pixels(uv), X[:, :2] / X[:, 2:], atol=1e-12)
        np.testing.assert_allclose(cam.back_project(uv, z), X, atol=1e-11)
        o, d = cam.pixel_rays_world(uv)
        np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.0, rtol=1e-14)
        np.testing.assert_allclose(np.cross(d, X - o), 0.0, atol=1e-11)
    # undistorted: unprojected with the same K (no iteration), empty input too
    cam = Camera(K=K, R=np.eye(3), t=np.zeros(3), width=640, height=480)
    assert cam.undistort_pixels(np.zeros((0, 2))).shape == (0, 2)
    assert Camera(K=K, R=np.eye(3), t=np.zeros(3), width=640, height=480,
                  dist=[0.1, 0, 0, 0, 0]).undistort_pixels(np.zeros((0, 2))).shape == (0, 2)


def test_distortion_terms_each_match_opencv():
    # each coefficient alone, at points far from the centre (where every term counts)
    P = np.array([[2.0, 1.5, 3.0], [-1.8, 1.0, 2.5], [1.0, -2.0, 3.0], [0.2, 0.1, 5.0]])
    K = np.array([[300.0, 0.0, 320.0], [0.0, 310.0, 240.0], [0.0, 0.0, 1.0]])
    for k in range(5):
        dist = np.zeros(5)
        dist[k] = (-0.1, 0.02, 0.01, -0.02, 0.005)[k]
        cam = Camera(K=K, R=np.eye(3), t=np.array([0.1, -0.2, 0.3]), width=640, height=480, dist=dist)
        uv, _ = cam.project(P)
        uv_cv, _ = cv2.projectPoints(P, np.zeros(3), cam.t, K, dist)
        np.testing.assert_allclose(uv, uv_cv[:, 0], atol=1e-9)
        np.testing.assert_allclose(cam.project(P, distort=False)[0],
                                   cv2.projectPoints(P, np.zeros(3), cam.t, K, np.zeros(5))[0][:, 0], atol=1e-9)
        assert cam.has_distortion


def test_a_point_in_the_camera_plane_has_no_pixel():
    cam = Camera(**_base())
    uv, z = cam.project(np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 1e-10], [1.0, 1.0, 1e-3]]))
    assert np.isnan(uv[:2]).all() and np.isfinite(uv[2]).all()
    np.testing.assert_allclose(cam.world_to_camera(np.array([1, 2, 3])), [1.0, 2.0, 3.0])


def test_ground_point_on_a_raised_plane_and_only_in_front():
    cam = _camera()
    P = np.array([[1.0, 5.0, 1.5], [-3.0, 12.0, 1.5]])
    np.testing.assert_allclose(cam.ground_point(cam.project(P)[0], ground_z_m=1.5), P, atol=1e-9)
    # a plane above the camera (z = 9 m) is met only behind it, by the downward rays
    assert np.isnan(cam.ground_point(cam.project(P)[0], ground_z_m=9.0)).all()


def test_json_dict_has_exactly_the_documented_fields():
    cam = _camera((-0.1, 0.01, 0.0, 0.0, 0.0))
    d = cam.to_json_dict()
    assert set(d) == {"width", "height", "K", "dist", "R", "t"}
    assert d["width"] == 640 and d["height"] == 480 and d["dist"] == [-0.1, 0.01, 0.0, 0.0, 0.0]
    assert d["K"] == cam.K.tolist() and d["R"] == cam.R.tolist() and d["t"] == cam.t.tolist()
    d30 = cam.to_json_dict(fps=30)
    assert d30["fps"] == 30.0 and type(d30["fps"]) is float
    assert cam.to_json_dict(fps=0)["fps"] == 0.0  # 0 is a value, not "no fps"
    back = Camera.from_json_dict(d)
    assert back == cam
    del d["dist"]  # optional: no distortion
    assert not Camera.from_json_dict(d).has_distortion


def test_json_dict_errors_name_the_source_and_every_missing_field():
    with pytest.raises(CameraError, match=r"^c.json: expected a JSON object, found list$"):
        Camera.from_json_dict([1, 2], source="c.json")
    with pytest.raises(CameraError, match=r"^c.json: missing field\(s\) width, K, t$"):
        Camera.from_json_dict({"height": 4, "R": []}, source="c.json")
    with pytest.raises(CameraError, match=r"^camera.json: missing field"):
        Camera.from_json_dict({})
    d = _camera().to_json_dict()
    d["width"] = 0
    with pytest.raises(CameraError, match=r"^c.json: camera 'width'"):
        Camera.from_json_dict(d, source="c.json")


@pytest.mark.parametrize("content, message", [
    (b"\xff{}", "not UTF-8 text (undecodable byte at offset 0)"),
    (b'{"a": NaN}', "not valid JSON (NaN is not JSON (write a finite number))"),
    (b'{"a": Infinity}', "not valid JSON (Infinity is not JSON"),
    (b"[" * 100000 + b"]" * 100000, "not valid JSON here (nested too deeply)"),
    (b'{"a": 1', "not valid JSON (Expecting ',' delimiter at line 1, column 8)"),
])
def test_json_file_errors_say_what_is_wrong(tmp_path, content, message):
    from synth.camera import read_json_file
    path = tmp_path / "x.json"
    path.write_bytes(content)
    with pytest.raises(CameraError) as err:
        read_json_file(path, "camera.json", CameraError)
    assert str(err.value).startswith(f"{path}: {message}")


def test_json_file_size_limit_is_inclusive(tmp_path):
    from synth.camera import read_json_file
    path = tmp_path / "x.json"
    path.write_bytes(b"[1, 2]   ")  # 9 bytes
    assert read_json_file(path, "camera.json", CameraError, max_bytes=9) == [1, 2]
    with pytest.raises(CameraError, match=r"larger than 8 bytes \(expected a small camera.json file\)"):
        read_json_file(path, "camera.json", CameraError, max_bytes=8)
    with pytest.raises(CameraError, match=r"a directory \(expected the run.json file\)"):
        read_json_file(tmp_path, "run.json", CameraError)


def test_a_pixel_where_the_lens_jacobian_is_singular_is_nan_and_the_others_exact():
    # 4e32 px out: a 1e-7 step no longer moves the point, so its Jacobian is exactly
    # singular (np.linalg.solve refuses the batch); that pixel is NaN, the rest still exact
    K = np.array([[400.0, 0.0, 320.0], [0.0, 400.0, 240.0], [0.0, 0.0, 1.0]])
    cam = Camera(K=K, R=np.eye(3), t=np.zeros(3), width=640, height=480, dist=[-0.2, 0.05, 0.002, -0.001, 0.01])
    X = np.array([[0.3, -0.2, 2.0], [-0.5, 0.4, 1.0], [0.1, 0.1, 4.0]])
    uv = np.vstack([cam.project(X)[0], [[4e32, 240.0]]])
    with np.errstate(over="ignore", invalid="ignore"):
        xy = cam.undistort_pixels(uv)
    np.testing.assert_allclose(xy[:3], X[:, :2] / X[:, 2:], atol=1e-12)
    assert np.isnan(xy[3]).all()


def test_pixels_of_any_batch_shape():
    cam = _camera((-0.1, 0.01, 0.0, 0.0, 0.0))
    P = np.random.default_rng(1).uniform([-8, 0, 0], [8, 40, 3], (2, 3, 3))
    uv, z = cam.project(P)
    assert uv.shape == (2, 3, 2) and z.shape == (2, 3)
    np.testing.assert_allclose(cam.back_project(uv, z), P, atol=1e-8)
    o, d = cam.pixel_rays_world(uv)
    assert d.shape == (2, 3, 3)
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.0)
    # one pixel, shape (2,)
    np.testing.assert_allclose(cam.back_project(uv[1, 2], z[1, 2]), P[1, 2], atol=1e-8)
    o, d1 = cam.pixel_rays_world(uv[0, 1])
    np.testing.assert_allclose(d1, d[0, 1], atol=1e-12)
    ground = P[0] * [1, 1, 0]
    np.testing.assert_allclose(cam.ground_point(cam.project(ground[0])[0]), ground[0], atol=1e-8)


def test_ground_point_needs_the_plane_strictly_in_front():
    cam = Camera.look_at([0.0, 0.0, 10.0], [0.0, 0.0, 0.0], 65, 49, hfov_deg=60.0, up_world=(0.0, 1.0, 0.0))
    centre = np.array([32.0, 24.0])
    # a plane 0.5 m below the camera: the central ray meets it at λ = 0.5 m
    np.testing.assert_allclose(cam.ground_point(centre, ground_z_m=9.5), [0.0, 0.0, 9.5], atol=1e-12)
    # the plane through the camera centre (λ = 0): no point
    assert np.isnan(cam.ground_point(centre, ground_z_m=10.0)).all()


def test_messages_show_values_whole_up_to_80_characters():
    with pytest.raises(CameraError) as err:
        Camera(**_base(t="ab"))
    assert str(err.value) == "camera 't': expected numbers of shape (3,), found 'ab'"
    with pytest.raises(CameraError) as err:  # repr of 80 characters: shown whole
        Camera(**_base(t="x" * 78))
    assert str(err.value).endswith("found '" + "x" * 78 + "'")
    with pytest.raises(CameraError) as err:  # an int whose repr Python refuses (> 4300 digits)
        Camera(**_base(K=10 ** 5000))
    assert str(err.value).endswith("found <a huge number>")


def test_load_errors_name_the_camera_file(tmp_path):
    with pytest.raises(CameraError, match=r"a directory \(expected the camera.json file\)"):
        Camera.load(tmp_path)
    (tmp_path / "f").write_text("{}")
    with pytest.raises(CameraError, match=r"f/camera.json: cannot be read \(Not a directory\)$"):
        Camera.load(tmp_path / "f" / "camera.json")


@pytest.mark.parametrize("hfov", [0.5, 179.5])
def test_any_field_of_view_inside_0_180_is_accepted(hfov):
    K = intrinsics_from_fov(64, 48, hfov)
    assert K[0, 0] == pytest.approx(32.0 / np.tan(np.radians(hfov) / 2.0))


def test_a_rotation_with_huge_entries_is_a_camera_error_without_a_numpy_warning():
    # found by the reader fuzzer: R Rᵀ overflowed before the check said what was wrong
    K = np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(CameraError, match="'R'"):
            Camera(K=K, R=np.full((3, 3), 1e200), t=np.zeros(3), width=640, height=480)
