"""The OpenGL backend: the only package that imports pyrender or OpenGL.

:class:`GLRenderer` implements :class:`synth.renderer.Renderer` with pyrender
(EGL, or OSMesa as the fallback).  Modules, in the order a frame needs them:

- :mod:`~synth.gl.platform` — choose EGL / OSMesa before OpenGL is imported (probe
  in a fresh interpreter); :class:`GLUnavailableError` says what to install
- :mod:`~synth.gl.compat` — pyrender imported with the fixes it needs (each with
  its defect)
- :mod:`~synth.gl.context` — one offscreen context
- :mod:`~synth.gl.meshes` — parts as pyrender meshes and label vertices
- :mod:`~synth.gl.programs` — pyrender's shader programs made cheap, its mesh
  shader specialised to the scene's lights (``shaders/mesh.frag``)
- :mod:`~synth.gl.colour` — the lit colour pass (pyrender's ``Renderer``, its
  forward pass made cheap: the same image)
- :mod:`~synth.gl.labels` — the exact label pass (ids, parts, depth;
  ``shaders/label.*``)
- :mod:`~synth.gl.rawgl` — ctypes GL entry points, pixel read-back
- :mod:`~synth.gl.renderer` — :class:`GLRenderer`, the two passes together
- :mod:`~synth.gl.bare` — pyrender used the plain way (the benchmarks' reference)

Importing this package imports neither pyrender nor OpenGL: that happens when the
first renderer is made, after the platform is chosen.  docs/rendering.md.
"""
from .compat import import_pyrender
from .labels import seg_color
from .platform import INSTALL_HINTS, PLATFORMS, GLUnavailableError, probe_platform, select_platform
from .renderer import GLRenderer, gl_camera_pose, sun_pose

__all__ = ["GLRenderer", "GLUnavailableError", "INSTALL_HINTS", "PLATFORMS", "gl_camera_pose", "import_pyrender",
           "probe_platform", "seg_color", "select_platform", "sun_pose"]
