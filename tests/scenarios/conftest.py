"""Session fixtures for the scenario tests: short low-resolution renders of the
canonical scenarios (tests/_render_cache.py: made once with the synth CLI and cached), and
the trackers' outputs on them, made once per session.
"""
from __future__ import annotations

import os
from collections import Counter
from pathlib import Path

import pytest

from tracker.eval import match_frames, read_ground_truth
from tracker.io import Sequence, TrackFrame
from tracker.methods import create_method

from _render_cache import cached_render

#: test renders: small and short enough for a test suite
RESOLUTION = os.environ.get("SCENARIO_TEST_RESOLUTION", "320x240")


def render(name: str, duration_s: float | None = None, resolution: str | None = None) -> Path:
    """The cached render of scenario ``name`` at the test resolution, or at ``resolution``
    ("WxH": a test that needs another, e.g. the scenario's own; say why in the test)."""
    args = ["--resolution", resolution or RESOLUTION] + (["--duration", str(duration_s)] if duration_s else [])
    return cached_render(name, args)


class ScenarioRuns:
    """Renders and tracker outputs of the scenarios, each made once per session."""

    def __init__(self) -> None:
        self._runs: dict[tuple[str, str | None], Path] = {}
        self._tracks: dict[tuple, list[TrackFrame]] = {}

    @staticmethod
    def render(name: str, duration_s: float | None = None, resolution: str | None = None) -> Path:
        """A cached render not kept by the session (:func:`render`: e.g. a short one)."""
        return render(name, duration_s, resolution)

    def run_dir(self, name: str, resolution: str | None = None) -> Path:
        if (name, resolution) not in self._runs:
            self._runs[name, resolution] = render(name, resolution=resolution)
        return self._runs[name, resolution]

    def tracks(self, name: str, method: str, overrides: dict | None = None,
               resolution: str | None = None) -> list[TrackFrame]:
        """The method's tracks of the render (``overrides``: its parameters, as ``tracker run -p``);
        each frame's ``reid`` records kept where the method makes them."""
        key = (name, method, tuple(sorted((overrides or {}).items())), resolution)
        if key not in self._tracks:
            seq = Sequence(self.run_dir(name, resolution))
            m = create_method(method, seq.camera, seq.fps, overrides)
            self._tracks[key] = [TrackFrame(k, tuple(m.update(f)), m.take_reid_records()) for k, f in seq]
        return self._tracks[key]

    def ids_per_vehicle(self, name: str, method: str, overrides: dict | None = None,
                        resolution: str | None = None) -> dict[int, Counter]:
        """GT vehicle id → Counter of the track ids matched to it (IoU ≥ 0.5, per frame)."""
        gt = read_ground_truth(self.run_dir(name, resolution))
        frames = self.tracks(name, method, overrides, resolution)
        out: dict[int, Counter] = {}
        for g, tf, fm in zip(gt.frames, frames, match_frames(gt.frames, frames)):
            for row, ti in fm.pairs.items():
                out.setdefault(int(g.ids[row]), Counter())[tf.tracks[ti].id] += 1
        return out


@pytest.fixture(scope="session")
def scenario_runs() -> ScenarioRuns:
    return ScenarioRuns()
