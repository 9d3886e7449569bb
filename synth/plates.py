"""Licence plates: styles, seeded plate text, and plate textures."""
from __future__ import annotations

import numpy as np

__all__ = ["PLATE_STYLES", "random_plate_text"]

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
