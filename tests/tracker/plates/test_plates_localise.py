"""Plate localisation from the model, refinement in the image, and the homography warp."""
import cv2
import numpy as np
import pytest

from synth.camera import Camera
from synth.plates import plate_texture
from synth.vehicle import Pose, preset
from tracker.plates.localise import SEARCH_FRACTION, PlateCanvas, locate_plate, plate_view, to_grey, warp_plate

CANVAS = PlateCanvas()


def _scene(yaw=0.0):
    cam = Camera.look_at([12.0, -2.5, 1.6], [0.0, 0.0, 0.5], 640, 480, hfov_deg=18.0)
    shape, pose = preset("sedan"), Pose(0.0, 0.0, yaw)
    return cam, shape, pose


def _render(view, texture_rgb, background=0.25):
    """The plate texture drawn into a grey frame at the view's corners (homography)."""
    tex = cv2.cvtColor(texture_rgb, cv2.COLOR_RGB2GRAY).astype(np.float32) / 255.0
    # the texture at about the plate's size in the frame (a renderer's mip-map)
    n = int(round(view.length_px))
    tex = cv2.resize(tex, (n, int(round(n * tex.shape[0] / tex.shape[1]))), interpolation=cv2.INTER_AREA)
    h, w = tex.shape
    src = np.float32([[-0.5, -0.5], [w - 0.5, -0.5], [w - 0.5, h - 0.5], [-0.5, h - 0.5]])
    H = cv2.getPerspectiveTransform(src, view.corners_px.astype(np.float32))
    frame = cv2.warpPerspective(tex, H, (640, 480), flags=cv2.INTER_LINEAR, borderValue=background)
    return frame.astype(np.float64), tex


def test_the_plate_facing_the_camera_is_chosen():
    cam, shape, pose = _scene(yaw=0.0)  # heading +x, toward the camera at x = 12: the front faces it
    v = plate_view(cam, shape, pose)
    assert v.side == "front" and v.facing_cos > 0.5 and v.in_image
    v = plate_view(cam, shape, Pose(0.0, 0.0, np.pi))
    assert v.side == "rear"
    assert plate_view(cam, shape, Pose(0.0, 0.0, np.pi / 2)) is None or plate_view(
        cam, shape, Pose(0.0, 0.0, np.pi / 2)).facing_cos < 0.3


def test_a_rendered_plate_warps_back_to_its_texture():
    cam, shape, pose = _scene()
    view = plate_view(cam, shape, pose)
    assert view.length_px > 90
    frame, tex = _render(view, plate_texture("AB-1234", "eu"))
    canvas = warp_plate(frame, view.corners_px, CANVAS)
    ys, xs = CANVAS.plate_slice()
    want = cv2.resize(tex, (CANVAS.width_px, CANVAS.height_px), interpolation=cv2.INTER_AREA)
    err = np.abs(canvas[ys, xs] - want)[1:-1, 1:-1]  # the outermost ring mixes with the background
    # stated error: mean |Δ| < 0.04 of full scale, 95th percentile < 0.2 (resampling at strokes' edges)
    assert err.mean() < 0.04, err.mean()
    assert np.percentile(err, 95) < 0.2
    assert canvas.shape == CANVAS.shape


def test_model_corners_off_by_pixels_are_found_again_in_the_image():
    cam, shape, pose = _scene()
    view = plate_view(cam, shape, pose)
    frame, _ = _render(view, plate_texture("XY 987", "black"), background=0.6)
    rng = np.random.default_rng(5)
    for _ in range(5):
        off = view.corners_px + rng.uniform(-6, 6, 2) + rng.normal(0, 0.4, (4, 2))
        found = locate_plate(frame, off, search_px=10.0)
        err = np.linalg.norm(found - view.corners_px, axis=1)
        # from up to 6 px off (and ±0.4 px of shape error, which the edges' directions keep) to within 1.2 px on average
        assert err.mean() < 1.2 and err.max() < 2.0, err


def test_a_light_plate_on_a_light_body_is_found_a_third_of_a_plate_off_not_the_body_edge_below_it():
    """The model's plate a third of a plate's length off in x and up to 0.4 of it in y (a
    tracker's pose some tens of centimetres out; beyond the former ±25 % search): the search
    (±SEARCH_FRACTION of the length) finds a light US plate on a light body by its four edges
    and its characters, not the strong straight edge of the body over the dark road just below
    it (plates_10's vehicle 8, measured).  Measured limit: from 0.6 of a length off it can lock
    on a neighbour (docs/plates.md)."""
    cam, shape, pose = _scene()
    view = plate_view(cam, shape, pose)
    L = view.length_px
    frame, _ = _render(view, plate_texture("AB-1234", "us"), background=0.75)
    frame = frame.copy()
    c = view.corners_px
    y = int(c[:, 1].max() + L / 4.7)  # the body's lower edge a plate height below it, over a dark road
    frame[y:, int(c[:, 0].min() - 1.5 * L):int(c[:, 0].max() + 1.5 * L)] = 0.05
    for sx in (-0.3, 0.3):
        for sy in (-0.4, -0.15, 0.15, 0.4):
            found = locate_plate(frame, c + np.array([sx, sy]) * L, search_px=SEARCH_FRACTION * L)
            err = np.linalg.norm(found - c, axis=1)
            # to within 2 px on average, 3 px at worst
            assert err.mean() < 2.0 and err.max() < 3.0, ((sx, sy), err)


def test_to_grey_scales_uint8_to_unit_range():
    img = np.full((4, 4, 3), 255, np.uint8)
    assert to_grey(img).max() == pytest.approx(1.0)


def test_bad_corners_are_refused():
    with pytest.raises(ValueError, match="corners_px"):
        warp_plate(np.zeros((10, 10)), np.full((4, 2), np.nan))
