"""Meshes and textures: vehicle bodies with glass, wheels and licence plates;
road with lane markings; static occluders.  Pure trimesh/numpy/cv2, no GL.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import cv2
import numpy as np
import trimesh


class PartCode(IntEnum):
    """What a rendered pixel belongs to.  1..11 are the model's kernels K1..K11."""

    NONE = 0
    # 1..11: kernel faces K1..K11 (see synth.vehicle.KERNELS)
    PLATE_FRONT = 12
    PLATE_REAR = 13
    WHEEL = 14
    BOTTOM = 15
    ROAD = 20
    MARKING = 21
    OCCLUDER = 30


@dataclass(frozen=True)
class Material:
    """Surface appearance.  ``base_color_rgba`` in 0..1; ``texture`` an (H, W, 3)
    uint8 RGB image mapped through the mesh's UVs (then base colour is white)."""

    base_color_rgba: tuple[float, float, float, float] = (0.8, 0.8, 0.8, 1.0)
    metallic: float = 0.0
    roughness: float = 0.8
    texture: np.ndarray | None = None
    double_sided: bool = False


@dataclass(frozen=True)
class Part:
    """One drawable piece: a mesh in its owner's local frame (vehicle frame for a
    vehicle's parts, world frame for static parts), its material and part code."""

    name: str
    mesh: trimesh.Trimesh
    material: Material
    code: int


# ---------------------------------------------------------------------------
# Everything below is added to the contract above: mesh builders.
# ---------------------------------------------------------------------------
from .plates import plate_texture  # noqa: E402
from .scenario.model import OCCLUDER_KINDS, ROAD_KINDS, Occluder, Road  # noqa: E402
from .vehicle import (  # noqa: E402
    BOTTOM_FACE, GLASS_KERNELS, KERNEL_NAMES, KERNELS, VehicleShape, plate_corners_vehicle, preset,
    vertices_vehicle,
)

__all__ = [
    "PartCode", "Material", "Part", "vehicle_parts", "road_parts", "occluder_parts", "body_mesh",
    "transform_parts", "WHEEL_RADIUS_EXTRA_M", "WHEEL_WIDTH_M", "MARKING_LIFT_M",
]

#: A wheel's radius is the clearance plus this (metres): it touches the road and
#: rises into the body.
WHEEL_RADIUS_EXTRA_M = 0.12
#: Tyre width (metres); the wheel's outer face is 2 cm inside the body side, so
#: wheels show only below the body and never leave the model's silhouette.
WHEEL_WIDTH_M = 0.22
WHEEL_INSET_M = 0.02
WHEEL_SEGMENTS = 20
#: Lane markings float this far above the asphalt (metres): clear of z-fighting
#: with a 24-bit depth buffer out to ~300 m at znear = 0.5 m.
MARKING_LIFT_M = 0.01

_GLASS = Material(base_color_rgba=(0.05, 0.07, 0.09, 1.0), metallic=0.0, roughness=0.15)
_TYRE = Material(base_color_rgba=(0.04, 0.04, 0.04, 1.0), metallic=0.0, roughness=0.9)
_UNDERBODY = Material(base_color_rgba=(0.08, 0.08, 0.08, 1.0), metallic=0.0, roughness=0.9)
_ASPHALT = Material(base_color_rgba=(0.24, 0.24, 0.25, 1.0), metallic=0.0, roughness=0.95)
_GRASS = Material(base_color_rgba=(0.30, 0.45, 0.20, 1.0), metallic=0.0, roughness=1.0)
_PAINT_WHITE = Material(base_color_rgba=(0.92, 0.92, 0.90, 1.0), metallic=0.0, roughness=0.7)
_BARK = Material(base_color_rgba=(0.35, 0.24, 0.14, 1.0), metallic=0.0, roughness=0.95)
_LEAVES = Material(base_color_rgba=(0.16, 0.38, 0.12, 1.0), metallic=0.0, roughness=0.95)
_METAL_GREY = Material(base_color_rgba=(0.55, 0.56, 0.58, 1.0), metallic=0.3, roughness=0.5)


