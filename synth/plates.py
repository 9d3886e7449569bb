"""Licence plates: styles, seeded plate text, and plate textures."""
from __future__ import annotations

import functools
import importlib.util
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from .vehicle import PLATE_HEIGHT_M, PLATE_WIDTH_M

__all__ = ["PLATE_STYLES", "PLATE_TEXTURE_HEIGHT_PX", "random_plate_text", "plate_texture"]

#: Plate styles (fonts, colours, layouts, borders differ between them).
PLATE_STYLES: tuple[str, ...] = ("eu", "uk_rear", "us", "kr", "kr_commercial", "black")

_LETTERS = "ABCDEFGHJKLMNPRSTUVWXYZ"  # no I, O, Q: told apart from 1, 0
_DIGITS = "0123456789"
#: Text layout per style: L = letter, D = digit, '-' and ' ' literal.
_LAYOUTS: dict[str, str] = {
    "eu": "LL-DDDD",
    "uk_rear": "LLDD LLL",
    "us": "DLLL DDD",
    "kr": "DDL DDDD",
    "kr_commercial": "DDL DDDD",
    "black": "LLL DDD",
}


def random_plate_text(rng: np.random.Generator, style: str) -> str:
    """A random plate text in ``style``'s layout, drawn from ``rng``."""
    if style not in _LAYOUTS:
        raise ValueError(f"plate style: expected one of {', '.join(PLATE_STYLES)}, found {style!r}")
    out = []
    for c in _LAYOUTS[style]:
        if c == "L":
            out.append(_LETTERS[rng.integers(len(_LETTERS))])
        elif c == "D":
            out.append(_DIGITS[rng.integers(len(_DIGITS))])
        else:
            out.append(c)
    return "".join(out)


# -- textures -------------------------------------------------------------------
#
# A plate texture is drawn with Pillow (FreeType, anti-aliased) in the plate's
# physical aspect, PLATE_WIDTH_M : PLATE_HEIGHT_M, at about 2.3 px per mm, so a
# plate filling the frame stays legible.  Fonts come from the first of: the
# system's DejaVu fonts, matplotlib's bundled DejaVu copies, Pillow's bundled
# default font; one style ("black") draws with a cv2 Hershey font instead.
# Everything here is deterministic: same text and style → identical bytes (on one
# machine; another machine with other fonts draws other, equally valid, bytes).

#: Texture height in pixels; the width follows the plate's aspect ratio.
PLATE_TEXTURE_HEIGHT_PX = 128


@dataclass(frozen=True)
class _PlateDesign:
    """Appearance of one plate style (colours RGB 0..255; sizes as fractions of the
    texture height unless named ``_px``)."""

    background: tuple[int, int, int]
    foreground: tuple[int, int, int]
    border: tuple[int, int, int] | None
    border_px: int
    fonts: tuple[str, ...]  # font file names, first found wins
    text_height: float  # cap height of the characters / texture height
    band: tuple[int, int, int] | None = None  # left band colour (EU)
    band_code: str = ""  # country code printed in the band
    header: str = ""  # word above the text (US state)
    header_color: tuple[int, int, int] = (0, 0, 0)
    footer: str = ""
    corner_radius: float = 0.08
    hershey: bool = False  # draw the text with cv2's Hershey font


