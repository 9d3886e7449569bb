"""The tracks of a 2-D method as one table: row i of every column is track i.

A 2-D method keeps, for every track, a state (kalman2d: the ground point and
velocity with their covariance, and the box's metric size; klt: the image box
and its motion), where and when the track was born, and its life-cycle
counters.  :class:`TrackTable` holds them all: numpy columns indexed by row,
one :class:`~tracker.association.LifeCycle` per row, and the hold policy.
Rows are added (:meth:`TrackTable.add`, a birth) and removed
(:meth:`TrackTable.keep`, deaths) in one place, so no column can fall out of
step with another; the life-cycle moves — :meth:`~TrackTable.hit`,
:meth:`~TrackTable.coast` (hold a stopped vehicle or miss),
:meth:`~TrackTable.bury` — are the table's, shared by the methods.

Rows stay in birth order.  A row index holds for one frame (a death renumbers
the rows after it); ``key`` names a track for its whole life (klt's feature
points refer to it); the public ``id`` is handed out at confirmation by the
table's own :class:`~tracker.association.IdCounter`.

:class:`GroundTrackTable` is kalman2d's table (the states in a
:class:`~tracker.kalman.KalmanBank`, boxes drawn from them);
:class:`BoxTrackTable` is klt's (image boxes moved by their feature points).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Mapping

import numpy as np

from .association import IdCounter, LifeCycle, LifeCycleParams
from .boxes import box_centre, box_from_foot
from .ground import GroundPlane
from .kalman import KalmanBank, MotionParams

__all__ = ["HoldPolicy", "TrackTable", "GroundTrackTable", "BoxTrackTable"]


@dataclass(frozen=True)
class HoldPolicy:
    """When a confirmed track that lost its detection is a stopped vehicle, held in place.

    A vehicle that stops fades into the background model: its blob goes while the
    vehicle stays.  A confirmed track that was hit on the previous frame and is slower
    than ``max_speed`` is *held* — its motion set to zero, reported, neither a miss nor
    ageing towards deletion — for up to ``max_frames`` frames in a row; after that, or
    when faster, it misses as any other track.

    Attributes
    ----------
    max_speed : in the method's unit of speed (kalman2d: m/s on the road; klt: px per frame)
    max_frames : frames a track may be held in a row (0 or less: never)
    """

    max_speed: float
    max_frames: int

    @classmethod
    def from_seconds(cls, max_speed: float, hold_s: float, fps: float) -> "HoldPolicy":
        """The policy holding for ``hold_s`` seconds of video at ``fps`` (rounded to frames)."""
        return cls(float(max_speed), int(round(hold_s * fps)))

    def holds(self, life: LifeCycle, speed: float) -> bool:
        """Is an unmatched track of life-cycle ``life`` moving at ``speed`` held this frame?"""
        return life.confirmed and life.misses == 0 and speed < self.max_speed and life.held < self.max_frames


class TrackTable:
    """The tracks of one 2-D tracker, struct of arrays, one row per track in birth order.

    Subclasses add their state columns to :attr:`columns` and their arguments to
    :meth:`add`; :meth:`keep` filters every column (and anything a subclass keeps
    beside them) at once.

    Attributes
    ----------
    key : (N,) int64, a track's internal name, stable over its life and never reused
    birth_px : (N, 2) float64 px, the track's reference point when it was born
        (confirmation needs motion from it: the ghost a vehicle of the first frame
        leaves in a background model never moves)
    birth_frame : (N,) int64, the frame of the birth
    life : the life-cycle of each row (hits, misses, age, public id, frames held)
    ids : the public ids of this table, handed out at confirmation
    hold : the :class:`HoldPolicy` of :meth:`coast`
    """

    #: name → (shape of one row, dtype) of every column
    columns: ClassVar[Mapping[str, tuple[tuple[int, ...], type]]] = {
        "key": ((), np.int64), "birth_px": ((2,), np.float64), "birth_frame": ((), np.int64)}

    key: np.ndarray
    birth_px: np.ndarray
    birth_frame: np.ndarray

    def __init__(self, life: LifeCycleParams, hold: HoldPolicy):
        self.life_params, self.hold = life, hold
        self.life: list[LifeCycle] = []
        self.ids = IdCounter()
        self._next_key = 1
        for name, (shape, dtype) in self.columns.items():
            setattr(self, name, np.zeros((0, *shape), dtype))

    def __len__(self) -> int:
        return len(self.life)

    # -- views of the life-cycles ------------------------------------------------
    @property
    def confirmed(self) -> np.ndarray:
        """(N,) bool: the track has its public id."""
        return np.array([lc.confirmed for lc in self.life], dtype=bool)

    @property
    def misses(self) -> np.ndarray:
        """(N,) int64: misses in a row."""
        return np.array([lc.misses for lc in self.life], dtype=np.int64)

    @property
    def age(self) -> np.ndarray:
        """(N,) int64: frames since birth, counting the first."""
        return np.array([lc.age for lc in self.life], dtype=np.int64)

    def reported(self, output_coast: int) -> np.ndarray:
        """(N,) bool: the tracks a method reports — confirmed, and missed at most ``output_coast`` frames in a row."""
        return np.array([lc.confirmed and lc.misses <= output_coast for lc in self.life], dtype=bool)

    # -- rows ----------------------------------------------------------------------
    def add(self, frame: int, birth_px: np.ndarray, **columns: np.ndarray) -> np.ndarray:
        """Append tentative tracks born on ``frame`` at ``birth_px`` (M, 2), with the values
        of the subclass's other columns (each (M, …)); returns their rows (M,)."""
        if {"key", "birth_px", "birth_frame", *columns} != set(self.columns):
            raise TypeError(f"{type(self).__name__}.add: expected the columns {sorted(set(self.columns) - {'key'})}, "
                            f"found {sorted({'birth_px', 'birth_frame', *columns})}")
        n = len(np.asarray(birth_px).reshape(-1, 2))
        if n == 0:
            return np.zeros(0, np.int64)
        keys = np.arange(self._next_key, self._next_key + n, dtype=np.int64)
        values = {"key": keys, "birth_px": birth_px, "birth_frame": np.full(n, frame, np.int64), **columns}
        for name, (shape, dtype) in self.columns.items():
            v = np.asarray(values[name], dtype=dtype).reshape(n, *shape)
            setattr(self, name, np.concatenate([getattr(self, name), v]))
        self._next_key += n
        self.life += [LifeCycle(self.life_params) for _ in range(n)]
        return np.arange(len(self.life) - n, len(self.life))

    def keep(self, mask: np.ndarray) -> None:
        """Keep only the rows where ``mask`` (N,) is true, in every column."""
        mask = np.asarray(mask, dtype=bool)
        for name in self.columns:
            setattr(self, name, getattr(self, name)[mask])
        self.life = [lc for lc, k in zip(self.life, mask.tolist()) if k]

    def rows_of(self, keys: np.ndarray) -> np.ndarray:
        """The rows of tracks ``keys`` (every one in the table): keys grow with the rows."""
        return np.searchsorted(self.key, keys)

    # -- the life-cycle -------------------------------------------------------------
    def hit(self, rows: np.ndarray, may_confirm: np.ndarray | None = None) -> None:
        """Tracks ``rows`` (M,) were matched this frame; ``may_confirm`` (M,) bool (default
        all) lets a tentative one be confirmed.  Ids go to the newly confirmed in the order of ``rows``."""
        rows = np.asarray(rows, dtype=np.int64).tolist()
        ok = [True] * len(rows) if may_confirm is None else np.asarray(may_confirm, dtype=bool).tolist()
        for r, mc in zip(rows, ok):
            self.life[r].hit(self.ids, may_confirm=mc)

    def coast(self, rows: np.ndarray, speed: np.ndarray) -> np.ndarray:
        """Tracks ``rows`` (M,) found nothing this frame, moving at ``speed`` (M,): each is
        held (a stopped vehicle, :class:`HoldPolicy`; its motion is set to zero) or misses.
        Returns (M,) bool: which were held."""
        rows = np.asarray(rows, dtype=np.int64)
        held = np.zeros(len(rows), dtype=bool)
        for j, (r, s) in enumerate(zip(rows.tolist(), np.asarray(speed).tolist())):
            if self.hold.holds(self.life[r], s):
                self.life[r].hold()
                held[j] = True
            else:
                self.life[r].miss()
        if held.any():
            self.stop(rows[held])
        return held

    def stop(self, rows: np.ndarray) -> None:
        """Set the motion of tracks ``rows`` to zero (held in place); the subclass knows its motion."""
        raise NotImplementedError(f"{type(self).__name__} has no motion to stop")

    def bury(self, gone: np.ndarray) -> None:
        """Delete the dead (:attr:`LifeCycle.dead`) and the tracks that missed this frame
        while ``gone`` (N,) bool (out of the image)."""
        gone = np.asarray(gone, dtype=bool).tolist()
        keep = np.array([not (lc.dead or (lc.misses and g)) for lc, g in zip(self.life, gone)], dtype=bool)
        if not keep.all():
            self.keep(keep)


