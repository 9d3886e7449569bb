"""EMNA_global shape and pose fitting against the FES (Lee 2013 §2.2, after Zhang 2012).

EMNA_global (estimation of multivariate normal algorithm, global): draw R candidates
from N(μ, Σ), score them all (:func:`.fes.fes_scores`, one vectorised call), keep the
N best, refit μ and Σ to the kept, repeat until the mean score of the kept changes
by less than ``rel_tol`` or ``max_generations`` pass.

A prototype here found that one frame cannot fix the shape (a depth/size ambiguity:
algorithms.md §1), so the fitting is split:

- :func:`fit_pose` — the per-frame work: the 3 pose parameters with the shape known;
- :class:`ShapeAccumulator` — the shape of a track from many of its frames at once:
  each candidate is 12 shape parameters plus one offset (forward, left, yaw) in the
  vehicle frame shared by all the frames (a longer body moves the centre the same way
  in every view), scored by the sum of its FES over the frames;
- :func:`fit_type` — the vehicle type: each preset's pose fitted, the best summed
  score wins (the nearest preset is written per track);
- :func:`refine_pose` — a tracker's per-frame local refinement: a small EMNA_global of
  the pose around the filtered pose, its spread in pixels at the vehicle
  (:class:`PoseRefineParams`), with the fit's mean support per rectangle.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from synth.camera import Camera
from synth.vehicle import VEHICLE_TYPES, preset

from .fes import FrameFeatures, edge_support, fes_scores

__all__ = ["EMNASettings", "PAPER_SETTINGS", "Fit", "emna_global", "valid_shapes", "shape_prior_sigma",
           "fit_pose", "fit_shape_pose", "fit_type", "ShapeAccumulator", "PoseRefineParams", "refine_pose"]


@dataclass(frozen=True)
class EMNASettings:
    """Settings of one EMNA_global run.

    Attributes
    ----------
    n_drawn : R, candidates drawn per generation (the paper: 2000)
    n_kept : N, best candidates the normal is refitted to (the paper: 100)
    max_generations : generation cap
    min_generations : generations always run before the stopping rule may fire
    rel_tol : stop when the kept candidates' mean score changes by less than this fraction
    pose_sigma_m, yaw_sigma_rad : initial spread of a pose refinement around its start
    shape_rel_sigma : initial spread of the shape around its prior (fraction of each size;
        of the length for the x positions)
    """

    n_drawn: int = 100
    n_kept: int = 10
    max_generations: int = 8
    min_generations: int = 3
    rel_tol: float = 0.01
    pose_sigma_m: float = 0.5
    yaw_sigma_rad: float = 0.17
    shape_rel_sigma: float = 0.06

    def __post_init__(self) -> None:
        for name in ("n_drawn", "n_kept", "max_generations", "min_generations"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"EMNASettings.{name}: expected an int ≥ 1, found {v!r}")
        if self.n_kept < 2 or self.n_kept > self.n_drawn:
            raise ValueError(f"EMNASettings.n_kept: expected 2 ≤ n_kept ≤ n_drawn = {self.n_drawn}, "
                             f"found {self.n_kept}")
        for name in ("rel_tol", "pose_sigma_m", "yaw_sigma_rad", "shape_rel_sigma"):
            if not float(getattr(self, name)) > 0:
                raise ValueError(f"EMNASettings.{name}: expected > 0, found {getattr(self, name)!r}")


#: The paper's setting (Lee 2013 §4: "N = 2000, R = 100", read as 2000 drawn, 100 kept).
PAPER_SETTINGS = EMNASettings(n_drawn=2000, n_kept=100)


@dataclass(frozen=True)
class Fit:
    """The result of an EMNA_global run: best candidate, its score, generations run."""

    x: np.ndarray
    score: float
    generations: int
    history: tuple[float, ...] = field(default=())


def emna_global(score: Callable[[np.ndarray], np.ndarray], mean0: np.ndarray, sigma0: np.ndarray,
                settings: EMNASettings, rng: np.random.Generator) -> Fit:
    """Maximise ``score`` ((R, D) → (R,), −inf for an invalid candidate) by EMNA_global
    from N(mean0, diag(sigma0²)).  The start ``mean0`` is scored in the first
    generation, so the result is never worse than it."""
    mu = np.asarray(mean0, dtype=np.float64)
    sigma0 = np.asarray(sigma0, dtype=np.float64)
    cov = np.diag(sigma0 ** 2)
    # a floor on Σ keeps the search alive once the kept collapse: (1 % σ0)²
    floor = np.diag((0.01 * sigma0) ** 2)
    best_x, best_s = mu.copy(), -np.inf
    history: list[float] = []
    g = 0
    for g in range(1, settings.max_generations + 1):
        # x_r ~ N(μ, Σ), r = 1..R
        X = rng.multivariate_normal(mu, cov, size=settings.n_drawn, method="cholesky")
        if g == 1:
            X[0] = mu
        s = np.asarray(score(X), dtype=np.float64)
        s = np.where(np.isfinite(s), s, -np.inf)
        kept = np.argsort(-s)[: settings.n_kept]
        kept = kept[np.isfinite(s[kept])]
        if len(kept) and s[kept[0]] > best_s:
            best_x, best_s = X[kept[0]].copy(), float(s[kept[0]])
        if len(kept) < 2:
            continue  # nothing valid to refit to: draw again from the same normal
        # μ = mean of the kept; Σ = their covariance (+ floor)
        mu = X[kept].mean(axis=0)
        cov = np.cov(X[kept], rowvar=False) + floor
        history.append(float(s[kept].mean()))
        if g >= settings.min_generations and len(history) >= 2:
            prev, cur = history[-2], history[-1]
            if abs(cur - prev) <= settings.rel_tol * max(abs(prev), 1e-9):
                break
    return Fit(best_x, best_s, g, tuple(history))


def valid_shapes(P: np.ndarray) -> np.ndarray:
    """(N,) bool: each row of (N, 12) shape parameters obeys the model's validity rules
    (:class:`synth.vehicle.VehicleShape`)."""
    L, W1, W2, Ta, H1, H2, H3, H4, X1, X2, X3, X4 = np.moveaxis(np.atleast_2d(P), -1, 0)
    positive = (L > 0) & (W1 > 0) & (W2 > 0) & (H1 > 0) & (H2 > 0) & (H3 > 0) & (H4 > 0) & (Ta >= 0)
    # L/2 ≥ X1 ≥ X3 > X4 ≥ X2 ≥ −L/2;  W2 ≤ W1;  H1, H2 ≤ H3 < H4
    order = (X1 <= L / 2) & (X3 <= X1) & (X4 < X3) & (X2 <= X4) & (X2 >= -L / 2)
    return positive & order & (W2 <= W1) & (H1 <= H3) & (H2 <= H3) & (H3 < H4)


def shape_prior_sigma(shape_params: np.ndarray, rel_sigma: float) -> np.ndarray:
    """(12,) spread of a shape prior: ``rel_sigma`` × each size, × the length for the
    four x positions (which may be near 0)."""
    P = np.asarray(shape_params, dtype=np.float64)
    scale = np.abs(P.copy())
    scale[8:12] = P[0]
    return rel_sigma * scale


def fit_pose(features: FrameFeatures, camera: Camera, shape_params: np.ndarray, pose0: np.ndarray,
             settings: EMNASettings = EMNASettings(), rng: np.random.Generator | None = None) -> Fit:
    """Refine a pose (x_m, y_m, yaw_rad) with the shape known: the per-frame work."""
    rng = rng if rng is not None else np.random.default_rng(0)
    P = np.asarray(shape_params, dtype=np.float64)
    sigma0 = np.array([settings.pose_sigma_m, settings.pose_sigma_m, settings.yaw_sigma_rad])
    return emna_global(lambda X: fes_scores(features, camera, P, X), np.asarray(pose0, float), sigma0,
                       settings, rng)


@dataclass(frozen=True)
class PoseRefineParams:
    """The per-frame pose refinement of a track on the FES (:func:`refine_pose`).

    Attributes
    ----------
    enabled : refine every tracked pose (kcmk3d step 6: the refined pose is a measurement)
    n_drawn, n_kept, max_generations, min_generations : the local EMNA_global
    sigma_px : least start spread of the position, pixels at the vehicle (× metres per pixel);
        the spread is the larger of that and the filter's predicted σ of the position
    min_sigma_m, max_sigma_m : bounds of that spread (metres)
    yaw_sigma_rad : least start spread of the yaw (the filter's predicted σ where larger, ≤ 0.3 rad)
    std_px : σ of the refined position as a measurement, pixels at the model's vertices (its
        covariance is that mapped to the ground, :func:`.kernel_pose.ground_covariance`)
    yaw_std_rad : σ of the refined yaw as a measurement (a σ of std_px / the half length in
        pixels was measured worse: a head-on vehicle, short in the image, lost its yaw)
    min_support : a fit whose mean FES support per rectangle is below this measures nothing
    report : "filter" (a track's pose is the filter's posterior), "refined" (where this frame
        has a refined pose, the track reports it; the filter goes on as with "filter") or "large"
        (the default: "refined" where the model at the filter's pose is at least ``report_min_px``
        long in the image — its projected box's long side — else "filter": the FES peaks on the true
        pose from 80 px and metres off under 40 px, docs/kcmk3d.md, "Where the FES peaks")
    report_min_px : that length (pixels)
    occluded : a vehicle that other tracked models partly hide: "skip" (not refined) or "mask"
        (refined on the FES with the pixels of the tracked models in front of it neutral: a rectangle
        there adds log 1 = 0, :func:`.fes.neutral_where`)
    occluder_margin_px : those models are widened by this many pixels (their fitted
        outline is a pixel or two off, and their own edges must not pull the hidden vehicle's)
    max_hidden_fraction : with ``occluded=mask``, a vehicle whose predicted silhouette is more than
        this fraction under those models is not refined (what is left in view no longer
        fixes the pose: a model may slide under the mask at no cost; 0.15 by default: a vehicle
        barely behind the one it follows, docs/kcmk3d-tracking.md)
    min_visible_rects : with ``occluded=mask``, a partly hidden vehicle is refined only where the
        FES rectangles of its visible edges outside those models number at least this (what a
        small vehicle shows beside its occluder is a few pixels of edge)
    retry_sigma_m : a refined fit refused for its support is searched once more with this spread of
        the position (metres; 0: no retry) — the filter's own spread has collapsed while its
        prediction ran off (a birth's velocity wrong by half)
    grid_m, grid_n : before the EMNA, the start is moved to the best of a ``grid_n`` × ``grid_n``
        grid of ground positions within ± ``grid_m`` of it (the start's yaw; 0: no grid).  The FES
        is flat along the line of sight (a receding car 1 m off loses a tenth of its score) and
        the EMNA, started off, stops part way: it keeps about 40 % of a 0.75–1.5 m offset along the
        vehicle's axis (measured on 65 clear vehicles, docs/kcmk3d-tracking.md), a measurement
        pulled towards the prediction
    noise : the refined pose's noise as a measurement: "fixed" (``std_px`` at the vertices mapped
        to the ground, ``yaw_std_rad``) or "curvature" (the FES's curvature at the refined pose,
        :func:`.refinement.curvature_R`: long where the image does not fix the pose)
    curvature_temperature : T of "curvature", R = T I⁻¹ (the FES as a log-likelihood at T)
    curvature_step_px : the finite-difference step of the curvature, pixels at the vehicle
    curvature_min_px, curvature_max_px : bounds of the σ of "curvature" along each of its axes,
        pixels at the vehicle
    spread : the start spread of the position: "ground" (σ · I, σ as above: a circle on the road,
        which along the line of sight of a far vehicle is a fraction of ``sigma_px`` in the image)
        or "image" (the default since the thirteenth session: ``sigma_px`` at the model's vertices
        mapped to the ground, :func:`.kernel_pose.ground_covariance`, plus the filter's predicted
        covariance of the position, its axes' σ at most ``max_sigma_m``; the sum's axes' σ within
        [``min_sigma_m``, ``max_spread_m``]: long along the line of sight) where no other tracked
        model is near (:func:`.refinement.crowded`), else "ground"
    max_spread_m : the longest σ of "image" (metres)
    static_edges : the edges of the background model (an untracked occluder's outline, kerbs, lane
        marks) are neutral to the refinement: pixels within ``static_edge_px`` of a background-image
        gradient above ``static_threshold`` (grey levels per pixel, Sobel / 8), outside the frame's
        foreground (its rim ``static_inside_px`` wide excepted: :func:`.refinement.static_edges`); a
        model with under ``static_min_fraction`` of its rectangles elsewhere, at the start or the
        refined pose, is not refined
    """

    enabled: bool = True
    n_drawn: int = 100
    n_kept: int = 8
    max_generations: int = 6
    min_generations: int = 2
    sigma_px: float = 3.0
    min_sigma_m: float = 0.1
    max_sigma_m: float = 0.8
    yaw_sigma_rad: float = 0.08
    std_px: float = 0.5
    yaw_std_rad: float = 0.05
    min_support: float = -0.2
    report: str = "large"
    report_min_px: float = 80.0
    occluded: str = "mask"
    occluder_margin_px: int = 2
    max_hidden_fraction: float = 0.15
    min_visible_rects: float = 30.0
    retry_sigma_m: float = 0.0
    grid_m: float = 0.0
    grid_n: int = 17
    noise: str = "fixed"
    curvature_temperature: float = 3.0
    curvature_step_px: float = 1.5
    curvature_min_px: float = 0.2
    curvature_max_px: float = 30.0
    spread: str = "image"
    max_spread_m: float = 2.0
    static_edges: bool = False
    static_threshold: float = 8.0
    static_edge_px: int = 1
    static_min_fraction: float = 0.5
    static_inside_px: int = 0

    def __post_init__(self) -> None:
        if not isinstance(self.static_edges, bool):
            raise ValueError(f"PoseRefineParams.static_edges: expected true or false, found {self.static_edges!r}")
        if not 0 <= float(self.static_min_fraction) <= 1:
            raise ValueError(f"PoseRefineParams.static_min_fraction: expected in [0, 1], found "
                             f"{self.static_min_fraction!r}")
        if not float(self.static_threshold) > 0:
            raise ValueError(f"PoseRefineParams.static_threshold: expected > 0, found {self.static_threshold!r}")
        for name in ("static_edge_px", "static_inside_px"):
            e = getattr(self, name)
            if isinstance(e, bool) or not isinstance(e, int) or e < 0:
                raise ValueError(f"PoseRefineParams.{name}: expected an int ≥ 0, found {e!r}")
        if self.spread not in ("ground", "image"):
            raise ValueError(f"PoseRefineParams.spread: expected ground or image, found {self.spread!r}")
        if not float(self.max_spread_m) >= float(self.min_sigma_m):
            raise ValueError(f"PoseRefineParams.max_spread_m: expected ≥ min_sigma_m ({self.min_sigma_m}), found "
                             f"{self.max_spread_m!r}")
        if not float(self.report_min_px) >= 0:
            raise ValueError(f"PoseRefineParams.report_min_px: expected ≥ 0, found {self.report_min_px!r}")
        if self.report not in ("filter", "refined", "large"):
            raise ValueError(f"PoseRefineParams.report: expected filter, refined or large, found {self.report!r}")
        if not 0 <= float(self.max_hidden_fraction) <= 1:
            raise ValueError(f"PoseRefineParams.max_hidden_fraction: expected a number in [0, 1], found "
                             f"{self.max_hidden_fraction!r}")
        if not float(self.min_visible_rects) >= 0:
            raise ValueError(f"PoseRefineParams.min_visible_rects: expected ≥ 0, found {self.min_visible_rects!r}")
        if not float(self.grid_m) >= 0:
            raise ValueError(f"PoseRefineParams.grid_m: expected ≥ 0, found {self.grid_m!r}")
        if isinstance(self.grid_n, bool) or not isinstance(self.grid_n, int) or self.grid_n < 2:
            raise ValueError(f"PoseRefineParams.grid_n: expected an int ≥ 2, found {self.grid_n!r}")
        if not float(self.retry_sigma_m) >= 0:
            raise ValueError(f"PoseRefineParams.retry_sigma_m: expected ≥ 0, found {self.retry_sigma_m!r}")
        if self.noise not in ("fixed", "curvature"):
            raise ValueError(f"PoseRefineParams.noise: expected fixed or curvature, found {self.noise!r}")
        for name in ("curvature_temperature", "curvature_step_px", "curvature_min_px", "curvature_max_px"):
            if not float(getattr(self, name)) > 0:
                raise ValueError(f"PoseRefineParams.{name}: expected > 0, found {getattr(self, name)!r}")
        if not self.curvature_min_px < self.curvature_max_px:
            raise ValueError(f"PoseRefineParams: expected curvature_min_px < curvature_max_px, found "
                             f"{self.curvature_min_px} ≥ {self.curvature_max_px}")
        if self.occluded not in ("skip", "mask"):
            raise ValueError(f"PoseRefineParams.occluded: expected skip or mask, found {self.occluded!r}")
        m = self.occluder_margin_px
        if isinstance(m, bool) or not isinstance(m, int) or m < 0:
            raise ValueError(f"PoseRefineParams.occluder_margin_px: expected an int ≥ 0, found {m!r}")
        if not isinstance(self.enabled, bool):
            raise ValueError(f"PoseRefineParams.enabled: expected true or false, found {self.enabled!r}")
        for name in ("sigma_px", "min_sigma_m", "max_sigma_m", "yaw_sigma_rad", "std_px", "yaw_std_rad"):
            if not float(getattr(self, name)) > 0:
                raise ValueError(f"PoseRefineParams.{name}: expected > 0, found {getattr(self, name)!r}")
        if self.min_sigma_m > self.max_sigma_m:
            raise ValueError(f"PoseRefineParams: expected min_sigma_m ≤ max_sigma_m, found {self.min_sigma_m} > "
                             f"{self.max_sigma_m}")
        self.settings  # validates the EMNA numbers

    @property
    def settings(self) -> EMNASettings:
        return EMNASettings(n_drawn=self.n_drawn, n_kept=self.n_kept, max_generations=self.max_generations,
                            min_generations=min(self.min_generations, self.max_generations))


def refine_pose(features: FrameFeatures, camera: Camera, shape_params: np.ndarray, pose0: np.ndarray,
                sigma_xy_m: float, sigma_yaw_rad: float, params: PoseRefineParams,
                rng: np.random.Generator, spread_xy: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """A local refinement of ``pose0`` (3,) on the FES, the shape known: EMNA_global from
    N(pose0, diag(σ_xy², σ_xy², σ_ψ²)), or with ``spread_xy`` (2, 2) L from N(pose0,
    blockdiag(L Lᵀ, σ_ψ²)) (``sigma_xy_m`` unused).  Returns the refined pose and its mean support
    per rectangle (FES / rectangles over all its edges or its outline alone: :func:`.fes.edge_support`)."""
    P = np.asarray(shape_params, dtype=np.float64)
    x0 = np.asarray(pose0, float)
    if spread_xy is None:  # the poses themselves
        def pose_of(W: np.ndarray) -> np.ndarray:
            return W
        mean0, sigma0 = x0, np.array([sigma_xy_m, sigma_xy_m, sigma_yaw_rad])
    else:  # whitened coordinates w:  (x, y) = (x₀, y₀) + L w_xy,  ψ = ψ₀ + w_ψ
        L = np.asarray(spread_xy, dtype=np.float64)

        def pose_of(W: np.ndarray) -> np.ndarray:
            X = np.empty_like(W)
            X[:, :2] = x0[:2] + W[:, :2] @ L.T
            X[:, 2] = x0[2] + W[:, 2]
            return X
        mean0, sigma0 = np.zeros(3), np.array([1.0, 1.0, sigma_yaw_rad])
    fit = emna_global(lambda W: fes_scores(features, camera, P, pose_of(W)), mean0, sigma0, params.settings, rng)
    x = pose_of(fit.x[None])[0]
    return x, edge_support(features, camera, P, x)


def fit_shape_pose(features: FrameFeatures, camera: Camera, shape0: np.ndarray, pose0: np.ndarray,
                   settings: EMNASettings = EMNASettings(), rng: np.random.Generator | None = None) -> Fit:
    """Fit the 12 shape and 3 pose parameters from one frame (``Fit.x`` is (15,):
    shape then pose).  One frame does not fix the shape well (see the module
    docstring); :class:`ShapeAccumulator` uses many."""
    rng = rng if rng is not None else np.random.default_rng(0)
    shape0 = np.asarray(shape0, dtype=np.float64)
    sigma0 = np.concatenate([shape_prior_sigma(shape0, settings.shape_rel_sigma),
                             [settings.pose_sigma_m, settings.pose_sigma_m, settings.yaw_sigma_rad]])

    def score(X: np.ndarray) -> np.ndarray:
        ok = valid_shapes(X[:, :12])
        s = np.full(len(X), -np.inf)
        if ok.any():
            s[ok] = fes_scores(features, camera, X[ok, :12], X[ok, 12:])
        return s

    return emna_global(score, np.concatenate([shape0, np.asarray(pose0, float)]), sigma0, settings, rng)


def offset_poses(poses: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """Poses (K, 3) moved by offsets (R, 3) = (forward_m, left_m, yaw_rad) in each
    vehicle's own frame → (R, K, 3)."""
    poses = np.asarray(poses, dtype=np.float64)
    offset = np.atleast_2d(offset)
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    # (x, y) += Rz(yaw) (f, l);  yaw += δ
    x = poses[None, :, 0] + c[None] * offset[:, 0:1] - s[None] * offset[:, 1:2]
    y = poses[None, :, 1] + s[None] * offset[:, 0:1] + c[None] * offset[:, 1:2]
    yaw = poses[None, :, 2] + offset[:, 2:3]
    return np.stack([x, y, yaw], axis=-1)


def fit_type(observations: Sequence[tuple[FrameFeatures, np.ndarray | None]], camera: Camera,
             settings: EMNASettings = EMNASettings(), rng: np.random.Generator | None = None,
             types: Sequence[str] = VEHICLE_TYPES, starts: dict[str, list[np.ndarray]] | None = None,
             ) -> tuple[str, dict[str, float], dict[str, list[np.ndarray]]]:
    """The vehicle type as the preset whose pose fits best, summed over the frames.

    ``observations``: (features, pose0) per frame; ``starts``: per type, its own start
    pose in each frame (instead of pose0: a longer preset sits elsewhere on the same
    blob).  Returns the type, the summed score of each type and each type's fitted
    poses (one per frame)."""
    rng = rng if rng is not None else np.random.default_rng(0)
    scores: dict[str, float] = {}
    poses: dict[str, list[np.ndarray]] = {}
    for vehicle_type in types:  # the 8 presets, not candidates: each fit is vectorised
        P = preset(vehicle_type).as_array()
        pose0s = starts[vehicle_type] if starts is not None else [p for _, p in observations]
        fits = [fit_pose(F, camera, P, p0, settings, rng) for (F, _), p0 in zip(observations, pose0s)]
        scores[vehicle_type] = float(sum(f.score for f in fits))
        poses[vehicle_type] = [f.x for f in fits]
    best = max(scores, key=scores.__getitem__)
    return best, scores, poses


class ShapeAccumulator:
    """The shape of one track, fitted over many of its frames at once.

    :meth:`add` keeps up to ``max_frames`` (features, pose) observations, spread over
    the track (a new one replaces the oldest but the first); :meth:`estimate` runs
    EMNA_global over the 12 shape parameters plus a vehicle-frame offset shared by
    the frames, the score being Σ_k FES_k(shape, pose_k ⊕ offset) less a Gaussian prior
    around the type's preset (weight ``prior_weight`` per frame, spread
    ``prior_rel_sigma`` as :func:`synth.vehicle.sample_shape` draws shapes), then refines
    each frame's pose with the new shape.
    """

    def __init__(self, camera: Camera, shape0: np.ndarray, settings: EMNASettings = EMNASettings(),
                 max_frames: int = 6, rounds: int = 2, prior_weight: float = 3.0, prior_rel_sigma: float = 0.06):
        if max_frames < 1 or rounds < 1:
            raise ValueError(f"ShapeAccumulator: expected max_frames, rounds ≥ 1, found {max_frames}, {rounds}")
        self.camera = camera
        self.settings = settings
        self.max_frames = max_frames
        self.rounds = rounds
        self.shape = np.asarray(shape0, dtype=np.float64).copy()
        self.prior = self.shape.copy()
        self.prior_sigma = shape_prior_sigma(self.prior, prior_rel_sigma)
        self.prior_weight = float(prior_weight)
        self.observations: list[tuple[FrameFeatures, np.ndarray]] = []

    def add(self, features: FrameFeatures, pose: np.ndarray) -> None:
        """Keep one frame's features with the track's pose in it."""
        if len(self.observations) >= self.max_frames:
            del self.observations[1]
        self.observations.append((features, np.asarray(pose, dtype=np.float64).copy()))

    def _score(self, X: np.ndarray, poses: np.ndarray) -> np.ndarray:
        """Σ_k FES_k of candidates X (R, 15) = shape + offset over the kept frames."""
        ok = valid_shapes(X[:, :12])
        s = np.full(len(X), -np.inf)
        if not ok.any():
            return s
        moved = offset_poses(poses, X[ok, 12:])  # (R', K, 3)
        total = np.zeros(int(ok.sum()))
        for k, (F, _) in enumerate(self.observations):  # K frames (≤ max_frames), each vectorised
            total += fes_scores(F, self.camera, X[ok, :12], moved[:, k])
        # MAP: Σ_k FES_k − λ K · ½ ‖(p − p̄) / σ̄‖², the type's shape prior (p̄, σ̄)
        z = (X[ok, :12] - self.prior) / self.prior_sigma
        s[ok] = total - self.prior_weight * len(self.observations) * 0.5 * np.einsum("ij,ij->i", z, z)
        return s

    def estimate(self, rng: np.random.Generator) -> tuple[np.ndarray, list[np.ndarray], float]:
        """Fit the shape to the kept frames: returns (shape (12,), refined poses, score)."""
        if not self.observations:
            raise ValueError("ShapeAccumulator.estimate: no frames added")
        st = self.settings
        poses = np.stack([p for _, p in self.observations])
        score = -np.inf
        for _ in range(self.rounds):
            sigma0 = np.concatenate([shape_prior_sigma(self.shape, st.shape_rel_sigma),
                                     [0.3 * st.pose_sigma_m, 0.3 * st.pose_sigma_m, 0.3 * st.yaw_sigma_rad]])
            fit = emna_global(lambda X: self._score(X, poses), np.concatenate([self.shape, np.zeros(3)]),
                              sigma0, st, rng)
            self.shape = fit.x[:12].copy()
            poses = offset_poses(poses, fit.x[12:])[0]
            # each frame's pose refined with the new shape
            refined = [fit_pose(F, self.camera, self.shape, p, st, rng) for (F, _), p in zip(self.observations, poses)]
            poses = np.stack([f.x for f in refined])
            score = float(sum(f.score for f in refined))
        self.observations = [(F, p) for (F, _), p in zip(self.observations, poses)]
        return self.shape.copy(), list(poses), score
