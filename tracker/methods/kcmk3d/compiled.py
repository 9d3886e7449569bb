"""Compiled (numba) kernels of the fitting side, where numpy is not enough.

Each kernel has a numpy twin in :mod:`.geometry`, :mod:`.fes` or :mod:`.kernels` computing the
same thing; the twins are tested against each other (tests/tracker/kcmk3d).  ``AVAILABLE``
is False when numba is not installed — then callers use the numpy twins.  The
kernels are compiled on first use (a few seconds, cached on disk afterwards).

Bit for bit the same as their twins (docs/performance.md, "kcmk3d"): :func:`vertices_world`,
:func:`hsv_bins` and :func:`gradient_channels` repeat the twins' arithmetic operation for
operation (no fused multiply-add: ``fastmath`` off); :func:`model_visibility` cannot (its twin's
projections go through BLAS), so it decides each comparison only beyond a bound on the two
computations' difference and flags the rest for the twin (see there).

Measured (docs/kcmk3d.md, "Speed"): the hidden-line test of a population and the FES
lookups, numpy against numba.
"""
from __future__ import annotations

import math

import numpy as np

try:  # numba is optional: the numpy twins compute the same
    import numba

    AVAILABLE = True
except ImportError:  # pragma: no cover - exercised where numba is absent
    numba = None
    AVAILABLE = False

__all__ = ["AVAILABLE", "hidden_points", "fes_edges", "gradient_channels", "model_visibility", "vertices_world", "hsv_bins"]


def _jit(fn, inline: str = "never"):
    return numba.njit(cache=True, nogil=True, fastmath=False, inline=inline)(fn) if AVAILABLE else None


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


def _vertices_world(P, X, c, s):  # pragma: no cover - compiled
    """:func:`synth.vehicle.vertices_world_batch` of shapes P (N, 12) at poses X (N, 3), the same
    arithmetic (c, s: numpy's cos and sin of the yaws): (N, 16, 3) world vertices."""
    N = P.shape[0]
    out = np.empty((N, 16, 3))
    xv = np.empty(16)
    yv = np.empty(16)
    zv = np.empty(16)
    for n in range(N):
        L, W1, W2, Ta, H1, H2, H3, H4, X1, X2, X3, X4 = (P[n, 0], P[n, 1], P[n, 2], P[n, 3], P[n, 4], P[n, 5],
                                                       P[n, 6], P[n, 7], P[n, 8], P[n, 9], P[n, 10], P[n, 11])
        hl, hw, hr = L / 2, W1 / 2, W2 / 2
        zb, zr, zf, zbelt, zroof = Ta, Ta + H1, Ta + H2, Ta + H3, Ta + H4
        xv[0], xv[1], xv[2], xv[3], xv[4], xv[5], xv[6], xv[7] = hl, -hl, -hl, hl, hl, -hl, -hl, hl
        xv[8], xv[9], xv[10], xv[11], xv[12], xv[13], xv[14], xv[15] = X1, X2, X2, X1, X3, X4, X4, X3
        yv[0], yv[1], yv[2], yv[3], yv[4], yv[5], yv[6], yv[7] = hw, hw, -hw, -hw, hw, hw, -hw, -hw
        yv[8], yv[9], yv[10], yv[11], yv[12], yv[13], yv[14], yv[15] = hw, hw, -hw, -hw, hr, hr, -hr, -hr
        zv[0], zv[1], zv[2], zv[3], zv[4], zv[5], zv[6], zv[7] = zb, zb, zb, zb, zf, zr, zr, zf
        zv[8], zv[9], zv[10], zv[11], zv[12], zv[13], zv[14], zv[15] = zbelt, zbelt, zbelt, zbelt, zroof, zroof, \
            zroof, zroof
        for i in range(16):
            # x_w = Rz(yaw) x_v + (x, y, 0)
            out[n, i, 0] = c[n] * xv[i] - s[n] * yv[i] + X[n, 0]
            out[n, i, 1] = s[n] * xv[i] + c[n] * yv[i] + X[n, 1]
            out[n, i, 2] = zv[i]
    return out


