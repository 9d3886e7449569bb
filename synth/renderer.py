"""The render seam: what the pipeline needs from a renderer, and the buffers it returns.

:class:`Renderer` is the protocol :mod:`synth.generate` (and anything else that
renders) programs against; its implementations are the GL backend
(:class:`synth.gl.GLRenderer`: pyrender, EGL or OSMesa — the only code that imports
pyrender or OpenGL) and a CPU stand-in (:class:`synth.cpu_renderer.CpuRenderer`:
numpy, for tests without GL).  :func:`open_gl_renderer` makes the GL one without
importing the backend before it is needed.  docs/architecture.md, "The render seam".
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterable, Mapping, Protocol, Sequence, runtime_checkable

import numpy as np

from .assets import Part
from .camera import Camera
from .scenario import Lighting

__all__ = ["MAX_VEHICLE_ID", "RenderBuffers", "Renderer", "RendererFactory", "checked_poses", "checked_vehicle_id",
           "open_gl_renderer", "moved_camera"]

#: Vehicle ids fit 16 bits (the label buffers are uint16; 0 = no vehicle).
MAX_VEHICLE_ID = 0xFFFF


@dataclass(frozen=True, eq=False)
class RenderBuffers:
    """One rendered frame (pinhole camera: the caller applies lens distortion).

    Attributes
    ----------
    color : (H, W, 3) uint8 RGB, lit (antialiased on EGL)
    depth_m : (H, W) float32, camera z in metres of what is seen; 0 where nothing
        (sky).  The depth of exactly the labels below.
    vehicle_id : (H, W) uint16, the id of the vehicle seen; 0 = no vehicle
    part : (H, W) uint8, the :class:`~synth.assets.PartCode` of what is seen
        (1..11 = kernels K1..K11, plates, wheels, road, markings, occluders; 0 = sky)
    """

    color: np.ndarray
    depth_m: np.ndarray
    vehicle_id: np.ndarray
    part: np.ndarray


@runtime_checkable
class Renderer(Protocol):
    """A renderer of one camera's view of a static scene and posed vehicles.

    Made by a :data:`RendererFactory` from ``(camera, static_parts, lighting,
    platform=...)``: the camera (pinhole; ``camera.dist`` is ignored), the static
    parts (road, markings, occluders; world frame) and the lighting never change,
    except the camera's pose, which :meth:`set_camera_pose` moves (a moving camera).
    Use from one thread; ``close()`` (or ``with``) frees what it holds.
    """

    #: What renders: ``"egl"``, ``"osmesa"`` (GL) or ``"cpu"``.
    platform: str

    def add_vehicle(self, vehicle_id: int, parts: Sequence[Part]) -> None:
        """Add a vehicle (id 1..:data:`MAX_VEHICLE_ID`, unique; parts in its vehicle
        frame) once; it is hidden until a :meth:`render` poses it.  Raises
        ValueError for a bad or repeated id, or no parts."""

    def set_camera_pose(self, R: np.ndarray, t: np.ndarray) -> None:
        """Move the camera to ``x_cam = R x_world + t`` (intrinsics and image size kept)
        for the renders that follow; a bad pose raises ValueError (``CameraError``)."""

    def render(self, T_world_from_vehicle: Mapping[int, np.ndarray]) -> RenderBuffers:
        """Render a frame: colour, vehicle ids, part codes, depth.  Vehicles not in
        the mapping (id → (4, 4) pose of its vehicle frame in the world) are hidden;
        an id never added raises KeyError."""

    def render_ids(self, vehicle_ids: Iterable[int]) -> np.ndarray:
        """(H, W) uint16: the ids of only ``vehicle_ids`` drawn (no static scene, no
        other vehicle), 0 elsewhere, at the poses of the last :meth:`render`; ids it
        did not show are not drawn.  Where two overlap the nearer one's id is seen:
        groups whose image boxes are apart give each one's amodal silhouette."""

    def close(self) -> None:
        """Free what the renderer holds (idempotent)."""

    def __enter__(self) -> "Renderer": ...

    def __exit__(self, *exc) -> None: ...


#: ``factory(camera, static_parts, lighting, platform=None) -> Renderer``.
RendererFactory = Callable[..., Renderer]


def open_gl_renderer(camera: Camera, static_parts: Sequence[Part], lighting: Lighting,
                     platform: str | None = None, **options) -> Renderer:
    """The GL backend's renderer (:class:`synth.gl.GLRenderer`; ``options`` are its
    keywords), importing the backend only now."""
    from .gl import GLRenderer

    return GLRenderer(camera, static_parts, lighting, platform, **options)


def checked_vehicle_id(vehicle_id, parts: Sequence[Part], added: Iterable[int]) -> int:
    """``add_vehicle``'s argument check, the same for every backend: an integer id in
    1..MAX_VEHICLE_ID not added before, with at least one part; returns it as an int."""
    if isinstance(vehicle_id, bool) or not isinstance(vehicle_id, (int, np.integer)) \
            or not 1 <= int(vehicle_id) <= MAX_VEHICLE_ID:
        raise ValueError(f"vehicle_id: expected an integer in 1..{MAX_VEHICLE_ID}, found {vehicle_id!r}")
    vehicle_id = int(vehicle_id)
    if vehicle_id in set(added):
        raise ValueError(f"vehicle_id {vehicle_id}: already added to this renderer")
    if not parts:
        raise ValueError(f"vehicle_id {vehicle_id}: expected at least one part, found none")
    return vehicle_id


def checked_poses(T_world_from_vehicle: Mapping[int, np.ndarray], added: Iterable[int]) -> dict[int, np.ndarray]:
    """A frame's poses as ``{int id: float64 (4, 4)}``, checked the same way by every
    backend: each id was added (``add_vehicle``), each pose a finite 4 × 4 matrix."""
    added = set(added)
    poses = {}
    for vid, T in T_world_from_vehicle.items():
        if int(vid) not in added:
            unknown = sorted(set(int(k) for k in T_world_from_vehicle) - added)
            raise KeyError(f"render: vehicle id(s) {unknown} were never added (add_vehicle) to this renderer")
        T = np.array(T, dtype=np.float64)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise ValueError(f"render: T_world_from_vehicle[{vid}]: expected a finite (4, 4) matrix, "
                             f"found shape {T.shape}")
        poses[int(vid)] = T
    return poses


def moved_camera(camera: Camera, R: np.ndarray, t: np.ndarray) -> Camera:
    """``set_camera_pose``'s camera, the same for every backend: ``camera``'s
    intrinsics, distortion and size at the pose ``x_cam = R x_world + t`` (checked
    by :class:`~synth.camera.Camera`: a rotation, finite numbers)."""
    return Camera(K=camera.K, R=R, t=t, width=camera.width, height=camera.height, dist=camera.dist)
