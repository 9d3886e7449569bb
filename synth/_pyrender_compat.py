"""Choosing an OpenGL platform for pyrender 0.1.45, and the fixes it needs.

Measured defects (``shared/design/dependencies.md``) and what this module does:

- PyOpenGL fixes its platform (``PYOPENGL_PLATFORM``) when ``OpenGL`` is first
  imported, so the platform is chosen *before* that import.  Whether a platform
  works is probed in a fresh interpreter (``subprocess``, i.e. fork + exec: no GL
  state is ever inherited), so a failed probe cannot poison this process for the
  other platform.
- ``np.infty`` (gone in numpy 2) is used by ``pyrender.Mesh.bounds``: shimmed.
- OSMesa: PyOpenGL returns a new ctypes object from ``OSMesaGetCurrentContext`` on
  every call, so pyrender's shader cache (keyed by the context) misses every frame
  (+70 ms, +3 MB a frame).  Patched to return the raw pointer.
- EGL: ``EGLPlatform.delete_context`` calls ``eglTerminate`` on the display that all
  renderers share, breaking the others.  Patched to destroy only its own context.

And what makes pyrender's colour pass cheap without changing its image
(docs/rendering.md): :func:`fast_classes` (a ``Renderer`` subclass swapped into one
``OffscreenRenderer``; nothing global is patched), :func:`fast_shader_cache` (the mesh
shader specialised to the scene's light counts), :func:`raw_gl` (ctypes entry points
for the per-draw calls) and :func:`read_pixels_top_down`.

Only this module and :mod:`synth.render` import pyrender / OpenGL.
"""
from __future__ import annotations

import atexit
import ctypes
import os
import shutil
import subprocess
import sys
import tempfile
import warnings

import numpy as np

__all__ = ["PLATFORMS", "GLUnavailableError", "probe_platform", "select_platform", "import_pyrender",
           "INSTALL_HINTS", "fast_classes", "fast_shader_cache", "raw_gl", "check_gl_error",
           "read_pixels_top_down"]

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


_patched = False


def import_pyrender(platform: str | None = None):
    """Select the platform (see :func:`select_platform`), import pyrender with the
    fixes applied, and return ``(pyrender_module, platform_name)``."""
    global _patched
    name = select_platform(platform)
    if not hasattr(np, "infty"):
        np.infty = np.inf  # numpy 2 removed it; pyrender's Mesh.bounds still uses it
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


# ---------------------------------------------------------------------------------
# Raw GL entry points for the per-draw calls: a PyOpenGL call costs ~7-11 µs of
# Python (argument conversion, glGetError after each); a ctypes call with fixed
# argtypes ~0.5 µs.  Errors are checked once after each pass (check_gl_error).
# ---------------------------------------------------------------------------------
_raw: object | None = None


def raw_gl():
    """A namespace of ctypes GL functions (no PyOpenGL wrapper, no error check) from
    the platform's GL library: UseProgram, BindVertexArray, Uniform1i/1f/3fv/4fv/
    Matrix4fv (pointer arguments as ints), ActiveTexture, BindTexture, Enable,
    Disable, BlendFunc, CullFace, PolygonMode, DrawArrays, DrawArraysInstanced."""
    global _raw
    if _raw is not None:
        return _raw
    import types as _types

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
    _raw = _types.SimpleNamespace(**ns)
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


# ---------------------------------------------------------------------------------
# A faster pyrender Renderer for the colour pass (same GL state at every draw, same
# uniform values, same draw order: the same image, bit for bit).
# ---------------------------------------------------------------------------------
_fast_classes: tuple | None = None


