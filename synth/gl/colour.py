"""The colour pass: pyrender's ``Renderer`` with its forward pass made cheap.

Same GL state at every draw, same uniform values, same draw order as pyrender
0.1.45: the same image, bit for bit.  What pyrender spends its time on, and what
:class:`ColourRenderer` does instead (measured on highway_multi, 640×480,
docs/rendering.md):

- ``_forward_pass`` rebinds camera and lighting uniforms at every draw; they are
  the same for every draw of a pass: set once per program and pass (with shadows,
  lighting is still bound per draw: it allocates texture units).
- per draw, PyOpenGL calls (~10 µs each): the draw's uniforms, textures and GL
  state are prepared once per primitive (:class:`_Recipe`) and issued through
  :func:`synth.gl.rawgl.raw_gl`; state calls only when the state changes.
- ``_sorted_mesh_nodes`` sorts every mesh node, hidden ones included, and
  ``scene.get_pose`` walks the node graph for each: :attr:`ColourRenderer.draw_list`
  names the (node, world pose) pairs to draw; they are sorted as pyrender does
  (opaque far to near, then transparent far to near; stable).
- ``_update_context`` rebuilds the set of meshes and textures every pass: only
  when the number of mesh or light nodes, or the shadow flags, changed (nodes are
  only ever added by :class:`synth.gl.GLRenderer`).
- ``_read_main_framebuffer`` resolves and reads depth (with a boolean-indexed
  linearisation) even when only colour is wanted: the pass resolves colour only,
  and :meth:`ColourRenderer.read_color` reads it.
- the directional shadow map is fitted to the whole scene (≈ 1 m texels on a 700 m
  ground): :attr:`ColourRenderer.shadow_box` aims it at the part the camera sees.

This overrides private methods of pyrender 0.1.45's ``Renderer``
(``_update_context``, ``_sorted_mesh_nodes``, ``_forward_pass``,
``_get_light_cam_matrices``) and calls others; :data:`PYRENDER_PRIVATES` lists them
and importing this module fails loudly if this pyrender lacks one.  Importing it
imports pyrender (choosing the GL platform first).
"""
from __future__ import annotations

import ctypes

import numpy as np

from .compat import import_pyrender
from .programs import SpecialisedShaderCache
from .rawgl import check_gl_error, raw_gl, read_pixels_top_down

pyrender, _ = import_pyrender()
from OpenGL import GL as gl  # noqa: E402  (after the platform is chosen)
from pyrender.constants import GLTF, ProgramFlags, RenderFlags, TexFlags  # noqa: E402
from pyrender.material import MetallicRoughnessMaterial, SpecularGlossinessMaterial  # noqa: E402
from pyrender.renderer import Renderer  # noqa: E402

__all__ = ["ColourRenderer", "PYRENDER_PRIVATES"]

#: pyrender ``Renderer`` internals this module overrides or uses (checked at import).
PYRENDER_PRIVATES = ("_update_context", "_sorted_mesh_nodes", "_forward_pass", "_get_light_cam_matrices",
                     "_get_primitive_program", "_bind_lighting", "_configure_forward_pass_viewport",
                     "_get_camera_matrices", "_compute_max_n_lights", "_get_next_active_texture",
                     "_reset_active_textures")
_missing = [name for name in PYRENDER_PRIVATES if not hasattr(Renderer, name)]
if _missing:
    raise ImportError(f"pyrender {getattr(pyrender, '__version__', '?')}: its Renderer lacks {_missing}, which "
                      "synth/gl/colour.py overrides or calls (written for pyrender 0.1.45)")

_SHADOW_FLAGS = RenderFlags.SHADOWS_DIRECTIONAL | RenderFlags.SHADOWS_SPOT | RenderFlags.SHADOWS_POINT
#: Passes left to pyrender's own forward pass.
_NOT_OURS = (RenderFlags.SEG | RenderFlags.DEPTH_ONLY | RenderFlags.FLAT | RenderFlags.VERTEX_NORMALS
             | RenderFlags.FACE_NORMALS | RenderFlags.ALL_WIREFRAME | RenderFlags.FLIP_WIREFRAME)
#: (texture flag, material attribute, sampler uniform) in pyrender's binding order.
_TEX_SLOTS = ((TexFlags.NORMAL, "normalTexture", "material.normal_texture"),
              (TexFlags.OCCLUSION, "occlusionTexture", "material.occlusion_texture"),
              (TexFlags.EMISSIVE, "emissiveTexture", "material.emissive_texture"),
              (TexFlags.BASE_COLOR, "baseColorTexture", "material.base_color_texture"),
              (TexFlags.METALLIC_ROUGHNESS, "metallicRoughnessTexture", "material.metallic_roughness_texture"),
              (TexFlags.DIFFUSE, "diffuseTexture", "material.diffuse_texture"),
              (TexFlags.SPECULAR_GLOSSINESS, "specularGlossinessTexture", "material.specular_glossiness_texture"))


