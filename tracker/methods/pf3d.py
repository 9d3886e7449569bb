"""``pf3d``: the baseline of Lee 2013 §4 — 3-D model-based vehicle tracking by a particle
filter with gradient-based fitness evaluation (Zhang, Huang, Tan, Wang, ICPR 2010).

Per vehicle, particles over the ground state (x, y, yaw, speed) with a constant-speed,
constant-heading motion and a *fixed* proposal variance (the cause of the baseline's
pose errors in the paper's comparison); each particle weighted by the same FES as
kcmk3d (:mod:`tracker.methods.kcmk3d.fes`) with the track's shape.  Per frame (the
numbers are :meth:`PF3D.update`'s steps):

1. the frame's FES channels, and the blob detector's foreground mask;
2. every track: propagate its particles, x ← x + v dt (cos ψ, sin ψ) + ε, ψ ← ψ + ε,
   v ← v + ε with ε ~ N(0, σ²) fixed; weight w ∝ exp((FES − max FES) / T); the pose is
   the weighted mean; systematic resampling;
3. the track's type and shape (:class:`~tracker.methods.kcmk3d.lifecycle.TrackModel`:
   type from the presets' fits over its first frames, shape over frames spread along it);
4. a track whose model leaves the image, or whose mean support per rectangle stays
   below ``min_support`` for ``max_misses`` frames, ends;
5. births from the blobs that the tracked models leave unexplained
   (:class:`~tracker.methods.kcmk3d.lifecycle.ModelBirths`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from synth.camera import Camera
from synth.vehicle import Pose, VehicleShape, vertices_world_batch

from ..detect import BlobDetector, DetectorParams
from ..detections import FrameDetections
from ..track import Track
from . import register
from .base import Method, ParamError
from .kcmk3d.emna import EMNASettings
from .kcmk3d.fes import FESParams, fes_scores, frame_features
from .kcmk3d.lifecycle import Birth, BirthParams, ModelBirths, TrackModel, model_boxes, silhouette_mask

__all__ = ["PF3D", "PF3DParams"]


@dataclass(frozen=True)
class PF3DParams:
    """Parameters of ``pf3d``.

    Attributes
    ----------
    detector, fes, births : the blob detector (the shared one, as kcmk3d's: Table II compares the two on
        the same blobs), the FES and the births / type / shape
    n_particles : particles per vehicle
    sigma_xy_m, sigma_yaw_rad, sigma_speed_mps : the fixed proposal spread per frame
    temperature : T of the weights w ∝ exp((FES − max) / T) (FES units)
    min_support : a frame whose pose has a mean FES per rectangle below this is a miss
    max_misses : consecutive misses that end a track
    seed : of every random draw
    """

    detector: DetectorParams = field(default_factory=DetectorParams)
    fes: FESParams = field(default_factory=FESParams)
    births: BirthParams = field(default_factory=BirthParams)
    n_particles: int = 200
    sigma_xy_m: float = 0.15
    sigma_yaw_rad: float = 0.04
    sigma_speed_mps: float = 0.5
    temperature: float = 5.0
    min_support: float = -0.5
    max_misses: int = 5
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("n_particles", "max_misses"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ParamError(f"pf3d: {name!r}: expected an int ≥ 1, found {v!r}")
        for name in ("sigma_xy_m", "sigma_yaw_rad", "sigma_speed_mps", "temperature"):
            if not float(getattr(self, name)) > 0:
                raise ParamError(f"pf3d: {name!r}: expected > 0, found {getattr(self, name)!r}")


class _Track:
    """One vehicle: its particles (n, 4) = x, y, yaw, speed, its model and its life."""

    def __init__(self, track_id: int, birth: Birth, model: TrackModel, n: int, rng: np.random.Generator):
        self.id = track_id
        self.model = model
        x0 = np.array([*birth.pose, birth.speed_mps])
        self.particles = x0 + rng.normal(0.0, [0.1, 0.1, 0.02, 0.3], (n, 4))
        self.pose = np.asarray(birth.pose, dtype=np.float64)
        self.speed = float(birth.speed_mps)
        self.support = birth.support
        self.misses = 0


@register
class PF3D(Method):
    name = "pf3d"
    summary = ("3-D model particle filter over (x, y, yaw, speed), fixed proposal variance, FES weights "
               "(Zhang et al. 2010; the baseline of Lee 2013)")
    Params = PF3DParams
    outputs_3d = True

    def __init__(self, camera: Camera, fps: float, params: PF3DParams | None = None):
        super().__init__(camera, fps, params)
        P = self.params
        self.rng = np.random.default_rng(P.seed)
        self.detector = BlobDetector(camera, P.detector, self.fps)
        self.births = ModelBirths(camera, self.fps, P.births, EMNASettings(), seed=P.seed + 1)
        self.tracks: list[_Track] = []
        self._next_id = 1
        self._frame = 0

    def _propagate(self, tr: _Track) -> None:
        """x ← x + v dt (cos ψ, sin ψ) + ε; ψ ← ψ + ε; v ← v + ε; ε ~ N(0, σ²) fixed."""
        P, X = self.params, tr.particles
        n = len(X)
        X[:, 0] += X[:, 3] * self.dt * np.cos(X[:, 2]) + P.sigma_xy_m * self.rng.standard_normal(n)
        X[:, 1] += X[:, 3] * self.dt * np.sin(X[:, 2]) + P.sigma_xy_m * self.rng.standard_normal(n)
        X[:, 2] += P.sigma_yaw_rad * self.rng.standard_normal(n)
        X[:, 3] = np.maximum(0.0, X[:, 3] + P.sigma_speed_mps * self.rng.standard_normal(n))

    def _weigh(self, tr: _Track, features) -> None:
        """w ∝ exp((FES − max) / T); pose = Σ w x (yaw by its circular mean); resample."""
        P, X = self.params, tr.particles
        s = fes_scores(features, self.camera, tr.model.shape, X[:, :3])
        w = np.exp((s - s.max()) / P.temperature)
        w /= w.sum()
        yaw = np.arctan2(w @ np.sin(X[:, 2]), w @ np.cos(X[:, 2]))
        tr.pose = np.array([w @ X[:, 0], w @ X[:, 1], yaw])
        tr.speed = float(w @ X[:, 3])
        # systematic resampling: u_i = (i + u) / n
        n = len(X)
        idx = np.searchsorted(np.cumsum(w), (np.arange(n) + self.rng.uniform()) / n)
        tr.particles = X[np.minimum(idx, n - 1)].copy()
        sc, cnt = fes_scores(features, self.camera, tr.model.shape, tr.pose, with_count=True)
        tr.support = float(sc[0] / cnt[0]) if cnt[0] > 0 else -np.inf

    def update(self, frame_bgr: np.ndarray, detections: FrameDetections | None = None) -> list[Track]:
        """Advance by one frame (contract: :meth:`Method.update`); returns the live tracks."""
        P = self.params
        # 1. features and foreground
        features = frame_features(frame_bgr, P.fes)
        boxes = np.array([model_boxes(self.camera, t.model.shape, t.pose[None])[0] for t in self.tracks]) \
            if self.tracks else np.zeros((0, 4))
        det = self.detector(frame_bgr, None, boxes if len(boxes) else None)
        kept: list[_Track] = []
        for tr in self.tracks:
            # 2. particle filter step
            self._propagate(tr)
            self._weigh(tr, features)
            # 3. type and shape
            box = model_boxes(self.camera, tr.model.shape, tr.pose[None])[0]
            refined = tr.model.observe(features, tr.pose, box, self.rng, det.mask > 0)
            if refined is not None:
                tr.pose = np.asarray(refined, dtype=np.float64)
                tr.particles[:, :3] = tr.pose + 0.3 * (tr.particles[:, :3] - tr.particles[:, :3].mean(axis=0))
            # 4. life
            tr.misses = tr.misses + 1 if tr.support < P.min_support else 0
            if tr.misses < P.max_misses and self._in_image(tr):
                kept.append(tr)
        self.tracks = kept
        # 5. births from the unexplained blobs
        tracked = silhouette_mask(self.camera, np.stack([t.model.shape for t in kept]),
                                  np.stack([t.pose for t in kept])) if kept else \
            np.zeros((self.camera.height, self.camera.width), bool)
        boxes = np.array([model_boxes(self.camera, t.model.shape, t.pose[None])[0] for t in kept]) \
            if kept else np.zeros((0, 4))
        for birth in self.births.step(self._frame, features, det.mask > 0, tracked, boxes):
            model = TrackModel(self.camera, birth, P.births, EMNASettings())
            self.tracks.append(_Track(self._next_id, birth, model, P.n_particles, self.rng))
            self._next_id += 1
        self._frame += 1
        return [self._output(t) for t in self.tracks]

    def _in_image(self, tr: _Track) -> bool:
        """The projected model still overlaps the image by a third of its box."""
        b = model_boxes(self.camera, tr.model.shape, tr.pose[None])[0]
        if not np.all(np.isfinite(b)):
            return False
        W, H = self.camera.width, self.camera.height
        inside = max(0.0, min(b[2], W) - max(b[0], 0)) * max(0.0, min(b[3], H) - max(b[1], 0))
        return inside >= (b[2] - b[0]) * (b[3] - b[1]) / 3

    def _output(self, tr: _Track) -> Track:
        W, H = self.camera.width, self.camera.height
        b = model_boxes(self.camera, tr.model.shape, tr.pose[None])[0]
        # OpenCV pixel coordinates, clipped to the image [−½, W − ½] × [−½, H − ½]
        x1, y1 = max(b[0], -0.5), max(b[1], -0.5)
        x2, y2 = min(max(b[2], x1 + 1), W - 0.5), min(max(b[3], y1 + 1), H - 0.5)
        x1, y1 = min(x1, x2 - 1e-3), min(y1, y2 - 1e-3)
        V = vertices_world_batch(tr.model.shape[None], tr.pose[None])[0]
        c, s = np.cos(tr.pose[2]), np.sin(tr.pose[2])
        return Track(id=tr.id, bbox=(x1, y1, x2, y2), score=float(np.clip(0.5 + 0.5 * tr.support, 0.0, 1.0)),
                     velocity_mps=(tr.speed * c, tr.speed * s), pose=Pose(*tr.pose),
                     shape=VehicleShape.from_array(tr.model.shape), vertices_world=V,
                     type=tr.model.vehicle_type)
