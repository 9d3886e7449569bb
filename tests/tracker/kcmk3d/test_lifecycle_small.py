"""Births of vehicles too small for a 3-D fit (a preset placed on the blob's box), births that are
a tracked vehicle seen again (ground footprints; a lagging model re-placed), and the geometry."""
from __future__ import annotations

import numpy as np
import pytest

from synth.vehicle import Pose, preset
from tracker.methods.kcmk3d.fes import frame_features
from tracker.methods.kcmk3d.lifecycle import Birth, BirthParams, ModelBirths, SmallBirthParams, TrackModel, \
    model_boxes, silhouette_mask
from tracker.methods.kcmk3d.evidence import foot_cut
from tracker.methods.kcmk3d.vehicles import footprint_overlap, footprints, misplaced_track, place_types_on_box

from _frames import background, camera, draw  # tests/tracker/kcmk3d/_frames.py

SEDAN = preset("sedan").as_array()
VAN = preset("van").as_array()


def _far_poses(n=5):
    # 18–22 m down the road at 320x240: the sedan's box is ~22 px long, under min_size_px (24)
    return np.array([[18.0 + 1.0 * k, -1.8, 0.0] for k in range(n)])


def _run(births, cam, poses, tracked_boxes=None, tracked_feet=None, shape=SEDAN, moving=True):
    out = []
    for k, X in enumerate(poses):
        img = draw(background(cam, k), cam, preset("sedan"), Pose(*X)) if moving else background(cam, k)
        fg = silhouette_mask(cam, shape, X)
        out.append(births.step(k, frame_features(img), fg, np.zeros_like(fg), tracked_boxes, tracked_feet))
    return out


def test_a_small_moving_vehicle_is_born_by_placing_a_preset_on_its_box():
    cam = camera(320, 240)
    poses = _far_poses()
    box = model_boxes(cam, SEDAN, poses[-1][None])[0]
    assert max(box[2] - box[0], box[3] - box[1]) < BirthParams().min_size_px  # too small for a 3-D fit
    out = _run(ModelBirths(cam, 10.0, SmallBirthParams()), cam, poses)
    k = next(i for i, b in enumerate(out) if b)
    (b,) = out[k]
    assert not b.fitted  # placed, not fitted: its type is open for the track model
    assert abs(b.pose[2]) < 0.15 and b.speed_mps == pytest.approx(10.0, rel=0.3)
    assert np.linalg.norm(b.pose[:2] - poses[k][:2]) < 1.5, b.pose  # a 22 px box fixes the depth to ~1 m
    placed = model_boxes(cam, preset(b.vehicle_type).as_array(), b.pose[None])[0]
    inter = np.clip(np.minimum(placed[2:], box[2:]) - np.maximum(placed[:2], box[:2]), 0, None).prod()
    assert inter > 0
    model = TrackModel(cam, b)
    assert model.type_frames == 0 and set(model.type_scores) <= set(b.type_scores)  # scored from the next frames


def test_a_small_ghost_is_not_born():
    cam = camera(320, 240)
    still = np.repeat(_far_poses()[:1], 5, axis=0)  # a hole left in the background model: it does not move
    assert not any(_run(ModelBirths(cam, 10.0, SmallBirthParams()), cam, still, moving=False))


def test_a_small_blob_touching_a_tracked_model_is_not_born():
    # a sliver that a lagging model leaves uncovered touches that model's box
    cam = camera(320, 240)
    poses = _far_poses()
    behind = model_boxes(cam, SEDAN, (poses[-1] - [4.0, 0, 0])[None])[0]
    assert any(_run(ModelBirths(cam, 10.0, SmallBirthParams()), cam, poses, tracked_boxes=np.zeros((0, 4))))
    assert not any(_run(ModelBirths(cam, 10.0, SmallBirthParams()), cam, poses, tracked_boxes=np.vstack([behind])))


