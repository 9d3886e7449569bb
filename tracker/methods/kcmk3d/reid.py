"""Re-identification of ``kcmk3d``'s lost tracks with the plate matcher (Lee 2013 §3.3;
:mod:`tracker.plates.reid`, docs/plates.md §7).

Called once per frame at the end of :meth:`KCMK3D.update` (:meth:`Reidentifier.step`):

1. *memory*: for every track measured this frame in the normal state (nothing occludes it),
   its body colour (the median of the pixels inside the projected model's hull) and its
   plate — the model's plate (pose + fitted shape) located in the image
   (:func:`~tracker.plates.localise.locate_plate`), view-normalised, with its length and
   sharpness — kept when it is the largest of the last ``plate_memory_s`` seconds;
2. *loss*: a track that has lost its measurements (``Vehicle.lost`` ≥ 1: total
   occlusion, it coasts), or is occluded with no blob under its model (``state`` not
   normal, ``unsupported`` ≥ 1: its kernels hold on to the occluder), or ended inside
   the image, leaves its signature with the matcher
   (:meth:`ReidMatcher.lost`: shape; frame, pose and velocity of its last clear view;
   colour; best plate); one that the tracker finds again by itself is forgotten there;
3. *birth*: kcmk3d's own test comes first (``KCMK3D._reidentify``: a birth within
   ``reid_gate_m`` of a *coasting* track's prediction, of a similar shape, revives that
   track) — except where that track's plate could decide (:meth:`Reidentifier.plate_decides`:
   a look-alike near the prediction is not revived on shape and motion, the matcher asks
   for its plate); every other new track is a candidate: the matcher compares it with the stored
   signatures (:meth:`ReidMatcher.match`); ``accept`` gives it the old id (a coasting track
   of that id is dropped: the new model replaces it), ``reject`` keeps the new id, ``defer``
   keeps it *tentative* — tracked but not output (:meth:`Reidentifier.hides`) — and asks
   again next frame with a later view (at most ``ReidParams.max_defer_s``).

Every decision is a ``reid`` record of tracks.jsonl (docs/tracks-format.md), handed out by
:meth:`Reidentifier.take_records`.  With ``plates`` false the signatures carry no plate: the
matcher decides on shape, colour and motion alone (what the plate adds, on the bench).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from synth.camera import Camera
from synth.vehicle import Pose, VehicleShape, vertices_world_batch

from ...plates.localise import SEARCH_FRACTION, PlateCanvas, locate_plate, plate_sharpness, plate_view, to_grey, warp_plate
from ...plates.reid import ReidMatcher, ReidParams, Signature, plate_weight
from .occlusion import NORMAL

__all__ = ["ReidSettings", "Reidentifier"]

#: A signature's colour is the median of this many last clear views' colours.
COLOUR_VIEWS = 15


@dataclass(frozen=True)
class ReidSettings:
    """matcher : re-identify with :class:`~tracker.plates.reid.ReidMatcher` the births that
        kcmk3d's own shape-and-motion test (``KCMK3D._reidentify``) did not take (false: that test only)
    plates : the plate evidence on (false: shape, colour and motion only)
    plate_memory_s : a signature carries the largest plate of this long before (seconds)
    plate_gain : … and a later view replaces it only when at least this many times longer: a view a few
        per cent longer reads no better, and the last views before a loss are the likeliest to be
        partly covered by what hides the vehicle next (measured: docs/plates.md §7, lookalike)
    motion_window_s : a lost track's signature carries the position and velocity of a straight line
        fitted (least squares) to its clear views' positions of this long before its last one, not the
        filter's state at that view — the views as an occluder starts to hide the vehicle are the least
        trusted (docs/kcmk3d-tracking.md, "The background's edges"); 0: the filter's state
    matching : the matcher's thresholds (docs/plates.md §4)
    """

    matcher: bool = True
    plates: bool = True
    plate_memory_s: float = 3.0
    plate_gain: float = 1.05
    motion_window_s: float = 2.0
    matching: ReidParams = field(default_factory=ReidParams)

    def __post_init__(self) -> None:
        if not float(self.plate_memory_s) > 0:
            raise ValueError(f"reid 'plate_memory_s': expected > 0, found {self.plate_memory_s!r}")
        if not float(self.plate_gain) >= 1:
            raise ValueError(f"reid 'plate_gain': expected ≥ 1, found {self.plate_gain!r}")
        if not float(self.motion_window_s) >= 0:
            raise ValueError(f"reid 'motion_window_s': expected ≥ 0, found {self.motion_window_s!r}")


@dataclass
class _Seen:
    """What a track showed while unoccluded: its latest clear view (frame, pose, velocity),
    the colours of its last ``COLOUR_VIEWS`` clear views and its best recent plate."""

    @property
    def colour_rgb(self) -> np.ndarray | None:
        """The per-channel median of the kept colours (a view half behind an occluder the
        tracker still calls clear does not move it)."""
        return np.median(np.array(self.colours), axis=0) if self.colours else None

    frame: int = -1
    pose: np.ndarray | None = None
    velocity_mps: np.ndarray | None = None
    path: list = field(default_factory=list)  # (frame, x, y) of the clear views of the motion window
    colours: list = field(default_factory=list)  # the last clear views' colours (RGB in [0, 1])
    plate: np.ndarray | None = None
    plate_px: float = 0.0
    sharpness: float = 0.0
    plate_frame: int = -1


def _plain(x: Any) -> Any:
    """JSON-ready: numpy scalars and arrays as Python numbers and lists."""
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    if isinstance(x, np.generic):
        return x.item()
    return x


class Reidentifier:
    """The glue between kcmk3d's tracks and the matcher (module docstring)."""

    def __init__(self, camera: Camera, fps: float, settings: ReidSettings):
        self.camera, self.fps, self.settings = camera, fps, settings
        self.matcher = ReidMatcher(settings.matching)
        self.canvas: PlateCanvas = settings.matching.plate.canvas
        self._seen: dict[int, _Seen] = {}
        self._known: set[int] = set()
        self._pending: set[int] = set()
        self._records: list[dict[str, Any]] = []
        self._lost: set[int] = set()  # ids handed to the matcher while their track lives on
        self._prev: dict[int, Any] = {}  # id → the track of the previous frame
        self._inside: set[int] = set()  # ids whose model lay wholly inside the image last frame

    @property
    def active(self) -> bool:
        return self.settings.matcher

    def hides(self, vehicle) -> bool:
        """A candidate still undecided (``defer``) is tentative: not output."""
        return vehicle.id in self._pending

    def take_records(self) -> tuple[dict[str, Any], ...]:
        out, self._records = tuple(self._records), []
        return out

    def plate_decides(self, v, frame: int) -> bool:
        """Whether the lost track ``v``'s signature carries a plate that alone weighs at least
        ``w_decide`` (:func:`~tracker.plates.reid.plate_weight`: ≥ 65 px and sharp by default) —
        a plate the matcher would wait for (its ``defer``) rather than decide without."""
        if not (self.active and self.settings.plates):
            return False
        s = self._signature(v, frame, frame / self.fps, lost=True)
        p = self.settings.matching
        return s.plate is not None and plate_weight(s, s, p) >= p.w_decide

    # -- per frame ----------------------------------------------------------------
    def step(self, vehicles: list, frame: int, frame_bgr: np.ndarray) -> list:
        """Steps 1–3 of the module docstring for this frame's ``vehicles`` (kcmk3d's
        :class:`.vehicles.Vehicle` list); returns the list without the coasting tracks whose id
        an accepted candidate took."""
        if not self.active:
            return vehicles
        time_s = frame / self.fps
        grey = to_grey(frame_bgr) if self.settings.plates else None
        for v in vehicles:  # 1. memory
            if v.lost == 0 and v.state == NORMAL:
                self._remember(v, frame, frame_bgr, grey)
        now = {v.id for v in vehicles}
        for k, v in self._prev.items():  # 2. losses: ended inside the image
            if k not in now and k in self._inside and k not in self._pending and k not in self.matcher.stored_ids:
                self.matcher.lost(self._signature(v, frame, time_s, lost=True))
        for v in vehicles:  # … lost; recoveries
            if v.id in self._pending:
                continue
            if _is_lost(v) and v.id not in self._lost:
                self._lost.add(v.id)
                self.matcher.lost(self._signature(v, frame, time_s, lost=True))
            elif not _is_lost(v) and v.state == NORMAL and v.id in self._lost:
                self._lost.discard(v.id)
                self.matcher.forget(v.id)
        for v in list(vehicles):  # 3. candidates: new tracks, and those deferred
            if v.id in self._known and v.id not in self._pending:
                continue
            self._known.add(v.id)
            vehicles = self._candidate(v, vehicles, frame, time_s)
        alive = {v.id for v in vehicles}
        self._pending &= alive
        self._lost &= alive
        self._prev = {v.id: v for v in vehicles}
        self._inside = {v.id for v in vehicles if self._wholly_inside(v)}
        for k in [k for k in self._seen if k not in alive and k not in self.matcher.stored_ids]:
            del self._seen[k]
        return vehicles

    def _candidate(self, v, vehicles: list, frame: int, time_s: float) -> list:
        d = self.matcher.match(self._signature(v, frame, time_s))
        if d is None:
            self._pending.discard(v.id)
            return vehicles
        self._records.append(_plain(d.to_json_dict()))
        if d.outcome == "defer":
            self._pending.add(v.id)
            return vehicles
        self._pending.discard(v.id)
        if d.outcome != "accept":
            return vehicles
        # the old id comes back: a coasting track of that id gives way to the new model
        old = int(d.track_id)
        vehicles = [u for u in vehicles if u.id != old or u is v]
        self._seen[old] = self._seen.pop(v.id, _Seen())
        self._known.add(old)
        v.id = old
        return vehicles

    # -- signatures -----------------------------------------------------------------
    def _wholly_inside(self, v) -> bool:
        uv, _ = self.camera.project(vertices_world_batch(np.asarray(v.shape, float)[None], v.pose[None])[0])
        W, H = self.camera.width, self.camera.height
        return bool(np.all(np.isfinite(uv)) and np.all((uv >= 0) & (uv <= [W - 1, H - 1])))

    def _signature(self, v, frame: int, time_s: float, lost: bool = False) -> Signature:
        """A candidate's signature now; a lost track's at its last clear view (its pose since then
        is the tracker's guess), with its shape, colour and best plate of the last seconds."""
        seen = self._seen.get(v.id, _Seen())
        if lost and seen.pose is not None:
            frame, time_s, pose, vel = seen.frame, seen.frame / self.fps, seen.pose, seen.velocity_mps
            pose, vel = _line_fit(seen.path, frame, self.fps, pose, vel)
        else:
            pose, vel = v.pose, np.array([float(v.kf.x[3, 0]), float(v.kf.x[4, 0])])
        fresh = seen.plate is not None and frame - seen.plate_frame <= self.settings.plate_memory_s * self.fps
        return Signature(v.id, frame, time_s, np.asarray(v.shape, float).copy(), pose[:2].copy(), vel,
                         seen.colour_rgb, seen.plate if fresh else None, seen.plate_px if fresh else 0.0,
                         seen.sharpness if fresh else 0.0)

    def _remember(self, v, frame: int, frame_bgr: np.ndarray, grey: np.ndarray | None) -> None:
        seen = self._seen.setdefault(v.id, _Seen())
        shape, pose = np.asarray(v.shape, float), v.pose
        seen.frame, seen.pose = frame, pose
        seen.velocity_mps = np.array([float(v.kf.x[3, 0]), float(v.kf.x[4, 0])])
        window = self.settings.motion_window_s * self.fps
        seen.path = [p for p in seen.path if frame - p[0] <= window] + [(frame, float(pose[0]), float(pose[1]))]
        uv, depth = self.camera.project(vertices_world_batch(shape[None], pose[None])[0])
        colour = _hull_colour(frame_bgr, uv) if np.all(np.isfinite(uv)) and np.all(depth > 0) else None
        if colour is not None:
            seen.colours = (seen.colours + [colour])[-COLOUR_VIEWS:]
        if grey is None:
            return
        view = plate_view(self.camera, VehicleShape.from_array(shape), Pose(float(pose[0]), float(pose[1]), float(pose[2])))
        if view is None or not view.in_image or view.length_px < self.settings.matching.min_plate_px:
            return
        stale = frame - seen.plate_frame > self.settings.plate_memory_s * self.fps
        # a longer view replaces the stored plate only when it is plate_gain × longer (or the stored one stale)
        if not (stale or view.length_px >= self.settings.plate_gain * seen.plate_px):
            return
        corners = locate_plate(grey, view.corners_px, search_px=max(3.0, SEARCH_FRACTION * view.length_px))
        plate = warp_plate(grey, corners, self.canvas)
        seen.plate, seen.plate_px, seen.plate_frame = plate, view.length_px, frame
        seen.sharpness = plate_sharpness(plate, self.canvas)


