"""The random choices of a scenario, each from its own seeded stream.

Vehicle *i* (0-based position in the list) draws from
``default_rng([seed, i, stream])``, one :class:`Stream` each for shape, colour,
plate style and plate text: adding a vehicle at the end, or fixing one vehicle's
colour, leaves every other draw alone (docs/scenarios.md, "Randomness").
"""
from __future__ import annotations

from enum import IntEnum

import numpy as np

from ..plates import PLATE_STYLES, random_plate_text
from ..vehicle import VehicleShape, sample_shape
from .model import COLOR_PALETTE

__all__ = ["Stream", "stream", "PAINT_WEIGHTS", "draw_shape", "draw_color", "draw_plate_style", "draw_plate_text"]


class Stream(IntEnum):
    """The independent random streams of one vehicle."""

    SHAPE = 0
    COLOR = 1
    STYLE = 2
    PLATE = 3


#: How often each paint is drawn for a vehicle with no ``color`` (roughly the world's car fleet).
PAINT_WEIGHTS: dict[str, float] = {
    "white": 0.22, "black": 0.18, "silver": 0.14, "grey": 0.14, "red": 0.08, "blue": 0.08,
    "dark_blue": 0.04, "green": 0.03, "yellow": 0.02, "orange": 0.02, "brown": 0.02, "beige": 0.03,
}
#: Draws of a plate text before giving up on finding one not yet used.
MAX_PLATE_DRAWS = 1000


def stream(seed: int, index: int, which: Stream) -> np.random.Generator:
    """``default_rng([seed, index, which])``: vehicle ``index``'s stream ``which``."""
    return np.random.default_rng([seed, index, int(which)])


def draw_shape(vehicle_type: str, seed: int, index: int) -> VehicleShape:
    """A random shape of the type (:func:`synth.vehicle.sample_shape`)."""
    return sample_shape(vehicle_type, stream(seed, index, Stream.SHAPE))


def draw_color(seed: int, index: int) -> tuple[float, float, float]:
    """A paint of :data:`COLOR_PALETTE`, drawn with :data:`PAINT_WEIGHTS`."""
    names = list(PAINT_WEIGHTS)
    w = np.array([PAINT_WEIGHTS[n] for n in names])
    return COLOR_PALETTE[names[stream(seed, index, Stream.COLOR).choice(len(names), p=w / w.sum())]]


def draw_plate_style(seed: int, index: int) -> str:
    """One of :data:`synth.plates.PLATE_STYLES`, uniformly."""
    return PLATE_STYLES[stream(seed, index, Stream.STYLE).integers(len(PLATE_STYLES))]


def draw_plate_text(seed: int, index: int, style: str, used: set[str]) -> str | None:
    """A plate text of ``style`` not in ``used``, re-drawn from the vehicle's own
    stream on a collision; None when :data:`MAX_PLATE_DRAWS` draws found none."""
    rng = stream(seed, index, Stream.PLATE)
    for _ in range(MAX_PLATE_DRAWS):
        text = random_plate_text(rng, style)
        if text not in used:
            return text
    return None  # pragma: no cover - 23² · 10⁴ texts per style
