"""Batched projection, hidden-line test and kernel visibility of the vehicle model."""
from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from synth.camera import Camera
from synth.vehicle import EDGES, KERNEL_NAMES, Pose, VEHICLE_TYPES, preset, vertices_world
from tracker.methods.kcmk3d.geometry import EDGE_FACES, EDGE_INDEX, face_visibility, front_facing, model_visibility, \
    outline_edges, project_models, visible_edges

SEDAN = preset("sedan").as_array()


def _cam(position, target=(0.0, 0.0, 0.8)) -> Camera:
    return Camera.look_at(position, target, 640, 480, hfov_deg=60.0)


def _names(mask) -> set[str]:
    return {KERNEL_NAMES[i] for i in np.flatnonzero(mask)}


def test_projection_matches_the_camera_vertex_by_vertex():
    cam = _cam((3.0, -25.0, 12.0))
    rng = np.random.default_rng(1)
    poses = np.column_stack([rng.uniform(-5, 5, 7), rng.uniform(-3, 8, 7), rng.uniform(-math.pi, math.pi, 7)])
    uv, depth = project_models(cam, SEDAN, poses)
    assert uv.shape == (7, 16, 2) and depth.shape == (7, 16)
    for k, (x, y, yaw) in enumerate(poses):
        ref_uv, ref_z = cam.project(vertices_world(preset("sedan"), Pose(x, y, yaw)))
        np.testing.assert_allclose(uv[k], ref_uv, atol=1e-9)
        np.testing.assert_allclose(depth[k], ref_z, atol=1e-9)


def test_side_view_from_above_right():
    # camera on the vehicle's right (−y), high: right side, roof, windscreen, rear window,
    # bonnet and boot seen whole; the left faces, front and rear are turned away
    cam = _cam((0.0, -25.0, 12.0))
    edges, faces = model_visibility(cam, SEDAN, [0.0, 0.0, 0.0])
    assert _names(faces[0]) == {"bonnet", "windscreen", "roof", "rear_window", "boot", "right_side", "right_window"}
    hidden = {EDGES[i] for i in np.flatnonzero(~edges[0])}
    # the left-bottom, front-bottom and left verticals/belt lie on faces turned away
    assert hidden == {(0, 1), (0, 3), (0, 4), (1, 2), (1, 5), (8, 9)}


def test_the_roof_hides_the_bonnet_seen_from_high_behind():
    # from behind and above, the bonnet faces the camera but the roof and the
    # windscreen stand between: front-facing, not completely visible
    cam = _cam((-15.0, 0.0, 6.0))
    facing = front_facing(cam, SEDAN, [0.0, 0.0, 0.0])[0]
    faces = face_visibility(cam, SEDAN, [0.0, 0.0, 0.0])[0]
    assert facing[KERNEL_NAMES.index("bonnet")]
    assert not faces[KERNEL_NAMES.index("bonnet")]
    assert {"roof", "rear_window", "boot", "rear"} <= _names(faces)
    # the bonnet's front edge 4-7 is hidden behind the roof too
    assert not visible_edges(cam, SEDAN, [0.0, 0.0, 0.0])[0][EDGES.index((4, 7))]


@pytest.mark.parametrize("vehicle_type", VEHICLE_TYPES)
def test_visibility_turns_with_the_vehicle(vehicle_type):
    # the same relative view (camera and vehicle turned together about the vehicle) sees the same
    p = preset(vehicle_type).as_array()
    base = model_visibility(_cam((-12.0, -18.0, 9.0)), p, [0.0, 0.0, 0.0])
    a = 1.1
    c, s = math.cos(a), math.sin(a)
    turned_cam = _cam((c * -12.0 - s * -18.0, s * -12.0 + c * -18.0, 9.0))
    turned = model_visibility(turned_cam, p, [0.0, 0.0, a])
    np.testing.assert_array_equal(base[0], turned[0])
    np.testing.assert_array_equal(base[1], turned[1])


def test_a_model_behind_the_camera_shows_nothing():
    cam = _cam((0.0, -25.0, 12.0), target=(0.0, 5.0, 0.0))
    edges, faces = model_visibility(cam, SEDAN, np.array([[0.0, 0.0, 0.0], [0.0, -40.0, 0.0]]))
    assert edges[0].any() and faces[0].any()
    assert not edges[1].any() and not faces[1].any()


def test_population_shapes_and_bad_input():
    cam = _cam((0.0, -25.0, 12.0))
    P = np.repeat(SEDAN[None], 5, axis=0)
    edges, faces = model_visibility(cam, P, np.zeros((5, 3)))
    assert edges.shape == (5, 26) and faces.shape == (5, 11)
    with pytest.raises(ValueError, match="shape_params"):
        project_models(cam, np.zeros((5, 11)), np.zeros((5, 3)))
    with pytest.raises(ValueError, match="same N"):
        project_models(cam, np.zeros((4, 12)), np.zeros((5, 3)))