_DESIGNS: dict[str, _PlateDesign] = {
    "eu": _PlateDesign(
        background=(246, 246, 242), foreground=(20, 20, 20), border=(20, 20, 20), border_px=3,
        fonts=("DejaVuSansCondensed-Bold.ttf", "DejaVuSans-Bold.ttf"), text_height=0.62,
        band=(0, 51, 153), band_code="D"),
    "uk_rear": _PlateDesign(
        background=(247, 209, 23), foreground=(15, 15, 15), border=None, border_px=0,
        fonts=("DejaVuSans-Bold.ttf",), text_height=0.64, corner_radius=0.12),
    "us": _PlateDesign(
        background=(240, 244, 250), foreground=(22, 34, 92), border=(22, 34, 92), border_px=4,
        fonts=("DejaVuSansMono-Bold.ttf", "DejaVuSans-Bold.ttf"), text_height=0.46,
        header="CALIFORNIA", header_color=(186, 24, 32), footer="DMV.CA.GOV", corner_radius=0.14),
    "kr": _PlateDesign(
        background=(250, 250, 250), foreground=(10, 10, 10), border=(10, 10, 10), border_px=5,
        fonts=("DejaVuSans.ttf", "DejaVuSans-Bold.ttf"), text_height=0.60, corner_radius=0.05),
    "kr_commercial": _PlateDesign(
        background=(24, 110, 58), foreground=(250, 250, 250), border=(250, 250, 250), border_px=4,
        fonts=("DejaVuSerif-Bold.ttf", "DejaVuSans-Bold.ttf"), text_height=0.60, corner_radius=0.05),
    "black": _PlateDesign(
        background=(12, 12, 14), foreground=(236, 236, 236), border=(170, 170, 170), border_px=3,
        fonts=(), text_height=0.58, corner_radius=0.04, hershey=True),
}
assert set(_DESIGNS) == set(PLATE_STYLES)


def _font_dirs() -> list[Path]:
    dirs = [Path("/usr/share/fonts/truetype/dejavu"), Path("/usr/share/fonts/dejavu"),
            Path("/usr/share/fonts/TTF"), Path("/usr/local/share/fonts")]
    spec = importlib.util.find_spec("matplotlib")  # locate, don't import
    if spec is not None and spec.submodule_search_locations:
        for loc in spec.submodule_search_locations:
            dirs.append(Path(loc) / "mpl-data" / "fonts" / "ttf")
    return [d for d in dirs if d.is_dir()]


