"""The GL backend's boundary and what it relies on in pyrender.

- only ``synth/gl/`` imports pyrender or OpenGL (an import scan of every module);
- importing the backend imports neither (the platform must be chosen first);
- ``shaders/mesh.frag`` is the installed pyrender's with only the light-loop bounds
  changed, and it is the shader the colour pass uses;
- the shaders are package data.
"""
import ast
import importlib.util
import subprocess
import sys
from fnmatch import fnmatch
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
GL_DIR = ROOT / "synth" / "gl"
SHADERS = GL_DIR / "shaders"
GL_MODULES = ("pyrender", "OpenGL")


def _imported_roots(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), str(path))
    roots = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            roots |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            roots.add(node.module.split(".")[0])
    return roots


def test_only_the_gl_package_imports_pyrender_or_opengl():
    offenders = []
    for top in ("synth", "tracker", "tools"):
        for path in (ROOT / top).rglob("*.py"):
            if GL_DIR in path.parents:
                continue
            bad = _imported_roots(path) & set(GL_MODULES)
            if bad:
                offenders.append(f"{path.relative_to(ROOT)}: {sorted(bad)}")
    assert not offenders, "pyrender/OpenGL imported outside synth/gl/: " + "; ".join(offenders)


def test_importing_the_backend_imports_no_gl():
    code = ("import sys, synth.gl, synth.renderer, synth.generate, synth.render_bench; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('OpenGL', 'pyrender')))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


@pytest.fixture(scope="module")
def pyrender_shader_dir() -> Path:
    spec = importlib.util.find_spec("pyrender")  # located without importing it (no GL)
    return Path(spec.origin).parent / "shaders"


def test_mesh_frag_differs_from_pyrenders_only_in_the_loop_bounds(pyrender_shader_dir):
    ours = (SHADERS / "mesh.frag").read_text()
    for token, uniform in {"SYNTH_N_DIRECTIONAL": "n_directional_lights", "SYNTH_N_POINT": "n_point_lights",
                           "SYNTH_N_SPOT": "n_spot_lights"}.items():
        assert ours.count(f"i < {token};") == 1, token
        ours = ours.replace(f"i < {token};", f"i < {uniform};")
    assert ours == (pyrender_shader_dir / "mesh.frag").read_text()


def test_shaders_are_package_data():
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    globs = config["tool"]["setuptools"]["package-data"]["synth.gl"]
    files = [p.relative_to(GL_DIR).as_posix() for p in SHADERS.iterdir() if p.suffix in (".vert", ".frag")]
    assert files and all(any(fnmatch(f, g) for g in globs) for f in files), (files, globs)


@pytest.mark.gl
def test_the_colour_pass_uses_the_specialised_shader(gl_platform):
    import hashlib
    import warnings

    import numpy as np

    from synth.assets import vehicle_parts
    from synth.camera import Camera
    from synth.gl import GLRenderer
    from synth.gl.programs import LIGHT_COUNT_DEFINES, PYRENDER_MESH_FRAG_SHA256, SHADER_DIR
    from synth.scenario import Lighting
    from synth.vehicle import preset

    spec = importlib.util.find_spec("pyrender")
    frag = Path(spec.origin).parent / "shaders" / "mesh.frag"
    assert hashlib.sha256(frag.read_bytes()).hexdigest() == PYRENDER_MESH_FRAG_SHA256
    cam = Camera.look_at((8.0, -6.0, 4.0), (0.0, 0.0, 0.7), 64, 48, hfov_deg=50.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no fallback to pyrender's own shader
        with GLRenderer(cam, (), Lighting(), gl_platform) as r:
            r.add_vehicle(1, vehicle_parts(preset("sedan"), (0.2, 0.3, 0.8), "AB-1", "eu"))
            r.render({1: np.eye(4)})
            programs = list(r._colour._program_cache._program_cache.values())
    mesh = [p for p in programs if Path(p.fragment_shader).name == "mesh.frag"]
    assert mesh and all(Path(p.fragment_shader) == SHADER_DIR / "mesh.frag" for p in mesh)
    assert all({k: p.defines[k] for k in LIGHT_COUNT_DEFINES} == {"SYNTH_N_DIRECTIONAL": 1, "SYNTH_N_POINT": 0,
                                                                  "SYNTH_N_SPOT": 0} for p in mesh)
