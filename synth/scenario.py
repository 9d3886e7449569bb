"""Scenario scripts: the dataclasses (this contract) and YAML loading + validation.

A scenario is data, loaded with a safe YAML loader; a bad file raises
:class:`ScenarioError` naming the file, the field path, what was expected and
what was found.  See docs/scenarios.md.
"""
from __future__ import annotations

import difflib
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, NoReturn

import numpy as np
import yaml

from .camera import Camera, CameraError, intrinsics_from_fov
from .motion import MotionError, PathMotion
from .plates import PLATE_STYLES, random_plate_text
from .safe_yaml import DEFAULT_YAML_LIMITS, YamlLimitError, YamlLimits, load_bounded
from .vehicle import SHAPE_PARAMETERS, VEHICLE_TYPES, ShapeError, VehicleShape, preset, sample_shape

__all__ = [
    "ScenarioError", "Scenario", "Road", "Occluder", "Lighting", "VehicleSpec", "Trajectory",
    "Waypoint", "OCCLUDER_KINDS", "ROAD_KINDS", "DIRECTIONS", "ROUTE_KINDS", "COLOR_PALETTE",
    "load_scenario", "scenario_from_dict", "list_scenarios", "lane_point", "SCHEMA_LIMITS",
]

ROAD_KINDS = ("straight", "intersection")
OCCLUDER_KINDS = ("sign", "pole", "tree", "wall", "building", "parked_truck")


#: Longest ``found`` value and field path shown in a message (characters).
_MAX_SHOWN = 60


def _short_repr(value: Any, limit: int = _MAX_SHOWN, _depth: int = 0) -> str:
    """``repr(value)`` cut to about ``limit`` characters, built piece by piece: a
    value's size (a huge string, a list repeated by YAML aliases) never matters."""
    if isinstance(value, str):
        text = repr(value[:limit])
        return text if len(value) <= limit else text[:-1] + "..." + text[-1]
    if isinstance(value, bool) or value is None:
        return repr(value)
    if isinstance(value, int):
        if value.bit_length() > 3 * limit:  # str() of a huge int is slow (and refused past 4300 digits)
            return f"<a whole number of about {int(value.bit_length() * 0.30103) + 1} digits>"
        text = repr(value)
        return text if len(text) <= limit else text[:limit - 3] + "..."
    if isinstance(value, (list, tuple, dict)):
        if _depth >= 4:
            return "[...]" if not isinstance(value, dict) else "{...}"
        items = value.items() if isinstance(value, dict) else value
        opener, closer = ("{", "}") if isinstance(value, dict) else (("[", "]") if isinstance(value, list) else ("(", ")"))
        parts, used = [], 1
        for item in items:
            if used > limit:
                parts.append("...")
                break
            if isinstance(value, dict):
                k, v = item
                piece = f"{_short_repr(k, limit, _depth + 1)}: {_short_repr(v, limit, _depth + 1)}"
            else:
                piece = _short_repr(item, limit, _depth + 1)
            parts.append(piece)
            used += len(piece) + 2
        text = opener + ", ".join(parts) + closer
        return text if len(text) <= limit + 5 else text[:limit] + "..." + closer
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _cut(text: str, limit: int) -> str:
    return text if len(text) <= limit else text[:limit - 3] + "..."


class ScenarioError(ValueError):
    """A scenario file is malformed.  ``str(err)`` is the whole user-facing message:
    ``<file>: <field.path>: expected <what>, found <what>``.  A long field path or
    value is shortened before it is formatted (the message stays a line or two)."""

    def __init__(self, source: str, field_path: str, expected: str, found: Any):
        self.source, self.field_path, self.expected, self.found = source, field_path, expected, found
        shown = _cut(str(found), 16 * _MAX_SHOWN) if isinstance(found, _Text) else _short_repr(found)
        super().__init__(f"{_cut(str(source), 4 * _MAX_SHOWN)}: {_cut(field_path, 4 * _MAX_SHOWN)}: "
                         f"expected {_cut(expected, 8 * _MAX_SHOWN)}, found {shown}")


@dataclass(frozen=True)
class Road:
    """Road layout in the world (z = 0).

    ``straight``: a road along the world x axis centred on y = 0, from
    x = -length_m/2 to +length_m/2, ``lanes_per_direction`` lanes each way
    (traffic drives on the right: +x-bound lanes at y < 0), each
    ``lane_width_m`` wide, dashed lane markings between lanes of one
    direction, a solid centre line, solid edge lines.
    ``intersection``: the same road plus a crossing road along the world y
    axis (same lane count and width), meeting at the origin, with stop lines.
    """

    kind: str = "straight"
    lanes_per_direction: int = 2
    lane_width_m: float = 3.5
    length_m: float = 200.0
    shoulder_m: float = 2.0

    def lane_center_offset_m(self, lane: int) -> float:
        """Signed lateral offset (metres, to the right of the direction of travel is
        positive) of lane ``lane`` (0 = next to the centre line) from the road's axis."""
        return (lane + 0.5) * self.lane_width_m

    @property
    def half_width_m(self) -> float:
        return self.lanes_per_direction * self.lane_width_m


@dataclass(frozen=True)
class Occluder:
    """A static occluder.  ``x_m, y_m`` is its footprint's centre on the ground,
    ``yaw_rad`` its heading; sizes in metres (which ones matter depends on kind):

    - ``sign``: a pole of ``height_m`` carrying a plate ``width_m`` × ``panel_height_m``
      at its top (the second paper's road sign);
    - ``pole``: a cylinder of ``width_m`` diameter and ``height_m``;
    - ``tree``: a trunk plus a crown of ``width_m`` diameter, total ``height_m``;
    - ``wall`` / ``building``: a box ``width_m`` (along its yaw) × ``depth_m`` × ``height_m``;
    - ``parked_truck``: the truck model's shape, parked (not a tracked vehicle).
    """

    kind: str
    x_m: float
    y_m: float
    yaw_rad: float = 0.0
    width_m: float = 1.0
    depth_m: float = 0.3
    height_m: float = 3.0
    panel_height_m: float = 1.0
    color_rgb: tuple[float, float, float] = (0.6, 0.6, 0.6)


@dataclass(frozen=True)
class Lighting:
    """``sun_direction`` is the world direction the sunlight travels (pointing down,
    from the sun into the scene), unit length; intensities are pyrender's units."""

    sun_direction: tuple[float, float, float] = (0.3, 0.4, -0.866)
    sun_intensity: float = 4.0
    ambient: float = 0.35
    sky_color_rgb: tuple[float, float, float] = (0.62, 0.72, 0.85)


@dataclass(frozen=True)
class Waypoint:
    """A point of the path (world metres); ``speed_mps`` optional target speed
    there, ``stop_s`` optional dwell time (the vehicle stops at this waypoint)."""

    x_m: float
    y_m: float
    speed_mps: float | None = None
    stop_s: float = 0.0


