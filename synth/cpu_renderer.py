"""A CPU stand-in for the GL backend: the :class:`~synth.renderer.Renderer` protocol in numpy.

:class:`CpuRenderer` rasterises the same parts (:class:`synth.assets.Part`) with a
z-buffer, one triangle at a time (vectorised over its pixels), at OpenCV pixel
centres under the pinhole camera: the vehicle ids, part codes and depth follow the
same conventions as the GL backend's (an id image agrees with it except along
edges), the colour is flat-shaded (ambient + Lambert sun, no gamma, textures as
their mean colour).  No OpenGL, no antialiasing; slow (a Python loop over
triangles): for tests and for machines without GL, not for datasets.

Conventions as :class:`synth.gl.GLRenderer`: vehicle ids 1..65535, 0 = none;
depth is camera z in metres, 0 where nothing was drawn; back faces culled unless
the material is double-sided; triangles are clipped at ``znear_m`` and pixels
beyond ``zfar_m`` are not drawn.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Mapping, Sequence

import numpy as np

from .assets import Part
from .camera import Camera
from .renderer import RenderBuffers, checked_poses, checked_vehicle_id, moved_camera
from .scenario import Lighting

__all__ = ["CpuRenderer"]


@dataclass(frozen=True, eq=False)
class _Mesh:
    """Triangles of one object in its own frame, with what each pixel of them shows."""

    tris: np.ndarray  # (M, 3, 3) float64 vertices
    normals: np.ndarray  # (M, 3) unit face normals
    codes: np.ndarray  # (M,) uint8 part codes
    rgb: np.ndarray  # (M, 3) float64 base colour 0..1
    cull: np.ndarray  # (M,) bool: single-sided (back faces culled)


def _mesh_of(parts: Sequence[Part]) -> _Mesh:
    tris, normals, codes, rgb, cull = [], [], [], [], []
    for p in parts:
        if not isinstance(p, Part):
            raise TypeError(f"parts: expected synth.assets.Part, found {type(p).__name__}")
        F = np.asarray(p.mesh.faces)
        n = len(F)
        tris.append(np.asarray(p.mesh.vertices, dtype=np.float64)[F])
        normals.append(np.asarray(p.mesh.face_normals, dtype=np.float64))
        codes.append(np.full(n, int(p.code), dtype=np.uint8))
        m = p.material
        base = np.asarray(m.texture, np.float64).reshape(-1, 3).mean(axis=0) / 255.0 if m.texture is not None \
            else np.asarray(m.base_color_rgba[:3], np.float64)
        rgb.append(np.tile(base, (n, 1)))
        cull.append(np.full(n, not m.double_sided))
    if not tris:
        z = np.zeros((0, 3))
        return _Mesh(np.zeros((0, 3, 3)), z, np.zeros(0, np.uint8), z, np.zeros(0, bool))
    return _Mesh(np.concatenate(tris), np.concatenate(normals), np.concatenate(codes), np.concatenate(rgb),
                 np.concatenate(cull))


def _clip_near(X: np.ndarray, znear: float) -> list[np.ndarray]:
    """The triangle ``X`` (3, 3) (camera frame) cut to z ≥ ``znear``: 0, 1 or 2
    triangles (Sutherland–Hodgman against one plane, then a fan)."""
    inside = X[:, 2] >= znear
    if inside.all():
        return [X]
    poly = []
    for i in range(3):
        a, b = X[i], X[(i + 1) % 3]
        if inside[i]:
            poly.append(a)
        if inside[i] != inside[(i + 1) % 3]:  # the edge crosses z = znear: x = a + s (b − a)
            s = (znear - a[2]) / (b[2] - a[2])
            poly.append(a + s * (b - a))
    return [np.array([poly[0], poly[k], poly[k + 1]]) for k in range(1, len(poly) - 1)]


class _Frame:
    """The buffers of one pass: colour, depth, ids, parts."""

    def __init__(self, height: int, width: int, sky_rgb: np.ndarray):
        self.z = np.full((height, width), np.inf)
        self.rgb = np.empty((height, width, 3), np.uint8)
        self.rgb[:] = np.round(np.clip(sky_rgb, 0, 1) * 255).astype(np.uint8)
        self.ids = np.zeros((height, width), np.uint16)
        self.part = np.zeros((height, width), np.uint8)


class CpuRenderer:
    """The :class:`~synth.renderer.Renderer` protocol on the CPU (module docstring).

    Parameters as :class:`synth.gl.GLRenderer`'s; ``platform`` must be None or
    ``"cpu"``.
    """

    platform = "cpu"

    def __init__(self, camera: Camera, static_parts: Sequence[Part], lighting: Lighting,
                 platform: str | None = None, *, znear_m: float = 0.5, zfar_m: float = 800.0):
        if platform not in (None, "cpu"):
            raise ValueError(f"CpuRenderer platform: expected None or 'cpu', found {platform!r}")
        if not 0 < znear_m < zfar_m:
            raise ValueError(f"renderer 'znear_m', 'zfar_m': expected 0 < znear < zfar, found {znear_m}, {zfar_m}")
        self.camera = camera
        self.width, self.height = camera.width, camera.height
        self._znear_m, self._zfar_m = float(znear_m), float(zfar_m)
        self._lighting = lighting
        sun = np.asarray(lighting.sun_direction, np.float64)
        self._to_sun = -sun / np.linalg.norm(sun)
        self._static = _mesh_of(tuple(static_parts))
        self._vehicles: dict[int, _Mesh] = {}
        self._poses: dict[int, np.ndarray] = {}

    # -- objects ------------------------------------------------------------------
    def add_vehicle(self, vehicle_id: int, parts: Sequence[Part]) -> None:
        """As :meth:`synth.gl.GLRenderer.add_vehicle`."""
        vehicle_id = checked_vehicle_id(vehicle_id, parts, self._vehicles)
        self._vehicles[vehicle_id] = _mesh_of(parts)

    @property
    def vehicle_ids(self) -> tuple[int, ...]:
        return tuple(self._vehicles)

    def set_camera_pose(self, R: np.ndarray, t: np.ndarray) -> None:
        """As :meth:`synth.gl.GLRenderer.set_camera_pose`."""
        self.camera = moved_camera(self.camera, R, t)

    # -- passes -------------------------------------------------------------------
    def render(self, T_world_from_vehicle: Mapping[int, np.ndarray]) -> RenderBuffers:
        """As :meth:`synth.gl.GLRenderer.render`."""
        poses = checked_poses(T_world_from_vehicle, self._vehicles)
        self._poses = poses
        frame = _Frame(self.height, self.width, np.asarray(self._lighting.sky_color_rgb, np.float64))
        self._draw(frame, 0, self._static, np.eye(4))
        for vid, T in poses.items():
            self._draw(frame, vid, self._vehicles[vid], T)
        depth = np.where(np.isfinite(frame.z), frame.z, 0.0).astype(np.float32)
        return RenderBuffers(color=frame.rgb, depth_m=depth, vehicle_id=frame.ids, part=frame.part)

    def render_ids(self, vehicle_ids: Iterable[int]) -> np.ndarray:
        """As :meth:`synth.gl.GLRenderer.render_ids`."""
        ids = [int(i) for i in vehicle_ids]
        unknown = sorted(set(ids) - set(self._vehicles))
        if unknown:
            raise KeyError(f"render_ids: vehicle id(s) {unknown} were never added to this renderer")
        frame = _Frame(self.height, self.width, np.zeros(3))
        for vid in dict.fromkeys(ids):
            if vid in self._poses:
                self._draw(frame, vid, self._vehicles[vid], self._poses[vid])
        return frame.ids

    def render_alone(self, vehicle_id: int) -> np.ndarray:
        """(H, W) bool: ``render_ids([vehicle_id]) == vehicle_id``."""
        return self.render_ids([vehicle_id]) == int(vehicle_id)

    def _draw(self, frame: _Frame, vid: int, mesh: _Mesh, T: np.ndarray) -> None:
        """Z-buffer the mesh posed at ``T`` into ``frame``."""
        if not len(mesh.tris):
            return
        R_w, t_w = T[:3, :3], T[:3, 3]
        tris_w = mesh.tris @ R_w.T + t_w  # x_world = R x_local + t
        normals_w = mesh.normals @ R_w.T
        cam = self.camera
        X = tris_w @ cam.R.T + cam.t  # camera frame: x_cam = R x_world + t
        z = X[..., 2]
        front = np.einsum("mj,mj->m", normals_w, cam.center_world - tris_w.mean(axis=1)) > 0
        keep = (front | ~mesh.cull) & np.any(z > self._znear_m, axis=1) & np.any(z < self._zfar_m, axis=1)
        shade = np.clip(self._lighting.ambient + np.clip(normals_w @ self._to_sun, 0, None), 0, 1)
        rgb = np.round(np.clip(mesh.rgb * shade[:, None], 0, 1) * 255).astype(np.uint8)
        for m in np.flatnonzero(keep):
            for tri in _clip_near(X[m], self._znear_m):
                self._triangle(frame, self._image(tri), tri[:, 2], vid, int(mesh.codes[m]), rgb[m])

    def _image(self, X: np.ndarray) -> np.ndarray:
        """(N, 2) pixels of camera-frame points (N, 3): u = fx x/z + cx, v = fy y/z + cy."""
        K = self.camera.K
        return X[:, :2] / X[:, 2:3] * (K[0, 0], K[1, 1]) + (K[0, 2], K[1, 2])

    def _triangle(self, frame: _Frame, uv: np.ndarray, z: np.ndarray, vid: int, code: int, rgb: np.ndarray) -> None:
        """One triangle (image vertices ``uv`` (3, 2), camera depths ``z`` (3,)) at the
        pixel centres it covers, nearer than what is there."""
        H, W = frame.z.shape
        u0, v0 = np.floor(uv.min(axis=0)).astype(int)
        u1, v1 = np.ceil(uv.max(axis=0)).astype(int)
        u0, v0, u1, v1 = max(u0, 0), max(v0, 0), min(u1, W - 1), min(v1, H - 1)
        if u0 > u1 or v0 > v1:
            return
        (xa, ya), (xb, yb), (xc, yc) = uv
        area = (xb - xa) * (yc - ya) - (xc - xa) * (yb - ya)
        if abs(area) < 1e-12:
            return
        px, py = np.meshgrid(np.arange(u0, u1 + 1, dtype=np.float64), np.arange(v0, v1 + 1, dtype=np.float64))
        # barycentric weights from edge functions: w_a = E_bc(p) / area, ...
        wa = ((xb - px) * (yc - py) - (xc - px) * (yb - py)) / area
        wb = ((xc - px) * (ya - py) - (xa - px) * (yc - py)) / area
        wc = 1.0 - wa - wb
        inside = (wa >= 0) & (wb >= 0) & (wc >= 0)
        # perspective-correct depth: 1/z is affine in the image
        zp = 1.0 / (wa / z[0] + wb / z[1] + wc / z[2])
        win = frame.z[v0:v1 + 1, u0:u1 + 1]
        draw = inside & (zp < win) & (zp < self._zfar_m)
        if not draw.any():
            return
        win[draw] = zp[draw]
        frame.rgb[v0:v1 + 1, u0:u1 + 1][draw] = rgb
        frame.ids[v0:v1 + 1, u0:u1 + 1][draw] = vid
        frame.part[v0:v1 + 1, u0:u1 + 1][draw] = code

    # -- lifetime -------------------------------------------------------------------
    def close(self) -> None:
        """Nothing to free (the protocol's ``close``)."""
        self._poses = {}

    def __enter__(self) -> "CpuRenderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
