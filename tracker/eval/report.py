"""Bench report pieces: the comparison table, per-frame error plots (matplotlib,
Agg) and overlay videos of tracks against ground truth (the page: :mod:`.page`)."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import cv2
import numpy as np
from tabulate import tabulate

from synth.run import VideoWriter

from ..io import Sequence as VideoSequence
from ..io import TrackFrame
from ..track import OCCLUSION_STATES
from .groundtruth import GroundTruth

__all__ = ["TABLE_COLUMNS", "table_rows", "markdown_table", "plot_per_frame", "overlay_video"]

TABLE_COLUMNS = ("scenario", "method", "HOTA", "DetA", "AssA", "MOTA", "IDF1", "IDSW", "Frag",
                 "recall normal", "recall partial", "recall total (amodal)", "IDSW partial",
                 "re-id after total", "eq.6 error (m)", "fps")


def _f(v: Any, digits: int = 3) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


def table_rows(results: Sequence[dict[str, Any]]) -> list[list[str]]:
    rows = []
    for r in results:
        o, b = r["overall"], r["by_occlusion"]
        reid = r["reid_after_total_occlusion"]
        reid_s = f"{reid['reidentified']}/{reid['scored']}" if reid["scored"] else "–"
        v = r["vertex_error"]
        rows.append([r["scenario"], r["method"], _f(o["HOTA"]), _f(o["DetA"]), _f(o["AssA"]), _f(o["MOTA"]),
                     _f(o["IDF1"]), _f(o["IDSW"]), _f(o["Frag"]),
                     _f(b["normal"].get("recall")), _f(b["partial"].get("recall")), _f(b["total"].get("recall")),
                     _f(b["partial"].get("IDSW")), reid_s, _f(v["mean_per_vehicle_m"]) if v else "–",
                     _f(r.get("fps"), 1)])
    return rows


def markdown_table(results: Sequence[dict[str, Any]]) -> str:
    return tabulate(table_rows(results), headers=TABLE_COLUMNS, tablefmt="github")


def plot_per_frame(path: Path, scenario: str, results: Sequence[dict[str, Any]]) -> None:
    """Per-frame box error (1 − mean IoU of matched vehicles), unmatched visible
    vehicles, and eq. 6 vertex error where a method has it, one line per result.

    ``results`` as evaluated (``method``, and ``detections_source`` where the bench ran
    on several): a line is labelled ``METHOD`` or ``METHOD+SOURCE``, coloured by method
    and dashed by source, so some thirty lines stay apart; the legend sits beside the
    axes, in as many columns as it needs, and the figure grows with it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    has_3d = any(r["per_frame"]["vertex_error_m"] for r in results)
    n = 3 if has_3d else 2
    methods = list(dict.fromkeys(r["method"] for r in results))
    sources = list(dict.fromkeys(r.get("detections_source", "own") for r in results))
    styles = ("-", "--", ":", "-.", (0, (5, 1, 1, 1)), (0, (1, 3)))
    cmap = plt.get_cmap("tab10" if len(methods) <= 10 else "tab20")
    height = 2.4 * n
    rows_per_col = max(4, int(height * 72 / (7 * 1.8)))  # legend rows of 7-pt text (with spacing) in the height
    ncol = -(-len(results) // rows_per_col)
    # the axes keep 9 in; each legend column adds ~1.7 in
    fig, axes = plt.subplots(n, 1, figsize=(9 + 1.7 * ncol, height), sharex=True, layout="constrained")
    for r in results:
        pf = r["per_frame"]
        src = r.get("detections_source", "own")
        label = r["method"] if src == "own" else f"{r['method']}+{src}"
        style = {"color": cmap(methods.index(r["method"]) % cmap.N), "ls": styles[sources.index(src) % len(styles)],
                 "lw": 1, "label": label}
        k = np.arange(len(pf["mean_iou"]))
        err = np.array([1 - v if v is not None else np.nan for v in pf["mean_iou"]])
        axes[0].plot(k, err, **style)
        missed = np.array(pf["gt_visible"]) - np.array(pf["matched"])
        axes[1].plot(k, missed, **style)
        if has_3d and pf["vertex_error_m"]:
            axes[2].plot(k, [v if v is not None else np.nan for v in pf["vertex_error_m"]], **style)
    axes[0].set_ylabel("1 − IoU")
    axes[1].set_ylabel("visible, unmatched")
    if has_3d:
        axes[2].set_ylabel("eq. 6 (m)")
    axes[-1].set_xlabel("frame")
    axes[0].set_title(scenario)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right upper", fontsize=7, ncol=ncol, frameon=False)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _colour(i: int) -> tuple[int, int, int]:
    hue = (i * 47) % 180
    bgr = cv2.cvtColor(np.uint8([[[hue, 220, 255]]]), cv2.COLOR_HSV2BGR)[0, 0]
    return int(bgr[0]), int(bgr[1]), int(bgr[2])


def overlay_video(path: Path, run_dir: Path, gt: GroundTruth, tracks: Sequence[TrackFrame]) -> None:
    """The video with ground truth (white: visible box, grey: amodal box of a totally
    occluded vehicle) and tracks (coloured by id, labelled) drawn on each frame."""
    seq = VideoSequence(run_dir)
    total = OCCLUSION_STATES.index("total")
    width, height = seq.size
    with VideoWriter(path, width, height, seq.fps, crf=23, channel_order="bgr", crop_to_even=True,
                     faststart=True) as out:
        for (k, frame), g, tf in zip(seq, gt.frames, tracks):
            img = frame.copy()
            for row in range(len(g.ids)):
                if g.occlusion[row] == total:
                    b = g.bbox_amodal[row]
                    colour = (128, 128, 128)
                else:
                    b = g.bbox_visible[row]
                    colour = (255, 255, 255)
                if np.all(np.isfinite(b)):
                    cv2.rectangle(img, (int(b[0]), int(b[1])), (int(b[2]) - 1, int(b[3]) - 1), colour, 1)
                    cv2.putText(img, f"g{g.ids[row]}", (int(b[0]), int(b[3]) + 10), cv2.FONT_HERSHEY_SIMPLEX, 0.35,
                                colour, 1, cv2.LINE_AA)
            for t in tf.tracks:
                c = _colour(t.id)
                x1, y1, x2, y2 = (int(round(v)) for v in t.bbox)
                cv2.rectangle(img, (x1, y1), (x2 - 1, y2 - 1), c, 2)
                label = f"{t.id}" + (f" {t.occlusion}" if t.occlusion else "")
                cv2.putText(img, label, (x1, max(10, y1 - 3)), cv2.FONT_HERSHEY_SIMPLEX, 0.45, c, 1, cv2.LINE_AA)
            cv2.putText(img, f"frame {k}", (5, 15), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 255, 255), 1, cv2.LINE_AA)
            out.write(img)
