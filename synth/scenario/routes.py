"""Route geometry: the ``route:`` shorthands of a trajectory expanded into
waypoints on the road (docs/scenarios.md, "trajectory").

Traffic drives on the right: with d the travel direction and r = (d_y, −d_x)
its right, the centre of lane k lies at offset o_k = (k + ½) · lane_width along r.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .model import DIRECTIONS, Road, Waypoint

__all__ = ["lane_point", "straight_route", "lane_change_route", "TurnGeometry", "turn_geometry",
           "turn_stop_lambda", "turn_route"]


def _axis(direction: str) -> tuple[float, float]:
    """The road axis a direction runs along: x for east/west, y for north/south."""
    return (1.0, 0.0) if direction in ("east", "west") else (0.0, 1.0)


def lane_point(road: Road, direction: str, lane: int, along_m: float) -> tuple[float, float]:
    """World (x, y) of the centre of ``lane`` of the carriageway travelling
    ``direction``, at world coordinate ``along_m`` along the road's axis (x for
    east/west, y for north/south).

    Traffic drives on the right: with d the travel direction and r = (d_y, −d_x)
    its right, p = along · axis + o · r with o = road.lane_center_offset_m(lane).
    """
    dx, dy = DIRECTIONS[direction]
    o = road.lane_center_offset_m(lane)
    axis = _axis(direction)
    # p = along · axis + o · (d_y, −d_x)
    return (along_m * axis[0] + o * dy, along_m * axis[1] - o * dx)


def _on_lane(road: Road, direction: str, lane: int, along_m: float) -> Waypoint:
    x, y = lane_point(road, direction, lane, along_m)
    return Waypoint(x, y)


def straight_route(road: Road, direction: str, lane: int, from_m: float, to_m: float) -> list[Waypoint]:
    """From ``from_m`` to ``to_m`` along one lane."""
    return [_on_lane(road, direction, lane, from_m), _on_lane(road, direction, lane, to_m)]


def lane_change_route(road: Road, direction: str, from_lane: int, to_lane: int, at_m: float, length_m: float,
                      from_m: float, to_m: float) -> list[Waypoint]:
    """Along ``from_lane``, over to ``to_lane`` between ``at_m`` and ``at_m ± length_m``, on to ``to_m``."""
    sgn = 1.0 if direction in ("east", "north") else -1.0
    dx, dy = DIRECTIONS[direction]
    axis = _axis(direction)
    o0, o1 = road.lane_center_offset_m(from_lane), road.lane_center_offset_m(to_lane)
    out = [_on_lane(road, direction, from_lane, from_m)]
    # guard points on the old and the new lane keep the spline straight outside the change
    guard0, guard1 = at_m - sgn * length_m / 4, at_m + sgn * 1.25 * length_m
    if sgn * (guard0 - from_m) > 0.5:
        out.append(_on_lane(road, direction, from_lane, guard0))
    for u in np.linspace(0.0, 1.0, 7):
        # lateral offset o(u) = o₀ + (o₁ − o₀)(1 − cos πu)/2: no lateral speed at either end
        o = o0 + (o1 - o0) * (1 - math.cos(math.pi * u)) / 2
        a = at_m + sgn * u * length_m
        out.append(Waypoint(float(a * axis[0] + o * dy), float(a * axis[1] - o * dx)))
    if sgn * (to_m - guard1) > 0.5:
        out.append(_on_lane(road, direction, to_lane, guard1))
    out.append(_on_lane(road, direction, to_lane, to_m))
    return out


@dataclass(frozen=True)
class TurnGeometry:
    """A 90° turn at the intersection's centre, in world metres.

    The incoming lane is the line a r_in + λ d_in, the outgoing one b r_out + μ d_out
    (d the travel direction, r its right, a and b the lanes' offsets); they meet at
    ``corner`` X, at λ = ``lam_x`` on the first and μ = ``mu_x`` on the second.  A
    fillet of ``radius_m`` r joins them from λ_T1 = λ_X − r to μ_T2 = μ_X + r.
    """

    d_in: np.ndarray  # (2,) unit
    r_in: np.ndarray
    d_out: np.ndarray
    r_out: np.ndarray
    offset_in_m: float  # a
    offset_out_m: float  # b
    lam_x: float
    mu_x: float
    corner: np.ndarray  # (2,) X
    radius_m: float

    @property
    def lam_t1(self) -> float:
        """Where the arc begins on the incoming lane: λ_T1 = λ_X − r."""
        return self.lam_x - self.radius_m

    @property
    def mu_t2(self) -> float:
        """Where the arc ends on the outgoing lane: μ_T2 = μ_X + r."""
        return self.mu_x + self.radius_m


def turn_geometry(road: Road, came_from: str, turn: str, lane: int, to_lane: int,
                  radius_m: float | None) -> TurnGeometry:
    """Directions, corner and fillet of a ``right_turn``/``left_turn`` arriving from ``came_from``
    (default radius: the fillet that fits the lanes)."""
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
    return TurnGeometry(d_in, r_in, d_out, r_out, a, b, lam_x, mu_x, corner, radius_m)


def turn_stop_lambda(road: Road, lam_t1: float) -> float:
    """Where a turning vehicle waits: its reference point 3 m before the crossing
    road (its front about at the stop line), and before the arc begins."""
    return min(-(road.half_width_m + 3.0), lam_t1 - 2.0)


def turn_route(road: Road, geo: TurnGeometry, turn_speed: float, cruise: float, stop_s: float,
               approach_m: float, exit_m: float) -> list[Waypoint]:
    """Approach, optional stop, the fillet's arc (every ≤ 0.5 m), exit."""
    d_in, r_in, d_out, r_out = geo.d_in, geo.r_in, geo.d_out, geo.r_out
    a, b, X, r = geo.offset_in_m, geo.offset_out_m, geo.corner, geo.radius_m
    lam_t1, mu_t2 = geo.lam_t1, geo.mu_t2
    out = [(a * r_in - approach_m * d_in, None, 0.0)]
    last = -approach_m
    if stop_s > 0:
        last = turn_stop_lambda(road, lam_t1)
        out.append((a * r_in + last * d_in, None, float(stop_s)))
    # guard points on the straights, spaced like the arc's points, keep the spline
    # from overshooting where the straights meet the arc
    for g in (8.0, 4.0, 2.0, 1.0, 0.5):
        if lam_t1 - g > last + 0.5:
            out.append((a * r_in + (lam_t1 - g) * d_in, None, 0.0))
    # fillet: T₁ = X − r d_in, T₂ = X + r d_out, centre C = X − r d_in + r d_out;
    # p(θ) = C + r (−d_out cos θ + d_in sin θ), θ ∈ [0, π/2]
    C = X - r * d_in + r * d_out
    thetas = np.linspace(0.0, math.pi / 2, max(4, int(math.ceil(r * math.pi / 2 / 0.5))) + 1)
    for k, th in enumerate(thetas):
        p = C + r * (-d_out * math.cos(th) + d_in * math.sin(th))
        # the turn speed holds from T₁; the cruise speed comes back from T₂
        speed = turn_speed if k == 0 else (cruise if k == len(thetas) - 1 else None)
        out.append((p, speed, 0.0))
    for g in (0.5, 1.0, 2.0, 4.0, 8.0):
        if mu_t2 + g < exit_m - 0.5:
            out.append((b * r_out + (mu_t2 + g) * d_out, None, 0.0))
    out.append((b * r_out + exit_m * d_out, None, 0.0))
    return [Waypoint(float(p[0]), float(p[1]), v, s) for p, v, s in out]
