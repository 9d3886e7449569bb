"""pyrender's shader programs, made cheap for the colour pass.

- :class:`FastProgram`: pyrender's ``ShaderProgram.set_uniform`` calls
  ``glGetUniformLocation`` at every call and raises (and swallows) a ValueError for
  every uniform the shader lacks, ~130 calls a draw; this looks each name up once
  and otherwise makes the same conversions and GL calls.
- :class:`SpecialisedShaderCache`: a ``ShaderProgramCache`` whose programs are
  :class:`FastProgram` and whose mesh fragment shader is ``shaders/mesh.frag``
  (pyrender's, with the light loops bounded by the scene's light counts as
  constants: ``shaders/README.md``).

Importing this module imports pyrender (choosing the GL platform first, see
:func:`synth.gl.compat.import_pyrender`).
"""
from __future__ import annotations

import hashlib
import os
import warnings
from pathlib import Path

import numpy as np

from .compat import import_pyrender
from .rawgl import raw_gl

pyrender, _ = import_pyrender()
import OpenGL.contextdata  # noqa: E402  (after the platform is chosen)
from OpenGL import GL as gl  # noqa: E402
from pyrender.constants import MAX_N_LIGHTS  # noqa: E402
from pyrender.shader_program import ShaderProgram, ShaderProgramCache  # noqa: E402

__all__ = ["FastProgram", "SpecialisedShaderCache", "SHADER_DIR", "PYRENDER_MESH_FRAG_SHA256"]

#: The GL backend's shaders (package data).
SHADER_DIR = Path(__file__).resolve().parent / "shaders"
_PYRENDER_SHADER_DIR = Path(pyrender.__file__).resolve().parent / "shaders"
#: sha256 of the pyrender ``mesh.frag`` that ``shaders/mesh.frag`` was made from (0.1.45;
#: the same file in pyrender2 0.2.2 and pyrender-maintained 1.0.1).
PYRENDER_MESH_FRAG_SHA256 = "b00bcadffa76bcc4645e10b13d550fb4735485131ae4178532a104821618fc38"
#: The loop bounds of ``shaders/mesh.frag`` (pyrender defines: substituted in the text)
#: and the uniforms they stand for in pyrender's file.
LIGHT_COUNT_DEFINES = {"SYNTH_N_DIRECTIONAL": "n_directional_lights", "SYNTH_N_POINT": "n_point_lights",
                       "SYNTH_N_SPOT": "n_spot_lights"}


class FastProgram(ShaderProgram):
    """``set_uniform`` with uniform locations looked up once per name (pyrender: at
    every call), the same conversions and GL calls otherwise; names the shader lacks
    are ignored, as pyrender does."""

    def location(self, name: str) -> int:
        """The uniform's location (-1 if the shader lacks it), looked up once."""
        locs = self.__dict__.setdefault("_synth_locs", {})
        loc = locs.get(name)
        if loc is None:
            loc = locs[name] = int(gl.glGetUniformLocation(self._program_id, name))
        return loc

    def set_uniform(self, name, value, unsigned=False):
        loc = self.location(name)
        if loc == -1:
            return
        if isinstance(value, np.ndarray):
            if value.ndim == 1:
                if np.issubdtype(value.dtype, np.unsignedinteger) or unsigned:
                    key, value = (value.shape[0], "u"), value.astype(np.uint32)
                elif np.issubdtype(value.dtype, np.integer):
                    key, value = (value.shape[0], "i"), value.astype(np.int32)
                else:
                    key, value = (value.shape[0], "f"), value.astype(np.float32)
                self._FUNC_MAP[key](loc, 1, value)
            else:
                self._FUNC_MAP[value.shape](loc, 1, gl.GL_TRUE, value)
        elif isinstance(value, float):
            gl.glUniform1f(loc, value)
        elif isinstance(value, (bool, int)):
            (gl.glUniform1ui if unsigned else gl.glUniform1i)(loc, int(value))

    def raw_float_uniform(self, name: str, value):
        """``(raw function, args, array)`` setting float uniform ``name`` to ``value``
        as ``set_uniform`` would (a float, or a 3- or 4-vector; ``array`` keeps the
        pointed-to data alive), None if the shader lacks it."""
        loc = self.location(name)
        if loc == -1:
            return None
        raw = raw_gl()
        if isinstance(value, float):
            return raw.Uniform1f, (loc, value), None
        v = np.ascontiguousarray(np.asarray(value).astype(np.float32))
        if v.shape == (3,):
            return raw.Uniform3fv, (loc, 1, v.ctypes.data), v
        if v.shape == (4,):
            return raw.Uniform4fv, (loc, 1, v.ctypes.data), v
        raise ValueError(f"uniform {name!r}: no raw setter for a value of shape {v.shape}")


def _specialised_mesh_frag_usable() -> bool:
    """Whether the installed pyrender's ``mesh.frag`` is the one ``shaders/mesh.frag``
    was made from (else, with a warning, pyrender's own is used: correct, slower)."""
    text = (_PYRENDER_SHADER_DIR / "mesh.frag").read_bytes()
    if hashlib.sha256(text).hexdigest() == PYRENDER_MESH_FRAG_SHA256:
        return True
    warnings.warn("pyrender's mesh.frag is not the 0.1.45 shader synth/gl/shaders/mesh.frag was made from: "
                  "pyrender's own is used, unspecialised (correct, slower on llvmpipe)", RuntimeWarning, stacklevel=3)
    return False


class SpecialisedShaderCache(ShaderProgramCache):
    """A pyrender ``ShaderProgramCache`` for a scene with exactly these light counts:
    its programs are :class:`FastProgram`, and ``mesh.frag`` is ours, its light loops
    bounded by the counts (``shaders/README.md``).  The counts must not exceed
    pyrender's ``MAX_N_LIGHTS`` (4) and the scene's lights must not change."""

    def __init__(self, n_directional: int, n_point: int, n_spot: int):
        counts = (int(n_directional), int(n_point), int(n_spot))
        if not all(0 <= n <= MAX_N_LIGHTS for n in counts):
            raise ValueError(f"light counts: expected 0..{MAX_N_LIGHTS} of each kind, found {counts[0]} "
                             f"directional, {counts[1]} point, {counts[2]} spot")
        super().__init__(shader_dir=str(_PYRENDER_SHADER_DIR))
        self._light_defines = dict(zip(LIGHT_COUNT_DEFINES, counts)) if _specialised_mesh_frag_usable() else None

    def get_program(self, vertex_shader, fragment_shader, geometry_shader=None, defines=None):
        """The program of these shader files (names in pyrender's shader directory)
        and defines, made once per GL context (as pyrender's cache)."""
        defines = dict(defines or {})
        names = tuple(os.path.basename(f) for f in (vertex_shader, fragment_shader, geometry_shader) if f)
        paths = [None if f is None else str(_PYRENDER_SHADER_DIR / f)
                 for f in (vertex_shader, fragment_shader, geometry_shader)]
        if self._light_defines is not None and names[1] == "mesh.frag":
            paths[1] = str(SHADER_DIR / "mesh.frag")
            defines.update(self._light_defines)  # after pyrender's: substituted last
        key = (OpenGL.contextdata.getContext(), names, tuple(sorted(defines.items())))
        program = self._program_cache.get(key)
        if program is None:
            program = self._program_cache[key] = FastProgram(vertex_shader=paths[0], fragment_shader=paths[1],
                                                             geometry_shader=paths[2], defines=defines)
        return program
