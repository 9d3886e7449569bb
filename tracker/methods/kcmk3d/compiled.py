"""Compiled (numba) kernels of the fitting side, where numpy is not enough.

Each kernel has a numpy twin in :mod:`.geometry` or :mod:`.fes` computing the same
thing; the twins are tested against each other (tests/tracker/kcmk3d).  ``AVAILABLE``
is False when numba is not installed — then callers use the numpy twins.  The
kernels are compiled on first use (a few seconds, cached on disk afterwards).

Measured (docs/kcmk3d.md, "Speed"): the hidden-line test of a population and the FES
lookups, numpy against numba.
"""
from __future__ import annotations

import numpy as np

try:  # numba is optional: the numpy twins compute the same
    import numba

    AVAILABLE = True
except ImportError:  # pragma: no cover - exercised where numba is absent
    numba = None
    AVAILABLE = False

__all__ = ["AVAILABLE", "hidden_points", "fes_edges"]


def _jit(fn):
    return numba.njit(cache=True, nogil=True, fastmath=False)(fn) if AVAILABLE else None


def _hidden_points(C, xy_v, normals, offsets, facing, face_index, points, xy_p, need, eps_s):  # pragma: no cover - compiled
    N, M = points.shape[0], points.shape[1]
    F, K = face_index.shape[0], face_index.shape[1]
    out = np.zeros((N, M), dtype=np.bool_)
    for n in range(N):
        for m in range(M):
            if not need[n, m]:
                continue
            px, py = xy_p[n, m, 0], xy_p[n, m, 1]
            if not (np.isfinite(px) and np.isfinite(py)):
                continue
            dx = points[n, m, 0] - C[0]
            dy = points[n, m, 1] - C[1]
            dz = points[n, m, 2] - C[2]
            for f in range(F):
                # the first face a ray from outside meets faces the camera
                if not facing[n, f]:
                    continue
                # s* = (d − n·C) / (n·(P − C))
                den = normals[n, f, 0] * dx + normals[n, f, 1] * dy + normals[n, f, 2] * dz
                if den == 0.0:
                    continue
                s = (offsets[n, f] - (normals[n, f, 0] * C[0] + normals[n, f, 1] * C[1]
                                      + normals[n, f, 2] * C[2])) / den
                if not (s > 0.0 and s < 1.0 - eps_s):
                    continue
                # crossing number of the ray from p along +x
                inside = False
                for k in range(K):
                    i0 = face_index[f, k]
                    i1 = face_index[f, (k + 1) % K]
                    ax, ay = xy_v[n, i0, 0], xy_v[n, i0, 1]
                    bx, by = xy_v[n, i1, 0], xy_v[n, i1, 1]
                    if (ay > py) != (by > py):
                        xc = ax + (py - ay) * (bx - ax) / (by - ay)
                        if xc > px:
                            inside = not inside
                if inside:
                    out[n, m] = True
                    break
    return out


def _to_pixel(x, y, K, dist, distort):  # pragma: no cover - compiled
    if distort:
        k1, k2, p1, p2, k3 = dist[0], dist[1], dist[2], dist[3], dist[4]
        r2 = x * x + y * y
        radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        x, y = xd, yd
    return K[0, 0] * x + K[0, 1] * y + K[0, 2], K[1, 1] * y + K[1, 2]


def _bilinear(channels, x, y, c):  # pragma: no cover - compiled
    H, W = channels.shape[0], channels.shape[1]
    x0 = min(int(x), W - 2)
    y0 = min(int(y), H - 2)
    fx, fy = x - x0, y - y0
    return ((1 - fx) * (1 - fy) * channels[y0, x0, c] + fx * (1 - fy) * channels[y0, x0 + 1, c]
            + (1 - fx) * fy * channels[y0 + 1, x0, c] + fx * fy * channels[y0 + 1, x0 + 1, c])


def _fes_edges(channels, ox, oy, xy, edge_index, visible, K, dist, distort, rect_len, max_rects, floor, ref):  # noqa  # pragma: no cover
    """The whole FES of :func:`tracker.methods.kcmk3d.fes.fes_scores` past the hidden-line
    test: rectangles along each visible edge, channel lookups, Σ log.  ``xy`` (N, 16, 2)
    undistorted normalised vertex coordinates; ``channels`` start at pixel (ox, oy)
    (a crop).  Returns the scores and the rectangles
    inside the image, (N,) each."""
    H, W, n_or = channels.shape
    N, E = visible.shape
    score = np.zeros(N)
    count = np.zeros(N)
    for n in range(N):
        acc = 0.0
        cnt = 0.0
        for e in range(E):
            if not visible[n, e]:
                continue
            ax, ay = xy[n, edge_index[e, 0], 0], xy[n, edge_index[e, 0], 1]
            bx, by = xy[n, edge_index[e, 1], 0], xy[n, edge_index[e, 1], 1]
            ua, va = _to_pixel(ax, ay, K, dist, distort)
            ub, vb = _to_pixel(bx, by, K, dist, distort)
            du, dv = ub - ua, vb - va
            length = np.sqrt(du * du + dv * dv)
            if not np.isfinite(length):
                continue
            n_rect = max(1.0, np.floor(length / rect_len))
            m = min(n_rect, max_rects)
            w = n_rect / m
            # channel nearest the normal angle φ = atan2(dv, du) + π/2
            c = int(np.rint((np.arctan2(dv, du) + np.pi / 2) * n_or / np.pi)) % n_or
            for j in range(int(m)):
                t = (j + 0.5) / m
                u, v = _to_pixel(ax + t * (bx - ax), ay + t * (by - ay), K, dist, distort)
                u -= ox
                v -= oy
                if not (u >= 0.0 and v >= 0.0 and u <= W - 1.0 and v <= H - 1.0):
                    continue
                acc += w * np.log((_bilinear(channels, u, v, c) + floor) / ref)
                cnt += w
        score[n] = acc
        count[n] = cnt
    return score, count


hidden_points = _jit(_hidden_points)
if AVAILABLE:
    _to_pixel = _jit(_to_pixel)
    _bilinear = _jit(_bilinear)
fes_edges = _jit(_fes_edges)
