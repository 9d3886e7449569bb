"""Vehicles from feature points: which change-mask component each vehicle's points hold,
and their coherent motion.

The points of all vehicles are one struct of arrays (:class:`FeaturePoints`); each names
its vehicle by the vehicle's ``key``.  A vehicle *owns* a component of the change mask
holding ``min_points`` of its points (and ``own_fraction`` of those on the mask); a
component owned by two vehicles is a merged one (two vehicles passing), where the points,
not the mask, keep them apart.  A vehicle moves by the median displacement of its points;
a point moving unlike its vehicle has slipped off it (onto the background or a neighbour)
and is dropped.
"""
from __future__ import annotations

import numpy as np

__all__ = ["FeaturePoints", "ownership", "coherent_motion"]


class FeaturePoints:
    """The feature points, struct of arrays: row j is point j.

    Attributes
    ----------
    xy : (N, 2) float32 px, in the frame last tracked into
    disp : (N, 2) float64 the last frame's own motion (after undoing the camera's); NaN: no history yet
    owner : (N,) int64 the ``key`` of the vehicle the point belongs to
    ssd : (N,) float64 the last match's E (eq. 3)
    off : (N,) int64 frames in a row the point was off the change mask while its vehicle was on it
    still : (N,) int64 frames in a row the point was off the mask with all its vehicle (stopped)
    """

    def __init__(self) -> None:
        self.xy = np.zeros((0, 2), np.float32)
        self.disp = np.zeros((0, 2))
        self.owner = np.zeros(0, np.int64)
        self.ssd = np.zeros(0)
        self.off = np.zeros(0, np.int64)
        self.still = np.zeros(0, np.int64)

    def __len__(self) -> int:
        return len(self.owner)

    def keep(self, mask: np.ndarray) -> None:
        """Keep only the points where ``mask`` (N,) is true."""
        mask = np.asarray(mask, dtype=bool)
        self.xy, self.disp, self.owner, self.ssd = self.xy[mask], self.disp[mask], self.owner[mask], self.ssd[mask]
        self.off, self.still = self.off[mask], self.still[mask]

    def add(self, xy: np.ndarray, key: int) -> None:
        """Append the new points ``xy`` (M, 2) of vehicle ``key`` (no motion history)."""
        n = len(xy)
        self.xy = np.vstack([self.xy, np.asarray(xy, np.float32).reshape(-1, 2)])
        self.disp = np.vstack([self.disp, np.full((n, 2), np.nan)])
        self.owner = np.concatenate([self.owner, np.full(n, key, np.int64)])
        self.ssd = np.concatenate([self.ssd, np.zeros(n)])
        self.off = np.concatenate([self.off, np.zeros(n, np.int64)])
        self.still = np.concatenate([self.still, np.zeros(n, np.int64)])

    def count(self, keys: np.ndarray) -> np.ndarray:
        """(V,) the number of points of each vehicle ``keys`` (V,)."""
        return (self.owner[None, :] == np.asarray(keys)[:, None]).sum(axis=1)

    def labels_under(self, labels: np.ndarray) -> np.ndarray:
        """(N,) the label image's value under each point (0 off the image)."""
        h, w = labels.shape
        ij = np.round(self.xy).astype(np.int64)
        inside = (ij[:, 0] >= 0) & (ij[:, 0] < w) & (ij[:, 1] >= 0) & (ij[:, 1] < h)
        out = np.zeros(len(self), np.int32)
        out[inside] = labels[ij[inside, 1], ij[inside, 0]]
        return out


def ownership(rows_of_points: np.ndarray, labels_of_points: np.ndarray, n_vehicles: int, n_regions: int,
              min_points: int, own_fraction: float) -> np.ndarray:
    """(V, N) bool: vehicle v owns component c.

    ``rows_of_points`` (P,) the vehicle row of each point, ``labels_of_points`` (P,) the
    component label under it (0: off the mask).  v owns c when
    n(v, c) ≥ max(min_points, ⌈own_fraction · Σ_c n(v, c)⌉).
    """
    counts = np.zeros((n_vehicles, n_regions + 1), np.int64)  # (vehicles × components) point counts
    if len(rows_of_points):
        np.add.at(counts, (rows_of_points, labels_of_points), 1)
    on_mask = counts[:, 1:].sum(axis=1)
    need = np.maximum(min_points, np.ceil(own_fraction * on_mask))
    return counts[:, 1:] >= need[:, None]


def coherent_motion(rows_of_points: np.ndarray, disp: np.ndarray, n_vehicles: int, outlier_px: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each vehicle's motion and its points' coherence.

    ``disp`` (P, 2) the points' displacements (NaN: unknown).  Returns (median (V, 2), NaN for a
    vehicle without a measured point; has (V,) bool; outlier (P,) bool), where a point is an
    outlier when ‖d − median_v‖ > max(outlier_px, ½ ‖median_v‖).
    """
    med = np.full((n_vehicles, 2), np.nan)
    outlier = np.zeros(len(rows_of_points), dtype=bool)
    known = np.isfinite(disp[:, 0])
    if not known.any():
        return med, np.zeros(n_vehicles, dtype=bool), outlier
    order = np.argsort(rows_of_points[known], kind="stable")
    r_sorted = rows_of_points[known][order]
    d_sorted = disp[known][order]
    starts = np.searchsorted(r_sorted, np.arange(n_vehicles), side="left")
    ends = np.searchsorted(r_sorted, np.arange(n_vehicles), side="right")
    for v in np.nonzero(ends > starts)[0].tolist():  # one median per vehicle (few vehicles)
        med[v] = np.median(d_sorted[starts[v]:ends[v]], axis=0)
    has = np.isfinite(med[:, 0])
    m = med[rows_of_points]
    dev = np.linalg.norm(disp - m, axis=1)
    limit = np.maximum(outlier_px, 0.5 * np.linalg.norm(m, axis=1))
    outlier = known & np.isfinite(dev) & (dev > limit)
    return med, has, outlier
