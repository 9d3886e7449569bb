"""Ground truth from geometry and label buffers, without GL: the buffers here are
rasterised with cv2 from the same model, so every expected value is analytic."""
import json
from types import SimpleNamespace

import cv2
import numpy as np
import pytest

from synth.camera import Camera
from synth.groundtruth import (SceneObject, frame_ground_truth, occlusion_state, polygon_area_px, project_static)
from synth.vehicle import KERNELS, Pose, face_normals_vehicle, preset, transform_points, vertices_vehicle

W, H = 320, 240


def _camera(dist=(0, 0, 0, 0, 0)):
    # A surveillance view: 8 m up, beside and behind-left of the vehicle's path
    return Camera.look_at([-12.0, 10.0, 8.0], [0.0, 0.0, 0.8], W, H, hfov_deg=50.0, dist=dist)


def _body_triangles(shape):
    V = vertices_vehicle(shape)
    tris = []
    for face in KERNELS + ((0, 3, 2, 1),):
        for i in range(1, len(face) - 1):
            tris.append(V[[face[0], face[i], face[i + 1]]])
    return np.array(tris)


def _rasterise(camera, vehicle, triangles_local):
    """Painter's-algorithm label buffers of one vehicle (faces sorted far to near)."""
    vid = np.zeros((H, W), np.uint16)
    part = np.zeros((H, W), np.uint8)
    T = vehicle.pose.T_world_from_vehicle()
    V = transform_points(T, vertices_vehicle(vehicle.shape))
    normals = face_normals_vehicle(vehicle.shape) @ T[:3, :3].T
    C = camera.center_world
    order = []
    for k, face in enumerate(KERNELS):
        P = V[list(face)]
        if np.dot(normals[k], C - P.mean(0)) > 0:
            order.append((np.linalg.norm(P.mean(0) - C), k, P))
    for _, k, P in sorted(order, reverse=True):
        uv, _ = camera.project(P)
        poly = np.round(uv * 16).astype(np.int32)
        mask = np.zeros((H, W), np.uint8)
        cv2.fillPoly(mask, [poly], 1, lineType=cv2.LINE_8, shift=4)
        vid[mask > 0] = vehicle.id
        part[mask > 0] = k + 1
    return vid, part


def _only(alone_ids):
    """A render_ids stand-in: the given vehicles' pixels of an unoccluded id image."""
    return lambda ids: np.where(np.isin(alone_ids, list(ids)), alone_ids, 0).astype(np.uint16)


def _vehicle(vid=1, pose=Pose(0.0, 0.0, 0.0)):
    return SimpleNamespace(id=vid, vehicle_type="sedan", shape=preset("sedan"), pose=pose, speed_mps=10.0,
                           plate_text="AB-1234", plate_style="eu")


def test_occlusion_rule():
    assert occlusion_state(0, 100) == "total"
    assert occlusion_state(90, 100) == "normal"
    assert occlusion_state(89, 100) == "partial"
    with pytest.raises(ValueError):
        occlusion_state(0, 0)


def test_polygon_area_of_a_square_facing_the_camera():
    cam = Camera.look_at([0, 0, 10], [0, 1e-9 + 1, 10], W, H, K=np.array([[100.0, 0, 159.5], [0, 100.0, 119.5], [0, 0, 1]]))
    sq = np.array([[-1, 10, 11], [1, 10, 11], [1, 10, 9], [-1, 10, 9]], float)  # 2×2 m at 10 m
    assert polygon_area_px(cam, sq) == pytest.approx((2 * 100 / 10) ** 2, rel=1e-6)


