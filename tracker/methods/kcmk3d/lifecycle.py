"""Births of 3-D tracks from blobs that a fitted model explains, and a track's type and shape.

Shared by ``kcmk3d`` and ``pf3d`` on top of the shared blob detector
(:class:`tracker.detect.BlobDetector`, which stays as it is):

1. *residual blobs*: the foreground mask less the projected silhouettes of the
   models already tracked, opened, in connected components large enough for a
   vehicle — a blob wholly explained by tracks leaves nothing; a merged blob that
   holds a tracked vehicle and a new one leaves the new one (the merged blob is
   split by the fitted models);
2. *candidates*: residual blobs clear of the image border (a cut blob's foot slides
   along the border) associated frame to frame by the nearest ground-contact point
   (the blob's back-projected bottom centre) within ``gate_m``;
3. *births*: a candidate seen in ``n_init`` frames that has moved ``min_motion_m``
   over its last ``max_history`` frames (heading = its direction of motion) is
   fitted: the position is moved until the preset's projected bottom centre meets
   the blob's, then each type's pose is refined (:func:`.emna.fit_type`); it is born when the best model (by
   :func:`type_score`) explains edges
   (mean FES support per rectangle ≥ ``min_support``) and covers the blob (box IoU ≥
   ``min_iou``).  A ghost (a hole left in the background model) neither moves nor
   shows a vehicle's edges.

:class:`TrackModel` keeps a track's type (:func:`type_score`, unbiased by size, summed over its first frames) and
shape (:class:`.emna.ShapeAccumulator` over frames spread along the track).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from synth.camera import Camera
from synth.vehicle import VEHICLE_TYPES, preset

from ...boxes import clip_boxes
from ...detect import pixels_per_metre
from ...ground import GroundPlane
from .emna import EMNASettings, ShapeAccumulator, fit_type
from .evidence import foot_cut
from .fes import FrameFeatures, edge_support, fes_scores
from .geometry import FACE_INDEX, project_models
from .vehicles import footprint_overlap, footprints, place_types_on_box

__all__ = ["BirthParams", "SmallBirthParams", "Birth", "ModelBirths", "TrackModel", "model_boxes", "silhouette_mask",
           "outside_fraction", "type_score"]


@dataclass(frozen=True)
class BirthParams:
    """Parameters of births and of a track's type and shape.

    Attributes
    ----------
    n_init : frames a candidate blob is seen before it may be born
    gate_m : candidate association gate between frames (ground metres)
    min_motion_m : a candidate must have moved this far over its kept frames (its
        heading and speed come from that motion)
    max_history : frames a candidate keeps (its motion is measured over them)
    min_size_px : a blob whose box's longer side is shorter is too small to fit a model: a
        preset is placed on its box instead (:func:`.vehicles.place_types_on_box`, the type whose
        projected box overlaps it best, IoU ≥ ``min_placed_iou``) and refined as it grows
    min_box_px : a blob whose box's longer side is shorter is no candidate at all (the default
        keeps every candidate a 3-D fit, as ``pf3d`` measured it; ``kcmk3d`` places presets on
        blobs from 10 px, :class:`SmallBirthParams`)
    small_clear_px : a blob too small for a fit is born only clear of every tracked model's box by
        this margin (a sliver a lagging model leaves uncovered touches it)
    min_support : least mean FES per rectangle of the fitted model (0: its rectangles
        see edges of g_ref − g_floor on average; measured: 1.0–1.4 on clear vehicles,
        about −1 for a preset fitted to bare road)
    min_iou : box IoU of the fitted model's projection and the blob
    max_iou_tracked : a fitted model overlapping a tracked one by this box IoU is not born
    max_footprint_overlap : nor one whose ground footprint shares this fraction of the smaller
        footprint with a tracked model's (two vehicles cannot stand on the same road: it is the
        tracked vehicle, its model lagging or misfitted, seen again)
    min_area_m2 : a residual blob smaller than this much road is dropped
    open_px : opening of the residual mask (slivers along a tracked model's outline)
    type_frames : frames whose type scores are summed before the type is fixed
    type_every : frames between two of them
    shape_frames : frames kept for the shape fit (spaced ``shape_first_every`` frames until its first
        fit, ``shape_every`` after)
    shape_every : frames between two shape observations
    shape_first_every : frames between two of them until the first shape fit (a vehicle is often
        largest in its first frames, and every frame before the fit carries the preset's error)
    max_types : presets fitted at birth (those whose projected box fits the blob best)
    type_outside_weight : w_out of a type frame's score (:func:`type_score`): mean FES per rectangle
        less w_out × the fraction of the preset's projected silhouette off the foreground (the
        summed FES favours bigger presets: more rectangles collect support)
    cut_top : a blob cut by the image's top border only, of at least ``min_size_px``, is a candidate
        too (a vehicle coming in over the top of the image: its foot is seen); its fit compares the
        model's box clipped to the image
    cut_frames : a candidate of at least ``min_size_px`` whose blob's bottom lay on a tracked model's
        silhouette in one of its kept frames (:func:`.evidence.foot_cut`: a vehicle coming into view behind
        another) is fitted only once it has this many frames (its speed, from its foot's motion, over
        that longer baseline; measured: docs/kcmk3d-tracking.md, "A birth's velocity"); ``n_init``
        (the default, ``pf3d``'s): as any other; ``kcmk3d``'s 6 (:class:`SmallBirthParams`)
    """

    n_init: int = 3
    gate_m: float = 3.0
    min_motion_m: float = 0.8
    max_history: int = 15
    min_size_px: float = 24.0
    min_box_px: float = 24.0
    min_placed_iou: float = 0.5
    small_clear_px: float = 2.0
    min_support: float = -0.2
    min_iou: float = 0.4
    max_iou_tracked: float = 0.3
    max_footprint_overlap: float = 0.25
    min_area_m2: float = 1.5
    open_px: int = 5
    type_frames: int = 5
    type_every: int = 3
    shape_frames: int = 6
    shape_every: int = 5
    shape_first_every: int = 5
    max_types: int = 4
    type_outside_weight: float = 1.0
    cut_top: bool = False
    cut_frames: int = 3

    def __post_init__(self) -> None:
        for name in ("n_init", "type_frames", "type_every", "shape_frames", "shape_every", "shape_first_every",
                     "max_types", "open_px", "max_history", "cut_frames"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"BirthParams.{name}: expected an int ≥ 1, found {v!r}")
        if not isinstance(self.cut_top, bool):
            raise ValueError(f"BirthParams.cut_top: expected true or false, found {self.cut_top!r}")
        if not float(self.type_outside_weight) >= 0:
            raise ValueError(f"BirthParams.type_outside_weight: expected ≥ 0, found {self.type_outside_weight!r}")
        for name in ("gate_m", "min_area_m2"):
            if not float(getattr(self, name)) > 0:
                raise ValueError(f"BirthParams.{name}: expected > 0, found {getattr(self, name)!r}")
        for name in ("min_iou", "max_iou_tracked", "max_footprint_overlap", "min_placed_iou"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"BirthParams.{name}: expected a fraction in [0, 1], found {getattr(self, name)!r}")


@dataclass(frozen=True)
class SmallBirthParams(BirthParams):
    """:class:`BirthParams` with births from blobs of 10 px on (a preset placed on the box below
    ``min_size_px``): ``kcmk3d``'s (measured, docs/kcmk3d-tracking.md "Births and track keeping"); and a
    candidate whose foot a model in front cuts waits 6 frames (``cut_frames``; "A birth's velocity")."""

    min_box_px: float = 10.0
    cut_frames: int = 6


@dataclass(frozen=True)
class Birth:
    """A new track: its pose, speed (from the candidate's motion), type and the support;
    ``fitted`` false: a preset placed on a small blob's box (its type scores are box IoUs,
    not fit scores)."""

    pose: np.ndarray
    speed_mps: float
    vehicle_type: str
    type_scores: dict[str, float]
    support: float
    blob_box_px: np.ndarray
    fitted: bool = True


def model_boxes(camera: Camera, shape_params: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """(N, 4) image boxes (x1, y1, x2, y2 px) of the projected models (NaN where behind)."""
    uv, _ = project_models(camera, shape_params, poses)
    return np.concatenate([uv.min(axis=1), uv.max(axis=1)], axis=1)


def silhouette_mask(camera: Camera, shape_params: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels covered by any of the projected models (their faces filled)."""
    mask = np.zeros((camera.height, camera.width), np.uint8)
    P = np.atleast_2d(shape_params)
    X = np.atleast_2d(poses)
    if len(X) == 0:
        return mask.astype(bool)
    uv, z = project_models(camera, P, X)
    for n in range(len(uv)):  # one polygon fill per tracked vehicle (a handful)
        if not np.all(z[n] > 0.1):
            continue
        for f in range(FACE_INDEX.shape[0]):  # one fill per face: fillPoly of several is even-odd
            cv2.fillPoly(mask, [np.round(uv[n, FACE_INDEX[f]] * 4).astype(np.int32)], 1, lineType=cv2.LINE_8, shift=2)
    return mask.astype(bool)


def outside_fraction(camera: Camera, shape_params: np.ndarray, pose: np.ndarray, foreground: np.ndarray) -> float:
    """The fraction of one model's projected silhouette that is not foreground (1 where it
    projects to nothing)."""
    sil = silhouette_mask(camera, shape_params, pose)
    area = int(sil.sum())
    return float((sil & ~foreground).sum() / area) if area else 1.0


def type_score(features: FrameFeatures, camera: Camera, shape_params: np.ndarray, pose: np.ndarray,
               foreground: np.ndarray | None, outside_weight: float) -> float:
    """A type frame's score of one preset at its fitted pose, unbiased by the model's size:

        s = FES / n_rect − w_out · |S \\ F| / |S|

    (the mean FES per rectangle — the summed FES grows with the rectangles a bigger model
    has — less the fraction of its silhouette S off the foreground F; without a foreground
    the first term alone)."""
    s, n = fes_scores(features, camera, shape_params, pose, with_count=True)
    if n[0] <= 0:
        return -np.inf
    out = outside_fraction(camera, shape_params, pose, foreground) if foreground is not None else 0.0
    return float(s[0] / n[0]) - outside_weight * out


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    w = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    h = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - w * h
    return float(w * h / union) if union > 0 else 0.0


def _touches(box: np.ndarray, others: np.ndarray, margin_px: float) -> bool:
    """``box`` (4,) comes within ``margin_px`` of any of ``others`` (M, 4)."""
    if not len(others):
        return False
    o = np.asarray(others, float)
    return bool(np.any((box[0] <= o[:, 2] + margin_px) & (box[2] >= o[:, 0] - margin_px)
                       & (box[1] <= o[:, 3] + margin_px) & (box[3] >= o[:, 1] - margin_px)))


@dataclass
class _Candidate:
    feet_m: list = field(default_factory=list)
    frames: list = field(default_factory=list)
    cut: list = field(default_factory=list)  # per kept frame: a tracked model's silhouette cut its blob's bottom


class ModelBirths:
    """Births from residual blobs that a fitted model explains (module docstring)."""

    def __init__(self, camera: Camera, fps: float, params: BirthParams = BirthParams(),
                 settings: EMNASettings = EMNASettings(), seed: int = 0):
        self.camera, self.params, self.settings = camera, params, settings
        self.dt = 1.0 / float(fps)
        self.rng = np.random.default_rng(seed)
        self.ground = GroundPlane(camera)
        ppm = pixels_per_metre(camera, np.arange(camera.height, dtype=float))
        self._ppm_row = np.where(np.isfinite(ppm) & (ppm > 0), ppm, np.nanmin(np.where(ppm > 0, ppm, np.nan)))
        self._kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (params.open_px, params.open_px))
        self._candidates: list[_Candidate] = []

    def residual_blobs(self, foreground: np.ndarray, tracked: np.ndarray) -> np.ndarray:
        """(M, 4) boxes (x1, y1, x2, y2 px, x2/y2 exclusive) of the foreground not explained by
        the tracked models' silhouettes ``tracked`` (H, W) bool."""
        rest = np.where(foreground & ~tracked, np.uint8(255), np.uint8(0))
        rest = cv2.morphologyEx(rest, cv2.MORPH_OPEN, self._kernel)
        n, _, stats, _ = cv2.connectedComponentsWithStats(rest, connectivity=8)
        boxes = stats[1:, :4].astype(np.float64)
        boxes[:, 2:] += boxes[:, :2]
        area = stats[1:, 4].astype(np.float64)
        # a vehicle covers at least min_area_m2 of road: area ≥ A_min · ppm(v_foot)²
        rows = np.clip(boxes[:, 3].astype(int) - 1, 0, self.camera.height - 1)
        big = area >= self.params.min_area_m2 * self._ppm_row[rows] ** 2
        return boxes[big]

    def _associate(self, feet: np.ndarray, frame: int, cut: np.ndarray) -> list[int]:
        """Greedy nearest association of this frame's residual feet to the candidates;
        returns the candidate index of each foot (new candidates appended).  ``cut`` (M,): which
        feet a tracked model cuts (:func:`.evidence.foot_cut`), kept with them."""
        out = [-1] * len(feet)
        live = [c for c in self._candidates if c.frames and frame - c.frames[-1] <= 2]
        self._candidates = live
        taken: set[int] = set()
        pairs = sorted(((float(np.linalg.norm(f - c.feet_m[-1])), i, j) for i, f in enumerate(feet)
                        for j, c in enumerate(live) if np.all(np.isfinite(f))), key=lambda p: p[0])
        for d, i, j in pairs:  # a handful of blobs and candidates
            if d <= self.params.gate_m and out[i] < 0 and j not in taken:
                out[i] = j
                taken.add(j)
        for i, f in enumerate(feet):
            if out[i] < 0 and np.all(np.isfinite(f)):
                self._candidates.append(_Candidate())
                out[i] = len(self._candidates) - 1
        for i, f in enumerate(feet):
            if out[i] >= 0:
                c = self._candidates[out[i]]
                c.feet_m.append(f)
                c.frames.append(frame)
                c.cut.append(bool(cut[i]))
                k = self.params.max_history
                del c.feet_m[:-k], c.frames[:-k], c.cut[:-k]
        return out

    def place(self, shape_params: np.ndarray, foot_m: np.ndarray, yaw: float, blob_box: np.ndarray) -> np.ndarray:
        """A pose whose projected model has its bottom centre on the blob's: starting at
        the blob's ground foot, x ← x + G(foot_blob) − G(foot_model(x)), three times."""
        X = np.array([foot_m[0], foot_m[1], yaw], dtype=np.float64)
        target = self.ground.point(np.array([(blob_box[0] + blob_box[2]) / 2, blob_box[3]]))
        for _ in range(3):
            b = model_boxes(self.camera, shape_params, X[None])[0]
            g = self.ground.point(np.array([(b[0] + b[2]) / 2, b[3]]))
            if not (np.all(np.isfinite(g)) and np.all(np.isfinite(target))):
                break
            X[:2] += target - g
        return X

    def step(self, frame: int, features: FrameFeatures, foreground: np.ndarray, tracked: np.ndarray,
             tracked_boxes: np.ndarray | None = None, tracked_feet: np.ndarray | None = None) -> list[Birth]:
        """One frame: update the candidates from the residual blobs; return the births.

        ``foreground`` (H, W) bool — the blob detector's cleaned mask; ``tracked`` (H, W)
        bool — the silhouettes of the models already tracked (:func:`silhouette_mask`);
        ``tracked_boxes`` (M, 4) their boxes (:func:`model_boxes`): a fitted model whose box
        overlaps one of them by IoU ≥ ``max_iou_tracked`` is that vehicle again, not a birth;
        ``tracked_feet`` (M, 4, 2) their ground footprints (:func:`.vehicles.footprints`): nor is
        a model whose footprint overlaps one of them by ``max_footprint_overlap``.
        """
        tracked_boxes = np.zeros((0, 4)) if tracked_boxes is None else np.asarray(tracked_boxes).reshape(-1, 4)
        feet_taken = np.zeros((0, 4, 2)) if tracked_feet is None else np.asarray(tracked_feet).reshape(-1, 4, 2)
        P = self.params
        boxes = self.residual_blobs(foreground, tracked)
        # a blob cut by the image border has a wrong foot (it slides along the border):
        # candidates are made of whole blobs only
        W, H = self.camera.width, self.camera.height
        sides = (boxes[:, 0] >= 2) & (boxes[:, 2] <= W - 2) & (boxes[:, 3] <= H - 2)
        whole = sides & (boxes[:, 1] >= 2)
        # and large enough for a vehicle (a 3-D fit from min_size_px, a model placed on the box below)
        longest = np.maximum(boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1])
        # … except a blob cut by the top border only: its foot (the bottom centre) is the vehicle's,
        # and a 3-D fit compares the model's box clipped to the image (cut_top)
        cut = sides & ~whole & (longest >= P.min_size_px) if P.cut_top else np.zeros(len(boxes), bool)
        boxes = boxes[(whole & (longest >= P.min_box_px)) | cut]
        feet = self.ground.point(np.stack([(boxes[:, 0] + boxes[:, 2]) / 2, boxes[:, 3]], axis=1)) \
            if len(boxes) else np.zeros((0, 2))
        owner = self._associate(feet, frame, foot_cut(boxes, tracked, P.open_px))
        births: list[Birth] = []
        born: set[int] = set()
        for i, j in enumerate(owner):
            c = self._candidates[j] if j >= 0 else None
            if c is None or len(c.frames) < P.n_init:
                continue
            # heading and speed from the motion over the candidate's kept frames (up to
            # max_history): it waits until it has moved min_motion_m
            move = c.feet_m[-1] - c.feet_m[0]
            dist = float(np.linalg.norm(move))
            if dist < P.min_motion_m:
                continue
            small = max(boxes[i, 2] - boxes[i, 0], boxes[i, 3] - boxes[i, 1]) < P.min_size_px
            if small and _touches(boxes[i], tracked_boxes, P.small_clear_px):
                continue
            # a candidate whose foot a tracked model has cut (its "foot" then that model's outline, moving
            # with the occluder and with how much of the vehicle shows) is fitted only once seen cut_frames
            # frames: its speed over a longer baseline
            if not small and any(c.cut) and len(c.frames) < P.cut_frames:
                continue
            fit = self._place_small if small else self._fit
            birth = fit(features, boxes[i], c.feet_m[-1], float(np.arctan2(move[1], move[0])),
                        dist / ((c.frames[-1] - c.frames[0]) * self.dt), foreground)
            if birth is not None:
                shape = preset(birth.vehicle_type).as_array()
                box = model_boxes(self.camera, shape, birth.pose[None])[0]
                foot = footprints(shape, birth.pose)
                if any(_iou(box, b) >= P.max_iou_tracked for b in tracked_boxes) or \
                        any(_iou(box, b.blob_box_px) >= P.max_iou_tracked for b in births) or \
                        (len(feet_taken) and footprint_overlap(foot, feet_taken).max() >= P.max_footprint_overlap):
                    continue
                tracked_boxes = np.vstack([tracked_boxes, box])
                feet_taken = np.concatenate([feet_taken, foot])
                births.append(birth)
                born.add(j)
        self._candidates = [c for k, c in enumerate(self._candidates) if k not in born]
        return births

    def _fit(self, features: FrameFeatures, box: np.ndarray, foot_m: np.ndarray, yaw: float,
             speed_mps: float, foreground: np.ndarray | None = None) -> Birth | None:
        """Fit the presets to one candidate blob; the birth if the best explains it (the type by
        :func:`type_score` at each preset's fitted pose, as :class:`TrackModel`'s type frames)."""
        P = self.params
        starts = {t: self.place(preset(t).as_array(), foot_m, yaw, box) for t in VEHICLE_TYPES}
        # the silhouette cue: only presets whose projected box fits the blob's (box IoU ≥
        # min_iou), the best max_types of them — the FES alone favours long models lying
        # along the road's lines (a bus scores above the true sedan on lane markings)
        iou = {t: _iou(self._clipped(model_boxes(self.camera, preset(t).as_array(), X[None])[0]), box)
               for t, X in starts.items()}
        types = [t for t in sorted(iou, key=lambda t: -iou[t]) if iou[t] >= P.min_iou][: P.max_types]
        if not types:
            return None
        _, _, poses = fit_type([(features, None)], self.camera, self.settings, self.rng, types,
                               starts={t: [starts[t]] for t in types})
        scores = {t: type_score(features, self.camera, preset(t).as_array(), poses[t][0], foreground,
                                P.type_outside_weight) for t in types}
        best = max(types, key=scores.__getitem__)
        X = poses[best][0]
        Pb = preset(best).as_array()
        support = edge_support(features, self.camera, Pb, X)  # all its edges, or its outline alone
        if support < P.min_support or _iou(self._clipped(model_boxes(self.camera, Pb, X[None])[0]), box) < P.min_iou:
            return None
        return Birth(X, float(speed_mps), best, scores, support, box.copy())

    def _clipped(self, box: np.ndarray) -> np.ndarray:
        """A model's box (4,) clipped to the image, as a blob's box is."""
        return clip_boxes(box, self.camera.width, self.camera.height)[0]

    def _place_small(self, features: FrameFeatures, box: np.ndarray, foot_m: np.ndarray, yaw: float,
                     speed_mps: float, foreground: np.ndarray | None = None) -> Birth | None:
        """A blob too small for a 3-D fit: each preset, heading along the candidate's motion, put
        with its bottom centre on the blob's (:meth:`place`) and then where its projected box
        overlaps the blob's best (:func:`.vehicles.place_types_on_box`); the best type is born if
        that IoU ≥ ``min_placed_iou`` (its type and shape are fitted later, as it grows)."""
        P = self.params
        placed = {}
        for t in VEHICLE_TYPES:  # the 8 presets; each placement is one vectorised grid
            shape = preset(t).as_array()
            placed[t] = place_types_on_box(self.camera, box, shape, self.place(shape, foot_m, yaw, box)[:2], yaw)
        order = sorted(placed, key=lambda t: -placed[t][0])
        best = order[0]
        iou, _, X = placed[best]
        if iou < P.min_placed_iou:
            return None
        s, n = fes_scores(features, self.camera, preset(best).as_array(), X, with_count=True)
        support = float(s[0] / n[0]) if n[0] > 0 else -np.inf
        # the type is still open: the candidates in order of box fit, none scored yet
        scores = {t: 0.0 for t in order[: P.max_types]}
        return Birth(X, float(speed_mps), best, scores, support, box.copy(), fitted=False)


