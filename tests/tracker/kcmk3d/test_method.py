"""The ``kcmk3d`` method end to end on small synthetic runs (tests/tracker/_synthetic_run.py):
registration and parameters, one id per vehicle through a partial occlusion, 3-D output
and occlusion states per track per frame, both forms of the constrained tracking."""
from collections import Counter

import numpy as np
import pytest

from synth.vehicle import vertices_world
from tracker.eval import evaluate_frames, match_frames, read_ground_truth
from tracker.io import Sequence, TrackFrame
from tracker.methods import ParamError, create_method, method_names
from tracker.methods.kcmk3d.kalman3d import make_pose_filter, measure, measure_heading
from tracker.methods.kcmk3d.method import KCMK3D, KCMK3DParams
from tracker.track import OCCLUSION_STATES

#: eq. 6 (Σ over 16 vertices, metres) per vehicle on the synthetic overtaking run: a regression bound
#: (measured ~11 m with the fitting side's births and type; docs/kcmk3d-tracking.md, "Measured"; 1.1 / 1.6 m
#: (sedan / van, pose3d) and 0.9 / 1.7 m (kernel2d) since the type frames' score is unbiased by size, docs/kcmk3d.md)
EQ6_BOUND_M = 20.0


def _run(run_dir, form):
    seq = Sequence(run_dir)
    m = create_method("kcmk3d", seq.camera, seq.fps, {"constrained.form": form})
    return [TrackFrame(k, tuple(m.update(f))) for k, f in seq]


_RUNS: dict = {}


@pytest.fixture
def overtaking(form, overtaking_run):
    if form not in _RUNS:
        _RUNS[form] = read_ground_truth(overtaking_run), _run(overtaking_run, form)
    return (form,) + _RUNS[form]


def test_kcmk3d_is_registered_with_both_forms():
    assert "kcmk3d" in method_names()
    assert KCMK3D.outputs_3d and KCMK3D.outputs_occlusion


def test_the_form_is_a_parameter_and_a_bad_one_is_refused(overtaking_run):
    seq = Sequence(overtaking_run)
    m = create_method("kcmk3d", seq.camera, seq.fps, {"constrained.form": "kernel2d"})
    assert m.params.constrained.form == "kernel2d"
    assert KCMK3DParams().constrained.form == "pose3d"
    with pytest.raises(ParamError, match="form"):
        create_method("kcmk3d", seq.camera, seq.fps, {"constrained.form": "2d"})
    with pytest.raises(ParamError, match="alpha"):
        create_method("kcmk3d", seq.camera, seq.fps, {"occlusion.alpha1": "0.1"})
    # the per-frame FES refinement (step 6) is on by default and a parameter group of its own
    assert KCMK3DParams().refine.enabled
    m = create_method("kcmk3d", seq.camera, seq.fps, {"refine.enabled": "false", "refine.n_drawn": "50"})
    assert not m.params.refine.enabled and m.params.refine.n_drawn == 50
    with pytest.raises(ParamError, match="std_px"):
        create_method("kcmk3d", seq.camera, seq.fps, {"refine.std_px": "0"})


@pytest.mark.parametrize("form", ["pose3d", "kernel2d"])
def test_every_track_carries_pose_shape_vertices_and_an_occlusion_state(overtaking):
    form, gt, frames = overtaking
    tracks = [t for f in frames for t in f.tracks]
    assert tracks, f"{form}: no track at all"
    for t in tracks:
        assert t.pose is not None and t.shape is not None
        assert t.vertices_world.shape == (16, 3)
        assert t.occlusion in OCCLUSION_STATES
        # the vertices are the model's at the reported pose
        np.testing.assert_allclose(t.vertices_world, vertices_world(t.shape, t.pose), atol=1e-9)


@pytest.mark.parametrize("form", ["pose3d", "kernel2d"])
def test_the_overtaken_sedan_keeps_its_id_through_the_partial_occlusion(overtaking):
    form, gt, frames = overtaking
    res = evaluate_frames(gt, frames)
    assert res["overall"]["IDSW"] == 0, form
    assert res["by_occlusion"]["partial"]["gt_dets"] > 0
    # tracked while partly hidden (the bar of tests/scenarios/test_tracker_scenarios.py); measured 0.35
    # (pose3d) since the fitting side's births wait for blobs clear of the image border, 0.82 before
    assert res["by_occlusion"]["partial"]["recall"] > 0.3, res["by_occlusion"]["partial"]
    ids: dict[int, Counter] = {}
    for g, tf, fm in zip(gt.frames, frames, match_frames(gt.frames, frames)):
        for row, ti in fm.pairs.items():
            ids.setdefault(int(g.ids[row]), Counter())[tf.tracks[ti].id] += 1
    assert sorted(ids) == [1, 2] and all(len(c) == 1 for c in ids.values()), ids
    assert ids[1].most_common(1)[0][0] != ids[2].most_common(1)[0][0]


@pytest.mark.parametrize("form", ["pose3d", "kernel2d"])
def test_eq6_error_per_vehicle_is_bounded(overtaking):
    form, gt, frames = overtaking
    v = evaluate_frames(gt, frames)["vertex_error"]
    assert v is not None and v["vehicles"] == 2
    assert max(v["by_vehicle_m"].values()) < EQ6_BOUND_M, (form, v["by_vehicle_m"])


@pytest.mark.parametrize("form", ["pose3d", "kernel2d"])
def test_the_occlusion_classifier_sees_the_normal_frames_as_normal(overtaking):
    form, gt, frames = overtaking
    M = np.array(evaluate_frames(gt, frames)["occlusion_confusion"]["matrix"])
    normal_row = M[0]
    assert normal_row.sum() > 20 and normal_row[0] / normal_row.sum() > 0.8, (form, M.tolist())


def test_pose_filter_predicts_constant_velocity_and_wraps_the_yaw():
    kf = make_pose_filter(np.array([0.0, 0.0, 3.1]), np.eye(3) * 0.01, 0.1, velocity_mps=np.array([-10.0, 0.0]))
    for _ in range(10):
        kf.predict()
    assert kf.x[0, 0] == pytest.approx(-10.0)
    measure(kf, np.array([-10.0, 0.0, -3.1]), np.eye(3) * 0.01)  # −3.1 is 0.08 rad from 3.1, not 6.2
    assert abs(kf.x[2, 0] - 3.1) < 0.1
    assert measure_heading(kf, 0.05, 1.0)  # moving along −x: heading π
    assert abs(np.cos(kf.x[2, 0]) + 1) < 0.01


def test_box_cover_counts_the_foreground_inside_each_box():
    from tracker.methods.kcmk3d.evidence import box_cover
    import cv2
    fg = np.zeros((40, 60), np.uint8)
    fg[10:20, 10:30] = 1  # 200 px
    integral = cv2.integral(fg)
    cover = box_cover(integral, np.array([[10, 10, 29, 19], [10, 10, 49, 19], [40, 0, 59, 9],
                                          [np.nan, 0, 5, 5], [5, 5, 4, 4]], float))
    np.testing.assert_allclose(cover, [1.0, 0.5, 0.0, 0.0, 0.0])
