"""The measurement tool's ``peak`` (kcmk3d/measure.py): where the FES itself peaks around the true
pose with the true shape, on a 640×480 render (the plate tests' plates_10, cached)."""
from __future__ import annotations

import pytest

from _render_cache import cached_render
from tracker.methods.kcmk3d.measure import fes_peaks, main

pytestmark = [pytest.mark.gl, pytest.mark.slow]


def test_the_fes_peaks_at_the_truth_for_a_large_vehicle(capsys):
    # plates_10's queue at 640×480: every fully visible vehicle is ≥ 80 px long, where the FES's
    # peak on the ±0.6 m, ±0.3 m, ±3° grid is the true pose (docs/kcmk3d.md, "Where the FES peaks")
    run = cached_render("plates_10", ["--resolution", "640x480"])
    rows = fes_peaks(run, range(100, 500, 100))
    assert len(rows) >= 4, rows
    assert all(r["size_px"] >= 80 for r in rows), rows
    assert all(r["eq6_m"] < 0.5 and not r["edge"] for r in rows), rows
    assert main(["peak", str(run), "--frames", "100:200:100"]) == 0
    out = capsys.readouterr().out
    assert "≥ 80" in out and "vehicles in" in out
