"""Exact segment–triangle occlusion tests (Möller–Trumbore), vectorised."""
from __future__ import annotations

import numpy as np

__all__ = ["segments_blocked"]


def segments_blocked(origin: np.ndarray, targets: np.ndarray, triangles: np.ndarray,
                     end_tolerance_m: float = 1e-4) -> np.ndarray:
    """Which segments ``origin → target`` pass through a triangle before their end.

    Parameters
    ----------
    origin : (3,) segment start (the camera centre), metres
    targets : (N, 3) segment ends, metres
    triangles : (M, 3, 3) triangle corners, metres
    end_tolerance_m : hits within this distance of the target do not count (the
        target's own faces meet the segment exactly at its end)

    Returns
    -------
    (N,) bool, True where some triangle is hit at 0 < s < 1 − tol/‖target − origin‖.
    """
    targets = np.asarray(targets, dtype=np.float64)
    n = targets.shape[0]
    if n == 0 or len(triangles) == 0:
        return np.zeros(n, dtype=bool)
    tri = np.asarray(triangles, dtype=np.float64)
    # Segment p(s) = O + s D, D = target − O, s ∈ [0, 1]
    D = targets - origin  # (N, 3)
    length = np.linalg.norm(D, axis=1)
    s_max = 1.0 - end_tolerance_m / np.maximum(length, 1e-12)
    A = tri[:, 0]
    E1 = tri[:, 1] - A  # (M, 3)
    E2 = tri[:, 2] - A
    # P = D × E2;  det = E1 · P
    P = np.cross(D[:, None, :], E2[None, :, :])  # (N, M, 3)
    det = np.einsum("mk,nmk->nm", E1, P)
    ok = np.abs(det) > 1e-14
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    # T = O − A;  u = (T · P) / det
    T = origin[None, :] - A  # (M, 3)
    u = np.einsum("mk,nmk->nm", T, P) * inv
    # Q = T × E1;  v = (D · Q) / det;  s = (E2 · Q) / det
    Q = np.cross(T, E1)  # (M, 3)
    v = (D @ Q.T) * inv
    s = (E2 * Q).sum(axis=1)[None, :] * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (s > 1e-9) & (s < s_max[:, None])
    return hit.any(axis=1)