@functools.lru_cache(maxsize=None)
def _font(names: tuple[str, ...], size_px: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    """The first font file of ``names`` found, at ``size_px``; Pillow's bundled font
    when none is installed."""
    for name in names:
        for d in _font_dirs():
            if (d / name).is_file():
                return ImageFont.truetype(str(d / name), size_px)
    return ImageFont.load_default(size=size_px)


def _fit_text(draw: ImageDraw.ImageDraw, text: str, names: tuple[str, ...], box_w: int, box_h: int):
    """The largest font of ``names`` whose rendering of ``text`` fits ``box_w × box_h``,
    and the text's bounding box at that size."""
    size = max(4, box_h * 3 // 2)
    while True:
        font = _font(names, size)
        l, t, r, b = draw.textbbox((0, 0), text, font=font)
        if (r - l <= box_w and b - t <= box_h) or size <= 4:
            return font, (l, t, r, b)
        size -= 1


def _draw_centered(draw, text, names, color, box, fill_h):
    """Draw ``text`` centred in ``box = (x0, y0, x1, y1)``, at most ``fill_h`` of its
    height tall."""
    x0, y0, x1, y1 = box
    font, (l, t, r, b) = _fit_text(draw, text, names, x1 - x0, int(round((y1 - y0) * fill_h)))
    x = (x0 + x1 - (r - l)) / 2 - l
    y = (y0 + y1 - (b - t)) / 2 - t
    draw.text((round(x), round(y)), text, font=font, fill=color)


def _draw_hershey(img: np.ndarray, text: str, color, box, fill_h) -> None:
    """cv2 Hershey (vector) font, scaled to fit ``box`` (in place, RGB)."""
    x0, y0, x1, y1 = box
    face, thick = cv2.FONT_HERSHEY_DUPLEX, 1
    (w1, h1), _ = cv2.getTextSize(text, face, 1.0, thick)
    scale = min((x1 - x0) * 0.94 / w1, (y1 - y0) * fill_h / h1)
    thick = max(2, int(round(scale * 2.2)))
    (w, h), _ = cv2.getTextSize(text, face, scale, thick)
    org = (int(round((x0 + x1 - w) / 2)), int(round((y0 + y1 + h) / 2)))
    cv2.putText(img, text, org, face, scale, tuple(int(c) for c in color), thick, cv2.LINE_AA)


def plate_texture(text: str, style: str) -> np.ndarray:
    """The image of a licence plate.

    Parameters
    ----------
    text : the characters on the plate (any printable text; long texts shrink to fit)
    style : one of :data:`PLATE_STYLES`

    Returns
    -------
    (H, W, 3) uint8 RGB, ``H = PLATE_TEXTURE_HEIGHT_PX``, ``W / H`` the plate's
    aspect ``PLATE_WIDTH_M / PLATE_HEIGHT_M``; row 0 is the plate's top edge, column
    0 its left edge as seen when facing it.  Deterministic.
    """
    if style not in _DESIGNS:
        raise ValueError(f"plate style: expected one of {', '.join(PLATE_STYLES)}, found {style!r}")
    if not isinstance(text, str) or not text.strip():
        raise ValueError(f"plate text: expected a non-empty string, found {text!r}")
    d = _DESIGNS[style]
    H = PLATE_TEXTURE_HEIGHT_PX
    W = int(round(H * PLATE_WIDTH_M / PLATE_HEIGHT_M))
    im = Image.new("RGB", (W, H), d.background)
    draw = ImageDraw.Draw(im)
    r = int(round(d.corner_radius * H))
    if d.border is not None:
        inset = 4
        draw.rounded_rectangle((inset, inset, W - 1 - inset, H - 1 - inset), radius=max(r - inset, 0),
                               outline=d.border, width=d.border_px)
    x_text0 = int(0.05 * W)
    if d.band is not None:
        band_w = int(0.085 * W)
        draw.rounded_rectangle((0, 0, band_w, H - 1), radius=r, fill=d.band)
        draw.rectangle((band_w - r, 0, band_w, H - 1), fill=d.band)
        draw.rectangle((0, 0, r, r), fill=d.band)
        draw.rectangle((0, H - 1 - r, r, H - 1), fill=d.band)
        # 12 yellow stars as dots on a circle
        cx, cy, rad = band_w / 2, 0.33 * H, 0.17 * H
        for k in range(12):
            a = 2 * np.pi * k / 12
            sx, sy = cx + rad * np.cos(a), cy + rad * np.sin(a)
            draw.ellipse((sx - 2.5, sy - 2.5, sx + 2.5, sy + 2.5), fill=(255, 204, 0))
        _draw_centered(draw, d.band_code, ("DejaVuSans-Bold.ttf",), (255, 255, 255),
                       (0, int(0.6 * H), band_w, int(0.95 * H)), 0.8)
        x_text0 = band_w + int(0.03 * W)
    box_top, box_bot = 0.0, 1.0
    if d.header:
        _draw_centered(draw, d.header, ("DejaVuSerif-BoldItalic.ttf", "DejaVuSerif-Bold.ttf"), d.header_color,
                       (int(0.2 * W), int(0.05 * H), int(0.8 * W), int(0.27 * H)), 0.95)
        box_top = 0.30
    if d.footer:
        _draw_centered(draw, d.footer, ("DejaVuSans.ttf",), d.foreground,
                       (int(0.3 * W), int(0.84 * H), int(0.7 * W), int(0.96 * H)), 0.9)
        box_bot = 0.86
    box = (x_text0, int(box_top * H), W - int(0.05 * W), int(box_bot * H))
    fill_h = d.text_height / (box_bot - box_top)
    if d.hershey:
        img = np.asarray(im).copy()
        _draw_hershey(img, text, d.foreground, box, fill_h)
        return img
    _draw_centered(draw, text, d.fonts, d.foreground, box, min(fill_h, 0.95))
    return np.asarray(im).copy()
