"""kcmk3d's track keeping: the model refresh (step 7) restarts only a vehicle in the normal state;
the deaths step (step 9): support by foreground cover, and a stopped vehicle held while its
kernels match and its model explains edges (docs/kcmk3d-tracking.md, "Births and track keeping")."""
from __future__ import annotations

import numpy as np
import pytest

from synth.vehicle import Pose, preset
from tracker.methods import create_method
from tracker.methods.kcmk3d.fes import frame_features
from tracker.methods.kcmk3d.kalman3d import make_pose_filter
from tracker.methods.kcmk3d.kernels import hsv_bin_image
from tracker.methods.kcmk3d.lifecycle import silhouette_mask
from tracker.methods.kcmk3d.occlusion import NORMAL, PARTIAL, TOTAL, hidden_fractions
from tracker.methods.kcmk3d.vehicles import Vehicle

from _frames import background, camera, draw  # tests/tracker/kcmk3d/_frames.py

SEDAN = preset("sedan").as_array()
POSE = np.array([2.0, -1.8, 0.0])


def _method_with_one_track(speed_mps: float, unsupported: int, params: dict | None = None):
    cam = camera(320, 240)
    m = create_method("kcmk3d", cam, 10.0, params)
    v = Vehicle(id=1, kf=make_pose_filter(POSE, np.diag([0.1, 0.1, 0.01]), 0.1,
                                          velocity_mps=np.array([speed_mps, 0.0])),
                shape=SEDAN.copy(), vtype="sedan")
    v.state, v.avg_simi, v.unsupported = NORMAL, 0.9, unsupported
    m.vehicles = [v]
    return cam, m


def test_a_model_inside_foreground_is_supported():
    # a vehicle behind another lies inside their merged blob: its model box is foreground
    cam, m = _method_with_one_track(10.0, unsupported=1000)
    fg = silhouette_mask(cam, SEDAN, POSE + [-1.0, 0, 0]) | silhouette_mask(cam, SEDAN, POSE)
    m._deaths(fg, frame_features(background(cam)))
    assert len(m.vehicles) == 1 and m.vehicles[0].unsupported == 0


def test_a_stopped_vehicle_without_foreground_is_held():
    cam, m = _method_with_one_track(0.0, unsupported=1000)  # long past max_lost_s without a blob
    img = draw(background(cam), cam, preset("sedan"), Pose(*POSE))
    no_fg = np.zeros((cam.height, cam.width), bool)  # the background model took the stopped car in
    m._deaths(no_fg, frame_features(img))
    assert len(m.vehicles) == 1


def test_a_model_left_on_bare_road_is_not_held():
    # the kernels may match bare road (references taken there), but it shows no vehicle's edges
    cam, m = _method_with_one_track(0.0, unsupported=1000)
    m._deaths(np.zeros((cam.height, cam.width), bool), frame_features(background(cam)))
    assert m.vehicles == []


def test_a_fast_track_without_foreground_is_not_held():
    # a moving vehicle always shows foreground: a fast track without any has lost it
    cam, m = _method_with_one_track(10.0, unsupported=1000)
    img = draw(background(cam), cam, preset("sedan"), Pose(*POSE))
    m._deaths(np.zeros((cam.height, cam.width), bool), frame_features(img))
    assert m.vehicles == []


def _justified(speed_mps: float, fg_pose: np.ndarray | None):
    cam, m = _method_with_one_track(speed_mps, unsupported=0)
    m.vehicles[0].has_q[:] = True  # every kernel has its reference
    at = m._models_at_prediction()
    fg = silhouette_mask(cam, SEDAN, fg_pose) if fg_pose is not None else np.zeros((cam.height, cam.width), bool)
    simi = np.full(11, 0.95)  # the kernels still match (references polluted, or the occluder looks alike)
    return int(m._justify(at, [(None, simi)], fg, np.zeros((0, 4)))[0])