def _check_rgb(name: str, rgb) -> tuple[float, float, float]:
    try:
        c = tuple(float(v) for v in rgb)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected three numbers in 0..1, found {rgb!r}") from None
    if len(c) != 3 or not all(0.0 <= v <= 1.0 for v in c):
        raise ValueError(f"{name}: expected three numbers in 0..1, found {rgb!r}")
    return c  # type: ignore[return-value]


def _paint(rgb: tuple[float, float, float]) -> Material:
    """Car paint: a little metallic, fairly glossy."""
    return Material(base_color_rgba=(*rgb, 1.0), metallic=0.25, roughness=0.35)


def _polygon_mesh(points: np.ndarray) -> trimesh.Trimesh:
    """A planar convex polygon (N, 3), counter-clockwise seen from outside, as a
    triangle fan (0, i, i+1): the winding, hence the normal, is kept."""
    n = len(points)
    faces = np.array([[0, i, i + 1] for i in range(1, n - 1)], dtype=np.int64)
    return trimesh.Trimesh(vertices=np.asarray(points, dtype=np.float64), faces=faces, process=False)


def _quads_mesh(quads: np.ndarray, uvs: np.ndarray | None = None) -> trimesh.Trimesh:
    """(Q, 4, 3) quads, each counter-clockwise seen from its front, as one mesh;
    optional (Q, 4, 2) UVs."""
    quads = np.asarray(quads, dtype=np.float64).reshape(-1, 4, 3)
    base = 4 * np.arange(len(quads))[:, None]
    faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]], axis=0)
    mesh = trimesh.Trimesh(vertices=quads.reshape(-1, 3), faces=faces, process=False)
    if uvs is not None:
        mesh.visual = trimesh.visual.TextureVisuals(uv=np.asarray(uvs, dtype=np.float64).reshape(-1, 2))
    return mesh


def _box_mesh(extents, center) -> trimesh.Trimesh:
    """An axis-aligned box, outward-wound."""
    return trimesh.creation.box(extents=extents, transform=trimesh.transformations.translation_matrix(center))


def _yaw_transform(x: float, y: float, yaw: float, z: float = 0.0) -> np.ndarray:
    """(4, 4) T = translation(x, y, z) · Rz(yaw)."""
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = (x, y, z)
    return T


def transform_parts(parts, T: np.ndarray, code: int | None = None) -> tuple[Part, ...]:
    """Copies of ``parts`` with their meshes moved by the (4, 4) rigid ``T`` (and
    their code replaced by ``code`` if given)."""
    out = []
    for p in parts:
        m = p.mesh.copy()
        m.apply_transform(T)
        out.append(Part(name=p.name, mesh=m, material=p.material, code=p.code if code is None else int(code)))
    return tuple(out)


# -- vehicles -------------------------------------------------------------------
def body_mesh(shape: VehicleShape) -> trimesh.Trimesh:
    """The closed body surface: the 11 kernel faces and the bottom, vertices merged
    (vehicle frame, metres).  Watertight, outward-wound."""
    V = vertices_vehicle(shape)
    faces = []
    for face in (*KERNELS, BOTTOM_FACE):
        faces += [[face[0], face[i], face[i + 1]] for i in range(1, len(face) - 1)]
    return trimesh.Trimesh(vertices=V, faces=np.array(faces), process=False)


def _wheels_mesh(shape: VehicleShape) -> trimesh.Trimesh:
    """Four tyres, axes along y, touching z = 0, at x = ±0.3 L, inside the body sides."""
    r = shape.clearance + WHEEL_RADIUS_EXTRA_M
    # A cylinder along z, turned so its axis lies along y (Rx(90°)).
    base = trimesh.creation.cylinder(radius=r, height=WHEEL_WIDTH_M, sections=WHEEL_SEGMENTS)
    base.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    y = shape.width / 2 - WHEEL_INSET_M - WHEEL_WIDTH_M / 2
    wheels = []
    for sx in (0.3, -0.3):
        for sy in (1, -1):
            w = base.copy()
            w.apply_translation((sx * shape.length, sy * y, r))
            wheels.append(w)
    return trimesh.util.concatenate(wheels)