def test_unoccluded_vehicle_self_occlusion_and_kernels():
    cam = _camera()
    v = _vehicle()
    tris = {1: _body_triangles(v.shape)}
    vid, part = _rasterise(cam, v, tris[1])
    called = []
    gt = frame_ground_truth(0, 0.0, [v], tris, [], cam, vid, part, lambda ids: called.append(ids))
    (g,) = gt.vehicles
    assert not called  # nothing can hide it: no render-alone needed
    assert g.occlusion == "normal" and g.visible_fraction == 1.0 and g.occluded_by == ()
    # Seen from behind-left-above: the front-bottom-right vertex (3) is hidden by the body, the rear-left-top (5) seen
    assert not g.vertex_visible[3] and g.vertex_visible[5] and g.vertex_visible[12]
    # Faces turned away read 0; faces seen unhidden read ≈ 1
    T = v.pose.T_world_from_vehicle()
    normals = face_normals_vehicle(v.shape) @ T[:3, :3].T
    V = transform_points(T, vertices_vehicle(v.shape))
    for k, face in enumerate(KERNELS):
        facing = np.dot(normals[k], cam.center_world - V[list(face)].mean(0)) > 0
        if not facing:
            assert g.kernel_visible_fraction[k] == 0.0
    assert g.kernel_visible_fraction[3] > 0.9  # roof
    assert g.kernel_visible_fraction[7] > 0.9  # left side
    # bbox_visible is the mask's box in continuous pixel coordinates
    ys, xs = np.nonzero(vid == 1)
    assert g.bbox_visible == (xs.min() - 0.5, ys.min() - 0.5, xs.max() + 0.5, ys.max() + 0.5)
    assert g.bbox_amodal == g.bbox_visible
    # The rear plate faces the camera, the front plate does not
    assert g.plate_visible_fraction["front"] == 0.0


def test_wall_in_front_hides_vertices_and_asks_for_the_amodal_mask():
    cam = _camera()
    v = _vehicle()
    tris = {1: _body_triangles(v.shape)}
    vid_full, part_full = _rasterise(cam, v, tris[1])
    # A wall between camera and vehicle covering its left part: rows/cols in the image
    wall = np.array([[[-4, 1, 0], [-4, 4, 0], [-4, 4, 2]], [[-4, 1, 0], [-4, 4, 2], [-4, 1, 2]]], float)
    static = project_static(cam, [SceneObject(0, wall)])
    uvw, _ = cam.project(wall.reshape(-1, 3))
    wall_mask = np.zeros((H, W), np.uint8)
    cv2.fillPoly(wall_mask, [np.round(cv2.convexHull(uvw.astype(np.float32))[:, 0]).astype(np.int32)], 1)
    vid = np.where(wall_mask > 0, 0, vid_full).astype(np.uint16)
    part = np.where(wall_mask > 0, 30, part_full).astype(np.uint8)
    gt = frame_ground_truth(0, 0.0, [v], tris, static, cam, vid, part, _only(vid_full))
    (g,) = gt.vehicles
    assert g.amodal_px == int(np.count_nonzero(vid_full == 1))
    assert 0 < g.visible_px < g.amodal_px and g.occluded_by == (0,)
    # Without the wall: self-occlusion only
    (g0,) = frame_ground_truth(0, 0.0, [v], tris, [], cam, vid_full, part_full, _only(vid_full)).vehicles
    hull = cv2.convexHull(uvw.astype(np.float32))
    hidden_by_wall = 0
    for i in range(16):
        inside = cv2.pointPolygonTest(hull, tuple(map(float, g.vertices_image[i])), True)
        if inside > 1.0:  # its image lies inside the wall's, and the wall is nearer: hidden
            assert not g.vertex_visible[i]
            hidden_by_wall += g0.vertex_visible[i]
        elif inside < -1.0:  # clear of the wall: as without it
            assert g.vertex_visible[i] == g0.vertex_visible[i]
    assert hidden_by_wall >= 1


def test_totally_hidden_and_out_of_view():
    cam = _camera()
    v = _vehicle()
    far = _vehicle(2, Pose(500.0, 500.0, 0.0))  # nowhere near the view
    tris = {1: _body_triangles(v.shape), 2: _body_triangles(far.shape)}
    vid_alone, _ = _rasterise(cam, v, tris[1])
    empty = np.zeros((H, W), np.uint16)
    gt = frame_ground_truth(3, 0.1, [v, far], tris, [], cam, empty, empty.astype(np.uint8), _only(vid_alone))
    assert [g.id for g in gt.vehicles] == [1]
    (g,) = gt.vehicles
    assert g.occlusion == "total" and g.bbox_visible is None and g.bbox_amodal is not None
    d = gt.to_json_dict()
    assert d["frame"] == 3 and d["vehicles"][0]["visible_fraction"] == 0.0


