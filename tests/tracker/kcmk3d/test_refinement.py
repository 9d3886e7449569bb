"""Step 6's per-frame refinement of one track (kcmk3d/refinement.py): the retry of a refused fit, the
refined pose's noise (fixed or from the FES's curvature).
The refinement of a partly hidden track is tested through the method (test_method_keeping.py)."""
from __future__ import annotations

from types import SimpleNamespace

import cv2
import numpy as np
import pytest

from synth.vehicle import Pose, preset
from tracker.methods.kcmk3d.emna import PoseRefineParams
from tracker.methods.kcmk3d.fes import FESParams, fes_scores, frame_features, neutral_where
from tracker.methods.kcmk3d.geometry import project_models
from tracker.methods.kcmk3d.kalman3d import pose_R
from tracker.methods.kcmk3d.kernel_pose import ground_covariance, image_scale
from tracker.methods.kcmk3d.lifecycle import silhouette_mask
from tracker.methods.kcmk3d.refinement import (crowded, curvature_R, fes_information, grid_start, image_spread,
                                                 occluder_mask, refine_track_pose, static_edge_mask,
                                                 static_edges)

from _frames import background, camera, draw, frame  # tests/tracker/kcmk3d/_frames.py


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_refused_fit_is_searched_once_more_with_the_retry_spread(seed):
    # the filter's spread has collapsed to 0.1 m while its prediction ran 1 m ahead: the local search
    # on the road's circle (refine.spread=ground) finds no edges and is refused; refine.retry_sigma_m
    # searches once more, wide, and finds the car (the default spread, "image", finds it at once:
    # test_the_image_spread_finds_a_far_car_along_the_line_of_sight)
    sedan = preset("sedan")
    X = np.array([-1.0, -1.8, 0.15])
    cam, img = frame(sedan, Pose(*X))
    F, P = frame_features(img), sedan.as_array()
    P_pred = np.diag([0.01, 0.01, 0.0004, 1.0, 1.0, 0.1])
    start = X + [1.0, 0.0, 0.0]
    uv, _ = project_models(cam, P, start)

    def refined(retry_sigma_m):
        return refine_track_pose(cam, F, P, start, P_pred, uv[0], start, None,
                                 PoseRefineParams(retry_sigma_m=retry_sigma_m, spread="ground"), FESParams(),
                                 np.random.default_rng(seed))

    assert refined(0.0) is None  # the default: refused, no retry
    got = refined(1.0)
    assert got is not None
    x = got[0]
    assert np.hypot(*(x[:2] - X[:2])) < 0.1 and abs(x[2] - X[2]) < 0.03, x


def test_the_fes_information_is_the_curvature_of_the_fes_at_its_peak():
    # I = −∂²FES/∂θ² by central differences: at the true pose of a rendered car it is positive
    # definite (a maximum), and its diagonal matches a 1-D second difference taken by hand
    sedan = preset("sedan")
    X = np.array([-1.0, -1.8, 0.15])
    cam, img = frame(sedan, Pose(*X))
    F, P = frame_features(img), sedan.as_array()
    h = np.array([0.03, 0.03, 0.01])
    info = fes_information(F, cam, P, X, h)
    assert np.allclose(info, info.T) and np.all(np.linalg.eigvalsh(info) > 0), info
    f = fes_scores(F, cam, P, np.array([X - [0, 0, 0.01], X, X + [0, 0, 0.01]]))
    assert info[2, 2] == pytest.approx(-(f[0] - 2 * f[1] + f[2]) / 0.01 ** 2, rel=1e-9)


