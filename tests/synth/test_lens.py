"""Lens distortion applied to rendered buffers."""
import numpy as np
import pytest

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


@pytest.mark.parametrize("dist, skew", [
    ([-0.3, 0.1, 0.0, 0.0, 0.0], 0.0),  # barrel: the pinhole image must be larger than the output
    ([0.25, 0.0, 0.0, 0.0, 0.0], 0.0),  # pincushion: it is smaller (the margin stays ≥ 2 px)
    ([-0.1, 0.0, 0.004, -0.003, 0.0], 3.0),  # tangential terms and a skewed K
    ([-0.3, 0.1, 0.0, 0.0, 0.0], "up-left"),  # principal point off the centre: one side needs more margin
    ([-0.3, 0.1, 0.0, 0.0, 0.0], "down-right"),
])
def test_remap_samples_inside_its_render_and_matches_the_projection(dist, skew):
    cx, cy = {"up-left": (45.0, 35.0), "down-right": (115.0, 85.0)}.get(skew, (79.5, 59.5))
    K = np.array([[140.0, 0.0 if isinstance(skew, str) else skew, cx], [0.0, 138.0, cy], [0.0, 0.0, 1.0]])
    cam = Camera.look_at([0, -20, 8], [0, 10, 0], 160, 120, K=K, dist=dist)
    rcam, remap = render_camera_for(cam)
    mx, my = remap.margin_px
    assert mx >= 2 and my >= 2
    assert (rcam.width, rcam.height) == (160 + 2 * mx, 120 + 2 * my)
    np.testing.assert_allclose(rcam.K[:2, 2], K[:2, 2] + [mx, my])
    # every output pixel samples inside the rendered canvas, where the pinhole camera
    # sees what the distorted camera sees at that pixel
    assert remap._map_x.min() >= 0 and remap._map_x.max() <= rcam.width - 1
    assert remap._map_y.min() >= 0 and remap._map_y.max() <= rcam.height - 1
    v, u = np.mgrid[0:120:7, 0:160:9].astype(np.float64)
    uv = np.stack([u.ravel(), v.ravel()], axis=1)
    P = cam.back_project(uv, np.full(len(uv), 10.0))
    uv_r, _ = rcam.project(P, distort=False)
    np.testing.assert_allclose(remap._map_x[v.ravel().astype(int), u.ravel().astype(int)], uv_r[:, 0], atol=1e-3)
    np.testing.assert_allclose(remap._map_y[v.ravel().astype(int), u.ravel().astype(int)], uv_r[:, 1], atol=1e-3)
    # colour is resampled bilinearly: a linear ramp stays a ramp (nearest would step)
    ramp = np.tile(np.arange(rcam.width, dtype=np.float64) * 250 / rcam.width, (rcam.height, 1))
    out = remap.color(np.repeat(ramp[..., None], 3, axis=2).astype(np.uint8))[..., 0].astype(np.float64)
    assert np.abs(out - remap._map_x * 250 / rcam.width).max() < 1.5
    # labels are remapped by nearest neighbour, booleans kept boolean
    mask = np.zeros((rcam.height, rcam.width), bool)
    mask[:, : rcam.width // 2] = True
    back = remap.labels(mask)
    assert back.dtype == np.bool_ and back.shape == (120, 160)
    np.testing.assert_array_equal(back, np.rint(remap._map_x) < rcam.width // 2)


def test_too_strong_a_distortion_is_refused():
    cam = Camera.look_at([0, -20, 8], [0, 10, 0], 160, 120, hfov_deg=100.0, dist=[-0.5, 0.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="camera .dist.: the distortion is too strong"):
        render_camera_for(cam)
