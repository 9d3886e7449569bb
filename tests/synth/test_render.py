"""The renderers against the analytic model: silhouettes, depth, occlusion, plates.

Every test that holds for any :class:`synth.renderer.Renderer` runs on both
backends, through the protocol: the GL one (skipped, with what to install, where
no GL platform works) and the CPU stand-in.  Small images (320×240, 160×120) keep
this short.
"""
import cv2
import numpy as np
import pytest

from synth.assets import PartCode, occluder_parts, road_parts, vehicle_parts
from synth.camera import Camera
from synth.scenario import Lighting, Occluder, Road
from synth.plates import plate_texture
from synth.renderer import Renderer
from synth.vehicle import BOTTOM_FACE, KERNELS, Pose, plate_corners_vehicle, preset

W, H = 320, 240
SS = 8  # supersampling of the analytic silhouette
SHAPE = preset("sedan")
POSE = Pose(0.3, -0.2, 0.4)
COLOR = (0.1, 0.3, 0.8)


def _camera(position, target, width=W, height=H):
    # an off-centre principal point: a half-pixel error would not cancel out
    f = 300.0
    K = np.array([[f, 0.0, 0.43 * width + 0.3], [0.0, f * 1.02, 0.47 * height + 0.2], [0.0, 0.0, 1.0]])
    return Camera.look_at(np.array(position, float), np.array(target, float), width, height, K=K)


CAMERA = _camera((7.5, -6.0, 4.5), (0.3, -0.2, 0.7))


def _renderer(camera, static=(), platform=None):
    """A renderer of the backend ``platform`` names ("cpu", else GL) with vehicle 1 added."""
    if platform == "cpu":
        from synth.cpu_renderer import CpuRenderer as factory
    else:
        from synth.gl import GLRenderer as factory
    r = factory(camera, static, Lighting(), platform=platform)
    assert isinstance(r, Renderer)
    r.add_vehicle(1, vehicle_parts(SHAPE, COLOR, "AB-1234", "eu"))
    return r


@pytest.fixture(scope="module", params=[pytest.param("gl", marks=pytest.mark.gl), "cpu"])
def backend(request) -> str:
    """The platform of a backend: the GL one found here (skips without), or "cpu"."""
    return request.getfixturevalue("gl_platform") if request.param == "gl" else "cpu"


@pytest.fixture(scope="module")
def scene(backend):
    """One renderer on the road, and its frame of the vehicle unoccluded."""
    r = _renderer(CAMERA, road_parts(Road()), backend)
    T = POSE.T_world_from_vehicle()
    buf = r.render({1: T})
    yield r, buf, T
    r.close()


def _analytic_coverage(camera, T):
    """(H, W) float: the fraction of each pixel inside the projected model hull
    (all 12 faces filled at SS× supersampling)."""
    V = SHAPE.vertices() @ T[:3, :3].T + T[:3, 3]
    uv, _ = camera.project(V, distort=False)
    # supersampled pixel (I, J) has its centre at ((I + ½)/SS − ½, …) in image pixels
    uv_ss = (uv + 0.5) * SS - 0.5
    canvas = np.zeros((camera.height * SS, camera.width * SS), np.uint8)
    polys = [np.round(uv_ss[list(f)] * 16).astype(np.int32) for f in (*KERNELS, BOTTOM_FACE)]
    for poly in polys:  # one at a time: fillPoly XORs overlapping contours
        cv2.fillPoly(canvas, [poly], 1, lineType=cv2.LINE_8, shift=4)
    return canvas.reshape(camera.height, SS, camera.width, SS).mean(axis=(1, 3))


def _centroid(weights):
    jj, ii = np.mgrid[: weights.shape[0], : weights.shape[1]]
    w = weights.astype(np.float64)
    return np.array([(ii * w).sum() / w.sum(), (jj * w).sum() / w.sum()])


