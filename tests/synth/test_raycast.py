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


def test_edges_seams_small_triangles_and_parallel_segments():
    # two triangles sharing an edge (a quad split along its diagonal), at z = 5
    quad = np.array([[[-1.0, -1.0, 5.0], [1.0, -1.0, 5.0], [1.0, 1.0, 5.0]],
                     [[-1.0, -1.0, 5.0], [1.0, 1.0, 5.0], [-1.0, 1.0, 5.0]]])
    o = np.zeros(3)
    # through the seam (the shared diagonal), an edge, a corner: blocked, nothing leaks
    for end in ([0.5, 0.5, 10.0], [2.0, 0.0, 10.0], [-2.0, 0.0, 10.0], [2.0, 2.0, 10.0], [0.0, -2.0, 10.0]):
        assert segments_blocked(o, np.array([end]), quad)[0], end
    for k in range(2):  # each triangle alone, rays through its corners and edges (u = 0, v = 0, u + v = 1)
        for corner in quad[k]:
            assert segment_pair_hits(o, (2 * corner)[None], quad[k][None])[0]
        for a, b in ((0, 1), (1, 2), (2, 0)):
            mid = (quad[k][a] + quad[k][b]) / 2
            assert segment_pair_hits(o, (2 * mid)[None], quad[k][None])[0]
    # a small triangle (1 cm) on a short segment: det is tiny, the hit still counts
    tiny = np.array([[[0.0, 0.0, 0.3], [0.01, 0.0, 0.3], [0.0, 0.01, 0.3]]])
    assert segment_pair_hits(o, np.array([[0.002, 0.002, 0.6]]), tiny)[0]
    # a segment in the triangle's plane or parallel to it: no hit (and no arithmetic error)
    flat = np.array([[[0.0, 0.0, 0.0], [4.0, 0.0, 0.0], [0.0, 4.0, 0.0]]])
    ends = np.array([[1.0, 1.0, 0.0], [3.0, 0.5, 0.0]])
    np.testing.assert_array_equal(segment_pair_hits(np.array([-1.0, 1.0, 0.0]), ends, flat.repeat(2, 0)), [False, False])
    mixed = segment_pair_hits(np.array([0.5, 0.5, -1.0]), np.array([[0.5, 0.5, 1.0], [2.5, 0.5, -1.0]]), flat.repeat(2, 0))
    np.testing.assert_array_equal(mixed, [True, False])


def test_end_tolerance_holds_per_segment_in_a_batch_and_on_short_segments():
    tri = np.array([[[-2.0, -2.0, 5.0], [2.0, -2.0, 5.0], [0.0, 2.0, 5.0]]])
    o = np.zeros(3)
    # one long segment and a batch mate: the tolerance uses each segment's own length
    ends = np.array([[0.0, 0.0, 5.0 + 5e-5], [0.0, 0.0, 5.0 + 5e-3], [0.0, 0.0, 40.0]])
    np.testing.assert_array_equal(segment_pair_hits(o, ends, tri.repeat(3, 0)), [False, True, True])
    np.testing.assert_array_equal(segments_blocked(o, ends, tri), [False, True, True])
    # a 0.5 m segment ending 70 µm behind a face: within the 0.1 mm tolerance, not blocked
    near = np.array([[[-1.0, -1.0, 0.5], [1.0, -1.0, 0.5], [0.0, 1.0, 0.5]]])
    assert not segment_pair_hits(o, np.array([[0.0, 0.0, 0.5 + 7e-5]]), near)[0]
    assert segment_pair_hits(o, np.array([[0.0, 0.0, 0.5 + 3e-4]]), near)[0]


def test_the_prefilter_pad_is_inclusive():
    tri = np.array([[[-1.0, -1.0, 5.0], [1.0, -1.0, 5.0], [0.0, 1.0, 5.0]]])
    target, uv = np.array([[0.0, 0.0, 10.0]]), np.array([[100.0, 100.0]])
    # the target's image point exactly pad_px (2) outside the box, on each side: still a candidate
    for box in ([102.0, 90.0, 110.0, 110.0], [90.0, 90.0, 98.0, 110.0], [90.0, 102.0, 110.0, 110.0],
                [90.0, 90.0, 110.0, 98.0]):
        assert segments_blocked(np.zeros(3), target, tri, targets_uv=uv, triangle_boxes_uv=np.array([box]))[0], box
