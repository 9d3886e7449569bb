"""The per-track record of ``kcmk3d`` and the placement of a model on a blob box.

:func:`place_on_box` is the measurement selection of a vehicle whose blob no other model
touches: a vectorised search over a grid of ground positions around the prediction for the
projected model (the track's shape and yaw) whose box best overlaps the blob's (IoU).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from filterpy.kalman import KalmanFilter

from synth.camera import Camera
from synth.vehicle import Pose, vertices_world_batch

from ...boxes import box_iou
from .constrained import KernelLayout
from .geometry import project_models
from .kalman3d import wrap_angle

__all__ = ["Vehicle", "footprints", "footprint_overlap", "nearest_lost", "place_on_box", "place_types_on_box", "shape_distance",
           "misplaced_track"]
_N_CELLS = 24  # 3 × 8 (the default kernels.KernelParams); the method sets q to its own size


@dataclass
class Vehicle:
    """One tracked vehicle.

    id : the track id;  kf : its pose filter (:mod:`.kalman3d`);  shape : (12,) parameters;
    vtype : the vehicle type;  q : (11, n) reference histograms, has_q : (11,) which are set;
    layout : the 2-D form's eq. 3 constants;  state : occlusion state of this frame (eq. 5);
    lost : frames in a row without a measurement (total occlusion);  avg_simi : eq. 4 this frame;
    unsupported : frames in a row without a blob under the model;  model : type and shape refinement
    cover_ref : the foreground cover of its model box while in view (:func:`.occlusion.scene_occlusion`);
    coast : hidden by something untracked this frame (no image measurement)
    refined : this frame's pose refined on the FES (step 6), None where there is none
    cut_only : the image border cuts its model and no tracked model hides it this frame: what eq. 5
        reads as hidden is outside the image, not behind anything (reported normal)
    reported : the occlusion state it reports this frame (eq. 5 on the kernels large enough to
        measure, :meth:`.method.KCMK3D._justify`); ``state`` weighs its measurements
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
    cover_ref: float = float("nan")
    coast: bool = False
    refined: np.ndarray | None = None
    cut_only: bool = False
    reported: int = 0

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


def nearest_lost(vehicles: list, pose: np.ndarray, shape: np.ndarray, gate_m: float, tau_shape: float):
    """The lost track (``lost`` ≥ 1) whose motion prediction is within ``gate_m`` of ``pose`` and whose
    shape is within ``tau_shape`` (:func:`shape_distance`) of ``shape``, the nearest such; None if none."""
    best, best_d = None, gate_m
    for v in vehicles:  # a handful of tracks
        if v.lost == 0:
            continue
        d = float(np.hypot(*(v.pose[:2] - pose[:2])))
        if d < best_d and shape_distance(v.shape, shape) < tau_shape:
            best, best_d = v, d
    return best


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


def place_types_on_box(camera: Camera, box: np.ndarray, shapes: np.ndarray, foot_m: np.ndarray, yaw: float,
                       along_m: float = 2.0, across_m: float = 1.0, step_m: float = 0.1) -> tuple[float, int, np.ndarray]:
    """The model among ``shapes`` (S, 12), heading ``yaw``, and its ground position within
    ±``along_m`` (along the heading) and ±``across_m`` of ``foot_m`` (2,) whose projected box best
    overlaps ``box`` (4,): (IoU, shape index, pose (3,)) — a model seeded by a blob too small
    for a 3-D fit."""
    iou, k, origin = _best_placement(camera, np.asarray(box, float), np.asarray(foot_m, float), float(yaw),
                                     np.atleast_2d(np.asarray(shapes, float)), _grid(step_m, along_m),
                                     _grid(step_m, across_m))
    return iou, k, np.array([origin[0], origin[1], float(yaw)])