class _Recipe:
    """One primitive's draw in a colour pass, prepared once: program, VAO,
    textures, material uniform calls, GL state, draw call."""

    __slots__ = ("program", "pid", "loc_M", "vao", "textures", "uniforms", "blend", "cull", "poly", "points",
                 "mode", "count", "n_instances", "indexed")


class _PassState:
    """The GL state a colour pass last set (None: not yet this pass)."""

    __slots__ = ("pid", "bound", "blend", "cull", "poly", "points")

    def __init__(self):
        self.pid = self.blend = self.cull = self.poly = self.points = None
        self.bound: set = set()  # programs whose camera (and lighting) uniforms are set this pass


class ColourRenderer(Renderer):
    """pyrender's ``Renderer`` with the colour pass made cheap (module docstring).

    Parameters
    ----------
    width, height : viewport in pixels
    light_counts : (directional, point, spot) lights of the scene it renders; they
        must not change (its mesh shader is specialised to them).

    Attributes
    ----------
    draw_list : [(node, (4, 4) world pose)] drawn by the colour pass (None: every
        visible mesh node, as pyrender).  Meshes must not change material or
        primitives once drawn (their draws are prepared once).
    shadow_box : None, or ``(centre (3,) world, extent_m)``: the directional shadow
        camera covers ``extent_m`` around ``centre`` (None: pyrender's fit to the scene).
    """

    def __init__(self, width: int, height: int, light_counts: tuple[int, int, int], point_size: float = 1.0):
        super().__init__(width, height, point_size=point_size)
        self._program_cache = SpecialisedShaderCache(*light_counts)
        self.draw_list = None
        self.shadow_box = None
        self._ctx_key = None
        self._transparent: dict = {}
        self._recipes: dict = {}
        self._offscreen_pass = False

    # -- context ----------------------------------------------------------------
    def _update_context(self, scene, flags):
        key = (id(scene), len(scene.mesh_nodes), len(scene.light_nodes), int(flags) & _SHADOW_FLAGS)
        if key == self._ctx_key:
            return
        super()._update_context(scene, flags)
        self._ctx_key = key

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

    def _is_transparent(self, mesh) -> bool:
        t = self._transparent.get(mesh)
        if t is None:
            t = self._transparent[mesh] = bool(mesh.is_transparent)
        return t

    def _sorted_mesh_nodes(self, scene):
        if self.draw_list is None:
            return super()._sorted_mesh_nodes(scene)
        return [n for n, _ in self._sorted_draws(scene)]

    # -- shadows ------------------------------------------------------------------
    def _get_light_cam_matrices(self, scene, light_node, flags):
        if self.shadow_box is None or not isinstance(light_node.light, pyrender.DirectionalLight):
            return super()._get_light_cam_matrices(scene, light_node, flags)
        centre, extent_m = self.shadow_box
        pose = scene.get_pose(light_node).copy()
        direction = -pose[:3, 2]
        pose[:3, 3] = centre - direction * (2.0 * extent_m + 50.0)
        ortho = pyrender.OrthographicCamera(xmag=extent_m, ymag=extent_m, znear=1.0, zfar=4.0 * extent_m + 100.0)
        return np.linalg.inv(pose), ortho.get_projection_matrix()

    # -- the colour pass -------------------------------------------------------------
    def _recipe(self, primitive, flags) -> _Recipe:
        key = (primitive, int(flags) & ~int(RenderFlags.OFFSCREEN))
        r = self._recipes.get(key)
        if r is not None and r.program._in_context():
            return r
        program = self._get_primitive_program(primitive, flags, ProgramFlags.USE_MATERIAL)
        material = primitive.material
        r = _Recipe()
        r.program, r.pid, r.loc_M = program, int(program._program_id), program.location("M")
        r.vao = int(primitive._vaid)
        tf = material.tex_flags
        r.textures = [(getattr(material, attr), program.location(uname))
                      for flag, attr, uname in _TEX_SLOTS if tf & flag]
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
        self._recipes[key] = r
        return r

    def _forward_pass(self, scene, flags, seg_node_map=None):
        if self.draw_list is None or flags & _NOT_OURS:
            return super()._forward_pass(scene, flags, seg_node_map)
        raw = raw_gl()
        self._configure_forward_pass_viewport(flags)
        gl.glClearColor(*scene.bg_color)
        gl.glClear(gl.GL_COLOR_BUFFER_BIT | gl.GL_DEPTH_BUFFER_BIT)
        gl.glEnable(gl.GL_MULTISAMPLE)
        V, P = self._get_camera_matrices(scene)
        cam_pos = scene.get_pose(scene.main_camera_node)[:3, 3]
        n_max = self._compute_max_n_lights(flags)
        lighting_per_draw = bool(flags & _SHADOW_FLAGS) or (
            len(scene.directional_light_nodes) > n_max[0] or len(scene.spot_light_nodes) > n_max[1]
            or len(scene.point_light_nodes) > n_max[2])
        draws = self._sorted_draws(scene)
        # every model matrix of the pass, float32 (pyrender: the pose converted by PyOpenGL)
        Ms = np.ascontiguousarray(np.array([pose for _, pose in draws], dtype=np.float32).reshape(-1, 4, 4))
        M_ptr, M_bytes = Ms.ctypes.data, Ms.strides[0] if len(Ms) else 0
        gl.glEnable(gl.GL_BLEND)  # GL state pyrender sets at every draw: here, and when it changes
        st = _PassState()
        for i, (node, _) in enumerate(draws):
            if not node.mesh.is_visible:
                continue
            for primitive in node.mesh.primitives:
                r = self._recipe(primitive, flags)
                p = r.program
                if r.pid != st.pid:
                    raw.UseProgram(r.pid)
                    st.pid = r.pid
                if p not in st.bound:  # uniform values persist in the program
                    p.set_uniform("V", V)
                    p.set_uniform("P", P)
                    p.set_uniform("cam_pos", cam_pos)
                    if not lighting_per_draw:
                        self._bind_lighting(scene, p, node, flags)
                    st.bound.add(p)
                if lighting_per_draw:
                    self._bind_lighting(scene, p, node, flags)
                if r.loc_M != -1:
                    raw.UniformMatrix4fv(r.loc_M, 1, 1, M_ptr + i * M_bytes)  # transposed: row-major
                self._draw(raw, r, st)
        raw.BindVertexArray(0)
        raw.UseProgram(0)
        check_gl_error("colour pass")
        self._finish_pass(flags)
        return None

    def _draw(self, raw, r: _Recipe, st: _PassState) -> None:
        """One primitive's draw (program bound, model matrix set): VAO, textures,
        material uniforms, the GL state that changed, the draw call."""
        raw.BindVertexArray(r.vao)
        for tex, loc in r.textures:
            unit = self._get_next_active_texture()
            raw.ActiveTexture(gl.GL_TEXTURE0 + unit)
            raw.BindTexture(tex.tex_type, tex._texid)
            if loc != -1:
                raw.Uniform1i(loc, unit)
        for fn, args, _ in r.uniforms:
            fn(*args)
        if r.blend != st.blend:
            raw.BlendFunc(*r.blend)
            st.blend = r.blend
        if r.cull != st.cull:
            if r.cull:
                raw.Enable(gl.GL_CULL_FACE)
                raw.CullFace(gl.GL_BACK)
            else:
                raw.Disable(gl.GL_CULL_FACE)
            st.cull = r.cull
        if r.poly != st.poly:
            raw.PolygonMode(gl.GL_FRONT_AND_BACK, r.poly)
            st.poly = r.poly
        if r.points != st.points:
            (raw.Enable if r.points else raw.Disable)(gl.GL_PROGRAM_POINT_SIZE)
            st.points = r.points
        if r.points:
            gl.glPointSize(self.point_size)
        if r.indexed:
            gl.glDrawElementsInstanced(r.mode, r.count, gl.GL_UNSIGNED_INT, ctypes.c_void_p(0), r.n_instances)
        else:
            raw.DrawArraysInstanced(r.mode, 0, r.count, r.n_instances)
        self._reset_active_textures()

    def _finish_pass(self, flags) -> None:
        """Resolve the multisampled colour (offscreen framebuffers) and flush."""
        if flags & RenderFlags.OFFSCREEN:
            w, h = self._main_fb_dims
            gl.glBindFramebuffer(gl.GL_READ_FRAMEBUFFER, self._main_fb_ms)
            gl.glBindFramebuffer(gl.GL_DRAW_FRAMEBUFFER, self._main_fb)
            gl.glBlitFramebuffer(0, 0, w, h, 0, 0, w, h, gl.GL_COLOR_BUFFER_BIT, gl.GL_LINEAR)
        self._offscreen_pass = bool(flags & RenderFlags.OFFSCREEN)
        gl.glFlush()

    def read_color(self) -> np.ndarray:
        """(H, W, 3) uint8 RGB of the last colour pass (:meth:`_forward_pass` with a
        ``draw_list``), rows top-down."""
        if self._offscreen_pass:
            gl.glBindFramebuffer(gl.GL_READ_FRAMEBUFFER, self._main_fb)
            gl.glReadBuffer(gl.GL_COLOR_ATTACHMENT0)
        else:  # OSMesa: pyrender draws into the window-system buffer
            gl.glBindFramebuffer(gl.GL_READ_FRAMEBUFFER, 0)
            gl.glReadBuffer(gl.GL_FRONT)
        rgb = np.empty((self.viewport_height, self.viewport_width, 3), dtype=np.uint8)
        return read_pixels_top_down(gl.GL_RGB, gl.GL_UNSIGNED_BYTE, rgb)
