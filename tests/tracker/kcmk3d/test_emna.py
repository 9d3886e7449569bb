"""EMNA_global: pose refinement, shape over a track's frames, type by presets."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from synth.vehicle import Pose, VehicleShape, preset, sample_shape, vertices_world_batch
from tracker.methods.kcmk3d.emna import PAPER_SETTINGS, EMNASettings, PoseRefineParams, ShapeAccumulator, \
    emna_global, fit_pose, fit_type, refine_pose, valid_shapes
from tracker.methods.kcmk3d.fes import frame_features, neutral_where
from tracker.methods.kcmk3d.lifecycle import silhouette_mask

from _frames import background, camera, draw, sequence  # tests/tracker/kcmk3d/_frames.py


def eq6(P, X, P_true, X_true) -> float:
    """Lee 2013 eq. 6: Σ over the 16 vertices of ‖x_i − g_i‖ (metres)."""
    a = vertices_world_batch(np.atleast_2d(P), np.atleast_2d(X))
    b = vertices_world_batch(np.atleast_2d(P_true), np.atleast_2d(X_true))
    return float(np.linalg.norm(a - b, axis=-1).sum())


@pytest.fixture(scope="module")
def sedan_track():
    shape = sample_shape("sedan", np.random.default_rng(5))
    cam, imgs, poses = sequence(shape)
    return cam, shape.as_array(), [frame_features(i) for i in imgs], poses


def test_emna_global_finds_the_maximum_of_a_known_function_and_stops_early():
    c = np.array([1.0, -2.0, 0.5])
    fit = emna_global(lambda X: 10.0 - ((X - c) ** 2).sum(axis=1), np.zeros(3), np.ones(3),
                      EMNASettings(n_drawn=200, n_kept=20, max_generations=30, rel_tol=1e-3),
                      np.random.default_rng(0))
    np.testing.assert_allclose(fit.x, c, atol=0.05)
    assert fit.generations < 30


def test_pose_refinement_from_half_a_metre_and_ten_degrees_off(sedan_track):
    cam, P, F, poses = sedan_track
    rng = np.random.default_rng(0)
    errors = []
    for Fk, X in zip(F[2:], poses[2:]):
        start = X + np.array([0.35, -0.35, np.radians(10)])
        fit = fit_pose(Fk, cam, P, start, EMNASettings(), rng)
        errors.append(eq6(P, fit.x, P, X))
        assert eq6(P, fit.x, P, X) < eq6(P, start, P, X) / 4
    # stated tolerance: eq. 6 ≤ 1 m in every frame (a vertex off by ≤ 6 cm on average)
    assert max(errors) < 1.0, errors


def test_the_shape_is_recovered_over_the_frames_of_a_track(sedan_track):
    cam, P_true, F, poses = sedan_track
    rng = np.random.default_rng(0)
    P0 = preset("sedan").as_array()
    starts = [fit_pose(Fk, cam, P0, X + [0.3, -0.3, 0.1], EMNASettings(), rng).x for Fk, X in zip(F, poses)]
    acc = ShapeAccumulator(cam, P0, EMNASettings(n_drawn=300, n_kept=30))
    for Fk, X in zip(F, starts):
        acc.add(Fk, X)
    P, fitted, _ = acc.estimate(rng)
    VehicleShape.from_array(P)  # a valid shape
    err_preset = np.median([eq6(P0, x, P_true, X) for x, X in zip(starts, poses)])
    err_fit = np.median([eq6(P, x, P_true, X) for x, X in zip(fitted, poses)])
    # stated tolerances: every parameter within 0.2 m of the truth (the preset is 0.4 m
    # off in one), and the track's eq. 6 error at least a third smaller than the preset's
    assert np.abs(P - P_true).max() < 0.2, np.round(P - P_true, 2)
    assert np.abs(P0 - P_true).max() > 0.3
    assert err_fit < 0.67 * err_preset, (err_fit, err_preset)


def test_the_type_is_the_preset_that_fits_best(sedan_track):
    cam, _, F, poses = sedan_track
    obs = [(Fk, X + [0.3, -0.3, 0.1]) for Fk, X in zip(F[2:5], poses[2:5])]
    best, scores, _ = fit_type(obs, cam, EMNASettings(), np.random.default_rng(0))
    assert best == "sedan", scores


def test_valid_shapes_agrees_with_the_model():
    rng = np.random.default_rng(2)
    P = preset("suv").as_array() * rng.normal(1, 0.25, (400, 12))
    ok = valid_shapes(P)
    for p, flag in zip(P, ok):
        try:
            VehicleShape.from_array(p)
            assert flag
        except ValueError:
            assert not flag
    assert ok.any() and not ok.all()


def test_settings_are_validated_and_the_paper_setting_is_there():
    assert (PAPER_SETTINGS.n_drawn, PAPER_SETTINGS.n_kept) == (2000, 100)
    with pytest.raises(ValueError, match="n_kept"):
        EMNASettings(n_drawn=10, n_kept=20)
    with pytest.raises(ValueError, match="rel_tol"):
        EMNASettings(rel_tol=0)


def test_the_per_frame_refinement_pulls_a_pose_a_few_pixels_off_back(sedan_track):
    """refine_pose (kcmk3d step 6): the small local EMNA of the tracker, from 0.3 m and 3° off."""
    cam, P, F, poses = sedan_track
    rng = np.random.default_rng(1)
    rp = PoseRefineParams()
    for Fk, X in zip(F, poses):
        start = X + np.array([0.3, -0.2, np.radians(3)])
        x, support = refine_pose(Fk, cam, P, start, 0.4, 0.08, rp, rng)
        assert eq6(P, x, P, X) < eq6(P, start, P, X) / 3
        assert support > rp.min_support  # a painted vehicle's edges support the fit


def test_a_partly_hidden_vehicle_is_refined_on_what_the_vehicle_in_front_leaves():
    """refine.occluded=mask: a van in front hides half of a sedan.  On the raw frame the van's edges
    pull the sedan's refinement metres away; with the van's silhouette neutral the sedan is found."""
    cam = camera()
    sedan, van = preset("sedan"), preset("van")
    X_sedan, X_van = np.array([-1.0, -1.8, 0.15]), np.array([-3.5, -4.2, 0.15])
    img = draw(draw(background(cam), cam, sedan, Pose(*X_sedan)), cam, van, Pose(*X_van), colour=(40, 150, 60))
    F = frame_features(img)
    P = sedan.as_array()
    hidden = silhouette_mask(cam, P, X_sedan) & silhouette_mask(cam, van.as_array(), X_van)
    assert 0.4 < hidden.sum() / silhouette_mask(cam, P, X_sedan).sum() < 0.6
    mask = cv2.dilate(silhouette_mask(cam, van.as_array(), X_van).astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    rp = PoseRefineParams()
    raw, masked = [], []
    for k, off in enumerate(([0.4, -0.3, 0.05], [-0.4, 0.3, -0.05], [0.3, 0.3, 0.0])):
        start = X_sedan + np.array(off)
        x, _ = refine_pose(F, cam, P, start, 0.4, 0.08, rp, np.random.default_rng(k))
        raw.append(eq6(P, x, P, X_sedan))
        x, support = refine_pose(neutral_where(F, mask), cam, P, start, 0.4, 0.08, rp, np.random.default_rng(k))
        masked.append(eq6(P, x, P, X_sedan))
        assert masked[-1] < eq6(P, start, P, X_sedan) / 5, (masked, raw)
        assert support > rp.min_support
    assert min(raw) > 2 * max(masked), (raw, masked)  # without the mask the van decides


def test_refinement_parameters_are_validated():
    assert PoseRefineParams().settings.n_drawn == PoseRefineParams().n_drawn
    with pytest.raises(ValueError, match="std_px"):
        PoseRefineParams(std_px=0)
    with pytest.raises(ValueError, match="min_sigma_m"):
        PoseRefineParams(min_sigma_m=2.0, max_sigma_m=1.0)
    with pytest.raises(ValueError, match="enabled"):
        PoseRefineParams(enabled="yes")
    with pytest.raises(ValueError, match="n_kept"):
        PoseRefineParams(n_drawn=4, n_kept=8)
    with pytest.raises(ValueError, match="occluded"):
        PoseRefineParams(occluded="ignore")
    with pytest.raises(ValueError, match="occluder_margin_px"):
        PoseRefineParams(occluder_margin_px=-1)
    with pytest.raises(ValueError, match="max_hidden_fraction"):
        PoseRefineParams(max_hidden_fraction=1.5)
    with pytest.raises(ValueError, match="retry_sigma_m"):
        PoseRefineParams(retry_sigma_m=-0.1)