def _hsv_bins(hsv, bins):  # pragma: no cover - compiled
    """:func:`tracker.methods.kcmk3d.kernels.hsv_bin_image` past the colour conversion: (H, W)
    int32 joint bins of an 8-bit HSV image, the same integer arithmetic."""
    H, W = hsv.shape[0], hsv.shape[1]
    out = np.empty((H, W), dtype=np.int32)
    for i in range(H):
        for j in range(W):
            h = min(np.int32(hsv[i, j, 0]) * bins // 180, bins - 1)
            s = np.int32(hsv[i, j, 1]) * bins // 256
            v = np.int32(hsv[i, j, 2]) * bins // 256
            out[i, j] = (h * bins + s) * bins + v
    return out


def _gradient_channels(sx, sy, tau, cos_k, sin_k):  # pragma: no cover - compiled
    """The per-pixel part of :func:`tracker.methods.kcmk3d.fes.frame_features` before the blur,
    the same arithmetic as its numpy twin (float32 gradients, float64 channels): ``sx``, ``sy``
    (C, H, W) float32 Sobel responses per colour channel; returns (H, W, K) float64
    |∇I · n_k| · [|∇I| > τ] of the colour channel with the largest |∇I| (the first on ties)."""
    C, H, W = sx.shape
    K = cos_k.shape[0]
    eight = np.float32(8.0)
    tau32 = np.float32(tau)
    out = np.empty((H, W, K), dtype=np.float64)
    for i in range(H):
        for j in range(W):
            gx = sx[0, i, j] / eight
            gy = sy[0, i, j] / eight
            best = gx * gx + gy * gy
            for c in range(1, C):
                x = sx[c, i, j] / eight
                y = sy[c, i, j] / eight
                m = x * x + y * y
                if m > best:
                    best, gx, gy = m, x, y
            strong = 1.0 if math.hypot(gx, gy) > tau32 else 0.0
            x64, y64 = np.float64(gx), np.float64(gy)
            for k in range(K):
                out[i, j, k] = abs(x64 * cos_k[k] + y64 * sin_k[k]) * strong
    return out

# -- the self-occlusion test of a population, certified against its numpy-prepared twin ----------
#
# :func:`model_visibility` gives the booleans of :func:`tracker.methods.kcmk3d.geometry.model_visibility`
# (numpy-prepared planes and points, then :func:`hidden_points`) from the vertices alone.  Its
# arithmetic is not the same (no BLAS, another summation order), so every comparison it makes
# carries a bound on how far the two computations of the compared numbers can be apart (a few
# hundred ulps of the numbers that went into them, _REL); a comparison closer than that bound is
# *undecided*, and a candidate with an undecided comparison that matters is flagged: the caller
# recomputes it the reference way.  A decided comparison is the reference's, so the results are
# the same, bit for bit.
_REL = 1e-12


def _face_planes_one(V, n, face_index, normals, offsets, scale):  # pragma: no cover - compiled
    """Newell normals (F, 3), offsets d = n·p₀ (F,) and the size of the numbers behind each
    normal (F,), Σ |p_i|₁ |p_i+1|₁ + |n|₁, of candidate n."""
    F, Kf = face_index.shape
    for f in range(F):
        nx = 0.0
        ny = 0.0
        nz = 0.0
        m = 0.0
        for k in range(Kf):
            a = face_index[f, k]
            b = face_index[f, (k + 1) % Kf]
            ax, ay, az = V[n, a, 0], V[n, a, 1], V[n, a, 2]
            bx, by, bz = V[n, b, 0], V[n, b, 1], V[n, b, 2]
            # n = Σ_i p_i × p_i+1
            nx += ay * bz - az * by
            ny += az * bx - ax * bz
            nz += ax * by - ay * bx
            m += (abs(ax) + abs(ay) + abs(az)) * (abs(bx) + abs(by) + abs(bz))
        p0 = face_index[f, 0]
        normals[f, 0], normals[f, 1], normals[f, 2] = nx, ny, nz
        offsets[f] = nx * V[n, p0, 0] + ny * V[n, p0, 1] + nz * V[n, p0, 2]
        scale[f] = m + abs(nx) + abs(ny) + abs(nz)


def _outside_box(box, f, px, py, e_p):  # pragma: no cover - compiled
    """The point (± e_p) is outside face f's image box, by more than the crossing test's rounding."""
    x0, x1, y0, y1 = box[f, 0], box[f, 1], box[f, 2], box[f, 3]
    mx = 1e-13 * (abs(x0) + abs(x1))
    return py - e_p >= y1 or py + e_p < y0 or px - e_p > x1 + mx or px + e_p < x0 - mx


def _point_hidden(P, px, py, e_p, C, Cn, normals, offsets, scale, tol_f, facing, xy_v, n, face_index, box,
                  eps_s):  # pragma: no cover - compiled
    """0 the point P (world; image (px, py) ± e_p) is not hidden by a face of the model, 1 it
    is, 2 undecided (see above)."""
    F, Kf = face_index.shape
    undecided = False
    dx, dy, dz = P[0] - C[0], P[1] - C[1], P[2] - C[2]
    reach = abs(dx) + abs(dy) + abs(dz) + abs(P[0]) + abs(P[1]) + abs(P[2])
    for f in range(F):
        if not facing[f]:
            continue
        if _outside_box(box, f, px, py, e_p):
            continue  # outside the face's image box: no crossing (decided with the margin)
        # s* = (d − n·C) / (n·(P − C)), 0 < s* < 1 − ε
        den = normals[f, 0] * dx + normals[f, 1] * dy + normals[f, 2] * dz
        num = offsets[f] - Cn[f]
        s = num / den
        t_den = _REL * scale[f] * reach
        if s <= 0.0 and abs(den) > t_den:
            continue
        if abs(den) <= t_den:
            undecided = True
            continue
        r = abs(s) * (tol_f[f] / abs(num) + t_den / abs(den) + 1e-15)
        if s - r >= 1.0 - eps_s:
            continue
        between_sure = s + r < 1.0 - eps_s
        # crossing number of the ray from p along +x
        inside = False
        open_ = False
        for k in range(Kf):
            i0 = face_index[f, k]
            i1 = face_index[f, (k + 1) % Kf]
            ax, ay = xy_v[n, i0, 0], xy_v[n, i0, 1]
            bx, by = xy_v[n, i1, 0], xy_v[n, i1, 1]
            if ay == by:
                continue  # (a_y > p_y) = (b_y > p_y): no straddle, decided
            if abs(ay - py) <= e_p or abs(by - py) <= e_p:
                open_ = True
                continue
            if (ay > py) != (by > py):
                xc = ax + (py - ay) * (bx - ax) / (by - ay)
                t_x = 2.0 * (3.0 * e_p + 4.0 * e_p * abs(bx - ax) / abs(by - ay)) + 1e-13 * (
                    abs(ax) + abs(bx) + abs(px))
                if abs(xc - px) <= t_x:
                    open_ = True
                elif xc > px:
                    inside = not inside
        if open_:
            undecided = True
        elif inside:
            if between_sure:
                return 1
            undecided = True
    return 2 if undecided else 0


def _model_visibility(V, xy_v, z_v, C, R, t, face_index, face_len, n_kernels, edge_index, edge_faces,
                      samples, shrink, eps_s, with_faces):  # pragma: no cover - compiled
    """Edges (N, E), faces (N, n_kernels) of :func:`.geometry.model_visibility` and (N,) bool
    undecided; ``V`` (N, 16, 3) world vertices, ``xy_v`` (N, 16, 2), ``z_v`` (N, 16) their
    normalised image coordinates and depths as numpy computes them.  ``with_faces`` false: the
    faces are not tested (all false; the edges alone, as the FES needs them)."""
    N = V.shape[0]
    F, Kf = face_index.shape
    E = edge_index.shape[0]
    S = samples.shape[0]
    edges = np.zeros((N, E), dtype=np.bool_)
    faces = np.zeros((N, n_kernels), dtype=np.bool_)
    undecided = np.zeros(N, dtype=np.bool_)
    normals = np.empty((F, 3))
    offsets = np.empty(F)
    scale = np.empty(F)
    Cn = np.empty(F)
    tol_f = np.empty(F)
    facing = np.empty(F, dtype=np.bool_)
    box = np.empty((F, 4))
    P = np.empty(3)
    t1 = abs(t[0]) + abs(t[1]) + abs(t[2])
    c1 = abs(C[0]) + abs(C[1]) + abs(C[2])
    for n in range(N):
        ok = True
        for i in range(V.shape[1]):
            if not z_v[n, i] > 1e-6:
                ok = False
        if not ok:
            continue  # a vertex behind the camera: nothing visible
        _face_planes_one(V, n, face_index, normals, offsets, scale)
        for f in range(F):
            # front-facing: n·C − d > 0, decided beyond its bound
            Cn[f] = normals[f, 0] * C[0] + normals[f, 1] * C[1] + normals[f, 2] * C[2]
            p0 = face_index[f, 0]
            tol_f[f] = _REL * scale[f] * (c1 + abs(V[n, p0, 0]) + abs(V[n, p0, 1]) + abs(V[n, p0, 2]))
            g = Cn[f] - offsets[f]
            if abs(g) <= tol_f[f]:
                undecided[n] = True
            facing[f] = g > 0.0
            x0, x1, y0, y1 = np.inf, -np.inf, np.inf, -np.inf
            for k in range(Kf):
                u, v = xy_v[n, face_index[f, k], 0], xy_v[n, face_index[f, k], 1]
                x0, x1, y0, y1 = min(x0, u), max(x1, u), min(y0, v), max(y1, v)
            box[f, 0], box[f, 1], box[f, 2], box[f, 3] = x0, x1, y0, y1
        if undecided[n]:
            continue
        for e in range(E):
            bounds = False
            for f in range(F):
                if edge_faces[e, f] and facing[f]:
                    bounds = True
            if not bounds:
                continue
            a, b = edge_index[e, 0], edge_index[e, 1]
            seen, hidden, unsure = 0, 0, 0
            for j in range(S):  # until the majority is decided
                w = samples[j]
                for c in range(3):  # p = (1 − t) v_a + t v_b
                    P[c] = (1 - w) * V[n, a, c] + w * V[n, b, c]
                h = _project_hidden(P, R, t, t1, C, Cn, normals, offsets, scale, tol_f, facing, xy_v, n,
                                    face_index, box, eps_s)
                seen += h == 0
                hidden += h == 1
                unsure += h == 2
                if seen * 2 > S or hidden * 2 >= S:
                    break
            edges[n, e] = seen * 2 > S
            if not (seen * 2 > S or hidden * 2 >= S) and unsure:
                undecided[n] = True
        for f in range(n_kernels):
            if not with_faces or not facing[f]:
                continue
            faces[n, f] = _face_seen(V, n, f, face_index, face_len, shrink, P, R, t, t1, C, Cn, normals, offsets,
                                     scale, tol_f, facing, xy_v, box, eps_s, undecided)
    return edges, faces, undecided


def _project_hidden(P, R, t, t1, C, Cn, normals, offsets, scale, tol_f, facing, xy_v, n, face_index, box,
                    eps_s):  # pragma: no cover - compiled
    """:func:`_point_hidden` of world point P, projected here (x = R P + t) with its bound."""
    X = R[0, 0] * P[0] + R[0, 1] * P[1] + R[0, 2] * P[2] + t[0]
    Y = R[1, 0] * P[0] + R[1, 1] * P[1] + R[1, 2] * P[2] + t[1]
    Z = R[2, 0] * P[0] + R[2, 1] * P[1] + R[2, 2] * P[2] + t[2]
    px, py = X / Z, Y / Z
    e_p = _REL * (abs(P[0]) + abs(P[1]) + abs(P[2]) + t1) * (1.0 + abs(px) + abs(py)) / Z
    return _point_hidden(P, px, py, e_p, C, Cn, normals, offsets, scale, tol_f, facing, xy_v, n, face_index, box,
                         eps_s)


def _face_seen(V, n, f, face_index, face_len, shrink, P, R, t, t1, C, Cn, normals, offsets, scale, tol_f, facing,
               xy_v, box, eps_s, undecided):  # pragma: no cover - compiled
    """Face f of candidate n completely visible: none of its 7 test points (the centroid, the
    padded vertices pulled ``shrink`` towards it) hidden; flags ``undecided[n]``."""
    Kf = face_index.shape[1]
    cen = np.zeros(3)
    for k in range(face_len[f]):
        for c in range(3):
            cen[c] += V[n, face_index[f, k], c]
    for c in range(3):
        cen[c] /= face_len[f]
    unsure = False
    for k in range(Kf + 1):
        for c in range(3):  # c + (1 − shrink)(v − c); the centroid itself last
            P[c] = cen[c] + (1 - shrink) * (V[n, face_index[f, k], c] - cen[c]) if k < Kf else cen[c]
        h = _project_hidden(P, R, t, t1, C, Cn, normals, offsets, scale, tol_f, facing, xy_v, n, face_index, box,
                            eps_s)
        if h == 1:
            return False  # one hidden point decides it
        unsure |= h == 2
    if unsure:
        undecided[n] = True
    return True


hidden_points = _jit(_hidden_points)
if AVAILABLE:
    _to_pixel = _jit(_to_pixel)
    _bilinear = _jit(_bilinear)
fes_edges = _jit(_fes_edges)
gradient_channels = _jit(_gradient_channels)
if AVAILABLE:
    _face_planes_one = _jit(_face_planes_one)
    _outside_box = _jit(_outside_box, "always")
    _point_hidden = _jit(_point_hidden, "always")
    _project_hidden = _jit(_project_hidden, "always")
    _face_seen = _jit(_face_seen)
model_visibility = _jit(_model_visibility)
vertices_world = _jit(_vertices_world)
hsv_bins = _jit(_hsv_bins)
