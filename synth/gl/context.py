"""One offscreen GL context (pyrender's EGL or OSMesa platform object).

What ``pyrender.OffscreenRenderer`` does to make its context, without the
``Renderer`` it would make (the GL backend makes its own,
:class:`synth.gl.colour.ColourRenderer`).  A context is current on one thread and
cannot survive ``fork``.
"""
from __future__ import annotations

import os

from .compat import import_pyrender

__all__ = ["GLContext"]


class GLContext:
    """An offscreen context of ``width`` × ``height`` on ``platform`` (``"egl"``,
    ``"osmesa"`` or None: see :func:`synth.gl.platform.select_platform`), current
    after construction.

    EGL uses device ``$EGL_DEVICE_ID`` (default 0), as pyrender does.
    """

    def __init__(self, width: int, height: int, platform: str | None = None):
        _, self.name = import_pyrender(platform)
        if self.name == "egl":
            from pyrender.platforms import egl

            device = egl.get_device_by_index(int(os.environ.get("EGL_DEVICE_ID", "0")))
            self._platform = egl.EGLPlatform(width, height, device=device)
        else:
            from pyrender.platforms.osmesa import OSMesaPlatform

            self._platform = OSMesaPlatform(width, height)
        self._platform.init_context()
        self._platform.make_current()

    @property
    def offscreen_framebuffers(self) -> bool:
        """Whether pyrender draws into its own framebuffers (EGL) or into the
        context's window-system buffer (OSMesa)."""
        return bool(self._platform.supports_framebuffers())

    def make_current(self) -> None:
        self._platform.make_current()

    def delete(self) -> None:
        """Destroy the context (idempotent)."""
        p, self._platform = self._platform, None
        if p is not None:
            p.delete_context()
