"""Plate similarity: alignment, resolution matching, layout removal, NCC."""
import cv2
import numpy as np
import pytest

from synth.plates import plate_texture
from tracker.plates.localise import PlateCanvas
from tracker.plates.similarity import (LayoutModel, PlateMatchParams, align_plate, match_resolution, pearson,
                                       plate_field, s_ncc, s_ssd)

CANVAS = PlateCanvas()
P = PlateMatchParams()


def _canvas(text, style="eu", shift=(0.0, 0.0)):
    tex = cv2.cvtColor(plate_texture(text, style), cv2.COLOR_RGB2GRAY).astype(np.float32) / 255.0
    plate = cv2.resize(tex, (CANVAS.width_px, CANVAS.height_px), interpolation=cv2.INTER_AREA)
    out = np.pad(plate, CANVAS.margin_px, constant_values=0.2)
    M = np.float32([[1, 0, shift[0]], [0, 1, shift[1]]])
    return cv2.warpAffine(out, M, (out.shape[1], out.shape[0]), borderMode=cv2.BORDER_REPLICATE).astype(np.float64)


def test_a_plate_is_identical_to_itself():
    a = _canvas("AB-1234")
    f = plate_field(a, P)
    assert s_ssd(f, f) == pytest.approx(1.0)
    assert s_ncc(a, a, CANVAS) == pytest.approx(1.0)


@pytest.mark.parametrize("shift", [(1.0, 0.0), (-1.0, 1.0), (4.0, -2.0), (9.0, 1.5)])
def test_alignment_undoes_a_localisation_error(shift):
    a, b = _canvas("AB-1234"), _canvas("AB-1234", shift=shift)
    raw = s_ssd(plate_field(a, P), plate_field(b, P))
    aligned = s_ssd(plate_field(a, P), plate_field(align_plate(a, b, P), P))
    assert aligned > 0.9 and aligned > raw, (raw, aligned)  # 9 px pushes a strip of the plate off the canvas


def test_alignment_does_not_leap_farther_than_allowed():
    a, b = _canvas("AB-1234"), _canvas("AB-1234", shift=(30.0, 0.0))
    assert np.array_equal(align_plate(a, b, PlateMatchParams(max_align_px=5.0)), b)


def test_resolution_matching_blurs_the_sharper_plate_only():
    a, b = _canvas("AB-1234"), _canvas("AB-1234")
    a2, b2 = match_resolution(a, 60.0, b, 95.0, P)
    assert a2 is a and not np.array_equal(b2, b)
    assert np.abs(np.diff(b2, axis=1)).sum() < np.abs(np.diff(b, axis=1)).sum()  # less detail
    a3, b3 = match_resolution(a, 95.0, b, 60.0, P)
    assert b3 is b and not np.array_equal(a3, a)


def test_layout_removal_separates_plates_that_share_a_layout():
    texts = ["KM-5821", "TX-3069", "PL-4417", "RD-9052", "HN-7730", "GB-2286"]
    fields = [plate_field(_canvas(t), P) for t in texts]
    layout = LayoutModel.from_fields(fields[2:])  # other plates: no identities
    same_raw = s_ssd(fields[0], fields[1])
    same_removed = s_ssd(fields[0], fields[1], layout)
    assert same_raw > 0.5  # raw LSS: two different plates of one layout look alike
    assert same_removed < same_raw - 0.2
    assert s_ssd(fields[0], fields[0], layout) == pytest.approx(1.0)


def test_pearson_of_a_constant_is_zero():
    assert pearson(np.ones(5), np.arange(5)) == 0.0


def test_distinctiveness_weighting_keeps_a_plate_identical_to_itself_and_can_be_turned_off():
    f = plate_field(_canvas("AB-1234"), P)
    g = plate_field(_canvas("TX-3069"), P)
    assert s_ssd(f, f) == pytest.approx(1.0)
    assert s_ssd(f, g, weighted=False) != pytest.approx(s_ssd(f, g))


@pytest.mark.parametrize("text, style", [("KM-5821", "eu"), ("12A 3456", "kr"), ("7ABC 123", "us")])
def test_distinctiveness_weighs_the_border_less_than_the_text_line(text, style):
    # the border recurs all along the plate, the characters' strokes do not: a soft character-region mask
    w = plate_field(_canvas(text, style), P).distinct
    border = np.r_[w[:2], w[-2:]].mean()  # the grid rows on the plate's top and bottom border
    text_line = w[3:-3].mean()
    assert text_line > 1.5 * border, (text_line, border)  # measured 0.55–0.64 vs 0.23–0.33
