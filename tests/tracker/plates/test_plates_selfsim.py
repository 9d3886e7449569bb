"""The local self-similarity descriptor's defining properties (Shechtman & Irani 2007)."""
import numpy as np
import pytest

from tracker.plates.selfsim import SelfSimParams, bin_layout, correlation_surface, distinctiveness, self_similarity

P = SelfSimParams()


def _texture(seed=0, shape=(40, 60)):
    rng = np.random.default_rng(seed)
    img = rng.random(shape)
    # smooth a little so patches have structure at several scales
    k = np.ones(3) / 3
    img = np.apply_along_axis(lambda r: np.convolve(r, k, "same"), 1, img)
    return img


def test_additive_intensity_change_leaves_the_descriptor_unchanged():
    img = _texture()
    a, b = self_similarity(img, P), self_similarity(img + 0.37, P)
    np.testing.assert_allclose(a.descriptors, b.descriptors, atol=1e-9)


def test_gain_change_leaves_it_unchanged_where_the_patch_contrast_rules():
    # var_auto ≥ var_noise everywhere for a strong texture: SSD and var_auto both scale by g²
    img = 4.0 * _texture()
    p = SelfSimParams(var_noise=1e-6)
    a, b = self_similarity(img, p), self_similarity(2.5 * img, p)
    np.testing.assert_allclose(a.descriptors, b.descriptors, atol=1e-9)


def test_a_patch_compared_with_itself_scores_the_maximum():
    img = _texture(1)
    m = P.margin_px
    rows, cols = np.arange(m, img.shape[0] - m, 3), np.arange(m, img.shape[1] - m, 3)
    d = np.array([[0, 0], [0, 2], [3, -1], [-4, 4], [5, 0]])
    S = correlation_surface(img, P, rows, cols, d)
    assert np.all(S[..., 0] == 1.0)
    assert np.all(S[..., 1:] < 1.0)


def test_a_known_shift_gives_the_expected_response():
    # vertical stripes of period 4 px: the patch 4 px to the left or right is the same patch
    x = np.arange(60)
    img = np.tile(np.sin(2 * np.pi * x / 4.0) + 0.3 * np.cos(2 * np.pi * x / 4.0 * 2), (40, 1))
    m = P.margin_px
    rows, cols = np.arange(m, 40 - m, 2), np.arange(m, 60 - m, 2)
    d = np.array([[0, 4], [0, -4], [0, 2], [3, 0]])
    S = correlation_surface(img, P, rows, cols, d)
    np.testing.assert_allclose(S[..., :2], 1.0, atol=1e-12)  # shifted by the period: a perfect match
    assert np.all(S[..., 2] < 0.5)  # half a period: anti-phase
    np.testing.assert_allclose(S[..., 3], 1.0, atol=1e-12)  # along the stripes: the same patch


def test_a_shifted_image_shifts_the_descriptor_field():
    img = _texture(2, (50, 70))
    shifted = np.roll(img, (2, 4), axis=(0, 1))
    a = self_similarity(img, P, step_px=2)
    b = self_similarity(shifted, P, step_px=2, margin_px=P.margin_px + 4)
    # grid point (r, c) of b sits on (r − 2, c − 4) of img
    ra = {r: i for i, r in enumerate(a.rows_px)}
    ca = {c: i for i, c in enumerate(a.cols_px)}
    for i, r in enumerate(b.rows_px):
        for j, c in enumerate(b.cols_px):
            if (r - 2) in ra and (c - 4) in ca:
                np.testing.assert_allclose(b.descriptors[i, j], a.descriptors[ra[r - 2], ca[c - 4]], atol=1e-9)


def test_bins_cover_every_displacement_once_and_descriptor_is_normalised():
    d, b, starts = bin_layout(P)
    assert len(np.unique(b)) == len(starts)
    assert len({tuple(x) for x in d}) == len(d)
    f = self_similarity(_texture(3), P)
    assert f.descriptors.shape[-1] == len(starts)
    assert f.descriptors.min() >= 0 and f.descriptors.max() <= 1
    inf = f.descriptors[f.informative]
    np.testing.assert_allclose(inf.max(axis=-1), 1.0)
    np.testing.assert_allclose(inf.min(axis=-1), 0.0)


def test_a_flat_region_is_not_informative():
    f = self_similarity(np.full((30, 30), 0.5), P)
    assert not f.informative.any()
    assert np.all(f.descriptors == 0)


@pytest.mark.parametrize("kw", [dict(patch_px=4), dict(region_radius_px=1), dict(var_noise=0.0),
                                dict(inner_radius_px=20.0), dict(n_angles=0)])
def test_bad_parameters_are_refused_naming_the_field(kw):
    with pytest.raises(ValueError, match=next(iter(kw))):
        SelfSimParams(**kw)


def _bar_image(with_blob: bool):
    """A frame of two long horizontal bars (a plate's border) and, optionally, one small
    cross-shaped blob (a character's stroke) in the middle."""
    img = np.full((40, 80), 0.8)
    img[8:10, 6:74] = 0.1
    img[30:32, 6:74] = 0.1
    if with_blob:
        img[17:23, 38:40] = 0.1
        img[19:21, 35:43] = 0.1
    return img


def test_distinctiveness_is_high_where_a_pattern_occurs_once_and_low_where_it_recurs():
    f = self_similarity(_bar_image(True), P, step_px=1)
    w = distinctiveness(f)
    assert w.shape == f.informative.shape and np.all(w >= 0) and np.all(w <= 2)
    assert np.all(w[~f.informative] == 0)
    r = {v: i for i, v in enumerate(f.rows_px)}
    c = {v: i for i, v in enumerate(f.cols_px)}
    on_bar = w[r[9], c[20]:c[60]]  # the bar's pattern repeats all along the bar (and on the other bar)
    on_blob = w[r[20], c[39]]  # the cross's centre: found nowhere else
    assert on_blob > 0.3 and on_blob > 4 * on_bar.mean(), (on_blob, on_bar.mean())  # measured 0.41 vs 0.08


def test_distinctiveness_needs_only_the_one_image_and_is_refused_a_bad_quantile():
    f = self_similarity(_bar_image(False), P, step_px=2)
    np.testing.assert_array_equal(distinctiveness(f), f.distinct)  # cached property = the function's defaults
    with pytest.raises(ValueError, match="quantile"):
        distinctiveness(f, quantile=1.0)
