"""The 3-D model-based trackers of Lee, Lee, Hwang 2013 (``kcmk3d``) and its
particle-filter baseline (``pf3d``, after Zhang et al. 2010): the fitting side.

Modules (docs/kcmk3d.md):

- :mod:`.geometry` — batched projection of the 16-vertex model, visible edges
  (hidden-line test) and completely visible faces (kernels) for a population;
- :mod:`.fes` — the fitness evaluation score of a population against a frame;
- :mod:`.emna` — EMNA_global pose refinement, shape accumulation over a track, type;
- :mod:`.lifecycle` — births from blobs that a fitted model explains, merged-blob splits.
"""
from __future__ import annotations
