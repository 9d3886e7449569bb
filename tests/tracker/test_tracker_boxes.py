"""The tracker's box helpers, on hand-made boxes."""
import numpy as np
import pytest

from tracker.boxes import (border_cut, box_centre, box_from_foot, box_union, clip_boxes, foot_of_box,
                           index_box_from_px, push_inside, px_box_from_index)


def test_index_and_px_boxes_are_half_a_pixel_apart():
    # pixel columns 10 … 19 (index form [10, 20)) are [9.5, 19.5] in OpenCV pixel coordinates
    b = np.array([[10.0, 20.0, 20.0, 30.0]])
    np.testing.assert_array_equal(px_box_from_index(b), [[9.5, 19.5, 19.5, 29.5]])
    np.testing.assert_array_equal(index_box_from_px(px_box_from_index(b)), b)


def test_foot_is_the_bottom_centre_pixel():
    # columns 10 … 29: centre column 19.5; rows 20 … 59: bottom row 59
    b = np.array([[10.0, 20.0, 30.0, 60.0]])
    np.testing.assert_array_equal(foot_of_box(b), [[19.5, 59.0]])
    np.testing.assert_array_equal(box_from_foot(foot_of_box(b), [[20.0, 40.0]]), b)


def test_centre_and_union():
    b = np.array([[0.0, 0.0, 4.0, 2.0], [3.0, -1.0, 5.0, 1.0]])
    np.testing.assert_array_equal(box_centre(b), [[2.0, 1.0], [4.0, 0.0]])
    np.testing.assert_array_equal(box_union(b), [0.0, -1.0, 5.0, 2.0])


def test_clip_cuts_to_the_image():
    np.testing.assert_array_equal(clip_boxes([[-3.0, -1.0, 330.0, 250.0]], 320, 240), [[0.0, 0.0, 320.0, 240.0]])


@pytest.mark.parametrize("box, cut", [
    ([10, 10, 50, 50], [False, False]),  # inside
    ([0, 10, 50, 50], [True, False]),    # on the left border: u is cut
    ([10, 10, 320, 50], [True, False]),  # on the right border
    ([10, 0, 50, 50], [False, False]),   # on the top border: the foot is not cut
    ([10, 10, 50, 240], [False, True]),  # on the bottom border: v is cut
])
def test_border_cut(box, cut):
    assert border_cut(np.array([box], float), 320, 240).tolist() == [cut]


@pytest.mark.parametrize("box, outer, expected", [
    ([0, 0, 10, 10], [5, 2, 30, 8], [5, 0, 15, 10]),    # pushed right, not down
    ([25, 0, 35, 10], [5, 2, 30, 8], [20, 0, 30, 10]),  # pushed left
    ([10, 0, 20, 10], [5, 2, 30, 8], [10, 0, 20, 10]),  # already inside: unmoved
    ([0, 0, 40, 10], [5, 2, 30, 8], [0, 0, 40, 10]),    # does not fit: unmoved
])
def test_push_inside_moves_sideways_only(box, outer, expected):
    np.testing.assert_array_equal(push_inside(np.array([box], float), np.array([outer], float)), [expected])
