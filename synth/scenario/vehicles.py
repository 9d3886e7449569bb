"""Reading the ``vehicles`` of a scenario: type, id, shape, colour, plate and
trajectory (waypoints or a route), every random choice from
:mod:`synth.scenario.draws`."""
from __future__ import annotations

import math
import re
from dataclasses import replace
from typing import Any

import numpy as np

from ..motion import MotionError, PathMotion
from ..plates import PLATE_STYLES
from ..vehicle import SHAPE_PARAMETERS, VEHICLE_TYPES, ShapeError, VehicleShape, preset
from . import draws
from .errors import Verbatim, describe_found
from .model import DIRECTIONS, ROUTE_KINDS, Road, Trajectory, VehicleSpec, Waypoint
from .reader import MAX_COORD_M, SCHEMA_LIMITS, FieldReader, join_path
from .routes import lane_change_route, lane_point, straight_route, turn_geometry, turn_route, turn_stop_lambda

__all__ = ["read_vehicles", "read_vehicle", "read_shape", "read_trajectory", "read_waypoint", "read_route"]

# Matched whole (re.fullmatch: a trailing newline is not allowed, as ``$`` would).
_PLATE_RE = re.compile(r"[A-Z0-9](?:[A-Z0-9 -]{0,10}[A-Z0-9])?")
_SHAPE_ERROR_RE = re.compile(r"shape parameter '(\w+)': expected (.*), found (.*)$")
#: ``plate_text`` of a vehicle read whose plate is still to be drawn (a given plate is never empty).
_TO_DRAW = ""

_ROUTE_KEYS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    # kind: (required keys, optional keys)
    "straight": (("direction",), ("lane", "from_m", "to_m")),
    "lane_change": (("direction", "to_lane", "at_m"), ("from_lane", "length_m", "from_m", "to_m")),
    "right_turn": (("from",), ("lane", "to_lane", "radius_m", "turn_speed_mps", "stop_s", "approach_m", "exit_m")),
    "left_turn": (("from",), ("lane", "to_lane", "radius_m", "turn_speed_mps", "stop_s", "approach_m", "exit_m")),
}
_TRAJECTORY_COMMON = ("speed_mps", "start_s", "accel_mps2")


def read_vehicles(r: FieldReader, items: list, seed: int, road: Road) -> list[VehicleSpec]:
    """Vehicles in order; random choices from default_rng([seed, index, stream]).
    Generated plates come after every given one, re-drawn on a collision."""
    ids: dict[int, int] = {}
    given_plates: dict[str, int] = {}
    read = [read_vehicle(r, item, i, seed, road, ids, given_plates) for i, item in enumerate(items)]
    used = set(given_plates)
    out = []
    for i, spec in enumerate(read):
        if spec.plate_text == _TO_DRAW:
            text = draws.draw_plate_text(seed, i, spec.plate_style, used)
            if text is None:  # pragma: no cover - 23² · 10⁴ texts per style
                r.fail(join_path(join_path("vehicles", i), "plate"), "a free plate text",
                       Verbatim(f"none left after {draws.MAX_PLATE_DRAWS} draws"))
            spec = replace(spec, plate_text=text)
            used.add(text)
        out.append(spec)
    return out


