"""``tracker bench``: every method on every scenario, one report.

For each scenario a run directory ``RUNS/NAME`` is used, rendered first with
``synth render scenarios/NAME.yaml -o RUNS/NAME`` (a subprocess) when it
does not exist.  Every method tracks it, is evaluated, and the report
directory receives ``index.md``, ``index.html``, ``bench.json``, per-scenario
plots, overlay videos and each method's tracks and metrics.

``detectors`` (``--detectors own,mog2,oracle:low,…``, :mod:`tracker.sources`)
chooses what the methods track: ``own`` (each method's own detector, the
default) and detections made once per scenario by ``tracker detect``
(``detections/SCENARIO/SOURCE/`` in the report), which every method that
accepts detections tracks — the anchor trackers (tracker/anchors/) among them.
The report then has one table per source and, for oracle levels, a plot of
IDF1 against the noise level.
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Sequence

from .eval.evaluate import _jsonable, evaluate, write_metrics
from .eval.groundtruth import EvalError, read_ground_truth
from .eval.comparison import plot_idf1_vs_noise, source_tables, summary_table
from .eval.report import html_report, markdown_table, overlay_video, plot_per_frame
from synth import interrupts
from synth.outputs import OutputDir

from .io import InputError, read_tracks
from .methods import ParamError, get_method, method_names
from .runner import detect_sequence, track_sequence
from .sources import ORACLE_LEVELS, DetectionSource, parse_sources

__all__ = ["BenchError", "run_bench", "ensure_rendered", "synth_command"]


class BenchError(InputError):
    """A scenario cannot be rendered or found."""


def synth_command() -> list[str]:
    """The synth CLI: the console script beside this Python, else ``python -m synth.cli``."""
    exe = Path(sys.executable).parent / "synth"
    if exe.is_file():
        return [str(exe)]
    found = shutil.which("synth")
    return [found] if found else [sys.executable, "-m", "synth.cli"]


def ensure_rendered(scenario_file: Path, run_dir: Path, extra_args: Sequence[str] = (), timeout_s: float = 3600) -> Path:
    """Render ``scenario_file`` into ``run_dir`` unless it already holds a run."""
    if (run_dir / "video.mp4").is_file() and (run_dir / "ground_truth.jsonl").is_file():
        return run_dir
    if not scenario_file.is_file():
        raise BenchError(f"{scenario_file}: scenario file not found")
    cmd = synth_command() + ["render", str(scenario_file), "-o", str(run_dir), *extra_args]
    returncode, out, err = _run_child(cmd, timeout_s)
    if returncode is None:
        raise BenchError(f"{scenario_file}: `{' '.join(cmd)}` did not finish within {timeout_s:g} s; stopped it")
    if returncode != 0:
        tail = (err or out).strip().splitlines()[-5:]
        raise BenchError(f"{scenario_file}: `{' '.join(cmd)}` failed (exit {returncode}): " + " | ".join(tail))
    return run_dir


def _run_child(cmd: list[str], timeout_s: float) -> tuple[int | None, str, str]:
    """Run ``cmd``; (exit status or None on timeout, stdout, stderr).  Interrupted here
    (SIGINT, SIGTERM) or past the timeout, the child gets SIGTERM first — it then
    removes its partial output — and SIGKILL only if it has not ended 10 s later."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        out, err = proc.communicate(timeout=timeout_s)
        return proc.returncode, out, err
    except subprocess.TimeoutExpired:
        _stop_child(proc)
        return None, "", ""
    except BaseException:
        _stop_child(proc)
        raise


def _stop_child(proc: subprocess.Popen) -> None:
    with interrupts.shielded():
        if proc.poll() is None:
            proc.terminate()
        try:
            proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()