def _line_fit(path: list, frame: int, fps: float, pose: np.ndarray, vel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(pose, velocity) at ``frame`` of the least-squares line x(t) = a + b (t − t_frame) through the
    clear views ``path`` [(frame, x, y), …] (the pose's yaw kept); ``pose``, ``vel`` where fewer than
    three views span at least ½ s."""
    if len(path) < 3 or (path[-1][0] - path[0][0]) < 0.5 * fps:
        return pose, vel
    P = np.asarray(path, dtype=np.float64)
    t = (P[:, 0] - frame) / fps
    # [a b] = argmin Σ ‖x_k − a − b t_k‖², per coordinate
    A = np.stack([np.ones_like(t), t], axis=1)
    (a, b), *_ = np.linalg.lstsq(A, P[:, 1:], rcond=None)
    return np.array([a[0], a[1], float(pose[2])]), np.asarray(b, dtype=np.float64)


def _is_lost(v) -> bool:
    """Coasting, or occluded without a blob under the model (kernels on the occluder)."""
    return v.lost >= 1 or (v.state != NORMAL and v.unsupported >= 1)


def _hull_colour(frame_bgr: np.ndarray, uv: np.ndarray) -> np.ndarray | None:
    """The median RGB in [0, 1] of the pixels inside the convex hull of ``uv`` (16, 2), or None."""
    H, W = frame_bgr.shape[:2]
    lo = np.clip(np.floor(uv.min(axis=0)).astype(int), 0, [W - 1, H - 1])
    hi = np.clip(np.ceil(uv.max(axis=0)).astype(int) + 1, 1, [W, H])
    if np.any(hi - lo < 2):
        return None
    crop = frame_bgr[lo[1]:hi[1], lo[0]:hi[0]]
    mask = np.zeros(crop.shape[:2], np.uint8)
    cv2.fillConvexPoly(mask, cv2.convexHull(np.round(uv - lo).astype(np.int32)), 1)
    if not mask.any():
        return None
    # the median of the silhouette's pixels (robust to windows and road at its edges), BGR → RGB
    return np.median(crop[mask.astype(bool)], axis=0)[::-1] / 255.0
