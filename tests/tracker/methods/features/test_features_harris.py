"""Feature selection (Roberts 2008 §2.1): Harris quality, threshold, spacing, mask, margin."""
import numpy as np
import pytest

from tracker.methods.features import harris_quality, select_features


def squares_image():
    """Two bright squares on a dark ground: 8 known corners, no other structure."""
    img = np.full((80, 100), 40, np.uint8)
    img[20:40, 20:45] = 200   # corners (20, 20) (44, 20) (20, 39) (44, 39)
    img[50:70, 60:85] = 160   # corners (60, 50) (84, 50) (60, 69) (84, 69)
    corners = np.array([[20, 20], [44, 20], [20, 39], [44, 39], [60, 50], [84, 50], [60, 69], [84, 69]], float)
    return img, corners


def test_harris_selects_the_known_corners_and_nothing_else():
    img, corners = squares_image()
    C = harris_quality(img, 5, 0.04)
    xy = select_features(C, 1e-4, 3, 4)
    assert len(xy) == 8
    # each known corner has one selected point within 1.5 px (the corner pixel or its neighbour)
    d = np.linalg.norm(xy[:, None, :] - corners[None, :, :], axis=2)
    assert np.all(d.min(axis=0) <= 1.5) and np.all(d.min(axis=1) <= 1.5)


def test_edges_are_not_corners():
    img = np.full((60, 60), 40, np.uint8)
    img[:, 30:] = 200  # one straight edge: C < 0 along it (the Harris sign)
    C = harris_quality(img, 5, 0.04)
    assert len(select_features(C, 1e-6, 3, 4)) == 0


def test_spacing_mask_margin_existing_and_count():
    img, corners = squares_image()
    C = harris_quality(img, 5, 0.04)
    # a spacing larger than the squares keeps one point per square (the best of its corners)
    assert len(select_features(C, 1e-4, 30, 4)) == 2
    # the mask keeps only the second square's corners
    mask = np.zeros_like(img)
    mask[45:75, 55:90] = 1
    xy = select_features(C, 1e-4, 3, 4, mask=mask)
    assert len(xy) == 4 and np.all(xy[:, 0] >= 55)
    # a margin of 22 px keeps x ∈ [22, 78), y ∈ [22, 58): only the corners (44, 39) and (60, 50)
    xy = select_features(C, 1e-4, 3, 22)
    assert len(xy) == 2
    assert np.linalg.norm(np.sort(xy, axis=0) - [[44, 39], [60, 50]], axis=1).max() <= 1.5
    # points already there take their place; max_count keeps the best
    xy = select_features(C, 1e-4, 3, 4, existing_xy=corners[:4])
    assert len(xy) == 4 and np.all(xy[:, 0] >= 55)
    every = select_features(C, 1e-4, 3, 4)
    best = select_features(C, 1e-4, 3, 4, max_count=3)
    assert np.array_equal(best, every[:3])  # best first
    q = C[every[:, 1].astype(int), every[:, 0].astype(int)]
    assert np.all(np.diff(q) <= 1e-9)


@pytest.mark.parametrize("tau, n", [(1e-4, 8), (1e9, 0)])
def test_threshold(tau, n):
    img, _ = squares_image()
    assert len(select_features(harris_quality(img), tau, 3, 4)) == n
