"""Batched projection and self-occlusion of the 16-vertex vehicle model.

For a *population* of N hypotheses (12 shape parameters + ground pose each) at
once: the projected vertices, which of the 26 edges are visible (hidden-line test
against the model's own faces) and which of the 11 faces (the kernels K1..K11 of
Lee 2013 §2.1) are completely visible.  No Python loop over hypotheses.

Conventions: ``shape_params`` (N, 12) in the order of
:data:`synth.vehicle.SHAPE_PARAMETERS` (metres), ``poses`` (N, 3) = ``x_m, y_m,
yaw_rad`` on the road plane, the camera of :class:`synth.camera.Camera`.

Hidden-line test (both edges and faces): a model point P is hidden when the
segment from the camera centre C to P crosses one of the model's faces F
before P — the ray X(s) = C + s (P − C) meets F's plane at
s* = (d_F − n_F·C) / (n_F·(P − C)) with 0 < s* < 1 − ε, and P's image lies
inside F's projected polygon (crossing-number test in undistorted normalised
coordinates, where straight edges stay straight).  A point on F itself has
s* = 1 and is not hidden by F.
"""
from __future__ import annotations

import numpy as np

from synth.camera import Camera
from synth.vehicle import BOTTOM_FACE, EDGES, KERNELS, N_KERNELS, vertices_world_batch

from . import compiled

__all__ = [
    "EDGE_INDEX",
    "FACE_INDEX",
    "EDGE_FACES",
    "as_population",
    "world_vertices",
    "project_models",
    "front_facing",
    "visible_edges",
    "face_visibility",
    "model_visibility",
    "outline_edges",
    "resolve_backend",
]

#: (26, 2) vertex indices of the edges.
EDGE_INDEX = np.array(EDGES, dtype=np.intp)
#: The 11 kernels then the bottom face: every face of the closed surface.
_ALL_FACES: tuple[tuple[int, ...], ...] = tuple(KERNELS) + (BOTTOM_FACE,)
_N_FACES = len(_ALL_FACES)
#: (12, 6) vertex indices of every face, padded by repeating its last vertex
#: (a zero-length polygon edge adds nothing to Newell's sum or to a crossing count).
FACE_INDEX = np.array([list(f) + [f[-1]] * (6 - len(f)) for f in _ALL_FACES], dtype=np.intp)
#: (26, 12) bool: face j holds edge e (both its vertices are consecutive on j).
EDGE_FACES = np.zeros((len(EDGES), _N_FACES), dtype=bool)
for _e, (_a, _b) in enumerate(EDGES):
    for _j, _f in enumerate(_ALL_FACES):
        _pairs = {frozenset((_f[i], _f[(i + 1) % len(_f)])) for i in range(len(_f))}
        EDGE_FACES[_e, _j] = frozenset((_a, _b)) in _pairs

#: (12,) vertices of each face (before the padding).
_FACE_LEN = np.array([len(f) for f in _ALL_FACES], dtype=np.intp)
#: Positions along an edge tested by the hidden-line test (fractions of its length).
EDGE_SAMPLES = np.array([0.2, 0.5, 0.8])
#: Shrink of a face's vertices towards its centroid for the face's own test points.
_FACE_SHRINK = 0.05
#: Tolerance on the ray parameter s* (a point on the face itself has s* = 1).
_EPS_S = 1e-4


