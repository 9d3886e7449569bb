"""``tracker``: run, evaluate and compare vehicle trackers.

    tracker methods
    tracker run RUN_DIR --method NAME [-o OUT_DIR] [--param KEY=VALUE ...] [--overwrite]
    tracker eval RUN_DIR TRACKS_DIR [-o OUT_DIR] [--min-visible-fraction F] [--overwrite]
    tracker bench [--scenarios NAME ...] [--methods NAME ...] [--runs DIR] -o REPORT_DIR [--overwrite]

Errors (unusable input, an unknown method or parameter, tracks that do not
match the ground truth, an output directory that holds someone else's files)
print one message naming the file and the problem and exit with status 2;
nothing is left half-written.  SIGINT / SIGTERM stop it with one line and
status 130 / 143 (docs/reliability.md).
"""
from __future__ import annotations

from synth import interrupts

interrupts.install_for_console(__name__, "tracker")  # first: a Ctrl-C while the imports below load is reported

import argparse
import sys
from pathlib import Path

from .io import InputError
from .methods import ParamError, get_method, method_names

__all__ = ["main"]


def _parse_kv(items: list[str]) -> dict[str, str]:
    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ParamError(f"--param: expected KEY=VALUE, found {item!r}")
        out[key.strip()] = value.strip()
    return out


def _cmd_methods(args: argparse.Namespace) -> int:
    for name in method_names():
        cls = get_method(name)
        print(f"{name:<10} {cls.summary}")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    with interrupts.deferred():  # a library swallowing an exception inside its import cannot lose the signal
        from .runner import track_sequence

    res = track_sequence(args.run_dir, args.method, args.output, _parse_kv(args.param), overwrite=args.overwrite)
    print(f"{res.method}: {res.n_frames} frames, {res.fps:.1f} frames/s ({res.fps_with_decode:.1f} with decoding) "
          f"→ {res.out_dir}")
    return 0


def _cmd_eval(args: argparse.Namespace) -> int:
    with interrupts.deferred():
        from .eval import evaluate, metrics_table, write_metrics

    result = evaluate(args.run_dir, args.tracks_dir, min_visible_fraction=args.min_visible_fraction)
    out = Path(args.output) if args.output else Path(args.tracks_dir)
    path = write_metrics(result, out, overwrite=args.overwrite, beside_tracks=not args.output)
    print(metrics_table(result))
    print(f"→ {path}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    with interrupts.deferred():
        from .bench import run_bench

    report = run_bench(scenarios=args.scenarios, methods=args.methods, runs_dir=Path(args.runs),
                       out_dir=Path(args.output), scenario_dir=Path(args.scenario_dir), overlays=not args.no_overlays,
                       render_args=args.render_arg, overwrite=args.overwrite)
    print(f"→ {report}")
    return 0


_OVERWRITE_HELP = "replace the tool's own previous files in the output even if it holds others (those are kept)"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tracker", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("methods", help="list the registered tracking methods").set_defaults(func=_cmd_methods)

    r = sub.add_parser("run", help="track a run directory (video.mp4 + camera.json)")
    r.add_argument("run_dir")
    r.add_argument("--method", "-m", required=True, help="a registered method (see `tracker methods`)")
    r.add_argument("-o", "--output", help="output directory (default RUN_DIR/tracks/METHOD)")
    r.add_argument("--overwrite", action="store_true", help=_OVERWRITE_HELP)
    r.add_argument("--param", "-p", action="append", default=[], metavar="KEY=VALUE",
                   help="override a method parameter, e.g. gate_chi2=12 or detector.var_threshold=30")
    r.set_defaults(func=_cmd_run)

    e = sub.add_parser("eval", help="score tracks against the run's ground truth")
    e.add_argument("run_dir")
    e.add_argument("tracks_dir")
    e.add_argument("-o", "--output", help="where metrics.json and metrics.md go (default TRACKS_DIR)")
    e.add_argument("--overwrite", action="store_true", help=_OVERWRITE_HELP)
    e.add_argument("--min-visible-fraction", type=float, default=0.0,
                   help="vehicles less visible than this are don't care (default 0: score every visible one)")
    e.set_defaults(func=_cmd_eval)

    b = sub.add_parser("bench", help="every method × scenario: one report with table, plots and overlay videos")
    b.add_argument("--scenarios", nargs="+", help="scenario names (default: every scenarios/*.yaml)")
    b.add_argument("--methods", nargs="+", help="method names (default: all registered)")
    b.add_argument("--runs", default="runs", help="run directories, rendered with `synth render` when missing")
    b.add_argument("--scenario-dir", default="scenarios")
    b.add_argument("--render-arg", action="append", default=[], metavar="ARG",
                   help="extra argument for `synth render` (repeat), e.g. --render-arg=--resolution=640x480")
    b.add_argument("--no-overlays", action="store_true", help="skip the overlay videos")
    b.add_argument("-o", "--output", required=True, help="report directory")
    b.add_argument("--overwrite", action="store_true", help=_OVERWRITE_HELP)
    b.set_defaults(func=_cmd_bench)
    return p


def main(argv: list[str] | None = None) -> int:
    """The ``tracker`` command; returns its exit status (SIGINT/SIGTERM: 130/143)."""
    return interrupts.run_command("tracker", _main, argv)


def _main(argv: list[str] | None = None) -> int:
    from synth.outputs import OutputError

    from .eval.groundtruth import EvalError

    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (InputError, ParamError, EvalError, OutputError) as exc:
        print(f"tracker {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
