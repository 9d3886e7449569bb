"""Methods compared across detection sources (``tracker bench --detectors``): one table per
source, a mean-over-scenarios summary, and IDF1 as a function of the oracle's noise level.

Each bench result carries ``scenario``, ``method`` and ``detections_source`` (the name of
its :class:`tracker.sources.DetectionSource`).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np
from tabulate import tabulate

__all__ = ["SOURCE_COLUMNS", "labelled", "ran_on_detections", "source_rows", "source_tables", "summary_rows",
           "summary_table", "plot_idf1_vs_noise"]

SOURCE_COLUMNS = ("scenario", "method", "HOTA", "MOTA", "IDF1", "IDSW")
_KEYS = ("HOTA", "MOTA", "IDF1", "IDSW")


def _f(v: Any) -> str:
    return "–" if v is None else (f"{v:.3f}" if isinstance(v, float) else str(v))


def _sources(results: Sequence[dict[str, Any]]) -> list[str]:
    return list(dict.fromkeys(r["detections_source"] for r in results))


def _source(r: dict[str, Any]) -> str:
    return r.get("detections_source", "own")


def ran_on_detections(results: Sequence[dict[str, Any]]) -> bool:
    """Whether any result tracked given detections (a source other than ``own``): the
    report then compares the sources."""
    return any(_source(r) != "own" for r in results)


def labelled(results: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Results whose ``method`` names the detections too (``sort+mog2``) when not the method's own."""
    return [r if _source(r) == "own" else {**r, "method": f"{r['method']}+{_source(r)}"} for r in results]


def source_rows(results: Sequence[dict[str, Any]]) -> list[tuple[str, list[int], list[list[str]]]]:
    """Per source, in order: (source, the indices of its results, their rows of
    :data:`SOURCE_COLUMNS` as text)."""
    out = []
    for src in _sources(results):
        idx = [i for i, r in enumerate(results) if r["detections_source"] == src]
        rows = [[results[i]["scenario"], results[i]["method"], *(_f(results[i]["overall"][k]) for k in _KEYS)]
                for i in idx]
        out.append((src, idx, rows))
    return out


def source_tables(results: Sequence[dict[str, Any]]) -> list[tuple[str, str]]:
    """(source, GitHub-markdown table of scenario, method, HOTA, MOTA, IDF1, IDSW) per source, in order."""
    return [(src, tabulate(rows, headers=SOURCE_COLUMNS, tablefmt="github", disable_numparse=True))
            for src, _, rows in source_rows(results)]


def summary_rows(results: Sequence[dict[str, Any]], key: str = "HOTA") -> tuple[list[str], list[list[str]]]:
    """(headers, rows) of the mean of ``key`` over the scenarios, method × source (a source a
    method did not run on: –)."""
    sources = _sources(results)
    methods = list(dict.fromkeys(r["method"] for r in results))
    rows = []
    for m in methods:
        row = [m]
        for s in sources:
            v = [r["overall"][key] for r in results if r["method"] == m and r["detections_source"] == s]
            row.append(_f(float(np.mean(v))) if v else "–")
        rows.append(row)
    return [f"mean {key}", *sources], rows


def summary_table(results: Sequence[dict[str, Any]], key: str = "HOTA") -> str:
    """Mean of ``key`` over the scenarios, method × source (a source a method did not run on: –)."""
    headers, rows = summary_rows(results, key)
    return tabulate(rows, headers=headers, tablefmt="github", disable_numparse=True)


def plot_idf1_vs_noise(path: Path, results: Sequence[dict[str, Any]], levels: Sequence[str]) -> bool:
    """Plot each method's IDF1 (mean over scenarios, and each scenario faintly) against the oracle
    level (``oracle:LEVEL`` sources, in the order of ``levels``); False (nothing written) when
    fewer than two levels were run."""
    run = [lv for lv in levels if any(r["detections_source"] == f"oracle:{lv}" for r in results)]
    if len(run) < 2:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    x = np.arange(len(run))
    methods = list(dict.fromkeys(r["method"] for r in results if r["detections_source"].startswith("oracle:")))
    for i, m in enumerate(methods):
        colour = f"C{i % 10}"
        by = {lv: {r["scenario"]: r["overall"]["IDF1"] for r in results
                   if r["method"] == m and r["detections_source"] == f"oracle:{lv}"} for lv in run}
        for scen in dict.fromkeys(s for d in by.values() for s in d):
            ax.plot(x, [by[lv].get(scen, np.nan) for lv in run], color=colour, alpha=0.15, lw=0.8)
        ax.plot(x, [np.mean(list(by[lv].values())) if by[lv] else np.nan for lv in run], color=colour, lw=2,
                marker="o", label=m)
    ax.set_xticks(x, [f"oracle:{lv}" for lv in run])
    ax.set_ylim(0, 1)
    ax.set_ylabel("IDF1 (mean over scenarios; faint: each)")
    ax.set_xlabel("oracle detection noise level")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True
