"""The FES: maximal at the true pose and shape on a rendered frame, falling off with error."""
from __future__ import annotations

import numpy as np
import pytest

from synth.vehicle import Pose, preset, sample_shape, vertices_world_batch
from tracker.methods.kcmk3d.fes import FESParams, edge_support, fes_scores, frame_features, neutral_where, \
    visible_rectangles
from tracker.methods.kcmk3d.lifecycle import BirthParams

from _frames import background, camera, draw, frame  # tests/tracker/kcmk3d/_frames.py (on sys.path)

TRUE_POSE = np.array([-1.0, -1.8, 0.15])


@pytest.fixture(scope="module")
def scene():
    shape = sample_shape("suv", np.random.default_rng(4))
    cam, img = frame(shape, Pose(*TRUE_POSE))
    return cam, img, shape.as_array()


@pytest.fixture(params=["numpy", "numba"])
def backend_features(scene, request):
    """The scene's FES channels by each backend (numba skipped where it is not installed)."""
    if request.param == "numba":
        pytest.importorskip("numba")
    return frame_features(scene[1], FESParams(backend=request.param))


def test_fes_is_highest_at_the_truth_and_falls_off_with_pose_error(scene, backend_features):
    cam, _, P = scene
    F = backend_features
    truth = fes_scores(F, cam, P, TRUE_POSE)[0]
    margin = 0.3 * abs(truth)
    for axis, near, far in ((0, (0.04, 0.08, 0.16), (0.4, 0.8, 1.6)), (1, (0.04, 0.08, 0.16), (0.4, 0.8, 1.6)),
                            (2, (0.01, 0.02, 0.04), (0.1, 0.2, 0.4))):
        for sign in (-1, 1):
            steps = np.array(near + far)
            poses = np.repeat(TRUE_POSE[None], len(steps), axis=0)
            poses[:, axis] += sign * steps
            s = fes_scores(F, cam, P, poses)
            # near the truth the score falls with the error (the basin is a few σ wide) ...
            assert s[0] < truth and np.all(np.diff(s[:3]) < 0), (axis, sign, truth, s)
            # ... and every larger error scores well below the truth
            assert np.all(s[3:] < truth - margin), (axis, sign, truth, s)


def test_fes_is_highest_at_the_true_shape(scene):
    cam, img, P = scene
    F = frame_features(img)
    truth = fes_scores(F, cam, P, TRUE_POSE)[0]
    rng = np.random.default_rng(0)
    # scaled, and each parameter perturbed alone by 10 %
    scaled = np.stack([P * s for s in (0.85, 0.93, 1.07, 1.15)])
    assert np.all(fes_scores(F, cam, scaled, TRUE_POSE) < truth)
    one_off = np.repeat(P[None], 12, axis=0) * (1 + 0.1 * np.eye(12) * rng.choice([-1, 1], 12))
    s = fes_scores(F, cam, one_off, TRUE_POSE)
    assert np.count_nonzero(s < truth) >= 10, s
    # another type's preset fits worse
    others = np.stack([preset(t).as_array() for t in ("sedan", "van", "bus")])
    assert np.all(fes_scores(F, cam, others, TRUE_POSE) < truth)


def test_numba_and_numpy_scores_agree(scene):
    pytest.importorskip("numba")
    cam, img, P = scene
    rng = np.random.default_rng(1)
    poses = TRUE_POSE + rng.normal(0, [0.8, 0.8, 0.3], (200, 3))
    shapes = P * rng.normal(1, 0.05, (200, 12))
    a = fes_scores(frame_features(img, FESParams(backend="numpy")), cam, shapes, poses)
    b = fes_scores(frame_features(img, FESParams(backend="numba")), cam, shapes, poses)
    np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-3)


def test_a_blank_frame_scores_every_rectangle_as_a_loss(scene):
    cam, img, P = scene
    F = frame_features(np.full_like(img, 100))
    s = fes_scores(F, cam, P, TRUE_POSE)[0]
    # every rectangle adds log(g_floor / g_ref) < 0
    assert s < 0


def test_bad_parameters_and_frames_are_named():
    with pytest.raises(ValueError, match="sigma_px"):
        FESParams(sigma_px=0)
    with pytest.raises(ValueError, match="backend"):
        FESParams(backend="gpu")
    with pytest.raises(ValueError, match="outline_min_support"):
        FESParams(outline_min_support=float("nan"))
    with pytest.raises(ValueError, match="frame"):
        frame_features(np.zeros((4, 4, 2), np.uint8))


def test_the_count_is_the_rectangles_scored(scene):
    cam, img, P = scene
    for backend in ("numpy", "numba"):
        if backend == "numba":
            pytest.importorskip("numba")
        F = frame_features(img, FESParams(backend=backend))
        s, n = fes_scores(F, cam, P, np.stack([TRUE_POSE, TRUE_POSE + [0.0, -60.0, 0.0]]), with_count=True)
        # a vehicle 60 m to the side is out of the image: nothing scored
        assert n[0] > 50 and n[1] == 0 and s[1] == 0