def vehicle_parts(shape: VehicleShape, color_rgb, plate_text: str, plate_style: str) -> tuple[Part, ...]:
    """The drawable parts of one vehicle, in the vehicle frame (metres).

    Parameters
    ----------
    shape : the 12 shape parameters
    color_rgb : body colour, three floats in 0..1
    plate_text, plate_style : the licence plate (see :mod:`synth.plates`)

    Returns
    -------
    15 parts: ``kernel_1..kernel_11`` (code = kernel index 1..11; the glass kernels
    dark glass, the others painted ``color_rgb``), ``bottom`` (BOTTOM), ``wheels``
    (WHEEL: four tyres in one mesh, extra geometry, not model vertices),
    ``plate_front`` / ``plate_rear`` (PLATE_FRONT / PLATE_REAR: quads at exactly
    :func:`synth.vehicle.plate_corners_vehicle`, textured so they read correctly
    when faced).  Every face is wound counter-clockwise seen from outside.
    """
    rgb = _check_rgb("vehicle color_rgb", color_rgb)
    paint = _paint(rgb)
    V = vertices_vehicle(shape)
    parts: list[Part] = []
    for k, face in enumerate(KERNELS):
        parts.append(Part(name=f"kernel_{k + 1}_{KERNEL_NAMES[k]}", mesh=_polygon_mesh(V[list(face)]),
                          material=_GLASS if k in GLASS_KERNELS else paint, code=k + 1))
    parts.append(Part(name="bottom", mesh=_polygon_mesh(V[list(BOTTOM_FACE)]), material=_UNDERBODY,
                      code=PartCode.BOTTOM))
    parts.append(Part(name="wheels", mesh=_wheels_mesh(shape), material=_TYRE, code=PartCode.WHEEL))
    texture = plate_texture(plate_text, plate_style)
    plate_material = Material(base_color_rgba=(1.0, 1.0, 1.0, 1.0), metallic=0.0, roughness=0.6, texture=texture)
    # Corners TL, TR, BR, BL (facing the plate) run clockwise seen from outside:
    # reverse them for an outward normal.  UV (trimesh's, v up): TL (0, 1), TR (1, 1),
    # BR (1, 0), BL (0, 0) → the image's row 0 is the plate's top, column 0 its left.
    order = [0, 3, 2, 1]
    uv = np.array([[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]])[order]
    for key, code in (("front", PartCode.PLATE_FRONT), ("rear", PartCode.PLATE_REAR)):
        corners = plate_corners_vehicle(shape)[key]
        parts.append(Part(name=f"plate_{key}", mesh=_quads_mesh(corners[order][None], uv[None]),
                          material=plate_material, code=code))
    return tuple(parts)


# -- road -----------------------------------------------------------------------
def _ground_quads(xs: np.ndarray, ys: np.ndarray, inside) -> tuple[np.ndarray, np.ndarray]:
    """Split the grid of cells between sorted breakpoints ``xs`` × ``ys`` (z = 0) into
    cells whose centre satisfies ``inside(x, y)`` and the rest: two (Q, 4, 3) arrays
    of upward-facing quads.  The cells tile the plane without overlap, so road and
    ground never z-fight."""
    road, ground = [], []
    for x0, x1 in zip(xs[:-1], xs[1:]):
        for y0, y1 in zip(ys[:-1], ys[1:]):
            q = [[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]]  # ccw from above
            (road if inside((x0 + x1) / 2, (y0 + y1) / 2) else ground).append(q)
    return np.array(road).reshape(-1, 4, 3), np.array(ground).reshape(-1, 4, 3)


def _rect(x0: float, x1: float, y0: float, y1: float, z: float) -> list[list[float]]:
    """An upward-facing quad [x0, x1] × [y0, y1] at height z."""
    x0, x1 = min(x0, x1), max(x0, x1)
    y0, y1 = min(y0, y1), max(y0, y1)
    return [[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]]


