"""``tracker``: run, evaluate and compare vehicle trackers.

    tracker methods
    tracker detectors
    tracker detect RUN_DIR [-o DETS_DIR] [--detector NAME] [--param KEY=VALUE ...] [--overwrite]
                   [--noise S] [--miss P] [--fp N] [--merge P] [--fragment P] [--seed N]   (oracle)
    tracker run RUN_DIR --method NAME [-o OUT_DIR] [--detections DETS_DIR] [--param KEY=VALUE ...] [--overwrite]
    tracker eval RUN_DIR TRACKS [-o OUT_DIR] [--min-visible-fraction F] [--overwrite]
    tracker bench [--scenarios NAME ...] [--methods NAME ...] [--detectors own,mog2,oracle:low,...] [--runs DIR]
                  -o REPORT_DIR [--overwrite] [-q]
    tracker plates RUN_DIR -o DIR [--tracks TRACKS_DIR] [--min-plate-px PX] [--gap-frames N] [--overwrite]
    tracker --version

Errors (unusable input, an unknown method or parameter, tracks that do not
match the ground truth, an output directory that holds someone else's files)
print one message naming the file and the problem and exit with status 2;
nothing is left half-written.  SIGINT / SIGTERM stop it with one line and
status 130 / 143 (docs/reliability.md).
"""
from __future__ import annotations

from synth import __version__ as synth_version
from synth import interrupts

interrupts.install_for_console(__name__, "tracker")  # first: a Ctrl-C while the imports below load is reported

import argparse
import sys
from pathlib import Path

from .io import InputError
from .methods import REGISTRY as METHODS
from .methods import ParamError, PluginError

__all__ = ["main"]


def _parse_kv(items: list[str]) -> dict[str, str]:
    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ParamError(f"--param: expected KEY=VALUE, found {item!r}")
        out[key.strip()] = value.strip()
    return out


def _list(registry, flag) -> int:
    """One line per usable component; a plugin that cannot be used: its problem on stderr, status 2."""
    problems = registry.check()
    for name in registry.names():
        try:
            cls = registry.get(name)
        except PluginError:
            continue
        print(f"{name:<10} {cls.summary}{flag(cls)}")
    for p in problems:
        print(f"tracker: error: {p}", file=sys.stderr)
    return 2 if problems else 0


def _cmd_methods(args: argparse.Namespace) -> int:
    from .anchors import ANCHORS, AnchorError, import_library, library_version, missing_anchors

    status = _list(METHODS, lambda cls: " [tracks given detections only]" if cls.needs_detections
                   else (" [--detections]" if cls.accepts_detections else ""))
    for anchor in ANCHORS:  # an installed anchor whose library does not import is unusable: say so
        if anchor.installed:
            try:
                import_library(anchor.name)
            except AnchorError as exc:
                print(f"tracker: error: {exc}", file=sys.stderr)
                status = 2
    installed = sorted({f"{a.distribution} {library_version(a)}" for a in ANCHORS if a.installed})
    if installed:
        print(f"(anchors: {', '.join(installed)}; docs/anchors.md)")
    missing = missing_anchors()
    if missing:
        print("optional anchor trackers not installed (make installs them; docs/anchors.md):")
        for a in missing:
            print(f"  {a.name:<10} needs {a.distribution}: {a.install}")
    return status


def _cmd_detectors(args: argparse.Namespace) -> int:
    from .detectors import REGISTRY as DETECTORS

    return _list(DETECTORS, lambda cls: "")


#: ``tracker detect`` shortcuts for oracle parameters (flag → parameter(s)).
_ORACLE_FLAGS = {"noise": ("position_noise", "scale_noise"), "position_noise": ("position_noise",),
                 "scale_noise": ("scale_noise",), "miss": ("miss",), "fp": ("fp",), "merge": ("merge",),
                 "fragment": ("fragment",), "seed": ("seed",)}


def _cmd_detect(args: argparse.Namespace) -> int:
    with interrupts.deferred():
        from .runner import detect_sequence

    overrides = _parse_kv(args.param)
    given = [f for f in _ORACLE_FLAGS if getattr(args, f) is not None]
    if given and args.detector != "oracle":
        raise ParamError(f"--{given[0].replace('_', '-')}: an oracle parameter; the detector is {args.detector!r} "
                         "(add --detector oracle)")
    for flag in given:
        for key in _ORACLE_FLAGS[flag]:
            overrides[key] = str(getattr(args, flag))
    res = detect_sequence(args.run_dir, args.detector, args.output, overrides, overwrite=args.overwrite)
    gt = " — made from the GROUND TRUTH (an evaluation tool)" if res.uses_ground_truth else ""
    print(f"{res.detector}: {res.n_frames} frames, {res.n_detections} detections{gt} → {res.out_dir}")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    with interrupts.deferred():  # a library swallowing an exception inside its import cannot lose the signal
        from .runner import track_sequence

    res = track_sequence(args.run_dir, args.method, args.output, _parse_kv(args.param), overwrite=args.overwrite,
                         detections=args.detections)
    print(f"{res.method}: {res.n_frames} frames, {res.fps:.1f} frames/s ({res.fps_with_decode:.1f} with decoding) "
          f"→ {res.out_dir}")
    return 0