@dataclass(frozen=True)
class Trajectory:
    """Waypoints joined by a smooth path; ``speed_mps`` the default cruise speed;
    ``start_s`` when the vehicle enters the world (it leaves at the path's end)."""

    waypoints: tuple[Waypoint, ...]
    speed_mps: float = 10.0
    start_s: float = 0.0
    accel_mps2: float = 2.0


@dataclass(frozen=True)
class VehicleSpec:
    """One scripted vehicle, fully resolved (type, shape, colour, plate decided)."""

    id: int
    vehicle_type: str
    shape: VehicleShape
    color_rgb: tuple[float, float, float]
    plate_text: str
    plate_style: str
    trajectory: Trajectory


@dataclass(frozen=True)
class Scenario:
    """A whole scripted scene, validated and resolved (every random choice made
    from ``seed``)."""

    name: str
    seed: int
    fps: float
    duration_s: float
    width: int
    height: int
    camera: Camera
    road: Road
    lighting: Lighting
    occluders: tuple[Occluder, ...]
    vehicles: tuple[VehicleSpec, ...]
    description: str = ""
    source: str = "<memory>"
    resolved: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def n_frames(self) -> int:
        return int(round(self.duration_s * self.fps))

    def __eq__(self, other: object) -> bool:
        """Equal scenes: every field but ``source`` and ``resolved``."""
        if not isinstance(other, Scenario):
            return NotImplemented
        skip = ("source", "resolved")
        return all(getattr(self, f) == getattr(other, f) for f in self.__dataclass_fields__ if f not in skip)


# ---------------------------------------------------------------------------
# Loading and validation
# ---------------------------------------------------------------------------
# Everything below turns a YAML document (plain data) into a resolved Scenario.
# Every check raises ScenarioError(source, field_path, expected, found); the
# field path is written like ``vehicles[2].trajectory.waypoints[0].x``.

#: Travel directions on the road, as world unit vectors.
DIRECTIONS: dict[str, tuple[float, float]] = {
    "east": (1.0, 0.0), "west": (-1.0, 0.0), "north": (0.0, 1.0), "south": (0.0, -1.0),
}
#: Trajectory shorthands that expand to waypoints on the road.
ROUTE_KINDS = ("straight", "lane_change", "right_turn", "left_turn")

#: Named colours (linear-ish RGB in 0..1) for vehicles and occluders.
COLOR_PALETTE: dict[str, tuple[float, float, float]] = {
    "white": (0.92, 0.92, 0.90), "black": (0.05, 0.05, 0.06), "silver": (0.70, 0.71, 0.73),
    "grey": (0.42, 0.43, 0.45), "red": (0.65, 0.06, 0.06), "blue": (0.10, 0.22, 0.60),
    "dark_blue": (0.05, 0.08, 0.25), "green": (0.10, 0.35, 0.15), "yellow": (0.90, 0.75, 0.10),
    "orange": (0.90, 0.40, 0.05), "brown": (0.35, 0.22, 0.12), "beige": (0.80, 0.74, 0.60),
}
#: How often each paint is drawn for a vehicle with no ``color`` (roughly the world's car fleet).
_PAINT_WEIGHTS: dict[str, float] = {
    "white": 0.22, "black": 0.18, "silver": 0.14, "grey": 0.14, "red": 0.08, "blue": 0.08,
    "dark_blue": 0.04, "green": 0.03, "yellow": 0.02, "orange": 0.02, "brown": 0.02, "beige": 0.03,
}
# Independent random streams of one vehicle: default_rng([seed, vehicle_index, stream]).
_STREAM_SHAPE, _STREAM_COLOR, _STREAM_STYLE, _STREAM_PLATE = 0, 1, 2, 3

# Matched whole (re.fullmatch: a trailing newline is not allowed, as ``$`` would).
_NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")
_PLATE_RE = re.compile(r"[A-Z0-9](?:[A-Z0-9 -]{0,10}[A-Z0-9])?")
_MAX_COORD_M = 10_000.0


@dataclass(frozen=True)
class _SchemaLimits:
    """Sizes the schema allows (docs/scenarios.md, docs/reliability.md "Budgets")."""

    max_vehicles: int = 1000
    max_occluders: int = 1000
    max_waypoints: int = 1000  # per trajectory
    max_path_m: float = 20_000.0  # per trajectory: the sum of the distances between its waypoints
    max_description_chars: int = 1000
    max_vehicle_id: int = 65535  # masks are 16-bit PNGs of the ids
    max_distortion_margin: float = 2.0  # render margin, in image sizes, that lens distortion may need


SCHEMA_LIMITS = _SchemaLimits()

# Occluder size keys each kind takes, with their defaults (metres).
_OCCLUDER_SIZES: dict[str, dict[str, float]] = {
    "sign": {"width_m": 1.2, "depth_m": 0.08, "height_m": 2.8, "panel_height_m": 0.9},
    "pole": {"width_m": 0.3, "height_m": 6.0},
    "tree": {"width_m": 4.0, "height_m": 7.0},
    "wall": {"width_m": 10.0, "depth_m": 0.3, "height_m": 2.5},
    "building": {"width_m": 12.0, "depth_m": 8.0, "height_m": 8.0},
    "parked_truck": {},
}
_OCCLUDER_COLORS: dict[str, tuple[float, float, float]] = {
    "sign": (0.10, 0.30, 0.65), "pole": (0.45, 0.45, 0.47), "tree": (0.18, 0.38, 0.14),
    "wall": (0.70, 0.68, 0.62), "building": (0.72, 0.66, 0.58), "parked_truck": (0.85, 0.85, 0.82),
}

_ROUTE_KEYS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    # kind: (required keys, optional keys)
    "straight": (("direction",), ("lane", "from_m", "to_m")),
    "lane_change": (("direction", "to_lane", "at_m"), ("from_lane", "length_m", "from_m", "to_m")),
    "right_turn": (("from",), ("lane", "to_lane", "radius_m", "turn_speed_mps", "stop_s", "approach_m", "exit_m")),
    "left_turn": (("from",), ("lane", "to_lane", "radius_m", "turn_speed_mps", "stop_s", "approach_m", "exit_m")),
}
_TRAJECTORY_COMMON = ("speed_mps", "start_s", "accel_mps2")


class _Text(str):
    """A ``found`` value shown as is (no quotes) in a ScenarioError message."""

    def __repr__(self) -> str:
        return str(self)


_MISSING = _Text("nothing (the field is missing)")


def _found(value: Any) -> _Text:
    """Describe a wrong value: its short repr and its YAML type."""
    kinds = {str: "a string", bool: "a boolean", int: "an integer", float: "a number", list: "a list",
             dict: "a mapping", type(None): "null"}
    text = _short_repr(value)
    kind = kinds.get(type(value), type(value).__name__)
    hint = ""
    if isinstance(value, str) and len(value) <= 100:
        try:
            float(value)
            hint = "; write numbers unquoted, and exponents with a dot (1.0e3, not 1e3)"
        except ValueError:
            pass
    return _Text(f"{text} ({kind}{hint})")


def _join(path: str, key: str | int) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