def test_vehicle_mask_matches_the_projected_hull(scene):
    r, buf, T = scene
    # the body (wheels show only below it: extra geometry, outside the model)
    mask = (buf.vehicle_id == 1) & (buf.part != PartCode.WHEEL)
    cover = _analytic_coverage(CAMERA, T)
    ref = cover >= 0.5
    iou = (mask & ref).sum() / (mask | ref).sum()
    assert mask.sum() > 3000
    assert iou > 0.98, iou
    # a systematic shift of the boundary moves the centroid: signed, both axes
    offset = _centroid(mask) - _centroid(cover)
    assert np.all(np.abs(offset) < 0.1), offset
    # and the area agrees (no dilation/erosion by half a pixel)
    perimeter = cv2.arcLength(max(cv2.findContours(ref.astype(np.uint8), cv2.RETR_EXTERNAL,
                                                   cv2.CHAIN_APPROX_NONE)[0], key=len).astype(np.float32), True)
    assert abs(mask.sum() - cover.sum()) < 0.1 * perimeter


def test_labels(scene):
    r, buf, T = scene
    assert buf.vehicle_id.dtype == np.uint16 and buf.part.dtype == np.uint8
    assert buf.color.dtype == np.uint8 and buf.color.shape == (H, W, 3)
    assert buf.depth_m.dtype == np.float32 and buf.depth_m.shape == (H, W)
    seen = set(np.unique(buf.part[buf.vehicle_id == 1]).tolist())
    assert {1, 2, 3, 4, 9, 11, PartCode.PLATE_FRONT} <= seen  # front, bonnet, screen, roof, right side/window
    assert not seen & {7, 8, 10}  # rear, left side and left window face away
    static = set(np.unique(buf.part[buf.vehicle_id == 0]).tolist())
    assert {PartCode.ROAD, PartCode.MARKING} <= static
    # sky: no depth, no label
    sky = buf.part == PartCode.NONE
    assert np.all(buf.depth_m[sky] == 0) and np.all(buf.vehicle_id[sky] == 0)


@pytest.mark.parametrize("kernel", [1, 2, 4, 9])
def test_depth_equals_the_face_plane(scene, kernel):
    r, buf, T = scene
    V = SHAPE.vertices() @ T[:3, :3].T + T[:3, 3]
    P = CAMERA.world_to_camera(V[list(KERNELS[kernel - 1])])
    # plane n·X = c through the face (camera frame);  X = z K⁻¹(u, v, 1)  ⇒  z = c / (n·K⁻¹(u, v, 1))
    n = np.cross(P[1] - P[0], P[2] - P[0])
    c = n @ P[0]
    inside = cv2.erode(((buf.part == kernel) & (buf.vehicle_id == 1)).astype(np.uint8), np.ones((3, 3))) > 0
    assert inside.sum() > 20
    jj, ii = np.nonzero(inside)
    rays = np.linalg.solve(CAMERA.K, np.stack([ii, jj, np.ones_like(ii)]).astype(np.float64))
    z = c / (n @ rays)
    np.testing.assert_allclose(buf.depth_m[jj, ii], z, rtol=1e-3)


def test_road_depth_is_the_ground_plane(scene):
    r, buf, T = scene
    road = cv2.erode((buf.part == PartCode.ROAD).astype(np.uint8), np.ones((3, 3))) > 0
    jj, ii = np.nonzero(road)
    pts = CAMERA.ground_point(np.stack([ii, jj], axis=-1).astype(np.float64))
    _, z = CAMERA.project(pts, distort=False)
    np.testing.assert_allclose(buf.depth_m[jj, ii], z, rtol=1e-3)


def test_wall_hides_the_vehicle_and_render_alone_does_not(scene, backend):
    r, buf, T = scene
    # a wall between the camera and the vehicle, across the line of sight
    C, target = CAMERA.center_world, T[:3, 3]
    mid = C + 0.5 * (target - C)
    yaw = np.arctan2(target[1] - C[1], target[0] - C[0]) + np.pi / 2
    wall = Occluder(kind="wall", x_m=float(mid[0]), y_m=float(mid[1]), yaw_deg=float(np.degrees(yaw)), width_m=12.0,
                    depth_m=0.3, height_m=8.0)
    r2 = _renderer(CAMERA, road_parts(Road()) + occluder_parts(wall), backend)
    try:
        hidden = r2.render({1: T})
        assert not np.any(hidden.vehicle_id == 1)
        assert np.any(hidden.part == PartCode.OCCLUDER)
        alone = r2.render_alone(1)
        full = buf.vehicle_id == 1
        assert alone.dtype == bool and alone.shape == (H, W)
        assert (alone & full).sum() / (alone | full).sum() > 0.999
        np.testing.assert_array_equal(r.render_alone(1), alone)
        # hidden vehicles: not drawn, and render_alone empty
        empty = r2.render({})
        assert not np.any(empty.vehicle_id)
        assert not np.any(r2.render_alone(1))
    finally:
        r2.close()


