"""Typed, range-checked reads from plain YAML data: every failure raises a
:class:`~synth.scenario.errors.ScenarioError` naming the file and the field path
(written like ``vehicles[2].trajectory.waypoints[0].x``)."""
from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass
from typing import Any, NoReturn

from .errors import MISSING, ScenarioError, Verbatim, describe_found
from .model import COLOR_PALETTE

__all__ = ["FieldReader", "join_path", "MAX_COORD_M", "SchemaLimits", "SCHEMA_LIMITS"]

#: Largest world coordinate a scenario may give (metres).
MAX_COORD_M = 10_000.0


def join_path(path: str, key: str | int) -> str:
    """``path.key``, or ``path[key]`` for a list index."""
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


def _range_text(lo, hi, lo_open, hi_open) -> str:
    if lo is not None and hi is not None:
        return f" in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    if lo is not None:
        return f" {'>' if lo_open else '≥'} {lo:g}"
    if hi is not None:
        return f" {'<' if hi_open else '≤'} {hi:g}"
    return ""


class FieldReader:
    """Typed, range-checked reads from plain YAML data; every failure names
    ``source`` and the field path."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, path: str, expected: str, found: Any) -> NoReturn:
        raise ScenarioError(self.source, path or "<top level>", expected, found)

    def mapping(self, value: Any, path: str, required: tuple[str, ...] = (),
                optional: tuple[str, ...] = ()) -> dict:
        if not isinstance(value, dict):
            self.fail(path, "a mapping (key: value)", describe_found(value))
        known = required + optional
        for key in value:
            if not isinstance(key, str):
                self.fail(path, f"string keys (one of {', '.join(known)})", describe_found(key))
            if key not in known:
                close = difflib.get_close_matches(key, known, n=1) if len(key) < 100 else []
                hint = f"did you mean {close[0]!r}? " if close else ""
                self.fail(join_path(path, key), f"a known key ({hint}known: {', '.join(known)})",
                          Verbatim(f"unknown key {key!r}"))
        for key in required:
            if key not in value:
                self.fail(join_path(path, key), "a value (this field is required)", MISSING)
        return value

    def number(self, value: Any, path: str, *, lo: float | None = None, hi: float | None = None,
               lo_open: bool = False, hi_open: bool = False) -> float:
        expected = "a number" + _range_text(lo, hi, lo_open, hi_open)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(path, expected, describe_found(value))
        try:
            v = float(value)
        except OverflowError:  # an int past float's range
            v = math.inf if value > 0 else -math.inf
        if not math.isfinite(v):
            self.fail(path, "a finite number" + _range_text(lo, hi, lo_open, hi_open), value)
        if lo is not None and (v < lo or (lo_open and v == lo)) or hi is not None and (v > hi or (hi_open and v == hi)):
            self.fail(path, expected, value)
        return v

    def integer(self, value: Any, path: str, *, lo: int | None = None, hi: int | None = None) -> int:
        expected = "a whole number" + _range_text(lo, hi, False, False)
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(path, expected, describe_found(value))
        if lo is not None and value < lo or hi is not None and value > hi:
            self.fail(path, expected, value)
        return int(value)

    def boolean(self, value: Any, path: str) -> bool:
        if not isinstance(value, bool):
            self.fail(path, "true or false", describe_found(value))
        return value

    def string(self, value: Any, path: str, pattern: re.Pattern | None = None, what: str = "a string",
               max_chars: int | None = None) -> str:
        if not isinstance(value, str) or (pattern is not None and not pattern.fullmatch(value)):
            self.fail(path, what, describe_found(value))
        if max_chars is not None and len(value) > max_chars:
            self.fail(path, f"{what} of at most {max_chars} characters", Verbatim(f"{len(value)} characters"))
        return value

    def items(self, value: Any, path: str, what: str, max_items: int, min_items: int = 0) -> list:
        """A list of ``min_items`` to ``max_items`` entries."""
        if not isinstance(value, list) or len(value) < min_items:
            self.fail(path, what, describe_found(value))
        if len(value) > max_items:
            self.fail(path, f"{what} of at most {max_items} entries", Verbatim(f"{len(value)} entries"))
        return value

    def choice(self, value: Any, path: str, choices: tuple[str, ...] | list[str]) -> str:
        if not isinstance(value, str) or value not in choices:
            close = difflib.get_close_matches(value, choices, n=1) if isinstance(value, str) and len(value) < 100 else []
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            self.fail(path, f"one of {', '.join(choices)}{hint}",
                      describe_found(value) if not isinstance(value, str) else value)
        return value

    def vector(self, value: Any, path: str, n: int, *, bound: float = MAX_COORD_M) -> list[float]:
        if not isinstance(value, list) or len(value) != n:
            self.fail(path, f"a list of {n} numbers", describe_found(value))
        return [self.number(v, join_path(path, i), lo=-bound, hi=bound) for i, v in enumerate(value)]

    def rgb(self, value: Any, path: str) -> tuple[float, float, float]:
        if isinstance(value, str):
            if value not in COLOR_PALETTE:
                close = difflib.get_close_matches(value, list(COLOR_PALETTE), n=1) if len(value) < 100 else []
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                self.fail(path, f"[r, g, b] in 0..1 or a colour name: {', '.join(COLOR_PALETTE)}{hint}", value)
            return COLOR_PALETTE[value]
        if not isinstance(value, list) or len(value) != 3:
            self.fail(path, f"[r, g, b] in 0..1 or a colour name: {', '.join(COLOR_PALETTE)}", describe_found(value))
        r, g, b = (self.number(v, join_path(path, i), lo=0.0, hi=1.0) for i, v in enumerate(value))
        return (r, g, b)


@dataclass(frozen=True)
class SchemaLimits:
    """Sizes the schema allows (docs/scenarios.md, docs/reliability.md "Budgets")."""

    max_vehicles: int = 1000
    max_occluders: int = 1000
    max_waypoints: int = 1000  # per trajectory
    max_path_m: float = 20_000.0  # per trajectory: the sum of the distances between its waypoints
    max_description_chars: int = 1000
    max_vehicle_id: int = 65535  # masks are 16-bit PNGs of the ids
    max_distortion_margin: float = 2.0  # render margin, in image sizes, that lens distortion may need


SCHEMA_LIMITS = SchemaLimits()
