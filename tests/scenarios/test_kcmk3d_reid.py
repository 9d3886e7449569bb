"""kcmk3d with the plate matcher (tracker/methods/kcmk3d/reid.py, docs/plates.md §7) on the scenarios
of total occlusion: the reappearing vehicle gets its id back; on lookalike, the look-alike with the
other plate does not take it.  lookalike runs at 640×480 (its plates are 68–93 px there, half as long
and unreadable at 320×240); sign_occlusion too (its sedan's front plate grows to ~67 px before it
leaves the image at 640×480, ~33 px at 320×240, under the 40 px where plate evidence starts; the claim
was measured at 640×480, docs/plates.md §7); total_occlusion too (below).

A claim that does not hold is a strict xfail (kcmk3d is bit-reproducible from run to run,
docs/kcmk3d-tracking.md, "Reproducibility") with what was measured
(raises=AssertionError: a failed render still fails).  Where one fails, it is kcmk3d's tracking before or after
the occlusion (births), not the matcher: tests/tracker/plates/test_plates_kcmk3d.py shows kcmk3d
getting an id back behind a wall, tests/tracker/plates/test_plates_scenarios.py the matcher on these
three scenarios driven by tracks made from the ground truth.

total_occlusion runs at 640×480 too: at 320×240 the hatchback comes out from behind the truck
6–8 px long, under the smallest blob births use (``births.min_box_px``, 10 px), and is never
born again (measured); at 640×480 it is born 12–16 px long at frame 219, still partly behind the
truck, and its track lost behind the truck (occlusion by what no model stands for:
docs/kcmk3d-tracking.md) is given back by the matcher on shape, colour and motion (its plate is far
under 40 px; measured with the defaults of 2026-12-18's thirteenth session: s_shape 0.47, motion error
4.2 m after 4.1 s from the line through the lost track's clear views, ``reid.motion_window_s``; F 0.665).
"""
import pytest

from tracker.eval import match_frames, read_ground_truth
from tracker.eval.matching import reid_after_total_occlusion

pytestmark = [pytest.mark.gl, pytest.mark.slow]

RESOLUTION = {"total_occlusion": "640x480", "sign_occlusion": "640x480", "lookalike": "640x480"}
NO_BLOB_AFTER = ("kcmk3d tracks car 1 before the bus (one id, frames 103-222) but finds neither car after it: the bus "
                 "fills the telephoto view (one blob over the whole image, frames ~250-310) and MOG2 then counts its colours, "
                 "and car 1's where it stood before the bus, as background: no foreground at all from frame 335 to the end "
                 "but in frames 368-374 (one blob), none on car 1 (leaving at 1.5 m/s nearly head-on) nor on car 2 (silver too, creeping in "
                 "behind it), so nothing is born after the bus and no reid decision is made; the episode is 'not found after', "
                 "car 2 never tracked (measured at 640x480, 2026-12-18).  With -p detector.adapt_time_s=60 (the background "
                 "takes a still car in after ~6 s, not ~1 s) car 1 is born again at frame 419 and the plate matcher gives it "
                 "its id back (s_ssd 0.988, plate weight 0.89, F 0.969, the plate stored at frame 225: reid.plate_gain); car 2 "
                 "is still never tracked")
XFAIL = {"lookalike": NO_BLOB_AFTER}  # total_occlusion and sign_occlusion hold (640x480)


def _reid(runs, scenario):
    res = RESOLUTION[scenario]
    gt = read_ground_truth(runs.run_dir(scenario, res))
    frames = runs.tracks(scenario, "kcmk3d", resolution=res)
    return reid_after_total_occlusion(gt.frames, frames, match_frames(gt.frames, frames))


@pytest.mark.parametrize("scenario", [pytest.param(s, marks=[pytest.mark.xfail(strict=True, raises=AssertionError,
                                                                                reason=XFAIL[s])] if s in XFAIL else [])
                                      for s in RESOLUTION])
def test_the_reappearing_vehicle_gets_its_id_back(scenario_runs, scenario):
    r = _reid(scenario_runs, scenario)
    assert r["scored"] >= 1, f"{scenario}: no scored total-occlusion episode: {r['details']}"
    assert r["reidentified"] == r["scored"], r["details"]


@pytest.mark.xfail(strict=True, raises=AssertionError, reason=NO_BLOB_AFTER)
def test_lookalike_the_other_plate_does_not_take_the_id(scenario_runs):
    """Car 2 (same type, shape, colour and plate style; another plate) appears ten frames before car 1
    comes out from behind the bus: it must never carry the id car 1 had before."""
    r = _reid(scenario_runs, "lookalike")
    (episode,) = [e for e in r["details"] if e["vehicle"] == 1]
    assert episode["id_before"] is not None, f"car 1 never tracked before the bus: {episode}"
    ids = scenario_runs.ids_per_vehicle("lookalike", "kcmk3d", resolution=RESOLUTION["lookalike"])
    assert 2 in ids, "car 2 was never tracked (nothing could take the id)"
    assert episode["id_before"] not in ids[2], f"car 2 took car 1's id {episode['id_before']}: {dict(ids[2])}"


def test_sign_occlusion_the_sedan_keeps_one_id(scenario_runs):
    """Not only the episode score: the score reads the first frame matched after the sign, and kcmk3d's
    coasting track alone is matched to the sedan there (frames 165-167, the car partly out).  The coast
    ends at frame 167; the matcher gives the birth on the sedan (frame 187) its id back (measured at
    640x480: s_shape 0.93, s_colour 0.94, motion error 0.17 m after 2.67 s, fused 0.956).  With
    reid.matcher=false that birth is a new id (measured: the sedan got ids {1: 148, 4: 47}).  At 320x240 the
    episode is 'same id' too, but the sedan's box goes to another track for one frame (103: {1: 198, 3: 1})."""
    ids = scenario_runs.ids_per_vehicle("sign_occlusion", "kcmk3d", resolution=RESOLUTION["sign_occlusion"])
    assert 1 in ids, "the sedan was never tracked"
    assert len(ids[1]) == 1, f"the sedan got track ids {dict(ids[1])}"
    assert sum(ids[1].values()) > 150, f"the sedan is tracked in few frames: {dict(ids[1])}"