def _line_along_x(x0: float, x1: float, y: float, width: float, z: float, dash: tuple[float, float] | None):
    """Quads of a marking line along x from x0 to x1 centred on y; ``dash`` =
    (dash length, gap) for a dashed line, None for solid."""
    if x1 - x0 <= 1e-6:
        return []
    if dash is None:
        return [_rect(x0, x1, y - width / 2, y + width / 2, z)]
    d, g = dash
    # dashes on a global grid (phase 0 at x = 0) so both road halves line up
    k0 = np.floor(x0 / (d + g))
    out = []
    k = k0
    while k * (d + g) < x1:
        a, b = max(k * (d + g), x0), min(k * (d + g) + d, x1)
        if b - a > 0.05:
            out.append(_rect(a, b, y - width / 2, y + width / 2, z))
        k += 1
    return out


_MARK_W = 0.15  # line width (m)
_DASH = (3.0, 6.0)  # dash, gap (m)
_STOP_W = 0.40  # stop line width (m)


def _road_markings_x(road: Road, x_ranges: list[tuple[float, float]]) -> list:
    """Markings of a road along x, restricted to the given x intervals."""
    n, w, z = road.lanes_per_direction, road.lane_width_m, MARKING_LIFT_M
    quads: list = []
    for x0, x1 in x_ranges:
        quads += _line_along_x(x0, x1, 0.0, _MARK_W, z, None)  # centre line
        for side in (-1, 1):
            quads += _line_along_x(x0, x1, side * (n * w + 0.10), _MARK_W, z, None)  # edge lines
            for k in range(1, n):
                quads += _line_along_x(x0, x1, side * k * w, _MARK_W, z, _DASH)  # lane lines
    return quads


def _rot90(quads: np.ndarray) -> np.ndarray:
    """Turn quads by +90° about z, (x, y, z) → (−y, x, z): the x road's markings onto
    the y road's (a rotation keeps the winding and the right-hand traffic)."""
    q = np.asarray(quads, dtype=np.float64).reshape(-1, 4, 3)
    return np.stack([-q[..., 1], q[..., 0], q[..., 2]], axis=-1)


def road_parts(road: Road) -> tuple[Part, ...]:
    """The road, its markings and the ground around it, in the world frame (z = 0).

    ``straight``: asphalt x ∈ [−length/2, length/2], |y| ≤ half_width + shoulder.
    ``intersection``: that plus the same road along y, crossing at the origin, with
    stop lines 1 m before the crossing on the incoming lanes (traffic on the right).
    Ground (grass) tiles the rest of a square 250 m beyond the roads' ends.

    Returns
    -------
    parts ``asphalt`` (ROAD), ``ground`` (ROAD), ``markings`` (MARKING, white quads
    ``MARKING_LIFT_M`` above the asphalt).
    """
    if road.kind not in ROAD_KINDS:
        raise ValueError(f"road kind: expected one of {', '.join(ROAD_KINDS)}, found {road.kind!r}")
    half_l = road.length_m / 2
    rw = road.half_width_m + road.shoulder_m  # asphalt half-width
    G = max(half_l, rw) + 250.0
    cross = road.kind == "intersection"
    bx = [-G, -half_l, -rw, rw, half_l, G]
    xs = np.unique(np.array(bx))
    ys = xs.copy()

    def inside(x: float, y: float) -> bool:
        on_x = abs(x) <= half_l and abs(y) <= rw
        on_y = cross and abs(y) <= half_l and abs(x) <= rw
        return on_x or on_y

    asphalt, ground = _ground_quads(xs, ys, inside)
    hw = road.half_width_m
    if cross:
        stop_x = rw + 1.0 + _STOP_W / 2
        ranges = [(-half_l, -stop_x + _STOP_W / 2), (stop_x - _STOP_W / 2, half_l)]
        marks = _road_markings_x(road, ranges)
        # Stop lines: +x-bound lanes (y < 0) stop at x = −stop_x; −x-bound (y > 0) at +stop_x.
        marks.append(_rect(-stop_x - _STOP_W / 2, -stop_x + _STOP_W / 2, -hw, -_MARK_W / 2, MARKING_LIFT_M))
        marks.append(_rect(stop_x - _STOP_W / 2, stop_x + _STOP_W / 2, _MARK_W / 2, hw, MARKING_LIFT_M))
        marks_x = np.array(marks).reshape(-1, 4, 3)
        # The y road is the x road turned by +90°: its +y-bound lanes at x > 0.
        marks_all = np.concatenate([marks_x, _rot90(marks_x)], axis=0)
    else:
        marks_all = np.array(_road_markings_x(road, [(-half_l, half_l)])).reshape(-1, 4, 3)
    return (
        Part(name="asphalt", mesh=_quads_mesh(asphalt), material=_ASPHALT, code=PartCode.ROAD),
        Part(name="ground", mesh=_quads_mesh(ground), material=_GRASS, code=PartCode.ROAD),
        Part(name="markings", mesh=_quads_mesh(marks_all), material=_PAINT_WHITE, code=PartCode.MARKING),
    )