def fast_classes() -> tuple[type, type]:
    """``(FastRenderer, FastProgram)``: subclasses of pyrender's ``Renderer`` and
    ``ShaderProgram`` (built once, after :func:`import_pyrender`).

    What pyrender 0.1.45 spends its time on, and what these do instead (measured on
    highway_multi, 640×480, docs/rendering.md):

    - ``ShaderProgram.set_uniform`` calls ``glGetUniformLocation`` at every call and
      raises (and swallows) a ValueError for every uniform the shader lacks, ~130
      calls a draw: ``FastProgram`` looks each name up once.
    - ``_forward_pass`` rebinds camera and lighting uniforms at every draw; they are
      the same for every draw of a pass: set once per program and pass (with
      shadows, lighting is still bound per draw: it allocates texture units).
    - per draw, PyOpenGL calls (~10 µs each): the draw's uniforms, textures and GL
      state are prepared once per primitive and issued through :func:`raw_gl`;
      state calls only when the state changes.
    - ``_sorted_mesh_nodes`` sorts every mesh node, hidden ones included, and
      ``scene.get_pose`` walks the node graph for each: ``FastRenderer.draw_list``
      names the (node, world pose) pairs to draw; they are sorted as pyrender does
      (opaque far to near, then transparent far to near; stable).
    - ``_update_context`` rebuilds the set of meshes and textures every pass: only
      when the number of mesh or light nodes, or the shadow flags, changed (nodes
      are only ever added by synth.render).
    - ``_read_main_framebuffer`` resolves and reads depth (with a boolean-indexed
      linearisation) even when only colour is wanted: the colour pass resolves
      colour only, and :meth:`FastRenderer.read_color` reads it.
    """
    global _fast_classes
    if _fast_classes is not None:
        return _fast_classes
    from OpenGL import GL as gl
    from pyrender.constants import GLTF, ProgramFlags, RenderFlags, TexFlags
    from pyrender.material import MetallicRoughnessMaterial, SpecularGlossinessMaterial
    from pyrender.renderer import Renderer
    from pyrender.shader_program import ShaderProgram

    raw = raw_gl()
    shadow_flags = RenderFlags.SHADOWS_DIRECTIONAL | RenderFlags.SHADOWS_SPOT | RenderFlags.SHADOWS_POINT
    own_pass_excluded = (RenderFlags.SEG | RenderFlags.DEPTH_ONLY | RenderFlags.FLAT | RenderFlags.VERTEX_NORMALS
                         | RenderFlags.FACE_NORMALS | RenderFlags.ALL_WIREFRAME | RenderFlags.FLIP_WIREFRAME)
    tex_slots = ((TexFlags.NORMAL, "normalTexture", "material.normal_texture"),
                 (TexFlags.OCCLUSION, "occlusionTexture", "material.occlusion_texture"),
                 (TexFlags.EMISSIVE, "emissiveTexture", "material.emissive_texture"),
                 (TexFlags.BASE_COLOR, "baseColorTexture", "material.base_color_texture"),
                 (TexFlags.METALLIC_ROUGHNESS, "metallicRoughnessTexture", "material.metallic_roughness_texture"),
                 (TexFlags.DIFFUSE, "diffuseTexture", "material.diffuse_texture"),
                 (TexFlags.SPECULAR_GLOSSINESS, "specularGlossinessTexture", "material.specular_glossiness_texture"))

    class FastProgram(ShaderProgram):
        """``set_uniform`` with uniform locations looked up once per name (pyrender:
        at every call), the same conversions and GL calls otherwise; names the
        shader lacks are ignored, as pyrender does."""

        def location(self, name):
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

        def raw_float_uniform(self, name, value):
            """``(raw function, args, array)`` setting float uniform ``name`` to
            ``value`` as ``set_uniform`` would (a float, or a 3- or 4-vector; ``array``
            keeps the pointed-to data alive), None if the shader lacks it."""
            loc = self.location(name)
            if loc == -1:
                return None
            if isinstance(value, float):
                return raw.Uniform1f, (loc, value), None
            v = np.ascontiguousarray(np.asarray(value).astype(np.float32))
            if v.shape == (3,):
                return raw.Uniform3fv, (loc, 1, v.ctypes.data), v
            if v.shape == (4,):
                return raw.Uniform4fv, (loc, 1, v.ctypes.data), v
            raise ValueError(f"uniform {name!r}: no raw setter for a value of shape {v.shape}")

    class _Recipe:
        """One primitive's draw in a colour pass, prepared once: program, VAO,
        textures, material uniform calls, GL state, draw call."""

        __slots__ = ("program", "pid", "loc_M", "vao", "textures", "uniforms", "blend", "cull", "poly", "points",
                     "mode", "count", "n_instances", "indexed")

    class FastRenderer(Renderer):
        """pyrender's Renderer with the colour pass made cheap (see :func:`fast_classes`).

        ``draw_list``: [(node, (4, 4) world pose)] drawn by the colour pass (None:
        every visible mesh node, as pyrender).  Meshes must not change material or
        primitives once drawn (their draws are prepared once).
        """

        draw_list = None

        # -- context ----------------------------------------------------------------
        def _update_context(self, scene, flags):
            key = (id(scene), len(scene.mesh_nodes), len(scene.light_nodes), int(flags) & shadow_flags)
            if key == self.__dict__.get("_synth_ctx_key"):
                return
            super()._update_context(scene, flags)
            self._synth_ctx_key = key

        # -- order --------------------------------------------------------------------
        def _sorted_draws(self, scene):
            """``draw_list`` in pyrender's order: opaque nodes far to near, then
            transparent far to near (distance of the node's origin to the camera; stable)."""
            draws = self.draw_list
            if not draws:
                return []
            cam = scene.get_pose(scene.main_camera_node)[:3, 3]
            t = np.array([pose[:3, 3] for _, pose in draws])
            d = np.sqrt(((t - cam) ** 2).sum(axis=1))
            trans = np.array([self._is_transparent(n.mesh) for n, _ in draws])
            order = np.lexsort((-d, trans))  # by transparency, then -distance; lexsort is stable
            return [draws[i] for i in order]

        def _is_transparent(self, mesh):
            cache = self.__dict__.setdefault("_synth_transparent", {})
            t = cache.get(mesh)
            if t is None:
                t = cache[mesh] = bool(mesh.is_transparent)
            return t

        def _sorted_mesh_nodes(self, scene):
            if self.draw_list is None:
                return super()._sorted_mesh_nodes(scene)
            return [n for n, _ in self._sorted_draws(scene)]

        # -- the colour pass -------------------------------------------------------------
        def _recipe(self, primitive, flags):
            cache = self.__dict__.setdefault("_synth_recipes", {})
            key = (primitive, int(flags) & ~int(RenderFlags.OFFSCREEN))
            r = cache.get(key)
            if r is not None and r.program._in_context():
                return r
            program = self._get_primitive_program(primitive, flags, ProgramFlags.USE_MATERIAL)
            material = primitive.material
            r = _Recipe()
            r.program, r.pid, r.loc_M = program, int(program._program_id), program.location("M")
            r.vao = int(primitive._vaid)
            tf = material.tex_flags
            r.textures = [(getattr(material, attr), program.location(uname))
                          for flag, attr, uname in tex_slots if tf & flag]
            names = [("material.emissive_factor", material.emissiveFactor)]
            if isinstance(material, MetallicRoughnessMaterial):
                names += [("material.base_color_factor", material.baseColorFactor),
                          ("material.metallic_factor", material.metallicFactor),
                          ("material.roughness_factor", material.roughnessFactor)]
            elif isinstance(material, SpecularGlossinessMaterial):
                names += [("material.diffuse_factor", material.diffuseFactor),
                          ("material.specular_factor", material.specularFactor),
                          ("material.glossiness_factor", material.glossinessFactor)]
            r.uniforms = [u for u in (program.raw_float_uniform(n, v) for n, v in names if v is not None) if u]
            r.blend = (gl.GL_SRC_ALPHA, gl.GL_ONE_MINUS_SRC_ALPHA) if material.alphaMode == "BLEND" \
                else (gl.GL_ONE, gl.GL_ZERO)
            r.poly = gl.GL_LINE if material.wireframe else gl.GL_FILL
            r.cull = not (material.doubleSided or flags & RenderFlags.SKIP_CULL_FACES)
            r.points = primitive.mode == GLTF.POINTS
            r.mode = int(primitive.mode)
            r.indexed = primitive.indices is not None
            r.count = int(primitive.indices.size if r.indexed else len(primitive.positions))
            r.n_instances = 1 if primitive.poses is None else len(primitive.poses)
            cache[key] = r
            return r

        def _forward_pass(self, scene, flags, seg_node_map=None):
            if self.draw_list is None or flags & own_pass_excluded:
                return super()._forward_pass(scene, flags, seg_node_map)
            self._configure_forward_pass_viewport(flags)
            gl.glClearColor(*scene.bg_color)
            gl.glClear(gl.GL_COLOR_BUFFER_BIT | gl.GL_DEPTH_BUFFER_BIT)
            gl.glEnable(gl.GL_MULTISAMPLE)
            V, P = self._get_camera_matrices(scene)
            cam_pos = scene.get_pose(scene.main_camera_node)[:3, 3]
            n_max = self._compute_max_n_lights(flags)
            lighting_per_draw = bool(flags & shadow_flags) or (
                len(scene.directional_light_nodes) > n_max[0] or len(scene.spot_light_nodes) > n_max[1]
                or len(scene.point_light_nodes) > n_max[2])
            draws = self._sorted_draws(scene)
            # every model matrix of the pass, float32 (pyrender: the pose converted by PyOpenGL)
            Ms = np.ascontiguousarray(np.array([pose for _, pose in draws], dtype=np.float32).reshape(-1, 4, 4))
            M_ptr, M_bytes = Ms.ctypes.data, Ms.strides[0] if len(Ms) else 0
            # GL state pyrender sets at every draw: set here, and below when it changes
            gl.glEnable(gl.GL_BLEND)
            blend = cull = points = poly = None
            bound, pid = set(), None
            for i, (node, _) in enumerate(draws):
                mesh = node.mesh
                if not mesh.is_visible:
                    continue
                for primitive in mesh.primitives:
                    r = self._recipe(primitive, flags)
                    p = r.program
                    if r.pid != pid:
                        raw.UseProgram(r.pid)
                        pid = r.pid
                    if p not in bound:  # uniform values persist in the program
                        p.set_uniform("V", V)
                        p.set_uniform("P", P)
                        p.set_uniform("cam_pos", cam_pos)
                        if not lighting_per_draw:
                            self._bind_lighting(scene, p, node, flags)
                        bound.add(p)
                    if lighting_per_draw:
                        self._bind_lighting(scene, p, node, flags)
                    if r.loc_M != -1:
                        raw.UniformMatrix4fv(r.loc_M, 1, 1, M_ptr + i * M_bytes)  # transposed: row-major
                    raw.BindVertexArray(r.vao)
                    for tex, loc in r.textures:
                        unit = self._get_next_active_texture()
                        raw.ActiveTexture(gl.GL_TEXTURE0 + unit)
                        raw.BindTexture(tex.tex_type, tex._texid)
                        if loc != -1:
                            raw.Uniform1i(loc, unit)
                    for fn, args, _ in r.uniforms:
                        fn(*args)
                    if r.blend != blend:
                        raw.BlendFunc(*r.blend)
                        blend = r.blend
                    if r.cull != cull:
                        if r.cull:
                            raw.Enable(gl.GL_CULL_FACE)
                            raw.CullFace(gl.GL_BACK)
                        else:
                            raw.Disable(gl.GL_CULL_FACE)
                        cull = r.cull
                    if r.poly != poly:
                        raw.PolygonMode(gl.GL_FRONT_AND_BACK, r.poly)
                        poly = r.poly
                    if r.points != points:
                        (raw.Enable if r.points else raw.Disable)(gl.GL_PROGRAM_POINT_SIZE)
                        points = r.points
                    if r.points:
                        gl.glPointSize(self.point_size)
                    if r.indexed:
                        gl.glDrawElementsInstanced(r.mode, r.count, gl.GL_UNSIGNED_INT, ctypes.c_void_p(0),
                                                   r.n_instances)
                    else:
                        raw.DrawArraysInstanced(r.mode, 0, r.count, r.n_instances)
                    self._reset_active_textures()
            raw.BindVertexArray(0)
            raw.UseProgram(0)
            check_gl_error("colour pass")
            if flags & RenderFlags.OFFSCREEN:  # resolve the colour now
                w, h = self._main_fb_dims
                gl.glBindFramebuffer(gl.GL_READ_FRAMEBUFFER, self._main_fb_ms)
                gl.glBindFramebuffer(gl.GL_DRAW_FRAMEBUFFER, self._main_fb)
                gl.glBlitFramebuffer(0, 0, w, h, 0, 0, w, h, gl.GL_COLOR_BUFFER_BIT, gl.GL_LINEAR)
            self._synth_offscreen = bool(flags & RenderFlags.OFFSCREEN)
            gl.glFlush()
            return None

        def read_color(self):
            """(H, W, 3) uint8 RGB of the last colour pass (:meth:`_forward_pass` with a
            ``draw_list``), rows top-down."""
            if self._synth_offscreen:
                gl.glBindFramebuffer(gl.GL_READ_FRAMEBUFFER, self._main_fb)
                gl.glReadBuffer(gl.GL_COLOR_ATTACHMENT0)
            else:  # OSMesa: pyrender draws into the window-system buffer
                gl.glBindFramebuffer(gl.GL_READ_FRAMEBUFFER, 0)
                gl.glReadBuffer(gl.GL_FRONT)
            rgb = np.empty((self.viewport_height, self.viewport_width, 3), dtype=np.uint8)
            return read_pixels_top_down(gl.GL_RGB, gl.GL_UNSIGNED_BYTE, rgb)

    _fast_classes = (FastRenderer, FastProgram)
    return _fast_classes