def test_a_crop_around_the_vehicle_scores_as_the_whole_frame(scene):
    cam, img, P = scene
    for backend in ("numpy", "numba"):
        if backend == "numba":
            pytest.importorskip("numba")
        F = frame_features(img, FESParams(backend=backend))
        uv, _ = cam.project(vertices_world_batch(P[None], TRUE_POSE[None])[0])
        small = F.crop((*uv.min(axis=0), *uv.max(axis=0)), margin_px=30)
        assert small.channels.size < F.channels.size / 10
        poses = TRUE_POSE + np.random.default_rng(2).normal(0, [0.2, 0.2, 0.05], (50, 3))
        np.testing.assert_allclose(fes_scores(small, cam, P, poses), fes_scores(F, cam, P, poses), rtol=1e-9)


@pytest.mark.parametrize("tau, K", [(4.0, 8), (4.1, 8), (0.0, 3), (4.0, 1)])
def test_the_compiled_channels_are_the_numpy_ones_bit_for_bit(scene, tau, K):
    # one compiled pass and one blur of all K channels together against the numpy steps and a
    # blur per channel: the same float32 channels, to the bit (colour and grey frames)
    pytest.importorskip("numba")
    cam, img, P = scene
    for frame_in in (img, img[..., 1], np.ascontiguousarray(img[::-1, ::2])):
        a = frame_features(frame_in, FESParams(backend="numpy", grad_threshold=tau, n_orientations=K)).channels
        b = frame_features(frame_in, FESParams(backend="numba", grad_threshold=tau, n_orientations=K)).channels
        assert a.dtype == b.dtype == np.float32 and a.shape == b.shape
        assert np.array_equal(a, b)


def _mean_support(feats, cam, shape, pose):
    s, n = fes_scores(feats, cam, shape, pose, with_count=True)
    return float(s[0] / n[0])


def test_a_black_cars_outline_is_supported_where_its_inner_edges_are_not():
    # a black car shows its outline against the road and little of its inner edges
    shape = preset("suv")
    cam = camera()
    img = draw(background(cam), cam, shape, Pose(*TRUE_POSE), colour=(10, 10, 10))
    feats = frame_features(img)
    P = shape.as_array()
    every = _mean_support(feats, cam, P, TRUE_POSE)
    both = edge_support(feats, cam, P, TRUE_POSE)
    assert both > every + 0.3, (both, every)
    assert both > BirthParams().min_support  # a birth's bar
    aside = TRUE_POSE + [0.0, 8.0, 0.0]  # the same model on bare road
    assert edge_support(feats, cam, P, aside) < BirthParams().min_support - 0.5  # well under the bar


def test_edge_support_is_at_least_the_support_of_every_edge(scene):
    cam, img, shape = scene
    feats = frame_features(img)
    for pose in (TRUE_POSE, TRUE_POSE + [0.5, 0.3, 0.1], TRUE_POSE + [0.0, 8.0, 0.0]):
        assert edge_support(feats, cam, shape, pose) >= _mean_support(feats, cam, shape, pose) - 1e-12


def test_neutral_pixels_add_neither_support_nor_cost(scene, backend_features):
    cam, _, P = scene
    F = backend_features
    before = F.channels.copy()
    uv, _ = cam.project(vertices_world_batch(P[None], TRUE_POSE[None])[0])
    x1, y1 = np.floor(uv.min(axis=0)).astype(int) - 6
    x2, y2 = np.ceil(uv.max(axis=0)).astype(int) + 6
    mask = np.zeros((cam.height, cam.width), bool)
    mask[y1:y2, x1:x2] = True
    Fn = neutral_where(F, mask)
    assert np.array_equal(F.channels, before)  # a copy: the frame's features are unchanged
    s, n = fes_scores(Fn, cam, P, TRUE_POSE, with_count=True)
    assert n[0] > 50 and abs(s[0]) < 1e-4  # every rectangle under the mask adds log 1
    far = TRUE_POSE + [0.0, 8.0, 0.0]  # a model away from the mask scores as before
    np.testing.assert_allclose(fes_scores(Fn, cam, P, far), fes_scores(F, cam, P, far), rtol=1e-12)
    # a crop: the frame's mask is cut at the crop's origin
    small = F.crop((x1 - 40, y1 - 40, x2 + 40, y2 + 40))
    np.testing.assert_allclose(fes_scores(neutral_where(small, mask), cam, P, TRUE_POSE), s, atol=1e-9)
    with pytest.raises(ValueError, match="mask"):
        neutral_where(F, mask[:-1])


def test_visible_rectangles_are_the_rectangles_outside_the_mask(scene):
    cam, img, P = scene
    F = frame_features(img)
    none = np.zeros((cam.height, cam.width), bool)
    _, n = fes_scores(F, cam, P, TRUE_POSE, with_count=True)
    assert visible_rectangles(cam, P, TRUE_POSE, none) == pytest.approx(n[0])  # nothing hidden: every one
    assert visible_rectangles(cam, P, TRUE_POSE, ~none) == 0  # all hidden
    uv, _ = cam.project(vertices_world_batch(P[None], TRUE_POSE[None])[0])
    left = none.copy()
    left[:, : int(np.median(uv[:, 0]))] = True  # the left half of the image
    assert 0.2 * n[0] < visible_rectangles(cam, P, TRUE_POSE, left) < 0.8 * n[0]
    assert visible_rectangles(cam, P, TRUE_POSE + [0.0, -60.0, 0.0], none) == 0  # out of the image
