"""The method registry and the two baseline methods on synthetic runs."""
import json
from collections import Counter

import numpy as np
import pytest

from tracker.anchors import ANCHORS
from tracker.eval import evaluate_frames, read_ground_truth
from tracker.io import Sequence, TrackFrame
from tracker.methods import ParamError, create_method, get_method, method_names
from tracker.methods.kalman2d import Kalman2DParams


def run(method, run_dir, **overrides):
    seq = Sequence(run_dir)
    m = create_method(method, seq.camera, seq.fps, overrides)
    return [TrackFrame(k, tuple(m.update(f))) for k, f in seq]


def ids_per_vehicle(run_dir, frames):
    """GT id → Counter of the track ids matched to it (IoU ≥ 0.5)."""
    from tracker.eval.matching import match_frames
    gt = read_ground_truth(run_dir)
    out = {}
    for g, tf, fm in zip(gt.frames, frames, match_frames(gt.frames, frames)):
        for row, ti in fm.pairs.items():
            out.setdefault(int(g.ids[row]), Counter())[tf.tracks[ti].id] += 1
    return out


def test_registry_lists_only_working_methods():
    # the anchor trackers (tracker/anchors/) are registered when their library is installed
    assert method_names() == ["kalman2d", "klt", "features", "kcmk3d", "pf3d",
                              *(a.name for a in ANCHORS if a.installed)]
    with pytest.raises(ParamError, match="unknown method 'plates'"):
        get_method("plates")


@pytest.mark.parametrize("overrides, message", [
    ({"nope": "1"}, "unknown parameter 'nope'"),
    ({"gate_chi2": "abc"}, "expected a float"),
    ({"gate_chi2": "-1"}, "gate_chi2"),
    ({"detector": "1"}, "is a group"),
    ({"detector.method": "sift"}, "expected 'mog2' or 'knn'"),
])
def test_bad_parameters(passing_run, overrides, message):
    seq = Sequence(passing_run)
    with pytest.raises(ParamError, match=message):
        create_method("kalman2d", seq.camera, seq.fps, overrides)


def test_dotted_parameters_reach_the_group(passing_run):
    seq = Sequence(passing_run)
    m = create_method("kalman2d", seq.camera, seq.fps, {"detector.var_threshold": "30", "life.n_init": "2"})
    assert isinstance(m.params, Kalman2DParams)
    assert m.params.detector.var_threshold == 30.0 and m.params.life.n_init == 2


@pytest.mark.parametrize("method", ["kalman2d", "klt"])
def test_passing_vehicles_keep_one_id_each(passing_run, method):
    frames = run(method, passing_run)
    ids = ids_per_vehicle(passing_run, frames)
    assert set(ids) == {1, 2}
    for vid, counter in ids.items():
        assert len(counter) == 1, f"vehicle {vid} got ids {dict(counter)}"
    assert len({c.most_common(1)[0][0] for c in ids.values()}) == 2
    m = evaluate_frames(read_ground_truth(passing_run), frames)["overall"]
    assert m["IDSW"] == 0 and m["recall"] > 0.7 and m["precision"] > 0.85


@pytest.mark.parametrize("method", ["kalman2d", "klt"])
def test_every_frame_is_answered_and_ids_are_unique(passing_run, method):
    frames = run(method, passing_run)
    assert len(frames) == 40
    for tf in frames:
        ids = [t.id for t in tf.tracks]
        assert len(ids) == len(set(ids))


def test_ids_come_from_the_instance(passing_run):
    a = run("kalman2d", passing_run)
    b = run("kalman2d", passing_run)
    first = lambda frames: min(t.id for tf in frames for t in tf.tracks)
    assert first(a) == first(b) == 1


