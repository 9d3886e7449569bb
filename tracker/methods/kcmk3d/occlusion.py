"""Occlusion justification (Lee 2013 §3.2, eq. 4–5) and the vertices of a model that
other tracked vehicles' models hide.

Eq. 4, the average similarity of the K_v visible kernels:

    avg.simi = (Σ_{i ∈ K_v} simi_i) / K_v

Eq. 5 with N_v the number of the model's visible vertices hidden by something
else (here: by another tracked vehicle's fitted model):

    normal  : avg.simi > α1  and  N_v < β1
    total   : avg.simi ≤ α2  or   N_v ≥ β2
    partial : otherwise, i.e. α1 ≥ avg.simi > α2 or β1 ≤ N_v < β2

The paper prints the partial row as "β1 ≥ N_v > β2", which no N_v meets for
β1 = 3 < β2 = 5; it is read as β1 ≤ N_v < β2 (design notes, algorithms.md §3),
and where both the partial and the total row hold (α2 < avg.simi ≤ α1 with
N_v ≥ β2) the total row wins, as the thresholds are ordered.  No visible kernel
(K_v = 0) gives avg.simi = 0: total.

Eq. 4 counts a visible kernel only where its projected area holds enough pixels for its
histogram to say anything (``min_kernel_px2``): below about 20 px² the K-L similarity of an
unoccluded kernel to its reference is as low as that of a hidden one (measured on
highway_multi at 640×480: median 0.53 unoccluded against 0.70 partly hidden under 5 px², 0.87
against 0.79 at 40–80 px²).  A vehicle whose visible kernels are all smaller has no avg.simi
(NaN): its appearance says nothing, and eq. 5 reads N_v alone,

    normal : N_v < β1;   partial : β1 ≤ N_v < β2;   total : N_v ≥ β2.

The state a track *reports* is, with ``report="silhouette"`` (the default), read from the models'
silhouettes as the ground truth's rule reads it from the render: h, the fraction of the model's
silhouette (inside the image) that the silhouettes of the tracked models in front of it (mean camera
depth smaller, boxes touching) cover,

    total : h ≥ h_total;   partial : h > h_partial;   normal : otherwise,

raised to total where avg.simi ≤ α2 (no kernel left to see) and by occlusion by what no model
stands for; ``report="eq5"`` reports eq. 5 itself (docs/kcmk3d-tracking.md, "Occlusion reported
from the silhouettes").  Either way eq. 5 is the state that weighs the measurements.

Hidden vertices: a point P of one model is hidden by another model when the
segment from the camera centre C to P crosses one of that model's faces F
before P — X(s) = C + s (P − C) meets F's plane n_F·X = d_F at
s* = (d_F − n_F·C) / (n_F·(P − C)) with 0 < s* < 1 − ε — and P's image lies in
F's projected polygon (undistorted normalised coordinates, where straight edges
stay straight).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from synth.camera import Camera
from synth.vehicle import BOTTOM_FACE, KERNELS, N_KERNELS

from ...boxes import box_iou
from .geometry import FACE_INDEX, project_models
from .kernels import inside_polygons

__all__ = ["OcclusionParams", "NORMAL", "PARTIAL", "TOTAL", "average_similarity", "justify", "scene_occlusion",
           "rays_blocked", "measured_similarity",
           "hidden_by_others", "kernel_test_points", "hidden_fractions", "in_front", "report_base",
           "silhouette_states", "REPORTS"]

NORMAL, PARTIAL, TOTAL = 0, 1, 2  # indices into tracker.track.OCCLUSION_STATES
_FACES = tuple(KERNELS) + (BOTTOM_FACE,)
_FACE_INDEX = np.array([list(f) + [f[-1]] * (6 - len(f)) for f in _FACES], dtype=np.intp)  # (12, 6)
_EPS_S = 1e-4
REPORTS = ("silhouette", "eq5")


@dataclass(frozen=True)
class OcclusionParams:
    """The thresholds of eq. 5 (the paper's values by default), and of occlusion by what no model
    stands for (:func:`scene_occlusion`): ``hidden_cover`` (total below it, 0: off) and
    ``cover_drop`` (partial below this fraction of the track's own cover, 0: off), not where a
    blob of ``seen_blob_ratio`` of the model box's area touches it (:func:`.evidence.scene_watch`).
    ``min_kernel_px2``: the projected area (px²) a visible kernel needs to count in eq. 4 (0: every
    visible kernel counts, the paper's eq. 4).  ``report``: the state a track reports — "silhouette"
    (h, the fraction of its silhouette under the tracked models in front: total from
    ``total_hidden``, partial above ``partial_hidden``) or "eq5" (eq. 5 itself)."""

    alpha1: float = 0.6
    alpha2: float = 0.2
    beta1: int = 3
    beta2: int = 5
    hidden_cover: float = 0.05
    cover_drop: float = 0.7
    cover_rate: float = 0.2
    seen_blob_ratio: float = 0.7
    min_kernel_px2: float = 20.0
    report: str = "silhouette"
    partial_hidden: float = 0.15
    total_hidden: float = 0.97

    def __post_init__(self) -> None:
        if self.report not in REPORTS:
            raise ValueError(f"occlusion 'report': expected one of {', '.join(REPORTS)}, found {self.report!r}")
        if not 0 <= float(self.partial_hidden) < float(self.total_hidden) <= 1:
            raise ValueError(f"occlusion 'partial_hidden', 'total_hidden': expected 0 ≤ partial < total ≤ 1, found "
                             f"{self.partial_hidden!r}, {self.total_hidden!r}")
        for name in ("hidden_cover", "cover_drop", "cover_rate", "seen_blob_ratio"):
            if not 0 <= float(getattr(self, name)) <= 1:
                raise ValueError(f"occlusion {name!r}: expected a fraction in [0, 1], found {getattr(self, name)!r}")
        if not (math.isfinite(float(self.min_kernel_px2)) and float(self.min_kernel_px2) >= 0):
            raise ValueError(f"occlusion 'min_kernel_px2': expected a finite area ≥ 0 (px²), found "
                             f"{self.min_kernel_px2!r}")
        if not 0 <= self.alpha2 < self.alpha1 <= 1:
            raise ValueError(f"occlusion 'alpha1', 'alpha2': expected 0 ≤ α2 < α1 ≤ 1, found α1 = {self.alpha1!r}, "
                             f"α2 = {self.alpha2!r}")
        if not 0 < self.beta1 < self.beta2:
            raise ValueError(f"occlusion 'beta1', 'beta2': expected 0 < β1 < β2, found β1 = {self.beta1!r}, "
                             f"β2 = {self.beta2!r}")


def average_similarity(simi: np.ndarray, visible: np.ndarray) -> np.ndarray:
    """Eq. 4 over the last axis: avg.simi = Σ_{visible} simi_i / K_v (0 where K_v = 0)."""
    k_v = visible.sum(-1)
    total = np.where(visible, simi, 0.0).sum(-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(k_v > 0, total / np.maximum(k_v, 1), 0.0)


def measured_similarity(simi: np.ndarray, visible: np.ndarray, areas_px2: np.ndarray,
                        params: OcclusionParams = OcclusionParams()) -> np.ndarray:
    """Eq. 4 over the visible kernels of at least ``min_kernel_px2`` (``areas_px2``, the same shape
    as ``visible``); NaN where kernels are visible but none is that large (no appearance evidence),
    0 where none is visible (total)."""
    visible = np.asarray(visible, bool)
    big = visible & (np.asarray(areas_px2, float) >= params.min_kernel_px2)
    a = average_similarity(simi, big)
    return np.where(~big.any(-1) & visible.any(-1), np.nan, a)


def justify(avg_simi: np.ndarray, n_v: np.ndarray, params: OcclusionParams = OcclusionParams()) -> np.ndarray:
    """Eq. 5: the occlusion state (:data:`NORMAL`, :data:`PARTIAL`, :data:`TOTAL`) of each
    (avg.simi, N_v) pair, broadcast; int64.  A NaN avg.simi (no kernel large enough to measure,
    :func:`measured_similarity`) leaves the state to N_v."""
    a = np.asarray(avg_simi, dtype=np.float64)
    n = np.asarray(n_v)
    seen = ~np.isnan(a)
    total = (seen & (a <= params.alpha2)) | (n >= params.beta2)  # avg.simi ≤ α2 or N_v ≥ β2
    normal = (~seen | (a > params.alpha1)) & (n < params.beta1)  # avg.simi > α1 and N_v < β1
    return np.where(total, TOTAL, np.where(normal, NORMAL, PARTIAL)).astype(np.int64)


def report_base(avg_simi: np.ndarray, n_v: np.ndarray, params: OcclusionParams = OcclusionParams()) -> np.ndarray:
    """The reported state before the scene's occluders (:func:`scene_occlusion`) and, with
    ``report="silhouette"``, before the silhouettes (:func:`silhouette_states`) raise it:
    eq. 5 (``report="eq5"``), or total where the measured avg.simi ≤ α2 (a NaN: normal), else normal."""
    if params.report == "eq5":
        return justify(avg_simi, n_v, params)
    a = np.asarray(avg_simi, dtype=np.float64)
    return np.where(~np.isnan(a) & (a <= params.alpha2), TOTAL, NORMAL).astype(np.int64)


def silhouette_states(hidden: np.ndarray, params: OcclusionParams = OcclusionParams()) -> np.ndarray:
    """The state of each hidden fraction h of a silhouette: total where h ≥ ``total_hidden``, partial
    where h > ``partial_hidden``, else normal (int64)."""
    h = np.asarray(hidden, dtype=np.float64)
    return np.where(h >= params.total_hidden, TOTAL, np.where(h > params.partial_hidden, PARTIAL, NORMAL)).astype(np.int64)


def in_front(depth_m: np.ndarray, boxes_px: np.ndarray, i: int) -> list[int]:
    """The models in front of model ``i``: mean camera depth smaller (``depth_m`` (T,)) and their boxes
    (``boxes_px`` (T, 4)) touching its box — the occluders of the silhouette report and of the masked
    refinement (:func:`.refinement.models_in_front`)."""
    return [j for j in range(len(depth_m)) if j != i and depth_m[j] < depth_m[i]
            and box_iou(boxes_px[i], boxes_px[j])[0, 0] > 0]


def _fill_in_box(uv: np.ndarray, depth: np.ndarray, x0: int, y0: int, w: int, h: int) -> np.ndarray:
    """(h, w) bool: the pixels of the box at (x0, y0) that the projected models ``uv`` (M, 16, 2)
    cover (every face filled; a model with a vertex behind the camera covers nothing)."""
    mask = np.zeros((h, w), np.uint8)
    for n in range(len(uv)):
        if not np.all(depth[n] > 0.1):
            continue
        pts = np.round((uv[n] - (x0, y0)) * 4).astype(np.int32)  # 2 bits of sub-pixel precision
        for f in range(FACE_INDEX.shape[0]):  # one fill per face: fillPoly of several is even-odd
            cv2.fillPoly(mask, [pts[FACE_INDEX[f]]], 1, lineType=cv2.LINE_8, shift=2)
    return mask.astype(bool)


def hidden_fractions(camera: Camera, shapes: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """(T,) the fraction h of each model's silhouette inside the image that the silhouettes of the
    models in front of it (:func:`in_front`) cover (``shapes`` (T, 12), ``poses`` (T, 3)):
    h = |S_i ∩ ∪_{j in front} S_j| / |S_i|, 0 where nothing is in front or S_i is empty."""
    shapes, poses = np.asarray(shapes, float).reshape(-1, 12), np.asarray(poses, float).reshape(-1, 3)
    T = len(poses)
    h = np.zeros(T)
    if T < 2:
        return h
    uv, depth = project_models(camera, shapes, poses)
    # a model with a vertex behind the camera covers nothing (as _fill_in_box draws it): an empty box
    drawn = np.all(np.isfinite(uv), axis=(1, 2)) & np.all(depth > 0.1, axis=1)
    uv_ok = np.where(drawn[:, None, None], uv, 0.0)
    lo = np.clip(np.floor(uv_ok.min(axis=1)), 0, [camera.width, camera.height]).astype(int)
    hi = np.where(drawn[:, None], np.clip(np.ceil(uv_ok.max(axis=1)) + 1, 0, [camera.width, camera.height]),
                  lo).astype(int)
    boxes = np.concatenate([lo, hi - 1], axis=1).astype(float)
    z = depth.mean(axis=1)
    for i in range(T):  # the tracks of a frame (a handful)
        front = [j for j in in_front(z, boxes, i) if drawn[j]]
        if not front or np.any(hi[i] <= lo[i]):
            continue
        # one canvas that holds every model drawn whole (a polygon cut by the canvas fills a few pixels
        # otherwise): the box of the track and those in front, inside the image
        (x0, y0), (x1, y1) = lo[[i] + front].min(axis=0), hi[[i] + front].max(axis=0)
        own = _fill_in_box(uv[i:i + 1], depth[i:i + 1], x0, y0, x1 - x0, y1 - y0)
        n = int(own.sum())
        if n:
            h[i] = (own & _fill_in_box(uv[front], depth[front], x0, y0, x1 - x0, y1 - y0)).sum() / n
    return h


def scene_occlusion(states: np.ndarray, cover: np.ndarray, cover_ref: np.ndarray, watched: np.ndarray,
                    params: OcclusionParams = OcclusionParams(),
                    whole_blob: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Occlusion by something no model stands for (a parked truck, a wall, a sign), which eq. 5's
    N_v (tracked occluders only) cannot see, from the foreground under each predicted model box.

    A moving vehicle in view shows foreground over its silhouette: its box cover c (the fraction of
    foreground pixels) stays near its own reference c_ref.  For the ``watched`` tracks (moving, the
    model inside the image, nothing tracked hiding it) without a ``whole_blob`` beside the model
    (a vehicle in full view whose model slid off it: :func:`.evidence.scene_watch`):

        total    : c < c_hidden
        partial  : c < drop · c_ref  (what is left in view is the occluder's edge and part of the
                   vehicle: the image measurements are not trusted, the track coasts)
        c_ref ← c on the first normal frame, then (1 − λ) c_ref + λ c on every frame not total

    Returns (states, coast (T,) bool: hidden by the scene this frame, c_ref updated)."""
    states = np.asarray(states).copy()
    c, ref = np.asarray(cover, float), np.asarray(cover_ref, float).copy()
    w = np.asarray(watched, bool)
    h = w if whole_blob is None else w & ~np.asarray(whole_blob, bool)  # not vetoed by a whole blob
    total = h & (c < params.hidden_cover) if params.hidden_cover > 0 else np.zeros_like(w)
    drop = h & np.isfinite(ref) & (c < params.cover_drop * ref) if params.cover_drop > 0 else np.zeros_like(w)
    states[total] = TOTAL
    states[drop & ~total] = np.maximum(states[drop & ~total], PARTIAL)
    coast = total | drop
    # the reference follows the cover while the vehicle is in view — on coasting frames too, so a
    # vehicle whose box fills differently (turning, nearer) is trusted again after a few frames
    seen = w & ~total & (np.isfinite(ref) | (states == NORMAL))
    lam = params.cover_rate
    ref[seen] = np.where(np.isfinite(ref[seen]), (1 - lam) * ref[seen] + lam * c[seen], c[seen])
    return states, coast, ref


def rays_blocked(C: np.ndarray, points: np.ndarray, xy_points: np.ndarray, V_others: np.ndarray,
                 xy_others: np.ndarray) -> np.ndarray:
    """(P,) bool: the sight line from ``C`` (3,) to each of ``points`` (P, 3) crosses a face
    of one of the models ``V_others`` (M, 16, 3) before the point.  ``xy_points`` (P, 2) and
    ``xy_others`` (M, 16, 2) are the same points in undistorted normalised image coordinates."""
    P = len(points)
    if P == 0 or len(V_others) == 0:
        return np.zeros(P, dtype=bool)
    Pf = V_others[:, _FACE_INDEX]  # (M, 12, 6, 3)
    # Newell: n = Σ p_i × p_{i+1};  d = n·p_0
    n = np.cross(Pf, np.roll(Pf, -1, axis=2)).sum(axis=2)  # (M, 12, 3)
    d = np.einsum("mfk,mfk->mf", n, Pf[:, :, 0])
    ray = points - C  # (P, 3)
    denom = np.einsum("mfk,pk->mfp", n, ray)
    with np.errstate(divide="ignore", invalid="ignore"):
        # s* = (d_F − n_F·C) / (n_F·(P − C))
        s = (d - n @ C)[..., None] / denom
    crosses = np.isfinite(s) & (s > 0) & (s < 1 - _EPS_S)  # (M, 12, P)
    inside = inside_polygons(xy_others[:, _FACE_INDEX], xy_points)  # (M, 12, P)
    return np.any(crosses & inside, axis=(0, 1))


def kernel_test_points(V: np.ndarray) -> np.ndarray:
    """(11, 7, 3): each kernel's vertices (padded to 6) pulled 5 % towards its centroid, then
    the centroid — the points that say whether another vehicle hides part of the kernel."""
    idx = _FACE_INDEX[:N_KERNELS]
    c = np.stack([V[list(f)].mean(axis=0) for f in KERNELS])  # (11, 3)
    pts = c[:, None] + 0.95 * (V[idx] - c[:, None])
    return np.concatenate([pts, c[:, None]], axis=1)


def hidden_by_others(camera: Camera, V: np.ndarray, visible_kernels: np.ndarray,
                     V_others: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Which of a model's visible vertices, and which of its visible kernels, other models hide.

    Parameters
    ----------
    V : (16, 3) the model's world vertices;  visible_kernels : (11,) its completely visible kernels
    V_others : (M, 16, 3) the other tracked vehicles' fitted models

    Returns
    -------
    hidden_vertices : (16,) bool — a vertex of a visible kernel that another model hides (N_v = sum)
    occluded_kernels : (11,) bool — a visible kernel with a test point another model hides
    """
    visible_kernels = np.asarray(visible_kernels, dtype=bool)
    own = np.zeros(16, dtype=bool)
    for k in np.flatnonzero(visible_kernels):
        own[list(KERNELS[k])] = True
    if len(V_others) == 0 or not own.any():
        return np.zeros(16, dtype=bool), np.zeros(N_KERNELS, dtype=bool)
    T = kernel_test_points(V)[visible_kernels].reshape(-1, 3)
    pts = np.concatenate([V[own], T])
    C = camera.center_world
    allpts = np.concatenate([pts, np.asarray(V_others).reshape(-1, 3)])
    Xc = camera.world_to_camera(allpts)
    with np.errstate(divide="ignore", invalid="ignore"):
        xy = Xc[:, :2] / Xc[:, 2:3]
    blocked = rays_blocked(C, pts, xy[:len(pts)], np.asarray(V_others), xy[len(pts):].reshape(-1, 16, 2))
    hidden_v = np.zeros(16, dtype=bool)
    hidden_v[own] = blocked[:own.sum()]
    occluded = np.zeros(N_KERNELS, dtype=bool)
    occluded[visible_kernels] = blocked[own.sum():].reshape(-1, 7).any(axis=1)
    return hidden_v, occluded
