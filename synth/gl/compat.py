"""What pyrender 0.1.45 itself needs to work here: each fix with the defect it fixes.

Measured in ``shared/design/dependencies.md``; the table is in docs/rendering.md.

- numpy 2 removed ``np.infty``, which ``pyrender.Mesh.bounds`` still uses (shadows,
  ``scene.scale``): shimmed as ``np.inf`` before pyrender is imported.
- OSMesa: PyOpenGL returns a new ctypes object from ``OSMesaGetCurrentContext`` on
  every call, so pyrender's shader cache (keyed by the context) misses every frame
  (+70 ms, +3 MB a frame): :func:`_patch_osmesa_current_context` makes it return the
  raw pointer.
- EGL: ``EGLPlatform.delete_context`` calls ``eglTerminate`` on the display all
  renderers of the process share, breaking the others (``EGL_BAD_DISPLAY``):
  :func:`_patch_egl_delete_context` destroys only its own context.

What makes pyrender *fast* (not a defect fix) lives in :mod:`synth.gl.colour` and
:mod:`synth.gl.programs`.
"""
from __future__ import annotations

import ctypes

import numpy as np

from ..interrupts import deferred
from .platform import select_platform

__all__ = ["import_pyrender"]

_patched = False


def import_pyrender(platform: str | None = None):
    """Select the platform (see :func:`synth.gl.platform.select_platform`), import
    pyrender with the fixes applied, and return ``(pyrender_module, platform_name)``."""
    global _patched
    name = select_platform(platform)
    if not hasattr(np, "infty"):
        np.infty = np.inf  # numpy 2 removed it; pyrender's Mesh.bounds still uses it
    with deferred():  # PyOpenGL (and trimesh) swallow exceptions raised inside their imports: Ctrl-C too
        import pyrender

    if not _patched:
        if name == "osmesa":
            _patch_osmesa_current_context()
        else:
            _patch_egl_delete_context()
        _patched = True
    return pyrender, name


def _patch_osmesa_current_context() -> None:
    """Make PyOpenGL's OSMesa ``GetCurrentContext`` return the raw context pointer
    (an int, equal across calls) instead of a fresh ctypes object, so pyrender's
    shader cache, keyed by it, hits."""
    import OpenGL.platform as glp

    lib = glp.PLATFORM.GL
    fn = lib["OSMesaGetCurrentContext"]  # a new function object: the shared one keeps its restype
    fn.restype = ctypes.c_void_p
    fn.argtypes = []
    # lazy_property caches in the instance's __dict__: overriding the attribute wins;
    # PLATFORM.install() also copied the function into OpenGL.platform's namespace,
    # which is what OpenGL.contextdata.getContext() calls: patch both.
    glp.PLATFORM.GetCurrentContext = fn
    glp.PLATFORM.CurrentContextIsValid = fn
    glp.GetCurrentContext = fn
    glp.CurrentContextIsValid = fn


def _patch_egl_delete_context() -> None:
    """``EGLPlatform.delete_context`` without ``eglTerminate`` (the display is shared
    by every renderer of the process): release and destroy this context only."""
    from pyrender.platforms import egl as pr_egl

    def delete_context(self) -> None:
        from OpenGL.EGL import EGL_NO_CONTEXT, EGL_NO_SURFACE, eglDestroyContext, eglMakeCurrent

        if self._egl_display is not None and self._egl_context is not None:
            eglMakeCurrent(self._egl_display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT)
            eglDestroyContext(self._egl_display, self._egl_context)
        self._egl_context = None
        self._egl_display = None

    pr_egl.EGLPlatform.delete_context = delete_context