def _cmd_eval(args: argparse.Namespace) -> int:
    with interrupts.deferred():
        from .eval import evaluate, metrics_table, write_metrics

    result = evaluate(args.run_dir, args.tracks, min_visible_fraction=args.min_visible_fraction)
    tracks = Path(args.tracks)
    out = Path(args.output) if args.output else (tracks if tracks.is_dir() else tracks.parent)
    path = write_metrics(result, out, overwrite=args.overwrite, beside_tracks=not args.output)
    print(metrics_table(result))
    print(f"→ {path}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    with interrupts.deferred():
        from .bench import run_bench
        from .provenance import command_line

    report = run_bench(scenarios=args.scenarios, methods=args.methods, runs_dir=Path(args.runs),
                       out_dir=Path(args.output), scenario_dir=Path(args.scenario_dir), overlays=not args.no_overlays,
                       render_args=args.render_arg, overwrite=args.overwrite, detectors=args.detectors,
                       progress=False if args.quiet else None, command=command_line(args.argv, "tracker"))
    print(f"→ {report}")
    return 0


def _cmd_plates(args: argparse.Namespace) -> int:
    with interrupts.deferred():
        from .plates.extract import ViewRule
        from .plates.report import plates_report

    try:
        rule = ViewRule(min_plate_px=args.min_plate_px, gap_frames=args.gap_frames)
    except ValueError as exc:
        raise ParamError(f"--{str(exc).split(':')[0].replace('_', '-')}: {str(exc).split(': ', 1)[1]}") from None
    rep = plates_report(args.run_dir, args.output, args.tracks, overwrite=args.overwrite, rule=rule)
    for row in rep.summary:
        print(f"{row['mode']:<13} {row['method']:<8} rank-1 {row['rank1']:.0%}  worst margin {row['worst_margin']:+.3f}")
    print(f"→ {rep.out_dir}")
    return 0


_OVERWRITE_HELP = "replace the tool's own previous files in the output even if it holds others (those are kept)"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tracker", description=__doc__.split("\n\n")[0])
    p.add_argument("--version", action="version", version=f"%(prog)s {synth_version} (traffic-synth)")
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("methods", help="list the registered tracking methods (built in and plugins)"
                   ).set_defaults(func=_cmd_methods)
    sub.add_parser("detectors", help="list the registered detectors (built in and plugins)"
                   ).set_defaults(func=_cmd_detectors)

    d = sub.add_parser(
        "detect", help="detect vehicles in a run directory, per frame, apart from any tracker",
        description="Write detections.jsonl, det.txt (MOTChallenge) and detect.json.  --detector oracle is an "
                    "EVALUATION TOOL: it reads the run's ground truth (ground_truth.jsonl) and degrades its visible "
                    "boxes in seeded ways (--noise, --miss, --fp, --merge, --fragment, --seed); its output says so.")
    d.add_argument("run_dir", metavar="RUN_DIR",
                   help="a run directory (video.mp4 + camera.json; ground_truth.jsonl for oracle)")
    d.add_argument("-o", "--output", help="output directory (default RUN_DIR/detections/DETECTOR)")
    d.add_argument("--detector", "-d", default="mog2",
                   help="a registered detector (see `tracker detectors`; default mog2)")
    d.add_argument("--param", "-p", action="append", default=[], metavar="KEY=VALUE",
                   help="override a detector parameter, e.g. var_threshold=30 (mog2) or touch_px=2 (oracle)")
    d.add_argument("--overwrite", action="store_true", help=_OVERWRITE_HELP)
    g = d.add_argument_group("oracle (reads the ground truth)")
    g.add_argument("--noise", type=float, help="σ of position and size noise, as a fraction of the box size")
    g.add_argument("--position-noise", type=float, dest="position_noise", help="σ of position noise only")
    g.add_argument("--scale-noise", type=float, dest="scale_noise", help="σ of size noise only")
    g.add_argument("--miss", type=float, help="probability that a vehicle's box is missed")
    g.add_argument("--fp", type=float, help="mean false-positive boxes per frame")
    g.add_argument("--merge", type=float, help="probability that touching vehicles' boxes merge into one")
    g.add_argument("--fragment", type=float, help="probability that a box is split in two")
    g.add_argument("--seed", type=int, help="seed of every draw (default 0); same seed → same detections")
    d.set_defaults(func=_cmd_detect)

    r = sub.add_parser("run", help="track a run directory (video.mp4 + camera.json)")
    r.add_argument("run_dir", metavar="RUN_DIR",
                   help="a run directory (video.mp4 + camera.json), e.g. from `synth render`")
    r.add_argument("--method", "-m", required=True, help="a registered method (see `tracker methods`)")
    r.add_argument("-o", "--output", help="output directory (default RUN_DIR/tracks/METHOD)")
    r.add_argument("--overwrite", action="store_true", help=_OVERWRITE_HELP)
    r.add_argument("--detections", metavar="DETS_DIR",
                   help="track these detections (a `tracker detect` output) instead of the method's own detector; "
                        "default output RUN_DIR/tracks/METHOD+DETS_NAME")
    r.add_argument("--param", "-p", action="append", default=[], metavar="KEY=VALUE",
                   help="override a method parameter, e.g. gate_chi2=12 or detector.var_threshold=30")
    r.set_defaults(func=_cmd_run)

    e = sub.add_parser("eval", help="score tracks against the run's ground truth")
    e.add_argument("run_dir", metavar="RUN_DIR",
                   help="the run directory whose ground_truth.jsonl scores the tracks")
    e.add_argument("tracks", metavar="TRACKS",
                   help="a tracks directory (tracks.jsonl), a tracks.jsonl, or a MOTChallenge text file "
                        "(tracks.txt or any tracker's MOT17-format file)")
    e.add_argument("-o", "--output",
                   help="where metrics.json and metrics.md go (default TRACKS, or the directory holding it)")
    e.add_argument("--overwrite", action="store_true", help=_OVERWRITE_HELP)
    e.add_argument("--min-visible-fraction", type=float, default=0.0,
                   help="vehicles less visible than this are don't care (default 0: score every visible one)")
    e.set_defaults(func=_cmd_eval)

    b = sub.add_parser("bench", help="every method × scenario: one report with table, plots and overlay videos")
    b.add_argument("--scenarios", nargs="+", help="scenario names (default: every scenarios/*.yaml)")
    b.add_argument("--methods", nargs="+",
                   help="NAME or NAME:KEY=VALUE[,KEY=VALUE...] (a variant); default: all that run on the --detectors")
    b.add_argument("--detectors", default="own", metavar="SOURCES",
                   help="what the methods track, comma-separated: own (each method's own detector; default), a "
                        "detector (mog2, …: `tracker detect` once per scenario, tracked by every method that takes "
                        "detections, the anchors among them), oracle:LEVEL (none, low, medium, high: the oracle, "
                        "seeded; docs/evaluation.md), e.g. --detectors mog2,oracle:low,oracle:medium,oracle:high")
    b.add_argument("--runs", default="runs", help="run directories, rendered with `synth render` when missing")
    b.add_argument("--scenario-dir", default="scenarios", help="where SCENARIO.yaml files are (default scenarios)")
    b.add_argument("--render-arg", action="append", default=[], metavar="ARG",
                   help="extra argument for `synth render` (repeat), e.g. --render-arg=--resolution=640x480")
    b.add_argument("--no-overlays", action="store_true", help="skip the overlay videos")
    b.add_argument("-q", "--quiet", action="store_true",
                   help="no progress bar (it is shown only on a terminal anyway)")
    b.add_argument("-o", "--output", required=True, help="report directory")
    b.add_argument("--overwrite", action="store_true", help=_OVERWRITE_HELP)
    b.set_defaults(func=_cmd_bench)
    _add_plates_parser(sub)
    return p


def _add_plates_parser(sub) -> None:
    pl = sub.add_parser("plates", help="Table I: plate self-similarity of every vehicle against itself ~20 frames later",
                        description="Plate similarity matrices (LSS, raw LSS, NCC), rank-1 and margins, with plates "
                                    "cut at the ground-truth corners (reads ground_truth.jsonl: an evaluation) and, "
                                    "with --tracks, localised from a 3-D method's tracks (docs/plates.md).")
    pl.add_argument("run_dir", metavar="RUN_DIR", help="a run directory (video.mp4, camera.json, ground_truth.jsonl)")
    pl.add_argument("-o", "--output", required=True, help="output directory (plates.json, plates.md, plates.png)")
    pl.add_argument("--tracks", metavar="TRACKS_DIR", help="a 3-D method's tracks (pose + shape): the tracker mode")
    pl.add_argument("--min-plate-px", type=float, default=60.0, help="a plate view's least long edge (px; default 60)")
    pl.add_argument("--gap-frames", type=int, default=20, help="frames between the two views (default 20)")
    pl.add_argument("--overwrite", action="store_true", help=_OVERWRITE_HELP)
    pl.set_defaults(func=_cmd_plates)


def main(argv: list[str] | None = None) -> int:
    """The ``tracker`` command; returns its exit status (SIGINT/SIGTERM: 130/143)."""
    return interrupts.run_command("tracker", _main, argv)


def _main(argv: list[str] | None = None) -> int:
    from synth.outputs import OutputError

    from .eval.groundtruth import EvalError

    args = build_parser().parse_args(argv)
    args.argv = list(argv) if argv is not None else sys.argv[1:]  # the command, as recorded by `tracker bench`
    try:
        return args.func(args)
    except (InputError, ParamError, EvalError, OutputError, PluginError) as exc:
        print(f"tracker {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
