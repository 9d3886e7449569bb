"""The GL backend's :class:`~synth.renderer.Renderer`: colour, labels and depth of a frame.

Two passes a frame: the lit colour pass (pyrender's shader and meshes,
:class:`synth.gl.colour.ColourRenderer`; 4× MSAA on EGL, none on OSMesa) and one
label pass (:class:`synth.gl.labels.LabelPass`, single-sampled: exact) whose
colour encodes ``(vehicle id >> 8, vehicle id & 255, part code)`` and whose depth
is the depth buffer of exactly those labels.  :meth:`GLRenderer.render_ids` is the
label pass of a chosen group of vehicles alone (amodal silhouettes).  Why each pass
is drawn the way it is, and what it costs: docs/rendering.md.

The bridge to OpenGL's camera is :func:`gl_camera_pose`: pyrender's camera looks
down −z with y up, and its pixel centres sit at (i + ½, j + ½), so the renderer
passes ``cx + ½, cy + ½`` and renders agree with ``Camera.project`` /
``cv2.projectPoints`` on the same K (tests/synth/test_render.py).

A GL context is current on one thread and cannot survive ``fork``: create
renderers in the process (and thread) that uses them; start worker processes
with ``spawn`` or ``forkserver``.
"""
from __future__ import annotations

import gc
import math
from dataclasses import dataclass
from typing import Iterable, Mapping, Sequence

import numpy as np

from ..assets import Part
from ..camera import Camera
from ..renderer import RenderBuffers, checked_poses, checked_vehicle_id, moved_camera
from ..scenario import Lighting
from .compat import import_pyrender
from .context import GLContext
from .labels import LabelPass, ids_of
from .meshes import colour_mesh, label_geometry

__all__ = ["GLRenderer", "gl_camera_pose", "sun_pose"]

# OpenCV camera axes (x right, y down, z forward) → OpenGL's (x right, y up, z back).
_CV_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])


def gl_camera_pose(camera: Camera) -> np.ndarray:
    """(4, 4) pose of pyrender's camera node (OpenGL axes) in the world.

    x_cam = R x_world + t  ⇒  T_world_from_cv = [R | t]⁻¹ = [Rᵀ | −Rᵀ t];
    T_world_from_gl = T_world_from_cv · diag(1, −1, −1, 1).
    """
    T_cv_from_world = np.eye(4)
    T_cv_from_world[:3, :3] = camera.R
    T_cv_from_world[:3, 3] = camera.t
    return np.linalg.inv(T_cv_from_world) @ _CV_TO_GL


def sun_pose(direction) -> np.ndarray:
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


def _shadow_centre(camera: Camera, extent_m: float) -> np.ndarray:
    """Where the optical axis meets the ground (z = 0), at most 1.5 extents away
    (horizontal views): the centre of the directional shadow map."""
    C = camera.center_world
    axis = camera.R[2]  # optical axis in the world
    lam = -C[2] / axis[2] if axis[2] < -1e-6 else math.inf
    centre = C + axis * min(lam, 1.5 * extent_m)
    centre[2] = 0.0
    return centre


def _make_scene(pr, camera: Camera, lighting: Lighting, znear_m: float, zfar_m: float):
    """pyrender's Scene of the camera and the sun: ``(scene, camera node)``."""
    sky = np.asarray(lighting.sky_color_rgb, dtype=np.float64)
    scene = pr.Scene(bg_color=[*sky, 1.0], ambient_light=[float(lighting.ambient)] * 3)
    K = camera.K
    if abs(K[0, 1]) > 1e-9:
        raise ValueError(f"renderer camera 'K': skew {K[0, 1]:g} is not supported by pyrender's camera")
    # pixel centres: OpenCV (i, j) = OpenGL (i + ½, j + ½)  ⇒  c_gl = c_cv + ½ (both axes;
    # pyrender's P[1][2] = 2 cy / H − 1 with the image read back flipped top-down)
    cam = pr.IntrinsicsCamera(fx=K[0, 0], fy=K[1, 1], cx=K[0, 2] + 0.5, cy=K[1, 2] + 0.5,
                              znear=znear_m, zfar=zfar_m)
    cam_node = scene.add(cam, pose=gl_camera_pose(camera))
    sun = pr.DirectionalLight(color=np.ones(3), intensity=float(lighting.sun_intensity))
    scene.add(sun, pose=sun_pose(lighting.sun_direction))
    return scene, cam_node


@dataclass(frozen=True, eq=False)
class _Vehicle:
    """One vehicle (or the static scene): its root node (posed; None for the static
    scene), colour nodes (pyrender), and its range in the label vertex buffer."""

    root: object
    colour_nodes: list
    label_first: int
    label_count: int
    double_sided: bool