class GroundTrackTable(TrackTable):
    """kalman2d's tracks: a constant-velocity Kalman filter on the road plane per row, and
    the box drawn from its state.

    The box of a track: its foot is the projection of (x, y, 0) and its size the metric
    size s = size_px · z / f (z the camera depth of the foot), so boxes shrink and grow
    with distance.

    Attributes
    ----------
    bank : the filters (``bank.x`` (N, 4) [x, y, vx, vy] m, m/s; ``bank.P`` (N, 4, 4))
    size_m : (N, 2) float64 (w, h) · z / f, metres at unit depth
    birth_xy_m : (N, 2) float64 ground point of the birth (m)
    """

    columns = {**TrackTable.columns, "size_m": ((2,), np.float64), "birth_xy_m": ((2,), np.float64)}

    size_m: np.ndarray
    birth_xy_m: np.ndarray

    def __init__(self, life: LifeCycleParams, hold: HoldPolicy, dt: float, motion: MotionParams,
                 ground: GroundPlane, focal_px: np.ndarray):
        super().__init__(life, hold)
        self.bank = KalmanBank(dt, motion)
        self.ground = ground
        self.focal_px = np.asarray(focal_px, dtype=np.float64)  # (fx, fy)

    @property
    def x(self) -> np.ndarray:
        """(N, 4) states [x, y, vx, vy] (m, m/s)."""
        return self.bank.x

    @property
    def P(self) -> np.ndarray:
        """(N, 4, 4) state covariances."""
        return self.bank.P

    def speed(self) -> np.ndarray:
        """(N,) ground speed |v| (m/s)."""
        return np.hypot(self.bank.x[:, 2], self.bank.x[:, 3])

    def add(self, frame: int, birth_px: np.ndarray, xy_m: np.ndarray, R: np.ndarray,  # type: ignore[override]
            size_m: np.ndarray) -> np.ndarray:
        """Tracks born on ``frame`` from blobs with feet ``birth_px`` (M, 2) at ground points
        ``xy_m`` (M, 2) measured with noise ``R`` (M, 2, 2), boxes of metric size ``size_m`` (M, 2)."""
        self.bank.add(xy_m, R)
        return super().add(frame, birth_px, size_m=size_m, birth_xy_m=xy_m)

    def keep(self, mask: np.ndarray) -> None:
        self.bank.keep(np.asarray(mask, dtype=bool))
        super().keep(mask)

    def predict(self) -> None:
        """x⁻ = F x;  P⁻ = F P Fᵀ + Q, every track."""
        self.bank.predict()

    def update(self, rows: np.ndarray, z: np.ndarray, R: np.ndarray) -> None:
        """K = P⁻Hᵀ S⁻¹;  x = x⁻ + K y;  P = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ for tracks
        ``rows`` (M,) with ground points ``z`` (M, 2) of noise ``R`` (M, 2, 2)."""
        self.bank.update(rows, z, R)

    def stop(self, rows: np.ndarray) -> None:
        self.bank.x[rows, 2:] = 0.0

    def boxes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(N, 4) boxes (pixel-index form), (N, 2) feet (px) and (N,) depths of the current states
        (NaN for a state behind the camera):  foot = π(x, y, 0);  size_px = s · f / z."""
        uv, z = self.ground.project(self.bank.x[:, :2])
        with np.errstate(invalid="ignore", divide="ignore"):
            size_px = self.size_m * self.focal_px / z[:, None]
        return box_from_foot(uv, size_px), uv, z


class BoxTrackTable(TrackTable):
    """klt's tracks: an image box per row, moved by its feature points' median flow.

    Attributes
    ----------
    box : (N, 4) float64 pixel-index boxes
    vel_px : (N, 2) float64 the box's motion, px per frame
    """

    columns = {**TrackTable.columns, "box": ((4,), np.float64), "vel_px": ((2,), np.float64)}

    box: np.ndarray
    vel_px: np.ndarray

    def add(self, frame: int, box: np.ndarray) -> np.ndarray:  # type: ignore[override]
        """Tracks born on ``frame`` from blobs ``box`` (M, 4), standing still; born at their centres."""
        box = np.asarray(box, dtype=np.float64).reshape(-1, 4)
        return super().add(frame, box_centre(box), box=box, vel_px=np.zeros((len(box), 2)))

    def predicted_boxes(self) -> np.ndarray:
        """(N, 4) the boxes moved by one frame of their motion: b⁻ = b + (v, v)."""
        return self.box + np.concatenate([self.vel_px, self.vel_px], axis=1)

    def speed(self) -> np.ndarray:
        """(N,) |v| (px per frame)."""
        return np.linalg.norm(self.vel_px, axis=1)

    def stop(self, rows: np.ndarray) -> None:
        self.vel_px[rows] = 0.0