def test_numba_and_numpy_agree_on_a_random_population():
    pytest.importorskip("numba")
    cam = _cam((-8.0, -22.0, 10.0))
    rng = np.random.default_rng(3)
    N = 300
    P = np.repeat(np.stack([preset(t).as_array() for t in VEHICLE_TYPES]), N // len(VEHICLE_TYPES) + 1, axis=0)[:N]
    poses = np.column_stack([rng.uniform(-10, 10, N), rng.uniform(-5, 15, N), rng.uniform(-math.pi, math.pi, N)])
    a = model_visibility(cam, P, poses, backend="numpy")
    b = model_visibility(cam, P, poses, backend="numba")
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    # the self-occlusion test matters in this population: some facing kernel is not whole
    assert np.any(front_facing(cam, P, poses) & ~a[1])


def test_the_compiled_test_gives_the_reference_booleans_bit_for_bit():
    # compiled.model_visibility decides each comparison only beyond its error bound and flags the
    # rest; the result, after the reference recomputes the flagged, is the reference's exactly
    pytest.importorskip("numba")
    from synth.vehicle import vertices_world_batch
    from tracker.methods.kcmk3d import compiled
    from tracker.methods.kcmk3d.geometry import _reference_visibility

    rng = np.random.default_rng(5)
    N = 400
    for position in ((-8.0, -22.0, 10.0), (0.5, -3.0, 30.0), (-30.0, 2.0, 4.0)):
        cam = _cam(position)
        P = np.stack([preset(VEHICLE_TYPES[k % len(VEHICLE_TYPES)]).as_array() for k in range(N)])
        P = P * rng.normal(1.0, 0.05, P.shape)
        poses = np.column_stack([rng.uniform(-10, 10, N), rng.uniform(-5, 15, N), rng.uniform(-math.pi, math.pi, N)])
        V = vertices_world_batch(P, poses)
        ref = _reference_visibility(cam, V, "numba")
        new = model_visibility(cam, P, poses, backend="numba")
        np.testing.assert_array_equal(new[0], ref[0])
        np.testing.assert_array_equal(new[1], ref[1])
        # the edges alone (faces=False, the FES's call): the same edges, no face tested
        edges_only = model_visibility(cam, P, poses, backend="numba", faces=False)
        np.testing.assert_array_equal(edges_only[0], ref[0])
        assert not edges_only[1].any()
        # the reference is row by row: a subset of the population gets the same rows
        sub = _reference_visibility(cam, V[::7], "numba")
        np.testing.assert_array_equal(sub[0], ref[0][::7])
        np.testing.assert_array_equal(sub[1], ref[1][::7])
    assert compiled.AVAILABLE


def test_a_face_seen_edge_on_is_left_to_the_reference():
    # the camera centre in the plane of the sedan's right side (y = −W1/2 at yaw 0): that face's
    # n·C − d is 0 within rounding, undecidable — the candidate is flagged, and the reference decides
    pytest.importorskip("numba")
    from synth.vehicle import vertices_world_batch
    from tracker.methods.kcmk3d import compiled
    from tracker.methods.kcmk3d.geometry import EDGE_FACES, EDGE_INDEX, EDGE_SAMPLES, FACE_INDEX, _FACE_LEN, \
        _FACE_SHRINK, _EPS_S, _reference_visibility

    half_width = SEDAN[1] / 2
    cam = _cam((0.0, -half_width, 1.0), target=(30.0, -half_width, 0.5))
    poses = np.array([[10.0, 0.0, 0.0], [10.0, 3.0, 0.4]])
    V = vertices_world_batch(np.repeat(SEDAN[None], 2, axis=0), poses)
    Xc = cam.world_to_camera(V)
    z = Xc[..., 2]
    e, f, undecided = compiled.model_visibility(V, Xc[..., :2] / z[..., None], z, cam.center_world, cam.R, cam.t,
                                                FACE_INDEX, _FACE_LEN, 11, EDGE_INDEX, EDGE_FACES, EDGE_SAMPLES,
                                                _FACE_SHRINK, _EPS_S, True)
    assert undecided.tolist() == [True, False]
    ref = _reference_visibility(cam, V, "numba")
    new = model_visibility(cam, SEDAN, poses, backend="numba")
    np.testing.assert_array_equal(new[0], ref[0])
    np.testing.assert_array_equal(new[1], ref[1])
    np.testing.assert_array_equal(e[1], ref[0][1])


def test_the_compiled_vertices_are_synths_bit_for_bit():
    from synth.vehicle import vertices_world_batch
    from tracker.methods.kcmk3d.geometry import world_vertices

    rng = np.random.default_rng(2)
    for N in (1, 9, 500):
        P = SEDAN * rng.normal(1.0, 0.1, (N, 12))
        poses = np.column_stack([rng.normal(0, 40, (N, 2)), rng.uniform(-7, 7, N)])
        assert np.array_equal(world_vertices(P, poses), vertices_world_batch(P, poses))


@pytest.mark.parametrize("pose", [(-1.0, -1.8, 0.15), (10.0, 2.0, 2.0), (3.0, -6.0, -1.2)])
def test_the_outline_edges_hold_the_silhouettes_extreme_points(pose):
    # every corner of the projected model's convex hull lies on an edge between a face turned to
    # the camera and one turned away; an edge between two faces turned to it is inside the outline
    cam = Camera.look_at((-20.0, -9.0, 7.0), (30.0, 0.0, 0.0), 640, 480, hfov_deg=50.0)
    shape = preset("sedan").as_array()
    X = np.array(pose)
    out = outline_edges(cam, shape, X)[0]
    uv, _ = project_models(cam, shape, X)
    hull = cv2.convexHull(uv[0].astype(np.float32), returnPoints=False).ravel()
    ends = set(EDGE_INDEX[out].ravel().tolist())
    assert set(hull.tolist()) <= ends, (hull, ends)
    facing = np.concatenate([front_facing(cam, shape, X)[0], [False]])  # the bottom faces the road
    both = (EDGE_FACES & facing[None]).sum(axis=1) == 2
    assert not (out & both).any() and out.sum() >= 6