def test_amodal_passes_only_for_really_hidden_vehicles_grouped():
    cam = _camera()
    a, b, c = _vehicle(1, Pose(0.0, 0.0, 0.0)), _vehicle(2, Pose(2.0, -3.0, 0.0)), _vehicle(3, Pose(-3.0, 3.5, 0.0))
    tris = {i: _body_triangles(a.shape) for i in (1, 2, 3)}
    bufs = {v.id: _rasterise(cam, v, tris[v.id]) for v in (a, b, c)}
    # Compose by depth: nearer vehicles painted last (c is nearest the camera at (-12, 10, 8))
    order = sorted((a, b, c), key=lambda v: -np.linalg.norm(cam.center_world - [v.pose.x, v.pose.y, 0.8]))
    vid = np.zeros((H, W), np.uint16)
    part = np.zeros((H, W), np.uint8)
    for v in order:
        m = bufs[v.id][0] > 0
        vid[m], part[m] = v.id, bufs[v.id][1][m]
    alone = {i: bufs[i][0] for i in bufs}
    calls = []

    def render_ids(ids):
        calls.append(sorted(ids))
        out = np.zeros((H, W), np.uint16)
        for i in ids:
            out[alone[i] > 0] = i
        return out

    gt = {g.id: g for g in frame_ground_truth(0, 0.0, [a, b, c], tris, [], cam, vid, part, render_ids).vehicles}
    hidden = [i for i in (1, 2, 3) if (alone[i] > 0).sum() > (vid == i).sum()]
    assert hidden, "the scene must hide something"
    # every hidden vehicle was rendered alone; the nearest one (nothing in front) was not
    rendered = {i for c_ in calls for i in c_}
    assert set(hidden) <= rendered and 3 not in rendered
    for i in (1, 2, 3):
        assert gt[i].amodal_px == (alone[i] > 0).sum()
        assert gt[i].visible_px == (vid == i).sum()
    assert gt[3].occluded_by == () and gt[3].occlusion == "normal"


def test_a_vehicle_behind_the_camera_hides_nothing():
    cam = _camera()
    v = _vehicle()
    # straddling and wholly behind the camera (at (-12, 10, 8) looking at the origin)
    behind = _vehicle(2, Pose(-18.0, 15.0, 0.7))
    tris = {1: _body_triangles(v.shape), 2: _body_triangles(behind.shape)}
    vid, part = _rasterise(cam, v, tris[1])
    calls = []
    gt = frame_ground_truth(0, 0.0, [v, behind], tris, [], cam, vid, part, lambda ids: calls.append(ids))
    assert [g.id for g in gt.vehicles] == [1] and not calls
    assert gt.vehicles[0].occlusion == "normal"


@pytest.mark.parametrize("x, y, yaw", [
    (-3.0, -4.0, 0.0),  # right half of the image: u > H for most vertices
    (-2.0, -5.0, 0.3),
    (-1.0, -3.0, -0.3),
    (4.0, 3.0, 0.0),  # left half
    (-4.0, -6.0, 0.0),  # cut by the right border
])
def test_vertex_visibility_holds_in_both_directions(x, y, yaw):
    """A vertex marked visible lies on its own mask; a vertex nothing can hide (a roof
    vertex seen from above the roof) inside the image is marked visible; one outside is not."""
    cam = _camera()
    v = _vehicle(pose=Pose(x, y, yaw))
    tris = {1: _body_triangles(v.shape)}
    vid, part = _rasterise(cam, v, tris[1])
    (g,) = frame_ground_truth(0, 0.0, [v], tris, [], cam, vid, part, _only(vid)).vehicles
    u, w = g.vertices_image[:, 0], g.vertices_image[:, 1]
    inside = (u >= -0.5) & (u < W - 0.5) & (w >= -0.5) & (w < H - 0.5)
    assert not np.any(g.vertex_visible & ~inside)
    for i in np.flatnonzero(g.vertex_visible):
        c, r = int(round(u[i])), int(round(w[i]))
        assert np.any(vid[max(r - 1, 0):r + 2, max(c - 1, 0):c + 2] == 1), f"vertex {i} visible, not on its mask"
    # the camera (8 m up) is above the roof (the body's highest points): nothing of the body
    # lies between it and a roof vertex, and there is nothing else in the scene
    assert cam.center_world[2] > g.vertices_world[12:16, 2].max()
    roof_inside = [i for i in range(12, 16) if inside[i]]
    assert roof_inside, "the case must show some roof vertex"
    assert all(g.vertex_visible[i] for i in roof_inside)
    if x < -3.5:
        assert not inside.all()  # the border case really cuts the vehicle
    else:
        assert inside.all() and (u > H).any() == (x < 0)


