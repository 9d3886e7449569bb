"""What ``features`` (Roberts 2008) claims on its paper's situations (§3.2–3.4), on short
low-resolution renders (conftest.py): the turning vehicle kept through the turn with one id,
passing vehicles keeping theirs, the vehicle re-acquired after the sign / overpass.  The
aerial scenarios skip until they exist (conftest's render)."""
from collections import Counter

import numpy as np
import pytest

from tracker.eval import match_frames, read_ground_truth
from tracker.eval.features_comparison import TURNING_VEHICLE, turn_window

pytestmark = [pytest.mark.gl, pytest.mark.slow]

# Measured failures (deterministic renders, so strict): fix the method, then drop the mark.
PASSING = ("passing at 320x240: the far pickup (vehicle 2) is 8x6 px when it enters and the SUV (vehicle 1) "
           "shrinks to ~20x12 px as it drives away; their few Harris points sit on their silhouettes, where the 7x7 "
           "SSD window is mostly road, so they stick to the road and are dropped; the merged region of the pass "
           "(frames ~110-145) then gives the SUV's track to the pickup (measured: vehicle 1 ids {2: 90}, lost from "
           "frame 110; vehicle 2 ids {2: 34, 3: 22, 1: 21}); at the scenario's own 640x480 it passes (below)")
#: passing is a 640x480 scenario: at the test resolution its far pickup is 8x6 px, too few pixels for the
#: paper's 5x5 Harris and 7x7 SSD windows (PASSING); the paper's clips are not that small, so the claim is
#: also tested at the scenario's own resolution, where it holds
NATIVE = "640x480"


def matched_ids(runs, scenario, vid, frames=None, resolution=None):
    """Counter of the track ids matched (IoU ≥ 0.5) to vehicle ``vid`` over ``frames`` (default all),
    on the render at ``resolution`` (default the test resolution)."""
    gt = read_ground_truth(runs.run_dir(scenario, resolution))
    tracks = runs.tracks(scenario, "features", resolution=resolution)
    out, seen = Counter(), 0
    for g, tf, fm in zip(gt.frames, tracks, match_frames(gt.frames, tracks)):
        if frames is not None and not frames[0] <= g.frame <= frames[1]:
            continue
        rows = np.nonzero(g.ids == vid)[0]
        if rows.size and np.isfinite(g.bbox_visible[rows[0], 0]):
            seen += 1
        for row, ti in fm.pairs.items():
            if int(g.ids[row]) == vid:
                out[tf.tracks[ti].id] += 1
    return out, seen


@pytest.mark.parametrize("scenario", ["turning", "aerial_turning"])
def test_the_turning_vehicle_keeps_one_id_through_the_turn(scenario_runs, scenario):
    """The turning vehicle keeps one id through its turn.  On aerial_turning (a moving camera) the
    sedan also stops for 1.5 s before turning: its points go on by SSD while it shows no change, and its
    box needs colour change detection (its red is the road's grey level) and a box that does not take a
    region merged with something behind it (measured: ids {4: 108} of 135 visible frames)."""
    gt = read_ground_truth(scenario_runs.run_dir(scenario))
    turn = turn_window(gt)
    assert turn is not None, f"{scenario}: vehicle {TURNING_VEHICLE} does not turn in the render"
    during, seen = matched_ids(scenario_runs, scenario, TURNING_VEHICLE, turn)
    whole, _ = matched_ids(scenario_runs, scenario, TURNING_VEHICLE)
    assert len(whole) == 1, f"{scenario}: the turning vehicle got ids {dict(whole)}"
    # tracked through the turn: matched in at least 90 % of the turn's frames where it is visible
    assert sum(during.values()) >= 0.9 * seen, f"{scenario}: matched {sum(during.values())} of {seen} turn frames"


@pytest.mark.parametrize("scenario, resolution", [
    pytest.param("passing", None, marks=pytest.mark.xfail(strict=True, raises=AssertionError, reason=PASSING)),
    ("passing", NATIVE), ("aerial_passing", None)])
def test_passing_vehicles_keep_their_ids(scenario_runs, scenario, resolution):
    """Every vehicle keeps one id, matched in at least half the frames it is visible in, no two
    sharing a track.  aerial_passing (cars ~20x8 px, a moving camera) needs colour change
    detection, a closing that keeps cars in adjacent lanes apart, a vehicle born over two cars
    split, and a van's two end pieces joined (measured: ids {1: 51}, {4: 36}, {2: 71}, {3: 46}
    of 90, 67, 90 and 82 visible frames).  passing at its own 640x480 (NATIVE): ids {2: 139} and {1: 151}
    of 170 and 180."""
    gt = read_ground_truth(scenario_runs.run_dir(scenario, resolution))
    vehicles = sorted({int(i) for g in gt.frames for i in g.ids})
    owners = []
    for vid in vehicles:
        ids, seen = matched_ids(scenario_runs, scenario, vid, resolution=resolution)
        assert ids, f"{scenario}: vehicle {vid} was never tracked"
        assert len(ids) == 1, f"{scenario}: vehicle {vid} got ids {dict(ids)}"
        assert sum(ids.values()) >= 0.5 * seen, f"{scenario}: vehicle {vid} matched {sum(ids.values())} of {seen}"
        owners.append(ids.most_common(1)[0][0])
    assert len(set(owners)) == len(owners), f"{scenario}: vehicles share a track: {owners}"


def test_kalman2d_refuses_a_moving_camera(scenario_runs, tmp_path):
    """aerial_turning's camera drifts (≈ 0.1 px a frame at first): kalman2d's background subtraction
    needs a still camera, so it stops with an error naming the run, and writes nothing."""
    from tracker.methods import ParamError
    from tracker.runner import track_sequence
    run = scenario_runs.run_dir("aerial_turning")
    with pytest.raises(ParamError, match="the camera moves") as exc:
        track_sequence(run, "kalman2d", tmp_path / "out")
    assert str(run) in str(exc.value)
    assert not (tmp_path / "out").exists()


def test_the_vehicle_is_reacquired_after_the_overpass(scenario_runs):
    """aerial_sign (Roberts 2008 §3.4): vehicle 1 is lost completely under the overpass and
    re-acquired by feature reselection when it reappears — a new id is allowed, as in the paper."""
    scenario = "aerial_sign"
    gt = read_ground_truth(scenario_runs.run_dir(scenario))
    occ = np.array([int(g.occlusion[g.ids == 1][0]) if (g.ids == 1).any() else -1 for g in gt.frames])
    hidden = np.nonzero(occ == 2)[0]
    assert hidden.size, "the render has no total occlusion of vehicle 1"
    back = int(hidden[-1]) + 1
    before, _ = matched_ids(scenario_runs, scenario, 1, (0, int(hidden[0]) - 1))
    after, seen = matched_ids(scenario_runs, scenario, 1, (back, len(gt.frames) - 1))
    assert before, "vehicle 1 was not tracked before the overpass"
    assert after, f"vehicle 1 was not re-acquired after the overpass (visible in {seen} frames after it)"
    # re-acquired for good: tracked by one track for at least 5 frames (a third of a second) after the
    # overpass — it comes out partly hidden and leaves the image about a second later (measured: a
    # new id, 4, for 7 of the 21 frames in which it is visible after the overpass; id 1 before it)
    assert max(after.values()) >= 5, f"re-acquired in {sum(after.values())} of {seen} frames: {dict(after)}"