def test_a_moving_vehicle_without_foreground_under_its_model_is_totally_occluded():
    # hidden by something no model stands for (a parked truck, a sign): N_v is 0, the kernels may match
    assert _justified(10.0, None) == TOTAL
    assert _justified(10.0, POSE) == NORMAL  # its foreground under the model: eq. 5 alone


def test_a_stopped_vehicle_without_foreground_is_not_called_hidden():
    # the background model takes a stopped vehicle in: no foreground, yet in view
    assert _justified(0.0, None) == NORMAL


class _RefitOntoTheOccluder:
    """A type/shape fit (``TrackModel.observe``) that re-places the vehicle 3.5 m sideways — what the fit
    of a car half hidden by an untracked bus did (docs/kcmk3d-tracking.md, "The refresh restarts no
    partly hidden vehicle")."""
    shape = SEDAN
    vehicle_type = "sedan"

    def observe(self, features, pose, box_px, rng, foreground=None):
        return np.asarray(pose, float) + [0.0, 3.5, 0.2]


@pytest.mark.parametrize("state, restarted", [(NORMAL, True), (PARTIAL, False)])
def test_the_refresh_restarts_only_a_vehicle_in_the_normal_state(state, restarted):
    cam, m = _method_with_one_track(10.0, unsupported=0)
    v = m.vehicles[0]
    v.model, v.state = _RefitOntoTheOccluder(), state
    n = m.params.kernels.n_cells
    v.q = np.full((11, n), 1.0 / n)  # as a birth sets them (the restart renews them)
    img = draw(background(cam), cam, preset("sedan"), Pose(*POSE))
    m._bins = hsv_bin_image(img, m.params.kernels.bins)  # as update() sets them for the frame
    m._refresh_models(m._models_at_prediction(), frame_features(img), np.zeros((cam.height, cam.width), bool))
    assert (abs(v.kf.x[1, 0] - POSE[1]) > 3.0) == restarted, v.kf.x[:3, 0]


@pytest.mark.parametrize("report", ["filter", "refined"])
def test_a_track_reports_the_pose_its_parameter_names(report):
    # refine.report: the filter's posterior, or this frame's pose refined on the FES where there is one
    cam = camera(320, 240)
    m = create_method("kcmk3d", cam, 10.0, {"refine.report": report})
    v = Vehicle(id=1, kf=make_pose_filter(POSE, np.diag([0.1, 0.1, 0.01]), 0.1), shape=SEDAN.copy(), vtype="sedan")
    v.refined = POSE + [0.3, -0.2, 0.05]
    m.vehicles = [v]
    (t,) = m._output()
    want = v.refined if report == "refined" else POSE
    assert np.allclose([t.pose.x, t.pose.y, t.pose.yaw], want), (t.pose, want)
    assert np.allclose(t.ground_xy_m, want[:2])
    v.refined = None  # no refined pose this frame: the filter's
    (t,) = m._output()
    assert np.allclose([t.pose.x, t.pose.y, t.pose.yaw], POSE)


@pytest.mark.parametrize("min_px, refined", [(0.0, True), (1e4, False)])
def test_the_large_report_reports_the_refined_pose_of_a_long_model(min_px, refined):
    # refine.report=large (the default): the refined pose where the model at the filter's pose is at least
    # report_min_px long in the image (the FES peaks on the truth there), the filter's elsewhere
    cam = camera(320, 240)
    m = create_method("kcmk3d", cam, 10.0, {"refine.report_min_px": min_px})
    assert m.params.refine.report == "large"
    v = Vehicle(id=1, kf=make_pose_filter(POSE, np.diag([0.1, 0.1, 0.01]), 0.1), shape=SEDAN.copy(), vtype="sedan")
    v.refined = POSE + [0.3, -0.2, 0.05]
    m.vehicles = [v]
    (t,) = m._output()
    want = v.refined if refined else POSE
    assert np.allclose([t.pose.x, t.pose.y, t.pose.yaw], want), (t.pose, want)


