"""The shape of Lee 2013's Table II from bench results: the average error per vehicle of
eq. 6 (metres, a sum over the 16 vertices) per scenario and 3-D method, pooled over every
vehicle of every scenario, split by the ground truth's occlusion state, with the
occlusion classifier's accuracy and the vehicle-type accuracy beside it.

Each bench result (:func:`tracker.eval.evaluate.evaluate` plus ``scenario`` and
``method``) carries ``vertex_error`` (None for a method without vertices),
``occlusion_confusion`` (None for a method that states no occlusion) and, where the
method states a vehicle type, ``type_accuracy``.
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from tabulate import tabulate

from ..track import OCCLUSION_STATES

__all__ = ["methods_3d", "table2", "table2_markdown"]

ALL = "all scenarios"


def _f(v: Any, digits: int = 3) -> str:
    return "–" if v is None else f"{v:.{digits}f}"


def methods_3d(results: Sequence[dict[str, Any]]) -> list[str]:
    """The methods, in order of first appearance, that wrote vertices in some result."""
    return list(dict.fromkeys(r["method"] for r in results if r.get("vertex_error")))


def _accuracy(value: Any) -> float | None:
    """A type accuracy given as a number or as ``{"accuracy": number, ...}``."""
    if isinstance(value, dict):
        value = value.get("accuracy")
    return float(value) if isinstance(value, (int, float)) else None


def table2(results: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Table II as data: ``{"methods": [...], "rows": [{"scenario", "vehicles",
    "<method>": {"mean_per_vehicle_m", "by_occlusion_m", "pose_part_m", "shape_part_m",
    "occlusion_accuracy", "type_accuracy"}}...]}``; the last row pools every vehicle of every
    scenario (the paper's overall figure: the mean over vehicles of each vehicle's mean error).
    ``pose_part_m`` / ``shape_part_m``: the mean over vehicles of eq. 6's pose and shape parts
    (:func:`tracker.eval.matching.vertex_error`; None where the results carry none)."""
    methods = methods_3d(results)
    scenarios = list(dict.fromkeys(r["scenario"] for r in results if r["method"] in methods))
    rows, pooled = [], {m: {"vehicles": [], "states": {s: [] for s in OCCLUSION_STATES}, "pose": [], "shape": []}
                        for m in methods}
    for scen in scenarios:
        row: dict[str, Any] = {"scenario": scen, "vehicles": 0}
        for r in results:
            if r["scenario"] != scen or r["method"] not in methods:
                continue
            v = r.get("vertex_error")
            occ = r.get("occlusion_confusion")
            pose = [e for e in ((v or {}).get("pose_part_by_vehicle_m") or {}).values() if e is not None]
            shape = [e for e in ((v or {}).get("shape_part_by_vehicle_m") or {}).values() if e is not None]
            row[r["method"]] = {
                "mean_per_vehicle_m": v["mean_per_vehicle_m"] if v else None,
                "by_occlusion_m": v["by_occlusion_m"] if v else {s: None for s in OCCLUSION_STATES},
                "pose_part_m": _mean(pose), "shape_part_m": _mean(shape),
                "occlusion_accuracy": occ["accuracy"] if occ else None,
                "type_accuracy": _accuracy(r.get("type_accuracy")),
            }
            if v:
                row["vehicles"] = max(row["vehicles"], v["vehicles"])
                pooled[r["method"]]["vehicles"] += list(v["by_vehicle_m"].values())
                pooled[r["method"]]["pose"] += pose
                pooled[r["method"]]["shape"] += shape
                for s, e in v["by_occlusion_m"].items():
                    if e is not None:
                        pooled[r["method"]]["states"][s].append(e)
        rows.append(row)
    total: dict[str, Any] = {"scenario": ALL, "vehicles": max((len(p["vehicles"]) for p in pooled.values()),
                                                              default=0)}
    for m, p in pooled.items():
        # per state: the mean over the scenarios' state means (each already a mean over its pairs)
        total[m] = {"mean_per_vehicle_m": float(np.mean(p["vehicles"])) if p["vehicles"] else None,
                    "by_occlusion_m": {s: (float(np.mean(e)) if e else None) for s, e in p["states"].items()},
                    "pose_part_m": _mean(p["pose"]), "shape_part_m": _mean(p["shape"]),
                    "occlusion_accuracy": _mean([row.get(m, {}).get("occlusion_accuracy") for row in rows]),
                    "type_accuracy": _mean([row.get(m, {}).get("type_accuracy") for row in rows])}
    return {"methods": methods, "rows": rows + [total] if rows else []}


def _mean(values: Sequence[float | None]) -> float | None:
    vals = [v for v in values if v is not None]
    return float(np.mean(vals)) if vals else None


def table2_markdown(results: Sequence[dict[str, Any]]) -> str:
    """Two GitHub-markdown tables: eq. 6 per scenario and method (the paper's Table II
    layout), then per method the error by occlusion state, its pose and shape parts and the
    two accuracies; '' when no method wrote vertices."""
    t = table2(results)
    if not t["methods"]:
        return ""
    ms = t["methods"]
    head = ["scenario", "vehicles", *(f"{m} eq. 6 (m)" for m in ms)]
    body = [[row["scenario"], str(row["vehicles"]),
             *(_f(row.get(m, {}).get("mean_per_vehicle_m")) for m in ms)] for row in t["rows"]]
    head2 = ["scenario", "method", *(f"eq. 6 {s} (m)" for s in OCCLUSION_STATES), "pose part (m)", "shape part (m)",
             "occlusion accuracy", "type accuracy"]
    body2 = [[row["scenario"], m, *(_f(row[m]["by_occlusion_m"].get(s)) for s in OCCLUSION_STATES),
              _f(row[m]["pose_part_m"]), _f(row[m]["shape_part_m"]),
              _f(row[m]["occlusion_accuracy"]), _f(row[m]["type_accuracy"])]
             for row in t["rows"] for m in ms if m in row]
    return "\n\n".join([tabulate(body, headers=head, tablefmt="github", disable_numparse=True),
                        tabulate(body2, headers=head2, tablefmt="github", disable_numparse=True)])
