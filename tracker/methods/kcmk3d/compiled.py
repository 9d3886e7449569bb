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

__all__ = ["AVAILABLE", "hidden_points", "edge_samples_score"]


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


def _edge_samples_score(channels, u, v, k, valid, floor, ref):  # pragma: no cover - compiled
    """Σ over samples of log((g + floor) / ref), g the bilinear lookup of channel k at (u, v);
    samples outside the image or not valid add nothing.  Returns (N,) scores and counts."""
    H, W, _ = channels.shape
    N, S = u.shape[0], u.shape[1]
    score = np.zeros(N)
    count = np.zeros(N)
    for n in range(N):
        acc = 0.0
        cnt = 0.0
        for s in range(S):
            w = valid[n, s]
            if w == 0.0:
                continue
            x, y = u[n, s], v[n, s]
            if not (x >= 0.0 and y >= 0.0 and x <= W - 1.0 and y <= H - 1.0):
                continue
            x0 = min(int(x), W - 2)
            y0 = min(int(y), H - 2)
            fx, fy = x - x0, y - y0
            c = k[n, s]
            # bilinear: g = Σ (1−fx|fx)(1−fy|fy) I
            g = ((1 - fx) * (1 - fy) * channels[y0, x0, c] + fx * (1 - fy) * channels[y0, x0 + 1, c]
                 + (1 - fx) * fy * channels[y0 + 1, x0, c] + fx * fy * channels[y0 + 1, x0 + 1, c])
            acc += w * np.log((g + floor) / ref)
            cnt += w
        score[n] = acc
        count[n] = cnt
    return score, count


hidden_points = _jit(_hidden_points)
edge_samples_score = _jit(_edge_samples_score)