def test_the_report_parameter_is_checked():
    with pytest.raises(Exception, match="report"):
        create_method("kcmk3d", camera(320, 240), 10.0, {"refine.report": "smoothed"})


def _justify_all(m, cam, simi: float = 0.0, fg: np.ndarray | None = None):
    """Step 5 with every kernel's similarity ``simi`` (0: no kernel matched, eq. 5 says total) and the
    foreground ``fg`` (None: none); each vehicle's ``state`` set from it as step 6 does."""
    at = m._models_at_prediction()
    found = [(None, np.full(11, simi)) for _ in m.vehicles]
    fg = np.zeros((cam.height, cam.width), bool) if fg is None else fg
    states = m._justify(at, found, fg, np.zeros((0, 4)))
    for v, s in zip(m.vehicles, states):
        v.state = int(s)
    return at


def test_a_vehicle_only_the_image_border_cuts_is_reported_unoccluded():
    # eq. 5 reads kernels outside the image as unseen; the ground truth's occlusion is by something in front
    cam, m = _method_with_one_track(10.0, unsupported=0)
    v = m.vehicles[0]
    at = _justify_all(m, cam)
    assert not v.cut_only, at.boxes  # wholly inside the image
    v.reported = TOTAL
    assert m._output()[0].occlusion == "total"
    v.kf.x[0, 0] = -8.0  # near the camera: the left and bottom borders cut the model
    at = _justify_all(m, cam)
    b = at.boxes[0]
    assert b[0] < 2 or b[1] < 2 or b[2] > cam.width - 3 or b[3] > cam.height - 3, b
    assert v.cut_only
    assert m._output()[0].occlusion == "normal"


def test_a_cut_vehicle_that_another_model_hides_keeps_its_state():
    cam, m = _method_with_one_track(10.0, unsupported=0)
    v = m.vehicles[0]
    v.kf.x[0, 0] = -8.0  # cut by the border, as above
    front = Vehicle(id=2, kf=make_pose_filter(np.array([-13.0, -4.8, 0.0]), np.diag([0.1, 0.1, 0.01]), 0.1),
                    shape=preset("truck").as_array(), vtype="truck")  # between the camera and the car
    m.vehicles = [v, front]
    at = _justify_all(m, cam)
    assert at.n_v[0] > 0 and at.occluded[0].any(), (at.n_v, at.boxes.round(0).tolist())
    assert not v.cut_only
    v.reported = TOTAL
    assert [t.occlusion for t in m._output() if t.id == 1] == ["total"]


@pytest.mark.parametrize("x_m, weighed, reported, report", [
    (POSE[0], PARTIAL, "partial", "eq5"),  # kernels of 60-320 px²: eq. 5 on them
    (80.0, PARTIAL, "normal", "eq5"),  # every kernel under 20 px²: their similarity says nothing of occlusion
    (POSE[0], PARTIAL, "normal", "silhouette"),  # nothing in front of it: reported normal whatever avg.simi > α2
    (80.0, PARTIAL, "normal", "silhouette"),
])
def test_a_small_vehicles_low_similarity_weakens_its_measurement_but_is_not_reported_as_occlusion(x_m, weighed,
                                                                                                  reported, report):
    cam, m = _method_with_one_track(10.0, unsupported=0, params={"occlusion.report": report})
    v = m.vehicles[0]
    v.kf.x[0, 0] = x_m
    v.has_q[:] = True
    fg = silhouette_mask(cam, SEDAN, v.pose)  # in view: its foreground under the model
    at = _justify_all(m, cam, simi=0.5, fg=fg)  # α2 < avg.simi ≤ α1, nothing hides it
    assert at.n_v[0] == 0
    assert v.state == weighed and m._output()[0].occlusion == reported


