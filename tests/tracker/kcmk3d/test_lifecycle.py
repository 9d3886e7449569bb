"""Births from blobs that a fitted model explains; merged blobs split by the tracked models."""
from __future__ import annotations

import numpy as np
import pytest

from synth.vehicle import Pose, preset
from tracker.methods.kcmk3d.fes import frame_features
from tracker.methods.kcmk3d.lifecycle import BirthParams, ModelBirths, TrackModel, model_boxes, silhouette_mask

from _frames import background, camera, draw  # tests/tracker/kcmk3d/_frames.py

SEDAN = preset("sedan").as_array()


def _poses(n=5):
    # driving along +x at 10 m/s, 10 frames/s
    return np.array([[-4.0 + 1.0 * k, -1.8, 0.0] for k in range(n)])


def _run(births: ModelBirths, frames, masks, tracked=None):
    out = []
    cam = births.camera
    for k, (img, fg) in enumerate(zip(frames, masks)):
        t = np.zeros((cam.height, cam.width), bool) if tracked is None else tracked
        out.append(births.step(k, frame_features(img), fg, t))
    return out


def test_a_moving_vehicle_is_born_with_its_type_pose_and_speed():
    cam = camera()
    poses = _poses()
    frames = [draw(background(cam, k), cam, preset("sedan"), Pose(*X)) for k, X in enumerate(poses)]
    masks = [silhouette_mask(cam, SEDAN, X) for X in poses]
    births = ModelBirths(cam, 10.0, BirthParams(n_init=3))
    out = _run(births, frames, masks)
    assert [len(b) for b in out[:2]] == [0, 0]  # not before n_init frames
    first = next(b for b in out if b)
    (b,) = first
    k = out.index(first)
    assert b.vehicle_type == "sedan", b.type_scores
    assert np.linalg.norm(b.pose[:2] - poses[k][:2]) < 0.3 and abs(b.pose[2]) < 0.1, b.pose
    assert b.speed_mps == pytest.approx(10.0, rel=0.25)
    assert b.support > 0.5


def test_a_ghost_is_not_born():
    # a hole in the background model: a vehicle-sized blob that does not move, over bare road
    cam = camera()
    masks = [silhouette_mask(cam, SEDAN, _poses()[2])] * 5
    frames = [background(cam, k) for k in range(5)]
    assert not any(_run(ModelBirths(cam, 10.0), frames, masks))


def test_a_moving_blob_without_a_vehicles_edges_is_not_born():
    # foreground that moves like a vehicle (a shadow, a light change) over bare road
    cam = camera()
    masks = [silhouette_mask(cam, SEDAN, X) for X in _poses()]
    frames = [background(cam, k) for k in range(5)]
    assert not any(_run(ModelBirths(cam, 10.0), frames, masks))


def test_a_merged_blob_is_split_by_the_tracked_model():
    cam = camera()
    tracked_pose = np.array([2.0, -1.8, 0.0])
    other_pose = np.array([6.6, -1.8, 0.0])  # close behind in the image: one merged blob
    fg = silhouette_mask(cam, SEDAN, np.stack([tracked_pose, other_pose]))
    births = ModelBirths(cam, 10.0)
    tracked = silhouette_mask(cam, SEDAN, tracked_pose)
    whole = births.residual_blobs(fg, np.zeros_like(fg))
    rest = births.residual_blobs(fg, tracked)
    assert len(whole) == 1  # the two vehicles are one blob ...
    assert len(rest) == 1  # ... and the tracked model leaves the other
    other_box = model_boxes(cam, SEDAN, other_pose[None])[0]
    np.testing.assert_allclose(rest[0], other_box, atol=6)
    # a blob wholly explained by the tracked models leaves nothing
    assert len(births.residual_blobs(tracked, tracked)) == 0


def test_place_puts_the_models_bottom_centre_on_the_blobs():
    cam = camera()
    truth = np.array([3.0, -1.8, 0.3])
    box = model_boxes(cam, SEDAN, truth[None])[0]
    births = ModelBirths(cam, 10.0)
    X = births.place(SEDAN, births.ground.point(np.array([(box[0] + box[2]) / 2, box[3]])), 0.3, box)
    np.testing.assert_allclose(X[:2], truth[:2], atol=0.35)


def test_the_track_model_sums_its_type_over_frames():
    cam = camera()
    poses = _poses()
    frames = [draw(background(cam, k), cam, preset("suv"), Pose(*X)) for k, X in enumerate(poses)]
    masks = [silhouette_mask(cam, preset("suv").as_array(), X) for X in poses]
    out = _run(ModelBirths(cam, 10.0, BirthParams(n_init=3)), frames, masks)
    k = next(i for i, b in enumerate(out) if b)
    model = TrackModel(cam, out[k][0], BirthParams(type_frames=2, type_every=1))
    model.observe(frame_features(frames[k + 1]), poses[k + 1], model_boxes(cam, model.shape, poses[k + 1][None])[0],
                  np.random.default_rng(0))
    assert model.type_frames == 2 and model.vehicle_type == "suv", model.type_scores


def test_bad_parameters_are_named():
    with pytest.raises(ValueError, match="n_init"):
        BirthParams(n_init=0)
    with pytest.raises(ValueError, match="min_iou"):
        BirthParams(min_iou=1.5)


def _coming_in_over_the_top():
    """A sedan driving towards a camera that sees only its lower part: cut by the top border."""
    from synth.camera import Camera
    cam = Camera.look_at((-20.0, -9.0, 7.0), (-10.0, -3.0, -2.0), 640, 480, hfov_deg=50.0)
    poses = np.array([[1.0 - k, -1.8, np.pi] for k in range(6)])
    assert np.all(model_boxes(cam, SEDAN, poses)[:, 1] < 0)  # the roof outside the image in every frame
    frames = [draw(background(cam, k), cam, preset("sedan"), Pose(*X)) for k, X in enumerate(poses)]
    masks = [silhouette_mask(cam, SEDAN, X) for X in poses]
    return cam, poses, frames, masks


def test_a_vehicle_cut_by_the_top_border_is_born_at_its_foot():
    cam, poses, frames, masks = _coming_in_over_the_top()
    out = _run(ModelBirths(cam, 10.0, BirthParams(n_init=3, cut_top=True)), frames, masks)
    first = next(b for b in out if b)
    (b,) = first
    k = out.index(first)
    assert np.linalg.norm(b.pose[:2] - poses[k][:2]) < 0.4, (b.pose, poses[k])
    assert abs(abs(b.pose[2]) - np.pi) < 0.15, b.pose
    assert b.blob_box_px[1] < 2  # born from the cut blob


def test_a_vehicle_cut_by_the_top_border_waits_by_default():
    cam, _, frames, masks = _coming_in_over_the_top()
    assert not BirthParams().cut_top
    assert not any(_run(ModelBirths(cam, 10.0, BirthParams(n_init=3)), frames, masks))