def footprints(shapes: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """(N, 4, 2) ground footprints (the bottom rectangle's corners, metres) of the models
    ``shapes`` (N, 12) at ``poses`` (N, 3)."""
    return vertices_world_batch(np.atleast_2d(shapes), np.atleast_2d(poses))[:, :4, :2]


def footprint_overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(len(a), len(b)) shared ground area of footprints ``a`` (N, 4, 2) and ``b`` (M, 4, 2)
    as a fraction of the smaller one's: two vehicles cannot stand on the same road, so a
    large overlap is one vehicle seen twice."""
    out = np.zeros((len(a), len(b)))
    for i, pa in enumerate(np.asarray(a, np.float32)):  # a handful of models each side
        area_a = abs(cv2.contourArea(pa))
        for j, pb in enumerate(np.asarray(b, np.float32)):
            inter, _ = cv2.intersectConvexConvex(pa, pb)
            smaller = min(area_a, abs(cv2.contourArea(pb)))
            out[i, j] = inter / smaller if smaller > 0 else 0.0
    return out


def misplaced_track(camera: Camera, birth_box: np.ndarray, birth_pose: np.ndarray, birth_shape: np.ndarray,
                    track_boxes: np.ndarray, track_shapes: np.ndarray, track_poses: np.ndarray,
                    blob_boxes: np.ndarray, gate_m: float, tau_shape: float, min_iou: float,
                    max_across_m: float = 1.75) -> tuple[int, np.ndarray] | None:
    """Is a birth the rest of a tracked vehicle whose model lags or points the wrong way?  The
    tracked model's box ``track_boxes[k]`` touches the birth's ``birth_box`` (4,), its pose is within
    ``gate_m`` of ``birth_pose`` (3,) and no more than ``max_across_m`` (half a lane) across the
    birth's heading (a model lags along its vehicle's motion; a vehicle in the next lane is beside
    it), its shape within
    ``tau_shape`` of ``birth_shape``, and the
    detector's blob that holds the birth's box is *one* vehicle: the tracked shape, heading as the
    birth or as the track, placed on that blob box (:func:`place_on_box`, ±1.5 m) overlaps it by IoU ≥ ``min_iou``
    (two vehicles in one blob do not fit one model).  Returns (k, the pose placed) of the nearest
    such track, or None."""
    if not len(track_boxes) or not len(blob_boxes):
        return None
    b = np.asarray(birth_box, float)
    ix = np.clip(np.minimum(b[2], blob_boxes[:, 2]) - np.maximum(b[0], blob_boxes[:, 0]), 0, None)
    iy = np.clip(np.minimum(b[3], blob_boxes[:, 3]) - np.maximum(b[1], blob_boxes[:, 1]), 0, None)
    # the blob holding the birth: most of the birth's box inside it
    area = max((b[2] - b[0]) * (b[3] - b[1]), 1e-9)
    inside = ix * iy / area
    if inside.max() < 0.5:
        return None
    blob = blob_boxes[int(np.argmax(inside))]
    offset = birth_pose[:2] - np.asarray(track_poses)[:, :2]
    d = np.hypot(*offset.T)
    # the offset across the birth's heading h: |o × h|
    across = np.abs(offset[:, 0] * np.sin(birth_pose[2]) - offset[:, 1] * np.cos(birth_pose[2]))
    touch = (track_boxes[:, 0] <= b[2]) & (track_boxes[:, 2] >= b[0]) & (track_boxes[:, 1] <= b[3]) \
        & (track_boxes[:, 3] >= b[1])
    for k in np.argsort(d):  # a handful of tracks
        if not touch[k] or d[k] >= gate_m or across[k] > max_across_m or \
                shape_distance(track_shapes[k], birth_shape) >= tau_shape:
            continue
        # heading as the birth (its motion) or as the track
        tries = [place_on_box(camera, blob, track_shapes[k], np.r_[birth_pose[:2], yaw], half_m=1.5)
                 for yaw in (birth_pose[2], track_poses[k][2])]
        iou, pose = max(tries, key=lambda t: t[0])
        if iou >= min_iou:
            return int(k), pose
    return None
