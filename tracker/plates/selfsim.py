"""Local self-similarity descriptor (Shechtman & Irani 2007; Lee 2013 §2.3).

For a pixel q of a grey image I, the descriptor describes how the small patch
around q resembles the patches of its surrounding region:

1. SSD_q(d) = Σ_{u ∈ patch} (I(q + u) − I(q + d + u))² for every displacement d
   with ‖d‖ ≤ r (the region), the patch a p × p square (p = 5).
2. The correlation surface S_q(d) = exp(−SSD_q(d) / max(var_noise, var_auto(q))),
   var_auto(q) = max_{‖d‖ ≤ 1} SSD_q(d): the patch's own contrast, so a textured
   patch tolerates more difference than a flat one.
3. Log-polar binning: the displacements fall into n_angles × n_radii bins
   (angle of d; log ‖d‖ between r_inner and r); the descriptor value of a bin is
   the maximum of S_q in it.
4. Normalisation: a linear stretch of the vector to [0, 1] (min → 0, max → 1).
   A vector whose spread (max − min) is below ``min_spread`` carries no layout
   (a flat or uniformly textured region) and is marked non-informative.
5. Distinctiveness (:func:`distinctiveness`): how rare each grid point's
   descriptor is within its own image (1 − the 90th percentile of its cosine to
   the other points): low on a plate's border, high on a character's strokes;
   :func:`~tracker.plates.similarity.s_ssd` weights the grid points by it.

Vectorised: the SSD of all displacements comes from one stack of squared
differences and a box filter (integral image) over it; the binning is one
``np.maximum.reduceat`` over displacements sorted by bin.  No Python loop over
pixels.  cv::SelfSimDescriptor of OpenCV 2.4 used p = 5, region 41 px, 20 angles,
4 radii (80-D).  The defaults here (patch 3, radius 6, 20 × 3 bins) were chosen on
view-normalised plates of 128 × 27 px (docs/plates.md: they gave plates_10's
hardest pairs a larger margin than 5 / 10 / 20 × 4, at a third of the cost).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

__all__ = ["SelfSimParams", "SelfSimField", "self_similarity", "correlation_surface", "bin_layout", "distinctiveness"]


@dataclass(frozen=True)
class SelfSimParams:
    """Parameters of the descriptor (pixels of the image it is computed on).

    patch_px : p, side of the compared patch (odd)
    region_radius_px : r, the largest displacement compared
    inner_radius_px : displacements shorter than this are not binned (they
        only measure the patch's own smoothness)
    n_angles, n_radii : log-polar bins (Shechtman & Irani: 20 × 4)
    var_noise : the floor of the SSD normaliser, in (intensity units)² × patch
        pixels; intensities are in [0, 1] after :func:`to_grey`
    min_spread : a vector whose max − min is below this is non-informative
    """

    patch_px: int = 3
    region_radius_px: int = 6
    inner_radius_px: float = 1.5
    n_angles: int = 20
    n_radii: int = 3
    var_noise: float = 0.05
    min_spread: float = 0.1

    def __post_init__(self) -> None:
        if not (isinstance(self.patch_px, int) and self.patch_px >= 1 and self.patch_px % 2 == 1):
            raise ValueError(f"patch_px: expected an odd whole number ≥ 1, found {self.patch_px!r}")
        if not (isinstance(self.region_radius_px, int) and self.region_radius_px >= 2):
            raise ValueError(f"region_radius_px: expected a whole number ≥ 2, found {self.region_radius_px!r}")
        if not 1.0 <= self.inner_radius_px < self.region_radius_px:
            raise ValueError(f"inner_radius_px: expected in [1, region_radius_px), found {self.inner_radius_px!r}")
        for name in ("n_angles", "n_radii"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 1):
                raise ValueError(f"{name}: expected a whole number ≥ 1, found {v!r}")
        if not self.var_noise > 0:
            raise ValueError(f"var_noise: expected > 0, found {self.var_noise!r}")
        if not 0 <= self.min_spread < 1:
            raise ValueError(f"min_spread: expected in [0, 1), found {self.min_spread!r}")

    @property
    def margin_px(self) -> int:
        """Pixels a descriptor needs on each side of its centre: r + p // 2."""
        return self.region_radius_px + self.patch_px // 2


@dataclass(frozen=True, eq=False)
class SelfSimField:
    """Dense descriptors on a grid.

    descriptors : (Ny, Nx, B) float64 in [0, 1], B the non-empty bins
    informative : (Ny, Nx) bool, False where the vector had no spread
    rows_px, cols_px : (Ny,), (Nx,) the grid's pixel coordinates in the image
    """

    descriptors: np.ndarray
    informative: np.ndarray
    rows_px: np.ndarray
    cols_px: np.ndarray

    @cached_property
    def distinct(self) -> np.ndarray:
        """(Ny, Nx) :func:`distinctiveness` with its defaults, computed once per field."""
        return distinctiveness(self)


def bin_layout(params: SelfSimParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The displacements and their log-polar bins.

    Returns ``(d_yx, bin_index, n_bins)``: d_yx (D, 2) int displacements sorted by
    bin, bin_index (D,) the bin of each (renumbered over the non-empty bins
    0 … n_bins − 1), and the start of each bin's run in d_yx (n_bins,).
    """
    r = params.region_radius_px
    dy, dx = np.mgrid[-r:r + 1, -r:r + 1]
    rho = np.hypot(dy, dx)
    keep = (rho >= params.inner_radius_px) & (rho <= r)
    dy, dx, rho = dy[keep], dx[keep], rho[keep]
    # angle bin: θ = atan2(dy, dx) ∈ [0, 2π) cut into n_angles sectors
    theta = np.mod(np.arctan2(dy, dx), 2 * np.pi)
    a_bin = np.minimum((theta / (2 * np.pi) * params.n_angles).astype(int), params.n_angles - 1)
    # radius bin: log ρ between log r_inner and log r cut into n_radii rings
    t = (np.log(rho) - np.log(params.inner_radius_px)) / (np.log(r + 1e-9) - np.log(params.inner_radius_px))
    r_bin = np.clip((t * params.n_radii).astype(int), 0, params.n_radii - 1)
    full = r_bin * params.n_angles + a_bin
    order = np.argsort(full, kind="stable")
    full = full[order]
    _, starts, bin_index = np.unique(full, return_index=True, return_inverse=True)
    return np.stack([dy[order], dx[order]], axis=1), bin_index, starts


def _box_sum(a: np.ndarray, p: int) -> np.ndarray:
    """Sum over p × p windows along the first two axes (valid part): integral image."""
    # II(y, x) = Σ_{y' < y, x' < x} a(y', x'); window sum = II(y+p, x+p) − II(y, x+p) − II(y+p, x) + II(y, x)
    ii = np.zeros((a.shape[0] + 1, a.shape[1] + 1) + a.shape[2:], dtype=np.float64)
    ii[1:, 1:] = a.cumsum(0).cumsum(1)
    return ii[p:, p:] - ii[:-p, p:] - ii[p:, :-p] + ii[:-p, :-p]


#: The 8-neighbourhood: the displacements of var_auto.
_NEIGHBOURS = np.array([[0, 1], [1, 0], [0, -1], [-1, 0], [1, 1], [1, -1], [-1, 1], [-1, -1]])


def correlation_surface(img: np.ndarray, params: SelfSimParams, rows: np.ndarray, cols: np.ndarray,
                        d_yx: np.ndarray) -> np.ndarray:
    """S_q(d) for the grid points q = (rows × cols) and displacements ``d_yx`` (D, 2).

    Returns (Ny, Nx, D) in (0, 1]; S_q(0) = 1 (a patch matches itself exactly).
    Every q ± (r + p // 2) must lie inside ``img``.
    """
    r, h = params.region_radius_px, params.patch_px // 2
    d_all = np.concatenate([np.asarray(d_yx, dtype=int).reshape(-1, 2), _NEIGHBOURS])
    if np.abs(d_all).max() > r:
        raise ValueError(f"d_yx: displacements up to {r} px (region_radius_px), found {np.abs(d_all).max()}")
    # the span of the centres' patches, rows y0 … y1 − 1 and cols x0 … x1 − 1
    y0, y1 = rows[0] - h, rows[-1] + h + 1
    x0, x1 = cols[0] - h, cols[-1] + h + 1
    if y0 - r < 0 or x0 - r < 0 or y1 + r > img.shape[0] or x1 + r > img.shape[1]:
        raise ValueError("rows, cols: the grid's regions reach outside the image")
    # windows (2r+1)² around every pixel of the span: win[y, x, r + dy, r + dx] = I(y + dy, x + dx)
    win = np.lib.stride_tricks.sliding_window_view(img[y0 - r:y1 + r, x0 - r:x1 + r], (2 * r + 1, 2 * r + 1))
    shifted = win[:, :, d_all[:, 0] + r, d_all[:, 1] + r]
    # D(y, d) = (I(y) − I(y + d))²
    sq = (img[y0:y1, x0:x1, None] - shifted) ** 2
    # SSD_q(d) = Σ_{u ∈ patch} D(q + u, d), kept at the grid points only
    ssd = _box_sum(sq, params.patch_px)[rows - rows[0]][:, cols - cols[0]]
    n = len(d_all) - len(_NEIGHBOURS)
    # var_auto(q) = max over the 8-neighbourhood of SSD_q(d)
    var_auto = ssd[..., n:].max(axis=-1)
    # S_q(d) = exp(−SSD_q(d) / max(var_noise, var_auto(q)))
    return np.exp(-ssd[..., :n] / np.maximum(params.var_noise, var_auto)[..., None])


def self_similarity(image: np.ndarray, params: SelfSimParams = SelfSimParams(), step_px: int = 2,
                    margin_px: int | None = None) -> SelfSimField:
    """Dense local self-similarity descriptors of a grey ``image``.

    Parameters
    ----------
    image : (H, W) float grey image (intensities of any scale; see var_noise)
    params : descriptor parameters
    step_px : grid spacing
    margin_px : the grid starts this far inside the border (default
        ``params.margin_px``, the least that keeps every region inside)

    Returns
    -------
    SelfSimField on the grid rows ``margin … H − 1 − margin`` (every ``step_px``).
    """
    img = np.asarray(image, dtype=np.float64)
    if img.ndim != 2:
        raise ValueError(f"image: expected a (H, W) grey image, found shape {img.shape}")
    m = params.margin_px if margin_px is None else int(margin_px)
    if m < params.margin_px:
        raise ValueError(f"margin_px: expected ≥ {params.margin_px} (r + p // 2), found {m}")
    H, W = img.shape
    if H <= 2 * m or W <= 2 * m:
        raise ValueError(f"image: {W}×{H} px is too small for a margin of {m} px")
    rows = np.arange(m, H - m, step_px)
    cols = np.arange(m, W - m, step_px)
    d_yx, _, starts = bin_layout(params)
    S = correlation_surface(img, params, rows, cols, d_yx)
    # descriptor bin = max of S over the bin's displacements
    v = np.maximum.reduceat(S, starts, axis=-1)
    lo, hi = v.min(axis=-1, keepdims=True), v.max(axis=-1, keepdims=True)
    spread = (hi - lo)[..., 0]
    informative = spread >= params.min_spread
    # linear stretch to [0, 1]; non-informative vectors are set to 0
    desc = np.where(informative[..., None], (v - lo) / np.maximum(hi - lo, 1e-12), 0.0)
    return SelfSimField(desc, informative, rows, cols)


@lru_cache(maxsize=8)
def _far_pairs(rows_px: tuple, cols_px: tuple, exclusion_px: float) -> np.ndarray:
    """(Ny·Nx, Ny·Nx) bool: grid points q, p farther apart than ``exclusion_px`` (read-only, cached per grid)."""
    yy, xx = np.meshgrid(np.asarray(rows_px, dtype=np.float64), np.asarray(cols_px, dtype=np.float64), indexing="ij")
    yy, xx = yy.ravel(), xx.ravel()
    far = (yy[:, None] - yy[None]) ** 2 + (xx[:, None] - xx[None]) ** 2 > exclusion_px ** 2
    far.setflags(write=False)
    return far


def distinctiveness(field: SelfSimField, quantile: float = 0.9, exclusion_px: float = 6.0) -> np.ndarray:
    """How rare each grid point's descriptor is within its own image, (Ny, Nx) in [0, 2].

    w_q = 1 − Q_quantile { cos(v_q, v_p) : p informative, ‖p − q‖ > exclusion_px },
    v the descriptors centred on their own mean and scaled to unit length: a
    point whose pattern of self-similarities recurs over a good share of the image
    (1 − quantile of its other points: a plate's border, its band, the edges of
    the character spacing) scores near 0, one found nowhere else (the particular
    strokes of a character) near 1.  Needs nothing but the one image: no other
    plates, no identities.  Points that are not informative, or have no other
    informative point farther than ``exclusion_px``, get 0.  Vectorised: one Gram
    matrix of the grid's descriptors and a partition along its rows.
    """
    if not 0 < quantile < 1:
        raise ValueError(f"quantile: expected in (0, 1), found {quantile!r}")
    D = field.descriptors
    ny, nx, nb = D.shape
    # v_q = (A_q − mean A_q) / ‖A_q − mean A_q‖
    v = (D - D.mean(axis=-1, keepdims=True)).reshape(-1, nb)
    v = v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)
    # C[q, p] = cos(v_q, v_p), kept where p is informative and farther than the exclusion
    valid = _far_pairs(tuple(field.rows_px.tolist()), tuple(field.cols_px.tolist()), float(exclusion_px)) \
        & field.informative.ravel()[None, :]
    negC = np.where(valid, -(v @ v.T), np.inf)
    # the quantile of each row's valid entries: its k-th largest, k = ⌈(1 − quantile) n_valid⌉
    n_valid = valid.sum(axis=1)
    k = np.clip(np.ceil((1 - quantile) * n_valid).astype(int), 1, negC.shape[1])
    part = np.partition(negC, np.unique(k - 1), axis=1)
    q_val = -part[np.arange(len(negC)), k - 1]
    w = np.where((n_valid > 0) & field.informative.ravel(), 1.0 - q_val, 0.0)
    return w.reshape(ny, nx)
