"""Step 6's per-frame refinement of one track (kcmk3d/refinement.py): the retry of a refused fit.
The refinement of a partly hidden track is tested through the method (test_method_keeping.py)."""
from __future__ import annotations

import numpy as np
import pytest

from synth.vehicle import Pose, preset
from tracker.methods.kcmk3d.emna import PoseRefineParams
from tracker.methods.kcmk3d.fes import FESParams, frame_features
from tracker.methods.kcmk3d.geometry import project_models
from tracker.methods.kcmk3d.refinement import refine_track_pose

from _frames import frame  # tests/tracker/kcmk3d/_frames.py


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_refused_fit_is_searched_once_more_with_the_retry_spread(seed):
    # the filter's spread has collapsed to 0.1 m while its prediction ran 1 m ahead: the local search
    # finds no edges and is refused; refine.retry_sigma_m searches once more, wide, and finds the car
    sedan = preset("sedan")
    X = np.array([-1.0, -1.8, 0.15])
    cam, img = frame(sedan, Pose(*X))
    F, P = frame_features(img), sedan.as_array()
    P_pred = np.diag([0.01, 0.01, 0.0004, 1.0, 1.0, 0.1])
    start = X + [1.0, 0.0, 0.0]
    uv, _ = project_models(cam, P, start)

    def refined(retry_sigma_m):
        return refine_track_pose(cam, F, P, start, P_pred, uv[0], start, None,
                                 PoseRefineParams(retry_sigma_m=retry_sigma_m), FESParams(),
                                 np.random.default_rng(seed))

    assert refined(0.0) is None  # the default: refused, no retry
    x = refined(1.0)
    assert x is not None and np.hypot(*(x[:2] - X[:2])) < 0.1 and abs(x[2] - X[2]) < 0.03, x
