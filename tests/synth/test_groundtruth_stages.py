"""The ground-truth stages one at a time (synth/groundtruth/stages.py), on label
buffers rasterised with cv2 from the model: expected values are analytic."""
from types import SimpleNamespace

import cv2
import numpy as np
import pytest

from synth.camera import Camera
from synth.groundtruth import (LabelBuffers, SceneObject, amodal_masks, frame_geometry, model_points,
                               occlusion_candidates, project_static, silhouettes)
from synth.vehicle import KERNELS, Pose, preset, transform_points, vertices_vehicle

W, H = 320, 240
CAM = Camera.look_at([-12.0, 10.0, 8.0], [0.0, 0.0, 0.8], W, H, hfov_deg=50.0)


def _vehicle(vid, pose):
    return SimpleNamespace(id=vid, vehicle_type="sedan", shape=preset("sedan"), pose=pose, speed_mps=10.0,
                           plate_text=f"AB-{vid:04d}", plate_style="eu")


def _body_triangles(shape):
    V = vertices_vehicle(shape)
    return np.array([V[[f[0], f[i], f[i + 1]]] for f in KERNELS + ((0, 3, 2, 1),) for i in range(1, len(f) - 1)])


def _silhouette_buffers(vehicle):
    """Its whole silhouette, every pixel labelled kernel 1 (counts, not faces, are tested here)."""
    V = transform_points(vehicle.pose.T_world_from_vehicle(), vertices_vehicle(vehicle.shape))
    uv, _ = CAM.project(V)
    mask = np.zeros((H, W), np.uint8)
    cv2.fillPoly(mask, [np.round(cv2.convexHull(uv.astype(np.float32))[:, 0]).astype(np.int32)], 1)
    return LabelBuffers(np.where(mask > 0, vehicle.id, 0).astype(np.uint16), mask.astype(np.uint8))


def test_frame_geometry_culls_what_is_behind_the_camera_and_projects_the_rest():
    here, behind = _vehicle(1, Pose(0.0, 0.0, 0.0)), _vehicle(2, Pose(-60.0, 50.0, 0.0))
    tris = {1: _body_triangles(here.shape), 2: _body_triangles(behind.shape)}
    geo = frame_geometry(CAM, [here, behind], tris)
    assert [v.id for v in geo.near_view] == [1] and set(geo.projected) == {1}
    world = transform_points(here.pose.T_world_from_vehicle(), tris[1].reshape(-1, 3))
    uv, _ = CAM.project(world)
    assert np.allclose(geo.projected[1].box_px, [*uv.min(axis=0), *uv.max(axis=0)])


def test_an_unhidden_vehicle_has_no_candidates_and_its_visible_mask_is_amodal():
    v = _vehicle(1, Pose(0.0, 0.0, 0.0))
    buffers = _silhouette_buffers(v)
    geo = frame_geometry(CAM, [v], {1: _body_triangles(v.shape)})
    (seen,) = occlusion_candidates(CAM, geo, [], buffers)
    assert seen.candidates == () and not seen.needs_amodal
    assert seen.part_counts.sum() == np.count_nonzero(buffers.vehicle_id_px == 1)
    called = []
    masks = amodal_masks([seen], lambda ids: called.append(ids))
    assert masks == {} and not called
    (s,) = silhouettes([seen], masks, buffers)
    assert s.amodal is None and s.visible_px == s.amodal_px == seen.part_counts.sum() and s.occluded_by == ()
    points = model_points(CAM, [s])
    assert points.vertices_world.shape == (1, 16, 3) and points.plates_uv.shape == (1, 8, 2)
    assert points.in_image.all()


def test_a_static_wall_in_front_is_a_candidate_and_asks_for_an_amodal_pass():
    v = _vehicle(1, Pose(0.0, 0.0, 0.0))
    full = _silhouette_buffers(v)
    wall = np.array([[[-4, 1, 0], [-4, 4, 0], [-4, 4, 2]], [[-4, 1, 0], [-4, 4, 2], [-4, 1, 2]]], float)
    static = project_static(CAM, [SceneObject(0, wall)])
    uvw, _ = CAM.project(wall.reshape(-1, 3))
    wall_mask = np.zeros((H, W), np.uint8)
    cv2.fillPoly(wall_mask, [np.round(cv2.convexHull(uvw.astype(np.float32))[:, 0]).astype(np.int32)], 1)
    buffers = LabelBuffers(np.where(wall_mask > 0, 0, full.vehicle_id_px).astype(np.uint16),
                           np.where(wall_mask > 0, 30, full.part_px).astype(np.uint8))
    geo = frame_geometry(CAM, [v], {1: _body_triangles(v.shape)})
    (seen,) = occlusion_candidates(CAM, geo, static, buffers)
    assert seen.candidates == tuple(static) and seen.needs_amodal
    masks = amodal_masks([seen], lambda ids: np.where(np.isin(full.vehicle_id_px, list(ids)),
                                                      full.vehicle_id_px, 0).astype(np.uint16))
    (s,) = silhouettes([seen], masks, buffers)
    assert s.amodal_px == np.count_nonzero(full.vehicle_id_px == 1)
    assert 0 < s.visible_px < s.amodal_px and s.occluded_by == (0,)


