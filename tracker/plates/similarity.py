"""Similarity of two plates and of two shapes (Lee 2013 §3.3).

Plate similarity s_ssd of two view-normalised plates P_a, P_b (canvases of
:class:`~tracker.plates.localise.PlateCanvas`):

0. Resolution matching (:func:`match_resolution`): the canvas cut from the
   larger plate is low-passed to the smaller one's resolution, so that both
   show the same detail (a 60 px plate's canvas is up-sampled 2×).
1. Alignment refinement: P_b is warped onto P_a by the affine map W that
   maximises the enhanced correlation coefficient (ECC, Evangelidis & Psarakis
   2008; ``cv2.findTransformECC``) of the two canvases, both low-passed (σ 1 px),
   started from the translation that phase correlation finds.
   A ±1 px corner error shifts a 128 × 27 plate by about as much as a stroke is
   wide, which ruins raw self-similarity (design notes, algorithms.md §4); a map
   that moves a plate corner by more than ``max_align_px`` is refused (W = I).
2. Dense self-similarity fields A, B (:mod:`~tracker.plates.selfsim`) of P_a and
   W(P_b) on the same grid over the plate.
3. Layout removal: plates that share a font and layout all look alike to LSS;
   the mean field μ of other plates (a :class:`LayoutModel`, learnt without
   identities) is subtracted and every bin scaled by how much it varies among
   plates: a = (A − μ) / (σ + 0.2), b likewise (σ the bins' spread over the
   plates; the floor keeps bins that never vary from being blown up).
4. Distinctiveness weighting: every grid point q is weighted by
   ω_q = √(w_a(q) w_b(q)), w the point's rarity within its own plate
   (:func:`~tracker.plates.selfsim.distinctiveness`: 1 − the 90th percentile of its
   descriptor's cosine similarity to the plate's other points): a border, a band,
   the flat gaps of the character spacing recur along a plate and carry little
   identity; the particular strokes of the characters do not recur.  It needs
   neither other plates nor identities.
5. s_ssd = Σ_i (a_i − ā)(b_i − b̄) / √(Σ_i (a_i − ā)² Σ_i (b_i − b̄)²) with
   a_i = ω_q(i) (A_i − μ_i)/(σ_i + 0.2), the Pearson correlation over every bin i
   of every grid point where both descriptors are informative: 1 for the same
   layout of self-similarities, about 0 for unrelated plates.  Without a layout
   model μ = 0; ``weighted=False`` and no layout: raw LSS, the paper's form.

Baseline s_ncc: the same Pearson correlation of the aligned grey plates' pixels
(margin excluded) — plain normalised cross-correlation.

Shape similarity of two 12-parameter vectors p, q (metres):
s_shape = exp(−½ · (1/12) Σ_j ((p_j − q_j) / σ_j)²), σ_j the tolerated
difference of parameter j (:class:`ShapeTolerance`); 1 for equal shapes, and the
paper's τ_shape = 0.05 accepts an RMS difference up to √(−2 ln 0.05) ≈ 2.45 σ.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import cv2
import numpy as np

from synth.vehicle import SHAPE_PARAMETERS

from .localise import PlateCanvas
from .selfsim import SelfSimField, SelfSimParams, self_similarity

__all__ = ["PlateMatchParams", "LayoutModel", "align_plate", "match_resolution", "plate_field", "s_ssd", "s_ncc",
           "ShapeTolerance", "s_shape", "pearson"]


@dataclass(frozen=True)
class PlateMatchParams:
    """How two view-normalised plates are compared.

    canvas : the view-normalised rectangle (must match the plates')
    selfsim : descriptor parameters
    step_px : descriptor grid spacing
    align : refine the alignment by ECC before comparing
    max_align_px : the most an alignment may move a plate corner (canvas px)
    resolution_kappa : κ of :func:`match_resolution` (0: compare as cut)
    """

    canvas: PlateCanvas = field(default_factory=PlateCanvas)
    selfsim: SelfSimParams = field(default_factory=SelfSimParams)
    step_px: int = 2
    align: bool = True
    max_align_px: float = 16.0
    resolution_kappa: float = 0.6

    def __post_init__(self) -> None:
        if self.canvas.margin_px < self.selfsim.margin_px:
            raise ValueError(f"canvas.margin_px: expected ≥ {self.selfsim.margin_px} (the descriptor's region "
                             f"r + p // 2), found {self.canvas.margin_px}")
        if not (isinstance(self.step_px, int) and self.step_px >= 1):
            raise ValueError(f"step_px: expected a whole number ≥ 1, found {self.step_px!r}")
        if not self.max_align_px > 0:
            raise ValueError(f"max_align_px: expected > 0, found {self.max_align_px!r}")


def pearson(a: np.ndarray, b: np.ndarray) -> float:
    """ρ = Σ (a − ā)(b − b̄) / √(Σ (a − ā)² Σ (b − b̄)²); 0 when either is constant."""
    a = np.asarray(a, dtype=np.float64).ravel()
    b = np.asarray(b, dtype=np.float64).ravel()
    a, b = a - a.mean(), b - b.mean()
    den = np.sqrt((a * a).sum() * (b * b).sum())
    return float((a * b).sum() / den) if den > 1e-12 else 0.0


def align_plate(ref: np.ndarray, mov: np.ndarray, params: PlateMatchParams = PlateMatchParams()) -> np.ndarray:
    """``mov`` warped onto ``ref`` (both canvases) by the ECC-optimal affine map (or unchanged)."""
    if not params.align:
        return mov
    a = cv2.GaussianBlur(ref.astype(np.float32), (0, 0), 1.0)
    b = cv2.GaussianBlur(mov.astype(np.float32), (0, 0), 1.0)
    warp = np.eye(2, 3, dtype=np.float32)
    # coarse shift first (phase correlation, Hann-windowed): a localisation a few pixels off
    # moves a plate farther than ECC's basin reaches
    win = cv2.createHanningWindow((a.shape[1], a.shape[0]), cv2.CV_32F)
    (dx, dy), _ = cv2.phaseCorrelate(a, b, win)
    if np.hypot(dx, dy) <= params.max_align_px:
        warp[:, 2] = (dx, dy)
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 60, 1e-5)
    try:
        # W* = argmax_W ECC(ref, mov ∘ W)
        _, warp = cv2.findTransformECC(a, b, warp, cv2.MOTION_AFFINE, criteria, None, 1)
    except cv2.error:
        return mov  # no convergence (a flat or unrelated pair): compare as localised
    corners = params.canvas.corners_px()
    moved = corners @ warp[:, :2].T.astype(np.float64) + warp[:, 2] - corners
    if not np.all(np.isfinite(moved)) or np.linalg.norm(moved, axis=1).max() > params.max_align_px:
        return mov
    rows, cols = ref.shape
    return cv2.warpAffine(mov.astype(np.float32), warp, (cols, rows), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                          borderMode=cv2.BORDER_REPLICATE).astype(np.float64)


def match_resolution(plate_a: np.ndarray, length_a_px: float, plate_b: np.ndarray, length_b_px: float,
                     params: PlateMatchParams = PlateMatchParams()) -> tuple[np.ndarray, np.ndarray]:
    """The two canvases at a common resolution: the one cut from the larger plate is low-passed.

    A plate of L image pixels fills W canvas pixels, so one image pixel spans
    W / L of them; the sharper canvas b is blurred by
    σ = κ √((W / L_a)² − (W / L_b)²) (L_a < L_b), κ = ``params.resolution_kappa``.
    """
    W = params.canvas.width_px
    if params.resolution_kappa <= 0 or min(length_a_px, length_b_px) <= 0:
        return plate_a, plate_b
    swap = length_a_px > length_b_px
    lo, hi = (length_b_px, length_a_px) if swap else (length_a_px, length_b_px)
    # σ = κ √((W / L_lo)² − (W / L_hi)²)
    sigma = params.resolution_kappa * np.sqrt(max((W / lo) ** 2 - (W / hi) ** 2, 0.0))
    if sigma < 0.05:
        return plate_a, plate_b
    blur = lambda p: cv2.GaussianBlur(p.astype(np.float32), (0, 0), float(sigma)).astype(np.float64)  # noqa: E731
    return (blur(plate_a), plate_b) if swap else (plate_a, blur(plate_b))


def plate_field(plate: np.ndarray, params: PlateMatchParams = PlateMatchParams()) -> SelfSimField:
    """The self-similarity field of a canvas over the plate (grid inside the plate rectangle)."""
    m = params.canvas.margin_px
    return self_similarity(plate, params.selfsim, step_px=params.step_px, margin_px=m)


@dataclass(frozen=True, eq=False)
class LayoutModel:
    """What a set of plates shares (no identities used): the mean field μ, (Ny, Nx, B), and
    the spread σ of every bin over the plates; ``floor`` keeps bins that never vary
    from being blown up; ``n_plates`` how many made it."""

    mean: np.ndarray
    spread: np.ndarray
    n_plates: int
    floor: float = 0.2

    @classmethod
    def from_fields(cls, fields: Sequence[SelfSimField], floor: float = 0.2) -> "LayoutModel":
        if not fields:
            raise ValueError("fields: expected at least one self-similarity field")
        D = np.array([f.descriptors for f in fields])
        # μ = (1/N) Σ_n A_n;  σ² = (1/N) Σ_n (A_n − μ)²
        return cls(D.mean(axis=0), D.std(axis=0), len(fields), floor)

    def residual(self, A: np.ndarray) -> np.ndarray:
        """(A − μ) / (σ + floor): what is left of a field once the shared layout is removed."""
        return (A - self.mean) / (self.spread + self.floor)


def s_ssd(field_a: SelfSimField, field_b: SelfSimField, layout: LayoutModel | None = None,
          weighted: bool = True) -> float:
    """s_ssd = Pearson correlation of the layout residuals a, b, each grid point weighted by its
    distinctiveness in both plates, over the bins of the grid points informative in both (module
    docstring); of A and B themselves without ``layout``; unweighted with ``weighted=False``."""
    A, B = field_a.descriptors, field_b.descriptors
    if A.shape != B.shape:
        raise ValueError(f"fields: expected the same grid, found {A.shape} and {B.shape}")
    both = field_a.informative & field_b.informative
    if not both.any():
        return 0.0
    if layout is not None:  # a = (A − μ) / (σ + floor), b likewise, at the informative points
        A, B = layout.residual(A), layout.residual(B)
    if weighted:  # ω_q = √(w_a(q) w_b(q)), every bin of point q scaled by it
        omega = np.sqrt(field_a.distinct * field_b.distinct)[..., None]
        A, B = A * omega, B * omega
    return pearson(A[both], B[both])


def s_ncc(plate_a: np.ndarray, plate_b_aligned: np.ndarray, canvas: PlateCanvas = PlateCanvas()) -> float:
    """Plain normalised cross-correlation of two aligned canvases over the plate (margin excluded)."""
    ys, xs = canvas.plate_slice()
    return pearson(plate_a[ys, xs], plate_b_aligned[ys, xs])


@dataclass(frozen=True)
class ShapeTolerance:
    """σ_j (metres) per shape parameter: the difference between two fits of one
    vehicle's shape that is still ordinary (about a fitting's spread).  Lengths
    along the vehicle (L, X1…X4) are fitted less well than heights and widths."""

    along_m: float = 0.30
    across_m: float = 0.12
    height_m: float = 0.10

    def __post_init__(self) -> None:
        for name in ("along_m", "across_m", "height_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: expected > 0, found {getattr(self, name)!r}")

    def sigmas(self) -> np.ndarray:
        """(12,) σ_j in the order of SHAPE_PARAMETERS."""
        kind = {"length": "along", "width": "across", "roof_width": "across", "clearance": "height",
                "rear_height": "height", "front_height": "height", "belt_height": "height", "roof_height": "height",
                "windscreen_x": "along", "rear_window_x": "along", "roof_front_x": "along", "roof_rear_x": "along"}
        return np.array([getattr(self, kind[name] + "_m") for name in SHAPE_PARAMETERS])


def s_shape(p: np.ndarray, q: np.ndarray, tolerance: ShapeTolerance = ShapeTolerance()) -> float:
    """s_shape = exp(−½ · mean_j ((p_j − q_j) / σ_j)²) of two (12,) shape vectors (metres)."""
    p, q = np.asarray(p, dtype=np.float64), np.asarray(q, dtype=np.float64)
    if p.shape != (12,) or q.shape != (12,):
        raise ValueError(f"shapes: expected two (12,) parameter vectors, found {p.shape} and {q.shape}")
    z = (p - q) / tolerance.sigmas()
    return float(np.exp(-0.5 * np.mean(z * z)))