# -- occluders ------------------------------------------------------------------
def _sign_face_texture() -> np.ndarray:
    """(128, 128, 3) uint8: a blue information sign with a white border and a white
    up-arrow (deterministic)."""
    img = np.full((128, 128, 3), (20, 70, 160), dtype=np.uint8)
    cv2.rectangle(img, (5, 5), (122, 122), (245, 245, 245), 6)
    arrow = np.array([[64, 20], [100, 62], [76, 62], [76, 108], [52, 108], [52, 62], [28, 62]], np.int32)
    cv2.fillPoly(img, [arrow], (245, 245, 245), cv2.LINE_AA)
    return img


def _windows_texture(wall_rgb) -> np.ndarray:
    """(64, 64, 3) uint8: one 3 m × 3 m facade tile, wall colour with one window."""
    img = np.empty((64, 64, 3), dtype=np.uint8)
    img[:] = np.round(np.asarray(wall_rgb) * 255).astype(np.uint8)
    img[14:46, 14:50] = (40, 52, 66)  # glass
    img[29:31, 14:50] = (200, 200, 200)  # transom
    return img


def _box_quads(w: float, d: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The four upright sides of a box [−w/2, w/2] × [−d/2, d/2] × [0, h] as (4, 4, 3)
    outward quads (ccw from outside), with UVs in metres / 3 (one facade tile per
    3 m), and the roof quad (1, 4, 3)."""
    a, b = w / 2, d / 2
    corners = np.array([[a, -b], [a, b], [-a, b], [-a, -b]])  # ccw from above
    sides, uvs = [], []
    for i in range(4):
        p, q = corners[i], corners[(i + 1) % 4]
        run = float(np.linalg.norm(q - p))
        # seen from outside, p → q runs left to right along the bottom edge
        sides.append([[*p, 0.0], [*q, 0.0], [*q, h], [*p, h]])
        uvs.append([[0.0, 0.0], [run / 3, 0.0], [run / 3, h / 3], [0.0, h / 3]])
    roof = np.array([[[a, -b, h], [a, b, h], [-a, b, h], [-a, -b, h]]])
    return np.array(sides), np.array(uvs), roof


def occluder_parts(occ: Occluder) -> tuple[Part, ...]:
    """The parts of a static occluder in the world frame, all with code OCCLUDER.

    Local frame: origin on the ground at ``(x_m, y_m)``, x along ``yaw_rad``.
    ``sign``: pole of ``height_m`` with a panel ``width_m`` (along x) ×
    ``panel_height_m`` at its top, its sign face looking along local −y;
    ``pole``: cylinder ``width_m`` across; ``tree``: trunk and a low-poly crown of
    ``width_m`` across, top at ``height_m``; ``wall``: box ``width_m`` × ``depth_m`` ×
    ``height_m``; ``building``: the same box with a window facade texture;
    ``overpass``: a deck ``width_m`` (span, along x) × ``depth_m`` × ``panel_height_m``
    with its top at ``height_m``, on a pier (1.2 m × 0.8 ``depth_m``) at each end;
    ``parked_truck``: the ``truck`` preset's vehicle parts parked there.
    """
    if occ.kind not in OCCLUDER_KINDS:
        raise ValueError(f"occluder kind: expected one of {', '.join(OCCLUDER_KINDS)}, found {occ.kind!r}")
    rgb = _check_rgb("occluder color_rgb", occ.color_rgb)
    body = Material(base_color_rgba=(*rgb, 1.0), metallic=0.0, roughness=0.8)
    T = _yaw_transform(occ.x_m, occ.y_m, occ.yaw_rad)
    W, D, H = float(occ.width_m), float(occ.depth_m), float(occ.height_m)
    code = PartCode.OCCLUDER
    local: list[Part] = []
    if occ.kind == "sign":
        ph = min(float(occ.panel_height_m), 0.9 * H)
        pole = trimesh.creation.cylinder(radius=0.04, height=H, sections=12)
        pole.apply_translation((0, 0, H / 2))
        panel = _box_mesh((W, 0.03, ph), (0, -0.06, H - ph / 2))  # in front of the pole
        y = -0.06 - 0.015 - 0.003  # the face, 3 mm proud of the panel
        z0, z1 = H - ph, H
        # Seen from −y (looking along +y) the face's left is −x: u runs along +x, v up;
        # (−W/2, z0) → (W/2, z0) → (W/2, z1) is counter-clockwise from −y.
        face = np.array([[[-W / 2, y, z0], [W / 2, y, z0], [W / 2, y, z1], [-W / 2, y, z1]]])
        uv = np.array([[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]])
        local += [Part("sign_pole", pole, _METAL_GREY, code), Part("sign_panel", panel, _METAL_GREY, code),
                  Part("sign_face", _quads_mesh(face, uv),
                       Material(roughness=0.6, base_color_rgba=(1.0, 1.0, 1.0, 1.0), texture=_sign_face_texture()),
                       code)]
    elif occ.kind == "pole":
        pole = trimesh.creation.cylinder(radius=W / 2, height=H, sections=16)
        pole.apply_translation((0, 0, H / 2))
        local.append(Part("pole", pole, body, code))
    elif occ.kind == "tree":
        crown_r = min(W / 2, 0.45 * H)
        trunk_h = H - 1.6 * crown_r
        trunk = trimesh.creation.cylinder(radius=max(0.08, 0.12 * crown_r), height=trunk_h + 0.3 * crown_r,
                                          sections=10)
        trunk.apply_translation((0, 0, (trunk_h + 0.3 * crown_r) / 2))
        crown = trimesh.creation.icosphere(subdivisions=1, radius=crown_r)
        crown.apply_scale((1.0, 1.0, 0.8))
        crown.apply_translation((0, 0, H - 0.8 * crown_r))
        local += [Part("tree_trunk", trunk, _BARK, code), Part("tree_crown", crown, _LEAVES, code)]
    elif occ.kind == "wall":
        local.append(Part("wall", _box_mesh((W, D, H), (0, 0, H / 2)), body, code))
    elif occ.kind == "overpass":
        deck_t = min(float(occ.panel_height_m), 0.9 * H)
        pier_w = min(1.2, W / 4)  # a pier at each end of the span, under the deck
        local.append(Part("overpass_deck", _box_mesh((W, D, deck_t), (0, 0, H - deck_t / 2)), body, code))
        for side in (-1.0, 1.0):
            pier = _box_mesh((pier_w, 0.8 * D, H - deck_t), (side * (W - pier_w) / 2, 0, (H - deck_t) / 2))
            local.append(Part("overpass_pier", pier, body, code))
    elif occ.kind == "building":
        sides, uvs, roof = _box_quads(W, D, H)
        facade = Material(base_color_rgba=(1.0, 1.0, 1.0, 1.0), roughness=0.85, texture=_windows_texture(rgb))
        local += [Part("building_facade", _quads_mesh(sides, uvs), facade, code),
                  Part("building_roof", _quads_mesh(roof), body, code)]
    else:  # parked_truck
        truck = vehicle_parts(preset("truck"), rgb, "PARK 01", "eu")
        return transform_parts(truck, T, code=code)
    return transform_parts(local, T)