# pyrender's mesh.frag loops ``for (int i = 0; i < n_point_lights; i++)`` (and spot,
# directional) over uniform counts: llvmpipe pays for the loop bodies even when the
# count is 0 (measured, 640×480 ground plane: 50 ms with the loops, 18 ms with
# constant bounds, the same image bit for bit).  The specialised copy has the
# scene's light counts as constants.
_LIGHT_LOOPS = {"directional": "i < n_directional_lights", "point": "i < n_point_lights",
                "spot": "i < n_spot_lights"}
_shader_dirs: dict[tuple[int, int, int], str] = {}


def _specialised_shader_dir(n_directional: int, n_point: int, n_spot: int) -> str | None:
    """A temporary copy of pyrender's shader directory whose mesh.frag loops over
    exactly the given light counts (None, with a warning, if this pyrender's shader
    does not have the loops this expects)."""
    key = (n_directional, n_point, n_spot)
    if key in _shader_dirs:
        return _shader_dirs[key]
    import pyrender

    src = os.path.join(os.path.dirname(pyrender.__file__), "shaders")
    with open(os.path.join(src, "mesh.frag")) as f:
        text = f.read()
    missing = [pat for pat in _LIGHT_LOOPS.values() if text.count(pat) != 1]
    if missing:
        warnings.warn(f"pyrender's mesh.frag lacks the light loops {missing}: its shader is used unspecialised "
                      "(correct, slower on llvmpipe)", RuntimeWarning, stacklevel=3)
        _shader_dirs[key] = None
        return None
    for kind, n in zip(("directional", "point", "spot"), key):
        text = text.replace(_LIGHT_LOOPS[kind], f"i < {int(n)}")
    d = tempfile.mkdtemp(prefix="synth_shaders_")
    atexit.register(shutil.rmtree, d, True)
    for name in os.listdir(src):
        if name.endswith((".vert", ".frag", ".geom")):
            shutil.copyfile(os.path.join(src, name), os.path.join(d, name))
    with open(os.path.join(d, "mesh.frag"), "w") as f:
        f.write(text)
    _shader_dirs[key] = d
    return d


