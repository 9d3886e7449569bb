"""Segment–triangle occlusion."""
import numpy as np

from synth.raycast import segments_blocked


def test_hits_before_end_only():
    tri = np.array([[[-1.0, -1.0, 5.0], [1.0, -1.0, 5.0], [0.0, 1.0, 5.0]]])
    targets = np.array([
        [0.0, 0.0, 10.0],  # behind the triangle: blocked
        [0.0, 0.0, 4.0],  # in front of it: clear
        [0.0, 0.0, 5.0],  # on it (its own face): clear
        [3.0, 0.0, 10.0],  # passes beside it: clear
        [-1.0, -1.0, 10.0],  # through a corner ray (u = v = 0 edge case): blocked
    ])
    np.testing.assert_array_equal(segments_blocked(np.zeros(3), targets, tri), [True, False, False, False, True])


def test_empty_inputs():
    assert segments_blocked(np.zeros(3), np.zeros((0, 3)), np.zeros((1, 3, 3))).shape == (0,)
    assert not segments_blocked(np.zeros(3), np.ones((2, 3)), np.zeros((0, 3, 3))).any()


def test_image_prefilter_gives_the_same_answer():
    from synth.camera import Camera

    cam = Camera.look_at([0.0, -15.0, 6.0], [0.0, 5.0, 0.5], 320, 240, hfov_deg=60.0)
    rng = np.random.default_rng(5)
    centres = rng.uniform([-4, 0, 0], [4, 12, 2], (300, 1, 3))
    triangles = centres + rng.normal(0.0, 0.6, (300, 3, 3))
    targets = rng.uniform([-4, 0, 0], [4, 14, 2], (200, 3))
    uv_t, _ = cam.project(targets)
    uv_tri, _ = cam.project(triangles)
    boxes = np.concatenate([uv_tri.min(axis=1), uv_tri.max(axis=1)], axis=1)
    full = segments_blocked(cam.center_world, targets, triangles)
    fast = segments_blocked(cam.center_world, targets, triangles, targets_uv=uv_t, triangle_boxes_uv=boxes)
    assert 20 < full.sum() < 180  # a mix of blocked and clear
    np.testing.assert_array_equal(full, fast)
