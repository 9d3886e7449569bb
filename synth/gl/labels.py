"""The label pass: vehicle id, part code and depth, exact (single-sampled, flat).

Our own minimal program (``shaders/label.vert``, ``shaders/label.frag``) in
pyrender's GL context: every label mesh in one vertex buffer (x, y, z, part code
as float32), one draw call a vehicle (pyrender's SEG pass cost ~0.3 ms of Python a
node and drew into the 4× multisampled framebuffer, biasing depth), drawn into a
single-sampled RGBA8 + 24-bit depth framebuffer.  The colour encodes
``(vehicle id >> 8, vehicle id & 255, part code)`` (:func:`seg_color`); the depth
buffer is the depth of exactly those labels.  OpenGL is imported when a pass is
made: the platform must have been chosen first.
"""
from __future__ import annotations

import ctypes
from pathlib import Path
from typing import Sequence

import numpy as np

from .rawgl import check_gl_error, raw_gl, read_pixels_top_down

__all__ = ["LabelPass", "seg_color", "ids_of"]

SHADER_DIR = Path(__file__).resolve().parent / "shaders"


def seg_color(vehicle_id: int, code: int) -> tuple[int, int, int]:
    """The label-pass colour of a part: ``(id >> 8, id & 255, code)``, 0..255 each."""
    return (vehicle_id >> 8) & 0xFF, vehicle_id & 0xFF, int(code) & 0xFF


def ids_of(labels: np.ndarray) -> np.ndarray:
    """(H, W) uint16 vehicle ids of a label image (H, W, 4) uint8: id = 256 R + G,
    i.e. R, G read as one big-endian 16-bit number."""
    return labels.view(">u2")[..., 0].astype(np.uint16)


