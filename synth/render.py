"""The OpenGL backend: renders a scene's colour image and its exact label buffers.

The one module (with :mod:`synth._pyrender_compat`) that imports pyrender and
OpenGL.  The bridge to OpenGL's camera is :func:`gl_camera_pose`: pyrender's
camera looks down −z with y up, and its pixel centres sit at (i + ½, j + ½), so the
renderer passes ``cx + ½, cy + ½`` and renders agree with ``Camera.project`` /
``cv2.projectPoints`` on the same K (docs/rendering.md, tests/synth/test_render.py).

Two passes a frame: a lit colour pass (pyrender; 4× MSAA on EGL, none on OSMesa)
and one label pass (our own minimal shader in pyrender's context, single-sampled:
exact) whose colour encodes ``(vehicle id >> 8, vehicle id & 255, part code)`` and
whose depth is the depth buffer of exactly those labels.  :meth:`SceneRenderer.render_ids`
is the label pass of a chosen group of vehicles alone (amodal silhouettes).  Why
each pass is drawn the way it is, and what it costs: docs/rendering.md.

A GL context is current on one thread and cannot survive ``fork``: create
renderers in the process (and thread) that uses them; start worker processes
with ``spawn`` or ``forkserver``.
"""
from __future__ import annotations

import ctypes
import math
import types
from dataclasses import dataclass
from typing import Iterable, Mapping, Sequence

import numpy as np

from ._pyrender_compat import (check_gl_error, fast_classes, fast_shader_cache, import_pyrender, raw_gl,
                               read_pixels_top_down)
from .assets import Material, Part
from .camera import Camera
from .scenario import Lighting

__all__ = ["SceneRenderer", "RenderBuffers", "gl_camera_pose", "seg_color", "MAX_VEHICLE_ID"]

#: Vehicle ids are encoded in 16 bits (R, G of the label pass).
MAX_VEHICLE_ID = 0xFFFF

# OpenCV camera axes (x right, y down, z forward) → OpenGL's (x right, y up, z back).
_CV_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True, eq=False)
class RenderBuffers:
    """One rendered frame (pinhole camera: the caller applies lens distortion).

    Attributes
    ----------
    color : (H, W, 3) uint8 RGB, lit, antialiased (EGL)
    depth_m : (H, W) float32, camera z in metres of what is seen; 0 where nothing
        (sky).  From the exact (non-multisampled) pass.
    vehicle_id : (H, W) uint16, the id of the vehicle seen; 0 = no vehicle
    part : (H, W) uint8, the :class:`~synth.assets.PartCode` of what is seen
        (1..11 = kernels K1..K11, plates, wheels, road, markings, occluders; 0 = sky)
    """

    color: np.ndarray
    depth_m: np.ndarray
    vehicle_id: np.ndarray
    part: np.ndarray


def seg_color(vehicle_id: int, code: int) -> tuple[int, int, int]:
    """The label-pass colour of a part: ``(id >> 8, id & 255, code)``, 0..255 each."""
    return (vehicle_id >> 8) & 0xFF, vehicle_id & 0xFF, int(code) & 0xFF


def gl_camera_pose(camera: Camera) -> np.ndarray:
    """(4, 4) pose of pyrender's camera node (OpenGL axes) in the world.

    x_cam = R x_world + t  ⇒  T_world_from_cv = [R | t]⁻¹ = [Rᵀ | −Rᵀ t];
    T_world_from_gl = T_world_from_cv · diag(1, −1, −1, 1).
    """
    T_cv_from_world = np.eye(4)
    T_cv_from_world[:3, :3] = camera.R
    T_cv_from_world[:3, 3] = camera.t
    return np.linalg.inv(T_cv_from_world) @ _CV_TO_GL