def as_population(shape_params: np.ndarray, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``shape_params`` (N, 12) or (12,) and ``poses`` (N, 3) or (3,) as float64 arrays
    of one length N (a single shape is repeated over the poses and vice versa)."""
    P = np.atleast_2d(np.asarray(shape_params, dtype=np.float64))
    X = np.atleast_2d(np.asarray(poses, dtype=np.float64))
    if P.ndim != 2 or P.shape[1] != 12:
        raise ValueError(f"shape_params: expected shape (N, 12), found {np.shape(shape_params)}")
    if X.ndim != 2 or X.shape[1] != 3:
        raise ValueError(f"poses: expected shape (N, 3) of x_m, y_m, yaw_rad, found {np.shape(poses)}")
    if len(P) != len(X):
        if len(P) == 1:
            P = np.repeat(P, len(X), axis=0)
        elif len(X) == 1:
            X = np.repeat(X, len(P), axis=0)
        else:
            raise ValueError(f"shape_params and poses: expected the same N, found {len(P)} and {len(X)}")
    return P, X


def world_vertices(P: np.ndarray, X: np.ndarray) -> np.ndarray:
    """:func:`synth.vehicle.vertices_world_batch` of shapes (N, 12) at poses (N, 3) — the same
    numbers, compiled where numba is (:func:`.compiled.vertices_world`, a tenth of the time)."""
    if not compiled.AVAILABLE:
        return vertices_world_batch(P, X)
    P = np.asarray(P, dtype=np.float64)
    X = np.asarray(X, dtype=np.float64)
    # the yaws' cos and sin by numpy, as vertices_world_batch takes them
    return compiled.vertices_world(P, X, np.cos(X[:, 2]), np.sin(X[:, 2]))


def project_models(camera: Camera, shape_params: np.ndarray, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Project a population of models.

    Returns
    -------
    uv_px : (N, 16, 2) float64 pixels (with the lens distortion, as the frames show it;
        NaN for a vertex behind the camera)
    depth_m : (N, 16) float64 camera z of each vertex (metres)
    """
    P, X = as_population(shape_params, poses)
    xyz_world = world_vertices(P, X)
    return camera.project(xyz_world)


def _face_planes(V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outward normals (N, F, 3) (not normalised) and offsets d (N, F) of every face,
    n·X = d on the face's plane."""
    Pf = V[:, FACE_INDEX]  # (N, F, 6, 3)
    # Newell: n = Σ_i p_i × p_{i+1}
    n = np.cross(Pf, np.roll(Pf, -1, axis=2)).sum(axis=2)
    d = np.einsum("nfk,nfk->nf", n, Pf[:, :, 0])
    return n, d


def _normalised(camera: Camera, xyz_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Undistorted normalised image coordinates (..., 2) and camera depth (...)."""
    Xc = camera.world_to_camera(xyz_world)
    z = Xc[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        xy = Xc[..., :2] / z[..., None]
    return xy, z


def resolve_backend(backend: str) -> str:
    """"auto" → "numba" where numba is installed, else "numpy"; a bad name is an error."""
    if backend not in ("auto", "numpy", "numba"):
        raise ValueError(f"backend: expected 'auto', 'numpy' or 'numba', found {backend!r}")
    if backend == "numba" and not compiled.AVAILABLE:
        raise ValueError("backend 'numba': numba is not installed (pip install numba, requirements.txt)")
    if backend == "auto":
        return "numba" if compiled.AVAILABLE else "numpy"
    return backend


def _hidden(camera: Camera, V: np.ndarray, normals: np.ndarray, offsets: np.ndarray, facing: np.ndarray,
            points: np.ndarray, need: np.ndarray, backend: str = "auto") -> np.ndarray:
    """(N, M) bool: model point ``points[:, m]`` (world, (N, M, 3)) is hidden by one of the
    model's faces (see the module docstring).  Only faces turned to the camera can hide:
    the first face a ray from outside a closed surface meets is one.  Points where
    ``need`` (N, M) is False are not tested (reported not hidden)."""
    C = camera.center_world
    xy_v, _ = _normalised(camera, V)  # (N, 16, 2)
    xy_p, _ = _normalised(camera, points)  # (N, M, 2)
    if resolve_backend(backend) == "numba":
        return compiled.hidden_points(C, xy_v, normals, offsets, facing, FACE_INDEX, points, xy_p, need, _EPS_S)
    poly = xy_v[:, FACE_INDEX]  # (N, F, 6, 2)
    # s* = (d − n·C) / (n·(P − C))
    num = offsets - normals @ C  # (N, F)
    den = np.einsum("nfk,nmk->nmf", normals, points - C)  # (N, M, F)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = num[:, None, :] / den
    between = (s > 0) & (s < 1 - _EPS_S) & facing[:, None, :]
    # crossing number of the ray from p along +x against the polygon's edges a→b
    a = poly[:, None]  # (N, 1, F, 6, 2)
    b = np.roll(poly, -1, axis=2)[:, None]
    px = xy_p[:, :, None, None, 0]
    py = xy_p[:, :, None, None, 1]
    straddle = (a[..., 1] > py) != (b[..., 1] > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        # x of the polygon edge at height py: x_a + (py − y_a)(x_b − x_a)/(y_b − y_a)
        x_cross = a[..., 0] + (py - a[..., 1]) * (b[..., 0] - a[..., 0]) / (b[..., 1] - a[..., 1])
    inside = (np.count_nonzero(straddle & (x_cross > px), axis=-1) % 2) == 1  # (N, M, F)
    return np.any(between & inside, axis=-1) & need


def front_facing(camera: Camera, shape_params: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """(N, 11) bool: kernel K_i faces the camera, n_i·(C − p_i) > 0."""
    P, X = as_population(shape_params, poses)
    V = world_vertices(P, X)
    n, d = _face_planes(V)
    return (n @ camera.center_world - d)[:, :N_KERNELS] > 0


def outline_edges(camera: Camera, shape_params: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """(N, 26) bool: the edges of the model's outline seen from the camera — those between a face
    turned to the camera and one turned away, n_j·(C − p_j) > 0 for exactly one of their two faces."""
    P, X = as_population(shape_params, poses)
    n, d = _face_planes(world_vertices(P, X))
    facing = (n @ camera.center_world - d) > 0  # (N, 12)
    return (facing[:, None, :] & EDGE_FACES[None]).sum(axis=-1) == 1


def model_visibility(camera: Camera, shape_params: np.ndarray, poses: np.ndarray,
                     backend: str = "auto", vertices: np.ndarray | None = None,
                     camera_xyz: np.ndarray | None = None, faces: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Edge and face visibility of a population in one pass.

    Returns
    -------
    edges : (N, 26) bool — edge e is visible: it bounds a face turned to the camera and
        most of its test points (:data:`EDGE_SAMPLES`) are not hidden by the model's faces
    faces : (N, 11) bool — kernel K_i is completely visible: turned to the camera and
        none of its test points (its vertices pulled 5 % towards its centroid, its
        centroid) hidden by another face of the model

    ``backend``: "numba" (:mod:`.compiled`), "numpy", or "auto" (numba where
    installed).  A hypothesis with a vertex behind the camera has nothing visible.
    Neither test looks at the image borders (the caller clips to the image where it
    matters).  ``vertices`` (N, 16, 3) and ``camera_xyz`` (their camera coordinates) where
    the caller has them already.  ``faces`` false: the caller needs the edges only (the FES): the
    compiled test skips the faces and returns them all false.

    With numba the whole test is one compiled pass (:func:`.compiled.model_visibility`) that
    gives the numpy-prepared test's booleans bit for bit: a candidate whose comparisons it
    cannot decide within its error bounds (a face seen edge-on, a point on a face's outline) is
    recomputed that way (:func:`_reference_visibility`).
    """
    P, X = as_population(shape_params, poses)
    V = world_vertices(P, X) if vertices is None else vertices  # (N, 16, 3)
    if resolve_backend(backend) != "numba":
        return _reference_visibility(camera, V, backend)
    Xc = camera.world_to_camera(V) if camera_xyz is None else camera_xyz
    z = Xc[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        xy = Xc[..., :2] / z[..., None]  # as _normalised
    edges, face_vis, undecided = compiled.model_visibility(
        V, xy, z, camera.center_world, camera.R, camera.t, FACE_INDEX, _FACE_LEN, N_KERNELS, EDGE_INDEX, EDGE_FACES,
        EDGE_SAMPLES, _FACE_SHRINK, _EPS_S, bool(faces))
    if undecided.any():
        e, f = _reference_visibility(camera, V[undecided], backend)
        edges[undecided] = e
        if faces:
            face_vis[undecided] = f
    return edges, face_vis


def _reference_visibility(camera: Camera, V: np.ndarray, backend: str) -> tuple[np.ndarray, np.ndarray]:
    """:func:`model_visibility` of the vertices ``V`` (N, 16, 3): planes and test points in
    numpy, the hidden-point test in ``backend``."""
    n, d = _face_planes(V)
    C = camera.center_world
    # front-facing: n_j·(C − p_j) > 0
    facing = (n @ C - d) > 0  # (N, 12)
    in_front = np.all(camera.world_to_camera(V)[..., 2] > 1e-6, axis=1)  # (N,)
    # edge test points: p = (1 − t) v_a + t v_b
    t = EDGE_SAMPLES[None, None, :, None]
    Pe = (1 - t) * V[:, EDGE_INDEX[:, 0], None] + t * V[:, EDGE_INDEX[:, 1], None]  # (N, 26, S, 3)
    # face test points: centroid c and c + (1 − shrink)(v − c) for each vertex
    Pf = V[:, FACE_INDEX[:N_KERNELS]]  # (N, 11, 6, 3)
    centroid = np.stack([V[:, list(f)].mean(axis=1) for f in KERNELS], axis=1)  # (N, 11, 3)
    Pf = centroid[:, :, None] + (1 - _FACE_SHRINK) * (Pf - centroid[:, :, None])
    Pf = np.concatenate([Pf, centroid[:, :, None]], axis=2)  # (N, 11, 7, 3)
    N = len(V)
    S = len(EDGE_SAMPLES)
    bounds_facing = (facing[:, None, :] & EDGE_FACES[None]).any(axis=-1)  # (N, 26)
    pts = np.concatenate([Pe.reshape(N, -1, 3), Pf.reshape(N, -1, 3)], axis=1)
    # only the points of edges and faces turned to the camera are tested
    need = np.concatenate([np.repeat(bounds_facing, S, axis=1), np.repeat(facing[:, :N_KERNELS], 7, axis=1)], axis=1)
    hidden = _hidden(camera, V, n, d, facing, pts, need, backend)
    hidden_e = hidden[:, : len(EDGES) * S].reshape(N, len(EDGES), S)
    hidden_f = hidden[:, len(EDGES) * S:].reshape(N, N_KERNELS, 7)
    edges = bounds_facing & (np.count_nonzero(~hidden_e, axis=-1) * 2 > S) & in_front[:, None]
    faces = facing[:, :N_KERNELS] & ~hidden_f.any(axis=-1) & in_front[:, None]
    return edges, faces


def visible_edges(camera: Camera, shape_params: np.ndarray, poses: np.ndarray, backend: str = "auto") -> np.ndarray:
    """(N, 26) bool: the visible edges of each hypothesis (:func:`model_visibility`)."""
    return model_visibility(camera, shape_params, poses, backend)[0]


def face_visibility(camera: Camera, shape_params: np.ndarray, poses: np.ndarray, backend: str = "auto") -> np.ndarray:
    """(N, 11) bool: kernel K_i completely visible — front-facing and not hidden by the
    model's own faces (:func:`model_visibility`)."""
    return model_visibility(camera, shape_params, poses, backend)[1]