class TrackModel:
    """A track's vehicle type and shape, refined as the track goes on.

    The type is the preset of the best summed :func:`type_score` (each preset's pose fitted on
    the FES, then its mean FES per rectangle less its silhouette's fraction off the foreground:
    the summed FES favours bigger presets) over ``type_frames`` frames ``type_every`` apart in
    which the model lies wholly inside the image (a blob cut by the border fits any preset; the
    birth's scores count only if its blob was inside); the shape starts at that preset and is fitted over ``shape_frames``
    frames ``shape_first_every`` apart (:class:`.emna.ShapeAccumulator`), once they are in,
    and again after each full turnover of them, ``shape_every`` apart.
    """

    def __init__(self, camera: Camera, birth: Birth, params: BirthParams = BirthParams(),
                 settings: EMNASettings = EMNASettings(), shape_settings: EMNASettings | None = None):
        self.camera, self.params, self.settings = camera, params, settings
        inside = self.inside(birth.blob_box_px) and birth.fitted
        self.type_scores = {t: (s if inside else 0.0) for t, s in birth.type_scores.items()}
        self.type_frames = int(inside)
        self.vehicle_type = birth.vehicle_type
        self.shape = preset(self.vehicle_type).as_array()
        self.shape_settings = shape_settings or EMNASettings(n_drawn=300, n_kept=30)
        self.accumulator: ShapeAccumulator | None = None
        self._since = 0
        self._added = 0
        self._fitted = False

    def inside(self, box_px: np.ndarray, margin_px: float = 2.0) -> bool:
        """The box lies wholly inside the image, ``margin_px`` from its borders."""
        x1, y1, x2, y2 = box_px
        return bool(x1 >= margin_px and y1 >= margin_px and x2 <= self.camera.width - margin_px
                    and y2 <= self.camera.height - margin_px)

    def observe(self, features: FrameFeatures, pose: np.ndarray, box_px: np.ndarray,
                rng: np.random.Generator, foreground: np.ndarray | None = None) -> np.ndarray | None:
        """One frame of the track at ``pose`` (its model's box ``box_px``; ``foreground`` (H, W)
        bool the frame's foreground mask, the type frames' silhouette cue); returns a refined pose
        when the type or the shape changed it (else None)."""
        P = self.params
        if not self.inside(box_px):
            return None
        self._since += 1
        if self.type_frames < P.type_frames:
            if self.type_frames > 0 and self._since < P.type_every:
                return None
            self._since = 0
            types = sorted(self.type_scores, key=lambda t: -self.type_scores[t])[:P.max_types]
            _, _, poses = fit_type([(features, pose)], self.camera, self.settings, rng, types)
            for t in types:  # each preset's unbiased score at its fitted pose, summed over the type frames
                self.type_scores[t] = self.type_scores.get(t, 0.0) + type_score(
                    features, self.camera, preset(t).as_array(), poses[t][0], foreground, P.type_outside_weight)
            self.type_frames += 1
            best = max(types, key=lambda t: self.type_scores[t])
            if best != self.vehicle_type:
                self.vehicle_type = best
                self.shape = preset(best).as_array()
                return poses[best][0]
            return None
        if self.accumulator is None:
            self.accumulator = ShapeAccumulator(self.camera, self.shape, self.shape_settings,
                                                max_frames=P.shape_frames)
        if self._since < (P.shape_every if self._fitted else P.shape_first_every):
            return None
        self._since = 0
        self.accumulator.add(features.crop(box_px, margin_px=24), pose)
        self._added += 1
        # fitted once the frames are in, then after each full turnover of them
        if len(self.accumulator.observations) < P.shape_frames or self._added < P.shape_frames:
            return None
        self._added = 0
        self._fitted = True
        self.shape, poses, _ = self.accumulator.estimate(rng)
        return poses[-1]
