"""The ``features`` method on a small synthetic run: the contract, its parameters, and klt's
shared registration leaving a still camera's output unchanged."""
import pytest

from tracker.eval import evaluate_frames, read_ground_truth
from tracker.io import Sequence, TrackFrame
from tracker.methods import ParamError, create_method


def run(method, run_dir, **overrides):
    seq = Sequence(run_dir)
    m = create_method(method, seq.camera, seq.fps, overrides)
    return m, [TrackFrame(k, tuple(m.update(f))) for k, f in seq]


def test_every_frame_is_answered_ids_unique_and_vehicles_tracked(passing_run):
    m, frames = run("features", passing_run)
    assert len(frames) == 40
    for tf in frames:
        ids = [t.id for t in tf.tracks]
        assert len(ids) == len(set(ids))
    assert m.registration.moving is False  # a still camera: found in the probe, no registration after
    res = evaluate_frames(read_ground_truth(passing_run), frames)["overall"]
    assert res["recall"] > 0.3 and res["precision"] > 0.5, res


@pytest.mark.parametrize("overrides, message", [
    ({"ssd_window_px": "6"}, "odd window"),
    ({"tau_ssd": "0"}, "tau_ssd"),
    ({"change_rule": "xor"}, "'and' or 'or'"),
    ({"join_gap_fraction": "-1"}, "join_gap_fraction"),
    ({"close_fraction_moving": "0"}, "close_fraction_moving"),
    ({"registration.mode": "maybe"}, "registration 'mode'"),
    ({"nope": "1"}, "unknown parameter 'nope'"),
])
def test_bad_parameters_are_named(passing_run, overrides, message):
    seq = Sequence(passing_run)
    with pytest.raises(ParamError, match=message):
        create_method("features", seq.camera, seq.fps, overrides)


def test_klt_registration_leaves_a_still_camera_unchanged(passing_run):
    m_auto, auto = run("klt", passing_run)
    _, off = run("klt", passing_run, **{"registration.mode": "off"})
    assert m_auto.registration.moving is False
    assert [[t.to_json_dict() for t in f.tracks] for f in auto] == [[t.to_json_dict() for t in f.tracks] for f in off]
