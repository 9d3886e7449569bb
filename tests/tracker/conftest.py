"""Shared fixtures: small synthetic run directories drawn once per session."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from _synthetic_run import SynthVehicle, Wall, make_run  # noqa: E402


@pytest.fixture(scope="session")
def passing_run(tmp_path_factory) -> Path:
    """Two vehicles in opposite directions on two lanes; their blobs merge while they pass,
    and the near one goes partly behind a low wall."""
    return make_run(tmp_path_factory.mktemp("passing"), [
        SynthVehicle(1, -25.0, -2.0, 0.0, 10.0, color_bgr=(40, 40, 200)),
        SynthVehicle(2, 20.0, 2.0, math.pi, 8.0, color_bgr=(200, 60, 30)),
    ], n_frames=40, walls=(Wall(-3.0, -6.0, 3.0, -6.0, 2.5),))


@pytest.fixture(scope="session")
def hidden_run(tmp_path_factory) -> Path:
    """One vehicle that drives behind a tall wall (total occlusion) and out again."""
    return make_run(tmp_path_factory.mktemp("hidden"), [
        SynthVehicle(1, -22.0, -2.0, 0.0, 10.0, color_bgr=(40, 160, 40)),
    ], n_frames=45, walls=(Wall(-4.0, -6.0, 4.0, -6.0, 6.0),))


@pytest.fixture(scope="session")
def overtaking_run(tmp_path_factory) -> Path:
    """A van in the near lane overtakes a slower sedan in the far lane: their blobs merge for
    about 2 s, the van hiding up to 94 % of the sedan, then separate.  Both enter after the first
    frame, so neither leaves a ghost in the background model."""
    return make_run(tmp_path_factory.mktemp("overtaking"), [
        SynthVehicle(1, -20.0, -2.0, 0.0, 9.0, type="van", color_bgr=(220, 220, 220), t_start=0.2),
        SynthVehicle(2, -10.0, 2.0, 0.0, 4.5, color_bgr=(200, 60, 30), t_start=0.2),
    ], n_frames=60)
