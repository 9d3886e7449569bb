"""``pf3d``, the particle-filter baseline: 3-D tracks with pose, shape, vertices and type."""
from __future__ import annotations

import json

import numpy as np
import pytest

from synth.vehicle import VEHICLE_TYPES, vertices_world
from tracker.io import Sequence
from tracker.methods import ParamError, create_method, get_method, method_names

from _synthetic_run import make_camera  # tests/tracker/_synthetic_run.py


@pytest.fixture(scope="module")
def pf3d_tracks(passing_run):
    seq = Sequence(passing_run)
    method = create_method("pf3d", seq.camera, seq.fps)
    out = [method.update(img) for _, img in seq]
    gt = [json.loads(line) for line in (passing_run / "ground_truth.jsonl").read_text().splitlines()]
    return out, gt


def test_pf3d_is_registered_as_a_3d_method():
    assert "pf3d" in method_names()
    assert get_method("pf3d").outputs_3d
    with pytest.raises(ParamError, match="n_particles"):
        create_method("pf3d", make_camera(), 10.0, {"n_particles": "0"})


def test_pf3d_tracks_the_vehicles_in_3d(pf3d_tracks):
    out, gt = pf3d_tracks
    n_gt = found = 0
    errors, types, ground = [], [], []
    for frame_tracks, g in zip(out, gt):
        for t in frame_tracks:
            assert t.pose is not None and t.shape is not None and t.type in VEHICLE_TYPES
            np.testing.assert_allclose(t.vertices_world, vertices_world(t.shape, t.pose), atol=1e-9)
        for v in g["vehicles"]:
            n_gt += 1
            near = [t for t in frame_tracks if np.hypot(v["pose"]["x"] - t.pose.x, v["pose"]["y"] - t.pose.y) < 1.5]
            if near:
                found += 1
                ground.append(float(np.hypot(v["pose"]["x"] - near[0].pose.x, v["pose"]["y"] - near[0].pose.y)))
                errors.append(float(np.linalg.norm(near[0].vertices_world - np.array(v["vertices_world"]),
                                                   axis=1).sum()))
                types.append(near[0].type == v["type"])
    # measured on this 320x240, 10 frames/s clip (vehicles 50 px long, flat-shaded):
    # 72 % of the vehicle-frames within 1.5 m, ground error median 0.50 m, eq. 6 median
    # 12 m, type right 12 % (the far car is typed suv, the near one lags: the fixed proposal variance
    # of the baseline cannot follow 1 m a frame, and it sticks to the wall it passes)
    assert found >= 0.5 * n_gt, (found, n_gt)
    assert np.median(ground) < 0.6, np.median(ground)
    assert np.median(errors) < 15.0, np.median(errors)
    print(f"pf3d on passing_run: {found}/{n_gt} vehicle-frames found, ground median {np.median(ground):.2f} m, "
          f"eq. 6 median {np.median(errors):.2f} m, "
          f"type right {np.mean(types):.2f}")


def test_eval_scores_the_type_by_hand():
    from tracker.eval.groundtruth import GTFrame
    from tracker.eval.matching import FrameMatch, type_accuracy
    from tracker.io import TrackFrame
    from tracker.track import Track

    def gt(types):
        n = len(types)
        return GTFrame(0, np.arange(1, n + 1), np.zeros((n, 4)), np.zeros((n, 4)), np.zeros(n, np.int64),
                       np.ones(n), np.full((n, 16, 3), np.nan), tuple(types))

    box = (0.0, 0.0, 10.0, 10.0)
    frames = [gt(["sedan", "van"]), gt(["sedan", "van"]), gt(["sedan", "van"])]
    tracks = [TrackFrame(0, (Track(1, box, type="sedan"), Track(2, box, type="bus"))),
              TrackFrame(1, (Track(1, box, type="sedan"), Track(2, box, type="van"))),
              TrackFrame(2, (Track(1, box, type="suv"), Track(2, box)))]
    matches = [FrameMatch(k, {0: 0, 1: 1}, {}) for k in range(3)]
    r = type_accuracy(frames, tracks, matches)
    # 5 pairs state a type (the last van none); right: sedan, sedan, van → 3 / 5
    assert r["pairs"] == 5 and r["accuracy"] == pytest.approx(0.6)
    # the sedan is most often called sedan; the van bus once and van once (the first kept)
    assert r["by_vehicle"]["1"] == {"truth": "sedan", "given": "sedan"}
    assert type_accuracy(frames, [TrackFrame(k, [Track(1, box), Track(2, box)]) for k in range(3)], matches) is None
