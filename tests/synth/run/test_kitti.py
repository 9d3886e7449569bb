"""KITTI calibration (levelled rectified frame), truncation and occlusion levels, label rows."""
import math

import numpy as np
import pytest

from synth.camera import Camera
from synth.run import KittiCalib, label_rows, occlusion_level, rectifying_rotation, truncation_level


@pytest.mark.parametrize("position, target", [
    ([0.0, -20.0, 8.0], [0.0, 10.0, 0.0]),     # tilted down ~15°
    ([-20.0, -9.0, 7.0], [30.0, 0.0, 0.0]),    # passing's camera, 7.85°
    ([0.0, -20.0, 1.5], [0.0, 10.0, 1.5]),     # level: the rectified frame is the camera frame
])
def test_rectified_y_is_the_world_down_vertical_and_z_the_levelled_optical_axis(position, target):
    cam = Camera.look_at(position, target, 640, 480, hfov_deg=60.0)
    R0 = rectifying_rotation(cam.R)
    assert np.allclose(R0 @ R0.T, np.eye(3)) and np.linalg.det(R0) == pytest.approx(1.0)
    # X_rect = R0 R X_world: the world's down vertical is the rectified +Y
    np.testing.assert_allclose(R0 @ cam.R @ [0.0, 0.0, -1.0], [0.0, 1.0, 0.0], atol=1e-12)
    # the optical axis, levelled, is the rectified +Z
    forward = cam.R.T @ [0.0, 0.0, 1.0]
    level = np.array([forward[0], forward[1], 0.0]) / np.hypot(forward[0], forward[1])
    np.testing.assert_allclose(R0 @ cam.R @ level, [0.0, 0.0, 1.0], atol=1e-12)
    if position[2] == target[2]:
        np.testing.assert_allclose(R0, np.eye(3), atol=1e-12)


def test_a_camera_looking_straight_down_levels_the_images_up_direction():
    cam = Camera.look_at([0.0, 0.0, 10.0], [0.0, 0.0, 0.0], 64, 48, hfov_deg=60.0, up_world=(0.0, 1.0, 0.0))
    R0 = rectifying_rotation(cam.R)
    np.testing.assert_allclose(R0 @ cam.R @ [0.0, 0.0, -1.0], [0.0, 1.0, 0.0], atol=1e-12)
    assert np.allclose(R0 @ R0.T, np.eye(3))


def test_calib_projects_rectified_and_world_points_like_the_camera():
    cam = Camera.look_at([0.0, -20.0, 8.0], [0.0, 10.0, 0.0], 640, 480, hfov_deg=60.0)
    calib = KittiCalib.from_camera(cam)
    X = np.array([[1.0, 5.0, 0.0], [-3.0, 12.0, 1.4], [4.0, 30.0, 2.0]])
    uv, _ = cam.project(X)
    x_rect = (calib.R0_rect @ (cam.R @ X.T + cam.t[:, None])).T
    q = np.hstack([x_rect, np.ones((3, 1))]) @ calib.P2.T
    np.testing.assert_allclose(q[:, :2] / q[:, 2:], uv, atol=1e-9)
    text = calib.to_text()
    keys = [line.split(":")[0] for line in text.splitlines()]
    assert keys == ["P0", "P1", "P2", "P3", "R0_rect", "Tr_velo_to_cam", "Tr_imu_to_velo"]
    values = {line.split(":")[0]: np.array(line.split(":")[1].split(), float) for line in text.splitlines()}
    np.testing.assert_allclose(values["P2"].reshape(3, 4), calib.P2, rtol=1e-11)
    assert [len(values[k]) for k in keys] == [12, 12, 12, 12, 9, 12, 12]
    assert "-0.0" not in text


@pytest.mark.parametrize("fraction, level", [
    (1.0, 0), (0.9, 0),            # the ground truth's "normal": fully visible
    (0.89, 1), (0.5, 1),           # partly occluded
    (0.49, 2), (0.01, 2), (0.0, 2)  # largely occluded, totally hidden included (never 3 "unknown")
])
def test_occlusion_levels(fraction, level):
    assert occlusion_level(fraction) == level


@pytest.mark.parametrize("xs, level", [
    ((10.0, 50.0), 0),              # inside the 100 px wide image
    ((-0.5, 99.5), 0),              # touching its edges exactly
    ((-10.0, 50.0), 1),             # 10 of 60 px outside
    ((-40.0, 20.0), 2),             # 40 of 60 px outside
])
def test_truncation_levels(xs, level):
    uv = [[xs[0], 20.0], [xs[1], 20.0], [xs[0], 30.0], [xs[1], 30.0]] * 4
    assert truncation_level(uv, 100, 80) == level


