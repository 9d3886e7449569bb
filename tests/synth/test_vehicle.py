"""The 16-vertex model: layout, validity rules, faces, sampler, plate corners."""
import numpy as np
import pytest

from synth.vehicle import (EDGES, KERNELS, BOTTOM_FACE, SHAPE_PARAMETERS, VEHICLE_TYPES, Pose, ShapeError,
                           VehicleShape, face_normals_vehicle, plate_corners_vehicle, plate_corners_world, preset,
                           sample_shape, vertices_vehicle, vertices_world, vertices_world_batch)


@pytest.mark.parametrize("vehicle_type", VEHICLE_TYPES)
def test_faces_planar_outward_and_closed(vehicle_type):
    shape = preset(vehicle_type)
    V = vertices_vehicle(shape)
    normals = face_normals_vehicle(shape)
    centre = V.mean(axis=0)
    for k, face in enumerate(KERNELS):
        P = V[list(face)]
        assert np.abs((P - P[0]) @ normals[k]).max() < 1e-9, f"K{k + 1} not planar"
        assert (P.mean(axis=0) - centre) @ normals[k] > 0, f"K{k + 1} normal points inward"
    # closed surface: every directed edge of the faces (with the bottom) appears once, its reverse once
    directed = [(f[i], f[(i + 1) % len(f)]) for f in KERNELS + (BOTTOM_FACE,) for i in range(len(f))]
    assert len(set(directed)) == len(directed)
    assert all((b, a) in set(directed) for a, b in directed)
    # the 26 wireframe edges are exactly the undirected face edges
    assert {tuple(sorted(e)) for e in directed} == {tuple(sorted(e)) for e in EDGES}
    assert len(EDGES) == 26


#: A valid shape whose 12 parameters are all different, so a vertex built from the wrong
#: parameter (W1 for W2, H1 for H2, X1 for X3 …) lands somewhere else.
DISTINCT = VehicleShape(length=4.6, width=1.84, roof_width=1.38, clearance=0.21, rear_height=0.71,
                        front_height=0.57, belt_height=0.83, roof_height=1.29, windscreen_x=0.93,
                        rear_window_x=-1.37, roof_front_x=0.31, roof_rear_x=-0.77)


def _table_vertex(s, i):
    """Vertex i of the parameter table of shared/design/vehicle-model.md."""
    L, W1, W2, Ta = s.length, s.width, s.roof_width, s.clearance
    H1, H2, H3, H4 = s.rear_height, s.front_height, s.belt_height, s.roof_height
    X1, X2, X3, X4 = s.windscreen_x, s.rear_window_x, s.roof_front_x, s.roof_rear_x
    return [
        (+L / 2, +W1 / 2, Ta), (-L / 2, +W1 / 2, Ta), (-L / 2, -W1 / 2, Ta), (+L / 2, -W1 / 2, Ta),
        (+L / 2, +W1 / 2, Ta + H2), (-L / 2, +W1 / 2, Ta + H1), (-L / 2, -W1 / 2, Ta + H1), (+L / 2, -W1 / 2, Ta + H2),
        (X1, +W1 / 2, Ta + H3), (X2, +W1 / 2, Ta + H3), (X2, -W1 / 2, Ta + H3), (X1, -W1 / 2, Ta + H3),
        (X3, +W2 / 2, Ta + H4), (X4, +W2 / 2, Ta + H4), (X4, -W2 / 2, Ta + H4), (X3, -W2 / 2, Ta + H4),
    ][i]


@pytest.mark.parametrize("shape", [DISTINCT] + [preset(t) for t in VEHICLE_TYPES],
                         ids=["distinct"] + list(VEHICLE_TYPES))
@pytest.mark.parametrize("i", range(16))
def test_every_vertex_matches_the_parameter_table(shape, i):
    np.testing.assert_allclose(vertices_vehicle(shape)[i], _table_vertex(shape, i), rtol=0, atol=1e-12)
    # the batch path builds the same vertices (identity pose)
    batch = vertices_world_batch(shape.as_array()[None], np.zeros((1, 3)))[0]
    np.testing.assert_allclose(batch[i], _table_vertex(shape, i), rtol=0, atol=1e-12)


