"""The world simulation: where every vehicle is at frame k.  No OpenGL.

A :class:`World` builds each vehicle's :class:`synth.motion.PathMotion` once;
``World.at(frame)`` (or :func:`world_at`) gives the :class:`WorldState` of one
frame and :func:`simulate` iterates over the scenario's frames.  Time of frame
k is ``k / fps``.
"""
from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from typing import Iterator

import numpy as np

from .motion import PathMotion
from .scenario import Occluder, Scenario
from .vehicle import Pose, VehicleShape, preset

__all__ = ["VehicleState", "WorldState", "World", "world_at", "simulate", "occluder_boxes_world"]


@dataclass(frozen=True)
class VehicleState:
    """One vehicle at one frame: its identity, appearance and ground-plane pose."""

    id: int
    vehicle_type: str
    shape: VehicleShape
    pose: Pose  # synth.vehicle.Pose: x, y (metres), yaw (radians, in (−π, π])
    speed_mps: float
    color_rgb: tuple[float, float, float]
    plate_text: str
    plate_style: str


@dataclass(frozen=True)
class WorldState:
    """The world at one frame: the vehicles present (entered and not yet left), by id."""

    frame: int
    time_s: float  # frame / fps
    vehicles: tuple[VehicleState, ...]


class World:
    """A scenario's vehicles in motion; the motions are built once.

    Parameters
    ----------
    scenario : a resolved :class:`synth.scenario.Scenario`
    """

    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        self._specs = tuple(sorted(scenario.vehicles, key=lambda v: v.id))
        self.motions: dict[int, PathMotion] = {v.id: PathMotion.from_trajectory(v.trajectory) for v in self._specs}

    def time_of(self, frame: int) -> float:
        """t = k / fps (seconds)."""
        return frame / self.scenario.fps

    def at(self, frame: int) -> WorldState:
        """The :class:`WorldState` of frame ``frame`` (≥ 0; frames past the
        scenario's end are allowed and simply continue the motions)."""
        if isinstance(frame, bool) or not isinstance(frame, (int, np.integer)) or frame < 0:
            raise ValueError(f"frame: expected a whole number ≥ 0, found {frame!r}")
        frame = int(frame)
        t = self.time_of(frame)
        present = []
        for spec in self._specs:
            state = self.motions[spec.id].state_at(t)
            if state is None:
                continue
            x, y, yaw, v = state
            present.append(VehicleState(id=spec.id, vehicle_type=spec.vehicle_type, shape=spec.shape,
                                        pose=Pose(x, y, yaw), speed_mps=v, color_rgb=spec.color_rgb,
                                        plate_text=spec.plate_text, plate_style=spec.plate_style))
        return WorldState(frame=frame, time_s=t, vehicles=tuple(present))

    def __iter__(self) -> Iterator[WorldState]:
        for k in range(self.scenario.n_frames):
            yield self.at(k)

    def poses(self, vehicle_id: int, frames: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """One vehicle over many frames at once (vectorised).

        Returns
        -------
        state : (F, 4) ``x_m, y_m, yaw_rad, speed_mps``, NaN where absent
        present : (F,) bool
        """
        frames = np.arange(self.scenario.n_frames) if frames is None else np.asarray(frames)
        return self.motions[vehicle_id].states_at(frames / self.scenario.fps)


# One World per live Scenario object (Scenario holds numpy arrays, so it is not
# hashable; key by identity and drop the entry when the scenario is collected).
_WORLDS: dict[int, World] = {}


def _world_for(scenario: Scenario) -> World:
    key = id(scenario)
    world = _WORLDS.get(key)
    if world is None or world.scenario is not scenario:
        world = World(scenario)
        _WORLDS[key] = world
        weakref.finalize(scenario, _WORLDS.pop, key, None)
    return world


def world_at(scenario: Scenario, frame: int) -> WorldState:
    """The world of ``scenario`` at frame ``frame`` (motions cached per scenario)."""
    return _world_for(scenario).at(frame)


def simulate(scenario: Scenario) -> Iterator[WorldState]:
    """The :class:`WorldState` of frames ``0 .. scenario.n_frames − 1`` in order."""
    return iter(_world_for(scenario))


def _box_corners(cx: float, cy: float, yaw: float, length: float, width: float, z0: float, z1: float) -> np.ndarray:
    """(8, 3) corners of a box: ``length`` along ``yaw``, ``width`` across, z ∈ [z0, z1]."""
    c, s = math.cos(yaw), math.sin(yaw)
    lx, ly = length / 2, width / 2
    local = np.array([[sx * lx, sy * ly] for sx in (-1, 1) for sy in (-1, 1)])
    # (x, y) = R(yaw) (x_l, y_l) + (c_x, c_y)
    xy = local @ np.array([[c, s], [-s, c]]) + (cx, cy)
    return np.array([[x, y, z] for z in (z0, z1) for x, y in xy])


def occluder_boxes_world(occluder: Occluder) -> list[np.ndarray]:
    """The occluder approximated by boxes, each (8, 3) world corners (metres).

    ``sign``: the panel (``width_m`` along the yaw, ``depth_m`` thick, its top at
    ``height_m``) and a 10 cm pole under it; ``pole``: a ``width_m`` square
    column; ``tree``: a 0.4 m trunk and a crown box ``width_m`` wide over the top
    65 % of ``height_m``; ``wall``/``building``: the box; ``overpass``: the deck and
    its two piers; ``parked_truck``: the
    truck preset's body box above its clearance.  For geometry checks (who hides
    whom), not for drawing.
    """
    o = occluder
    if o.kind == "sign":
        z_panel = o.height_m - o.panel_height_m
        return [_box_corners(o.x_m, o.y_m, o.yaw_rad, o.width_m, o.depth_m, z_panel, o.height_m),
                _box_corners(o.x_m, o.y_m, o.yaw_rad, 0.1, 0.1, 0.0, z_panel)]
    if o.kind == "tree":
        return [_box_corners(o.x_m, o.y_m, o.yaw_rad, o.width_m, o.width_m, 0.35 * o.height_m, o.height_m),
                _box_corners(o.x_m, o.y_m, o.yaw_rad, 0.4, 0.4, 0.0, 0.35 * o.height_m)]
    if o.kind == "overpass":
        deck_t = min(o.panel_height_m, 0.9 * o.height_m)
        pier_w = min(1.2, o.width_m / 4)
        c, s = math.cos(o.yaw_rad), math.sin(o.yaw_rad)
        # the piers' centres: (x, y) ± ((W − w_p)/2) (cos yaw, sin yaw)
        off = (o.width_m - pier_w) / 2
        return [_box_corners(o.x_m, o.y_m, o.yaw_rad, o.width_m, o.depth_m, o.height_m - deck_t, o.height_m)] + [
            _box_corners(o.x_m + k * off * c, o.y_m + k * off * s, o.yaw_rad, pier_w, 0.8 * o.depth_m, 0.0,
                         o.height_m - deck_t) for k in (-1.0, 1.0)]
    if o.kind == "parked_truck":
        t = preset("truck")
        return [_box_corners(o.x_m, o.y_m, o.yaw_rad, t.length, t.width, t.clearance, t.clearance + t.roof_height)]
    return [_box_corners(o.x_m, o.y_m, o.yaw_rad, o.width_m, o.depth_m, 0.0, o.height_m)]