def read_vehicle(r: FieldReader, item: Any, i: int, seed: int, road: Road, ids: dict[int, int],
                 given_plates: dict[str, int]) -> VehicleSpec:
    """Vehicle ``i``; records its id in ``ids`` and a given plate in ``given_plates``
    (both must be unique); a plate to be drawn is left empty."""
    path = join_path("vehicles", i)
    m = r.mapping(item, path, ("type", "trajectory"), ("id", "shape", "random_shape", "color", "plate", "plate_style"))
    vtype = r.choice(m["type"], join_path(path, "type"), VEHICLE_TYPES)
    vid = r.integer(m["id"], join_path(path, "id"), lo=1, hi=SCHEMA_LIMITS.max_vehicle_id) if "id" in m else i + 1
    if vid in ids:
        r.fail(join_path(path, "id"), f"an id unique in the scenario (vehicles[{ids[vid]}] has id {vid})", vid)
    ids[vid] = i
    random_shape = r.boolean(m.get("random_shape", False), join_path(path, "random_shape"))
    shape = read_shape(r, m.get("shape", {}), join_path(path, "shape"), vtype, random_shape, seed, i)
    color = r.rgb(m["color"], join_path(path, "color")) if "color" in m else draws.draw_color(seed, i)
    if "plate_style" in m:
        style = r.choice(m["plate_style"], join_path(path, "plate_style"), PLATE_STYLES)
    else:
        style = draws.draw_plate_style(seed, i)
    plate = _TO_DRAW
    if "plate" in m:
        plate = r.string(m["plate"], join_path(path, "plate"), _PLATE_RE,
                         "a plate text of 1–12 characters A–Z, 0–9, space, '-' (not at the ends)")
        if plate in given_plates:
            r.fail(join_path(path, "plate"), f"a plate unique in the scenario (vehicles[{given_plates[plate]}] has it "
                   "too)", plate)
        given_plates[plate] = i
    trajectory = read_trajectory(r, m["trajectory"], join_path(path, "trajectory"), road)
    return VehicleSpec(id=vid, vehicle_type=vtype, shape=shape, color_rgb=tuple(color), plate_text=plate,
                       plate_style=style, trajectory=trajectory)


def read_shape(r: FieldReader, data: Any, path: str, vtype: str, random_shape: bool, seed: int,
               index: int) -> VehicleShape:
    """The type's preset (or, with ``random_shape``, a drawn shape) with the given overrides."""
    m = r.mapping(data, path, (), SHAPE_PARAMETERS)
    overrides = {k: r.number(v, join_path(path, k), lo=-50.0, hi=50.0) for k, v in m.items()}
    base = draws.draw_shape(vtype, seed, index) if random_shape else preset(vtype)
    try:
        return base.replace(**overrides)
    except ShapeError as exc:
        hit = _SHAPE_ERROR_RE.match(str(exc))
        if hit is None:  # pragma: no cover - every ShapeError of replace() names its parameter
            r.fail(path, "a valid shape", Verbatim(str(exc)))
        param, expected, found = hit.groups()
        given = f" (overrides: {', '.join(f'{k} = {v:g}' for k, v in overrides.items())})" if overrides else ""
        r.fail(join_path(path, param), f"{expected} for a valid {vtype} shape{given}", Verbatim(found))


def read_trajectory(r: FieldReader, data: Any, path: str, road: Road) -> Trajectory:
    """Common keys, then the waypoints (given, or expanded from a route)."""
    if not isinstance(data, dict):
        r.fail(path, "a mapping with waypoints (or route) and speed_mps, start_s, accel_mps2", describe_found(data))
    if "route" in data and "waypoints" in data:
        r.fail(join_path(path, "route"), "either route or waypoints, not both", Verbatim("both"))
    d = Trajectory(waypoints=())
    if "route" in data:
        kind = r.choice(data["route"], join_path(path, "route"), ROUTE_KINDS)
        req, opt = _ROUTE_KEYS[kind]
        m = r.mapping(data, path, ("route", *req), (*_TRAJECTORY_COMMON, *opt))
    else:
        m = r.mapping(data, path, ("waypoints",), _TRAJECTORY_COMMON)
    speed = r.number(m.get("speed_mps", d.speed_mps), join_path(path, "speed_mps"), lo=0.0, hi=70.0, lo_open=True)
    start = r.number(m.get("start_s", d.start_s), join_path(path, "start_s"), lo=0.0, hi=1e5)
    accel = r.number(m.get("accel_mps2", d.accel_mps2), join_path(path, "accel_mps2"), lo=0.0, hi=20.0, lo_open=True)
    if "route" in m:
        points = read_route(r, m, path, road, speed)
        wp_path = join_path(path, "route")
    else:
        items = r.items(m["waypoints"], join_path(path, "waypoints"), "a list of at least 2 waypoints",
                        SCHEMA_LIMITS.max_waypoints, min_items=2)
        points = [read_waypoint(r, w, join_path(join_path(path, "waypoints"), k), road) for k, w in enumerate(items)]
        wp_path = join_path(path, "waypoints")
    _check_path(r, points, wp_path)
    try:  # the motion must build; the checks above make this a safety net
        PathMotion(np.array([(p.x_m, p.y_m) for p in points]), speed_mps=speed, start_s=start, accel_mps2=accel,
                   waypoint_speeds_mps=[p.speed_mps for p in points], stop_s=[p.stop_s for p in points])
    except MotionError as exc:  # pragma: no cover
        r.fail(wp_path, "waypoints a vehicle can follow", Verbatim(str(exc)))
    return Trajectory(waypoints=tuple(points), speed_mps=speed, start_s=start, accel_mps2=accel)


