"""``kcmk3d``: Lee, Lee, Hwang 2013 — Kalman-based constrained multiple-kernel tracking
on the 16-vertex deformable vehicle model, with occlusion justification.

Per frame (:meth:`KCMK3D.update`, one function per step of the paper's Figure 3):

1. Kalman prediction of every track's ground-plane pose (:mod:`.kalman3d`, filterpy);
2. the models at the prediction: projected faces, the completely visible kernels, and the
   vertices and kernels that other tracked vehicles' models hide (:mod:`.occlusion`);
3. the frame's FES channels and the background subtraction's foreground and blobs;
4. constrained multiple-kernel tracking (eq. 1–3) of the unhidden visible kernels from the
   prediction (:mod:`.kernel_pose`, either form of :mod:`.constrained`);
5. occlusion justification (eq. 4–5) from avg.simi and N_v (the reported state: from the silhouettes, :mod:`.occlusion`);
6. correction by state: where nothing occludes the vehicle, the kernels' pose refined on
   the FES (a small local EMNA_global: the fitted 3-D model of this frame) is the measurement;
   else normal — Kalman update from the kernels; partial — from the non-occluded kernels with
   inflated noise; total — the track coasts on the motion model; the noise is pixels at the
   model's vertices mapped to the ground; then measurement selection: a blob no other model
   touches places the model; the velocity heading measures the yaw;
7. model refresh while nothing occludes the vehicle: EMNA_global refits the pose when the
   fit degrades (without the per-frame refinement), the fitting side refines type and shape
   along the track (:mod:`.lifecycle`);
8. births from the foreground no model explains (:mod:`.lifecycle`), each first offered to
   re-identification of the lost (totally occluded) tracks: shape similarity and the motion
   prediction (the plate matcher plugs in at :meth:`KCMK3D._reidentify`);
9. deaths: tracks gone from the image, lost too long, or without a blob under their model."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from synth.camera import Camera
from synth.vehicle import Pose, VehicleShape, vertices_world_batch

from ...association import IdCounter
from ...boxes import box_iou, px_box_from_index
from ...detect import BlobDetector, DetectorParams
from ...track import OCCLUSION_STATES, Track
from .. import register
from ..base import Method
from .constrained import ConstrainedParams
from .emna import EMNASettings, PoseRefineParams, fit_pose
from .evidence import box_cover, boxes_inside, fes_support, fg_cover, model_boxes, scene_watch
from .fes import FESParams, FrameFeatures, frame_features
from .lifecycle import Birth, ModelBirths, SmallBirthParams, TrackModel, silhouette_mask
from .geometry import face_visibility, project_models
from .kalman3d import PoseMotionParams, make_pose_filter, measure, measure_heading, pose_R, predict_pose, wrap_angle
from .kernels import KernelParams, face_areas_px2, hsv_bin_image
from .kernel_pose import ground_covariance, in_image, image_scale, measure_pose, reference_histograms, similarities
from .occlusion import (NORMAL, PARTIAL, TOTAL, OcclusionParams, average_similarity, hidden_by_others, hidden_fractions,
                        justify, measured_similarity, report_base, scene_occlusion, silhouette_states)
from .refinement import crowded, models_in_front, occluder_mask, refine_track_pose, reports_refined, static_edges
from .reid import Reidentifier, ReidSettings
from .vehicles import Vehicle, footprints, misplaced_track, nearest_lost, place_on_box

__all__ = ["KCMK3D", "KCMK3DParams"]

#: H of a position measurement of the pose state [x, y, yaw, vx, vy, ω]: z = [x, y]
_H_XY = np.hstack([np.eye(2), np.zeros((2, 4))])


@dataclass(frozen=True)
class KCMK3DParams:
    """Parameters of ``kcmk3d``.

    Attributes
    ----------
    kernels, constrained, occlusion, motion : the kernels' appearance, the optimisation
        (``constrained.form``: ``pose3d`` or the paper's ``kernel2d``), eq. 5's thresholds,
        the pose filter's noise
    detector, fes, births : the blob detector (foreground, blob boxes), the FES of the fitting
        side and its births / type / shape (:mod:`.lifecycle`)
    pixel_std_px : σ of the kernels' position measurement (pixels at the vehicle)
    yaw_std_rad : σ of the yaw measured by the kernels (pose3d)
    partial_noise_factor : measurement σ multiplier in partial occlusion
    reference_rate : λ, q ← (1 − λ) q + λ p on the kernels renewed this frame
    min_heading_speed_mps : the velocity heading measures the yaw above this speed
    max_lost_s : a track in total occlusion (or without support) coasts this long, then dies
    reid_gate_m : a birth this near a lost track's prediction may be that track
    tau_shape : … if its shape distance (mean relative difference of the 12 parameters) is below this
    refit_simi : avg.simi below this (fit degraded) with nothing occluding refits the pose (EMNA_global, FES)
    heading_std_rad : σ of the velocity heading as a pseudo-measurement of the yaw
    blob_std_px : σ of the position from a blob box (pixels at the vehicle)
    blob_min_iou : a blob box overlapping the predicted model box at least this much measures it
    replace_min_iou : a birth touching a live track is that vehicle when the track's shape placed on
        the birth's detector blob overlaps it by this IoU (:func:`.vehicles.misplaced_track`)
    min_fg_cover : a model box at least this fraction foreground has a blob under it
    hold_simi, hold_speed_mps : a stopped vehicle shows no foreground (the background model takes
        it in): a track slower than ``hold_speed_mps`` whose kernels still match (normal state,
        avg.simi ≥ ``hold_simi``) is held at its model, not counted as without a blob
    seed : of every random draw (the EMNA fits)
    reid : re-identification with the plate matcher (:mod:`.reid`; ``reid.plates``: plate evidence on/off)
    refine : the per-frame pose refinement on the FES, a measurement of the filter (:class:`.emna.PoseRefineParams`)
    """

    kernels: KernelParams = field(default_factory=KernelParams)
    constrained: ConstrainedParams = field(default_factory=ConstrainedParams)
    occlusion: OcclusionParams = field(default_factory=OcclusionParams)
    motion: PoseMotionParams = field(default_factory=PoseMotionParams)
    detector: DetectorParams = field(default_factory=DetectorParams)
    fes: FESParams = field(default_factory=FESParams)
    births: SmallBirthParams = field(default_factory=SmallBirthParams)
    reid: ReidSettings = field(default_factory=ReidSettings)
    refine: PoseRefineParams = field(default_factory=PoseRefineParams)
    seed: int = 0
    pixel_std_px: float = 3.0
    yaw_std_rad: float = 0.5
    partial_noise_factor: float = 3.0
    reference_rate: float = 0.3
    min_heading_speed_mps: float = 2.0
    max_lost_s: float = 2.0
    reid_gate_m: float = 4.0
    tau_shape: float = 0.35
    refit_simi: float = 0.45
    heading_std_rad: float = 0.1
    blob_std_px: float = 1.5
    blob_min_iou: float = 0.3
    hold_simi: float = 0.7
    min_fg_cover: float = 0.3
    replace_min_iou: float = 0.5
    hold_speed_mps: float = 3.0

    def __post_init__(self) -> None:
        for name in ("pixel_std_px", "yaw_std_rad", "partial_noise_factor", "min_heading_speed_mps", "max_lost_s",
                     "reid_gate_m", "tau_shape", "heading_std_rad", "blob_std_px", "blob_min_iou", "hold_speed_mps"):
            if not float(getattr(self, name)) > 0:
                raise ValueError(f"kcmk3d {name!r}: expected > 0, found {getattr(self, name)!r}")
        for name in ("reference_rate", "refit_simi", "hold_simi", "min_fg_cover", "replace_min_iou"):
            if not 0 <= float(getattr(self, name)) <= 1:
                raise ValueError(f"kcmk3d {name!r}: expected a number in [0, 1], found {getattr(self, name)!r}")


@dataclass
class _Frame:
    """What step 2 knows of every track at the prediction (T tracks)."""

    poses: np.ndarray  # (T, 3)
    V: np.ndarray  # (T, 16, 3)
    uv: np.ndarray  # (T, 16, 2)
    visible: np.ndarray  # (T, 11) completely visible kernels, inside the image
    occluded: np.ndarray  # (T, 11) visible kernels another tracked model hides
    n_v: np.ndarray  # (T,) visible vertices other tracked models hide
    boxes: np.ndarray  # (T, 4) projected model boxes (px)

    @property
    def hidden(self) -> np.ndarray:
        """(T,) bool: another tracked model hides a vertex or a kernel of the track."""
        return (self.n_v > 0) | self.occluded.any(axis=1)


class KCMK3D(Method):
    name = "kcmk3d"
    summary = "Lee 2013: constrained multiple-kernel tracking of the 3-D model's faces, Kalman, occlusion eq. 4-5"
    Params = KCMK3DParams
    outputs_3d = True
    outputs_occlusion = True

    def __init__(self, camera: Camera, fps: float, params: KCMK3DParams | None = None):
        super().__init__(camera, fps, params)
        P = self.params
        self.detector = BlobDetector(camera, P.detector, self.fps)
        self.births = ModelBirths(camera, self.fps, P.births, EMNASettings(), seed=P.seed + 1)
        self.rng = np.random.default_rng(P.seed)
        self.vehicles: list[Vehicle] = []
        self.ids = IdCounter()
        self._bins: np.ndarray | None = None
        self._frame, self._static = 0, None  # _static: refine.static_edges of this frame (step 3)
        self.reid = Reidentifier(camera, self.fps, P.reid)

    # -- the loop ---------------------------------------------------------------
    def update(self, frame_bgr: np.ndarray, detections=None) -> list[Track]:
        """See :meth:`Method.update`: call every frame; returns this frame's tracks, each with
        pose, shape, vertices, type and its occlusion state (eq. 5).  The steps are the module
        docstring's."""
        self._bins = hsv_bin_image(frame_bgr, self.params.kernels.bins)
        self._predict()  # 1
        at = self._models_at_prediction()  # 2
        features, fg, blob_boxes = self._detect(frame_bgr, at)  # 3
        found = self._track_kernels(at)  # 4
        states = self._justify(at, found, fg, blob_boxes)  # 5
        self._correct(at, found, states, blob_boxes, features)  # 6
        self._refresh_models(at, features, fg)  # 7
        self._births(features, fg, blob_boxes)  # 8
        self._deaths(fg, features)  # 9
        self.vehicles = self.reid.step(self.vehicles, self._frame, frame_bgr)  # lost / born: the plate matcher
        self._frame += 1
        return self._output()

    def _detect(self, frame_bgr: np.ndarray, at: "_Frame") -> tuple[FrameFeatures, np.ndarray, np.ndarray]:
        """Step 3: the FES channels of the frame (births, model refresh), the blob detector's
        foreground mask (H, W) bool and its blob boxes (B, 4) px."""
        features = frame_features(frame_bgr, self.params.fes)
        det = self.detector(frame_bgr, None, at.boxes if len(at.boxes) else None)
        self._static = static_edges(self.detector, self.params.refine, det.mask > 0)  # refine.static_edges
        return features, det.mask > 0, px_box_from_index(det.bbox_px).reshape(-1, 4)

    def _predict(self) -> None:
        """Step 1: every track's motion prediction (x⁻ = F x, P⁻ = F P Fᵀ + Q; :func:`.kalman3d.predict_pose`)."""
        for v in self.vehicles:
            predict_pose(v.kf, self.dt, self.params.motion)
            v.kf.x[2, 0] = wrap_angle(v.kf.x[2, 0])

    def _models_at_prediction(self) -> _Frame:
        """Step 2: every model at its predicted pose — the completely visible kernels (front-facing,
        unhidden by the model itself, inside the image) and what the other tracks' models hide."""
        T = len(self.vehicles)
        poses = np.array([v.pose for v in self.vehicles]).reshape(T, 3)
        shapes = np.array([v.shape for v in self.vehicles]).reshape(T, 12)
        if T == 0:
            z = np.zeros((0, 11), bool)
            return _Frame(poses, np.zeros((0, 16, 3)), np.zeros((0, 16, 2)), z, z, np.zeros(0, np.int64), np.zeros((0, 4)))
        V = vertices_world_batch(shapes, poses)
        uv, _ = project_models(self.camera, shapes, poses)
        visible = face_visibility(self.camera, shapes, poses) & in_image(uv, self.camera.width, self.camera.height)
        occluded = np.zeros((T, 11), bool)
        n_v = np.zeros(T, np.int64)
        boxes = model_boxes(uv, self.camera.width, self.camera.height)
        for i in range(T):
            # the occluders: the other tracks whose model's box touches this one's (cheap pre-test)
            others = [j for j in range(T) if j != i and box_iou(boxes[i], boxes[j])[0, 0] > 0]
            if others:
                hidden, occluded[i] = hidden_by_others(self.camera, V[i], visible[i], V[others])
                n_v[i] = int(hidden.sum())
        return _Frame(poses, V, uv, visible, occluded, n_v, boxes)

    def _track_kernels(self, at: _Frame) -> list:
        """Step 4: eq. 2 on the visible kernels that no other model hides and that have a
        reference, from the prediction; then the similarity of every visible kernel there."""
        P = self.params
        found = []
        for i, v in enumerate(self.vehicles):
            active = at.visible[i] & ~at.occluded[i] & v.has_q
            m = measure_pose(self._bins, self.camera, v.shape, at.poses[i], v.q, active, v.layout, P.kernels,
                             P.constrained)
            # eq. 4 is over all visible kernels: measure the hidden ones too, at the pose found
            rest = at.visible[i] & ~active & v.has_q
            simi = m.simi.copy()
            if rest.any():
                simi[rest] = similarities(self._bins, self.camera, v.shape, m.pose, v.q, rest, P.kernels)[rest]
            v.layout = m.layout
            found.append((m, simi))
        return found

    def _justify(self, at: _Frame, found: list, fg: np.ndarray, blob_boxes: np.ndarray) -> np.ndarray:
        """Step 5: eq. 4 avg.simi over the visible kernels with a reference, eq. 5 with N_v; then
        occlusion by what no model stands for, from the foreground under the moving models that lie
        inside the image, that no tracked model hides and that no whole blob explains
        (:func:`.evidence.scene_watch`, :func:`.occlusion.scene_occlusion`).  Returns the states that
        weigh the measurements (eq. 4 over every visible kernel: a low similarity makes them weak, whatever
        its cause); ``Vehicle.reported`` is eq. 5 on the kernels large enough to say occlusion."""
        P = self.params
        if not self.vehicles:
            return np.zeros(0, np.int64)
        simi = np.array([s for _, s in found])
        vis = at.visible & np.array([v.has_q for v in self.vehicles])
        states = justify(average_similarity(simi, vis), at.n_v, P.occlusion)
        reported = report_base(measured_similarity(simi, vis, face_areas_px2(at.uv), P.occlusion), at.n_v, P.occlusion)
        speed = np.array([math.hypot(v.kf.x[3, 0], v.kf.x[4, 0]) for v in self.vehicles])
        W, H = self.camera.width, self.camera.height
        watched, whole = scene_watch(at.boxes, blob_boxes, speed, at.hidden, W, H, P.hold_speed_mps,
                                     P.occlusion.seen_blob_ratio)
        cover = box_cover(cv2.integral(fg.astype(np.uint8)), at.boxes)
        ref0 = np.array([v.cover_ref for v in self.vehicles])
        states, coast, ref = scene_occlusion(states, cover, ref0, watched, P.occlusion, whole)
        reported = scene_occlusion(reported, cover, ref0, watched, P.occlusion, whole)[0]
        cut_only = ~boxes_inside(at.boxes, W, H) & ~at.hidden  # only the border cuts it
        for v, c, r, k, rep in zip(self.vehicles, coast, ref, cut_only, reported):
            v.coast, v.cover_ref, v.cut_only, v.reported = bool(c), float(r), bool(k), int(rep)
        return states

    def _correct(self, at: _Frame, found: list, states: np.ndarray, blob_boxes: np.ndarray,
                 features: FrameFeatures) -> None:
        """Step 6: Kalman update by occlusion state — the kernels' pose refined on the FES (the
        fitted 3-D model of this frame) where nothing occludes the vehicle, else the kernels' pose
        (normal; partial with inflated noise; a total occlusion coasts), the blob of a vehicle that no other model
        touches (measurement selection), the velocity heading.  The reference histograms are
        renewed only where the blob placed the model (renewing them at the kernels' own result
        lets the kernels drift with their references)."""
        P = self.params
        for i, (v, (m, simi)) in enumerate(zip(self.vehicles, found)):
            v.state = int(states[i])
            v.avg_simi = float(average_similarity(simi, at.visible[i] & v.has_q))
            kernels = v.state != TOTAL and not v.coast and m.measured.any()
            got = None if v.coast else self._refined_pose(i, v, at, features, m.pose if kernels else v.pose)
            refined = v.refined = None if got is None else got[0]
            if got is not None:  # z = [x, y, yaw] the refined pose, R its noise (refinement.refine_track_pose)
                measure(v.kf, *got)
            elif kernels:
                R_xy = ground_covariance(self.camera, v.shape, m.pose, P.pixel_std_px
                                         * (P.partial_noise_factor if v.state == PARTIAL else 1.0))
                if P.constrained.form == "pose3d":
                    # z = [x, y, yaw];  R = blockdiag(R_xy, σ_yaw²)
                    measure(v.kf, m.pose, pose_R(R_xy, P.yaw_std_rad))
                else:  # the 2-D form measures the position only: z = [x, y], H = [I₂ 0]
                    v.kf.update(m.pose[:2].reshape(2, 1), R=R_xy, H=_H_XY)
            blob = not v.coast and self._blob_update(i, v, at, blob_boxes)
            measure_heading(v.kf, P.heading_std_rad, P.min_heading_speed_mps, P.motion.heading)
            v.lost = 0 if (kernels or blob or refined is not None) else v.lost + 1
            if blob:  # the silhouette confirms the pose: the kernels' references are renewed there
                self._renew_references(v, at.visible[i] & ~at.occluded[i])

    def _refined_pose(self, i: int, v: Vehicle, at: _Frame, features: FrameFeatures,
                      start: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """The pose refined on the FES from ``start`` and its noise (:func:`.refinement.refine_track_pose`); None where
        the vehicle is totally occluded or partly hidden by another model (a vertex or kernel it hides)
        with ``refine.occluded=skip``.  With ``refine.occluded=mask`` a partly hidden vehicle is refined
        with the pixels of the tracked models in front of it neutral."""
        rp = self.params.refine
        if not rp.enabled or v.state == TOTAL or (at.hidden[i] and rp.occluded == "skip"):
            return None
        front = models_in_front(self.camera, at.V, at.boxes, i) if at.hidden[i] else None
        mask = None if front is None else occluder_mask(
            self.camera, np.array([self.vehicles[j].shape for j in front]).reshape(-1, 12), at.poses[front],
            rp.occluder_margin_px)
        # σ × partial_noise_factor where other models hide part of the vehicle (refine.occluded=mask)
        return refine_track_pose(self.camera, features, v.shape, start, v.kf.P, at.uv[i], at.poses[i], mask, rp,
                                 self.params.fes, self.rng, self.params.partial_noise_factor if at.hidden[i] else 1.0,
                                 rp.spread == "image" and crowded(at.boxes, i), self._static)

    def _blob_update(self, i: int, v: Vehicle, at: _Frame, blob_boxes: np.ndarray) -> bool:
        """Measurement selection: the blob that best overlaps the model's predicted box, when no
        other live track's model touches it and the image border does not cut it, places the
        model (its shape, the filter's yaw) — a position measurement.  A vehicle with such a
        blob, or any blob overlapping its model, is supported."""
        iou = box_iou(at.boxes[i], blob_boxes)[0] if len(blob_boxes) else np.zeros(0)
        v.unsupported = 0 if (iou > 0.1).any() else v.unsupported + 1
        if not len(iou) or iou.max() < self.params.blob_min_iou:
            return False
        b = blob_boxes[int(np.argmax(iou))]
        others = (np.arange(len(self.vehicles)) != i) & np.array([u.lost == 0 for u in self.vehicles])
        W, H = self.camera.width, self.camera.height
        if (others.any() and box_iou(b, at.boxes[others]).max() > 0) or b[0] <= 1 or b[1] <= 1 \
                or b[2] >= W - 2 or b[3] >= H - 2:
            return False
        score, pose = place_on_box(self.camera, b, v.shape, v.pose)
        if score < self.params.blob_min_iou:
            return False
        # z = [x, y];  H = [I₂ 0];  R = R_xy(σ_blob)
        v.kf.update(pose[:2].reshape(2, 1), R=ground_covariance(self.camera, v.shape, pose, self.params.blob_std_px),
                    H=_H_XY)
        return True

    def _renew_references(self, v: Vehicle, kernels: np.ndarray) -> None:
        """q ← (1 − λ) q + λ p for ``kernels`` at the corrected pose; a kernel without a
        reference takes p."""
        if not kernels.any():
            return
        p, has = reference_histograms(self._bins, self.camera, v.shape, v.pose, kernels, self.params.kernels)
        lam = self.params.reference_rate
        old = has & v.has_q
        new = has & ~v.has_q
        v.q[old] = (1 - lam) * v.q[old] + lam * p[old]
        v.q[new] = p[new]
        v.has_q |= has

    def _refresh_models(self, at: _Frame, features: FrameFeatures, fg: np.ndarray) -> None:
        """Step 7: the model is refitted from the tracking result while nothing occludes the
        vehicle (no hidden vertex, no hidden kernel, not totally occluded): when the fit degraded
        (avg.simi < ``refit_simi``) EMNA_global refines the pose on the FES; and the fitting side's
        type choice over the first frames and EMNA shape fit over frames along the track
        (:class:`.lifecycle.TrackModel`); a refined pose restarts the position, the references
        are renewed there."""
        for i, v in enumerate(self.vehicles):
            if at.hidden[i] or v.state == TOTAL or v.lost > 0:
                continue
            box = at.boxes[i]
            if v.avg_simi < self.params.refit_simi and not self.params.refine.enabled:  # degraded: EMNA_global
                fit = fit_pose(features, self.camera, v.shape, v.pose, EMNASettings(), self.rng)
                v.kf.x[:2, 0] = fit.x[:2]
                v.kf.x[2, 0] = wrap_angle(fit.x[2])
            refined = v.model.observe(features, v.pose, box, self.rng, fg)
            v.shape = np.asarray(v.model.shape, dtype=float)
            v.vtype = v.model.vehicle_type
            if refined is not None and v.state == NORMAL:  # a partly hidden vehicle's fit may be the occluder's
                v.refined = None
                v.kf.x[:3, 0] = refined
                v.kf.x[2, 0] = wrap_angle(refined[2])
                v.layout = None
                v.has_q[:] = False
                self._renew_references(v, self._visible_now(v))

    def _visible_now(self, v: Vehicle) -> np.ndarray:
        uv, _ = project_models(self.camera, v.shape, v.pose)
        return face_visibility(self.camera, v.shape, v.pose)[0] & in_image(uv, self.camera.width, self.camera.height)[0]

    def _births(self, features: FrameFeatures, fg: np.ndarray, blob_boxes: np.ndarray) -> None:
        """Step 8: births from the foreground the tracked models leave unexplained, fitted by the
        fitting side (:class:`.lifecycle.ModelBirths`: moved, explains edges, covers the blob);
        a lost track near the birth with a similar shape takes it back (re-identification); a
        birth that is the rest of a live track's vehicle (its model lags: ``vehicles.misplaced_track``)
        re-places that track."""
        live = [v for v in self.vehicles if v.lost == 0]
        if live:
            shapes, poses = np.stack([v.shape for v in live]), np.stack([v.pose for v in live])
            tracked = silhouette_mask(self.camera, shapes, poses)
            uv, _ = project_models(self.camera, shapes, poses)
            boxes = model_boxes(uv, self.camera.width, self.camera.height)
        else:
            tracked = np.zeros((self.camera.height, self.camera.width), bool)
            boxes = np.zeros((0, 4))
        # the live tracks' ground footprints: a birth on one of them is that vehicle (a coasting track's
        # is left to re-identification)
        feet = footprints(shapes, poses) if live else np.zeros((0, 4, 2))
        for birth in self.births.step(self._frame, features, fg, tracked, boxes, feet):
            model = TrackModel(self.camera, birth, self.params.births, EMNASettings())
            vel = birth.speed_mps * np.array([math.cos(birth.pose[2]), math.sin(birth.pose[2])])
            v = self._reidentify(birth.pose, np.asarray(model.shape, float))
            if v is not None:
                v.kf = make_pose_filter(birth.pose, v.kf.R, self.dt, self.params.motion, velocity_mps=vel)
                v.lost, v.state, v.reported, v.unsupported = 0, NORMAL, NORMAL, 0
                v.layout = None
                self._renew_references(v, self._visible_now(v) & ~v.has_q)
                continue
            P = self.params
            same = misplaced_track(self.camera, birth.blob_box_px, birth.pose, np.asarray(model.shape, float), boxes,
                                   shapes, poses, blob_boxes, P.reid_gate_m, P.tau_shape, P.replace_min_iou) \
                if live else None
            if same is not None:  # the live track's model lagged behind its vehicle: it is re-placed
                v, pose = live[same[0]], same[1]
                v.kf = make_pose_filter(pose, v.kf.R, self.dt, P.motion, velocity_mps=vel)
                v.layout = None
                v.has_q[:] = False
                self._renew_references(v, self._visible_now(v))
                continue
            self._add(birth, model, vel)

    def _reidentify(self, pose: np.ndarray, shape: np.ndarray) -> Vehicle | None:
        """The lost track near ``pose`` with a similar shape (:func:`.vehicles.nearest_lost`), unless its plate
        could decide (:meth:`.reid.Reidentifier.plate_decides`): then the plate matcher decides."""
        v = nearest_lost(self.vehicles, pose, shape, self.params.reid_gate_m, self.params.tau_shape)
        return None if v is not None and self.reid.plate_decides(v, self._frame) else v

    def take_reid_records(self) -> tuple[dict, ...]:
        return self.reid.take_records()

    def _add(self, birth: Birth, model: TrackModel, velocity: np.ndarray) -> None:
        P = self.params
        shape = np.asarray(model.shape, dtype=float)
        m_per_px, _ = image_scale(self.camera, shape, birth.pose)
        sxy = P.pixel_std_px * m_per_px
        R = np.diag([sxy ** 2, sxy ** 2, P.yaw_std_rad ** 2])
        v = Vehicle(id=self.ids.next(), kf=make_pose_filter(birth.pose, R, self.dt, P.motion, velocity_mps=velocity),
                    shape=shape, vtype=model.vehicle_type, model=model)
        n = P.kernels.n_cells
        v.q = np.full((11, n), 1.0 / n)
        self._renew_references(v, self._visible_now(v))
        self.vehicles.append(v)

    def _deaths(self, fg: np.ndarray, features: FrameFeatures) -> None:
        """Step 9: delete tracks whose model left the image, or lost (total occlusion) or without
        foreground under the model longer than ``max_lost_s``.  A model box whose pixels are at
        least ``min_fg_cover`` foreground is supported (a vehicle behind another is inside their
        merged blob); a stopped vehicle whose kernels still match and whose model explains edges
        (mean FES support ≥ ``births.min_support``: bare road under a model left behind does not) is
        held (``hold_simi``, ``hold_speed_mps``)."""
        W, H = self.camera.width, self.camera.height
        P = self.params
        keep = []
        integral = cv2.integral(fg.astype(np.uint8))
        for v in self.vehicles:
            speed = float(np.hypot(v.kf.x[3, 0], v.kf.x[4, 0]))
            if v.unsupported and fg_cover(integral, v, self.camera) >= P.min_fg_cover:
                v.unsupported = 0
            if v.unsupported and v.lost == 0 and v.state == NORMAL and v.avg_simi >= P.hold_simi \
                    and speed < P.hold_speed_mps and fes_support(features, self.camera, v) >= P.births.min_support:
                v.unsupported = 0  # held: no blob, but the kernels and the edges see the vehicle where it stopped
            uv, _ = project_models(self.camera, v.shape, v.pose)
            b = model_boxes(uv, W, H)[0]
            gone = not np.all(np.isfinite(b)) or (b[2] - b[0]) < 2 or (b[3] - b[1]) < 2
            limit = self.params.max_lost_s * self.fps
            if not gone and v.lost <= limit and v.unsupported <= limit:
                keep.append(v)
        self.vehicles = keep

    def _output(self) -> list[Track]:
        W, H, P = self.camera.width, self.camera.height, self.params
        poses = [v.refined if v.refined is not None and reports_refined(self.camera, v.shape, v.pose, P.refine)
                 else v.pose for v in self.vehicles]
        seen = (silhouette_states(hidden_fractions(self.camera, [v.shape for v in self.vehicles], poses), P.occlusion)
                if P.occlusion.report == "silhouette" else np.zeros(len(poses), np.int64))  # what the models in front hide
        out = []
        for v, pose, s in zip(self.vehicles, poses, seen):
            if self.reid.hides(v):  # a candidate the matcher deferred: tentative
                continue
            uv, _ = project_models(self.camera, v.shape, pose)
            b = model_boxes(uv, W, H)[0]
            if not (np.all(np.isfinite(b)) and b[2] > b[0] and b[3] > b[1]):
                continue
            V = vertices_world_batch(v.shape[None], pose[None])[0]
            out.append(Track(id=v.id, bbox=tuple(b.tolist()), ground_xy_m=tuple(pose[:2].tolist()),
                             velocity_mps=(float(v.kf.x[3, 0]), float(v.kf.x[4, 0])),
                             pose=Pose(float(pose[0]), float(pose[1]), float(wrap_angle(pose[2]))),
                             shape=VehicleShape.from_array(v.shape), vertices_world=V,
                             occlusion=OCCLUSION_STATES[NORMAL if v.cut_only else max(v.reported, int(s))], type=v.vtype))
        return out


register(KCMK3D)