@pytest.mark.parametrize("end, position", [
    ("front", [11.0, -3.0, 3.5]),  # ahead of the vehicle (it faces +x), a little to its right
    ("rear", [-11.0, 2.5, 3.5]),  # behind it
])
def test_plate_visible_fraction_counts_the_plate_pixels(end, position):
    """Each plate's visible fraction is its pixels in the part buffer over its projected
    area: ≈ 1 for the plate facing the camera, 0 for the one turned away."""
    from synth.groundtruth import PART_PLATE_FRONT, PART_PLATE_REAR, polygon_area_px
    from synth.vehicle import plate_corners_world

    cam = Camera.look_at(position, [0.0, 0.0, 0.5], W, H, hfov_deg=40.0)
    v = _vehicle()
    tris = {1: _body_triangles(v.shape)}
    vid, part = _rasterise(cam, v, tris[1])
    # the plates, drawn over their faces (they stand 5 mm proud of them): the seen one only
    plates = plate_corners_world(v.shape, v.pose)
    code = {"front": PART_PLATE_FRONT, "rear": PART_PLATE_REAR}
    uv, _ = cam.project(plates[end])
    mask = np.zeros((H, W), np.uint8)
    cv2.fillPoly(mask, [np.round(uv * 16).astype(np.int32)], 1, lineType=cv2.LINE_8, shift=4)
    assert np.all(vid[mask > 0] == 1)  # on the vehicle's own face
    part[mask > 0] = code[end]
    (g,) = frame_ground_truth(0, 0.0, [v], tris, [], cam, vid, part, _only(vid)).vehicles
    other = "rear" if end == "front" else "front"
    n_px = int((mask > 0).sum())
    assert n_px > 40
    area = polygon_area_px(cam, plates[end])
    assert g.plate_visible_fraction[end] == pytest.approx(min(1.0, n_px / area), abs=1e-9)
    assert g.plate_visible_fraction[end] > 0.8
    assert g.plate_visible_fraction[other] == 0.0
    np.testing.assert_allclose(g.plate_corners_image[end], uv, atol=1e-9)
    # the face the plate sits on is seen too; the opposite face is not
    k_face, k_other = (0, 6) if end == "front" else (6, 0)
    assert g.kernel_visible_fraction[k_face] > 0.5 and g.kernel_visible_fraction[k_other] == 0.0


# -- the JSON record of a vehicle and a frame, field by field ----------------------------
def _vehicle_gt(**change):
    from synth.groundtruth import VehicleGT
    V = np.arange(48, dtype=float).reshape(16, 3) / 7.0  # values that need rounding
    uv = np.arange(32, dtype=float).reshape(16, 2) / 3.0
    uv[5] = np.nan  # a vertex behind the camera
    kw = dict(id=3, vehicle_type="van", plate="AB-123", shape=preset("van"), pose=Pose(1.0 / 3.0, -2.0, 0.5),
              speed_mps=12.3456789, vertices_world=V, vertices_image=uv, vertex_depth_m=np.full(16, 5.0),
              vertex_visible=np.arange(16) % 3 == 0, kernel_visible_fraction=np.linspace(0, 1, 11) / 3.0,
              bbox_visible=(1.5, 2.5, 30.5, 40.5), bbox_amodal=(0.5, 2.5, 30.5, 44.5), visible_px=300, amodal_px=400,
              occlusion="partial", occluded_by=(0, 2),
              plate_corners_image={"front": np.full((4, 2), 1.0 / 3.0), "rear": np.full((4, 2), np.nan)},
              plate_visible_fraction={"front": 2.0 / 3.0, "rear": 0.0})
    kw.update(change)
    return VehicleGT(**kw)