# The label pass's shaders (our own program, in pyrender's context): red, green =
# the vehicle id (high, low byte: :func:`seg_color`) from a uniform, blue = the part
# code from a vertex attribute; ``flat``: nothing interpolated, exact labels (an 8-bit
# unorm channel holds k / 255 exactly).  The position transform is pyrender's
# (``P * V * M * inst_m * x`` with its ``inst_m`` = I, which changes no bit).
_LABEL_VERT = """#version 330 core
layout(location = 0) in vec3 position;
layout(location = 1) in float part_code;
uniform mat4 P;
uniform mat4 V;
uniform mat4 M;
flat out float code;
void main()
{
    gl_Position = P * V * M * vec4(position, 1.0);
    code = part_code;
}
"""
_LABEL_FRAG = """#version 330 core
uniform int vehicle_id;
flat in float code;
out vec4 frag_color;
void main()
{
    frag_color = vec4(float(vehicle_id >> 8) / 255.0, float(vehicle_id & 255) / 255.0, code / 255.0, 1.0);
}
"""


class _LabelPass:
    """The label pass: every label mesh in one vertex buffer (x, y, z, part code as
    float32), one program, a single-sampled RGBA8 + 24-bit depth framebuffer.  One
    draw call a vehicle; pyrender's SEG pass cost ~0.3 ms of Python a node and drew
    into the 4× multisampled framebuffer.  GL calls need the context current."""

    def __init__(self, width: int, height: int):
        from OpenGL import GL as gl
        from OpenGL.GL import shaders

        self.gl, self.width, self.height = gl, width, height
        self.program = shaders.compileProgram(shaders.compileShader(_LABEL_VERT, gl.GL_VERTEX_SHADER),
                                              shaders.compileShader(_LABEL_FRAG, gl.GL_FRAGMENT_SHADER),
                                              validate=False)
        self.loc = {n: gl.glGetUniformLocation(self.program, n) for n in ("P", "V", "M", "vehicle_id")}
        self.fbo = gl.glGenFramebuffers(1)
        self.colour_rb, self.depth_rb = gl.glGenRenderbuffers(2)
        gl.glBindRenderbuffer(gl.GL_RENDERBUFFER, self.colour_rb)
        gl.glRenderbufferStorage(gl.GL_RENDERBUFFER, gl.GL_RGBA8, width, height)
        gl.glBindRenderbuffer(gl.GL_RENDERBUFFER, self.depth_rb)
        gl.glRenderbufferStorage(gl.GL_RENDERBUFFER, gl.GL_DEPTH_COMPONENT24, width, height)
        gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, self.fbo)
        gl.glFramebufferRenderbuffer(gl.GL_FRAMEBUFFER, gl.GL_COLOR_ATTACHMENT0, gl.GL_RENDERBUFFER, self.colour_rb)
        gl.glFramebufferRenderbuffer(gl.GL_FRAMEBUFFER, gl.GL_DEPTH_ATTACHMENT, gl.GL_RENDERBUFFER, self.depth_rb)
        status = gl.glCheckFramebufferStatus(gl.GL_FRAMEBUFFER)
        if status != gl.GL_FRAMEBUFFER_COMPLETE:
            raise RuntimeError(f"label framebuffer incomplete (status 0x{int(status):x})")
        gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, 0)
        self.vao = gl.glGenVertexArrays(1)
        self.vbo = gl.glGenBuffers(1)
        self._chunks: list[np.ndarray] = []
        self._n_vertices = 0
        self._uploaded = 0

    def add(self, positions: np.ndarray, codes: np.ndarray) -> tuple[int, int]:
        """Queue a mesh (N, 3) float32 with per-vertex part codes; returns (first, count)."""
        chunk = np.empty((len(positions), 4), dtype=np.float32)
        chunk[:, :3] = positions
        chunk[:, 3] = codes
        self._chunks.append(chunk)
        first = self._n_vertices
        self._n_vertices += len(chunk)
        return first, len(chunk)

    def _upload(self) -> None:
        gl = self.gl
        data = np.ascontiguousarray(np.concatenate(self._chunks)) if self._chunks else np.zeros((1, 4), np.float32)
        gl.glBindVertexArray(self.vao)
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, self.vbo)
        gl.glBufferData(gl.GL_ARRAY_BUFFER, data.nbytes, data, gl.GL_STATIC_DRAW)
        gl.glEnableVertexAttribArray(0)
        gl.glVertexAttribPointer(0, 3, gl.GL_FLOAT, gl.GL_FALSE, 16, ctypes.c_void_p(0))
        gl.glEnableVertexAttribArray(1)
        gl.glVertexAttribPointer(1, 1, gl.GL_FLOAT, gl.GL_FALSE, 16, ctypes.c_void_p(12))
        gl.glBindVertexArray(0)
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, 0)
        self._chunks = [data] if self._chunks else []
        self._uploaded = self._n_vertices

    def draw(self, V: np.ndarray, P: np.ndarray, draws: Sequence[tuple[int, int, int, np.ndarray, bool]]) -> None:
        """Clear and draw ``(vehicle id, first, count, M (4, 4) float32, cull)`` in order;
        flushed, not read."""
        gl = self.gl
        if self._uploaded != self._n_vertices:
            self._upload()
        gl.glBindFramebuffer(gl.GL_DRAW_FRAMEBUFFER, self.fbo)
        gl.glViewport(0, 0, self.width, self.height)
        gl.glDisable(gl.GL_MULTISAMPLE)
        gl.glDisable(gl.GL_BLEND)
        gl.glDisable(gl.GL_SCISSOR_TEST)
        gl.glPolygonMode(gl.GL_FRONT_AND_BACK, gl.GL_FILL)
        gl.glEnable(gl.GL_DEPTH_TEST)
        gl.glDepthMask(gl.GL_TRUE)
        gl.glDepthFunc(gl.GL_LESS)
        gl.glDepthRange(0.0, 1.0)
        gl.glClearColor(0.0, 0.0, 0.0, 1.0)
        gl.glClear(gl.GL_COLOR_BUFFER_BIT | gl.GL_DEPTH_BUFFER_BIT)
        gl.glUseProgram(self.program)
        gl.glUniformMatrix4fv(self.loc["P"], 1, gl.GL_TRUE, P)
        gl.glUniformMatrix4fv(self.loc["V"], 1, gl.GL_TRUE, V)
        raw = raw_gl()
        raw.BindVertexArray(self.vao)
        gl.glCullFace(gl.GL_BACK)
        cull_on = None
        loc_M, loc_id = self.loc["M"], self.loc["vehicle_id"]
        Ms = np.ascontiguousarray(np.array([d[3] for d in draws], dtype=np.float32).reshape(-1, 4, 4))
        M_ptr = Ms.ctypes.data
        for i, (vid, first, count, _, cull) in enumerate(draws):
            if cull != cull_on:
                (raw.Enable if cull else raw.Disable)(gl.GL_CULL_FACE)
                cull_on = cull
            raw.UniformMatrix4fv(loc_M, 1, 1, M_ptr + 64 * i)  # transposed: row-major
            raw.Uniform1i(loc_id, vid)
            raw.DrawArrays(gl.GL_TRIANGLES, first, count)
        raw.BindVertexArray(0)
        raw.UseProgram(0)
        check_gl_error("label pass")
        gl.glFlush()

    def read_rgba(self) -> np.ndarray:
        """(H, W, 4) uint8 of the last draw (:func:`seg_color`: R, G = id high, low
        byte; B = part), rows top-down."""
        gl = self.gl
        gl.glBindFramebuffer(gl.GL_READ_FRAMEBUFFER, self.fbo)
        gl.glReadBuffer(gl.GL_COLOR_ATTACHMENT0)
        rgba = np.empty((self.height, self.width, 4), dtype=np.uint8)
        return read_pixels_top_down(gl.GL_RGBA, gl.GL_UNSIGNED_BYTE, rgba)

    def read_depth_m(self, znear_m: float, zfar_m: float) -> np.ndarray:
        """(H, W) float32 camera z of the last draw, 0 where nothing was drawn.

        d ∈ [0, 1] the window depth, z_ndc = 2 d − 1,
        z = 2 n f / (f + n − z_ndc (f − n))   (pyrender's linearisation, in float32 like it)
        """
        gl = self.gl
        gl.glBindFramebuffer(gl.GL_READ_FRAMEBUFFER, self.fbo)
        z = read_pixels_top_down(gl.GL_DEPTH_COMPONENT, gl.GL_FLOAT,
                                 np.empty((self.height, self.width), dtype=np.float32))
        sky = z == 1.0
        z *= 2.0
        z -= 1.0
        z *= zfar_m - znear_m
        np.subtract(zfar_m + znear_m, z, out=z)
        np.divide(2.0 * znear_m * zfar_m, z, out=z)
        z[sky] = 0.0
        return z

    def delete(self) -> None:
        gl = self.gl
        gl.glDeleteProgram(self.program)
        gl.glDeleteBuffers(1, [self.vbo])
        gl.glDeleteVertexArrays(1, [self.vao])
        gl.glDeleteFramebuffers(1, [self.fbo])
        gl.glDeleteRenderbuffers(2, [self.colour_rb, self.depth_rb])