class LabelPass:
    """The label pass: every label mesh in one vertex buffer (x, y, z, part code as
    float32), one program, a single-sampled RGBA8 + 24-bit depth framebuffer.  One
    draw call a vehicle; pyrender's SEG pass cost ~0.3 ms of Python a node and drew
    into the 4× multisampled framebuffer.  GL calls need the context current."""

    def __init__(self, width: int, height: int):
        from OpenGL import GL as gl
        from OpenGL.GL import shaders

        self.gl, self.width, self.height = gl, width, height
        vert, frag = ((SHADER_DIR / name).read_text() for name in ("label.vert", "label.frag"))
        self.program = shaders.compileProgram(shaders.compileShader(vert, gl.GL_VERTEX_SHADER),
                                              shaders.compileShader(frag, gl.GL_FRAGMENT_SHADER),
                                              validate=False)
        self.loc = {n: gl.glGetUniformLocation(self.program, n) for n in ("P", "V", "M", "vehicle_id")}
        self.fbo = gl.glGenFramebuffers(1)
        self.colour_rb, self.depth_rb = gl.glGenRenderbuffers(2)
        gl.glBindRenderbuffer(gl.GL_RENDERBUFFER, self.colour_rb)
        gl.glRenderbufferStorage(gl.GL_RENDERBUFFER, gl.GL_RGBA8, width, height)
        gl.glBindRenderbuffer(gl.GL_RENDERBUFFER, self.depth_rb)
        gl.glRenderbufferStorage(gl.GL_RENDERBUFFER, gl.GL_DEPTH_COMPONENT24, width, height)
        gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, self.fbo)
        gl.glFramebufferRenderbuffer(gl.GL_FRAMEBUFFER, gl.GL_COLOR_ATTACHMENT0, gl.GL_RENDERBUFFER, self.colour_rb)
        gl.glFramebufferRenderbuffer(gl.GL_FRAMEBUFFER, gl.GL_DEPTH_ATTACHMENT, gl.GL_RENDERBUFFER, self.depth_rb)
        status = gl.glCheckFramebufferStatus(gl.GL_FRAMEBUFFER)
        if status != gl.GL_FRAMEBUFFER_COMPLETE:
            raise RuntimeError(f"label framebuffer incomplete (status 0x{int(status):x})")
        gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, 0)
        self.vao = gl.glGenVertexArrays(1)
        self.vbo = gl.glGenBuffers(1)
        self._chunks: list[np.ndarray] = []
        self._n_vertices = 0
        self._uploaded = 0

    def add(self, positions: np.ndarray, codes: np.ndarray) -> tuple[int, int]:
        """Queue a mesh (N, 3) float32 with per-vertex part codes; returns (first, count)."""
        chunk = np.empty((len(positions), 4), dtype=np.float32)
        chunk[:, :3] = positions
        chunk[:, 3] = codes
        self._chunks.append(chunk)
        first = self._n_vertices
        self._n_vertices += len(chunk)
        return first, len(chunk)

    def _upload(self) -> None:
        gl = self.gl
        data = np.ascontiguousarray(np.concatenate(self._chunks)) if self._chunks else np.zeros((1, 4), np.float32)
        gl.glBindVertexArray(self.vao)
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, self.vbo)
        gl.glBufferData(gl.GL_ARRAY_BUFFER, data.nbytes, data, gl.GL_STATIC_DRAW)
        gl.glEnableVertexAttribArray(0)
        gl.glVertexAttribPointer(0, 3, gl.GL_FLOAT, gl.GL_FALSE, 16, ctypes.c_void_p(0))
        gl.glEnableVertexAttribArray(1)
        gl.glVertexAttribPointer(1, 1, gl.GL_FLOAT, gl.GL_FALSE, 16, ctypes.c_void_p(12))
        gl.glBindVertexArray(0)
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, 0)
        self._chunks = [data] if self._chunks else []
        self._uploaded = self._n_vertices

    def draw(self, V: np.ndarray, P: np.ndarray, draws: Sequence[tuple[int, int, int, np.ndarray, bool]]) -> None:
        """Clear and draw ``(vehicle id, first, count, M (4, 4) float32, cull)`` in order;
        flushed, not read."""
        gl = self.gl
        if self._uploaded != self._n_vertices:
            self._upload()
        gl.glBindFramebuffer(gl.GL_DRAW_FRAMEBUFFER, self.fbo)
        gl.glViewport(0, 0, self.width, self.height)
        gl.glDisable(gl.GL_MULTISAMPLE)
        gl.glDisable(gl.GL_BLEND)
        gl.glDisable(gl.GL_SCISSOR_TEST)
        gl.glPolygonMode(gl.GL_FRONT_AND_BACK, gl.GL_FILL)
        gl.glEnable(gl.GL_DEPTH_TEST)
        gl.glDepthMask(gl.GL_TRUE)
        gl.glDepthFunc(gl.GL_LESS)
        gl.glDepthRange(0.0, 1.0)
        gl.glClearColor(0.0, 0.0, 0.0, 1.0)
        gl.glClear(gl.GL_COLOR_BUFFER_BIT | gl.GL_DEPTH_BUFFER_BIT)
        gl.glUseProgram(self.program)
        gl.glUniformMatrix4fv(self.loc["P"], 1, gl.GL_TRUE, P)
        gl.glUniformMatrix4fv(self.loc["V"], 1, gl.GL_TRUE, V)
        raw = raw_gl()
        raw.BindVertexArray(self.vao)
        gl.glCullFace(gl.GL_BACK)
        cull_on = None
        loc_M, loc_id = self.loc["M"], self.loc["vehicle_id"]
        Ms = np.ascontiguousarray(np.array([d[3] for d in draws], dtype=np.float32).reshape(-1, 4, 4))
        M_ptr = Ms.ctypes.data
        for i, (vid, first, count, _, cull) in enumerate(draws):
            if cull != cull_on:
                (raw.Enable if cull else raw.Disable)(gl.GL_CULL_FACE)
                cull_on = cull
            raw.UniformMatrix4fv(loc_M, 1, 1, M_ptr + 64 * i)  # transposed: row-major
            raw.Uniform1i(loc_id, vid)
            raw.DrawArrays(gl.GL_TRIANGLES, first, count)
        raw.BindVertexArray(0)
        raw.UseProgram(0)
        check_gl_error("label pass")
        gl.glFlush()

    def read_rgba(self) -> np.ndarray:
        """(H, W, 4) uint8 of the last draw (:func:`seg_color`: R, G = id high, low
        byte; B = part), rows top-down."""
        gl = self.gl
        gl.glBindFramebuffer(gl.GL_READ_FRAMEBUFFER, self.fbo)
        gl.glReadBuffer(gl.GL_COLOR_ATTACHMENT0)
        rgba = np.empty((self.height, self.width, 4), dtype=np.uint8)
        return read_pixels_top_down(gl.GL_RGBA, gl.GL_UNSIGNED_BYTE, rgba)

    def read_depth_m(self, znear_m: float, zfar_m: float) -> np.ndarray:
        """(H, W) float32 camera z of the last draw, 0 where nothing was drawn.

        d ∈ [0, 1] the window depth, z_ndc = 2 d − 1,
        z = 2 n f / (f + n − z_ndc (f − n))   (pyrender's linearisation, in float32 like it)
        """
        gl = self.gl
        gl.glBindFramebuffer(gl.GL_READ_FRAMEBUFFER, self.fbo)
        z = read_pixels_top_down(gl.GL_DEPTH_COMPONENT, gl.GL_FLOAT,
                                 np.empty((self.height, self.width), dtype=np.float32))
        sky = z == 1.0
        z *= 2.0
        z -= 1.0
        z *= zfar_m - znear_m
        np.subtract(zfar_m + znear_m, z, out=z)
        np.divide(2.0 * znear_m * zfar_m, z, out=z)
        z[sky] = 0.0
        return z

    def delete(self) -> None:
        gl = self.gl
        gl.glDeleteProgram(self.program)
        gl.glDeleteBuffers(1, [self.vbo])
        gl.glDeleteVertexArrays(1, [self.vao])
        gl.glDeleteFramebuffers(1, [self.fbo])
        gl.glDeleteRenderbuffers(2, [self.colour_rb, self.depth_rb])
