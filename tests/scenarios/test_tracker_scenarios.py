"""What each method claims on the canonical occlusion / turning / passing scenarios,
checked on short low-resolution renders (see conftest.py)."""
import pytest

from tracker.eval import evaluate_frames, read_ground_truth
from tracker.eval.matching import reid_after_total_occlusion, match_frames

pytestmark = [pytest.mark.gl, pytest.mark.slow]

METHODS = ["kalman2d", "klt"]
NO_REID = "re-identification after total occlusion needs the plate/shape matching of the `plates` method (not yet built)"
# Measured failures of the current methods (deterministic renders, so strict): fix the method, then drop the mark.
# raises=AssertionError: only the method's failure is expected; a failed render still fails the test.
STOPPED = ("kalman2d: the sedan that stops 1.5 s at the junction now keeps its id (selective background update: "
           "its frozen box is not learnt), but the SUV entering at the left border gets two ids: the border-cut blob "
           "grows as it enters and the first track is lost (measured: vehicle 2 got ids {2: 15, 3: 128}; klt holds both)")
PARTIAL = ("the van and the sedan it overtakes form one blob (touching, plus the ghosts both leave where they stood in "
           "frame 0). kalman2d splits the merged blob and keeps the sedan's id, but its box is sized from a first blob "
           "that included its own frame-0 ghost (~1.5x too large), so it never reaches IoU 0.5 with the small visible "
           "part; klt's points on the sedan are lost behind the van (measured at 320x240: partial-state recall 0.000 "
           "for both; kalman2d HOTA 0.20, IDSW 1; klt HOTA 0.26, 1 IDSW). Opt-in ghost healing "
           "(detector.ghost_window_s=3, detector.ghost_spare_tracks=false) tracked it at 640x480 before the split "
           "(partial recall 0.33, IDSW 0) but costs passing and turning more than it gains")


def assert_one_id_each(runs, scenario, method, vehicles):
    ids = runs.ids_per_vehicle(scenario, method)
    for vid in vehicles:
        assert vid in ids, f"{scenario}/{method}: vehicle {vid} was never tracked"
        assert len(ids[vid]) == 1, f"{scenario}/{method}: vehicle {vid} got track ids {dict(ids[vid])}"
    owners = [ids[v].most_common(1)[0][0] for v in vehicles]
    assert len(set(owners)) == len(owners), f"{scenario}/{method}: vehicles share a track: {owners}"


@pytest.mark.parametrize("method", METHODS)
def test_passing_vehicles_keep_one_id_each(scenario_runs, method):
    assert_one_id_each(scenario_runs, "passing", method, [1, 2])


@pytest.mark.parametrize("method", [pytest.param("kalman2d", marks=pytest.mark.xfail(strict=True, raises=AssertionError, reason=STOPPED)),
                                    "klt"])
def test_turning_vehicles_keep_one_id_each(scenario_runs, method):
    assert_one_id_each(scenario_runs, "turning", method, [1, 2])


@pytest.mark.parametrize("method", [pytest.param(m, marks=pytest.mark.xfail(strict=True, raises=AssertionError, reason=PARTIAL))
                                    for m in METHODS])
def test_partial_occlusion_has_no_id_switch(scenario_runs, method):
    run = scenario_runs.run_dir("partial_occlusion")
    res = evaluate_frames(read_ground_truth(run), scenario_runs.tracks("partial_occlusion", method))
    assert res["overall"]["IDSW"] == 0
    assert res["by_occlusion"]["partial"]["gt_dets"] > 0, "the render has no partially occluded frame"
    assert res["by_occlusion"]["partial"]["IDSW"] == 0
    # not vacuous: the partly hidden vehicle must actually be tracked while partly hidden
    assert res["by_occlusion"]["partial"]["recall"] > 0.3


@pytest.mark.parametrize("method", [pytest.param(m, marks=pytest.mark.xfail(strict=True, raises=AssertionError, reason=NO_REID))
                                    for m in METHODS])
def test_total_occlusion_gets_the_id_back(scenario_runs, method):
    run = scenario_runs.run_dir("total_occlusion")
    gt = read_ground_truth(run)
    frames = scenario_runs.tracks("total_occlusion", method)
    r = reid_after_total_occlusion(gt.frames, frames, match_frames(gt.frames, frames))
    assert r["scored"] >= 1, f"no scored total-occlusion episode: {r['details']}"
    assert r["reidentified"] == r["scored"], r["details"]
