"""Renders for the plate tests: 640×480 (plates at 320×240 are half as long, below what
anything reads), cached like the scenario tests' (tests/_render_cache.py)."""
from __future__ import annotations

from pathlib import Path

import pytest

from _render_cache import cached_render

RESOLUTION = "640x480"


def render_640(name: str) -> Path:
    return cached_render(name, ["--resolution", RESOLUTION])


@pytest.fixture(scope="session")
def plate_runs():
    return render_640