def test_vehicle_record_holds_every_field_rounded_as_documented():
    d = _vehicle_gt().to_json_dict()
    assert list(d) == ["id", "type", "plate", "shape", "pose", "speed_mps", "vertices_world", "vertices_image",
                       "vertex_visible", "kernel_visible_fraction", "bbox_visible", "bbox_amodal", "visible_px",
                       "amodal_px", "visible_fraction", "occlusion", "occluded_by", "plate_corners_image"]
    assert (d["id"], d["type"], d["plate"], d["occlusion"], d["occluded_by"]) == (3, "van", "AB-123", "partial", [0, 2])
    assert d["shape"] == {k: round(v, 6) for k, v in preset("van").as_dict().items()}
    assert d["pose"] == {"x": 0.333333, "y": -2.0, "yaw": 0.5} and d["speed_mps"] == 12.345679
    assert d["vertices_world"][1] == [0.428571, 0.571429, 0.714286] and len(d["vertices_world"]) == 16
    # image points to 4 decimals; a point behind the camera is null
    assert d["vertices_image"][1] == [0.6667, 1.0] and d["vertices_image"][5] == [None, None]
    assert d["vertices_image"][15] == [10.0, 10.3333]
    assert d["vertex_visible"] == [k % 3 == 0 for k in range(16)] and type(d["vertex_visible"][0]) is bool
    assert d["kernel_visible_fraction"][1] == 0.033333 and len(d["kernel_visible_fraction"]) == 11
    assert d["bbox_visible"] == [1.5, 2.5, 30.5, 40.5] and d["bbox_amodal"] == [0.5, 2.5, 30.5, 44.5]
    assert (d["visible_px"], d["amodal_px"], d["visible_fraction"]) == (300, 400, 0.75)
    assert d["plate_corners_image"] == {
        "front": {"corners": [[0.3333, 0.3333]] * 4, "visible_fraction": 0.666667},
        "rear": {"corners": [[None, None]] * 4, "visible_fraction": 0.0}}
    json.dumps(d, allow_nan=False)  # plain JSON, no NaN


def test_a_hidden_vehicle_record_has_null_boxes_and_the_frame_record_rounds_time():
    from synth.groundtruth import FrameGT
    v = _vehicle_gt(bbox_visible=None, bbox_amodal=None, visible_px=0, occlusion="total", occluded_by=())
    d = v.to_json_dict()
    assert d["bbox_visible"] is None and d["bbox_amodal"] is None and d["visible_fraction"] == 0.0
    f = FrameGT(frame=7, time_s=7 / 30 + 1e-12, vehicles=(v, _vehicle_gt(id=4))).to_json_dict()
    assert list(f) == ["frame", "time_s", "vehicles"]
    assert f["frame"] == 7 and f["time_s"] == round(7 / 30, 9) and [x["id"] for x in f["vehicles"]] == [3, 4]
    assert FrameGT(frame=0, time_s=0.0, vehicles=()).to_json_dict() == {"frame": 0, "time_s": 0.0, "vehicles": []}


# -- the culling helpers: exact answers at their edges --------------------------------------
@pytest.mark.parametrize("b, overlap", [
    # a = [0, 0, 10, 10], pad 2: b overlaps unless a gap wider than 2 px separates them on some side
    ([12.0, 0, 20, 10], True), ([12.01, 0, 20, 10], False),      # right of a
    ([-10, 0, -2.0, 10], True), ([-10, 0, -2.01, 10], False),     # left of a
    ([0, 12.0, 10, 20], True), ([0, 12.01, 10, 20], False),      # below a
    ([0, -10, 10, -2.0], True), ([0, -10, 10, -2.01], False),     # above a
    ([12.01, 12.01, 20, 20], False), ([-10, 12.01, -2.01, 20], False),  # apart on two sides
    ([20, 3, 30, 4], False), ([3, 20, 4, 30], False),             # apart on one side only
])
def test_boxes_overlap_within_the_pad_on_every_side(b, overlap):
    from synth.groundtruth.projection import boxes_overlap as _boxes_overlap
    a = np.array([0.0, 0.0, 10.0, 10.0])
    assert _boxes_overlap(a, np.array(b, float)) is overlap
    assert _boxes_overlap(np.array(b, float), a) is overlap  # symmetric


