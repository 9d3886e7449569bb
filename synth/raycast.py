"""Exact segment–triangle occlusion tests (Möller–Trumbore), vectorised."""
from __future__ import annotations

import numpy as np

__all__ = ["segments_blocked", "segment_pair_hits"]


def segments_blocked(origin: np.ndarray, targets: np.ndarray, triangles: np.ndarray,
                     end_tolerance_m: float = 1e-4, targets_uv: np.ndarray | None = None,
                     triangle_boxes_uv: np.ndarray | None = None, pad_px: float = 2.0) -> np.ndarray:
    """Which segments ``origin → target`` pass through a triangle before their end.

    Parameters
    ----------
    origin : (3,) segment start (the camera centre), metres
    targets : (N, 3) segment ends, metres
    triangles : (M, 3, 3) triangle corners, metres
    end_tolerance_m : hits within this distance of the target do not count (the
        target's own faces meet the segment exactly at its end)
    targets_uv, triangle_boxes_uv : optional (N, 2) image points of the targets and
        (M, 4) image boxes ``[u0, v0, u1, v1]`` of the triangles (infinite for a
        triangle reaching behind the camera).  A segment from the camera centre
        projects to its end's image point, so only triangles whose box holds that
        point (± ``pad_px``) can block it: the exact test runs on those pairs only.

    Returns
    -------
    (N,) bool, True where some triangle is hit at 0 < s < 1 − tol/‖target − origin‖.
    """
    targets = np.asarray(targets, dtype=np.float64)
    n = targets.shape[0]
    blocked = np.zeros(n, dtype=bool)
    if n == 0 or len(triangles) == 0:
        return blocked
    tri = np.asarray(triangles, dtype=np.float64)
    if targets_uv is not None and triangle_boxes_uv is not None:
        u, v = targets_uv[:, 0:1], targets_uv[:, 1:2]
        b = triangle_boxes_uv
        cand = (u >= b[:, 0] - pad_px) & (u <= b[:, 2] + pad_px) & (v >= b[:, 1] - pad_px) & (v <= b[:, 3] + pad_px)
        ti, mi = np.nonzero(cand)
    else:
        ti, mi = np.divmod(np.arange(n * len(tri)), len(tri))
    if ti.size == 0:
        return blocked
    hit = segment_pair_hits(origin, targets[ti], tri[mi], end_tolerance_m)
    np.logical_or.at(blocked, ti[hit], True)
    return blocked


def segment_pair_hits(origin: np.ndarray, ends: np.ndarray, triangles: np.ndarray,
                      end_tolerance_m: float = 1e-4) -> np.ndarray:
    """Möller–Trumbore on pairs: does segment ``origin → ends[k]`` cross ``triangles[k]``
    before its end?  ``ends`` (K, 3), ``triangles`` (K, 3, 3) → (K,) bool."""
    # Segment p(s) = O + s D, D = end − O, s ∈ [0, 1]
    D = ends - origin
    length = np.linalg.norm(D, axis=1)
    s_max = 1.0 - end_tolerance_m / np.maximum(length, 1e-12)
    A = triangles[:, 0]
    E1 = triangles[:, 1] - A
    E2 = triangles[:, 2] - A
    # P = D × E2;  det = E1 · P
    P = np.cross(D, E2)
    det = np.einsum("kj,kj->k", E1, P)
    ok = np.abs(det) > 1e-14
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    # T = O − A;  u = (T · P) / det
    T = origin - A
    u = np.einsum("kj,kj->k", T, P) * inv
    # Q = T × E1;  v = (D · Q) / det;  s = (E2 · Q) / det
    Q = np.cross(T, E1)
    v = np.einsum("kj,kj->k", D, Q) * inv
    s = np.einsum("kj,kj->k", E2, Q) * inv
    return ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (s > 1e-9) & (s < s_max)