def test_a_birth_on_a_tracked_footprint_is_that_vehicle():
    cam = camera()
    poses = np.array([[-4.0 + 1.0 * k, -1.8, 0.0] for k in range(5)])
    assert any(_run(ModelBirths(cam, 10.0, SmallBirthParams()), cam, poses))
    # a tracked model 1 m behind (lagging): their footprints overlap, no second track
    feet = footprints(SEDAN, poses[-1] - [1.0, 0, 0])
    assert not any(_run(ModelBirths(cam, 10.0, SmallBirthParams()), cam, poses, tracked_feet=feet))
    # a tracked vehicle in the next lane does not stop the birth
    feet = footprints(SEDAN, poses[-1] + [0, 3.5, 0])
    assert any(_run(ModelBirths(cam, 10.0, SmallBirthParams()), cam, poses, tracked_feet=feet))


def test_footprint_overlap_is_the_shared_fraction_of_the_smaller():
    a = footprints(SEDAN, np.array([0.0, 0.0, 0.0]))
    length = SEDAN[0]
    b = footprints(np.stack([SEDAN, SEDAN, SEDAN, VAN]),
                   np.array([[0.0, 0.0, 0.0], [length / 2, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, np.pi / 2]]))
    o = footprint_overlap(a, b)[0]
    assert o[0] == pytest.approx(1.0, abs=1e-4) and o[1] == pytest.approx(0.5, abs=1e-3) and o[2] == 0.0
    assert 0.3 < o[3] < 0.6  # crossed: the width of one times the width of the other, over the smaller area


def test_place_types_on_box_finds_the_type_and_position_of_a_box():
    cam = camera(320, 240)
    truth = np.array([20.0, -1.8, 0.0])
    box = model_boxes(cam, VAN, truth[None])[0]
    shapes = np.stack([SEDAN, VAN])
    iou, k, pose = place_types_on_box(cam, box, shapes, truth[:2] + [1.2, 0.4], 0.0)
    assert k == 1 and iou > 0.9
    assert np.linalg.norm(pose[:2] - truth[:2]) < 0.5


def test_a_lagging_model_is_replaced_by_its_vehicles_birth_but_a_neighbour_is_not():
    cam = camera()
    truth = np.array([4.0, -1.8, 0.0])
    lag = truth - [2.0, 0.0, 0.0]  # the tracked model 2 m behind its vehicle
    blob = model_boxes(cam, SEDAN, truth[None])[0]  # the detector sees the one vehicle
    track_box = model_boxes(cam, SEDAN, lag[None])
    rest = np.array([track_box[0, 2] - 4, blob[1], blob[2], blob[3]])  # what the model leaves uncovered
    birth_pose = truth + [0.4, 0.1, 0.05]
    out = misplaced_track(cam, rest, birth_pose, SEDAN, track_box, SEDAN[None], lag[None], blob[None],
                          gate_m=4.0, tau_shape=0.35, min_iou=0.5)
    assert out is not None and out[0] == 0
    assert np.linalg.norm(out[1][:2] - truth[:2]) < 0.5
    # two vehicles side by side in one blob: one model does not fit it
    other = truth + [0.0, 3.5, 0.0]
    both = model_boxes(cam, np.stack([SEDAN, SEDAN]), np.stack([truth, other]))
    blob2 = np.r_[both[:, :2].min(axis=0), both[:, 2:].max(axis=0)]
    tb = model_boxes(cam, SEDAN, truth[None])
    assert misplaced_track(cam, both[1], other, SEDAN, tb, SEDAN[None], truth[None], blob2[None],
                           gate_m=4.0, tau_shape=0.35, min_iou=0.5) is None
    # nor is a van the rest of a tracked sedan
    assert misplaced_track(cam, rest, birth_pose, VAN, track_box, SEDAN[None], lag[None], blob[None],
                           gate_m=4.0, tau_shape=0.35, min_iou=0.5) is None


def test_pf3d_keeps_fitting_every_birth():
    # BirthParams (pf3d's) makes no candidate of a blob too small to fit; kcmk3d's places one
    cam = camera(320, 240)
    assert not any(_run(ModelBirths(cam, 10.0, BirthParams()), cam, _far_poses()))


