"""Plate textures: size, determinism, distinctness, every style."""
import numpy as np
import pytest

from synth.plates import PLATE_STYLES, PLATE_TEXTURE_HEIGHT_PX, plate_texture, random_plate_text
from synth.vehicle import PLATE_HEIGHT_M, PLATE_WIDTH_M


@pytest.mark.parametrize("style", PLATE_STYLES)
def test_every_style_renders_legibly_sized(style):
    text = random_plate_text(np.random.default_rng(0), style)
    img = plate_texture(text, style)
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    h, w = img.shape[:2]
    assert h == PLATE_TEXTURE_HEIGHT_PX and h >= 110
    assert w >= 520
    assert abs(w / h - PLATE_WIDTH_M / PLATE_HEIGHT_M) < 0.02
    # characters contrast with the background: a wide spread of grey levels
    grey = img.mean(axis=2)
    assert np.percentile(grey, 95) - np.percentile(grey, 5) > 100


@pytest.mark.parametrize("style", PLATE_STYLES)
def test_deterministic(style):
    text = random_plate_text(np.random.default_rng(3), style)
    assert plate_texture(text, style).tobytes() == plate_texture(text, style).tobytes()


@pytest.mark.parametrize("style", PLATE_STYLES)
def test_distinct_texts_give_visibly_distinct_images(style):
    rng = np.random.default_rng(7)
    texts = {random_plate_text(rng, style) for _ in range(6)}
    images = [plate_texture(t, style).astype(np.int16) for t in sorted(texts)]
    for i in range(len(images)):
        for j in range(i + 1, len(images)):
            changed = np.abs(images[i] - images[j]).max(axis=2) > 60
            assert changed.mean() > 0.01, (style, i, j)


def test_styles_differ_from_each_other():
    means = [plate_texture("AB 123", s).reshape(-1, 3).mean(axis=0) for s in PLATE_STYLES]
    for i in range(len(means)):
        for j in range(i + 1, len(means)):
            a = plate_texture("AB 123", PLATE_STYLES[i]).astype(np.int16)
            b = plate_texture("AB 123", PLATE_STYLES[j]).astype(np.int16)
            assert np.abs(a - b).mean() > 5, (PLATE_STYLES[i], PLATE_STYLES[j])


def test_eu_band_is_on_the_left():
    img = plate_texture("AB-1234", "eu").astype(np.float64)
    w = img.shape[1]
    left, right = img[:, : w // 20], img[:, -w // 20:]
    # blue band: blue exceeds red on the left only
    assert (left[..., 2] - left[..., 0]).mean() > 80
    assert (right[..., 2] - right[..., 0]).mean() < 20


@pytest.mark.parametrize("style, text", [("nope", "AB 12"), ("eu", ""), ("eu", "   ")])
def test_bad_arguments_raise(style, text):
    with pytest.raises(ValueError):
        plate_texture(text, style)
