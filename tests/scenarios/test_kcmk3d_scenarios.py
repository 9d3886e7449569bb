"""What ``kcmk3d`` (Lee 2013) claims on the canonical scenarios, on the short low-resolution
renders of conftest.py: every vehicle keeps one id (no id switch), and its eq. 6 vertex
error — Σ over the 16 vertices of ‖x_i − g_i‖, averaged over the frames it is matched — stays
below :data:`EQ6_BOUND_M`.

A target that is not met is a strict xfail with the figures measured at 320×240
(docs/kcmk3d-tracking.md, "Measured"): the renders are deterministic and kcmk3d is
bit-reproducible from run to run (docs/kcmk3d-tracking.md, "Reproducibility").
"""
import numpy as np
import pytest

from tracker.eval import evaluate_frames, read_ground_truth

pytestmark = [pytest.mark.gl, pytest.mark.slow]

METHOD = "kcmk3d"
#: eq. 6 bound per vehicle (metres, a sum over 16 vertices: ≈ 0.6 m per vertex).  The paper's
#: Table II average is 3.172 m (4.729 m for the particle-filter baseline).
EQ6_BOUND_M = 10.0
#: a vehicle counts when it is visible (normal or partial) in at least this many frames
MIN_FRAMES = 10

# Measured failures (fix the method, then drop the mark); raises=AssertionError: a failed render still fails.
IDS_NOT_MET = {
    "highway_multi": (
        "a dozen vehicles in three lanes each way, many of them 3-10 px long for most of their frames: births "
        "place a preset on blobs from 10 px (fit one from 24 px), and a small track that dies or drifts is born "
        "again (measured at 320x240: of 29 vehicles 17 keep one id, 6 get several, 6 are never tracked; IDSW 10, "
        "recall 0.405, HOTA 0.365)"),
}
EQ6_NOT_MET = {
    "passing": ("the SUV is 2.0 m; the oncoming pickup 54.9 m over its 98 matched frames: it is 10-25 px long for most "
                "of them, born small as a hatchback by a preset placed on its blob (from 10 px; the pickup is not among "
                "the presets its type frames weigh), its depth off (under ~17 px the FES hardly places it); with "
                "births.min_box_px=24 (before the type score) 7.8 m over 30 frames, HOTA 0.606 -> 0.521 (measured at 320x240)"),
    "highway_multi": ("vehicles never tracked have no eq. 6 (see the id test); the 23 tracked ones are 1.9-119.2 m, "
                      "median 12.4 m, 10 under 10 m: the far ones (under ~17 px the FES hardly places the depth) and "
                      "the frames right after births (measured at 320x240)"),
}


def _marked(table):
    return [pytest.param(s, marks=pytest.mark.xfail(strict=True, raises=AssertionError, reason=table[s]))
            if s in table else s for s in ("partial_occlusion", "turning", "passing", "highway_multi")]


def _vehicles(gt) -> list[int]:
    """The vehicles visible (normal or partial) in at least MIN_FRAMES frames."""
    counts: dict[int, int] = {}
    for g in gt.frames:
        for vid, occ in zip(g.ids.tolist(), g.occlusion.tolist()):
            if occ < 2:
                counts[vid] = counts.get(vid, 0) + 1
    return sorted(v for v, n in counts.items() if n >= MIN_FRAMES)


@pytest.mark.parametrize("scenario", _marked(IDS_NOT_MET))
def test_kcmk3d_keeps_every_vehicles_id(scenario_runs, scenario):
    gt = read_ground_truth(scenario_runs.run_dir(scenario))
    vehicles = _vehicles(gt)
    assert vehicles, f"{scenario}: no vehicle in view"
    ids = scenario_runs.ids_per_vehicle(scenario, METHOD)
    for vid in vehicles:
        assert vid in ids, f"{scenario}: vehicle {vid} was never tracked"
        assert len(ids[vid]) == 1, f"{scenario}: vehicle {vid} got track ids {dict(ids[vid])}"
    owners = [ids[v].most_common(1)[0][0] for v in vehicles]
    assert len(set(owners)) == len(owners), f"{scenario}: vehicles share a track: {owners}"
    res = evaluate_frames(gt, scenario_runs.tracks(scenario, METHOD))
    assert res["overall"]["IDSW"] == 0


@pytest.mark.parametrize("scenario", _marked(EQ6_NOT_MET))
def test_kcmk3d_eq6_error_per_vehicle_is_bounded(scenario_runs, scenario):
    gt = read_ground_truth(scenario_runs.run_dir(scenario))
    v = evaluate_frames(gt, scenario_runs.tracks(scenario, METHOD))["vertex_error"]
    assert v is not None, f"{scenario}: no matched track with vertices"
    err = {int(k): e for k, e in v["by_vehicle_m"].items()}
    for vid in _vehicles(gt):
        assert vid in err, f"{scenario}: vehicle {vid} has no eq. 6 error (never matched)"
    worst = max(err, key=err.get)
    assert err[worst] < EQ6_BOUND_M, f"{scenario}: eq. 6 per vehicle {np.round(list(err.values()), 1).tolist()} m"
