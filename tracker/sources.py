"""Detection sources: what the bench's methods track (``tracker bench --detectors``).

A source is one of

- ``own`` — each method's own detector (kalman2d and klt run MOG2 inside, with
  their tracker feedback); methods with ``needs_detections`` (the anchors) skip it;
- a registered detector's name (``mog2``, plugins): ``tracker detect`` with its
  default parameters, tracked by every method with ``accepts_detections``;
- ``oracle:LEVEL`` — the oracle (an evaluation tool: degraded ground truth) at one
  of the seeded degradation levels of :data:`ORACLE_LEVELS`.

Sources are given comma-separated: ``own,mog2,oracle:low,oracle:medium,oracle:high``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

from .methods import ParamError

__all__ = ["DetectionSource", "ORACLE_LEVELS", "ORACLE_SEED", "parse_sources"]

#: The oracle's degradation levels (docs/evaluation.md "Bench"): σ of position and size noise
#: (fractions of the box size), probability of a miss, mean false positives per frame,
#: probability that touching vehicles merge, probability that a box is split.  "medium" is the
#: "noisy" oracle of docs/results.md's first comparison; "none" is the visible boxes exactly.
ORACLE_LEVELS: dict[str, dict[str, float]] = {
    "none": {"position_noise": 0.0, "scale_noise": 0.0, "miss": 0.0, "fp": 0.0, "merge": 0.0, "fragment": 0.0},
    "low": {"position_noise": 0.02, "scale_noise": 0.02, "miss": 0.02, "fp": 0.05, "merge": 0.1, "fragment": 0.01},
    "medium": {"position_noise": 0.05, "scale_noise": 0.05, "miss": 0.1, "fp": 0.2, "merge": 0.5, "fragment": 0.05},
    "high": {"position_noise": 0.1, "scale_noise": 0.1, "miss": 0.2, "fp": 0.5, "merge": 0.8, "fragment": 0.1},
}
#: The seed of every oracle level (the same on every scenario).
ORACLE_SEED = 1


@dataclass(frozen=True)
class DetectionSource:
    """One detection source of the bench.

    Attributes
    ----------
    name : as given (``own``, ``mog2``, ``oracle:medium``)
    detector : the registered detector that makes the detections; None for ``own``
    overrides : that detector's parameters (``tracker detect -p``)
    """

    name: str
    detector: str | None
    overrides: Mapping[str, Any] = field(default_factory=dict)

    @property
    def label(self) -> str:
        """The name as a file-name part (``oracle:medium`` → ``oracle-medium``)."""
        return self.name.replace(":", "-")

    @property
    def own(self) -> bool:
        return self.detector is None

    @property
    def oracle_level(self) -> str | None:
        """The level of an ``oracle:LEVEL`` source, else None."""
        return self.name.partition(":")[2] if self.detector == "oracle" and ":" in self.name else None

    def takes(self, method_cls: type) -> bool:
        """Whether a method (class) can run on this source."""
        return not method_cls.needs_detections if self.own else bool(method_cls.accepts_detections)


def parse_sources(spec: str | Sequence[str]) -> list[DetectionSource]:
    """Detection sources from ``"own,mog2,oracle:low"`` (or a list of such strings); duplicates
    are dropped.  An unknown detector or oracle level is a :class:`ParamError` naming it."""
    from .detectors import detector_names

    items = [spec] if isinstance(spec, str) else list(spec)
    names = [t.strip() for s in items for t in s.split(",") if t.strip()]
    if not names:
        raise ParamError("--detectors: expected a comma-separated list of detection sources, e.g. own,mog2,oracle:low")
    out: list[DetectionSource] = []
    for name in dict.fromkeys(names):
        det, sep, level = name.partition(":")
        if name == "own":
            out.append(DetectionSource(name, None))
        elif sep:
            if det != "oracle":
                raise ParamError(f"--detectors: {name!r}: only the oracle has levels (oracle:LEVEL)")
            if level not in ORACLE_LEVELS:
                raise ParamError(f"--detectors: {name!r}: unknown oracle level {level!r}; "
                                 f"levels: {', '.join(ORACLE_LEVELS)}")
            out.append(DetectionSource(name, "oracle", {**ORACLE_LEVELS[level], "seed": ORACLE_SEED}))
        elif det in detector_names():
            out.append(DetectionSource(name, det))
        else:
            raise ParamError(f"--detectors: unknown detection source {name!r}; expected own, a detector "
                             f"({', '.join(detector_names())}) or oracle:LEVEL ({', '.join(ORACLE_LEVELS)})")
    return out
