"""The per-track record of ``kcmk3d`` and the placement of a model on a blob box.

:func:`place_on_box` is the measurement selection of a vehicle whose blob no other model
touches: a vectorised search over a grid of ground positions around the prediction for the
projected model (the track's shape and yaw) whose box best overlaps the blob's (IoU).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from filterpy.kalman import KalmanFilter

from synth.camera import Camera
from synth.vehicle import Pose

from ...boxes import box_iou
from .constrained import KernelLayout
from .geometry import project_models
from .kalman3d import wrap_angle

__all__ = ["Vehicle", "place_on_box", "shape_distance"]
_N_CELLS = 24  # 3 × 8 (the default kernels.KernelParams); the method sets q to its own size


@dataclass
class Vehicle:
    """One tracked vehicle.

    id : the track id;  kf : its pose filter (:mod:`.kalman3d`);  shape : (12,) parameters;
    vtype : the vehicle type;  q : (11, n) reference histograms, has_q : (11,) which are set;
    layout : the 2-D form's eq. 3 constants;  state : occlusion state of this frame (eq. 5);
    lost : frames in a row without a measurement (total occlusion);  avg_simi : eq. 4 this frame;
    unsupported : frames in a row without a blob under the model;  model : type and shape refinement
    """

    id: int
    kf: KalmanFilter
    shape: np.ndarray
    vtype: str
    q: np.ndarray = field(default_factory=lambda: np.full((11, _N_CELLS), 1.0 / _N_CELLS))
    has_q: np.ndarray = field(default_factory=lambda: np.zeros(11, bool))
    layout: KernelLayout | None = None
    state: int = 0
    lost: int = 0
    avg_simi: float = 1.0
    unsupported: int = 0
    model: object = None  # its .lifecycle.TrackModel (type and shape)

    @property
    def pose(self) -> np.ndarray:
        """(3,) x, y, yaw of the filter's state."""
        x = self.kf.x[:3, 0].astype(float).copy()
        x[2] = float(wrap_angle(x[2]))
        return x

    def pose_value(self) -> Pose:
        p = self.pose
        return Pose(float(p[0]), float(p[1]), float(p[2]))


def shape_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Mean relative difference of two shapes' 12 parameters, mean |a − b| / mean(|a|, |b|)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.mean(np.abs(a - b) / np.maximum(0.5 * (np.abs(a) + np.abs(b)), 1e-3)))


def _grid(step: float, half: float) -> np.ndarray:
    return np.arange(-half, half + 1e-9, step)


def _best_placement(camera: Camera, box: np.ndarray, centre: np.ndarray, yaw: float, shapes: np.ndarray,
                    along: np.ndarray, across: np.ndarray) -> tuple[float, int, np.ndarray]:
    """The (IoU, shape index, origin) whose projected model box best overlaps ``box`` (4,), over
    ``shapes`` (S, 12) × origins ``centre`` + a·heading + b·normal (a ∈ along, b ∈ across)."""
    h = np.array([np.cos(yaw), np.sin(yaw)])
    n = np.array([-h[1], h[0]])
    A, Bq = np.meshgrid(along, across, indexing="ij")
    origins = centre + A.reshape(-1, 1) * h + Bq.reshape(-1, 1) * n  # (G, 2)
    S, G = len(shapes), len(origins)
    poses = np.column_stack([np.tile(origins, (S, 1)), np.full(S * G, yaw)])
    uv, depth = project_models(camera, np.repeat(shapes, G, axis=0), poses)
    W, H = camera.width, camera.height
    with np.errstate(invalid="ignore"):
        lo = np.clip(uv.min(axis=1), 0, [W - 1, H - 1])
        hi = np.clip(uv.max(axis=1), 0, [W - 1, H - 1])
    boxes = np.concatenate([lo, hi], axis=1)
    iou = box_iou(boxes, box)[:, 0]
    iou[~np.all(np.isfinite(boxes), axis=1) | ~np.all(depth > 0, axis=1)] = -1.0
    k = int(np.argmax(iou))
    return float(iou[k]), k // G, origins[k % G]


def place_on_box(camera: Camera, box: np.ndarray, shape: np.ndarray, pose: np.ndarray, half_m: float = 1.0,
                 step_m: float = 0.1) -> tuple[float, np.ndarray]:
    """The ground position within ±``half_m`` of ``pose`` (3,) (yaw kept) at which the model
    ``shape`` (12,) projects to the box that best overlaps ``box`` (4,): (IoU, pose (3,))."""
    iou, _, origin = _best_placement(camera, np.asarray(box, float), np.asarray(pose[:2], float), float(pose[2]),
                                     np.asarray(shape, float)[None], _grid(step_m, half_m), _grid(step_m, half_m))
    return iou, np.array([origin[0], origin[1], pose[2]])