def test_the_curvature_noise_is_long_where_the_models_in_front_hide_the_vehicle():
    # refine.noise=curvature: a sedan alone is measured tightly; behind a van (its pixels neutral) the
    # direction the van hides is long, and more so the more of the sedan it hides
    sedan, van = preset("sedan"), preset("van")
    X = np.array([-1.0, -1.8, 0.15])
    cam, img = frame(sedan, Pose(*X))
    P, alone = sedan.as_array(), frame_features(img)
    rp = PoseRefineParams(noise="curvature")
    longest = [np.linalg.eigvalsh(curvature_R(alone, cam, P, X, rp)[:2, :2]).max()]
    for vy in (-4.2, -3.6):  # half, then most of the sedan behind the van
        X_van = np.array([-3.5, vy, 0.15])
        img = draw(draw(background(cam), cam, sedan, Pose(*X)), cam, van, Pose(*X_van), colour=(40, 150, 60))
        mask = occluder_mask(cam, van.as_array()[None], X_van[None], 2)
        R = curvature_R(neutral_where(frame_features(img), mask), cam, P, X, rp)
        longest.append(np.linalg.eigvalsh(R[:2, :2]).max())
    assert longest[0] < longest[1] < longest[2] and longest[2] > 4 * longest[0], longest
    # the temperature scales R (within the clip); the clip bounds σ, here the direction under the van
    R1 = curvature_R(alone, cam, P, X, PoseRefineParams(noise="curvature", curvature_temperature=5.0))
    R4 = curvature_R(alone, cam, P, X, PoseRefineParams(noise="curvature", curvature_temperature=20.0))
    np.testing.assert_allclose(R4, 4 * R1, rtol=1e-9)
    m_per_px, _ = image_scale(cam, P, X)
    assert np.sqrt(longest[2]) > 2 * m_per_px  # the direction under the van: over 2 px
    Rc = curvature_R(neutral_where(frame_features(img), mask), cam, P, X,
                     PoseRefineParams(noise="curvature", curvature_max_px=1.0))
    assert np.sqrt(np.linalg.eigvalsh(Rc[:2, :2]).max()) <= 1.0 * m_per_px * (1 + 1e-9)


def test_the_refined_pose_comes_with_its_noise():
    # refine_track_pose returns (pose, R): "fixed" — σ_px mapped to the ground and σ_ψ, times the
    # noise factor; "curvature" — curvature_R times the factor squared
    sedan = preset("sedan")
    X = np.array([-1.0, -1.8, 0.15])
    cam, img = frame(sedan, Pose(*X))
    F, P = frame_features(img), sedan.as_array()
    uv, _ = project_models(cam, P, X)
    P_pred = np.diag([0.04, 0.04, 0.003, 1.0, 1.0, 0.1])
    for noise in ("fixed", "curvature"):
        rp = PoseRefineParams(noise=noise)
        x1, R1 = refine_track_pose(cam, F, P, X, P_pred, uv[0], X, None, rp, FESParams(), np.random.default_rng(0))
        x3, R3 = refine_track_pose(cam, F, P, X, P_pred, uv[0], X, None, rp, FESParams(), np.random.default_rng(0),
                                   noise_factor=3.0)
        np.testing.assert_array_equal(x1, x3)
        np.testing.assert_allclose(R3, 9 * R1, rtol=1e-9)
        assert np.hypot(*(x1[:2] - X[:2])) < 0.1
    x, R = refine_track_pose(cam, F, P, X, P_pred, uv[0], X, None, PoseRefineParams(), FESParams(),
                             np.random.default_rng(0))
    np.testing.assert_allclose(R, pose_R(ground_covariance(cam, P, x, 0.5), 0.05), rtol=1e-12)


def test_curvature_parameters_are_validated():
    with pytest.raises(ValueError, match="noise"):
        PoseRefineParams(noise="hessian")
    with pytest.raises(ValueError, match="curvature_temperature"):
        PoseRefineParams(curvature_temperature=0)
    with pytest.raises(ValueError, match="curvature_min_px"):
        PoseRefineParams(curvature_min_px=5.0, curvature_max_px=1.0)