def _kept(vehicle, crop=(0, 0, W, H), visible=None, amodal=None, occluded_by=()):
    """A stage-3 Silhouette holding what the later stages read of it."""
    from synth.groundtruth import Silhouette, VehicleInView
    visible = np.zeros((crop[3] - crop[1], crop[2] - crop[0]), bool) if visible is None else visible
    view = VehicleInView(vehicle, None, crop, np.zeros(32, np.int64), (), amodal is not None)
    return Silhouette(view, visible, int(visible.sum()), amodal,
                      int(amodal.sum()) if amodal is not None else int(visible.sum()), occluded_by)


def _camera_shifted(du=0.0, dv=0.0):
    """CAM's pose with a pinhole K whose principal point is moved by (du, dv) px:
    every image point moves by exactly that much."""
    K = np.array([[250.0, 0.0, 159.5 + du], [0.0, 250.0, 119.5 + dv], [0.0, 0.0, 1.0]])
    return Camera.look_at([-12.0, 10.0, 8.0], [0.0, 0.0, 0.8], W, H, K=K)


def test_box_x_comes_from_the_mask_columns_and_y_from_its_rows_offset_by_the_crop():
    from synth.groundtruth import assemble
    v, w = _vehicle(1, Pose(0.0, 0.0, 0.0)), _vehicle(2, Pose(3.0, -2.0, 0.5))
    crop = (7, 3, 47, 33)  # x0 ≠ y0
    visible = np.zeros((30, 40), bool)
    visible[2:5, 10:16] = True  # rows 2..4, columns 10..15 of the crop
    amodal = visible.copy()
    amodal[1:9, 10:30] = True  # rows 1..8, columns 10..29
    kept = [_kept(v, crop, visible, amodal, (0, 2)), _kept(w, crop, np.zeros((30, 40), bool), amodal)]
    points = model_points(CAM, kept)
    vis = np.zeros((2, 16), bool)
    vis[1, 5] = True
    fr = np.arange(26, dtype=float).reshape(2, 13) / 26
    a, b = assemble(kept, points, vis, fr)
    assert a.bbox_visible == (7 + 9.5, 3 + 1.5, 7 + 15.5, 3 + 4.5)
    assert a.bbox_amodal == (7 + 9.5, 3 + 0.5, 7 + 29.5, 3 + 8.5)
    assert (a.id, a.vehicle_type, a.plate, a.occluded_by) == (1, "sedan", "AB-0001", (0, 2))
    assert a.visible_px == 18 and a.amodal_px == int(amodal.sum()) and a.occlusion == "partial"
    # a hidden vehicle: no visible box, its amodal box still given; the second vehicle's own points
    assert b.bbox_visible is None and b.bbox_amodal == a.bbox_amodal and b.occlusion == "total"
    assert (b.id, b.plate) == (2, "AB-0002")
    np.testing.assert_array_equal(b.vertices_world, points.vertices_world[1])
    np.testing.assert_array_equal(b.vertices_image, points.vertices_uv[1])
    np.testing.assert_array_equal(b.vertex_depth_m, points.vertex_depth_m[1])
    np.testing.assert_array_equal(b.vertex_visible, vis[1])
    np.testing.assert_array_equal(b.kernel_visible_fraction, fr[1, :11])
    assert b.plate_visible_fraction == {"front": fr[1, 11], "rear": fr[1, 12]}
    np.testing.assert_array_equal(b.plate_corners_image["front"], points.plates_uv[1, :4])
    np.testing.assert_array_equal(b.plate_corners_image["rear"], points.plates_uv[1, 4:])
    # unhidden (no amodal mask): the amodal box is the visible one
    (c,) = assemble([_kept(v, crop, visible)], model_points(CAM, [_kept(v, crop, visible)]), vis[:1], fr[:1])
    assert c.bbox_amodal == c.bbox_visible == a.bbox_visible


