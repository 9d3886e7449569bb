"""``oracle``: an EVALUATION TOOL, not a detector — ground-truth visible boxes,
degraded in controlled, seeded ways.

It reads the run's ``ground_truth.jsonl`` (which no tracker may see), so a
tracker fed its detections is scored on association given detections of a
known quality, apart from detection itself.  Every output made from it says
so (``uses_ground_truth`` in detect.json, run.json and metrics.json).

Per frame k, from the vehicles with a visible box (``bbox_visible``, and a
``visible_fraction`` of at least ``min_visible_fraction``), in this order:

1. **merge**: every pair of touching or overlapping boxes (closer than
   ``touch_px`` on both axes) is merged with probability ``merge``; merged
   pairs chain (a vehicle merged with two neighbours gives one box of three):
   the box is the union;
2. **miss**: each box is dropped with probability ``miss``;
3. **fragment**: each box left is split in two with probability ``fragment``,
   across its longer side at a cut drawn uniformly in [0.35, 0.65] of it;
4. **noise**: each box's centre moves by (N(0, σ_p)·w, N(0, σ_p)·h) and its
   size is scaled by (1 + N(0, σ_s)) per axis (at least 0.2), σ_p =
   ``position_noise``, σ_s = ``scale_noise`` (fractions of the box size); the box
   is then clipped to the image;
5. **false positives**: Poisson(``fp``) boxes per frame, each the size of a
   random visible ground-truth box of the sequence, rescaled by the road's
   image scale (:func:`tracker.detect.pixels_per_metre`) to a foot row drawn
   uniformly between the lowest and highest foot rows of the ground truth, at
   a uniform column, inside the image.

Randomness: each step of frame k draws from its own generator
``numpy.random.default_rng([seed, k, step])``, so the same seed gives the same
detections, frames are independent of each other, and raising one rate with
the same seed only adds to that degradation (the draws are the same; u < p
holds for more of them).  Scores are 1 (they carry no information).  Each
detection records the ground-truth ids it came from (``gt_ids``: two or more
for a merge, none for a false positive) and whether it is a fragment.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from synth.camera import Camera

from ..detect import pixels_per_metre
from ..detections import FrameDetections
from ..eval.groundtruth import read_ground_truth
from . import register
from .base import Detector, ParamError

__all__ = ["OracleDetector", "OracleParams"]

_MERGE, _MISS, _FRAGMENT, _NOISE, _FP = range(5)


@dataclass(frozen=True)
class OracleParams:
    """Parameters of ``oracle`` (all zero: the ground truth's visible boxes exactly).

    Attributes
    ----------
    position_noise : σ of the box centre's shift, as a fraction of the box's width / height
    scale_noise : σ of the relative change of the box's width and height
    miss : probability that a box is not detected
    fp : mean number of false-positive boxes per frame (Poisson)
    merge : probability that two touching or overlapping vehicles' boxes are merged into one
    fragment : probability that a box is split in two
    touch_px : boxes closer than this (pixels, on both axes) touch
    min_visible_fraction : vehicles less visible than this are never detected
    seed : the seed of every draw (docs/conventions.md: explicit randomness)
    """

    position_noise: float = 0.0
    scale_noise: float = 0.0
    miss: float = 0.0
    fp: float = 0.0
    merge: float = 0.0
    fragment: float = 0.0
    touch_px: float = 1.0
    min_visible_fraction: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("miss", "merge", "fragment", "min_visible_fraction"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0 <= v <= 1):
                raise ValueError(f"oracle {name!r}: expected a probability in [0, 1], found {v!r}")
        for name in ("position_noise", "scale_noise", "fp", "touch_px"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v >= 0):
                raise ValueError(f"oracle {name!r}: expected a finite number ≥ 0, found {v!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ValueError(f"oracle 'seed': expected a whole number ≥ 0, found {self.seed!r}")


class OracleDetector(Detector):
    name = "oracle"
    summary = ("EVALUATION TOOL, reads the ground truth: its visible boxes with seeded noise, misses, "
               "false positives, merges, fragments")
    Params = OracleParams
    needs_video = False
    uses_ground_truth = True

    def __init__(self, camera: Camera, fps: float, params: OracleParams | None = None, run_dir=None):
        super().__init__(camera, fps, params, run_dir)
        if self.run_dir is None:
            raise ParamError("oracle: needs the run directory (it reads ground_truth.jsonl)")
        self._gt = read_ground_truth(self.run_dir)
        W, H = camera.width, camera.height
        ppm = pixels_per_metre(camera, np.arange(H, dtype=float))
        self._ppm_row = np.where(np.isfinite(ppm) & (ppm > 0), ppm, np.nan)
        # the pool of false-positive sizes: every visible box of the sequence, (w, h, foot row)
        boxes = np.concatenate([g.bbox_visible for g in self._gt.frames]) if len(self._gt) else np.zeros((0, 4))
        boxes = boxes[np.all(np.isfinite(boxes), axis=1)]
        self._pool = np.column_stack([boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1], boxes[:, 3] - 0.5])
        if not len(self._pool):
            self._pool = np.array([[W / 8, H / 8, H - 1.0]])

    def n_frames(self) -> int:
        return len(self._gt)

    def _rng(self, frame: int, step: int) -> np.random.Generator:
        return np.random.default_rng([int(self.params.seed), frame, step])

    def detect(self, frame: int, frame_bgr: np.ndarray | None = None) -> FrameDetections:
        """See :meth:`Detector.detect`; ``frame_bgr`` is not used (the boxes come from the ground truth)."""
        P = self.params
        W, H = self.camera.width, self.camera.height
        if not 0 <= frame < len(self._gt):
            raise ParamError(f"oracle: frame {frame} is not in {self._gt.path} ({len(self._gt)} frames)")
        g = self._gt.frames[frame]
        ok = np.all(np.isfinite(g.bbox_visible), axis=1) & ~(g.visible_fraction < P.min_visible_fraction)
        box, ids = g.bbox_visible[ok], g.ids[ok]
        n = len(box)

        # 1. merges: touching pairs (gap < touch_px on both axes), each kept with probability `merge`
        t = P.touch_px
        touch = ((box[:, None, 0] - t <= box[None, :, 2]) & (box[None, :, 0] - t <= box[:, None, 2])
                 & (box[:, None, 1] - t <= box[None, :, 3]) & (box[None, :, 1] - t <= box[:, None, 3]))
        u = self._rng(frame, _MERGE).random((n, n))
        i, j = np.nonzero(np.triu(touch, 1) & (u < P.merge))
        _, comp = connected_components(coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n)), directed=False)
        n_c = int(comp.max()) + 1 if n else 0
        mbox = np.empty((n_c, 4))
        mbox[:, :2], mbox[:, 2:] = np.inf, -np.inf
        np.minimum.at(mbox[:, 0], comp, box[:, 0])
        np.minimum.at(mbox[:, 1], comp, box[:, 1])
        np.maximum.at(mbox[:, 2], comp, box[:, 2])
        np.maximum.at(mbox[:, 3], comp, box[:, 3])
        mids = [tuple(int(v) for v in ids[comp == c]) for c in range(n_c)]

        # 2. misses
        kept = self._rng(frame, _MISS).random(n_c) >= P.miss
        mbox, mids = mbox[kept], [m for m, k in zip(mids, kept) if k]

        # 3. fragments: split across the longer side at a cut c ∈ U(0.35, 0.65)
        rng = self._rng(frame, _FRAGMENT)
        u, cut = rng.random(len(mbox)), rng.uniform(0.35, 0.65, len(mbox))
        split = u < P.fragment
        w, h = mbox[:, 2] - mbox[:, 0], mbox[:, 3] - mbox[:, 1]
        wide = w >= h
        a, b = mbox[split].copy(), mbox[split].copy()
        xc = mbox[split, 0] + cut[split] * w[split]
        yc = mbox[split, 1] + cut[split] * h[split]
        a[:, 2] = np.where(wide[split], xc, a[:, 2])
        b[:, 0] = np.where(wide[split], xc, b[:, 0])
        a[:, 3] = np.where(wide[split], a[:, 3], yc)
        b[:, 1] = np.where(wide[split], b[:, 1], yc)
        fbox = np.concatenate([mbox[~split], a, b])
        fids = [m for m, s in zip(mids, split) if not s] + [m for m, s in zip(mids, split) if s] * 2
        frag = np.concatenate([np.zeros(int((~split).sum()), bool), np.ones(2 * int(split.sum()), bool)])

        # 4. noise: x' = x + δ ∓ (s − 1)·w/2, δ ~ N(0, σ_p)·w, s ~ max(0.2, 1 + N(0, σ_s))  (exact at σ = 0)
        rng = self._rng(frame, _NOISE)
        m = len(fbox)
        z_pos, z_scale = rng.standard_normal((m, 2)), rng.standard_normal((m, 2))
        size = np.column_stack([fbox[:, 2] - fbox[:, 0], fbox[:, 3] - fbox[:, 1]])
        shift = P.position_noise * z_pos * size
        grow = (np.maximum(0.2, 1.0 + P.scale_noise * z_scale) - 1.0) * size / 2
        nbox = fbox + np.column_stack([shift - grow, shift + grow])

        # 5. false positives: Poisson(fp) boxes of a pool box's size, rescaled to a random foot row
        rng = self._rng(frame, _FP)
        k = int(rng.poisson(P.fp)) if P.fp > 0 else 0
        pick = self._pool[rng.integers(0, len(self._pool), k)]
        v_lo, v_hi = self._pool[:, 2].min(), self._pool[:, 2].max()
        v_new = rng.uniform(v_lo, v_hi, k) if v_hi > v_lo else np.full(k, v_lo)
        rows = lambda v: np.clip(np.round(v).astype(int), 0, H - 1)  # noqa: E731
        scale = self._ppm_row[rows(v_new)] / self._ppm_row[rows(pick[:, 2])]
        scale = np.where(np.isfinite(scale) & (scale > 0), scale, 1.0)
        fw, fh = np.minimum(pick[:, 0] * scale, W), np.minimum(pick[:, 1] * scale, H)
        y2 = np.clip(v_new + 0.5, fh - 0.5, H - 0.5)
        x1 = rng.uniform(0, 1, k) * (W - fw) - 0.5
        fpbox = np.column_stack([x1, y2 - fh, x1 + fw, y2])

        allbox = np.concatenate([nbox, fpbox])
        allids = fids + [()] * k
        allfrag = np.concatenate([frag, np.zeros(k, bool)])
        allbox = np.column_stack([np.clip(allbox[:, 0], -0.5, W - 0.5), np.clip(allbox[:, 1], -0.5, H - 0.5),
                                  np.clip(allbox[:, 2], -0.5, W - 0.5), np.clip(allbox[:, 3], -0.5, H - 0.5)])
        good = (allbox[:, 2] - allbox[:, 0] >= 1.0) & (allbox[:, 3] - allbox[:, 1] >= 1.0)
        order = [q for q in np.lexsort((allbox[:, 1], allbox[:, 0])).tolist() if good[q]]  # reveals nothing
        return FrameDetections(frame, allbox[order], np.ones(len(order)), tuple(allids[q] for q in order),
                               allfrag[order])


register(OracleDetector)