def _srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """pyrender treats colour factors as linear and writes pow(·, 1/2.2): factors
    given as displayed (sRGB) colours are raised to 2.2 first."""
    return np.power(np.clip(c, 0.0, 1.0), 2.2)


def _sun_pose(direction) -> np.ndarray:
    """(4, 4) pose of a DirectionalLight shining along ``direction`` (a pyrender
    directional light shines along its node's −z)."""
    d = np.asarray(direction, dtype=np.float64)
    n = np.linalg.norm(d)
    if not np.isfinite(n) or n < 1e-9:
        raise ValueError(f"lighting 'sun_direction': expected a non-zero vector, found {tuple(direction)!r}")
    z = -d / n
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, y, z], axis=1)
    return T


def _ids_of(labels: np.ndarray) -> np.ndarray:
    """(H, W) uint16 vehicle ids of a label image (H, W, 4) uint8: id = 256 R + G,
    i.e. R, G read as one big-endian 16-bit number."""
    return labels.view(">u2")[..., 0].astype(np.uint16)


@dataclass(frozen=True, eq=False)
class _Vehicle:
    """One vehicle (or the static scene): its root node (posed; None for the static
    scene), colour nodes (pyrender), and its range in the label vertex buffer."""

    root: object
    colour_nodes: list
    label_first: int
    label_count: int
    double_sided: bool