def run_bench(scenarios: Sequence[str] | None, methods: Sequence[str] | None, runs_dir: Path, out_dir: Path,
              scenario_dir: Path = Path("scenarios"), overlays: bool = True, render_args: Sequence[str] = (),
              overwrite: bool = False, detectors: str | Sequence[str] | None = None) -> Path:
    """Run the bench; returns the path of ``index.html``.

    ``out_dir`` is checked before any work: an existing one is replaced only if it
    is a previous report holding nothing else, or with ``overwrite`` (then only
    the bench's own files are replaced; :class:`synth.outputs.OutputDir`).

    ``detectors``: the detection sources (:func:`tracker.sources.parse_sources`; default
    ``own``).  Each method runs on every source it can take: ``own`` for a method with a
    detector of its own, the others for a method that accepts detections; ``methods``
    defaults to every registered method that can run on one of them."""
    if not scenarios:
        scenarios = sorted(p.stem for p in Path(scenario_dir).glob("*.yaml"))
        if not scenarios:
            raise BenchError(f"{scenario_dir}: no scenario files (*.yaml)")
    sources, methods = _select(methods, detectors)
    results, plots, videos = [], {}, {}
    output = OutputDir(out_dir, "tracker-bench", overwrite=overwrite,
                       planned=("index.md", "index.html", "bench.json", "tracks/", "plots/", "overlays/",
                                "detections/"))
    with output as tmp:
        for dname in ("tracks", "plots", "overlays"):
            (tmp / dname).mkdir()
        for scen in scenarios:
            run_dir = ensure_rendered(Path(scenario_dir) / f"{scen}.yaml", Path(runs_dir) / scen, render_args)
            gt = read_ground_truth(run_dir)
            scen_results = []
            for src in sources:
                dets_rel = None if src.own else f"detections/{scen}/{src.label}"
                if dets_rel is not None:
                    detect_sequence(run_dir, src.detector, tmp / dets_rel, src.overrides)
                for m in (m for m in methods if src.takes(get_method(m))):
                    key = m if src.own else f"{m}+{src.label}"  # as `tracker run --detections` names it
                    tdir = tmp / "tracks" / scen / key
                    res = track_sequence(run_dir, m, tdir, detections=None if dets_rel is None else tmp / dets_rel)
                    r = evaluate(run_dir, tdir)
                    r["scenario"], r["detections_source"] = scen, src.name
                    if dets_rel is not None:  # where the detections end up, not the partial directory
                        r["detections"]["dir"] = str(Path(out_dir) / dets_rel)
                    write_metrics(r, tdir)
                    scen_results.append(r)
                    if overlays:
                        rel = f"overlays/{scen}__{key}.mp4"
                        overlay_video(tmp / rel, run_dir, gt, list(res.frames))
                        videos.setdefault(scen, []).append(rel)
            plot_per_frame(tmp / "plots" / f"{scen}.png", scen, _labelled(scen_results))
            plots[scen] = f"plots/{scen}.png"
            results += scen_results
        if plot_idf1_vs_noise(tmp / "plots" / "idf1_vs_oracle_noise.png", results, list(ORACLE_LEVELS)):
            plots["IDF1 against oracle noise"] = "plots/idf1_vs_oracle_noise.png"
        notes = ("HOTA/CLEAR/Identity from TrackEval on box IoU ≥ 0.5 against bbox_visible; totally occluded "
                 "vehicles are don't care (docs/evaluation.md). Recall per occlusion state; 'recall total' scores "
                 "the amodal box of totally occluded vehicles. fps: the method's update() only, measured in this bench.")
        md = ["# Tracker bench", "", notes, "", *_source_sections(results), markdown_table(_labelled(results)), ""]
        for scen in plots:
            md += [f"## {scen}", "", f"![{scen}]({plots[scen]})", ""] + [f"- [{v}]({v})" for v in videos.get(scen, [])] + [""]
        (tmp / "index.md").write_text("\n".join(md))
        (tmp / "index.html").write_text(html_report("Tracker bench", _labelled(results), plots, videos, notes))
        slim = [{k: v for k, v in r.items() if k != "per_frame"} for r in results]
        (tmp / "bench.json").write_text(json.dumps(_jsonable(slim), indent=1) + "\n")
    return Path(out_dir) / "index.html"


def _select(methods: Sequence[str] | None, detectors: str | Sequence[str] | None
            ) -> tuple[list[DetectionSource], list[str]]:
    """The detection sources and the methods of a bench; a method named that can run on none
    of the sources is an error saying what to add."""
    try:
        sources = parse_sources(detectors if detectors else "own")
    except ParamError as exc:
        raise BenchError(str(exc)) from None
    for m in methods or ():
        try:
            get_method(m)
        except ParamError as exc:  # unknown, or an anchor whose library is missing: say how to install it
            raise BenchError(str(exc)) from None
    names = list(methods) if methods else method_names()
    runnable = [m for m in names if any(s.takes(get_method(m)) for s in sources)]
    if methods:
        for m in names:
            if m not in runnable:
                need = ("tracks given detections only: add a detection source, e.g. --detectors own,mog2"
                        if get_method(m).needs_detections else "has its own detector only: add own to --detectors")
                raise BenchError(f"method {m!r} cannot run on --detectors {','.join(s.name for s in sources)}: "
                                 f"it {need}")
    if not runnable:
        raise BenchError(f"no registered method can run on --detectors {','.join(s.name for s in sources)}")
    return sources, runnable


def _labelled(results: Sequence[dict]) -> list[dict]:
    """Results whose ``method`` names the detections too (``sort+mog2``) when not the method's own."""
    return [r if r.get("detections_source", "own") == "own"
            else {**r, "method": f"{r['method']}+{r['detections_source']}"} for r in results]


def _source_sections(results: Sequence[dict]) -> list[str]:
    """index.md's tables per detection source (when the bench ran on more than the methods' own)."""
    if all(r.get("detections_source", "own") == "own" for r in results):
        return []
    md = ["## Mean over the scenarios", "", summary_table(results, "HOTA"), "", summary_table(results, "IDF1"), ""]
    for src, table in source_tables(results):
        gt = " — oracle: made from the ground truth (association given detections of a known quality)" \
            if src.startswith("oracle") else ""
        md += [f"## Detections: {src}{gt}", "", table, ""]
    return md + ["## All figures", ""]
