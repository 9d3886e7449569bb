"""Fixtures of the synth tests: the GL platform, probed once per session."""
from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def gl_platform() -> str:
    """The OpenGL platform renders use ("egl" or "osmesa"); skips the test, with what
    to install, where none works.  Probed in a subprocess (no GL state here)."""
    from synth.gl import GLUnavailableError, select_platform

    try:
        return select_platform(None)
    except GLUnavailableError as exc:
        pytest.skip(f"no OpenGL platform: {exc}")