@pytest.mark.gl
@pytest.mark.parametrize("end, position, target", [
    ("front", (3.7, -0.3, 0.7), (2.35, 0.0, 0.31)),
    ("rear", (-3.7, 0.3, 0.7), (-2.35, 0.0, 0.31)),
])
def test_plate_is_visible_and_reads_left_to_right(gl_platform, end, position, target):
    cam = _camera(position, target)
    r = _renderer(cam, (), gl_platform)
    try:
        buf = r.render({1: np.eye(4)})
    finally:
        r.close()
    code = PartCode.PLATE_FRONT if end == "front" else PartCode.PLATE_REAR
    plate = buf.part == code
    assert plate.sum() > 200
    face = (buf.part == (1 if end == "front" else 7)) & ~plate
    colour = buf.color.astype(np.float64)
    body_mean = colour[face].mean(axis=0)
    assert np.abs(colour[plate].mean(axis=0) - body_mean).max() > 40  # the plate differs from the paint
    assert colour[plate].mean(axis=1).std() > 20  # characters on it
    # rectify the rendered plate through its projected corners (TL, TR, BR, BL): it must
    # match the texture, not its mirror image (UVs upright, not mirrored)
    corners = plate_corners_vehicle(SHAPE)[end]
    uv, _ = cam.project(corners, distort=False)
    w, h = 104, 22
    dst = np.float32([[-0.5, -0.5], [w - 0.5, -0.5], [w - 0.5, h - 0.5], [-0.5, h - 0.5]])
    Hm = cv2.getPerspectiveTransform(np.float32(uv), dst)
    seen = cv2.warpPerspective(cv2.cvtColor(buf.color, cv2.COLOR_RGB2GRAY), Hm, (w, h), flags=cv2.INTER_LINEAR)
    tex = cv2.resize(cv2.cvtColor(plate_texture("AB-1234", "eu"), cv2.COLOR_RGB2GRAY), (w, h),
                     interpolation=cv2.INTER_AREA)

    def ncc(a, b):
        a, b = a[3:-3, 12:-4].astype(np.float64), b[3:-3, 12:-4].astype(np.float64)  # the characters
        a, b = a - a.mean(), b - b.mean()
        return (a * b).sum() / np.sqrt((a * a).sum() * (b * b).sum())

    assert ncc(seen, tex) > 0.9
    assert ncc(seen, tex) > ncc(seen, tex[:, ::-1]) + 0.3
    assert ncc(seen, tex) > ncc(seen, tex[::-1, :]) + 0.15  # upside down


def test_two_renders_are_identical(scene):
    r, buf, T = scene
    again = r.render({1: T})
    for name in ("color", "depth_m", "vehicle_id", "part"):
        np.testing.assert_array_equal(getattr(again, name), getattr(buf, name), err_msg=name)


def test_bad_input_raises(scene):
    r, buf, T = scene
    with pytest.raises(KeyError, match="never added"):
        r.render({99: T})
    with pytest.raises(ValueError, match="4, 4"):
        r.render({1: np.eye(3)})
    with pytest.raises(ValueError, match="already added"):
        r.add_vehicle(1, vehicle_parts(SHAPE, COLOR, "AB-1234", "eu"))
    r.render({1: T})  # leave it posed for the other tests


@pytest.mark.gl
def test_shader_programs_are_cached_across_frames(gl_platform):
    # the OSMesa current-context patch: without it pyrender compiles new programs every frame
    r = _renderer(CAMERA, road_parts(Road()), gl_platform)
    T = POSE.T_world_from_vehicle()
    cache = r._colour._program_cache._program_cache
    r.render({1: T})
    n = len(cache)
    for _ in range(3):
        r.render({1: T})
        r.render_alone(1)
    assert len(cache) == n
    r.close()


