"""Gating, Hungarian assignment and the track life-cycle shared by the methods.

Life-cycle (SORT / DeepSORT style)::

    birth (tentative) ──n_init hits in a row──▶ confirmed ──miss──▶ coasting
        │ a miss                                   ▲   hit │  more than max_age misses
        ▼                                          └───────┘          ▼
     deleted                                                       deleted

Ids are handed out by an :class:`IdCounter` owned by one tracker instance, at
confirmation, so confirmed ids run 1, 2, 3 … with no gaps from tentatives.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from .boxes import box_iou, box_overlap_fraction  # re-exported: they were defined here first

__all__ = ["assign", "box_iou", "box_overlap_fraction", "IdCounter", "LifeCycle", "LifeCycleParams", "GATE_CHI2_2DOF_99"]

#: χ²(2 dof) 99 % quantile: the usual gate on a 2-D Mahalanobis distance².
GATE_CHI2_2DOF_99 = 9.2103


def assign(cost: np.ndarray, gate: float) -> tuple[list[tuple[int, int]], list[int], list[int]]:
    """Minimum-cost one-to-one assignment of rows (tracks) to columns (detections).

    Pairs whose cost exceeds ``gate`` (or is not finite) are never matched.

    Returns
    -------
    matches : list of (row, col) pairs, sorted by row
    unmatched_rows, unmatched_cols : sorted lists
    """
    cost = np.asarray(cost, dtype=np.float64)
    n_r, n_c = cost.shape
    if n_r == 0 or n_c == 0:
        return [], list(range(n_r)), list(range(n_c))
    allowed = np.isfinite(cost) & (cost <= gate)
    # forbidden pairs get a cost no allowed solution would pay
    big = (np.abs(cost[allowed]).sum() if allowed.any() else 0.0) + gate + 1.0
    rows, cols = linear_sum_assignment(np.where(allowed, cost, big))
    matches = [(int(r), int(c)) for r, c in zip(rows, cols) if allowed[r, c]]
    mr = {r for r, _ in matches}
    mc = {c for _, c in matches}
    return matches, [r for r in range(n_r) if r not in mr], [c for c in range(n_c) if c not in mc]


class IdCounter:
    """Track ids of one tracker instance: 1, 2, 3 …"""

    def __init__(self) -> None:
        self._last = 0

    def next(self) -> int:
        self._last += 1
        return self._last


@dataclass(frozen=True)
class LifeCycleParams:
    """When a track is confirmed, kept coasting, and deleted.

    Attributes
    ----------
    n_init : consecutive hits that confirm a tentative track
    max_age : misses in a row after which a confirmed track is deleted
    """

    n_init: int = 3
    max_age: int = 10

    def __post_init__(self) -> None:
        if int(self.n_init) < 1:
            raise ValueError(f"life-cycle 'n_init': expected ≥ 1, found {self.n_init!r}")
        if int(self.max_age) < 0:
            raise ValueError(f"life-cycle 'max_age': expected ≥ 0, found {self.max_age!r}")


@dataclass
class LifeCycle:
    """The counters of one track and the rules that move it between states.

    ``id`` is 0 while tentative and set from the tracker's :class:`IdCounter`
    on confirmation.
    """

    params: LifeCycleParams
    hits: int = 1
    misses: int = 0
    age: int = 1
    id: int = 0
    held: int = 0

    @property
    def confirmed(self) -> bool:
        return self.id > 0

    def hit(self, ids: IdCounter, may_confirm: bool = True) -> None:
        """The track was matched this frame.  ``may_confirm=False`` holds a tentative
        track back even after ``n_init`` hits (e.g. a blob that has not moved yet may be
        the ghost of a vehicle that was in the first frame)."""
        self.hits += 1
        self.misses = 0
        self.held = 0
        self.age += 1
        if not self.confirmed and self.hits >= self.params.n_init and may_confirm:
            self.id = ids.next()

    def hold(self) -> None:
        """A confirmed track found no detection but is believed to be standing still
        (a stopped vehicle fades into the background model): it neither ages towards
        deletion nor is it a miss.  The method bounds how long it holds."""
        self.age += 1
        self.held += 1

    def miss(self) -> None:
        """The track found no detection this frame."""
        self.misses += 1
        self.age += 1
        if not self.confirmed:
            self.hits = 0

    @property
    def dead(self) -> bool:
        """Delete: a tentative track missed, or a confirmed one missed more than ``max_age`` in a row."""
        if not self.confirmed:
            return self.misses > 0
        return self.misses > self.params.max_age