class SceneRenderer:
    """Renders one camera's view of a static scene plus posed vehicles.

    Parameters
    ----------
    camera : the pinhole camera (``camera.dist`` is ignored: render a pinhole image
        and distort the buffers afterwards)
    static_parts : road and occluder parts, world frame (drawn with vehicle id 0)
    lighting : sun direction and intensity, ambient level, sky colour
    platform : ``"egl"``, ``"osmesa"`` or None (``$PYOPENGL_PLATFORM``, else the first
        that works).  Fixed for the process at the first renderer.
    shadows : cast the sun's shadows (a 2048² shadow map over ``shadow_extent_m``
        around where the optical axis meets the ground; see docs/rendering.md for the cost)
    znear_m, zfar_m : clipping planes (metres of camera z)

    Use from one thread; meshes are uploaded once (``add_vehicle``) and only poses
    change per frame.  ``close()`` (or ``with``) frees the context.
    """

    def __init__(self, camera: Camera, static_parts: Sequence[Part], lighting: Lighting,
                 platform: str | None = None, *, shadows: bool = False, shadow_extent_m: float = 80.0,
                 znear_m: float = 0.5, zfar_m: float = 800.0):
        if not 0 < znear_m < zfar_m:
            raise ValueError(f"renderer 'znear_m', 'zfar_m': expected 0 < znear < zfar, found {znear_m}, {zfar_m}")
        pyrender, self.platform = import_pyrender(platform)
        self._pr = pyrender
        self.camera = camera
        self.width, self.height = camera.width, camera.height
        self.shadows = bool(shadows)
        self._znear_m, self._zfar_m = float(znear_m), float(zfar_m)
        sky = np.asarray(lighting.sky_color_rgb, dtype=np.float64)
        self._scene = pyrender.Scene(bg_color=[*sky, 1.0], ambient_light=[float(lighting.ambient)] * 3)
        K = camera.K
        if abs(K[0, 1]) > 1e-9:
            raise ValueError(f"renderer camera 'K': skew {K[0, 1]:g} is not supported by pyrender's camera")
        # pixel centres: OpenCV (i, j) = OpenGL (i + ½, j + ½)  ⇒  c_gl = c_cv + ½ (both axes;
        # pyrender's P[1][2] = 2 cy / H − 1 with the image read back flipped top-down)
        cam = pyrender.IntrinsicsCamera(fx=K[0, 0], fy=K[1, 1], cx=K[0, 2] + 0.5, cy=K[1, 2] + 0.5,
                                        znear=znear_m, zfar=zfar_m)
        cam_node = self._scene.add(cam, pose=gl_camera_pose(camera))
        sun = pyrender.DirectionalLight(color=np.ones(3), intensity=float(lighting.sun_intensity))
        self._scene.add(sun, pose=_sun_pose(lighting.sun_direction))
        self._renderer = pyrender.OffscreenRenderer(self.width, self.height)
        self._platform = self._renderer._platform
        inner = self._renderer._renderer
        inner.__class__ = fast_classes()[0]  # pyrender's Renderer, colour pass made cheap
        scene = self._scene  # the lights never change: pyrender's shader specialised to them
        inner._program_cache = fast_shader_cache(len(scene.directional_light_nodes), len(scene.point_light_nodes),
                                                 len(scene.spot_light_nodes))
        self._inner = inner
        self._offscreen = self._platform.supports_framebuffers()  # OSMesa: pyrender draws into its own buffer
        self._labels = None
        self._platform.make_current()
        try:
            self._labels = _LabelPass(self.width, self.height)
        except BaseException:
            self.close()
            raise
        # the camera never moves: pyrender's matrices, once (V = pose⁻¹, P from the intrinsics)
        V, P = inner._get_camera_matrices(self._scene)
        self._V32, self._P32 = np.asarray(V, np.float32), np.asarray(P, np.float32)
        self._cam_loc = self._scene.get_pose(cam_node)[:3, 3]
        self._vehicles: dict[int, _Vehicle] = {}
        self._static = self._add_group(0, tuple(static_parts))
        self._poses: dict[int, np.ndarray] = {}
        if self.shadows:
            self._install_shadow_camera(float(shadow_extent_m))

    # -- construction -------------------------------------------------------------
    def _mesh(self, parts: Sequence[Part], materials: dict):
        """One pyrender Mesh (one primitive) of ``parts`` merged, flat-shaded (each
        triangle its own three vertices and face normal).  The parts share one
        :class:`Material` (cached in ``materials`` by id: shared paint, one plate texture)."""
        pr = self._pr
        positions, normals, texcoords = [], [], []
        mat: Material = parts[0].material
        for part in parts:
            m = part.mesh
            F = np.asarray(m.faces)
            positions.append(np.asarray(m.vertices, dtype=np.float32)[F].reshape(-1, 3))
            normals.append(np.repeat(np.asarray(m.face_normals, dtype=np.float32), 3, axis=0))
            if mat.texture is not None:
                uv = getattr(m.visual, "uv", None)
                if uv is None:
                    raise ValueError(f"part {part.name!r}: has a texture but its mesh has no UVs")
                texcoords.append(np.asarray(uv, dtype=np.float32)[F].reshape(-1, 2))
        key = id(mat)
        if key not in materials:
            base = np.asarray(mat.base_color_rgba, dtype=np.float64)
            kwargs = dict(baseColorFactor=[*_srgb_to_linear(base[:3]), base[3]],
                          metallicFactor=float(mat.metallic), roughnessFactor=float(mat.roughness),
                          doubleSided=bool(mat.double_sided))
            if mat.texture is not None:
                # RGBA: 4 bytes a pixel keeps every row 4-byte aligned.  pyrender uploads
                # with GL's default GL_UNPACK_ALIGNMENT = 4, so an RGB texture whose row
                # is not a multiple of 4 bytes (a 605-px plate) is read sheared.
                rgb = np.asarray(mat.texture, dtype=np.uint8)
                tex = np.empty(rgb.shape[:2] + (4,), dtype=np.uint8)
                tex[..., :3] = rgb[..., :3]
                tex[..., 3] = 255
                kwargs["baseColorTexture"] = pr.Texture(source=tex, source_channels="RGBA")
                kwargs["baseColorFactor"] = [1.0, 1.0, 1.0, 1.0]
            materials[key] = (mat, pr.MetallicRoughnessMaterial(**kwargs))  # mat kept alive: its id stays unique
        prim = pr.Primitive(positions=np.concatenate(positions), normals=np.concatenate(normals),
                            texcoord_0=np.concatenate(texcoords) if texcoords else None,
                            material=materials[key][1])
        return pr.Mesh(primitives=[prim], is_visible=True)

    def _add_group(self, vehicle_id: int, parts: Sequence[Part], parent=None) -> _Vehicle:
        """Nodes of one vehicle (or of the static scene, id 0).

        Draw calls dominate the cost, so the colour pass draws the parts merged by
        material (a car: paint, glass, underbody, tyres, plates = 5) and the label
        pass draws all of them as one range of its vertex buffer whose part-code
        attribute labels each part (see :data:`_LABEL_FRAG`).
        """
        pr = self._pr
        by_material: dict[int, list[Part]] = {}
        for part in parts:
            if not isinstance(part, Part):
                raise TypeError(f"parts: expected synth.assets.Part, found {type(part).__name__}")
            by_material.setdefault(id(part.material), []).append(part)
            if not 0 <= int(part.code) <= 255:
                raise ValueError(f"part {part.name!r}: code expected in 0..255, found {part.code!r}")
        materials: dict = {}
        name = f"vehicle_{vehicle_id}" if vehicle_id else "static"
        colour_nodes = []
        for group in by_material.values():
            node = pr.Node(name=f"{name}/colour/{group[0].name}", mesh=self._mesh(group, materials))
            self._scene.add_node(node, parent_node=parent)
            colour_nodes.append(node)
        first = count = 0
        if parts:
            positions = [np.asarray(p.mesh.vertices, dtype=np.float32)[np.asarray(p.mesh.faces)].reshape(-1, 3)
                         for p in parts]
            codes = np.concatenate([np.full(len(x), int(p.code), dtype=np.float32) for x, p in zip(positions, parts)])
            first, count = self._labels.add(np.concatenate(positions), codes)
        return _Vehicle(parent, colour_nodes, first, count, any(p.material.double_sided for p in parts))

    def add_vehicle(self, vehicle_id: int, parts: Sequence[Part]) -> None:
        """Upload a vehicle's parts (vehicle frame, from :func:`synth.assets.vehicle_parts`)
        once; it is hidden until a :meth:`render` poses it.

        ``vehicle_id`` in 1..65535, unique per renderer.  Part codes must fit 1..255.
        """
        if isinstance(vehicle_id, bool) or not isinstance(vehicle_id, (int, np.integer)) \
                or not 1 <= int(vehicle_id) <= MAX_VEHICLE_ID:
            raise ValueError(f"vehicle_id: expected an integer in 1..{MAX_VEHICLE_ID}, found {vehicle_id!r}")
        vehicle_id = int(vehicle_id)
        if vehicle_id in self._vehicles:
            raise ValueError(f"vehicle_id {vehicle_id}: already added to this renderer")
        if not parts:
            raise ValueError(f"vehicle_id {vehicle_id}: expected at least one part, found none")
        root = self._pr.Node(name=f"vehicle_{vehicle_id}", matrix=np.eye(4))
        self._scene.add_node(root)
        self._vehicles[vehicle_id] = self._add_group(vehicle_id, parts, parent=root)

    @property
    def vehicle_ids(self) -> tuple[int, ...]:
        """The ids added so far."""
        return tuple(self._vehicles)

    # -- per frame ------------------------------------------------------------------
    def _pose_vehicles(self, T_world_from_vehicle: Mapping[int, np.ndarray]) -> None:
        poses = {}
        for vid, T in T_world_from_vehicle.items():
            if int(vid) not in self._vehicles:
                unknown = sorted(set(int(k) for k in T_world_from_vehicle) - set(self._vehicles))
                raise KeyError(f"render: vehicle id(s) {unknown} were never added (add_vehicle) to this renderer")
            T = np.array(T, dtype=np.float64)
            if T.shape != (4, 4) or not np.all(np.isfinite(T)):
                raise ValueError(f"render: T_world_from_vehicle[{vid}]: expected a finite (4, 4) matrix, "
                                 f"found shape {T.shape}")
            poses[int(vid)] = T
        for vid, T in poses.items():
            self._scene.set_pose(self._vehicles[vid].root, T)  # for pyrender's shadow pass
        self._poses = poses
        self._scene._bounds = None  # moved child meshes: pyrender only resets this for mesh nodes

    def _label_draws(self, groups: Sequence[tuple[int, _Vehicle, np.ndarray | None]]) -> list:
        """The label pass's draws in pyrender's order (far to near by the origin of
        each group; stable): ``(id, first, count, M float32, cull)``."""
        t = np.array([(0.0, 0.0, 0.0) if T is None else T[:3, 3] for _, _, T in groups])
        d = np.sqrt(((t - self._cam_loc) ** 2).sum(axis=1))
        eye = np.eye(4, dtype=np.float32)
        return [(vid, g.label_first, g.label_count, eye if T is None else np.asarray(T, np.float32),
                 not g.double_sided)
                for vid, g, T in (groups[i] for i in np.argsort(-d, kind="stable")) if g.label_count]

    def render(self, T_world_from_vehicle: Mapping[int, np.ndarray]) -> RenderBuffers:
        """Render a frame.

        Parameters
        ----------
        T_world_from_vehicle : vehicle id → (4, 4) pose of its vehicle frame in the
            world.  Vehicles not in the mapping are hidden this frame.

        Returns
        -------
        :class:`RenderBuffers`: a lit colour pass (pyrender) and one label pass
        (vehicle id, part code, depth).
        """
        pr = self._pr
        self._pose_vehicles(T_world_from_vehicle)
        poses = self._poses
        flags = pr.RenderFlags.SHADOWS_DIRECTIONAL if self.shadows else pr.RenderFlags.NONE
        if self._offscreen:
            flags |= pr.RenderFlags.OFFSCREEN
        eye = np.eye(4)
        draws = [(n, eye) for n in self._static.colour_nodes]
        for vid, T in poses.items():
            draws.extend((n, T) for n in self._vehicles[vid].colour_nodes)
        self._platform.make_current()
        self._inner.draw_list = draws
        self._inner.render(self._scene, flags)  # colour: drawn and resolved; read below
        groups = [(0, self._static, None)] + [(vid, self._vehicles[vid], T) for vid, T in poses.items()]
        self._labels.draw(self._V32, self._P32, self._label_draws(groups))
        color = self._inner.read_color()
        labels = self._labels.read_rgba()
        depth = self._labels.read_depth_m(self._znear_m, self._zfar_m)
        return RenderBuffers(color=color, depth_m=depth,
                             vehicle_id=_ids_of(labels),
                             part=np.ascontiguousarray(labels[..., 2]))

    def render_ids(self, vehicle_ids: Iterable[int]) -> np.ndarray:
        """(H, W) uint16: the id image of only ``vehicle_ids`` drawn (no road, no
        occluders, no other vehicle), 0 elsewhere, at the poses of the last
        :meth:`render`; ids that render did not show are not drawn.  One label pass.

        Where two of the vehicles overlap in the image the nearer one's id is seen:
        give groups whose image boxes are apart to get each one's amodal silhouette.
        """
        ids = [int(i) for i in vehicle_ids]
        unknown = sorted(set(ids) - set(self._vehicles))
        if unknown:
            raise KeyError(f"render_ids: vehicle id(s) {unknown} were never added to this renderer")
        groups = [(i, self._vehicles[i], self._poses[i]) for i in dict.fromkeys(ids) if i in self._poses]
        if not groups:
            return np.zeros((self.height, self.width), dtype=np.uint16)
        self._platform.make_current()
        self._labels.draw(self._V32, self._P32, self._label_draws(groups))
        return _ids_of(self._labels.read_rgba())

    def render_alone(self, vehicle_id: int) -> np.ndarray:
        """(H, W) bool: the pixels of ``vehicle_id`` with nothing else drawn (its amodal
        mask), at the poses of the last :meth:`render`; all False if that render did
        not show it.  ``render_ids([vehicle_id]) == vehicle_id``."""
        vehicle_id = int(vehicle_id)
        if vehicle_id not in self._vehicles:
            raise KeyError(f"render_alone: vehicle id {vehicle_id} was never added to this renderer")
        return self.render_ids([vehicle_id]) == vehicle_id

    # -- shadows --------------------------------------------------------------------
    def _install_shadow_camera(self, extent_m: float) -> None:
        """Aim the directional shadow map at the part of the ground the camera sees
        (pyrender fits it to the whole scene: ~1 m texels for a 700 m ground)."""
        pr = self._pr
        cam = self.camera
        C = cam.center_world
        axis = cam.R[2]  # optical axis in the world
        # where the optical axis meets z = 0, at most 1.5 extents away (horizontal views)
        lam = -C[2] / axis[2] if axis[2] < -1e-6 else math.inf
        centre = C + axis * min(lam, 1.5 * extent_m)
        centre[2] = 0.0
        ortho = pr.OrthographicCamera(xmag=extent_m, ymag=extent_m, znear=1.0, zfar=4.0 * extent_m + 100.0)
        P = ortho.get_projection_matrix()

        def _get_light_cam_matrices(renderer_self, scene, light_node, flags):
            pose = scene.get_pose(light_node).copy()
            direction = -pose[:3, 2]
            pose[:3, 3] = centre - direction * (2.0 * extent_m + 50.0)
            return np.linalg.inv(pose), P

        inner = self._renderer._renderer
        inner._get_light_cam_matrices = types.MethodType(_get_light_cam_matrices, inner)

    # -- lifetime -------------------------------------------------------------------
    def close(self) -> None:
        """Free the GL context (idempotent)."""
        r, self._renderer = getattr(self, "_renderer", None), None
        labels, self._labels = getattr(self, "_labels", None), None
        if r is not None:
            if labels is not None:
                r._platform.make_current()
                labels.delete()
            r.delete()

    def __enter__(self) -> "SceneRenderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown: the GL library may be gone already
            pass