def test_the_grid_start_takes_the_refinement_to_a_car_along_its_axis():
    # the prediction 0.8 m behind the car along its axis, the filter's spread collapsed (0.1 m): the
    # EMNA alone on the road's circle (refine.spread=ground) finds too few edges there and is refused
    # (on rendered frames, where the FES is flatter, it stops part way); refine.grid_m moves the start
    # to the best of a grid of ground positions first
    sedan = preset("sedan")
    X = np.array([-1.0, -1.8, 0.15])
    cam, img = frame(sedan, Pose(*X))
    F, P = frame_features(img), sedan.as_array()
    P_pred = np.diag([0.01, 0.01, 0.0004, 1.0, 1.0, 0.1])
    start = X - 0.8 * np.array([np.cos(X[2]), np.sin(X[2]), 0.0])
    uv, _ = project_models(cam, P, start)

    def error_m(grid_m, seed):
        got = refine_track_pose(cam, F, P, start, P_pred, uv[0], start, None,
                                PoseRefineParams(grid_m=grid_m, spread="ground"),
                                FESParams(), np.random.default_rng(seed))
        return np.inf if got is None else float(np.hypot(*(got[0][:2] - X[:2])))

    without = [error_m(0.0, s) for s in range(3)]
    with_grid = [error_m(1.5, s) for s in range(3)]
    assert min(without) > 0.3, without
    assert max(with_grid) < 0.05, with_grid


def test_the_grid_start_is_the_best_of_the_start_and_its_grid():
    sedan = preset("sedan")
    X = np.array([-1.0, -1.8, 0.15])
    cam, img = frame(sedan, Pose(*X))
    F, P = frame_features(img), sedan.as_array()
    near = X + [0.5, -0.5, 0.0]
    got = grid_start(F, cam, P, near, 1.0, 5)  # the grid holds X exactly (0.5 m steps)
    np.testing.assert_allclose(got, X, atol=1e-12)
    assert got[2] == near[2]
    far = X + [1.0, 0.0, 0.0]  # the truth off the grid: the grid point (or the start) of the highest FES
    g = grid_start(F, cam, P, far, 0.5, 3)
    cand = np.array([far + [dx, dy, 0.0] for dx in (-0.5, 0.0, 0.5) for dy in (-0.5, 0.0, 0.5)])
    scores = fes_scores(F, cam, np.repeat(P[None], len(cand), axis=0), cand)
    np.testing.assert_allclose(g, cand[int(np.argmax(scores))], atol=1e-12)
    assert not np.allclose(g, far)  # nearer the car than the start
    with pytest.raises(ValueError, match="grid_n"):
        PoseRefineParams(grid_n=1)
    with pytest.raises(ValueError, match="grid_m"):
        PoseRefineParams(grid_m=-1.0)


@pytest.mark.parametrize("x_m, y_m, off_m", [(25.0, 1.8, -1.5), (25.0, 1.8, 1.5), (35.0, -1.8, 1.5), (15.0, 1.8, -1.5)])
def test_the_image_spread_finds_a_far_car_along_the_line_of_sight(x_m, y_m, off_m):
    # the prediction 1.5 m off along the line of sight of a 30–60 px sedan, the filter's spread
    # collapsed (0.1 m): a circle of 3 px × metres per pixel on the road is under a pixel along the
    # line of sight, and the EMNA stops 0.5–1.1 m off (or finds nothing); refine.spread=image
    # spreads 3 px at the vertices, which is metres along the line of sight, and finds the car
    sedan = preset("sedan")
    X = np.array([x_m, y_m, 0.0])
    cam, img = frame(sedan, Pose(*X))
    F, P = frame_features(img), sedan.as_array()
    P_pred = np.diag([0.01, 0.01, 0.0004, 1.0, 1.0, 0.1])
    ray = (X[:2] - cam.center_world[:2]) / np.linalg.norm(X[:2] - cam.center_world[:2])
    start = X + off_m * np.array([ray[0], ray[1], 0.0])
    uv, _ = project_models(cam, P, start)

    def error_m(spread, seed):
        got = refine_track_pose(cam, F, P, start, P_pred, uv[0], start, None, PoseRefineParams(spread=spread),
                                FESParams(), np.random.default_rng(seed))
        return np.inf if got is None else float(np.hypot(*(got[0][:2] - X[:2])))

    assert min(error_m("ground", s) for s in range(3)) > 0.4
    assert max(error_m("image", s) for s in range(3)) < 0.15
    # the spread: long along the line of sight, bounded
    C = (lambda L: L @ L.T)(image_spread(cam, P, start, P_pred, PoseRefineParams(spread="image")))
    lam, U = np.linalg.eigh(C)
    assert abs(float(U[:, 1] @ ray)) > 0.95 and np.sqrt(lam[1]) > 3 * np.sqrt(lam[0])
    assert np.sqrt(lam[1]) <= PoseRefineParams().max_spread_m + 1e-9


