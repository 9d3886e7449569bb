"""Raw GL entry points and pixel read-back, for the per-draw calls of both passes.

A PyOpenGL call costs ~7-11 µs of Python (argument conversion, a ``glGetError``
after each); a ctypes call with fixed argtypes ~0.5 µs.  The raw calls do not check
errors: each pass calls :func:`check_gl_error` once at its end.  OpenGL is imported
inside the functions: the platform must have been chosen first
(:func:`synth.gl.platform.select_platform`).
"""
from __future__ import annotations

import ctypes
import types

import numpy as np

__all__ = ["raw_gl", "check_gl_error", "read_pixels_top_down"]

_raw: object | None = None


def raw_gl():
    """A namespace of ctypes GL functions (no PyOpenGL wrapper, no error check) from
    the platform's GL library: UseProgram, BindVertexArray, Uniform1i/1f/3fv/4fv/
    Matrix4fv (pointer arguments as ints), ActiveTexture, BindTexture, Enable,
    Disable, BlendFunc, CullFace, PolygonMode, DrawArrays, DrawArraysInstanced."""
    global _raw
    if _raw is not None:
        return _raw
    import OpenGL.platform as glp

    c = ctypes
    lib = glp.PLATFORM.GL
    sig = {
        "glUseProgram": (c.c_uint,),
        "glBindVertexArray": (c.c_uint,),
        "glUniform1i": (c.c_int, c.c_int),
        "glUniform1f": (c.c_int, c.c_float),
        "glUniform3fv": (c.c_int, c.c_int, c.c_void_p),
        "glUniform4fv": (c.c_int, c.c_int, c.c_void_p),
        "glUniformMatrix4fv": (c.c_int, c.c_int, c.c_ubyte, c.c_void_p),
        "glActiveTexture": (c.c_uint,),
        "glBindTexture": (c.c_uint, c.c_uint),
        "glEnable": (c.c_uint,),
        "glDisable": (c.c_uint,),
        "glBlendFunc": (c.c_uint, c.c_uint),
        "glCullFace": (c.c_uint,),
        "glPolygonMode": (c.c_uint, c.c_uint),
        "glDrawArrays": (c.c_uint, c.c_int, c.c_int),
        "glDrawArraysInstanced": (c.c_uint, c.c_int, c.c_int, c.c_int),
    }
    ns = {}
    for name, argtypes in sig.items():
        fn = lib[name]  # a new function object: PyOpenGL's own keeps its settings
        fn.restype, fn.argtypes = None, argtypes
        ns[name[2:]] = fn
    _raw = types.SimpleNamespace(**ns)
    return _raw


def check_gl_error(where: str) -> None:
    """Raise if GL recorded an error (the raw calls of :func:`raw_gl` do not check)."""
    from OpenGL import GL as gl

    err = gl.glGetError()
    if err != gl.GL_NO_ERROR:
        raise RuntimeError(f"{where}: OpenGL error 0x{int(err):04x}")


_GL_PACK_INVERT_MESA = 0x8758
_pack_invert: bool | None = None


def read_pixels_top_down(fmt: int, gl_type: int, out: np.ndarray) -> np.ndarray:
    """``glReadPixels`` of the whole bound read framebuffer into ``out`` ((H, W) or
    (H, W, C), C-contiguous, of the matching dtype), rows top-down (GL's are
    bottom-up).  With ``GL_MESA_pack_invert`` (Mesa) GL writes the rows flipped
    itself; otherwise the rows are flipped in numpy.  Returns ``out``."""
    from OpenGL import GL as gl

    global _pack_invert
    if _pack_invert is None:
        n = int(gl.glGetIntegerv(gl.GL_NUM_EXTENSIONS))
        _pack_invert = any(gl.glGetStringi(gl.GL_EXTENSIONS, i) == b"GL_MESA_pack_invert" for i in range(n))
    h, w = out.shape[:2]
    gl.glPixelStorei(gl.GL_PACK_ALIGNMENT, 1)
    if _pack_invert:
        gl.glPixelStorei(_GL_PACK_INVERT_MESA, 1)
        gl.glReadPixels(0, 0, w, h, fmt, gl_type, out.ctypes.data)
        gl.glPixelStorei(_GL_PACK_INVERT_MESA, 0)
    else:
        tmp = np.empty_like(out)
        gl.glReadPixels(0, 0, w, h, fmt, gl_type, tmp.ctypes.data)
        out[...] = tmp[::-1]
    gl.glPixelStorei(gl.GL_PACK_ALIGNMENT, 4)
    return out
