"""The plate matcher inside kcmk3d (tracker/methods/kcmk3d/reid.py) and the `reid` records of tracks.jsonl."""
import json
from types import SimpleNamespace

import numpy as np
import pytest

from synth.vehicle import preset
from tracker.eval import match_frames, read_ground_truth, reid_after_total_occlusion
from tracker.io import InputError, Sequence, TrackFrame, read_tracks, write_tracks
from tracker.methods import create_method
from tracker.methods.kcmk3d.reid import Reidentifier, ReidSettings
from tracker.plates.localise import PlateCanvas
from tracker.plates.reid import Signature
from tracker.track import Track


def _track(run, overrides):
    seq = Sequence(run)
    m = create_method("kcmk3d", seq.camera, seq.fps, overrides)
    return [TrackFrame(k, tuple(m.update(f)), m.take_reid_records()) for k, f in seq]


@pytest.fixture(scope="module")
def hidden_tracks(hidden_run):
    return {name: _track(hidden_run, ov) for name, ov in
            (("matcher", {}), ("no plates", {"reid.plates": "false"}), ("own test", {"reid.matcher": "false"}))}


#: measured since the per-frame FES pose refinement (kcmk3d step 6) was merged with the births and track keeping
BEHIND_THE_WALL = ("kcmk3d's track does not coast through the wall: as the wall starts to hide the car (still "
                   "'normal' to eq. 5) the FES refinement fits its visible part and the wall's edge and the pose goes "
                   "back (x -6.1 -> -6.2 m at frame 17 while the car drives +1 m a frame; with the refinement off for "
                   "partial states the track stops at the wall the same way); the car's birth after the wall (frame "
                   "27, 9 m ahead of the stuck track's prediction) is rejected by the matcher's motion gate: a new "
                   "id. A χ² gate on the refined pose (d² > 30.7) was tried: the track still stayed at the wall")


@pytest.mark.xfail(strict=True, raises=AssertionError, reason=BEHIND_THE_WALL)
def test_a_vehicle_behind_a_wall_gets_its_id_back(hidden_run, hidden_tracks):
    """The vehicle drives behind a tall wall (total occlusion, 0.5 s) and out: kcmk3d's track stays on
    the wall without a blob, a new track is born behind it; the matcher (shape, colour, motion: the
    plate is far under 40 px) gives the new track the old id and the stuck one goes."""
    gt = read_ground_truth(hidden_run)
    for name in ("matcher", "no plates"):
        frames = hidden_tracks[name]
        r = reid_after_total_occlusion(gt.frames, frames, match_frames(gt.frames, frames))
        assert r["scored"] == 1 and r["reidentified"] == 1, (name, r["details"])
        records = [rec for f in frames for rec in f.reid]
        accepts = [rec for rec in records if rec["outcome"] == "accept"]
        assert len(accepts) == 1 and accepts[0]["id"] == r["details"][0]["id_before"], records
        ev = accepts[0]["evidence"][str(accepts[0]["id"])]
        assert ev["s_ssd"] is None and ev["plate_weight"] == 0.0 and ev["fused"] >= 0.6, ev
        assert max(len(f.tracks) for f in frames) == 1, "the stuck track and the new one both output"


def test_without_the_matcher_the_vehicle_gets_a_new_id(hidden_run, hidden_tracks):
    """kcmk3d's own test (birth near a *coasting* track) misses it: the stuck track is not coasting."""
    gt = read_ground_truth(hidden_run)
    frames = hidden_tracks["own test"]
    r = reid_after_total_occlusion(gt.frames, frames, match_frames(gt.frames, frames))
    assert (r["scored"], r["reidentified"]) == (1, 0), r["details"]
    assert not any(f.reid for f in frames)


def _vehicle(vid, x):
    return SimpleNamespace(id=vid, lost=0, state=0, unsupported=0, shape=preset("sedan").as_array(),
                           pose=np.array([x, -2.0, 0.0]), kf=SimpleNamespace(x=np.array([[x], [-2.0], [0], [10.0], [0], [0]])))


def test_a_deferred_candidate_is_not_output_until_decided(hidden_run):
    """A stored vehicle with a readable plate, a candidate whose plate is still unreadable: the
    matcher defers, the candidate is tentative (hidden) until it has waited max_defer_s, then decided."""
    seq = Sequence(hidden_run)
    reid = Reidentifier(seq.camera, seq.fps, ReidSettings())
    plate = np.random.default_rng(0).random(PlateCanvas().shape)
    reid.matcher.lost(Signature(1, 0, 0.0, preset("sedan").as_array(), np.array([-30.0, -2.0]), np.array([10.0, 0.0]),
                                None, plate, 120.0, 3.0))
    frame = np.zeros((seq.camera.height, seq.camera.width, 3), np.uint8)
    v = _vehicle(2, -20.0)
    outcomes = []
    for k in range(1, 40):
        v.pose = np.array([-30.0 + k, -2.0, 0.0])
        vehicles = reid.step([v], k, frame)
        outcomes += [r["outcome"] for r in reid.take_records()]
        if outcomes[-1] == "defer":
            assert reid.hides(v)
        else:
            break
    assert outcomes[0] == "defer" and outcomes[-1] in ("accept", "reject"), outcomes
    assert not reid.hides(v) and vehicles == [v]
    assert (len(outcomes) - 1) / seq.fps >= ReidSettings().matching.max_defer_s - 1 / seq.fps


def test_reid_records_round_trip(tmp_path):
    rec = {"outcome": "accept", "id": 7, "candidate": 12, "frame": 1, "lost_frame": 0,
           "evidence": {"7": {"s_shape": 1.0, "s_ssd": None}}}
    tr = Track(id=7, bbox=(1.0, 2.0, 30.0, 40.0))
    write_tracks(tmp_path, [TrackFrame(0, (tr,)), TrackFrame(1, (tr,), (rec,))], {"method": "x"})
    lines = [json.loads(s) for s in (tmp_path / "tracks.jsonl").read_text().splitlines()]
    assert "reid" not in lines[0] and lines[1]["reid"] == [rec]
    frames = read_tracks(tmp_path)
    assert frames[0].reid == () and frames[1].reid == (rec,)
    lines[1]["reid"] = {"not": "a list"}
    (tmp_path / "tracks.jsonl").write_text("\n".join(json.dumps(o) for o in lines) + "\n")
    with pytest.raises(InputError, match=r"tracks.jsonl:2: 'reid': expected a list"):
        read_tracks(tmp_path)


def test_the_plate_switch_is_a_parameter():
    from tracker.methods import get_method
    from tracker.methods.base import ParamError, parse_params
    P = get_method("kcmk3d").Params
    assert parse_params(P, {"reid.plates": "false"}).reid.plates is False
    assert parse_params(P, {"reid.matching.tau_ssd": "0.8"}).reid.matching.tau_ssd == 0.8
    with pytest.raises(ParamError, match="plate_memory_s"):
        parse_params(P, {"reid.plate_memory_s": "0"}, "kcmk3d")
