"""Lens distortion applied to rendered buffers."""
import numpy as np

from synth.camera import Camera
from synth.lens import render_camera_for


def test_remap_puts_points_where_the_distorted_projection_says():
    cam = Camera.look_at([0, -20, 8], [0, 10, 0], 160, 120, hfov_deg=70.0, dist=[-0.3, 0.1, 0.0, 0.0, 0.0])
    rcam, remap = render_camera_for(cam)
    assert remap is not None and rcam.width > cam.width
    P = np.random.default_rng(3).uniform([-6, 0, 0], [6, 30, 2], (40, 3))
    uv_r, _ = rcam.project(P, distort=False)
    uv, _ = cam.project(P)
    keep = (uv[:, 0] > 2) & (uv[:, 0] < 157) & (uv[:, 1] > 2) & (uv[:, 1] < 117)
    # Label buffer: mark the pinhole pixel of each point, remap, find it at the distorted pixel (±1 px, nearest)
    for (ur, vr), (u, v) in zip(uv_r[keep], uv[keep]):
        buf = np.zeros((rcam.height, rcam.width), np.uint16)
        buf[int(round(vr)) - 1:int(round(vr)) + 2, int(round(ur)) - 1:int(round(ur)) + 2] = 7
        out = remap.labels(buf)
        ys, xs = np.nonzero(out == 7)
        assert abs(xs.mean() - u) < 1.0 and abs(ys.mean() - v) < 1.0
        assert set(np.unique(out)) <= {0, 7}  # labels are never blended


def test_no_distortion_no_remap():
    cam = Camera.look_at([0, -20, 8], [0, 10, 0], 64, 48, hfov_deg=60.0)
    rcam, remap = render_camera_for(cam)
    assert remap is None and rcam is cam


def test_remap_is_right_near_the_corners():
    # Near the corners the lens moves points by ~20 px (at the centre by under one): a
    # remap with the distortion's sign or direction wrong lands them far from the pixel.
    cam = Camera.look_at([0, -20, 8], [0, 10, 0], 160, 120, hfov_deg=70.0, dist=[-0.3, 0.1, 0.0, 0.0, 0.0])
    rcam, remap = render_camera_for(cam)
    corners_uv = np.array([[u, v] for u in (4.0, 9.0, 150.0, 155.0) for v in (4.0, 10.0, 109.0, 115.0)])
    # world points whose distorted images are those output pixels (10 m in front of the camera)
    P = cam.back_project(corners_uv, np.full(len(corners_uv), 10.0))
    uv, _ = cam.project(P)
    np.testing.assert_allclose(uv, corners_uv, atol=1e-6)
    uv_r, _ = rcam.project(P, distort=False)
    shift = np.linalg.norm(uv_r - np.array(remap.margin_px) - uv, axis=1)
    assert shift.min() > 8.0  # the lens really moves these points
    for (ur, vr), (u, v) in zip(uv_r, uv):
        buf = np.zeros((rcam.height, rcam.width), np.uint16)
        buf[int(round(vr)) - 1:int(round(vr)) + 2, int(round(ur)) - 1:int(round(ur)) + 2] = 7
        ys, xs = np.nonzero(remap.labels(buf) == 7)
        assert xs.size, f"the point at ({u:.0f}, {v:.0f}) vanished"
        assert abs(xs.mean() - u) < 1.0 and abs(ys.mean() - v) < 1.0
        # the colour path resamples at the same places
        img = np.zeros((rcam.height, rcam.width, 3), np.uint8)
        img[int(round(vr)) - 1:int(round(vr)) + 2, int(round(ur)) - 1:int(round(ur)) + 2] = 255
        ys, xs = np.nonzero(remap.color(img)[..., 0] > 127)
        assert abs(xs.mean() - u) < 1.0 and abs(ys.mean() - v) < 1.0
