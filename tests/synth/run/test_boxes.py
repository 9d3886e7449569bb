"""The one box convention and its conversions to MOTChallenge and KITTI."""
import numpy as np
import pytest

from synth.run import box_from_kitti_ltrb, box_from_mot_ltwh, kitti_ltrb_from_box, mot_ltwh_from_box


@pytest.mark.parametrize("box, mot, kitti", [
    # pixel columns 10..29, rows 20..49 (0-based): x1 = 9.5, x2 = 29.5 → MOT 1-based left 11, width 20
    ([9.5, 19.5, 29.5, 49.5], [11.0, 21.0, 20.0, 30.0], [10.0, 20.0, 29.0, 49.0]),
    # the image's first pixel alone: MOT (1, 1, 1, 1), KITTI (0, 0, 0, 0)
    ([-0.5, -0.5, 0.5, 0.5], [1.0, 1.0, 1.0, 1.0], [0.0, 0.0, 0.0, 0.0]),
    # a tracker's continuous box: the same affine maps
    ([100.25, 50.0, 163.0, 131.5], [101.75, 51.5, 62.75, 81.5], [100.75, 50.5, 162.5, 131.0]),
])
def test_conversions_by_hand(box, mot, kitti):
    np.testing.assert_allclose(mot_ltwh_from_box(box), mot)
    np.testing.assert_allclose(kitti_ltrb_from_box(box), kitti)
    np.testing.assert_allclose(box_from_mot_ltwh(mot), box)
    np.testing.assert_allclose(box_from_kitti_ltrb(kitti), box)


def test_conversions_are_vectorised_and_round_trip():
    rng = np.random.default_rng(3)
    b = rng.uniform(0, 300, (7, 2, 2))
    boxes = np.concatenate([b.min(axis=2), b.max(axis=2)], axis=-1)
    assert mot_ltwh_from_box(boxes).shape == (7, 4)
    np.testing.assert_allclose(box_from_mot_ltwh(mot_ltwh_from_box(boxes)), boxes)
    np.testing.assert_allclose(box_from_kitti_ltrb(kitti_ltrb_from_box(boxes)), boxes)


def test_a_box_that_is_not_four_numbers_is_refused():
    with pytest.raises(ValueError, match="expected"):
        mot_ltwh_from_box([1, 2, 3])