@pytest.mark.parametrize("box, crop", [
    ([10.2, 20.7, 30.1, 40.0], (8, 18, 34, 43)),    # floor(x0 − 2), ceil(x1 + 2) + 1 (exclusive)
    ([-5.0, -3.0, 10.0, 12.0], (0, 0, 13, 15)),     # clipped at the top left
    ([50.0, 40.0, 70.0, 60.0], (48, 38, 64, 48)),   # clipped at the bottom right (64 × 48)
    ([-np.inf, -np.inf, np.inf, np.inf], (0, 0, 64, 48)),  # straddling the camera plane: the image
    ([70.0, 10.0, 80.0, 20.0], None),               # right of the image
    ([10.0, -30.0, 20.0, -2.5], (8, 0, 23, 1)),     # ½ px above the image: its first row
    ([10.0, -30.0, 20.0, -3.0], None),               # above the image (padded box ends at −1)
    ([10.0, 50.01, 20.0, 60.0], None),               # below: y0 = 48 = H
])
def test_crop_of_pads_and_clips(box, crop):
    from synth.groundtruth.projection import crop_of as _crop_of
    assert _crop_of(np.array(box), 64, 48) == crop


def test_silhouette_superset_is_the_fill_dilated_by_2_px():
    from synth.groundtruth.projection import ProjectedObject as _Projected, silhouette_superset as _silhouette_superset
    # two triangles covering pixel centres 10 … 19 × 20 … 29 (a square from 9.5 to 19.5)
    sq = np.array([[9.5, 19.5], [19.5, 19.5], [19.5, 29.5], [9.5, 29.5]])
    uv = np.concatenate([sq[[0, 1, 2]], sq[[0, 2, 3]]])
    obj = _Projected(1, np.zeros((2, 3, 3)), uv, np.full(6, 5.0))
    m = _silhouette_superset(obj, (5, 15, 30, 40))
    assert m.dtype == bool and m.shape == (25, 25)
    cols, rows = np.flatnonzero(m.any(axis=0)) + 5, np.flatnonzero(m.any(axis=1)) + 15
    # cv2 fills 10…19 (its fill rule may take the closing edge too: at most 20), ±2 px of dilation
    assert cols[0] in (7, 8) and cols[-1] in (21, 22) and rows[0] in (17, 18) and rows[-1] in (31, 32)
    assert m[20 - 15, 15 - 5] and m.sum() == (cols[-1] - cols[0] + 1) * (rows[-1] - rows[0] + 1)  # a filled rectangle
    assert not m[:, :2].any() and not m[:2].any()
    # an object reaching behind the camera may cover the whole crop
    behind = _Projected(1, np.zeros((2, 3, 3)), uv, np.array([5.0, 5.0, -1.0, 5.0, 5.0, 5.0]))
    whole = _silhouette_superset(behind, (5, 15, 30, 40))
    assert whole.dtype == bool and whole.shape == (25, 25) and whole.all()


def test_local_box_corners_are_the_8_corners_of_the_bounds():
    from synth.groundtruth.projection import local_box_corners as _local_box_corners
    tri = np.array([[[1.0, -2.0, 0.5], [3.0, 4.0, 0.0], [2.0, 0.0, 1.5]],
                    [[-1.0, 1.0, 0.2], [0.0, 0.0, 0.0], [2.5, 5.0, 0.1]]])
    corners = _local_box_corners(tri)
    expected = {(x, y, z) for x in (-1.0, 3.0) for y in (-2.0, 5.0) for z in (0.0, 1.5)}
    assert corners.shape == (8, 3) and {tuple(c) for c in corners.tolist()} == expected


def test_mask_box_of_one_row_and_of_nothing():
    from synth.groundtruth.projection import mask_box as _mask_box
    m = np.zeros((6, 8), bool)
    assert _mask_box(m) is None
    m[3, 2:5] = True
    assert _mask_box(m) == (1.5, 2.5, 4.5, 3.5)


def test_disjoint_groups_put_overlapping_vehicles_apart():
    from synth.groundtruth.projection import disjoint_groups as _disjoint_groups
    boxes = {1: np.array([0.0, 0, 10, 10]), 2: np.array([5.0, 0, 15, 10]), 3: np.array([40.0, 0, 50, 10]),
             4: np.array([11.0, 0, 20, 10])}
    # 2 overlaps 1; 3 is apart from 1; 4 overlaps 2 (and 1 within the pad), not 3
    assert _disjoint_groups([1, 2, 3, 4], boxes) == [[1, 3], [2], [4]]
    assert _disjoint_groups([], boxes) == []