def test_a_vertex_behind_the_camera_is_largely_truncated():
    uv = [[10.0, 10.0]] * 15 + [[None, None]]
    assert truncation_level(uv, 100, 80) == 2


def test_label_row_by_hand():
    cam = Camera.look_at([0.0, -20.0, 8.0], [0.0, 10.0, 0.0], 640, 480, hfov_deg=60.0)
    calib = KittiCalib.from_camera(cam)
    shape = {"length": 4.7, "width": 1.8, "clearance": 0.2, "roof_height": 1.25}
    v = {"id": 7, "type": "sedan", "shape": shape, "pose": {"x": 1.0, "y": 5.0, "yaw": math.pi / 2},
         "bbox_amodal": [99.5, 49.5, 199.5, 99.5], "occlusion": "partial", "visible_fraction": 0.4,
         "vertices_image": [[150.0, 70.0]] * 16}
    (row,) = label_rows({"frame": 3, "vehicles": [v]}, cam, calib)
    cols = row.split()
    assert len(cols) == 17
    assert cols[:5] == ["3", "7", "Car", "0", "2"]  # frame, id, type, inside the image, largely occluded
    assert [float(c) for c in cols[6:10]] == [100.0, 50.0, 199.0, 99.0]  # first and last pixel centres
    assert [float(c) for c in cols[10:13]] == [1.45, 1.8, 4.7]  # h (ground to roof), w, l
    # the camera looks along world +y, so rectified Z = world +y, X = world +x, Y = world down:
    # the bottom centre (1, 5, 0) is 1 m right, 8 m below, 25 m ahead of the camera
    np.testing.assert_allclose([float(c) for c in cols[13:16]], [1.0, 8.0, 25.0], atol=1e-4)
    # heading along world +y = rectified +Z: (cos ry, 0, −sin ry) = (0, 0, 1) ⇒ ry = −π/2
    assert float(cols[16]) == pytest.approx(-math.pi / 2, abs=1e-6)
    # alpha = ry − atan2(x, z)
    assert float(cols[5]) == pytest.approx(-math.pi / 2 - math.atan2(1.0, 25.0), abs=1e-6)


@pytest.mark.parametrize("yaw, ry", [
    (0.0, 0.0),  # heading world +x = rectified +x: ry = 0
    (np.pi / 2, -np.pi / 2),  # heading world +y = rectified +z (away): ry = −π/2
    (np.pi, np.pi),  # heading −x
])
def test_angles_and_occlusion_levels_on_a_level_camera(yaw, ry):
    from synth.run.kitti import KITTI_TYPES

    # level camera at 1.5 m looking along world +y: rectified x = world x, y = −(z − 1.5), z = world y
    cam = Camera.look_at([0.0, 0.0, 1.5], [0.0, 10.0, 1.5], 640, 480, hfov_deg=60.0)
    calib = KittiCalib.from_camera(cam)
    shape = {"length": 4.1, "width": 1.75, "clearance": 0.18, "roof_height": 1.3}
    rows = [{"id": 2, "type": "minivan", "shape": shape, "pose": {"x": 2.0, "y": 10.0, "yaw": yaw},
             "bbox_amodal": [10.5, 20.5, 30.5, 40.5], "occlusion": occlusion, "visible_fraction": fraction,
             "vertices_image": [[100.0, 100.0]] * 16}
            for occlusion, fraction in [("normal", 1.0), ("partial", 0.5), ("partial", 0.49), ("total", 0.0)]]
    cols = [r.split() for r in label_rows({"frame": 0, "vehicles": rows}, cam, calib)]
    assert [c[4] for c in cols] == ["0", "1", "2", "2"]  # KITTI never gets 3 (unknown) from us
    assert cols[0][:4] == ["0", "2", KITTI_TYPES["minivan"], "0"] and KITTI_TYPES["minivan"] == "Van"
    got_ry = float(cols[0][16])
    assert abs((got_ry - ry + np.pi) % (2 * np.pi) - np.pi) < 1e-4
    # alpha = ry − atan2(x, z) of the location (2, 1.5, 10), wrapped to [−π, π)
    alpha = (ry - np.arctan2(2.0, 10.0) + np.pi) % (2 * np.pi) - np.pi
    assert abs((float(cols[0][5]) - alpha + np.pi) % (2 * np.pi) - np.pi) < 1e-4
    np.testing.assert_allclose([float(c) for c in cols[0][13:16]], [2.0, 1.5, 10.0], atol=1e-3)
    assert [float(c) for c in cols[0][10:13]] == [1.48, 1.75, 4.1]
    assert [float(c) for c in cols[0][6:10]] == [11.0, 21.0, 30.0, 40.0]