class _Reader:
    """Typed, range-checked reads from plain YAML data; every failure names
    ``source`` and the field path."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, path: str, expected: str, found: Any) -> NoReturn:
        raise ScenarioError(self.source, path or "<top level>", expected, found)

    def mapping(self, value: Any, path: str, required: tuple[str, ...] = (),
                optional: tuple[str, ...] = ()) -> dict:
        if not isinstance(value, dict):
            self.fail(path, "a mapping (key: value)", _found(value))
        known = required + optional
        for key in value:
            if not isinstance(key, str):
                self.fail(path, f"string keys (one of {', '.join(known)})", _found(key))
            if key not in known:
                close = difflib.get_close_matches(key, known, n=1) if len(key) < 100 else []
                hint = f"did you mean {close[0]!r}? " if close else ""
                self.fail(_join(path, key), f"a known key ({hint}known: {', '.join(known)})",
                          _Text(f"unknown key {key!r}"))
        for key in required:
            if key not in value:
                self.fail(_join(path, key), "a value (this field is required)", _MISSING)
        return value

    def number(self, value: Any, path: str, *, lo: float | None = None, hi: float | None = None,
               lo_open: bool = False, hi_open: bool = False) -> float:
        expected = "a number" + _range_text(lo, hi, lo_open, hi_open)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(path, expected, _found(value))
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
            self.fail(path, expected, _found(value))
        if lo is not None and value < lo or hi is not None and value > hi:
            self.fail(path, expected, value)
        return int(value)

    def boolean(self, value: Any, path: str) -> bool:
        if not isinstance(value, bool):
            self.fail(path, "true or false", _found(value))
        return value

    def string(self, value: Any, path: str, pattern: re.Pattern | None = None, what: str = "a string",
               max_chars: int | None = None) -> str:
        if not isinstance(value, str) or (pattern is not None and not pattern.fullmatch(value)):
            self.fail(path, what, _found(value))
        if max_chars is not None and len(value) > max_chars:
            self.fail(path, f"{what} of at most {max_chars} characters", _Text(f"{len(value)} characters"))
        return value

    def items(self, value: Any, path: str, what: str, max_items: int, min_items: int = 0) -> list:
        """A list of ``min_items`` to ``max_items`` entries."""
        if not isinstance(value, list) or len(value) < min_items:
            self.fail(path, what, _found(value))
        if len(value) > max_items:
            self.fail(path, f"{what} of at most {max_items} entries", _Text(f"{len(value)} entries"))
        return value

    def choice(self, value: Any, path: str, choices: tuple[str, ...] | list[str]) -> str:
        if not isinstance(value, str) or value not in choices:
            close = difflib.get_close_matches(value, choices, n=1) if isinstance(value, str) and len(value) < 100 else []
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            self.fail(path, f"one of {', '.join(choices)}{hint}", _found(value) if not isinstance(value, str) else value)
        return value

    def vector(self, value: Any, path: str, n: int, *, bound: float = _MAX_COORD_M) -> list[float]:
        if not isinstance(value, list) or len(value) != n:
            self.fail(path, f"a list of {n} numbers", _found(value))
        return [self.number(v, _join(path, i), lo=-bound, hi=bound) for i, v in enumerate(value)]

    def rgb(self, value: Any, path: str) -> tuple[float, float, float]:
        if isinstance(value, str):
            if value not in COLOR_PALETTE:
                close = difflib.get_close_matches(value, list(COLOR_PALETTE), n=1) if len(value) < 100 else []
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                self.fail(path, f"[r, g, b] in 0..1 or a colour name: {', '.join(COLOR_PALETTE)}{hint}", value)
            return COLOR_PALETTE[value]
        if not isinstance(value, list) or len(value) != 3:
            self.fail(path, f"[r, g, b] in 0..1 or a colour name: {', '.join(COLOR_PALETTE)}", _found(value))
        r, g, b = (self.number(v, _join(path, i), lo=0.0, hi=1.0) for i, v in enumerate(value))
        return (r, g, b)


def _range_text(lo, hi, lo_open, hi_open) -> str:
    if lo is not None and hi is not None:
        return f" in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    if lo is not None:
        return f" {'>' if lo_open else '≥'} {lo:g}"
    if hi is not None:
        return f" {'<' if hi_open else '≤'} {hi:g}"
    return ""


# -- road geometry helpers ------------------------------------------------------
def lane_point(road: Road, direction: str, lane: int, along_m: float) -> tuple[float, float]:
    """World (x, y) of the centre of ``lane`` of the carriageway travelling
    ``direction``, at world coordinate ``along_m`` along the road's axis (x for
    east/west, y for north/south).

    Traffic drives on the right: with d the travel direction and r = (d_y, −d_x)
    its right, p = along · axis + o · r with o = road.lane_center_offset_m(lane).
    """
    dx, dy = DIRECTIONS[direction]
    o = road.lane_center_offset_m(lane)
    axis = (1.0, 0.0) if direction in ("east", "west") else (0.0, 1.0)
    # p = along · axis + o · (d_y, −d_x)
    return (along_m * axis[0] + o * dy, along_m * axis[1] - o * dx)


def _straight_waypoints(road, direction, lane, from_m, to_m):
    return [(*lane_point(road, direction, lane, from_m), None, 0.0), (*lane_point(road, direction, lane, to_m), None, 0.0)]


def _lane_change_waypoints(road, direction, from_lane, to_lane, at_m, length_m, from_m, to_m):
    sgn = 1.0 if direction in ("east", "north") else -1.0
    dx, dy = DIRECTIONS[direction]
    axis = (1.0, 0.0) if direction in ("east", "west") else (0.0, 1.0)
    o0, o1 = road.lane_center_offset_m(from_lane), road.lane_center_offset_m(to_lane)
    out = [(*lane_point(road, direction, from_lane, from_m), None, 0.0)]
    # guard points on the old and the new lane keep the spline straight outside the change
    guard0, guard1 = at_m - sgn * length_m / 4, at_m + sgn * 1.25 * length_m
    if sgn * (guard0 - from_m) > 0.5:
        out.append((*lane_point(road, direction, from_lane, guard0), None, 0.0))
    for u in np.linspace(0.0, 1.0, 7):
        # lateral offset o(u) = o₀ + (o₁ − o₀)(1 − cos πu)/2: no lateral speed at either end
        o = o0 + (o1 - o0) * (1 - math.cos(math.pi * u)) / 2
        a = at_m + sgn * u * length_m
        out.append((a * axis[0] + o * dy, a * axis[1] - o * dx, None, 0.0))
    if sgn * (to_m - guard1) > 0.5:
        out.append((*lane_point(road, direction, to_lane, guard1), None, 0.0))
    out.append((*lane_point(road, direction, to_lane, to_m), None, 0.0))
    return out


def _turn_geometry(road: Road, came_from: str, turn: str, lane: int, to_lane: int, radius_m: float | None):
    """Directions, corner and fillet of a 90° turn at the intersection's centre."""
    fx, fy = DIRECTIONS[came_from]
    d_in = np.array([-fx, -fy])  # travelling away from where it came from
    r_in = np.array([d_in[1], -d_in[0]])  # right of d_in
    d_out = r_in.copy() if turn == "right_turn" else -r_in
    r_out = np.array([d_out[1], -d_out[0]])
    a, b = road.lane_center_offset_m(lane), road.lane_center_offset_m(to_lane)
    # incoming lane a r_in + λ d_in meets outgoing lane b r_out + μ d_out at
    # λ_X = b (r_out · d_in), μ_X = a (r_in · d_out)
    lam_x, mu_x = b * float(r_out @ d_in), a * float(r_in @ d_out)
    corner = a * r_in + lam_x * d_in
    if radius_m is None:
        H = road.half_width_m
        radius_m = max(H - max(a, b), road.lane_width_m) if turn == "right_turn" else H
    return d_in, r_in, d_out, r_out, a, b, lam_x, mu_x, corner, radius_m