class GLRenderer:
    """Renders one camera's view of a static scene plus posed vehicles (the
    :class:`~synth.renderer.Renderer` protocol, on OpenGL).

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
        self._pr, self.platform = import_pyrender(platform)
        from .colour import ColourRenderer  # subclasses pyrender's Renderer: imported once the platform is set

        self.camera = camera
        self.width, self.height = camera.width, camera.height
        self.shadows = bool(shadows)
        self._znear_m, self._zfar_m = float(znear_m), float(zfar_m)
        self._scene, cam_node = _make_scene(self._pr, camera, lighting, self._znear_m, self._zfar_m)
        self._labels = self._colour = None
        self._context = GLContext(self.width, self.height, self.platform)
        try:
            s = self._scene  # the lights never change: the colour pass's shader is specialised to them
            self._colour = ColourRenderer(self.width, self.height, (len(s.directional_light_nodes),
                                                                    len(s.point_light_nodes), len(s.spot_light_nodes)))
            self._offscreen = self._context.offscreen_framebuffers  # OSMesa: pyrender draws into its own buffer
            self._labels = LabelPass(self.width, self.height)
        except BaseException:
            self.close()
            raise
        # pyrender's matrices, once per camera pose (V = pose⁻¹, P from the intrinsics)
        self._cam_node = cam_node
        self._shadow_extent_m = float(shadow_extent_m)
        self._camera_matrices()
        self._vehicles: dict[int, _Vehicle] = {}
        self._static = self._add_group(0, tuple(static_parts))
        self._poses: dict[int, np.ndarray] = {}

    def _camera_matrices(self) -> None:
        """V, P (float32), the camera's location and the shadow map's box of the current camera."""
        V, P = self._colour._get_camera_matrices(self._scene)
        self._V32, self._P32 = np.asarray(V, np.float32), np.asarray(P, np.float32)
        self._cam_loc = self._scene.get_pose(self._cam_node)[:3, 3]
        if self.shadows:  # pyrender fits the map to the whole scene: ~1 m texels for a 700 m ground
            self._colour.shadow_box = (_shadow_centre(self.camera, self._shadow_extent_m), self._shadow_extent_m)

    def set_camera_pose(self, R: np.ndarray, t: np.ndarray) -> None:
        """Move the camera to ``x_cam = R x_world + t`` (intrinsics and size kept) for the
        renders that follow: the camera node's pose (colour pass), V and the camera's
        location (label pass) and the shadow map's box follow it."""
        self.camera = moved_camera(self.camera, R, t)
        self._scene.set_pose(self._cam_node, gl_camera_pose(self.camera))
        self._camera_matrices()

    # -- construction -------------------------------------------------------------
    def _add_group(self, vehicle_id: int, parts: Sequence[Part], parent=None) -> _Vehicle:
        """Nodes of one vehicle (or of the static scene, id 0).

        Draw calls dominate the cost, so the colour pass draws the parts merged by
        material (a car: paint, glass, underbody, tyres, plates = 5) and the label
        pass draws all of them as one range of its vertex buffer whose part-code
        attribute labels each part (shaders/label.frag).
        """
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
            node = self._pr.Node(name=f"{name}/colour/{group[0].name}", mesh=colour_mesh(self._pr, group, materials))
            self._scene.add_node(node, parent_node=parent)
            colour_nodes.append(node)
        first = count = 0
        if parts:
            first, count = self._labels.add(*label_geometry(parts))
        return _Vehicle(parent, colour_nodes, first, count, any(p.material.double_sided for p in parts))

    def add_vehicle(self, vehicle_id: int, parts: Sequence[Part]) -> None:
        """Upload a vehicle's parts (vehicle frame, from :func:`synth.assets.vehicle_parts`)
        once; it is hidden until a :meth:`render` poses it.

        ``vehicle_id`` in 1..65535, unique per renderer.  Part codes must fit 1..255.
        """
        vehicle_id = checked_vehicle_id(vehicle_id, parts, self._vehicles)
        root = self._pr.Node(name=f"vehicle_{vehicle_id}", matrix=np.eye(4))
        self._scene.add_node(root)
        self._vehicles[vehicle_id] = self._add_group(vehicle_id, parts, parent=root)

    @property
    def vehicle_ids(self) -> tuple[int, ...]:
        """The ids added so far."""
        return tuple(self._vehicles)

    # -- per frame ------------------------------------------------------------------
    def _pose_vehicles(self, T_world_from_vehicle: Mapping[int, np.ndarray]) -> None:
        poses = checked_poses(T_world_from_vehicle, self._vehicles)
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
        :class:`~synth.renderer.RenderBuffers`: a lit colour pass (pyrender) and one label pass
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
        self._context.make_current()
        self._colour.draw_list = draws
        self._colour.render(self._scene, flags)  # colour: drawn and resolved; read below
        groups = [(0, self._static, None)] + [(vid, self._vehicles[vid], T) for vid, T in poses.items()]
        self._labels.draw(self._V32, self._P32, self._label_draws(groups))
        color = self._colour.read_color()
        labels = self._labels.read_rgba()
        depth = self._labels.read_depth_m(self._znear_m, self._zfar_m)
        return RenderBuffers(color=color, depth_m=depth,
                             vehicle_id=ids_of(labels),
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
        self._context.make_current()
        self._labels.draw(self._V32, self._P32, self._label_draws(groups))
        return ids_of(self._labels.read_rgba())

    def render_alone(self, vehicle_id: int) -> np.ndarray:
        """(H, W) bool: the pixels of ``vehicle_id`` with nothing else drawn (its amodal
        mask), at the poses of the last :meth:`render`; all False if that render did
        not show it.  ``render_ids([vehicle_id]) == vehicle_id``."""
        vehicle_id = int(vehicle_id)
        if vehicle_id not in self._vehicles:
            raise KeyError(f"render_alone: vehicle id {vehicle_id} was never added to this renderer")
        return self.render_ids([vehicle_id]) == vehicle_id

    # -- lifetime -------------------------------------------------------------------
    def close(self) -> None:
        """Free the GL context (idempotent)."""
        context, self._context = getattr(self, "_context", None), None
        if context is None:
            return
        labels, self._labels = self._labels, None
        colour, self._colour = self._colour, None
        context.make_current()
        if labels is not None:
            labels.delete()
        if colour is not None:
            colour.delete()
        context.delete()
        gc.collect()  # as pyrender's OffscreenRenderer.delete

    def __enter__(self) -> "GLRenderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown: the GL library may be gone already
            pass
