"""``synth``: list scenarios, render them.

    synth list [DIR]
    synth render SCENARIO.yaml -o OUT_DIR [--frames] [--preview] [--platform egl|osmesa] [--seed N]
                 [--resolution WxH] [--duration S] [--overwrite]
    synth --version

Errors (a malformed scenario, an unusable output directory, no GL platform)
print one message naming the file and the problem and exit with status 2.
SIGINT / SIGTERM stop it with one line and status 130 / 143, leaving no
partial output (docs/reliability.md).
"""
from __future__ import annotations

from . import __version__, interrupts

interrupts.install_for_console(__name__, "synth")  # first: a Ctrl-C while the imports below load is reported

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from .budget import budget_from_env, check_budget
from .camera import CameraError
from .outputs import OutputError
from .scenario import Scenario, ScenarioError, list_scenarios, load_scenario, scenario_from_dict

__all__ = ["main", "apply_overrides"]

DEFAULT_SCENARIO_DIR = Path(__file__).resolve().parent.parent / "scenarios"


def _parse_resolution(text: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` → (width, height); only the form is checked here, the
    values like the file's ``resolution`` (by :func:`apply_overrides`)."""
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 320x240, found {text[:60]!r}")
    return w, h


#: Scenario fields a flag overrides: errors in them name the flag.
_FLAG_OF_FIELD = {"resolution[0]": "--resolution (width)", "resolution[1]": "--resolution (height)",
                  "resolution": "--resolution", "duration_s": "--duration"}


def apply_overrides(scenario: Scenario, resolution: tuple[int, int] | None = None,
                    duration_s: float | None = None) -> Scenario:
    """A scenario at another resolution (K scaled with the image, pixel centres
    kept: c' = (c + ½)·s − ½) and/or cut to a shorter duration.

    The new values are checked exactly like the file's keys — the scenario's
    plain form (``Scenario.as_dict``) is edited and read again — and an error
    names the flag (``--resolution``, ``--duration``) with what the key allows.
    """
    if resolution is None and duration_s is None:
        return scenario
    resolved = scenario.as_dict()
    if resolution is not None and tuple(resolution) != (scenario.width, scenario.height):
        w, h = resolution
        resolved["resolution"] = [w, h]
        sane = all(isinstance(v, int) and not isinstance(v, bool) and 0 < v <= 10 ** 6 for v in (w, h))
        if sane:  # (otherwise the resolution check below refuses it before the camera is read)
            sx, sy = w / scenario.width, h / scenario.height
            K = np.array(scenario.camera.K, dtype=np.float64)
            K[0, 0] *= sx
            K[0, 1] *= sx
            K[1, 1] *= sy
            K[0, 2] = (K[0, 2] + 0.5) * sx - 0.5
            K[1, 2] = (K[1, 2] + 0.5) * sy - 0.5
            resolved["camera"]["K"] = K.tolist()  # the plain form's camera always gives K
    if duration_s is not None:
        finite = isinstance(duration_s, (int, float)) and not isinstance(duration_s, bool) and math.isfinite(duration_s)
        # render only the first S seconds: a longer S is the whole scenario
        resolved["duration_s"] = min(duration_s, scenario.duration_s) if finite else duration_s
    try:
        return scenario_from_dict(resolved, source=scenario.source)
    except ScenarioError as exc:
        flag = _FLAG_OF_FIELD.get(exc.field_path)
        if flag is None:
            raise
        raise ScenarioError(exc.source, flag, exc.expected, exc.found) from None


def _cmd_list(args: argparse.Namespace) -> int:
    for path, name, description in list_scenarios(Path(args.directory)):
        print(f"{name:<20} {path}  {description}")
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    with interrupts.deferred():  # trimesh's optional imports swallow any exception raised inside them
        from .generate import RenderOptions, render_scenario

    scenario = load_scenario(args.scenario, seed=args.seed)
    scenario = apply_overrides(scenario, args.resolution, args.duration)
    budget = budget_from_env(memory_gib=args.max_memory_gib, disk_gib=args.max_disk_gib, time_h=args.max_time_h)
    check_budget(scenario, budget, frames_png=args.frames, preview=args.preview)  # before anything is built
    out = render_scenario(scenario, args.output, RenderOptions(
        frames_png=args.frames, preview=args.preview, platform=args.platform, progress=not args.quiet),
        overwrite=args.overwrite)
    print(f"wrote {out} ({scenario.n_frames} frames, {scenario.width}×{scenario.height})")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="synth", description="Synthetic traffic scenes with exact 3-D ground truth")
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__} (traffic-synth)")
    sub = p.add_subparsers(dest="command", required=True)
    pl = sub.add_parser("list", help="the scenarios shipped in scenarios/, one line each")
    pl.add_argument("directory", metavar="DIR", nargs="?", default=str(DEFAULT_SCENARIO_DIR),
                    help="a directory of scenario YAML files (default: the shipped scenarios/)")
    pl.set_defaults(func=_cmd_list)
    pr = sub.add_parser("render", help="render a scenario into a run directory")
    pr.add_argument("scenario", metavar="SCENARIO.yaml",
                    help="scenario YAML file (see `synth list` and docs/scenarios.md)")
    pr.add_argument("-o", "--output", required=True, help="run directory to write (atomically)")
    pr.add_argument("--overwrite", action="store_true",
                    help="replace synth's own files in OUT_DIR even if it holds others (those are kept)")
    pr.add_argument("--frames", action="store_true", help="also write frames/NNNNNN.png")
    pr.add_argument("--preview", action="store_true", help="also write preview.mp4 with the ground truth drawn")
    pr.add_argument("--platform", choices=("egl", "osmesa"), default=None,
                    help="OpenGL platform (default: EGL, falling back to OSMesa)")
    pr.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    pr.add_argument("--resolution", type=_parse_resolution, default=None, help="override WIDTHxHEIGHT (K scales)")
    pr.add_argument("--duration", type=float, default=None, help="render only the first S seconds")
    pr.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    for flag, var, default, what in (("--max-memory-gib", "SYNTH_MAX_MEMORY_GIB", 4, "peak memory (GiB)"),
                                     ("--max-disk-gib", "SYNTH_MAX_DISK_GIB", 20, "disk written (GiB)"),
                                     ("--max-time-h", "SYNTH_MAX_TIME_H", 2, "rendering time (hours)")):
        pr.add_argument(flag, type=float, default=None, metavar="N",
                        help=f"budget: refuse a render estimated past N {what} (default {default}, or ${var})")
    pr.set_defaults(func=_cmd_render)
    return p


def main(argv: list[str] | None = None) -> int:
    """The ``synth`` command; returns its exit status (SIGINT/SIGTERM: 130/143)."""
    return interrupts.run_command("synth", _main, argv)


def _main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ScenarioError, CameraError, OutputError) as exc:
        print(f"synth: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # disk full, permissions … while writing: the partial run is already removed
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"synth: error: {where}{exc.strerror or exc}; nothing was written", file=sys.stderr)
        return 2
    except RuntimeError as exc:  # e.g. no OpenGL platform: the message says what to install
        print(f"synth: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
