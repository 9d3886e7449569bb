"""Lee 2013 Table II from bench results (tracker.eval.paper_tables)."""
from __future__ import annotations

import pytest

from tracker.eval.paper_tables import ALL, methods_3d, table2, table2_markdown


def _result(scenario, method, by_vehicle=None, states=None, occ=None, type_acc=None, parts=None):
    v = None
    if by_vehicle is not None:
        v = {"mean_per_vehicle_m": sum(by_vehicle.values()) / len(by_vehicle), "vehicles": len(by_vehicle),
             "by_vehicle_m": {str(k): e for k, e in by_vehicle.items()},
             "by_occlusion_m": {"normal": None, "partial": None, "total": None, **(states or {})}}
        if parts is not None:  # {vehicle: (pose part, shape part)}
            v["pose_part_by_vehicle_m"] = {str(k): p for k, (p, _) in parts.items()}
            v["shape_part_by_vehicle_m"] = {str(k): q for k, (_, q) in parts.items()}
    return {"scenario": scenario, "method": method, "vertex_error": v,
            "occlusion_confusion": None if occ is None else {"accuracy": occ}, "type_accuracy": type_acc}


RESULTS = [
    _result("turning", "kalman2d"),
    _result("turning", "kcmk3d", {1: 0.5}, {"normal": 0.5}, occ=0.9, type_acc=1.0),
    _result("turning", "pf3d", {1: 2.0}, {"normal": 2.0}),
    _result("passing", "kcmk3d", {1: 1.0, 2: 3.0}, {"normal": 1.5, "partial": 3.0}, occ=0.7,
            type_acc={"accuracy": 0.5, "pairs": 10}, parts={1: (0.8, 0.3), 2: (2.0, None)}),
    _result("passing", "pf3d", {1: 4.0, 2: 4.0}, {"normal": 4.0}),
]


def test_only_methods_with_vertices_are_columns():
    assert methods_3d(RESULTS) == ["kcmk3d", "pf3d"]


def test_rows_per_scenario_and_the_pooled_row_averages_over_vehicles():
    t = table2(RESULTS)
    assert [r["scenario"] for r in t["rows"]] == ["turning", "passing", ALL]
    turning, passing, total = t["rows"]
    assert turning["vehicles"] == 1 and passing["vehicles"] == 2 and total["vehicles"] == 3
    assert passing["kcmk3d"]["mean_per_vehicle_m"] == pytest.approx(2.0)
    # pooled: the mean over the three vehicles (0.5, 1.0, 3.0), not over the scenario means (0.5, 2.0)
    assert total["kcmk3d"]["mean_per_vehicle_m"] == pytest.approx(1.5)
    assert total["pf3d"]["mean_per_vehicle_m"] == pytest.approx((2 + 4 + 4) / 3)
    assert total["kcmk3d"]["by_occlusion_m"] == {"normal": pytest.approx(1.0), "partial": pytest.approx(3.0),
                                                 "total": None}
    assert total["kcmk3d"]["occlusion_accuracy"] == pytest.approx(0.8)
    assert total["kcmk3d"]["type_accuracy"] == pytest.approx(0.75)
    assert total["pf3d"]["occlusion_accuracy"] is None and "kalman2d" not in total
    # eq. 6's parts: means over the vehicles that have them (older results carry none)
    assert passing["kcmk3d"]["pose_part_m"] == pytest.approx(1.4) and passing["kcmk3d"]["shape_part_m"] == 0.3
    assert turning["kcmk3d"]["pose_part_m"] is None and total["kcmk3d"]["pose_part_m"] == pytest.approx(1.4)


def test_markdown_has_the_paper_layout_and_says_nothing_without_3d_methods():
    md = table2_markdown(RESULTS)
    assert "| scenario " in md and "kcmk3d eq. 6 (m)" in md and "pf3d eq. 6 (m)" in md
    assert "| all scenarios | 3 " in md.replace("  ", " ")
    assert "| pose part (m) " in md and "| shape part (m) " in md
    assert table2_markdown([_result("turning", "kalman2d")]) == ""
    assert table2([_result("turning", "kalman2d")]) == {"methods": [], "rows": []}