#: Left/right partners: the mirror y → −y maps vertex i onto MIRROR[i].
MIRROR = (3, 2, 1, 0, 7, 6, 5, 4, 11, 10, 9, 8, 15, 14, 13, 12)


@pytest.mark.parametrize("shape", [DISTINCT, preset("truck")], ids=["distinct", "truck"])
def test_left_and_right_are_mirror_images(shape):
    V = vertices_vehicle(shape)
    mirrored = V * [1.0, -1.0, 1.0]
    np.testing.assert_allclose(mirrored[list(MIRROR)], V, rtol=0, atol=1e-12)
    assert np.all(V[[0, 1, 4, 5, 8, 9, 12, 13], 1] > 0)  # the left (+y) side
    # the plates are centred, so each mirrors onto itself
    for quad in plate_corners_vehicle(shape).values():
        np.testing.assert_allclose(np.sort(quad[:, 1]), np.sort(-quad[:, 1]), atol=1e-12)


@pytest.mark.parametrize("name, value, message", [
    ("length", -1.0, "'length': expected > 0"),  # negative length
    ("roof_width", 2.5, "'roof_width': expected ≤ width"),  # roof wider than body
    ("roof_rear_x", 0.5, "'roof_rear_x': expected < roof_front_x"),  # roof rear ahead of roof front
    ("windscreen_x", 3.0, "'windscreen_x': expected ≤ length/2"),  # windscreen beyond the front
    ("front_height", 0.9, "'front_height': expected ≤ belt_height"),  # bonnet above the belt
    ("belt_height", 1.3, "'belt_height': expected < roof_height"),  # belt above the roof
    ("clearance", float("nan"), "expected a finite number"),  # not a number
    ("width", "wide", "expected a number"),  # wrong type
])
def test_invalid_parameters_are_named(name, value, message):
    with pytest.raises(ShapeError, match=message.replace("(", r"\(")) as err:
        preset("sedan").replace(**{name: value})
    assert name in str(err.value)


@pytest.mark.parametrize("overrides, valid", [
    # each rule at its boundary (the design: L/2 ≥ X1 ≥ X3 > X4 ≥ X2 ≥ −L/2, 0 < W2 ≤ W1, H1, H2 ≤ H3 < H4)
    ({"windscreen_x": 2.35}, True),  # X1 = L/2
    ({"windscreen_x": 2.35 + 1e-9}, False),
    ({"roof_front_x": 0.90}, True),  # X3 = X1
    ({"roof_front_x": 0.90 + 1e-9}, False),
    ({"roof_rear_x": 0.30}, False),  # X4 = X3: strictly behind
    ({"roof_rear_x": 0.30 - 1e-9}, True),
    ({"rear_window_x": -0.75}, True),  # X2 = X4
    ({"rear_window_x": -0.75 + 1e-9}, False),
    ({"rear_window_x": -2.35}, True),  # X2 = −L/2
    ({"rear_window_x": -2.35 - 1e-9}, False),
    ({"roof_width": 1.80}, True),  # W2 = W1
    ({"roof_width": 1.80 + 1e-9}, False),
    ({"front_height": 0.78}, True),  # H2 = H3
    ({"front_height": 0.78 + 1e-9}, False),
    ({"rear_height": 0.78}, True),  # H1 = H3
    ({"rear_height": 0.78 + 1e-9}, False),
    ({"belt_height": 1.25}, False),  # H3 = H4: strictly below
    ({"belt_height": 1.25 - 1e-9}, True),
    ({"clearance": 0.0}, True),  # on the road
    ({"clearance": -1e-9}, False),
    ({"length": 0.0}, False),
    ({"width": 0.0}, False),
    ({"roof_width": 0.0}, False),
    ({"rear_height": 0.0}, False),
    ({"front_height": 0.0}, False),
    ({"belt_height": 0.0}, False),
    ({"roof_height": 0.0}, False),
    ({"clearance": True}, False),  # a bool is not a number
    ({"length": float("inf")}, False),
    ({"width": np.float32(1.8)}, True),  # numpy numbers are numbers
    ({"width": np.int64(2)}, True),
])
def test_validity_rules_at_their_boundaries(overrides, valid):
    (name, value), = overrides.items()
    if valid:
        s = preset("sedan").replace(**overrides)
        assert isinstance(getattr(s, name), float) and getattr(s, name) == float(value)
    else:
        with pytest.raises(ShapeError, match=f"'{name}'"):
            preset("sedan").replace(**overrides)


