"""Parts (:class:`synth.assets.Part`: trimesh + material) as GL buffers.

- :func:`colour_mesh`: one pyrender ``Mesh`` (one primitive) of parts that share a
  material, flat-shaded (each triangle its own three vertices and face normal).
- :func:`label_geometry`: the label pass's vertices of parts, with each vertex's
  part code.

Materials: colours in :class:`synth.assets.Material` are sRGB as displayed; they are
raised to 2.2 for pyrender, whose shader treats factors as linear and writes
``pow(c, 1/2.2)``.  Textures are uploaded as RGBA (alpha 255): pyrender uploads with
GL's default ``GL_UNPACK_ALIGNMENT = 4``, so an RGB texture whose row is not a
multiple of 4 bytes (the 605-px plate) would be read sheared.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ..assets import Material, Part

__all__ = ["srgb_to_linear", "colour_mesh", "label_geometry"]


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """pyrender treats colour factors as linear and writes pow(·, 1/2.2): factors
    given as displayed (sRGB) colours are raised to 2.2 first."""
    return np.power(np.clip(c, 0.0, 1.0), 2.2)


def _pyrender_material(pr, mat: Material):
    """pyrender's ``MetallicRoughnessMaterial`` of a :class:`Material`."""
    base = np.asarray(mat.base_color_rgba, dtype=np.float64)
    kwargs = dict(baseColorFactor=[*srgb_to_linear(base[:3]), base[3]],
                  metallicFactor=float(mat.metallic), roughnessFactor=float(mat.roughness),
                  doubleSided=bool(mat.double_sided))
    if mat.texture is not None:
        # RGBA: 4 bytes a pixel keeps every row 4-byte aligned (module docstring)
        rgb = np.asarray(mat.texture, dtype=np.uint8)
        tex = np.empty(rgb.shape[:2] + (4,), dtype=np.uint8)
        tex[..., :3] = rgb[..., :3]
        tex[..., 3] = 255
        kwargs["baseColorTexture"] = pr.Texture(source=tex, source_channels="RGBA")
        kwargs["baseColorFactor"] = [1.0, 1.0, 1.0, 1.0]
    return pr.MetallicRoughnessMaterial(**kwargs)


def colour_mesh(pr, parts: Sequence[Part], materials: dict):
    """One pyrender Mesh (one primitive) of ``parts`` merged, flat-shaded.

    The parts share one :class:`Material`; its pyrender material is cached in
    ``materials`` by ``id`` (shared paint, one plate texture), with the Material kept
    alive beside it so that the id stays unique.
    """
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
        materials[key] = (mat, _pyrender_material(pr, mat))
    prim = pr.Primitive(positions=np.concatenate(positions), normals=np.concatenate(normals),
                        texcoord_0=np.concatenate(texcoords) if texcoords else None,
                        material=materials[key][1])
    return pr.Mesh(primitives=[prim], is_visible=True)


def label_geometry(parts: Sequence[Part]) -> tuple[np.ndarray, np.ndarray]:
    """``(positions (N, 3) float32, codes (N,) float32)``: every triangle's three
    vertices of the parts, in part order, and each vertex's part code."""
    positions = [np.asarray(p.mesh.vertices, dtype=np.float32)[np.asarray(p.mesh.faces)].reshape(-1, 3)
                 for p in parts]
    codes = np.concatenate([np.full(len(x), int(p.code), dtype=np.float32) for x, p in zip(positions, parts)])
    return np.concatenate(positions), codes