def test_render_ids_draws_only_the_group(backend):
    # vehicle V2 to the right of vehicle 1 in the image (boxes apart), a pole in front
    # of it; an id above 255 checks both bytes of the 16-bit encoding
    V2 = 0x1234
    T1, T2 = POSE.T_world_from_vehicle(), Pose(4.0, 6.0, 0.0).T_world_from_vehicle()
    C = CAMERA.center_world
    mid = C + 0.5 * (T2[:3, 3] - C)
    pole = Occluder(kind="pole", x_m=float(mid[0]), y_m=float(mid[1]), yaw_deg=0.0, width_m=1.0, height_m=8.0)
    r = _renderer(CAMERA, road_parts(Road()) + occluder_parts(pole), backend)
    try:
        r.add_vehicle(V2, vehicle_parts(SHAPE, (0.8, 0.2, 0.1), "XY-987", "eu"))
        r.add_vehicle(3, vehicle_parts(SHAPE, COLOR, "ZZ-1", "eu"))  # never posed
        buf = r.render({1: T1, V2: T2})
        ids = r.render_ids([1, V2])
        assert ids.dtype == np.uint16 and ids.shape == (H, W)
        assert set(np.unique(ids).tolist()) == {0, 1, V2}
        # one pass of the group == each vehicle alone
        np.testing.assert_array_equal(ids == 1, r.render_alone(1))
        np.testing.assert_array_equal(ids == V2, r.render_alone(V2))
        np.testing.assert_array_equal(r.render_ids([V2, 1, V2]), ids)  # order and repeats do not matter
        np.testing.assert_array_equal(r.render_ids([1]), np.where(ids == 1, ids, 0))
        # nothing static is drawn: the pole hides part of vehicle V2 in render(), not here
        visible2 = buf.vehicle_id == V2
        assert np.all(ids[visible2] == V2)
        hidden = (ids == V2) & ~visible2
        assert hidden.sum() > 200 and np.all(buf.part[hidden] == PartCode.OCCLUDER)
        assert not np.any(ids[(buf.vehicle_id == 0) & (ids != V2)])  # no road, no pole
        # vehicle 1 drawn alone is its unoccluded view
        np.testing.assert_array_equal(ids == 1, buf.vehicle_id == 1)
        # not posed by the last render: not drawn; never added: an error
        assert not np.any(r.render_ids([3]))
        assert not np.any(r.render_ids([]))
        with pytest.raises(KeyError, match="never added"):
            r.render_ids([1, 99])
    finally:
        r.close()


def test_labels_and_depth_come_from_one_exact_pass(scene):
    # the label pass is single-sampled: the depth of a label is the depth of its own
    # surface at the pixel centre (no multisample resolve), so every labelled pixel
    # has a depth and every sky pixel none
    r, buf, T = scene
    assert np.all((buf.depth_m > 0) == (buf.part != PartCode.NONE))
    assert np.all(buf.depth_m[buf.vehicle_id == 1] < buf.depth_m[buf.part == PartCode.ROAD].max())


def test_a_moved_camera_renders_as_a_renderer_made_at_that_pose(backend):
    # set_camera_pose (a moving camera): every buffer equal to a new renderer's at that pose
    T = POSE.T_world_from_vehicle()
    there = _camera((4.0, 7.5, 6.0), (0.0, -0.5, 0.5))
    moved = _renderer(CAMERA, road_parts(Road()), backend)
    fresh = _renderer(there, road_parts(Road()), backend)
    try:
        first = moved.render({1: T})
        moved.set_camera_pose(there.R, there.t)
        assert moved.camera == there
        a, b = moved.render({1: T}), fresh.render({1: T})
        for name in ("color", "depth_m", "vehicle_id", "part"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
        assert not np.array_equal(a.vehicle_id, first.vehicle_id)
        np.testing.assert_array_equal(moved.render_ids([1]), fresh.render_ids([1]))
        # and back: the first pose's frame again
        moved.set_camera_pose(CAMERA.R, CAMERA.t)
        np.testing.assert_array_equal(moved.render({1: T}).vehicle_id, first.vehicle_id)
        with pytest.raises(ValueError, match="rotation"):
            moved.set_camera_pose(2.0 * np.eye(3), np.zeros(3))
        with pytest.raises(ValueError, match="finite"):
            moved.set_camera_pose(np.eye(3), [0.0, np.nan, 1.0])
    finally:
        moved.close()
        fresh.close()