def test_shape_arrays_and_dicts_must_be_complete():
    s = preset("sedan")
    with pytest.raises(ShapeError, match="expected 12 values, found 11"):
        VehicleShape.from_array(s.as_array()[:11])
    np.testing.assert_array_equal(s.as_array(), [getattr(s, n) for n in SHAPE_PARAMETERS])
    assert s.as_array().dtype == np.float64 and s.as_array().shape == (12,)
    d = s.as_dict()
    del d["roof_height"]
    with pytest.raises(ShapeError, match="missing parameter.*roof_height"):
        VehicleShape.from_dict(d)
    with pytest.raises(ShapeError, match="unknown parameter.*wheelbase"):
        VehicleShape.from_dict({**s.as_dict(), "wheelbase": 2.7})
    assert s.vertices().shape == (16, 3)
    assert Pose(1, 2, 0.5).as_dict() == {"x": 1.0, "y": 2.0, "yaw": 0.5}
    with pytest.raises(ValueError, match="'yaw'"):
        Pose(0.0, 0.0, float("nan"))


def test_unknown_type_and_parameter():
    with pytest.raises(ShapeError, match="vehicle type"):
        preset("tank")
    with pytest.raises(ShapeError, match="unknown parameter"):
        preset("sedan").replace(wheelbase=2.0)


def test_round_trips():
    s = preset("suv")
    assert VehicleShape.from_array(s.as_array()) == s
    assert VehicleShape.from_dict(s.as_dict()) == s
    assert tuple(s.as_dict()) == SHAPE_PARAMETERS


@pytest.mark.parametrize("vehicle_type", VEHICLE_TYPES)
def test_sampler_is_seeded_and_valid(vehicle_type):
    a = [sample_shape(vehicle_type, np.random.default_rng(7)) for _ in range(2)]
    assert a[0] == a[1]
    rng = np.random.default_rng(1)
    shapes = [sample_shape(vehicle_type, rng) for _ in range(50)]
    lengths = np.array([s.length for s in shapes])
    assert lengths.std() > 0.01 * preset(vehicle_type).length  # it really varies
    assert abs(np.median(lengths) / preset(vehicle_type).length - 1) < 0.05


def test_pose_transform_and_batch():
    s = preset("sedan")
    pose = Pose(3.0, -2.0, np.pi / 2)
    Vw = vertices_world(s, pose)
    # front (vertex 0, +x in the vehicle) points along world +y after a quarter turn
    np.testing.assert_allclose(Vw[0, :2], [3.0 - s.width / 2, -2.0 + s.length / 2], atol=1e-12)
    batch = vertices_world_batch(np.stack([s.as_array()] * 3), np.array([[3.0, -2.0, np.pi / 2]] * 3))
    np.testing.assert_allclose(batch[1], Vw, atol=1e-12)


def test_plate_corners_on_front_and_rear_faces():
    s = preset("hatchback")
    plates = plate_corners_vehicle(s)
    assert np.allclose(plates["front"][:, 0], s.length / 2 + 0.005)
    assert np.allclose(plates["rear"][:, 0], -s.length / 2 - 0.005)
    for quad in plates.values():
        assert np.isclose(quad[:, 1].mean(), 0.0)  # centred in y
        assert quad[:, 2].min() > s.clearance and quad[:, 2].max() < s.clearance + min(s.front_height, s.rear_height)
    # top-left of the front plate, seen facing it, is on the vehicle's right (−y)
    assert plates["front"][0, 1] < 0 and plates["front"][0, 2] > plates["front"][3, 2]
    w = plate_corners_world(s, Pose(0, 0, 0))
    np.testing.assert_allclose(w["rear"], plates["rear"])