def _turn_stop_lambda(road: Road, lam_t1: float) -> float:
    """Where a turning vehicle waits: its reference point 3 m before the crossing
    road (its front about at the stop line), and before the arc begins."""
    return min(-(road.half_width_m + 3.0), lam_t1 - 2.0)


def _turn_waypoints(road, came_from, turn, lane, to_lane, radius_m, turn_speed, cruise, stop_s, approach_m, exit_m):
    d_in, r_in, d_out, r_out, a, b, lam_x, mu_x, X, r = _turn_geometry(road, came_from, turn, lane, to_lane, radius_m)
    lam_t1, mu_t2 = lam_x - r, mu_x + r
    out = [(*(a * r_in - approach_m * d_in), None, 0.0)]
    last = -approach_m
    if stop_s > 0:
        last = _turn_stop_lambda(road, lam_t1)
        out.append((*(a * r_in + last * d_in), None, float(stop_s)))
    # guard points on the straights, spaced like the arc's points, keep the spline
    # from overshooting where the straights meet the arc
    for g in (8.0, 4.0, 2.0, 1.0, 0.5):
        if lam_t1 - g > last + 0.5:
            out.append((*(a * r_in + (lam_t1 - g) * d_in), None, 0.0))
    # fillet: T₁ = X − r d_in, T₂ = X + r d_out, centre C = X − r d_in + r d_out;
    # p(θ) = C + r (−d_out cos θ + d_in sin θ), θ ∈ [0, π/2]
    C = X - r * d_in + r * d_out
    thetas = np.linspace(0.0, math.pi / 2, max(4, int(math.ceil(r * math.pi / 2 / 0.5))) + 1)
    for k, th in enumerate(thetas):
        p = C + r * (-d_out * math.cos(th) + d_in * math.sin(th))
        # the turn speed holds from T₁; the cruise speed comes back from T₂
        speed = turn_speed if k == 0 else (cruise if k == len(thetas) - 1 else None)
        out.append((p[0], p[1], speed, 0.0))
    for g in (0.5, 1.0, 2.0, 4.0, 8.0):
        if mu_t2 + g < exit_m - 0.5:
            out.append((*(b * r_out + (mu_t2 + g) * d_out), None, 0.0))
    out.append((*(b * r_out + exit_m * d_out), None, 0.0))
    return [(float(x), float(y), v, s) for x, y, v, s in out]


# -- the parser -----------------------------------------------------------------
_TOP_REQUIRED = ("name", "duration_s", "camera", "vehicles")
_TOP_OPTIONAL = ("description", "seed", "fps", "resolution", "road", "lighting", "occluders")
_MAX_SEED = 2 ** 63 - 1


def scenario_from_dict(data: Any, source: str = "<memory>", seed: int | None = None) -> Scenario:
    """Validate and resolve a scenario given as plain data (what the YAML holds).

    Parameters
    ----------
    data : the document (a mapping); see docs/scenarios.md
    source : named in every error message (the file's path)
    seed : overrides the document's ``seed``

    Returns
    -------
    The resolved :class:`Scenario`; its ``resolved`` is a JSON-serialisable dict
    with every default and random choice written out, which loads back to an
    equal Scenario.

    Raises
    ------
    ScenarioError : naming ``source``, the field path, what was expected and found
    """
    r = _Reader(source)
    if data is None:
        r.fail("", "a mapping of scenario fields (name, duration_s, camera, vehicles, ...)", _Text("an empty document"))
    top = r.mapping(data, "", _TOP_REQUIRED, _TOP_OPTIONAL)
    name = r.string(top["name"], "name", _NAME_RE, "a name of 1–64 letters, digits, '_', '-', '.' (starting "
                    "with a letter or digit)")
    description = r.string(top.get("description", ""), "description",
                           max_chars=SCHEMA_LIMITS.max_description_chars)
    if seed is not None:  # the caller's override (synth render --seed) is checked like the file's key
        seed = r.integer(int(seed) if isinstance(seed, np.integer) else seed, "--seed", lo=0, hi=_MAX_SEED)
    else:
        seed = r.integer(top.get("seed", 0), "seed", lo=0, hi=_MAX_SEED)
    fps = r.number(top.get("fps", 30), "fps", lo=0.0, hi=240.0, lo_open=True)
    duration_s = r.number(top["duration_s"], "duration_s", lo=0.0, hi=3600.0, lo_open=True)
    if round(duration_s * fps) < 1:
        r.fail("duration_s", f"at least one frame (≥ {1 / fps:g} s at {fps:g} fps)", duration_s)
    res = top.get("resolution", [640, 480])
    if not isinstance(res, list) or len(res) != 2:
        r.fail("resolution", "[width, height] in pixels", _found(res))
    width = r.integer(res[0], "resolution[0]", lo=16, hi=8192)
    height = r.integer(res[1], "resolution[1]", lo=16, hi=8192)
    for i, v in enumerate((width, height)):
        if v % 2:  # H.264 in yuv420p halves the chroma
            r.fail(f"resolution[{i}]", "an even number of pixels (H.264 video)", v)

    road, road_out = _parse_road(r, top.get("road", {}), "road")
    camera, camera_out = _parse_camera(r, top["camera"], "camera", width, height)
    lighting, lighting_out = _parse_lighting(r, top.get("lighting", {}), "lighting")
    occ_in = r.items(top.get("occluders", []), "occluders", "a list of occluders", SCHEMA_LIMITS.max_occluders)
    occ_parsed = [_parse_occluder(r, o, _join("occluders", i)) for i, o in enumerate(occ_in)]
    veh_in = r.items(top["vehicles"], "vehicles", "a list of vehicles", SCHEMA_LIMITS.max_vehicles)
    vehicles, vehicles_out = _parse_vehicles(r, veh_in, seed, road)

    resolved = _plain({
        "name": name, "description": description, "seed": seed, "fps": fps, "duration_s": duration_s,
        "resolution": [width, height], "camera": camera_out, "road": road_out, "lighting": lighting_out,
        "occluders": [o for _, o in occ_parsed], "vehicles": vehicles_out,
    })
    return Scenario(name=name, seed=seed, fps=fps, duration_s=duration_s, width=width, height=height,
                    camera=camera, road=road, lighting=lighting, occluders=tuple(o for o, _ in occ_parsed),
                    vehicles=tuple(vehicles), description=description, source=source, resolved=resolved)


