"""pyrender used the plain way: the reference the benchmarks compare against.

:class:`BarePyrender` renders the same meshes as :class:`synth.gl.GLRenderer` with
pyrender as shipped (only the import fixes of :mod:`synth.gl.compat`): one Scene,
one node per (vehicle, material) mesh, poses and ``is_visible`` set per frame, one
``OffscreenRenderer.render`` call (colour + depth, no segmentation).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ..assets import Part
from ..scenario import Scenario
from .compat import import_pyrender
from .meshes import srgb_to_linear
from .renderer import gl_camera_pose, sun_pose

__all__ = ["BarePyrender"]


class BarePyrender:
    """pyrender used the plain way: one Scene, one node per (vehicle, material) mesh,
    poses and ``is_visible`` set per frame, one ``OffscreenRenderer.render`` call."""

    def __init__(self, scenario: Scenario, static_parts: Sequence[Part], vehicles: dict[int, Sequence[Part]],
                 platform: str | None = None):
        pr, _ = import_pyrender(platform)
        self._pr = pr
        cam, light = scenario.camera, scenario.lighting
        self.scene = pr.Scene(bg_color=[*light.sky_color_rgb, 1.0], ambient_light=[float(light.ambient)] * 3)
        K = cam.K
        self.scene.add(pr.IntrinsicsCamera(K[0, 0], K[1, 1], K[0, 2] + 0.5, K[1, 2] + 0.5, znear=0.5, zfar=800.0),
                       pose=gl_camera_pose(cam))
        self.scene.add(pr.DirectionalLight(color=np.ones(3), intensity=float(light.sun_intensity)),
                       pose=sun_pose(light.sun_direction))
        self._to_linear = srgb_to_linear
        for mesh in self._meshes(static_parts):
            self.scene.add(mesh)
        self.nodes: dict[int, list] = {}
        for vid, parts in vehicles.items():
            self.nodes[vid] = [self.scene.add(m, pose=np.eye(4)) for m in self._meshes(parts)]
        self.renderer = pr.OffscreenRenderer(cam.width, cam.height)

    def _meshes(self, parts: Sequence[Part]) -> list:
        pr = self._pr
        groups: dict[int, list[Part]] = {}
        for p in parts:
            groups.setdefault(id(p.material), []).append(p)
        out = []
        for group in groups.values():
            mat = group[0].material
            pos = np.concatenate([np.asarray(p.mesh.vertices, np.float32)[p.mesh.faces].reshape(-1, 3) for p in group])
            nrm = np.concatenate([np.repeat(np.asarray(p.mesh.face_normals, np.float32), 3, axis=0) for p in group])
            base = np.asarray(mat.base_color_rgba, np.float64)
            kw = dict(baseColorFactor=[*self._to_linear(base[:3]), base[3]], metallicFactor=float(mat.metallic),
                      roughnessFactor=float(mat.roughness), doubleSided=bool(mat.double_sided))
            uv = None
            if mat.texture is not None:
                uv = np.concatenate([np.asarray(p.mesh.visual.uv, np.float32)[p.mesh.faces].reshape(-1, 2)
                                     for p in group])
                rgb = np.asarray(mat.texture, np.uint8)[..., :3]
                tex = np.concatenate([rgb, np.full(rgb.shape[:2] + (1,), 255, np.uint8)], axis=-1)
                kw.update(baseColorTexture=pr.Texture(source=tex, source_channels="RGBA"), baseColorFactor=[1.0] * 4)
            prim = pr.Primitive(positions=pos, normals=nrm, texcoord_0=uv, material=pr.MetallicRoughnessMaterial(**kw))
            out.append(pr.Mesh(primitives=[prim]))
        return out

    def render(self, T_world_from_vehicle: dict[int, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """(color (H, W, 3) uint8, depth (H, W) float32) of pyrender's ``render``."""
        for vid, nodes in self.nodes.items():
            T = T_world_from_vehicle.get(vid)
            for n in nodes:
                n.mesh.is_visible = T is not None
                if T is not None:
                    self.scene.set_pose(n, T)
        return self.renderer.render(self.scene)

    def close(self) -> None:
        self.renderer.delete()