def test_sampler_golden_draws_and_limits():
    # pinned first draws: s ~ N(1, spread) for the size, then 12 × N(1, spread/2)
    got = sample_shape("sedan", np.random.default_rng(0)).as_array()
    np.testing.assert_allclose(got, [4.716689, 1.848423, 1.415, 0.198271, 0.763855, 0.575827, 0.808213,
                                     1.232841, 0.872365, -1.285316, 0.302638, -0.70295], atol=1e-6)
    got = sample_shape("bus", np.random.default_rng(3), spread=0.2).as_array()
    np.testing.assert_allclose(got[:3], [13.313896, 2.525465, 2.287629], atol=1e-6)
    assert sample_shape("van", np.random.default_rng(5), spread=0.0) == preset("van")
    with pytest.raises(ShapeError, match=r"sample_shape\('sedan'\): no valid shape in 3 draws \(spread 5.0\)"):
        sample_shape("sedan", np.random.default_rng(0), spread=5.0, max_tries=3)


def test_batch_vertices_agree_with_the_pose_transform_at_any_yaw():
    rng = np.random.default_rng(11)
    shapes = [sample_shape(t, rng) for t in ("sedan", "suv", "bus", "pickup")]
    poses = np.column_stack([rng.uniform(-20, 20, 4), rng.uniform(-20, 20, 4), rng.uniform(-np.pi, np.pi, 4)])
    batch = vertices_world_batch(np.stack([s.as_array() for s in shapes]), poses)
    for s, p, b in zip(shapes, poses, batch):
        np.testing.assert_allclose(b, vertices_world(s, Pose(*p)), atol=1e-12)
    T = Pose(*poses[0]).T_world_from_vehicle()
    c, sn = np.cos(poses[0, 2]), np.sin(poses[0, 2])
    np.testing.assert_allclose(T, [[c, -sn, 0, poses[0, 0]], [sn, c, 0, poses[0, 1]], [0, 0, 1, 0], [0, 0, 0, 1]])


def test_plate_corners_are_the_documented_quads():
    s = preset("sedan")  # roomy faces: a full 0.52 × 0.11 m plate, 6 cm above the clearance
    p = plate_corners_vehicle(s)
    xf, z0, z1 = s.length / 2 + 0.005, s.clearance + 0.06, s.clearance + 0.06 + 0.11
    np.testing.assert_allclose(p["front"], [[xf, -0.26, z1], [xf, 0.26, z1], [xf, 0.26, z0], [xf, -0.26, z0]])
    np.testing.assert_allclose(p["rear"], [[-xf, 0.26, z1], [-xf, -0.26, z1], [-xf, -0.26, z0], [-xf, 0.26, z0]])
    # a small face narrows the plate: 80 % of the width, 60 % of the lower face height,
    # lifted by 20 % of it
    small = s.replace(width=0.5, roof_width=0.4, front_height=0.1, rear_height=0.12)
    q = plate_corners_vehicle(small)["front"]
    np.testing.assert_allclose(q[:, 1], [-0.2, 0.2, 0.2, -0.2])
    np.testing.assert_allclose(q[:, 2], [s.clearance + 0.02 + 0.06, s.clearance + 0.02 + 0.06,
                                         s.clearance + 0.02, s.clearance + 0.02])


def test_rear_window_limit_message_and_array_shapes():
    with pytest.raises(ShapeError, match=r"'rear_window_x': expected ≥ -length/2 = -2\.35, found -2\.4"):
        preset("sedan").replace(rear_window_x=-2.4)
    s = preset("sedan")
    assert VehicleShape.from_array(s.as_array().reshape(3, 4)) == s  # any shape holding 12 values