@pytest.mark.parametrize("axis,end", [(0, "low"), (0, "high"), (1, "low"), (1, "high")])
def test_a_vertex_is_in_the_image_up_to_the_outer_half_pixel_of_each_edge(axis, end):
    v = _vehicle(1, Pose(0.0, 0.0, 0.0))
    kept = [_kept(v)]
    uv = model_points(_camera_shifted(), kept).vertices_uv[0, :, axis]
    i = int(np.argmin(uv) if end == "low" else np.argmax(uv))
    edge = -0.5 if end == "low" else (W, H)[axis] - 0.5
    eps = 1e-3
    for inside, target in ((True, edge + eps if end == "low" else edge - eps),
                           (False, edge - eps if end == "low" else edge + eps)):
        shift = [0.0, 0.0]
        shift[axis] = target - uv[i]
        points = model_points(_camera_shifted(*shift), kept)
        assert points.vertices_uv[0, i, axis] == pytest.approx(target, abs=1e-6)
        expect = np.ones(16, bool)
        expect[i] = inside
        # the others are well inside (the vehicle is ~100 px across)
        np.testing.assert_array_equal(points.in_image[0], expect)


def test_a_vertex_half_a_metre_in_front_of_the_camera_is_in_the_image():
    v = _vehicle(1, Pose(0.0, 0.0, 0.0))
    V = transform_points(v.pose.T_world_from_vehicle(), vertices_vehicle(v.shape))
    i = int(np.argmax(V[:, 2] - V[:, 0]))  # a rear top vertex
    out = V[i] - V.mean(axis=0)
    cam = Camera.look_at(V[i] + 0.5 * out / np.linalg.norm(out), V[i], W, H, hfov_deg=60.0)
    points = model_points(cam, [_kept(v)])
    assert points.vertex_depth_m[0, i] == pytest.approx(0.5)
    assert points.in_image[0, i]


def _painted(vehicles):
    """Label buffers of vehicles painted far to near, each its silhouette (kernel 1)."""
    vid = np.zeros((H, W), np.uint16)
    part = np.zeros((H, W), np.uint8)
    for v in vehicles:
        b = _silhouette_buffers(v)
        vid = np.where(b.vehicle_id_px > 0, b.vehicle_id_px, vid).astype(np.uint16)
        part = np.where(b.vehicle_id_px > 0, b.part_px, part).astype(np.uint8)
    return LabelBuffers(vid, part)


@pytest.mark.parametrize("x, y, where", [
    (10.0, 0.0, "wholly in the top-left quarter"), (-4.0, 0.0, "wholly in the bottom-right quarter"),
    (2.0, 6.0, "across the left edge"), (-8.0, -6.0, "across the right edge"), (-2.0, 6.0, "across the bottom edge"),
])
def test_a_vehicle_anywhere_in_the_image_or_across_its_edge_gets_its_ground_truth(x, y, where):
    from synth.groundtruth import frame_ground_truth
    v = _vehicle(1, Pose(x, y, 0.0))
    buffers = _silhouette_buffers(v)
    far_behind = _vehicle(2, Pose(-60.0, 50.0, 0.0))
    tris = {1: _body_triangles(v.shape), 2: _body_triangles(far_behind.shape)}
    uv, _ = CAM.project(transform_points(v.pose.T_world_from_vehicle(), vertices_vehicle(v.shape)))
    across = (uv.min(axis=0) < -0.5).any() or (uv.max(axis=0) > [W - 0.5, H - 0.5]).any()
    assert across == where.startswith("across")
    geo = frame_geometry(CAM, [far_behind, v], tris)
    assert [w.id for w in geo.near_view] == [1]
    gt = frame_ground_truth(0, 0.0, [far_behind, v], tris, [], CAM, buffers.vehicle_id_px, buffers.part_px,
                            lambda ids: _painted([v]).vehicle_id_px)
    (g,) = gt.vehicles
    ys, xs = np.nonzero(buffers.vehicle_id_px == 1)
    assert g.visible_px == xs.size and g.bbox_visible == (xs.min() - 0.5, ys.min() - 0.5, xs.max() + 0.5,
                                                           ys.max() + 0.5)
    assert g.vertex_visible.any() and (~g.vertex_visible).any()  # some seen, some behind its own body


def test_vehicles_off_the_image_but_near_it_are_kept_for_culling_only_and_give_no_record():
    from synth.groundtruth import frame_ground_truth
    near_left = _vehicle(1, Pose(8.0, 8.0, 0.0))  # image u ≈ −80 … −21: off the image, inside the grown view
    seen = _vehicle(2, Pose(0.0, 0.0, 0.0))
    tris = {1: _body_triangles(near_left.shape), 2: _body_triangles(seen.shape)}
    geo = frame_geometry(CAM, [near_left, seen], tris)
    assert [w.id for w in geo.near_view] == [1, 2]
    buffers = _painted([seen])
    (only,) = occlusion_candidates(CAM, geo, [], buffers)
    assert only.vehicle.id == 2
    gt = frame_ground_truth(3, 0.1, [near_left, seen], tris, [], CAM, buffers.vehicle_id_px, buffers.part_px,
                            lambda ids: buffers.vehicle_id_px)
    assert [g.id for g in gt.vehicles] == [2]


