"""Choosing the OpenGL platform (EGL or OSMesa) before anything imports OpenGL.

PyOpenGL fixes its platform (``PYOPENGL_PLATFORM``) when ``OpenGL`` is first
imported, so the platform is chosen *before* that import.  Whether a platform works
is probed in a fresh interpreter (``subprocess``, i.e. fork + exec: no GL state is
ever inherited), so a failed probe cannot poison this process for the other
platform.  This module itself never imports OpenGL.
"""
from __future__ import annotations

import os
import subprocess
import sys

__all__ = ["PLATFORMS", "INSTALL_HINTS", "GLUnavailableError", "probe_platform", "select_platform"]

#: The headless platforms supported, in order of preference.
PLATFORMS: tuple[str, ...] = ("egl", "osmesa")

#: What to install (Debian/Ubuntu) when a platform does not work.
INSTALL_HINTS: dict[str, str] = {
    "egl": "apt-get install libegl1 libgl1-mesa-dri (Mesa's software EGL), or a GPU driver with EGL",
    "osmesa": "apt-get install libosmesa6",
}

_PROBE_TIMEOUT_S = 120.0

# A whole render of an empty scene, in a fresh interpreter with the platform forced.
_PROBE_SCRIPT = r"""
import os, sys
import numpy as np
if not hasattr(np, "infty"):
    np.infty = np.inf
import pyrender
r = pyrender.OffscreenRenderer(8, 8)
s = pyrender.Scene(bg_color=[0.0, 0.0, 0.0, 1.0])
s.add(pyrender.IntrinsicsCamera(8.0, 8.0, 4.0, 4.0))
color, depth = r.render(s)
assert color.shape == (8, 8, 3), color.shape
r.delete()
print("ok")
"""


class GLUnavailableError(RuntimeError):
    """No OpenGL platform works in this process; the message says what to install."""


_probe_cache: dict[str, str | None] = {}


def probe_platform(name: str) -> str | None:
    """Whether ``name`` (``"egl"`` or ``"osmesa"``) can render here.

    Runs a tiny offscreen render in a fresh Python interpreter (cached per process).

    Returns
    -------
    None when it works, else the reason (the last line of the child's error).
    """
    if name not in PLATFORMS:
        raise ValueError(f"GL platform: expected one of {', '.join(PLATFORMS)}, found {name!r}")
    if name in _probe_cache:
        return _probe_cache[name]
    env = dict(os.environ, PYOPENGL_PLATFORM=name)
    env.pop("DISPLAY", None) if name == "osmesa" else None
    try:
        proc = subprocess.run([sys.executable, "-c", _PROBE_SCRIPT], env=env, capture_output=True, text=True,
                              timeout=_PROBE_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        reason: str | None = f"the probe render did not finish within {_PROBE_TIMEOUT_S:g} s"
    else:
        if proc.returncode == 0 and proc.stdout.strip().endswith("ok"):
            reason = None
        else:
            lines = [ln for ln in (proc.stderr or proc.stdout).strip().splitlines() if ln.strip()]
            reason = lines[-1] if lines else f"exit status {proc.returncode}"
    _probe_cache[name] = reason
    return reason


def _imported_platform() -> str | None:
    """The platform PyOpenGL already fixed in this process, or None if OpenGL is not
    imported yet."""
    if "OpenGL" not in sys.modules:
        return None
    import OpenGL.platform  # noqa: F401  (already imported: no side effect on the choice)

    cls = type(OpenGL.platform.PLATFORM).__name__.lower()
    for name in PLATFORMS:
        if name in cls:
            return name
    return cls


def select_platform(requested: str | None = None) -> str:
    """Choose the GL platform for this process and set ``PYOPENGL_PLATFORM``.

    Parameters
    ----------
    requested : ``"egl"``, ``"osmesa"`` or None.  None: ``$PYOPENGL_PLATFORM`` if set,
        else the first of :data:`PLATFORMS` whose probe succeeds.

    Returns
    -------
    The platform name.

    Raises
    ------
    GLUnavailableError
        when none works (the message says what to install), or when OpenGL was
        already imported for another platform in this process.
    """
    if requested is not None and requested not in PLATFORMS:
        raise ValueError(f"GL platform: expected one of {', '.join(PLATFORMS)} or None, found {requested!r}")
    fixed = _imported_platform()
    if fixed is not None:
        if requested is not None and requested != fixed:
            raise GLUnavailableError(
                f"GL platform {requested!r} requested, but this process already imported OpenGL for {fixed!r} "
                "(PyOpenGL fixes its platform at first import); use one platform per process")
        if fixed not in PLATFORMS:
            raise GLUnavailableError(
                f"this process already imported OpenGL for platform {fixed!r}; set PYOPENGL_PLATFORM=egl or "
                "osmesa before anything imports OpenGL")
        return fixed
    env = os.environ.get("PYOPENGL_PLATFORM")
    if requested is None and env:
        if env not in PLATFORMS:
            raise GLUnavailableError(f"PYOPENGL_PLATFORM={env!r}: expected one of {', '.join(PLATFORMS)}")
        requested = env
    if requested is not None:
        reason = probe_platform(requested)
        if reason is not None:
            raise GLUnavailableError(f"GL platform {requested!r} does not work here ({reason}); "
                                     f"install it: {INSTALL_HINTS[requested]}")
        os.environ["PYOPENGL_PLATFORM"] = requested
        return requested
    reasons = {}
    for name in PLATFORMS:
        reasons[name] = probe_platform(name)
        if reasons[name] is None:
            os.environ["PYOPENGL_PLATFORM"] = name
            return name
    detail = "; ".join(f"{n}: {r} (install: {INSTALL_HINTS[n]})" for n, r in reasons.items())
    raise GLUnavailableError(f"no OpenGL platform works here: {detail}")
