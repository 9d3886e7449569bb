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
