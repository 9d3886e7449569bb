"""Table I of Lee 2013: the similarity matrix of N plates against themselves ~20 frames later.

Row i is plate i's second view (the paper's 01', 02', …), column j plate j's
first view; M[i, j] = similarity of the second view of i, aligned onto the
first view of j, to that first view.  Scored by

* rank-1 identification rate: the fraction of rows whose largest entry is the
  diagonal one;
* the margin of row i: M[i, i] − max_{j ≠ i} M[i, j] (> 0: row i identified
  with room to spare); the worst row's margin is the table's.

Methods (columns of the report):

* ``lss`` — s_ssd after resolution matching, ECC alignment, layout
  removal (μ the mean field of the N first views, no identities used) and
  distinctiveness weighting: the descriptor of record;
* ``lss_raw`` — s_ssd without alignment, layout removal or weighting (the paper's form);
* ``ncc`` — plain normalised cross-correlation of the plates after the same
  resolution matching and alignment (the baseline).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from .similarity import LayoutModel, PlateMatchParams, align_plate, match_resolution, plate_field, s_ncc, s_ssd

__all__ = ["METHODS", "SimilarityTable", "similarity_table", "table_markdown"]

METHODS: tuple[str, ...] = ("lss", "lss_raw", "ncc")


@dataclass(frozen=True, eq=False)
class SimilarityTable:
    """``matrix`` (N, N): rows second views, columns first views, of ``labels``."""

    method: str
    labels: tuple[str, ...]
    matrix: np.ndarray

    @property
    def margins(self) -> np.ndarray:
        """(N,) M[i, i] − max_{j≠i} M[i, j]."""
        M = self.matrix
        off = np.where(np.eye(len(M), dtype=bool), -np.inf, M)
        return np.diag(M) - off.max(axis=1)

    @property
    def rank1(self) -> float:
        """Fraction of rows whose largest entry is the diagonal one."""
        return float(np.mean(np.argmax(self.matrix, axis=1) == np.arange(len(self.matrix))))

    def to_json_dict(self) -> dict:
        m = self.margins
        return {"method": self.method, "labels": list(self.labels), "rows": "second views", "columns": "first views",
                "matrix": np.round(self.matrix, 4).tolist(), "rank1": self.rank1,
                "margins": np.round(m, 4).tolist(), "worst_margin": float(m.min()),
                "diagonal_mean": float(np.diag(self.matrix).mean()),
                "off_diagonal_max": float(self.matrix[~np.eye(len(m), dtype=bool)].max())}


def similarity_table(pairs: Mapping[str, tuple[np.ndarray, np.ndarray]], method: str,
                     params: PlateMatchParams = PlateMatchParams(),
                     lengths: Mapping[str, tuple[float, float]] | None = None) -> SimilarityTable:
    """Table I of ``pairs`` = {label: (first-view canvas, second-view canvas)} under ``method``;
    ``lengths`` {label: (first, second) plate length px} enables resolution matching
    (not for ``lss_raw``, the paper's form)."""
    if method not in METHODS:
        raise ValueError(f"method: expected one of {', '.join(METHODS)}, found {method!r}")
    if len(pairs) < 2:
        raise ValueError(f"pairs: Table I needs at least 2 plates, found {len(pairs)}")
    labels = tuple(pairs)
    first = [pairs[k][0] for k in labels]
    second = [pairs[k][1] for k in labels]
    n = len(labels)
    M = np.empty((n, n))
    L = [lengths[k] if lengths is not None else (0.0, 0.0) for k in labels]
    p = params if method != "lss_raw" else PlateMatchParams(params.canvas, params.selfsim, params.step_px,
                                                            align=False, resolution_kappa=0.0)
    fields_first = [plate_field(f, p) for f in first]
    layout = LayoutModel.from_fields(fields_first) if method == "lss" else None
    for i in range(n):  # N² plate comparisons (not pixels)
        for j in range(n):
            a, b = match_resolution(first[j], L[j][0], second[i], L[i][1], p)
            b = align_plate(a, b, p)
            if method == "ncc":
                M[i, j] = s_ncc(a, b, p.canvas)
            else:  # the first view's field is recomputed only where resolution matching blurred it
                fa = fields_first[j] if a is first[j] else plate_field(a, p)
                M[i, j] = s_ssd(fa, plate_field(b, p), layout, weighted=method == "lss")
    return SimilarityTable(method, labels, M)


def table_markdown(table: SimilarityTable, title: str = "") -> str:
    """The paper's layout: a header of first views, one row per second view, the diagonal in bold."""
    labels = table.labels
    lines = [f"### {title or table.method}", "",
             "| | " + " | ".join(labels) + " | margin |", "|---|" + "---|" * (len(labels) + 1)]
    for i, row in enumerate(table.matrix):
        cells = [f"**{v:.3f}**" if i == j else f"{v:.3f}" for j, v in enumerate(row)]
        lines.append(f"| {labels[i]}' | " + " | ".join(cells) + f" | {table.margins[i]:+.3f} |")
    lines += ["", f"rank-1 {table.rank1:.0%} · worst margin {table.margins.min():+.3f} · "
              f"diagonal mean {np.diag(table.matrix).mean():.3f} · "
              f"largest off-diagonal {table.matrix[~np.eye(len(labels), dtype=bool)].max():.3f}", ""]
    return "\n".join(lines)


def summary_rows(tables: Sequence[SimilarityTable], mode: str) -> list[str]:
    """Markdown rows ``| mode | method | rank-1 | worst margin |`` of several tables."""
    return [f"| {mode} | {t.method} | {t.rank1:.0%} | {t.margins.min():+.3f} |" for t in tables]