def test_the_spread_parameters_are_validated():
    with pytest.raises(ValueError, match="spread"):
        PoseRefineParams(spread="road")
    with pytest.raises(ValueError, match="max_spread_m"):
        PoseRefineParams(max_spread_m=0.05)


def test_a_model_is_crowded_when_another_box_lies_within_its_own_size():
    boxes = np.array([[100.0, 100.0, 140.0, 120.0],  # 40 × 20: crowded within x 60–180, y 80–140
                      [170.0, 100.0, 205.0, 120.0],  # 30 px to its right: within one width either way
                      [300.0, 300.0, 320.0, 310.0]])
    assert crowded(boxes, 0) and crowded(boxes, 1)
    assert not crowded(boxes, 2)
    assert not crowded(boxes[[0, 2]], 0)  # the neighbour gone
    far = boxes.copy()
    far[1] += [50.0, 0.0, 50.0, 0.0]  # 80 px to its right: beyond one width either way
    assert not crowded(far, 0)
    assert not crowded(boxes[:1], 0)  # alone


def _parked_car_scene(X, d):
    """A flat road with a parked car (red, in the background model) at X + d and the tracked car (blue)
    at X in front of it: the frame, and the background image without the tracked car."""
    cam = camera()
    road = np.full((cam.height, cam.width, 3), 105, np.uint8)
    bg = draw(road, cam, preset("sedan"), Pose(*(X + d)), colour=(150, 60, 60))
    return cam, draw(bg.copy(), cam, preset("sedan"), Pose(*X)), bg


def test_the_static_edge_mask_is_the_backgrounds_edges_at_full_resolution():
    cam = camera()
    bg = np.full((cam.height, cam.width, 3), 105, np.uint8)
    bg[200:, 300:304] = 230  # a lane mark, 4 px wide
    small = cv2.resize(bg, (320, 240), interpolation=cv2.INTER_AREA)  # the detector's working scale
    for image, r in ((bg, 1), (small, 1), (bg, 0), (bg, 3)):
        S = static_edge_mask(image, (cam.width, cam.height), PoseRefineParams(static_edge_px=r))
        assert S.shape == (cam.height, cam.width)
        assert S[300, 299] and S[300, 304]  # the mark's two edges
        assert not S[100].any() and not S[300, :290].any() and not S[300, 315:].any()  # flat road: no edge
        assert S[300, 290:315].sum() <= 2 * (3 + 2 * r) + 2 * int(image is small)  # each edge 3 px wide + 2r


def test_the_static_edges_are_the_backgrounds_edges_the_frame_shows():
    # a vehicle (foreground) over a lane mark hides it: the mark's edges under it are not static; with
    # static_inside_px the foreground's rim stays static (the vehicle's side of an occluder's outline)
    cam = camera()
    bg = np.full((cam.height, cam.width, 3), 105, np.uint8)
    bg[200:, 300:304] = 230
    det = SimpleNamespace(camera=cam, background_image=lambda: bg)
    fg = np.zeros((cam.height, cam.width), bool)
    fg[250:330, 280:330] = True  # a vehicle over the mark
    on = PoseRefineParams(static_edges=True)
    S = static_edges(det, on, fg)
    assert S[220, 299] and S[350, 299] and not S[260:320, 280:330].any()
    rim = static_edges(det, PoseRefineParams(static_edges=True, static_inside_px=3), fg)
    assert rim[251, 299] and rim[252, 299] and not rim[254:326, 283:327].any()
    assert static_edges(det, PoseRefineParams(), fg) is None  # off
    assert static_edges(SimpleNamespace(camera=cam, background_image=lambda: None), on, fg) is None  # no frame yet