def test_kalman2d_reports_ground_position_and_velocity(passing_run):
    frames = run("kalman2d", passing_run)
    gt = [json.loads(l) for l in (passing_run / "ground_truth.jsonl").read_text().splitlines()]
    tf = frames[21]
    by_x = sorted(tf.tracks, key=lambda t: t.ground_xy_m[0])
    # GT: vehicle 1 drives +x at 10 m/s, vehicle 2 drives −x at 8 m/s
    speeds = {round(t.velocity_mps[0]) for t in by_x}
    v1 = [t for t in tf.tracks if t.velocity_mps[0] > 0][0]
    v2 = [t for t in tf.tracks if t.velocity_mps[0] < 0][0]
    assert v1.velocity_mps[0] == pytest.approx(10.0, abs=1.5)
    assert v2.velocity_mps[0] == pytest.approx(-8.0, abs=1.5)
    x1 = [v["pose"]["x"] for v in gt[21]["vehicles"] if v["id"] == 1][0]
    assert v1.ground_xy_m[0] == pytest.approx(x1, abs=1.5)


def test_kalman2d_splits_the_merged_blob_of_an_overtaking_pair(overtaking_run):
    """While the van passes in front of the sedan their blobs are one: each track is measured
    from its own part of it, so both keep their ids and are followed throughout, and no track
    is born from a piece of the merged blob."""
    frames = run("kalman2d", overtaking_run)
    ids = ids_per_vehicle(overtaking_run, frames)
    assert set(ids) == {1, 2}
    for vid, counter in ids.items():
        assert len(counter) == 1, f"vehicle {vid} got ids {dict(counter)}"
        # 60 frames, both in view from frame 2: measured 34 (van, leaves the view early) and 54
        # matched frames; without the split the van's track is lost in the merged blob (7)
        assert sum(counter.values()) >= 30, f"vehicle {vid} matched in only {sum(counter.values())} frames"
    assert len({c.most_common(1)[0][0] for c in ids.values()}) == 2
    assert {t.id for tf in frames for t in tf.tracks} == {c.most_common(1)[0][0] for c in ids.values()}


class _ExactBlobs:
    """A stand-in for kalman2d's blob detector: each listed vehicle's exact mask box (from the
    run's ground truth, in the detector's pixel-index convention: x2, y2 one past the last
    pixel) as one clean blob."""

    def __init__(self, camera, gt):
        from tracker.ground import GroundPlane

        self.camera, self.gt, self.k, self.ground = camera, gt, 0, GroundPlane(camera)

    def __call__(self, frame_bgr, *args, **kwargs):
        from tracker.detect import Detections

        g = self.gt.frames[self.k]
        self.k += 1
        W, H = self.camera.width, self.camera.height
        b = g.bbox_visible[np.all(np.isfinite(g.bbox_visible), axis=1)] + 0.5  # pixel i spans [i, i + 1)
        foot = np.stack([(b[:, 0] + b[:, 2] - 1) / 2, b[:, 3] - 1], axis=1)
        labels = np.zeros((H, W), np.int32)
        for i, (x1, y1, x2, y2) in enumerate(b.astype(int)):
            labels[y1:y2, x1:x2] = i + 1
        area = ((b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])).astype(np.int64)
        return Detections(b, foot, self.ground.point(foot), area, labels, (W, H), np.ones(len(b)))


def test_kalman2d_boxes_sit_on_the_visible_box_without_offset(tmp_path):
    # One slow vehicle, clean blobs: the tracker's boxes (OpenCV pixel coordinates, like the
    # ground truth) agree with bbox_visible with no systematic offset.  A half-pixel slip
    # in the box convention biases LocA and MOTP while every IoU stays far above 0.5.
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from _synthetic_run import SynthVehicle, make_run
    from tracker.eval.matching import match_frames

    run_dir = make_run(tmp_path / "slow", [SynthVehicle(1, -10.0, -2.0, 0.0, 4.0)], n_frames=50)
    seq = Sequence(run_dir)
    gt = read_ground_truth(run_dir)
    m = create_method("kalman2d", seq.camera, seq.fps, {})
    m.detector = _ExactBlobs(seq.camera, gt)
    frames = [TrackFrame(k, tuple(m.update(f))) for k, f in seq]
    offsets = np.array([np.subtract(tf.tracks[ti].bbox, g.bbox_visible[row])
                        for g, tf, fm in zip(gt.frames, frames, match_frames(gt.frames, frames))
                        for row, ti in fm.pairs.items()])
    assert len(offsets) >= 40  # tracked over most of the run
    mean = offsets.mean(axis=0)
    assert np.all(np.abs(mean) < 0.1), f"signed mean offset (x1, y1, x2, y2) = {mean} px"