def _check_path(r: FieldReader, points: list[Waypoint], wp_path: str) -> None:
    """Consecutive waypoints ≥ 5 cm apart; the path (sampled every 5 cm by
    synth.motion, so its length bounds the memory) at most ``max_path_m``."""
    gaps = [math.hypot(points[k].x_m - points[k - 1].x_m, points[k].y_m - points[k - 1].y_m)
            for k in range(1, len(points))]
    for k, gap in enumerate(gaps, start=1):
        if gap < 0.05:
            r.fail(join_path(wp_path, k), "a point at least 0.05 m from the previous waypoint",
                   [points[k].x_m, points[k].y_m])
    length_m = sum(gaps)
    if length_m > SCHEMA_LIMITS.max_path_m:
        r.fail(wp_path, f"a path of at most {SCHEMA_LIMITS.max_path_m:g} m (the sum of the distances between the "
               "waypoints)", Verbatim(f"{length_m:.6g} m"))


def read_waypoint(r: FieldReader, w: Any, path: str, road: Road) -> Waypoint:
    """``[x, y]``, ``{x, y, speed_mps, stop_s}`` or ``{direction, lane, at_m, speed_mps, stop_s}``."""
    if isinstance(w, list):
        if len(w) != 2:
            r.fail(path, "[x, y] or a mapping {x, y, speed_mps, stop_s} or {direction, lane, at_m}", describe_found(w))
        x, y = r.vector(w, path, 2)
        return Waypoint(x, y)
    if not isinstance(w, dict):
        r.fail(path, "[x, y] or a mapping {x, y, speed_mps, stop_s} or {direction, lane, at_m}", describe_found(w))
    extra = ("speed_mps", "stop_s")
    if "direction" in w or "lane" in w or "at_m" in w:
        m = r.mapping(w, path, ("direction", "at_m"), ("lane", *extra))
        direction = _read_direction(r, m["direction"], join_path(path, "direction"), road)
        lane = _read_lane(r, m.get("lane", 0), join_path(path, "lane"), road)
        half = road.length_m / 2
        at = r.number(m["at_m"], join_path(path, "at_m"), lo=-half, hi=half)
        x, y = lane_point(road, direction, lane, at)
    else:
        m = r.mapping(w, path, ("x", "y"), extra)
        x = r.number(m["x"], join_path(path, "x"), lo=-MAX_COORD_M, hi=MAX_COORD_M)
        y = r.number(m["y"], join_path(path, "y"), lo=-MAX_COORD_M, hi=MAX_COORD_M)
    v = m.get("speed_mps")
    v = None if v is None else r.number(v, join_path(path, "speed_mps"), lo=0.0, hi=70.0, lo_open=True)
    s = r.number(m.get("stop_s", 0.0), join_path(path, "stop_s"), lo=0.0, hi=1e4)
    return Waypoint(x, y, v, s)


def _read_direction(r: FieldReader, value: Any, path: str, road: Road) -> str:
    direction = r.choice(value, path, tuple(DIRECTIONS))
    if road.kind == "straight" and direction in ("north", "south"):
        r.fail(path, "east or west (the straight road runs along x; north and south need road.kind: intersection)",
               direction)
    return direction


def _read_lane(r: FieldReader, value: Any, path: str, road: Road) -> int:
    return r.integer(value, path, lo=0, hi=road.lanes_per_direction - 1)


def read_route(r: FieldReader, m: dict, path: str, road: Road, cruise: float) -> list[Waypoint]:
    """The waypoints of a ``route:`` (its keys already checked against the kind)."""
    if m["route"] in ("straight", "lane_change"):
        return _read_lane_route(r, m, path, road)
    return _read_turn_route(r, m, path, road, cruise)


