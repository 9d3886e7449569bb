"""The layout's rules (docs/architecture.md, "Import rules"): what may import what, and
how large a module or a function may grow.  Pure: the source is parsed, never imported."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: what `tracker` may use of `synth`: the vehicle model, the camera, the run format and
#: the process plumbing every command shares
TRACKER_MAY_USE = ("synth.vehicle", "synth.camera", "synth.run", "synth.outputs", "synth.interrupts",
                   "synth.__version__")
MAX_MODULE_LINES = 500
MAX_FUNCTION_LINES = 80


def _modules(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


def _imported(path: Path, root: Path = ROOT) -> list[tuple[int, str]]:
    """(line, dotted name) of every import in ``path`` (a module under ``root``), relative
    imports resolved; for ``from a import b`` both ``a`` and ``a.b`` (b may be a module)."""
    pkg = list(path.relative_to(root).parts[:-1])
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = pkg[: len(pkg) - node.level + 1] if node.level else []
            mod = ".".join(base + ([node.module] if node.module else []))
            out.append((node.lineno, mod))
            out += [(node.lineno, f"{mod}.{a.name}") for a in node.names]
    return out


def _is_within(name: str, prefixes) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def test_synth_never_imports_tracker():
    bad = [f"{p.relative_to(ROOT)}:{line}: {name}" for p in _modules("synth")
           for line, name in _imported(p) if _is_within(name, ("tracker",))]
    assert not bad, "synth must not depend on tracker:\n" + "\n".join(bad)


def test_tracker_uses_only_the_model_camera_and_run_format_of_synth():
    bad = []
    for p in _modules("tracker"):
        names = _imported(p)
        for line, name in names:
            if not _is_within(name, ("synth",)) or _is_within(name, TRACKER_MAY_USE):
                continue
            # `from synth import interrupts` lists `synth` and `synth.interrupts`: the bare
            # package is fine when what is taken from it is allowed
            if name == "synth" and all(_is_within(n, TRACKER_MAY_USE) for ln, n in names
                                       if ln == line and n.startswith("synth.")):
                continue
            bad.append(f"{p.relative_to(ROOT)}:{line}: {name}")
    assert not bad, f"tracker may use of synth only {', '.join(TRACKER_MAY_USE)}:\n" + "\n".join(bad)


@pytest.mark.parametrize("package", ["synth", "tracker"])
def test_no_module_over_500_lines(package):
    big = [f"{p.relative_to(ROOT)}: {n} lines" for p in _modules(package)
           if (n := p.read_text().count("\n")) > MAX_MODULE_LINES]
    assert not big, f"modules over {MAX_MODULE_LINES} lines (split them by concept):\n" + "\n".join(big)


@pytest.mark.parametrize("package", ["synth", "tracker"])
def test_no_function_over_80_lines(package):
    long = []
    for p in _modules(package):
        for node in ast.walk(ast.parse(p.read_text(), str(p))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    long.append(f"{p.relative_to(ROOT)}:{node.lineno}: {node.name}() is {n} lines")
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines (one call per step):\n" + "\n".join(long)


def test_the_import_scan_resolves_relative_imports(tmp_path):
    """A tracker module importing synth.world, or tracker.methods relatively, is seen as such."""
    (tmp_path / "tracker" / "eval").mkdir(parents=True)
    bad = tmp_path / "tracker" / "eval" / "bad.py"
    bad.write_text("from synth.world import World\nfrom synth import camera\nfrom ..methods import base\n")
    found = {n for _, n in _imported(bad, tmp_path)}
    assert {"synth.world", "synth.camera", "tracker.methods", "tracker.methods.base"} <= found
    assert not _is_within("synth.world", TRACKER_MAY_USE) and _is_within("synth.camera", TRACKER_MAY_USE)