def fast_shader_cache(n_directional: int, n_point: int, n_spot: int):
    """A pyrender ``ShaderProgramCache`` for a scene with exactly these light counts:
    its programs are ``FastProgram`` (:func:`fast_classes`) and its mesh shader loops
    over the counts as constants (see :data:`_LIGHT_LOOPS`).  The counts must not
    exceed pyrender's MAX_N_LIGHTS (4) and the scene's lights must not change."""
    import pyrender

    if not all(0 <= n <= pyrender.constants.MAX_N_LIGHTS for n in (n_directional, n_point, n_spot)):
        raise ValueError(f"light counts: expected 0..{pyrender.constants.MAX_N_LIGHTS} of each kind, found "
                         f"{n_directional} directional, {n_point} point, {n_spot} spot")
    fast_program = fast_classes()[1]
    base = pyrender.shader_program

    class _Cache(base.ShaderProgramCache):
        def get_program(self, vertex_shader, fragment_shader, geometry_shader=None, defines=None):
            program = super().get_program(vertex_shader, fragment_shader, geometry_shader, defines)
            if type(program) is base.ShaderProgram:
                program.__class__ = fast_program
            return program

    cache = _Cache()
    d = _specialised_shader_dir(int(n_directional), int(n_point), int(n_spot))
    if d is not None:
        cache.shader_dir = d
    return cache
