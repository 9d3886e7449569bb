"""Meshes of vehicles, road and occluders (pure trimesh, no GL)."""
import numpy as np
import pytest
import trimesh

from synth.assets import (MARKING_LIFT_M, Part, PartCode, body_mesh, occluder_parts, road_parts, vehicle_parts)
from synth.scenario import OCCLUDER_KINDS, ROAD_KINDS, Occluder, Road
from synth.vehicle import (KERNELS, VEHICLE_TYPES, face_normals_vehicle, plate_corners_vehicle, preset,
                           sample_shape)

SHAPES = [preset(t) for t in VEHICLE_TYPES] + [sample_shape(t, np.random.default_rng(i)) for i, t in
                                               enumerate(VEHICLE_TYPES)]
VEHICLE_CODES = set(range(1, 12)) | {PartCode.BOTTOM, PartCode.WHEEL, PartCode.PLATE_FRONT, PartCode.PLATE_REAR}


def _parts(shape):
    return vehicle_parts(shape, (0.7, 0.1, 0.1), "AB-1234", "eu")


def _by_code(parts):
    return {p.code: p for p in parts}


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: f"L{s.length:.2f}")
def test_body_surface_is_watertight_and_outward(shape):
    parts = _parts(shape)
    surface = [p.mesh for p in parts if 1 <= p.code <= 11 or p.code == PartCode.BOTTOM]
    assert len(surface) == 12
    body = trimesh.util.concatenate(surface)
    body.merge_vertices()
    assert body.is_watertight and body.is_winding_consistent
    assert body.volume > 0  # outward normals
    assert body_mesh(shape).is_watertight
    assert body.volume == pytest.approx(body_mesh(shape).volume, rel=1e-9)


@pytest.mark.parametrize("shape", SHAPES[:8], ids=VEHICLE_TYPES)
def test_every_part_code_present_once(shape):
    codes = [int(p.code) for p in _parts(shape)]
    assert set(codes) == VEHICLE_CODES
    assert len(codes) == len(VEHICLE_CODES)
    assert all(isinstance(p, Part) for p in _parts(shape))


@pytest.mark.parametrize("shape", SHAPES[:8], ids=VEHICLE_TYPES)
def test_kernel_faces_are_the_model_faces_with_its_normals(shape):
    parts = _by_code(_parts(shape))
    V = shape.vertices()
    normals = face_normals_vehicle(shape)
    for k, face in enumerate(KERNELS):
        mesh = parts[k + 1].mesh
        np.testing.assert_array_equal(mesh.vertices, V[list(face)])
        # flat: every triangle of a face has the face's (outward) normal
        np.testing.assert_allclose(mesh.face_normals, np.tile(normals[k], (len(mesh.faces), 1)), atol=1e-9)


@pytest.mark.parametrize("shape", SHAPES[:8], ids=VEHICLE_TYPES)
def test_plate_quads_are_the_model_plate_corners_with_upright_uvs(shape):
    parts = _by_code(_parts(shape))
    corners = plate_corners_vehicle(shape)
    # trimesh UV convention: v up; image row 0 = v 1.  TL, TR, BR, BL as seen facing the plate.
    expected_uv = {0: (0.0, 1.0), 1: (1.0, 1.0), 2: (1.0, 0.0), 3: (0.0, 0.0)}
    for key, code, outward in (("front", PartCode.PLATE_FRONT, (1, 0, 0)), ("rear", PartCode.PLATE_REAR, (-1, 0, 0))):
        mesh = parts[code].mesh
        assert len(mesh.vertices) == 4
        for i, corner in enumerate(corners[key]):
            j = int(np.argmin(np.linalg.norm(mesh.vertices - corner, axis=1)))
            np.testing.assert_array_equal(mesh.vertices[j], corner)
            np.testing.assert_array_equal(mesh.visual.uv[j], expected_uv[i])
        np.testing.assert_allclose(mesh.face_normals, [outward, outward], atol=1e-12)
        assert parts[code].material.texture is not None


def test_uv_maps_text_left_to_right_as_seen_facing_the_plate():
    # facing the front plate (looking along −x) the viewer's right is +y: u must grow with y.
    shape = preset("sedan")
    parts = _by_code(_parts(shape))
    front, rear = parts[PartCode.PLATE_FRONT].mesh, parts[PartCode.PLATE_REAR].mesh
    assert np.corrcoef(front.vertices[:, 1], front.visual.uv[:, 0])[0, 1] > 0.99
    # facing the rear plate (looking along +x) the viewer's right is −y
    assert np.corrcoef(rear.vertices[:, 1], rear.visual.uv[:, 0])[0, 1] < -0.99
    # v grows with z on both
    assert np.corrcoef(front.vertices[:, 2], front.visual.uv[:, 1])[0, 1] > 0.99
    assert np.corrcoef(rear.vertices[:, 2], rear.visual.uv[:, 1])[0, 1] > 0.99