def test_polygon_area_through_a_lens_follows_the_bent_edges():
    # A 2 m square 8 m ahead, seen near the image corner through a strong barrel lens: its
    # image edges bend, and the area from 8 samples per edge matches a 2000-sample boundary.
    from synth.groundtruth import polygons_area_px
    cam = Camera.look_at([0.0, 0.0, 0.0], [0.0, 10.0, 0.0], 640, 480, hfov_deg=80.0, dist=[-0.3, 0.08, 0, 0, 0])
    sq = np.array([[2.0, 8.0, 1.0], [4.0, 8.0, 1.0], [4.0, 8.0, 3.0], [2.0, 8.0, 3.0]])
    s = np.linspace(0.0, 1.0, 2000, endpoint=False)[:, None]
    dense = np.concatenate([a + s * (b - a) for a, b in zip(sq, np.roll(sq, -1, axis=0))])
    uv = cam.project(dense)[0]
    ref = 0.5 * abs(np.sum(uv[:, 0] * np.roll(uv[:, 1], -1) - np.roll(uv[:, 0], -1) * uv[:, 1]))
    pinhole = polygon_area_px(Camera.look_at([0.0, 0.0, 0.0], [0.0, 10.0, 0.0], 640, 480, hfov_deg=80.0), sq)
    assert abs(pinhole - ref) > 0.01 * ref  # the lens matters here
    # a batch of two, padded to 6 corners by repeating the last: the square from two starting corners
    pad = lambda p: np.concatenate([p, p[-1:], p[-1:]])  # noqa: E731
    both = polygons_area_px(cam, np.stack([pad(sq), pad(np.roll(sq, 1, axis=0))]))
    assert both.shape == (2,)
    assert polygon_area_px(cam, sq) == pytest.approx(ref, rel=2e-3)
    np.testing.assert_allclose(both, ref, rtol=2e-3)


def test_polygon_area_is_zero_only_for_a_polygon_reaching_behind_the_camera():
    from synth.groundtruth import polygons_area_px
    cam = Camera.look_at([0.0, 0.0, 0.0], [0.0, 10.0, 0.0], 640, 480, hfov_deg=80.0)
    near = np.array([[0.0, 0.5, 0.0], [0.1, 0.5, 0.0], [0.1, 0.5, 0.1], [0.0, 0.5, 0.1]])  # 0.5 m ahead
    behind = near * [1, -1, 1]
    straddling = np.array([[0.0, -1.0, 0.0], [0.1, 1.0, 0.0], [0.1, 1.0, 0.1], [0.0, -1.0, 0.1]])
    areas = polygons_area_px(cam, np.stack([near, behind, straddling]))
    f = 320.0 / np.tan(np.radians(40.0))
    assert areas[0] == pytest.approx((0.1 / 0.5 * f) ** 2, rel=1e-9)
    assert areas[1] == 0.0 and areas[2] == 0.0


@pytest.mark.parametrize("z, box", [
    ([5.0] * 6, [1.0, 2.0, 7.0, 9.0]),                      # in front: the image box of its points
    ([0.5] * 6, [1.0, 2.0, 7.0, 9.0]),                      # in front at half a metre
    ([-1.0] * 6, [np.inf, np.inf, -np.inf, -np.inf]),       # wholly behind: an empty box
    ([5.0, 5.0, 5.0, -1.0, 5.0, 5.0], [-np.inf, -np.inf, np.inf, np.inf]),  # straddling: unbounded
])
def test_projected_object_box(z, box):
    from synth.groundtruth.projection import ProjectedObject as _Projected
    uv = np.array([[1.0, 2.0], [7.0, 3.0], [4.0, 9.0], [2.0, 2.0], [3.0, 3.0], [5.0, 4.0]])
    obj = _Projected(2, np.zeros((2, 3, 3)), uv, np.array(z))
    assert obj.box_px.tolist() == box
    assert (obj.z_min_m, obj.z_max_m) == (min(z), max(z))
    assert (obj.triangles_uv is not None) == (min(z) > 0)
    assert obj.triangle_z_min_m.tolist() == [min(z[:3]), min(z[3:])]
