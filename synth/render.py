"""The OpenGL backend: renders a scene's colour image and its exact label buffers.

The one module (with :mod:`synth._pyrender_compat`) that imports pyrender and
OpenGL.  The bridge to OpenGL's camera is :func:`gl_camera_pose`: pyrender's
camera looks down −z with y up, and its pixel centres sit at (i + ½, j + ½), so the
renderer passes ``cx + ½, cy + ½`` and renders agree with ``Camera.project`` /
``cv2.projectPoints`` on the same K (docs/rendering.md, tests/synth/test_render.py).

Two passes a frame: a lit colour pass (4× MSAA on EGL, none on OSMesa) and one
segmentation pass (``RenderFlags.SEG``: no multisampling, exact) whose colour
encodes ``(vehicle id >> 8, vehicle id & 255, part code)`` and whose depth is the
depth buffer of exactly those labels.

A GL context is current on one thread and cannot survive ``fork``: create
renderers in the process (and thread) that uses them; start worker processes
with ``spawn`` or ``forkserver``.
"""
from __future__ import annotations

import atexit
import math
import os
import shutil
import tempfile
import types
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from ._pyrender_compat import import_pyrender
from .assets import Material, Part, PartCode
from .camera import Camera
from .scenario import Lighting

__all__ = ["SceneRenderer", "RenderBuffers", "gl_camera_pose", "seg_color", "MAX_VEHICLE_ID"]

#: Vehicle ids are encoded in 16 bits (R, G of the SEG pass).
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
    """The SEG-pass colour of a part: ``(id >> 8, id & 255, code)``, 0..255 each."""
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


# The SEG pass's shaders, replacing pyrender's: red, green from the node's uniform
# colour (the vehicle id), blue from the vertex colour (the part code), so one draw
# call labels every part of a vehicle.  ``flat``: no interpolation, exact labels.
_SEG_VERT = """#version 330 core
layout(location = 0) in vec3 position;
#ifdef COLOR_0_LOC
layout(location = COLOR_0_LOC) in vec4 color_0;
#endif
layout(location = INST_M_LOC) in mat4 inst_m;
uniform mat4 P;
uniform mat4 V;
uniform mat4 M;
flat out float part_code;
void main()
{
    gl_Position = P * V * M * inst_m * vec4(position, 1.0);
#ifdef COLOR_0_LOC
    part_code = color_0.r;
#else
    part_code = -1.0;
#endif
}
"""
_SEG_FRAG = """#version 330 core
uniform vec3 color;
flat in float part_code;
out vec4 frag_color;
void main()
{
    frag_color = vec4(color.r, color.g, part_code >= 0.0 ? part_code : color.b, 1.0);
}
"""
_shader_dir: str | None = None


def _shader_cache(pyrender):
    """A pyrender ShaderProgramCache that takes the SEG shaders from
    :data:`_SEG_VERT` / :data:`_SEG_FRAG` (written once per process to a temporary
    directory) and every other shader from pyrender."""
    global _shader_dir
    if _shader_dir is None:
        d = tempfile.mkdtemp(prefix="synth_shaders_")
        for name, src in (("synth_segmentation.vert", _SEG_VERT), ("synth_segmentation.frag", _SEG_FRAG)):
            with open(os.path.join(d, name), "w") as f:
                f.write(src)
        atexit.register(shutil.rmtree, d, True)
        _shader_dir = d
    base = pyrender.shader_program.ShaderProgramCache

    class _Cache(base):
        def get_program(self, vertex_shader, fragment_shader, geometry_shader=None, defines=None):
            # os.path.join(shader_dir, absolute) == absolute: pyrender loads ours
            if vertex_shader == "segmentation.vert":
                vertex_shader = os.path.join(_shader_dir, "synth_segmentation.vert")
            if fragment_shader == "segmentation.frag":
                fragment_shader = os.path.join(_shader_dir, "synth_segmentation.frag")
            return super().get_program(vertex_shader, fragment_shader, geometry_shader, defines)

    return _Cache()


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


