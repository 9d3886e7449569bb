"""The matcher on the canonical occlusion scenarios, driven by tracker.plates.replay over
3-D tracks made from the ground truth with noise (gtnoise: no 3-D method exists yet)."""
import json

import pytest

from tracker.io import TrackFrame, read_tracks
from tracker.plates.gtnoise import noisy_tracks
from tracker.plates.reid import ReidParams
from tracker.plates.replay import replay_reid
from tracker.io import write_tracks

pytestmark = [pytest.mark.gl, pytest.mark.slow]


def _tracks(run, tmp_path, drop=None):
    objs = [json.loads(line) for line in open(run / "ground_truth.jsonl")]
    frames = noisy_tracks(objs)
    if drop is not None:  # (vehicle, from frame): that vehicle never comes back
        vid, k0 = drop
        frames = [TrackFrame(f.frame, tuple(t for t in f.tracks if not (t.id == vid and f.frame >= k0)))
                  for f in frames]
    write_tracks(tmp_path, frames, {"method": "gtnoise", "uses_ground_truth": True})
    return tmp_path


@pytest.mark.parametrize("scenario,vehicle", [("total_occlusion", 1), ("sign_occlusion", 1), ("lookalike", 1)])
def test_the_reappearing_vehicle_gets_its_id_back(plate_runs, tmp_path, scenario, vehicle):
    run = plate_runs(scenario)
    res = replay_reid(run, _tracks(run, tmp_path))
    assert res.reidentified(vehicle), res.appearances
    assert not res.wrong, res.wrong


def test_the_lookalike_is_told_apart_by_its_plate(plate_runs, tmp_path):
    run = plate_runs("lookalike")
    res = replay_reid(run, _tracks(run, tmp_path))
    rec = next(r for r in res.records if r["outcome"] == "accept")
    ev = next(iter(rec["evidence"].values()))
    assert ev["s_ssd"] is not None and ev["s_ssd"] >= ReidParams().tau_ssd  # the plate carried the decision
    car2 = [a for a in res.appearances if a["track"] == 2]
    assert car2 and all(a["restored"] is None for a in car2)


def test_the_lookalike_does_not_take_the_id_of_a_car_that_never_returns(plate_runs, tmp_path):
    run = plate_runs("lookalike")
    res = replay_reid(run, _tracks(run, tmp_path, drop=(1, 230)))
    car2 = [a for a in res.appearances if a["track"] == 2]
    assert car2 and all(a["restored"] is None for a in car2), res.records
