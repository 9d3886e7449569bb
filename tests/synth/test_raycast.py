"""Segment–triangle occlusion."""
import numpy as np

from synth.raycast import segment_pair_hits, segments_blocked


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


def test_end_tolerance_is_a_distance_not_s_equal_1():
    # A target on (or a hair behind) its own face meets the face just before s = 1 in
    # floating point: hits within end_tolerance_m (1e-4 m) of the end do not count, hits
    # farther before the end do.  The segments are 5 m long, oblique to the triangle.
    tri = np.array([[[-2.0, -2.0, 5.0], [2.0, -2.0, 5.0], [0.0, 2.0, 5.0]]])
    origin = np.array([0.7, -0.4, 0.0])
    for beyond, blocked in [(0.0, False), (3e-5, False), (8e-5, False), (5e-4, True), (2e-3, True)]:
        end = np.array([0.2, 0.3, 5.0]) + beyond * (np.array([0.2, 0.3, 5.0]) - origin) / 5.0
        s = 5.0 / (end[2] - origin[2])  # where the segment meets the plane z = 5
        assert (s < 1.0) == (beyond > 0)
        assert segments_blocked(origin, end[None], tri)[0] == blocked, beyond
        assert segment_pair_hits(origin, end[None], tri)[0] == blocked, beyond
    # the tolerance is the argument's, in metres
    end = np.array([[0.2, 0.3, 5.01]])
    assert segments_blocked(origin, end, tri, end_tolerance_m=1e-3)[0]
    assert not segments_blocked(origin, end, tri, end_tolerance_m=0.02)[0]
    assert not segment_pair_hits(origin, end, tri, end_tolerance_m=0.02)[0]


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


def test_the_prefilter_needs_both_image_inputs_and_answers_bool():
    tri = np.array([[[-1.0, -1.0, 5.0], [1.0, -1.0, 5.0], [0.0, 1.0, 5.0]]])
    targets = np.array([[0.0, 0.0, 10.0], [3.0, 0.0, 10.0]])
    uv = np.array([[100.0, 100.0], [300.0, 100.0]])
    boxes = np.array([[90.0, 90.0, 110.0, 110.0]])
    full = segments_blocked(np.zeros(3), targets, tri)
    assert full.dtype == np.bool_ and full.tolist() == [True, False]
    # one image input alone is no prefilter: the exact test decides every pair
    np.testing.assert_array_equal(segments_blocked(np.zeros(3), targets, tri, targets_uv=uv), full)
    np.testing.assert_array_equal(segments_blocked(np.zeros(3), targets, tri, triangle_boxes_uv=boxes), full)
    both = segments_blocked(np.zeros(3), targets, tri, targets_uv=uv, triangle_boxes_uv=boxes)
    assert both.dtype == np.bool_ and both.tolist() == [True, False]
    # a box that misses the target's image point (beyond the pad) rules the pair out
    far = np.array([[103.0, 90.0, 110.0, 110.0]])
    assert not segments_blocked(np.zeros(3), targets, tri, targets_uv=uv, triangle_boxes_uv=far).any()
    assert segments_blocked(np.zeros(3), targets, tri, targets_uv=uv, triangle_boxes_uv=far, pad_px=3.5)[0]
    # u in the box, v not (and the converse)
    for b in ([[90.0, 103.0, 110.0, 110.0]], [[90.0, 90.0, 110.0, 97.0]], [[90.0, 90.0, 97.0, 110.0]]):
        assert not segments_blocked(np.zeros(3), targets, tri, targets_uv=uv, triangle_boxes_uv=np.array(b)).any()
    assert segments_blocked(np.zeros(3), np.zeros((0, 3)), tri).dtype == np.bool_