@pytest.mark.parametrize("xs, ys, level", [
    # τ = 1 − |B ∩ I| / |B| on a 100 × 80 image, I = [−½, 99.5] × [−½, 79.5]
    ((-0.75, 59.25), (20, 30), 1),      # ¼ px past the left edge: truncated
    ((40.5, 100.0), (20, 30), 1),       # ½ px past the right edge
    ((10, 50), (-0.5, 79.5), 0),        # touching the top and bottom edges exactly
    ((10, 50), (-0.75, 30), 1),         # ¼ px past the top
    ((10, 50), (20, 80.0), 1),          # ½ px past the bottom
    ((1, 2), (-4, 50), 1),              # each axis by its own extent (a narrow box cut at the top)
    ((-30, -20), (-30, -20), 2),        # wholly outside on both axes: nothing inside, τ = 1
    ((-1.25, 0.25), (20, 30), 2),       # ¾ of 1.5 px inside: τ = ½ exactly is "largely"
    ((-0.9, -0.1), (20, 30), 2),        # a sub-pixel span, half outside
    ((-0.3, 0.5), (-12.5, 17.5), 1),    # a sub-pixel span wholly inside; 60 % of y inside: τ = 0.4
    ((10, 10), (-10, 30), 1),           # a degenerate x span counts as inside: τ = 0.25
    ((10, 10), (-30.5, 19.5), 2),       # … and y 40 % inside: τ = 0.6
])
def test_truncation_level_by_hand(xs, ys, level):
    uv = [[x, y] for x in xs for y in ys] * 4
    assert truncation_level(uv, 100, 80) == level


def test_a_camera_looking_straight_down_has_this_rectified_frame():
    # y_r = world down = camera z; z_r = the image's up direction (−y_c); x_r = y_r × z_r
    cam = Camera.look_at([0.0, 0.0, 10.0], [0.0, 0.0, 0.0], 64, 48, hfov_deg=60.0, up_world=(0.0, 1.0, 0.0))
    np.testing.assert_allclose(rectifying_rotation(cam.R), [[1, 0, 0], [0, 0, 1], [0, -1, 0]], atol=1e-12)


def test_a_rolled_camera_is_rectified_to_its_levelled_optical_axis():
    # roll (an up vector off the vertical): the rectified Z is still the levelled optical axis
    cam = Camera.look_at([0.0, -20.0, 8.0], [0.0, 10.0, 0.0], 640, 480, hfov_deg=60.0, up_world=(0.4, 0.0, 1.0))
    R0 = rectifying_rotation(cam.R)
    forward = cam.R.T @ [0.0, 0.0, 1.0]
    level = np.array([forward[0], forward[1], 0.0]) / np.hypot(forward[0], forward[1])
    np.testing.assert_allclose(R0 @ cam.R @ level, [0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(R0 @ cam.R @ [0.0, 0.0, -1.0], [0.0, 1.0, 0.0], atol=1e-12)


def _calib(**change):
    kw = dict(P2=np.hstack([np.eye(3), np.zeros((3, 1))]), R0_rect=np.eye(3),
              Tr_velo_to_cam=np.hstack([np.eye(3), np.zeros((3, 1))]), Tr_imu_to_velo=np.hstack([np.eye(3), np.zeros((3, 1))]))
    return KittiCalib(**{**kw, **change})


@pytest.mark.parametrize("change, field", [
    (dict(P2=np.eye(3)), "P2"),                                        # a shape, finite values
    (dict(Tr_velo_to_cam=np.full((3, 4), np.nan)), "Tr_velo_to_cam"),  # the shape, not finite
    (dict(R0_rect=np.diag([1.0, 1.0, 1.2])), "R0_rect"),               # det > 0, not orthonormal
    (dict(R0_rect=np.eye(3) + 5e-9 * np.eye(3)[[1, 0, 2]] * [[1], [0], [0]]), "R0_rect"),  # R Rᵀ off by 5e-9 > 1e-9
    (dict(R0_rect=np.diag([1.0, 1.0, -1.0])), "R0_rect"),              # a reflection
])
def test_a_bad_calibration_names_its_field(change, field):
    with pytest.raises(ValueError, match=f"KITTI calib '{field}'"):
        _calib(**change)


def test_a_calibration_is_read_only_and_accepts_a_rotation_with_round_off():
    import cv2
    R = cv2.Rodrigues(np.array([0.4, 0.4, 0.4]))[0]
    assert np.linalg.det(R) < 1.0  # a rotation whose computed determinant is below 1
    calib = _calib(R0_rect=R)
    for m in (calib.P2, calib.R0_rect, calib.Tr_velo_to_cam, calib.Tr_imu_to_velo):
        assert not m.flags.writeable and m.dtype == np.float64