def _read_lane_route(r: FieldReader, m: dict, path: str, road: Road) -> list[Waypoint]:
    half = road.length_m / 2
    direction = _read_direction(r, m["direction"], join_path(path, "direction"), road)
    sgn = 1.0 if direction in ("east", "north") else -1.0
    from_m = r.number(m.get("from_m", -sgn * half), join_path(path, "from_m"), lo=-half, hi=half)
    to_m = r.number(m.get("to_m", sgn * half), join_path(path, "to_m"), lo=-half, hi=half)
    if sgn * (to_m - from_m) < 1.0:
        r.fail(join_path(path, "to_m"), f"a point at least 1 m beyond from_m = {from_m:g}, going {direction}", to_m)
    if m["route"] == "straight":
        lane = _read_lane(r, m.get("lane", 0), join_path(path, "lane"), road)
        return straight_route(road, direction, lane, from_m, to_m)
    from_lane = _read_lane(r, m.get("from_lane", 0), join_path(path, "from_lane"), road)
    to_lane = _read_lane(r, m["to_lane"], join_path(path, "to_lane"), road)
    if to_lane == from_lane:
        r.fail(join_path(path, "to_lane"), f"a lane other than from_lane = {from_lane}", to_lane)
    length = r.number(m.get("length_m", 30.0), join_path(path, "length_m"), lo=5.0, hi=500.0)
    at = r.number(m["at_m"], join_path(path, "at_m"), lo=-half, hi=half)
    if sgn * (at - from_m) < 1.0 or sgn * (to_m - (at + sgn * length)) < 1.0:
        r.fail(join_path(path, "at_m"), f"a start of the change with room for length_m = {length:g} between "
               f"from_m = {from_m:g} and to_m = {to_m:g}", at)
    return lane_change_route(road, direction, from_lane, to_lane, at, length, from_m, to_m)


def _read_turn_route(r: FieldReader, m: dict, path: str, road: Road, cruise: float) -> list[Waypoint]:
    kind = m["route"]
    half = road.length_m / 2
    if road.kind != "intersection":
        r.fail(join_path(path, "route"), "straight or lane_change (turns need road.kind: intersection)", kind)
    came_from = r.choice(m["from"], join_path(path, "from"), tuple(DIRECTIONS))
    default_lane = road.lanes_per_direction - 1 if kind == "right_turn" else 0
    lane = _read_lane(r, m.get("lane", default_lane), join_path(path, "lane"), road)
    to_lane = _read_lane(r, m.get("to_lane", lane), join_path(path, "to_lane"), road)
    radius = None if "radius_m" not in m else r.number(m["radius_m"], join_path(path, "radius_m"), lo=1.0, hi=100.0)
    turn_speed = r.number(m.get("turn_speed_mps", min(cruise, 6.0)), join_path(path, "turn_speed_mps"), lo=0.0,
                          hi=70.0, lo_open=True)
    stop_s = r.number(m.get("stop_s", 0.0), join_path(path, "stop_s"), lo=0.0, hi=1e4)
    approach = r.number(m.get("approach_m", half), join_path(path, "approach_m"), lo=0.0, hi=half, lo_open=True)
    exit_m = r.number(m.get("exit_m", half), join_path(path, "exit_m"), lo=0.0, hi=half, lo_open=True)
    geo = turn_geometry(road, came_from, kind, lane, to_lane, radius)
    first = turn_stop_lambda(road, geo.lam_t1) if stop_s > 0 else geo.lam_t1
    if -approach > first - 1.0:
        r.fail(join_path(path, "approach_m"), f"a start more than {1.0 - first:g} m before the centre (the turn"
               f"{' and the stop' if stop_s > 0 else ''} begins {-first:g} m before it)", approach)
    if exit_m < geo.mu_t2 + 1.0:
        r.fail(join_path(path, "exit_m"), f"an end more than {geo.mu_t2 + 1.0:g} m past the centre (the turn ends "
               f"{geo.mu_t2:g} m past it)", exit_m)
    return turn_route(road, geo, turn_speed, cruise, stop_s, approach, exit_m)