@pytest.mark.parametrize("shape", SHAPES[:8], ids=VEHICLE_TYPES)
def test_wheels_touch_the_ground_inside_the_body(shape):
    wheels = _by_code(_parts(shape))[PartCode.WHEEL].mesh
    assert wheels.bounds[0, 2] == pytest.approx(0.0, abs=1e-9)
    assert wheels.bounds[1, 2] > shape.clearance + 0.05  # rises into the body
    assert np.all(np.abs(wheels.vertices[:, 1]) < shape.width / 2)
    assert np.all(np.abs(wheels.vertices[:, 0]) < shape.length / 2)
    assert len(wheels.faces) <= 4 * 4 * 24


def test_glass_and_paint():
    parts = _by_code(vehicle_parts(preset("sedan"), (0.0, 0.5, 1.0), "AB-1234", "eu"))
    assert parts[4].material.base_color_rgba[:3] == (0.0, 0.5, 1.0)  # roof: paint
    assert parts[3].material.base_color_rgba[:3] != (0.0, 0.5, 1.0)  # windscreen: glass
    with pytest.raises(ValueError, match="color_rgb"):
        vehicle_parts(preset("sedan"), (0.0, 2.0, 1.0), "AB-1234", "eu")


@pytest.mark.parametrize("kind", ROAD_KINDS)
def test_road_parts_tile_the_ground_and_markings_float(kind):
    road = Road(kind=kind)
    parts = {p.name: p for p in road_parts(road)}
    assert {p.code for p in parts.values()} == {PartCode.ROAD, PartCode.MARKING}
    asphalt, ground, marks = parts["asphalt"].mesh, parts["ground"].mesh, parts["markings"].mesh
    for m in (asphalt, ground):
        np.testing.assert_array_equal(m.vertices[:, 2], 0.0)
        assert np.all(m.face_normals[:, 2] > 0.999)
    # asphalt and ground tile a square without overlap
    side = ground.bounds[1, 0] - ground.bounds[0, 0]
    assert asphalt.area + ground.area == pytest.approx(side ** 2, rel=1e-9)
    rw = road.half_width_m + road.shoulder_m
    expected = road.length_m * 2 * rw
    if kind == "intersection":
        expected = 2 * expected - (2 * rw) ** 2
    assert asphalt.area == pytest.approx(expected, rel=1e-9)
    np.testing.assert_allclose(marks.vertices[:, 2], MARKING_LIFT_M)
    assert np.all(marks.face_normals[:, 2] > 0.999)
    # markings lie on the asphalt
    assert np.all(np.abs(marks.vertices[:, :2]).min(axis=1) <= rw + 1e-9)


def test_intersection_has_stop_lines():
    road = Road(kind="intersection")
    marks = {p.name: p for p in road_parts(road)}["markings"].mesh
    straight = {p.name: p for p in road_parts(Road(kind="straight"))}["markings"].mesh
    # stop lines: quads 0.40 m thick across the lanes
    quads = marks.vertices.reshape(-1, 4, 3)
    ext = quads.max(axis=1) - quads.min(axis=1)
    stop = (np.isclose(ext[:, 0], 0.40) & (ext[:, 1] > 3)) | (np.isclose(ext[:, 1], 0.40) & (ext[:, 0] > 3))
    assert stop.sum() == 4
    assert len(marks.faces) > len(straight.faces)


@pytest.mark.parametrize("kind", OCCLUDER_KINDS)
def test_occluder_parts_exist_for_every_kind(kind):
    occ = Occluder(kind=kind, x_m=10.0, y_m=-4.0, yaw_deg=40.0, width_m=2.0, depth_m=0.4, height_m=3.0)
    parts = occluder_parts(occ)
    assert parts and all(p.code == PartCode.OCCLUDER for p in parts)
    mesh = trimesh.util.concatenate([p.mesh for p in parts])
    centre = mesh.bounds.mean(axis=0)
    assert np.linalg.norm(centre[:2] - (10.0, -4.0)) < 1.0
    assert mesh.bounds[0, 2] == pytest.approx(0.0, abs=1e-6)
    for p in parts:
        if p.mesh.is_watertight:
            assert p.mesh.volume > 0, p.name  # outward


def test_unknown_kinds_raise():
    with pytest.raises(ValueError, match="occluder kind"):
        occluder_parts(Occluder(kind="ufo", x_m=0.0, y_m=0.0))
    with pytest.raises(ValueError, match="road kind"):
        road_parts(Road(kind="roundabout"))