@pytest.mark.parametrize("report, reported", [("silhouette", "partial"), ("eq5", "total")])
def test_a_vehicle_half_behind_a_van_is_reported_from_the_silhouettes(report, reported):
    # the van hides 6 of the car's visible vertices (eq. 5: N_v ≥ β2, total) and half its silhouette
    cam, m = _method_with_one_track(10.0, unsupported=0, params={"occlusion.report": report})
    car = m.vehicles[0]
    van = Vehicle(id=2, kf=make_pose_filter(np.array([-4.29, -4.91, 0.0]), np.diag([0.1, 0.1, 0.01]), 0.1,
                                            velocity_mps=np.array([10.0, 0.0])), shape=preset("van").as_array(),
                  vtype="van")
    m.vehicles = [car, van]
    car.has_q[:] = van.has_q[:] = True  # both have reference histograms
    fg = silhouette_mask(cam, SEDAN, car.pose) | silhouette_mask(cam, van.shape, van.pose)  # both in view
    at = _justify_all(m, cam, simi=0.9, fg=fg)
    assert at.n_v.tolist() == [6, 0]
    h = hidden_fractions(cam, [car.shape, van.shape], [car.pose, van.pose])
    assert 0.4 < h[0] < 0.6 and h[1] == 0, h
    assert [t.occlusion for t in m._output()] == [reported, "normal"]


@pytest.mark.parametrize("occluded, offset, refined_near, min_rects, max_hidden", [
    ("skip", [-0.4, 0.3, -0.05], None, 30, 0.5),  # a third hidden at the prediction: not refined
    ("mask", [-0.4, 0.3, -0.05], True, 30, 0.5),  # refined on what it shows beside the van
    ("mask", [-0.4, 0.3, -0.05], None, 30, 0.15),  # a third hidden: over a max_hidden_fraction of 0.15
    ("mask", [0.4, -0.3, 0.05], None, 30, 0.5),  # three quarters hidden at the prediction: over max_hidden_fraction
    ("mask", [-0.4, 0.3, -0.05], None, 200, 0.5),  # 111 rectangles in view: under min_visible_rects
])
def test_a_partly_hidden_vehicle_is_refined_only_with_the_occluders_masked(occluded, offset, refined_near, min_rects,
                                                                           max_hidden):
    # refine.occluded: a sedan partly behind a tracked van — not refined (skip), or refined on the FES with
    # the van's pixels neutral (mask), which lands it near its true pose (without the mask the van pulls it off)
    cam = camera()
    sedan, van = preset("sedan"), preset("van")
    X_sedan, X_van = np.array([-1.0, -1.8, 0.15]), np.array([-3.5, -4.2, 0.15])
    img = draw(draw(background(cam), cam, sedan, Pose(*X_sedan)), cam, van, Pose(*X_van), colour=(40, 150, 60))
    m = create_method("kcmk3d", cam, 10.0, {"refine.occluded": occluded, "refine.min_visible_rects": min_rects,
                                            "refine.max_hidden_fraction": max_hidden})
    start = X_sedan + np.array(offset)
    v = Vehicle(id=1, kf=make_pose_filter(start, np.diag([0.1, 0.1, 0.01]), 0.1), shape=sedan.as_array(),
                vtype="sedan")
    front = Vehicle(id=2, kf=make_pose_filter(X_van, np.diag([0.1, 0.1, 0.01]), 0.1), shape=van.as_array(),
                    vtype="van")
    v.state = front.state = PARTIAL
    m.vehicles = [v, front]
    at = m._models_at_prediction()
    assert at.n_v[0] > 0 and at.n_v[1] == 0, at.n_v  # the van hides the sedan, not the other way round
    got = m._refined_pose(0, v, at, frame_features(img), start)
    if refined_near is None:
        assert got is None
    else:
        assert got is not None
        refined = got[0]
        assert np.hypot(*(refined[:2] - X_sedan[:2])) < 0.15 and abs(refined[2] - X_sedan[2]) < 0.05, refined
        assert m._refined_pose(1, front, at, frame_features(img), X_van) is not None  # nothing hides the van


def test_the_occluded_parameter_is_checked():
    with pytest.raises(Exception, match="occluded"):
        create_method("kcmk3d", camera(320, 240), 10.0, {"refine.occluded": "ignore"})