def test_a_vehicle_across_the_camera_plane_is_kept_and_its_crop_is_the_whole_image():
    v = _vehicle(1, Pose(-15.0, 12.5, 0.0))  # beside and behind the camera's foot point
    V = transform_points(v.pose.T_world_from_vehicle(), vertices_vehicle(v.shape))
    _, z = CAM.project(V)
    assert (z > 0).any() and (z < 0).any()
    geo = frame_geometry(CAM, [v], {1: _body_triangles(v.shape)})
    assert [w.id for w in geo.near_view] == [1]
    buffers = LabelBuffers(np.zeros((H, W), np.uint16), np.zeros((H, W), np.uint8))
    (seen,) = occlusion_candidates(CAM, geo, [], buffers)
    assert seen.crop == (0, 0, W, H) and seen.needs_amodal  # no pixel shown: drawn alone


def test_a_nearer_vehicle_hides_part_of_the_farther_one_and_its_vertices():
    from synth.groundtruth import frame_ground_truth
    near, far = _vehicle(1, Pose(-2.0, 2.0, 0.0)), _vehicle(2, Pose(0.0, 0.0, 0.0))
    tris = {1: _body_triangles(near.shape), 2: _body_triangles(far.shape)}
    buffers = _painted([far, near])
    alone = {i: _painted([w]).vehicle_id_px for i, w in ((1, near), (2, far))}
    calls = []

    def render_ids(ids):
        calls.append(sorted(ids))
        return np.max([alone[i] for i in ids], axis=0).astype(np.uint16)

    gt = frame_ground_truth(0, 0.0, [near, far], tris, [], CAM, buffers.vehicle_id_px, buffers.part_px, render_ids)
    g_near, g_far = sorted(gt.vehicles, key=lambda g: g.id)
    n_alone = np.count_nonzero(alone[2])
    assert g_far.amodal_px == n_alone and 0 < g_far.visible_px < n_alone
    assert g_far.occluded_by == (1,) and g_far.occlusion in ("partial", "total")
    assert g_near.occluded_by == () and g_near.visible_px == g_near.amodal_px == np.count_nonzero(alone[1])
    assert [2] in calls or any(2 in c for c in calls)
    # the amodal box is the far vehicle's whole silhouette, the visible one its shown part
    ys, xs = np.nonzero(alone[2])
    assert g_far.bbox_amodal == (xs.min() - 0.5, ys.min() - 0.5, xs.max() + 0.5, ys.max() + 0.5)
    ys, xs = np.nonzero(buffers.vehicle_id_px == 2)
    assert g_far.bbox_visible == (xs.min() - 0.5, ys.min() - 0.5, xs.max() + 0.5, ys.max() + 0.5)
    # vertices: hidden by the near body only where its silhouette covers them
    (g_alone,) = frame_ground_truth(0, 0.0, [far], {2: tris[2]}, [], CAM, alone[2],
                                    _painted([far]).part_px, render_ids).vehicles
    newly_hidden = g_alone.vertex_visible & ~g_far.vertex_visible
    assert newly_hidden.any()
    px = np.round(g_far.vertices_image[newly_hidden]).astype(int)
    assert (alone[1][px[:, 1], px[:, 0]] == 1).all()
    assert not (g_far.vertex_visible & ~g_alone.vertex_visible).any()


def test_a_frame_with_no_vehicle_in_view_keeps_its_frame_number_and_time():
    from synth.groundtruth import frame_ground_truth
    off = _vehicle(1, Pose(-60.0, 50.0, 0.0))
    empty = np.zeros((H, W), np.uint16)
    for vehicles in ([], [off]):
        gt = frame_ground_truth(7, 0.25, vehicles, {1: _body_triangles(off.shape)}, [], CAM, empty,
                                empty.astype(np.uint8), lambda ids: empty)
        assert (gt.frame, gt.time_s, gt.vehicles) == (7, 0.25, ())


def test_self_blockers_limit_which_own_triangles_hide_the_vehicle_and_default_to_all():
    from synth.groundtruth import frame_ground_truth
    v = _vehicle(1, Pose(0.0, 0.0, 0.0))
    tris = {1: _body_triangles(v.shape)}
    b = _silhouette_buffers(v)

    def run(self_blockers):
        (g,) = frame_ground_truth(0, 0.0, [v], tris, [], CAM, b.vehicle_id_px, b.part_px, lambda ids: b.vehicle_id_px,
                                  self_blockers).vehicles
        return g.vertex_visible

    default = run(None)
    assert default.any() and not default.all()  # the body hides its far vertices
    np.testing.assert_array_equal(run({2: 0}), default)  # an id not in the mapping: all its triangles
    np.testing.assert_array_equal(run({1: len(tris[1])}), default)
    assert run({1: 0}).all()  # no own triangle may hide it: every vertex (all in the image) seen