@dataclass(frozen=True, eq=False)
class _Vehicle:
    """The nodes of one vehicle: root (posed), colour meshes, label meshes and nodes."""

    root: object
    colour_meshes: list
    seg_meshes: list
    seg_nodes: list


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

    Use from one thread; meshes are uploaded once (``add_vehicle``) and only node
    poses and visibility change per frame.  ``close()`` (or ``with``) frees the context.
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
        sky = np.asarray(lighting.sky_color_rgb, dtype=np.float64)
        self._scene = pyrender.Scene(bg_color=[*sky, 1.0], ambient_light=[float(lighting.ambient)] * 3)
        K = camera.K
        if abs(K[0, 1]) > 1e-9:
            raise ValueError(f"renderer camera 'K': skew {K[0, 1]:g} is not supported by pyrender's camera")
        # pixel centres: OpenCV (i, j) = OpenGL (i + ½, j + ½)  ⇒  c_gl = c_cv + ½ (both axes;
        # pyrender's P[1][2] = 2 cy / H − 1 with the image read back flipped top-down)
        cam = pyrender.IntrinsicsCamera(fx=K[0, 0], fy=K[1, 1], cx=K[0, 2] + 0.5, cy=K[1, 2] + 0.5,
                                        znear=znear_m, zfar=zfar_m)
        self._scene.add(cam, pose=gl_camera_pose(camera))
        sun = pyrender.DirectionalLight(color=np.ones(3), intensity=float(lighting.sun_intensity))
        self._scene.add(sun, pose=_sun_pose(lighting.sun_direction))
        self._seg_map: dict = {}
        self._vehicles: dict[int, _Vehicle] = {}
        static_colour, static_seg, _ = self._add_group(0, tuple(static_parts))
        self._static = _Vehicle(None, static_colour, static_seg, [])
        self._last_visible: set[int] = set()
        self._renderer = pyrender.OffscreenRenderer(self.width, self.height)
        self._renderer._renderer._program_cache = _shader_cache(pyrender)
        if self.shadows:
            self._install_shadow_camera(float(shadow_extent_m))

    # -- construction -------------------------------------------------------------
    def _mesh(self, parts: Sequence[Part], materials: dict, with_material: bool = True):
        """One pyrender Mesh (one primitive) of ``parts`` merged, flat-shaded (each
        triangle its own three vertices and face normal).  With ``with_material`` the
        parts must share one :class:`Material` (cached in ``materials`` by id: shared
        paint, one plate texture); without, it is a label-only mesh for the SEG pass."""
        pr = self._pr
        positions, normals, texcoords = [], [], []
        mat: Material = parts[0].material
        for part in parts:
            m = part.mesh
            F = np.asarray(m.faces)
            positions.append(np.asarray(m.vertices, dtype=np.float32)[F].reshape(-1, 3))
            normals.append(np.repeat(np.asarray(m.face_normals, dtype=np.float32), 3, axis=0))
            if with_material and mat.texture is not None:
                uv = getattr(m.visual, "uv", None)
                if uv is None:
                    raise ValueError(f"part {part.name!r}: has a texture but its mesh has no UVs")
                texcoords.append(np.asarray(uv, dtype=np.float32)[F].reshape(-1, 2))
        material = None
        if with_material:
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
            material = materials[key][1]
        else:
            material = pr.MetallicRoughnessMaterial(doubleSided=any(p.material.double_sided for p in parts))
        prim = pr.Primitive(positions=np.concatenate(positions), normals=np.concatenate(normals),
                            texcoord_0=np.concatenate(texcoords) if texcoords else None, material=material)
        return pr.Mesh(primitives=[prim], is_visible=True)

    def _seg_mesh(self, parts: Sequence[Part]):
        """One label-only mesh of ``parts``: COLOR_0's red channel = part code / 255
        on every vertex (the SEG shader writes it to blue)."""
        pr = self._pr
        positions, codes = [], []
        for part in parts:
            m = part.mesh
            positions.append(np.asarray(m.vertices, dtype=np.float32)[np.asarray(m.faces)].reshape(-1, 3))
            codes.append(np.full(len(positions[-1]), int(part.code), dtype=np.uint8))
        positions = np.concatenate(positions)
        color_0 = np.zeros((len(positions), 4), dtype=np.uint8)
        color_0[:, 0] = np.concatenate(codes)
        color_0[:, 3] = 255
        material = pr.MetallicRoughnessMaterial(doubleSided=any(p.material.double_sided for p in parts))
        prim = pr.Primitive(positions=positions, color_0=color_0, material=material)
        return pr.Mesh(primitives=[prim], is_visible=True)

    def _add_group(self, vehicle_id: int, parts: Sequence[Part], parent=None) -> tuple[list, list, list]:
        """Nodes of one vehicle (or of the static scene, id 0).

        Draw calls dominate the cost (≈ 0.25 ms each in pyrender's Python), so the
        colour pass draws the parts merged by material (a car: paint, glass,
        underbody, tyres, plates = 5) and the SEG pass draws all of them as one
        mesh whose vertex colour carries the part code (see :data:`_SEG_FRAG`).

        Returns (colour meshes, seg meshes, seg nodes).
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
        colour_meshes, seg_meshes, seg_nodes = [], [], []
        for group in by_material.values():
            mesh = self._mesh(group, materials)
            self._scene.add_node(pr.Node(name=f"{name}/colour/{group[0].name}", mesh=mesh), parent_node=parent)
            colour_meshes.append(mesh)
        if not parts:
            return colour_meshes, seg_meshes, seg_nodes
        mesh = self._seg_mesh(parts)
        node = pr.Node(name=f"{name}/seg", mesh=mesh)
        self._scene.add_node(node, parent_node=parent)
        self._seg_map[node] = seg_color(vehicle_id, 0)
        seg_meshes.append(mesh)
        seg_nodes.append(node)
        return colour_meshes, seg_meshes, seg_nodes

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
        colour_meshes, seg_meshes, seg_nodes = self._add_group(vehicle_id, parts, parent=root)
        for mesh in colour_meshes + seg_meshes:
            mesh.is_visible = False
        self._vehicles[vehicle_id] = _Vehicle(root, colour_meshes, seg_meshes, seg_nodes)

    @property
    def vehicle_ids(self) -> tuple[int, ...]:
        """The ids added so far."""
        return tuple(self._vehicles)

    # -- per frame ------------------------------------------------------------------
    def _pose_vehicles(self, T_world_from_vehicle: Mapping[int, np.ndarray]) -> None:
        unknown = sorted(set(int(k) for k in T_world_from_vehicle) - set(self._vehicles))
        if unknown:
            raise KeyError(f"render: vehicle id(s) {unknown} were never added (add_vehicle) to this renderer")
        poses = {}
        for vid, T in T_world_from_vehicle.items():
            T = np.asarray(T, dtype=np.float64)
            if T.shape != (4, 4) or not np.all(np.isfinite(T)):
                raise ValueError(f"render: T_world_from_vehicle[{vid}]: expected a finite (4, 4) matrix, "
                                 f"found shape {T.shape}")
            poses[int(vid)] = T
        for vid, v in self._vehicles.items():
            if vid in poses:
                self._scene.set_pose(v.root, poses[vid])
        self._last_visible = set(poses)
        self._scene._bounds = None  # moved child meshes: pyrender only resets this for mesh nodes

    def _show(self, which: str) -> None:
        """Make the ``which`` ("colour" | "seg") meshes of the static scene and of the
        vehicles posed by the last render visible, all others hidden."""
        for vid, v in [(0, self._static), *self._vehicles.items()]:
            on = vid == 0 or vid in self._last_visible
            for mesh in v.colour_meshes:
                mesh.is_visible = on and which == "colour"
            for mesh in v.seg_meshes:
                mesh.is_visible = on and which == "seg"

    def render(self, T_world_from_vehicle: Mapping[int, np.ndarray]) -> RenderBuffers:
        """Render a frame.

        Parameters
        ----------
        T_world_from_vehicle : vehicle id → (4, 4) pose of its vehicle frame in the
            world.  Vehicles not in the mapping are hidden this frame.

        Returns
        -------
        :class:`RenderBuffers` (colour pass + one SEG pass).
        """
        pr = self._pr
        self._pose_vehicles(T_world_from_vehicle)
        flags = pr.RenderFlags.SHADOWS_DIRECTIONAL if self.shadows else pr.RenderFlags.NONE
        self._show("colour")
        color, _ = self._renderer.render(self._scene, flags)
        self._show("seg")
        seg, depth = self._renderer.render(self._scene, pr.RenderFlags.SEG, self._seg_map)
        # id = 256 R + G;  part = B
        vehicle_id = (seg[..., 0].astype(np.uint16) << 8) | seg[..., 1].astype(np.uint16)
        return RenderBuffers(color=np.ascontiguousarray(color[..., :3]),
                             depth_m=np.ascontiguousarray(depth, dtype=np.float32),
                             vehicle_id=vehicle_id, part=np.ascontiguousarray(seg[..., 2]))

    def render_alone(self, vehicle_id: int) -> np.ndarray:
        """(H, W) bool: the pixels of ``vehicle_id`` with nothing else drawn (its amodal
        mask), at the poses of the last :meth:`render`; all False if that render did
        not show it.  One SEG pass."""
        vehicle_id = int(vehicle_id)
        if vehicle_id not in self._vehicles:
            raise KeyError(f"render_alone: vehicle id {vehicle_id} was never added to this renderer")
        if vehicle_id not in self._last_visible:
            return np.zeros((self.height, self.width), dtype=bool)
        self._show("seg")
        seg_map = {n: self._seg_map[n] for n in self._vehicles[vehicle_id].seg_nodes}
        seg, _ = self._renderer.render(self._scene, self._pr.RenderFlags.SEG, seg_map)
        return seg[..., 2] != 0  # every vehicle part code is ≥ 1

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
        if r is not None:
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
