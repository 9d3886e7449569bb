"""The bench report's pieces without a bench: the per-frame plot with many lines, and the
page's comparison of detection sources."""
import warnings

import numpy as np
import pytest
from PIL import Image

from tracker.eval.page import html_page, result_files
from tracker.eval.report import plot_per_frame

METHODS = ("kalman2d", "klt", "sort", "bytetrack", "ocsort", "norfair")
SOURCES = ("mog2", "oracle:none", "oracle:low", "oracle:medium", "oracle:high")


def _result(method: str, source: str, scenario: str = "s", hota: float = 0.5) -> dict:
    k = np.arange(20)
    return {"scenario": scenario, "method": method, "detections_source": source,
            "overall": {"HOTA": hota, "DetA": 0.5, "AssA": 0.5, "MOTA": 0.4, "IDF1": 0.6, "IDSW": 1, "Frag": 0},
            "by_occlusion": {"normal": {"recall": 0.9}, "partial": {"recall": 0.5, "IDSW": 0}, "total": {}},
            "reid_after_total_occlusion": {"reidentified": 0, "scored": 0}, "vertex_error": None, "fps": 100.0,
            "per_frame": {"mean_iou": list(0.5 + 0.02 * k), "gt_visible": [3] * 20, "matched": [2] * 20,
                          "vertex_error_m": []}}


def _bench_results() -> list[dict]:
    """The 32 results of one scenario at --detectors own,mog2,oracle:none…high with six methods."""
    return ([_result(m, "own") for m in METHODS[:2]]
            + [_result(m, s) for s in SOURCES for m in METHODS])


@pytest.mark.parametrize("n, ncol", [
    (2, 1),    # a plain bench: one legend column, the figure as before plus that column
    (32, 2),   # six methods on five detection sources and their own: two columns, a wider figure
])
def test_the_per_frame_plot_keeps_every_line_legible(tmp_path, n, ncol):
    path = tmp_path / "p.png"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # e.g. "tight_layout not applied"
        plot_per_frame(path, "s", _bench_results()[:n])
    width, height = Image.open(path).size
    assert width == round((9 + 1.7 * ncol) * 90) and height == round(2 * 2.4 * 90)


def test_the_page_compares_the_detection_sources():
    results = _bench_results()
    files = [result_files("s", r["method"] if r["detections_source"] == "own"
                          else f"{r['method']}+{r['detections_source'].replace(':', '-')}", True,
                          None if r["detections_source"] == "own"
                          else f"detections/s/{r['detections_source'].replace(':', '-')}") for r in results]
    page = html_page("Tracker bench", results, files, ["s"], "notes", {}, {},
                     plots=[("IDF1 against the oracle's noise level", "plots/idf1_vs_oracle_noise.png")])
    for text in ("Mean over the scenarios", "<th class='l'>mean HOTA</th>", "<th class='l'>mean IDF1</th>",
                 "Detections: mog2</h2>", "Detections: oracle:high</h2><p class='status'>The oracle: made from the ground truth",
                 "Each method&#x27;s own detector</h2>", "src='plots/idf1_vs_oracle_noise.png'",
                 "All figures", "<td class='l'>sort+oracle:low</td>",  # the full table names the source
                 "href='detections/s/oracle-low/detections.jsonl'", "href='detections/s/mog2/detect.json'",
                 "6 methods on 6 detection sources"):
        assert text in page, text
    assert page.count("<video") == 32


def test_a_page_of_own_detectors_only_has_no_comparison():
    results = [_result(m, "own") for m in METHODS[:2]]
    page = html_page("Tracker bench", results, [result_files("s", r["method"], False) for r in results], ["s"],
                     "notes", {}, {})
    assert "Mean over the scenarios" not in page and "All figures" not in page and "detection source" not in page