def test_bad_new_parameters_are_named():
    with pytest.raises(ValueError, match="max_footprint_overlap"):
        BirthParams(max_footprint_overlap=2.0)
    with pytest.raises(ValueError, match="min_placed_iou"):
        BirthParams(min_placed_iou=-0.1)


@pytest.mark.parametrize("first_every", [1, 3])
def test_the_first_shape_fit_takes_its_frames_at_its_own_spacing(first_every):
    # births.shape_first_every: until the first shape fit its frames are this many apart, then
    # shape_every apart (the refits after each turnover of the kept frames)
    cam = camera()
    X = np.array([-1.0, -1.8, 0.0])
    img = draw(background(cam), cam, preset("sedan"), Pose(*X))
    F = frame_features(img)
    box = model_boxes(cam, SEDAN, X[None])[0]
    birth = Birth(X, 10.0, "sedan", {"sedan": 1.0}, 1.0, box)
    P = BirthParams(type_frames=1, shape_frames=2, shape_every=4, shape_first_every=first_every, max_types=1)
    model = TrackModel(cam, birth, P)
    assert model.type_frames == 1  # the birth's own scores: the type is decided
    added, fitted = [], []
    for k in range(1, 15):
        n = 0 if model.accumulator is None else len(model.accumulator.observations)
        model.observe(F, X, box, np.random.default_rng(k))
        if model.accumulator is not None and len(model.accumulator.observations) > n:
            added.append(k)
        fitted.append(model._fitted)
    first = fitted.index(True) + 1  # the frame of the first fit: its second frame
    assert added[:2] == [first_every, 2 * first_every] and first == 2 * first_every
    assert all(b - a == 4 for a, b in zip(added[1:], added[2:])), added
    with pytest.raises(ValueError, match="shape_first_every"):
        BirthParams(shape_first_every=0)


def test_foot_cut_reads_the_band_under_each_box():
    tracked = np.zeros((20, 20), bool)
    tracked[10:15, 5:9] = True
    boxes = np.array([[4, 2, 8, 10], [10, 2, 14, 10], [4, 2, 8, 5], [0, 0, 20, 20]])  # x2, y2 exclusive
    assert foot_cut(boxes, tracked, 3).tolist() == [True, False, False, False]
    assert foot_cut(np.zeros((0, 4)), tracked, 3).shape == (0,)


def _queue(births, cam, n, tracked_front=True):
    """A van behind a tracked sedan in one lane, both at 10 m/s (10 fps) away from the camera: the
    sedan's silhouette hides the van's foot.  Returns the first frame with a birth and the births."""
    for k in range(n):
        A, B = np.array([0.0 + k, -1.8, 0.0]), np.array([6.5 + k, -1.8, 0.0])
        img = background(cam, k)
        draw(img, cam, preset("van"), Pose(*B))
        draw(img, cam, preset("sedan"), Pose(*A))
        fg_a = silhouette_mask(cam, SEDAN, A)
        fg = fg_a | silhouette_mask(cam, VAN, B)
        tracked = fg_a if tracked_front else np.zeros_like(fg_a)
        out = births.step(k, frame_features(img), fg, tracked, model_boxes(cam, SEDAN, A[None]))
        if out:
            return k, out
    return None, []


def test_a_vehicle_coming_into_view_behind_a_tracked_one_waits_cut_frames():
    """Its blob's bottom is the sedan's outline (foot_cut): it is fitted once seen cut_frames frames
    (kcmk3d's 6), not after n_init (3) as a vehicle in the clear is; the speed is the van's."""
    cam = camera(640, 480)
    k6, out6 = _queue(ModelBirths(cam, 10.0, SmallBirthParams()), cam, 10)
    k3, out3 = _queue(ModelBirths(cam, 10.0, SmallBirthParams(cut_frames=3)), cam, 10)
    assert (k3, k6) == (2, 5), (k3, k6)
    for (b,) in (out3, out6):
        assert b.vehicle_type == "van" and b.speed_mps == pytest.approx(10.0, rel=0.15)
    assert BirthParams().cut_frames == BirthParams().n_init  # pf3d's births as before
    with pytest.raises(ValueError, match="cut_frames"):
        BirthParams(cut_frames=0)
