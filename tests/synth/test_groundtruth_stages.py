"""The ground-truth stages one at a time (synth/groundtruth/stages.py), on label
buffers rasterised with cv2 from the model: expected values are analytic."""
from types import SimpleNamespace

import cv2
import numpy as np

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