def _plain(value: Any) -> Any:
    """Plain Python data (dict, list, str, int, float, bool, None): numpy scalars
    become floats and ints, so the resolved dict dumps as JSON and as safe YAML."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    return value


def _parse_road(r: _Reader, data: Any, path: str) -> tuple[Road, dict]:
    m = r.mapping(data, path, (), ("kind", "lanes_per_direction", "lane_width_m", "length_m", "shoulder_m"))
    d = Road()
    out = {
        "kind": r.choice(m.get("kind", d.kind), _join(path, "kind"), ROAD_KINDS),
        "lanes_per_direction": r.integer(m.get("lanes_per_direction", d.lanes_per_direction),
                                         _join(path, "lanes_per_direction"), lo=1, hi=6),
        "lane_width_m": r.number(m.get("lane_width_m", d.lane_width_m), _join(path, "lane_width_m"), lo=2.0, hi=6.0),
        "length_m": r.number(m.get("length_m", d.length_m), _join(path, "length_m"), lo=20.0, hi=5000.0),
        "shoulder_m": r.number(m.get("shoulder_m", d.shoulder_m), _join(path, "shoulder_m"), lo=0.0, hi=20.0),
    }
    road = Road(**out)
    if road.length_m / 2 < road.half_width_m + 10.0:
        r.fail(_join(path, "length_m"), f"a road longer than its width plus 20 m (≥ {2 * road.half_width_m + 20:g})",
               road.length_m)
    return road, out


def _parse_camera(r: _Reader, data: Any, path: str, width: int, height: int) -> tuple[Camera, dict]:
    intr = ("fx", "fy", "cx", "cy")
    m = r.mapping(data, path, ("position", "look_at"), ("hfov_deg", "K", *intr, "dist", "up"))
    position = r.vector(m["position"], _join(path, "position"), 3)
    look_at = r.vector(m["look_at"], _join(path, "look_at"), 3)
    up = r.vector(m.get("up", [0.0, 0.0, 1.0]), _join(path, "up"), 3)
    dist = r.vector(m.get("dist", [0.0] * 5), _join(path, "dist"), 5, bound=100.0)
    given = [k for k in intr if k in m]
    forms = ("hfov_deg" in m) + ("K" in m) + bool(given)
    if forms != 1:
        present = [k for k in ("hfov_deg", "K", *intr) if k in m]
        r.fail(path, "exactly one of hfov_deg, K, or all of fx, fy, cx, cy",
               _Text(f"keys {present}" if present else "none of them"))
    if "hfov_deg" in m:
        hfov = r.number(m["hfov_deg"], _join(path, "hfov_deg"), lo=0.0, hi=180.0, lo_open=True, hi_open=True)
        K = intrinsics_from_fov(width, height, hfov)
    elif "K" in m:
        rows = m["K"]
        if not isinstance(rows, list) or len(rows) != 3:
            r.fail(_join(path, "K"), "a 3×3 matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]", _found(rows))
        K = np.array([r.vector(row, _join(_join(path, "K"), i), 3, bound=1e6) for i, row in enumerate(rows)])
    else:
        missing = [k for k in intr if k not in m]
        if missing:
            r.fail(_join(path, missing[0]), "all four of fx, fy, cx, cy", _MISSING)
        fx, fy = (r.number(m[k], _join(path, k), lo=0.0, hi=1e6, lo_open=True) for k in ("fx", "fy"))
        cx, cy = (r.number(m[k], _join(path, k), lo=-1e6, hi=1e6) for k in ("cx", "cy"))
        K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
    view = np.subtract(look_at, position)
    if np.linalg.norm(view) < 1e-6:
        r.fail(_join(path, "look_at"), "a point other than camera.position", look_at)
    if np.linalg.norm(up) < 1e-9:
        r.fail(_join(path, "up"), "a non-zero direction", up)
    if np.linalg.norm(np.cross(view / np.linalg.norm(view), np.divide(up, np.linalg.norm(up)))) < 1e-6:
        r.fail(_join(path, "look_at"), f"a viewing direction not parallel to camera.up = {up} (a camera looking "
               "straight down or up needs another 'up', e.g. up: [0, 1, 0])", look_at)
    try:
        camera = Camera.look_at(position, look_at, width, height, K=K, dist=np.array(dist), up_world=up)
    except CameraError as exc:
        text = str(exc)
        sub = "K" if "'K'" in text else ("dist" if "'dist'" in text else "")
        r.fail(_join(path, sub) if sub else path, f"a valid camera ({text})", _Text("the values above"))
    if camera.has_distortion:
        _check_distortion(r, camera, _join(path, "dist"), dist)
    out = {"position": position, "look_at": look_at, "up": up, "K": [[float(v) for v in row] for row in K],
           "dist": dist}
    return camera, out


def _check_distortion(r: _Reader, camera: Camera, path: str, dist: list[float]) -> None:
    """The renderer draws a pinhole image on a canvas enlarged by the margin the
    distortion needs (synth.lens) and resamples it: the distortion must be
    invertible over the image and the margin at most ``max_distortion_margin``
    image sizes.  Checked on the image's border and a 65 × 65 grid inside (the
    whole image is checked again when rendering)."""
    W, H = camera.width, camera.height
    u = np.linspace(0.0, W - 1.0, min(W, 257))
    v = np.linspace(0.0, H - 1.0, min(H, 257))
    border = np.concatenate([np.stack([u, np.zeros_like(u)], -1), np.stack([u, np.full_like(u, H - 1.0)], -1),
                             np.stack([np.zeros_like(v), v], -1), np.stack([np.full_like(v, W - 1.0), v], -1)])
    gu, gv = np.meshgrid(np.linspace(0.0, W - 1.0, 65), np.linspace(0.0, H - 1.0, 65))
    uv = np.concatenate([border, np.stack([gu.ravel(), gv.ravel()], -1)])
    with np.errstate(all="ignore"):
        xy = camera.undistort_pixels(uv)
        K = camera.K
        # pinhole pixels the output pixels look at: u_r = fx x + s y + cx, v_r = fy y + cy
        ur = K[0, 0] * xy[:, 0] + K[0, 1] * xy[:, 1] + K[0, 2]
        vr = K[1, 1] * xy[:, 1] + K[1, 2]
        # and back: distort(undistort(uv)) must give uv again
        back = camera.distort_normalized(xy)
        ub = K[0, 0] * back[:, 0] + K[0, 1] * back[:, 1] + K[0, 2]
        vb = K[1, 1] * back[:, 1] + K[1, 2]
    expected = (f"a lens distortion the renderer can invert over the image, with a render margin of at most "
                f"{SCHEMA_LIMITS.max_distortion_margin:g}× the image size")
    if not (np.all(np.isfinite(ur)) and np.all(np.isfinite(vr))
            and np.all(np.abs(ub - uv[:, 0]) < 0.01) and np.all(np.abs(vb - uv[:, 1]) < 0.01)):
        r.fail(path, expected, _Text(f"{_short_repr(dist)}: not invertible at some pixels"))
    mx = max(0.0, -float(ur.min()), float(ur.max()) - (W - 1))
    my = max(0.0, -float(vr.min()), float(vr.max()) - (H - 1))
    lim = SCHEMA_LIMITS.max_distortion_margin
    if mx > lim * W - 2 or my > lim * H - 2:
        r.fail(path, expected, _Text(f"{_short_repr(dist)}: it needs a margin of {mx:.0f}×{my:.0f} px around "
                                     f"{W}×{H}"))


def _parse_lighting(r: _Reader, data: Any, path: str) -> tuple[Lighting, dict]:
    m = r.mapping(data, path, (), ("sun_direction", "sun_intensity", "ambient", "sky_color"))
    d = Lighting()
    sun = np.array(r.vector(m.get("sun_direction", list(d.sun_direction)), _join(path, "sun_direction"), 3))
    norm = float(np.linalg.norm(sun))
    if norm < 1e-9:
        r.fail(_join(path, "sun_direction"), "a non-zero direction", sun.tolist())
    if abs(norm - 1.0) > 1e-9:
        # d̂ = d / ‖d‖ (kept as given when already unit, so a resolved file reloads bit-identical)
        sun = sun / norm
    if sun[2] >= -1e-6:
        r.fail(_join(path, "sun_direction"), "a direction pointing down (z < 0): the way the sunlight travels",
               m.get("sun_direction", list(d.sun_direction)))
    out = {
        "sun_direction": [float(v) for v in sun],
        "sun_intensity": r.number(m.get("sun_intensity", d.sun_intensity), _join(path, "sun_intensity"), lo=0.0,
                                  hi=1000.0),
        "ambient": r.number(m.get("ambient", d.ambient), _join(path, "ambient"), lo=0.0, hi=1.0),
        "sky_color": list(r.rgb(m.get("sky_color", list(d.sky_color_rgb)), _join(path, "sky_color"))),
    }
    return Lighting(sun_direction=tuple(out["sun_direction"]), sun_intensity=out["sun_intensity"],
                    ambient=out["ambient"], sky_color_rgb=tuple(out["sky_color"])), out


def _parse_occluder(r: _Reader, data: Any, path: str) -> tuple[Occluder, dict]:
    if not isinstance(data, dict):
        r.fail(path, "a mapping with kind, position, ...", _found(data))
    if "kind" not in data:
        r.fail(_join(path, "kind"), f"one of {', '.join(OCCLUDER_KINDS)} (this field is required)", _MISSING)
    kind = r.choice(data["kind"], _join(path, "kind"), OCCLUDER_KINDS)
    sizes = _OCCLUDER_SIZES[kind]
    m = r.mapping(data, path, ("kind", "position"), ("yaw_deg", "color", *sizes))
    x, y = r.vector(m["position"], _join(path, "position"), 2)
    yaw_deg = r.number(m.get("yaw_deg", 0.0), _join(path, "yaw_deg"), lo=-360.0, hi=360.0)
    color = r.rgb(m.get("color", list(_OCCLUDER_COLORS[kind])), _join(path, "color"))
    size = {k: r.number(m.get(k, v), _join(path, k), lo=0.0, hi=500.0, lo_open=True) for k, v in sizes.items()}
    if kind == "sign" and size["panel_height_m"] >= size["height_m"]:
        r.fail(_join(path, "panel_height_m"), f"less than height_m = {size['height_m']:g} (the panel sits on the pole)",
               size["panel_height_m"])
    out = {"kind": kind, "position": [x, y], "yaw_deg": yaw_deg, **size, "color": list(color)}
    if kind == "parked_truck":
        t = preset("truck")
        dims = {"width_m": t.length, "depth_m": t.width, "height_m": t.clearance + t.roof_height, "panel_height_m": 0.0}
    else:
        dims = {"width_m": size["width_m"], "depth_m": size.get("depth_m", size["width_m"]),
                "height_m": size["height_m"], "panel_height_m": size.get("panel_height_m", 0.0)}
    occ = Occluder(kind=kind, x_m=x, y_m=y, yaw_rad=math.radians(yaw_deg), color_rgb=color, **dims)
    return occ, out


def _parse_vehicles(r: _Reader, items: list, seed: int, road: Road) -> tuple[list[VehicleSpec], list[dict]]:
    """Vehicles in order; random choices from default_rng([seed, index, stream])."""
    parsed = []
    ids: dict[int, int] = {}
    given_plates: dict[str, int] = {}
    for i, item in enumerate(items):
        path = _join("vehicles", i)
        m = r.mapping(item, path, ("type", "trajectory"),
                      ("id", "shape", "random_shape", "color", "plate", "plate_style"))
        vtype = r.choice(m["type"], _join(path, "type"), VEHICLE_TYPES)
        vid = r.integer(m["id"], _join(path, "id"), lo=1, hi=SCHEMA_LIMITS.max_vehicle_id) if "id" in m else i + 1
        if vid in ids:
            r.fail(_join(path, "id"), f"an id unique in the scenario (vehicles[{ids[vid]}] has id {vid})", vid)
        ids[vid] = i
        random_shape = r.boolean(m.get("random_shape", False), _join(path, "random_shape"))
        shape = _parse_shape(r, m.get("shape", {}), _join(path, "shape"), vtype, random_shape,
                             np.random.default_rng([seed, i, _STREAM_SHAPE]))
        if "color" in m:
            color = r.rgb(m["color"], _join(path, "color"))
        else:
            names = list(_PAINT_WEIGHTS)
            w = np.array([_PAINT_WEIGHTS[n] for n in names])
            color = COLOR_PALETTE[names[np.random.default_rng([seed, i, _STREAM_COLOR]).choice(len(names), p=w / w.sum())]]
        if "plate_style" in m:
            style = r.choice(m["plate_style"], _join(path, "plate_style"), PLATE_STYLES)
        else:
            style = PLATE_STYLES[np.random.default_rng([seed, i, _STREAM_STYLE]).integers(len(PLATE_STYLES))]
        plate = None
        if "plate" in m:
            plate = r.string(m["plate"], _join(path, "plate"), _PLATE_RE,
                             "a plate text of 1–12 characters A–Z, 0–9, space, '-' (not at the ends)")
            if plate in given_plates:
                r.fail(_join(path, "plate"), f"a plate unique in the scenario (vehicles[{given_plates[plate]}] has it too)",
                       plate)
            given_plates[plate] = i
        trajectory, traj_out = _parse_trajectory(r, m["trajectory"], _join(path, "trajectory"), road)
        parsed.append([vid, vtype, shape, color, plate, style, trajectory, traj_out])
    # Generated plates come second, re-drawn (from the vehicle's own stream) on a collision.
    used = set(given_plates)
    for i, p in enumerate(parsed):
        if p[4] is None:
            rng = np.random.default_rng([seed, i, _STREAM_PLATE])
            for _ in range(1000):
                text = random_plate_text(rng, p[5])
                if text not in used:
                    break
            else:  # pragma: no cover - 23² · 10⁴ texts per style
                r.fail(_join(_join("vehicles", i), "plate"), "a free plate text", _Text("none left after 1000 draws"))
            p[4] = text
            used.add(text)
    specs, outs = [], []
    for vid, vtype, shape, color, plate, style, trajectory, traj_out in parsed:
        specs.append(VehicleSpec(id=vid, vehicle_type=vtype, shape=shape, color_rgb=tuple(color), plate_text=plate,
                                 plate_style=style, trajectory=trajectory))
        outs.append({"id": vid, "type": vtype, "random_shape": False, "shape": shape.as_dict(), "color": list(color),
                     "plate": plate, "plate_style": style, "trajectory": traj_out})
    return specs, outs


_SHAPE_ERROR_RE = re.compile(r"shape parameter '(\w+)': expected (.*), found (.*)$")


def _parse_shape(r: _Reader, data: Any, path: str, vtype: str, random_shape: bool,
                 rng: np.random.Generator) -> VehicleShape:
    m = r.mapping(data, path, (), SHAPE_PARAMETERS)
    overrides = {k: r.number(v, _join(path, k), lo=-50.0, hi=50.0) for k, v in m.items()}
    base = sample_shape(vtype, rng) if random_shape else preset(vtype)
    try:
        return base.replace(**overrides)
    except ShapeError as exc:
        hit = _SHAPE_ERROR_RE.match(str(exc))
        if hit is None:  # pragma: no cover - every ShapeError of replace() names its parameter
            r.fail(path, "a valid shape", _Text(str(exc)))
        param, expected, found = hit.groups()
        given = f" (overrides: {', '.join(f'{k} = {v:g}' for k, v in overrides.items())})" if overrides else ""
        r.fail(_join(path, param), f"{expected} for a valid {vtype} shape{given}", _Text(found))


def _parse_trajectory(r: _Reader, data: Any, path: str, road: Road) -> tuple[Trajectory, dict]:
    if not isinstance(data, dict):
        r.fail(path, "a mapping with waypoints (or route) and speed_mps, start_s, accel_mps2", _found(data))
    if "route" in data and "waypoints" in data:
        r.fail(_join(path, "route"), "either route or waypoints, not both", _Text("both"))
    d = Trajectory(waypoints=())
    if "route" in data:
        kind = r.choice(data["route"], _join(path, "route"), ROUTE_KINDS)
        req, opt = _ROUTE_KEYS[kind]
        m = r.mapping(data, path, ("route", *req), (*_TRAJECTORY_COMMON, *opt))
    else:
        m = r.mapping(data, path, ("waypoints",), _TRAJECTORY_COMMON)
    speed = r.number(m.get("speed_mps", d.speed_mps), _join(path, "speed_mps"), lo=0.0, hi=70.0, lo_open=True)
    start = r.number(m.get("start_s", d.start_s), _join(path, "start_s"), lo=0.0, hi=1e5)
    accel = r.number(m.get("accel_mps2", d.accel_mps2), _join(path, "accel_mps2"), lo=0.0, hi=20.0, lo_open=True)
    if "route" in m:
        points = _parse_route(r, m, path, road, speed)
        wp_path = _join(path, "route")
    else:
        items = r.items(m["waypoints"], _join(path, "waypoints"), "a list of at least 2 waypoints",
                        SCHEMA_LIMITS.max_waypoints, min_items=2)
        points = [_parse_waypoint(r, w, _join(_join(path, "waypoints"), k), road) for k, w in enumerate(items)]
        wp_path = _join(path, "waypoints")
    for k in range(1, len(points)):
        gap = math.hypot(points[k][0] - points[k - 1][0], points[k][1] - points[k - 1][1])
        if gap < 0.05:
            r.fail(_join(wp_path, k), "a point at least 0.05 m from the previous waypoint",
                   [points[k][0], points[k][1]])
    # The path is sampled every 5 cm (synth.motion): its length bounds the samples, and so the memory.
    length_m = sum(math.hypot(points[k][0] - points[k - 1][0], points[k][1] - points[k - 1][1])
                   for k in range(1, len(points)))
    if length_m > SCHEMA_LIMITS.max_path_m:
        r.fail(wp_path, f"a path of at most {SCHEMA_LIMITS.max_path_m:g} m (the sum of the distances between the "
               "waypoints)", _Text(f"{length_m:.6g} m"))
    waypoints = tuple(Waypoint(x_m=x, y_m=y, speed_mps=v, stop_s=s) for x, y, v, s in points)
    try:  # the motion must build; the checks above make this a safety net
        PathMotion(np.array([p[:2] for p in points]), speed_mps=speed, start_s=start, accel_mps2=accel,
                   waypoint_speeds_mps=[p[2] for p in points], stop_s=[p[3] for p in points])
    except MotionError as exc:  # pragma: no cover
        r.fail(wp_path, "waypoints a vehicle can follow", _Text(str(exc)))
    out = {"waypoints": [{"x": x, "y": y, "speed_mps": v, "stop_s": s} for x, y, v, s in points],
           "speed_mps": speed, "start_s": start, "accel_mps2": accel}
    return Trajectory(waypoints=waypoints, speed_mps=speed, start_s=start, accel_mps2=accel), out


def _parse_waypoint(r: _Reader, w: Any, path: str, road: Road) -> tuple[float, float, float | None, float]:
    if isinstance(w, list):
        if len(w) != 2:
            r.fail(path, "[x, y] or a mapping {x, y, speed_mps, stop_s} or {direction, lane, at_m}", _found(w))
        x, y = r.vector(w, path, 2)
        return x, y, None, 0.0
    if not isinstance(w, dict):
        r.fail(path, "[x, y] or a mapping {x, y, speed_mps, stop_s} or {direction, lane, at_m}", _found(w))
    extra = ("speed_mps", "stop_s")
    if "direction" in w or "lane" in w or "at_m" in w:
        m = r.mapping(w, path, ("direction", "at_m"), ("lane", *extra))
        direction = _parse_direction(r, m["direction"], _join(path, "direction"), road)
        lane = _parse_lane(r, m.get("lane", 0), _join(path, "lane"), road)
        half = road.length_m / 2
        at = r.number(m["at_m"], _join(path, "at_m"), lo=-half, hi=half)
        x, y = lane_point(road, direction, lane, at)
    else:
        m = r.mapping(w, path, ("x", "y"), extra)
        x = r.number(m["x"], _join(path, "x"), lo=-_MAX_COORD_M, hi=_MAX_COORD_M)
        y = r.number(m["y"], _join(path, "y"), lo=-_MAX_COORD_M, hi=_MAX_COORD_M)
    v = m.get("speed_mps")
    v = None if v is None else r.number(v, _join(path, "speed_mps"), lo=0.0, hi=70.0, lo_open=True)
    s = r.number(m.get("stop_s", 0.0), _join(path, "stop_s"), lo=0.0, hi=1e4)
    return x, y, v, s


def _parse_direction(r: _Reader, value: Any, path: str, road: Road) -> str:
    direction = r.choice(value, path, tuple(DIRECTIONS))
    if road.kind == "straight" and direction in ("north", "south"):
        r.fail(path, "east or west (the straight road runs along x; north and south need road.kind: intersection)",
               direction)
    return direction


def _parse_lane(r: _Reader, value: Any, path: str, road: Road) -> int:
    return r.integer(value, path, lo=0, hi=road.lanes_per_direction - 1)


def _parse_route(r: _Reader, m: dict, path: str, road: Road, cruise: float) -> list:
    kind = m["route"]
    half = road.length_m / 2
    if kind in ("straight", "lane_change"):
        direction = _parse_direction(r, m["direction"], _join(path, "direction"), road)
        sgn = 1.0 if direction in ("east", "north") else -1.0
        from_m = r.number(m.get("from_m", -sgn * half), _join(path, "from_m"), lo=-half, hi=half)
        to_m = r.number(m.get("to_m", sgn * half), _join(path, "to_m"), lo=-half, hi=half)
        if sgn * (to_m - from_m) < 1.0:
            r.fail(_join(path, "to_m"), f"a point at least 1 m beyond from_m = {from_m:g}, going {direction}", to_m)
        if kind == "straight":
            lane = _parse_lane(r, m.get("lane", 0), _join(path, "lane"), road)
            return _straight_waypoints(road, direction, lane, from_m, to_m)
        from_lane = _parse_lane(r, m.get("from_lane", 0), _join(path, "from_lane"), road)
        to_lane = _parse_lane(r, m["to_lane"], _join(path, "to_lane"), road)
        if to_lane == from_lane:
            r.fail(_join(path, "to_lane"), f"a lane other than from_lane = {from_lane}", to_lane)
        length = r.number(m.get("length_m", 30.0), _join(path, "length_m"), lo=5.0, hi=500.0)
        at = r.number(m["at_m"], _join(path, "at_m"), lo=-half, hi=half)
        if sgn * (at - from_m) < 1.0 or sgn * (to_m - (at + sgn * length)) < 1.0:
            r.fail(_join(path, "at_m"), f"a start of the change with room for length_m = {length:g} between "
                   f"from_m = {from_m:g} and to_m = {to_m:g}", at)
        return _lane_change_waypoints(road, direction, from_lane, to_lane, at, length, from_m, to_m)
    # right_turn / left_turn
    if road.kind != "intersection":
        r.fail(_join(path, "route"), "straight or lane_change (turns need road.kind: intersection)", kind)
    came_from = r.choice(m["from"], _join(path, "from"), tuple(DIRECTIONS))
    default_lane = road.lanes_per_direction - 1 if kind == "right_turn" else 0
    lane = _parse_lane(r, m.get("lane", default_lane), _join(path, "lane"), road)
    to_lane = _parse_lane(r, m.get("to_lane", lane), _join(path, "to_lane"), road)
    radius = None if "radius_m" not in m else r.number(m["radius_m"], _join(path, "radius_m"), lo=1.0, hi=100.0)
    turn_speed = r.number(m.get("turn_speed_mps", min(cruise, 6.0)), _join(path, "turn_speed_mps"), lo=0.0, hi=70.0,
                          lo_open=True)
    stop_s = r.number(m.get("stop_s", 0.0), _join(path, "stop_s"), lo=0.0, hi=1e4)
    approach = r.number(m.get("approach_m", half), _join(path, "approach_m"), lo=0.0, hi=half, lo_open=True)
    exit_m = r.number(m.get("exit_m", half), _join(path, "exit_m"), lo=0.0, hi=half, lo_open=True)
    *_, lam_x, mu_x, _, rad = _turn_geometry(road, came_from, kind, lane, to_lane, radius)
    lam_t1, mu_t2 = lam_x - rad, mu_x + rad
    first = _turn_stop_lambda(road, lam_t1) if stop_s > 0 else lam_t1
    if -approach > first - 1.0:
        r.fail(_join(path, "approach_m"), f"a start more than {1.0 - first:g} m before the centre (the turn"
               f"{' and the stop' if stop_s > 0 else ''} begins {-first:g} m before it)", approach)
    if exit_m < mu_t2 + 1.0:
        r.fail(_join(path, "exit_m"), f"an end more than {mu_t2 + 1.0:g} m past the centre (the turn ends {mu_t2:g} m "
               "past it)", exit_m)
    return _turn_waypoints(road, came_from, kind, lane, to_lane, radius, turn_speed, cruise, stop_s, approach, exit_m)


# -- files ------------------------------------------------------------------------
def _read_yaml(path: Path, limits: YamlLimits = DEFAULT_YAML_LIMITS) -> Any:
    """The document of a scenario file, read within ``limits`` (synth.safe_yaml):
    size first, then nodes, aliases, depth and scalars while composing."""
    import stat

    source = str(path)
    try:
        with open(path, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
                raise ScenarioError(source, "<file>", "a regular scenario file", _Text("a device, pipe or socket"))
            raw = fh.read(limits.max_bytes + 1)
    except FileNotFoundError:
        raise ScenarioError(source, "<file>", "an existing scenario file", _Text("no such file")) from None
    except IsADirectoryError:
        raise ScenarioError(source, "<file>", "a scenario file", _Text("a directory")) from None
    except OSError as exc:
        raise ScenarioError(source, "<file>", "a readable file", _Text(exc.strerror or str(exc))) from None
    if len(raw) > limits.max_bytes:
        raise ScenarioError(source, "<file>", f"a scenario file of at most {limits.max_bytes} bytes",
                            _Text(f"{os.path.getsize(path)} bytes"))
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(source, "<file>", "UTF-8 text", _Text(f"undecodable byte at offset {exc.start}")) from None
    try:
        return load_bounded(text, limits)
    except YamlLimitError as exc:
        mark = exc.problem_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else "<yaml>"
        raise ScenarioError(source, where, exc.expected, _Text(exc.found)) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else "<yaml>"
        problem = " ".join(p for p in (exc.context, exc.problem) if p)
        raise ScenarioError(source, where, "valid YAML of plain data", _Text(problem)) from None
    except yaml.YAMLError as exc:
        raise ScenarioError(source, "<yaml>", "valid YAML of plain data", _Text(str(exc))) from None


def load_scenario(path: str | Path, seed: int | None = None) -> Scenario:
    """Load, validate and resolve a scenario file.

    Parameters
    ----------
    path : a YAML file (docs/scenarios.md)
    seed : overrides the file's ``seed``

    Raises
    ------
    ScenarioError : a missing or unreadable file, invalid YAML (with its line), or
        any invalid field (with its path); the message says all of it.
    """
    path = Path(path)
    return scenario_from_dict(_read_yaml(path), source=str(path), seed=seed)


def list_scenarios(directory: str | Path) -> list[tuple[Path, str, str]]:
    """``(path, name, description)`` of every ``*.yaml`` scenario in ``directory``,
    sorted by file name; each is fully validated (a broken one raises)."""
    out = []
    for path in sorted(Path(directory).glob("*.yaml")):
        sc = load_scenario(path)
        out.append((path, sc.name, sc.description))
    return out
