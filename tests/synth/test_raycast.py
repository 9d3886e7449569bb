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