def test_with_the_static_edges_the_refinement_never_settles_on_a_parked_car_of_the_background():
    # the tracked car (the foreground) drives past a parked one (in the background model); the prediction
    # starts 0.7 of the way to the parked car: on the plain FES the refinement settles on the parked car
    # in 5 of these 24 fits; with refine.static_edges the parked car's edges are neutral, and a pose that
    # shows too few rectangles outside them is refused: it finds the tracked car or nothing (measured:
    # 0 of 24 on the parked car, 15 within 0.3 m of the tracked car)
    P_pred = np.diag([0.09, 0.09, 0.0004, 1.0, 1.0, 0.1])
    P = preset("sedan").as_array()
    off = {"plain": [], "static": []}
    near = {"plain": [], "static": []}
    for X in (np.array([-1.0, -1.8, 0.0]), np.array([8.0, -1.8, 0.0])):
        for d in ([1.5, 0, 0], [-1.5, 0, 0], [0, 1.2, 0], [0, -1.2, 0]):
            cam, img, bg = _parked_car_scene(X, np.array(d, float))
            F = frame_features(img)
            # the tracked car is the foreground: the parked car's edges it covers are not seen
            det = SimpleNamespace(camera=cam, background_image=lambda: bg)
            S = static_edges(det, PoseRefineParams(static_edges=True), silhouette_mask(cam, P, X))
            for frac, tally in ((0.7, off), (0.5, near)):
                start = X + frac * np.array(d, float)
                uv, _ = project_models(cam, P, start)
                for name, static in (("plain", None), ("static", S)):
                    for seed in range(3):
                        got = refine_track_pose(cam, F, P, start, P_pred, uv[0], start, None,
                                                PoseRefineParams(spread="ground"), FESParams(),
                                                np.random.default_rng(seed), static=static)
                        tally[name].append(np.inf if got is None else float(np.hypot(*(got[0][:2] - X[:2]))))
    wrong = {k: sum(np.isfinite(e) and e > 1.0 for e in v) for k, v in off.items()}
    assert wrong["plain"] >= 3 and wrong["static"] == 0, (wrong, off)
    assert sum(e < 0.3 for e in off["static"]) >= 12, off["static"]
    assert max(near["static"]) < 0.25, near["static"]  # half-way: the tracked car, every time


def test_a_coasting_tracks_spread_is_not_wide_across_the_line_of_sight():
    # refine.spread=image adds the filter's predicted covariance, its axes at most max_sigma_m: a track that
    # coasted (P⁻ metres wide) searches long along the line of sight only where the image cannot fix it
    sedan = preset("sedan")
    X = np.array([5.0, -1.8, 0.0])
    cam, _ = frame(sedan, Pose(*X))
    P, rp = sedan.as_array(), PoseRefineParams(spread="image")
    lam = np.linalg.eigvalsh((lambda L: L @ L.T)(image_spread(cam, P, X, np.diag([9.0, 9.0, 0.1, 1.0, 1.0, 0.1]), rp)))
    G = np.linalg.eigvalsh(ground_covariance(cam, P, X, rp.sigma_px))
    assert np.sqrt(lam[0]) <= np.sqrt(G[0] + rp.max_sigma_m ** 2) + 1e-9 < rp.max_spread_m, (lam, G)


def test_the_static_edge_parameters_are_validated():
    with pytest.raises(ValueError, match="static_edges"):
        PoseRefineParams(static_edges="yes")
    with pytest.raises(ValueError, match="static_threshold"):
        PoseRefineParams(static_threshold=0.0)
    with pytest.raises(ValueError, match="static_edge_px"):
        PoseRefineParams(static_edge_px=-1)
    with pytest.raises(ValueError, match="static_inside_px"):
        PoseRefineParams(static_inside_px=1.5)
    with pytest.raises(ValueError, match="static_min_fraction"):
        PoseRefineParams(static_min_fraction=1.2)
