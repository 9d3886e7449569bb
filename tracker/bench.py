"""``tracker bench``: every method on every scenario, one report.

For each scenario a run directory ``RUNS/NAME`` is used, rendered first with
``synth render scenarios/NAME.yaml -o RUNS/NAME`` (a subprocess) when it
does not exist.  Every method tracks it, is evaluated, and the report
directory receives ``index.html`` (a static page: the table, links to every
method's metrics, plots, the overlay videos, the run's metadata), ``index.md``,
``bench.json`` (the figures and the metadata), per-scenario plots, overlay
videos and each method's tracks and metrics.  Paths inside the report are
relative to it, so it can be moved or served as it is.

``detectors`` (``--detectors own,mog2,oracle:low,…``, :mod:`tracker.sources`)
chooses what the methods track: ``own`` (each method's own detector, the
default) and detections made once per scenario by ``tracker detect``
(``detections/SCENARIO/SOURCE/`` in the report), which every method that
accepts detections tracks — the anchor trackers (tracker/anchors/) among them.
The report then has the mean HOTA and IDF1 (method × source), one table per
source and, for oracle levels, a plot of IDF1 against the noise level.

A method may be named with parameters, ``NAME:KEY=VALUE[,KEY=VALUE…]`` (the ``-p`` of
``tracker run``), so one bench compares variants of a method: ``--methods kcmk3d
kcmk3d:constrained.form=kernel2d pf3d`` (the paper's Table II, both kernel forms).  The
result is named as given; its files use the name with ``:`` and ``,`` as ``_``.
"""
from __future__ import annotations

import datetime as _dt
import json
import re
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Sequence

from .eval.comparison import labelled, plot_idf1_vs_noise, ran_on_detections, source_tables, summary_table
from .eval.evaluate import _jsonable, evaluate, write_metrics
from .eval.groundtruth import read_ground_truth
from .eval.page import html_page, result_files
from .eval.paper_tables import table2, table2_markdown
from .eval.report import markdown_table, overlay_video, plot_per_frame
from .plates.report import BENCH_SCENARIO, bench_section
from synth import interrupts
from synth.outputs import OutputDir

from .io import RUN_JSON, InputError
from .methods import ParamError, get_method, method_names, parse_params
from .provenance import command_line, run_metadata
from .runner import detect_sequence, track_sequence
from .sources import ORACLE_LEVELS, DetectionSource, parse_sources

__all__ = ["BenchError", "run_bench", "ensure_rendered", "render_command", "synth_command", "method_spec"]


class BenchError(InputError):
    """A scenario cannot be rendered or found."""


def method_spec(spec: str) -> tuple[str, dict[str, str]]:
    """``NAME`` or ``NAME:KEY=VALUE[,KEY=VALUE…]`` → (the registered method, its parameter overrides),
    checked: an unknown method, a malformed pair or a parameter the method refuses is a BenchError."""
    name, sep, rest = str(spec).partition(":")
    overrides: dict[str, str] = {}
    for pair in rest.split(",") if sep else ():
        key, eq, value = pair.partition("=")
        if not eq or not key.strip() or not value.strip():
            raise BenchError(f"--methods {spec!r}: expected NAME:KEY=VALUE[,KEY=VALUE...], found {pair!r}")
        overrides[key.strip()] = value.strip()
    try:
        parse_params(get_method(name).Params, overrides, name)
    except ParamError as exc:  # unknown, an anchor whose library is missing, or a parameter it refuses
        raise BenchError(f"--methods {spec!r}: {exc}") from None
    return name, overrides


def _file_name(key: str) -> str:
    """A result's name as a path component: ``:`` and ``,`` (a method's parameters) as ``_``."""
    return re.sub(r"[^A-Za-z0-9._+=-]", "_", key)


def synth_command() -> list[str]:
    """The synth CLI: the console script beside this Python, else ``python -m synth.cli``."""
    exe = Path(sys.executable).parent / "synth"
    if exe.is_file():
        return [str(exe)]
    found = shutil.which("synth")
    return [found] if found else [sys.executable, "-m", "synth.cli"]


def ensure_rendered(scenario_file: Path, run_dir: Path, extra_args: Sequence[str] = (), timeout_s: float = 3600) -> Path:
    """Render ``scenario_file`` into ``run_dir`` unless it already holds a run."""
    if _is_run(run_dir):
        return run_dir
    if not scenario_file.is_file():
        raise BenchError(f"{scenario_file}: scenario file not found")
    cmd = render_command(scenario_file, run_dir, extra_args)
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
              overwrite: bool = False, detectors: str | Sequence[str] | None = None, progress: bool | None = None,
              command: str | None = None) -> Path:
    """Run the bench; returns the path of ``index.html``.

    ``out_dir`` is checked before any work: an existing one is replaced only if it
    is a previous bench report holding nothing else (with ``overwrite``, only
    the bench's own files are replaced; :class:`synth.outputs.OutputDir`).

    ``detectors``: the detection sources (:func:`tracker.sources.parse_sources`; default
    ``own``).  Each method runs on every source it can take: ``own`` for a method with a
    detector of its own, the others for a method that accepts detections; ``methods``
    defaults to every registered method that can run on one of them.

    ``progress``: a progress bar on stderr (None: only on a terminal), and the
    address of the partial report page, which fills in as scenarios finish.
    ``command``: the command line recorded in the report (default: this process's).
    """
    if not scenarios:
        scenarios = sorted(p.stem for p in Path(scenario_dir).glob("*.yaml"))
        if not scenarios:
            raise BenchError(f"{scenario_dir}: no scenario files (*.yaml)")
    sources, methods = _select(methods, detectors)
    pairs = [(src, m) for src in sources for m in methods if src.takes(get_method(method_spec(m)[0]))]
    meta = run_metadata(command or command_line(None, "tracker"))
    meta["detection_sources"] = [s.name for s in sources]
    t0 = time.perf_counter()
    results, files, runs, refused = [], [], {}, []
    plots: list[tuple[str, str]] = []
    output = OutputDir(out_dir, "tracker-bench", overwrite=overwrite,
                       planned=("index.md", "index.html", "bench.json", "tracks/", "plots/", "overlays/",
                                "detections/", "features_comparison.md", "plates/"))
    n_runs = len(scenarios) * len(pairs)
    with output as tmp, _progress_bar(n_runs, progress) as bar:
        for dname in ("tracks", "plots", "overlays"):
            (tmp / dname).mkdir()
        _write_page(tmp, results, files, scenarios, meta, runs, (0, n_runs))
        if not bar.disable:
            bar.write(f"tracker bench: partial report (fills in as scenarios finish): {tmp / 'index.html'}",
                      file=sys.stderr)
        for scen in scenarios:
            scen_results, scen_files = _bench_scenario(
                scen, sources, pairs, Path(runs_dir), Path(scenario_dir), render_args, tmp, Path(out_dir),
                overlays, bar, runs, refused)
            results += scen_results
            files += scen_files
            if scen != scenarios[-1]:
                _write_page(tmp, results, files, scenarios, meta, runs, (len(results), n_runs))
        bar.set_postfix_str("writing the report")
        if plot_idf1_vs_noise(tmp / "plots" / "idf1_vs_oracle_noise.png", results, list(ORACLE_LEVELS)):
            plots.append(("IDF1 against the oracle's noise level (mean over the scenarios; faint: each scenario)",
                          "plots/idf1_vs_oracle_noise.png"))
        meta["finished"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
        meta["wall_s"] = round(time.perf_counter() - t0, 1)
        _write_page(tmp, results, files, scenarios, meta, runs, None, plots)
        comparison = _features_comparison(Path(runs_dir), scenarios, methods, results, tmp, bar)
        comparison += _plates_table(Path(runs_dir), scenarios, results, files, tmp, bar)
        (tmp / "index.md").write_text(_markdown(results, files, scenarios, meta, plots, refused) + comparison)
        (tmp / "bench.json").write_text(json.dumps(_jsonable(_bench_json(results, files, meta, runs, refused)),
                                                   indent=1)
                                        + "\n")
    return Path(out_dir) / "index.html"


def _bench_scenario(scen: str, sources, pairs, runs_dir: Path, scenario_dir: Path, render_args: Sequence[str],
                    tmp: Path, out_dir: Path, overlays: bool, bar, runs: dict, refused: list) -> tuple[list, list]:
    """One scenario of the bench: render it if missing, make each detection source's
    detections once, run every (source, method) pair on it, score it, draw its overlays
    and its per-frame plot; returns its results and their files (paths in the report).
    A method that refuses the video (a ParamError while tracking) is appended to
    ``refused`` with its reason instead."""
    run_dir = runs_dir / scen
    bar.set_postfix_str(f"{scen}: rendering" if not _is_run(run_dir) else scen)
    rendered = None if _is_run(run_dir) else shlex.join(
        render_command(scenario_dir / f"{scen}.yaml", run_dir, render_args))
    ensure_rendered(scenario_dir / f"{scen}.yaml", run_dir, render_args)
    runs[scen] = _run_info(run_dir, rendered)
    gt = read_ground_truth(run_dir)
    results, files = [], []
    for src in sources:
        dets_rel = None if src.own else f"detections/{scen}/{src.label}"
        if dets_rel is not None:
            bar.set_postfix_str(f"{scen}/{src.name}: detecting")
            detect_sequence(run_dir, src.detector, tmp / dets_rel, src.overrides)
        for m in (m for s, m in pairs if s is src):
            key = m if src.own else f"{m}+{src.label}"  # as `tracker run --detections` names it
            f = result_files(scen, _file_name(key), overlays, dets_rel)
            tdir = tmp / f["tracks_dir"]
            bar.set_postfix_str(f"{scen}/{key}: tracking")
            name, overrides = method_spec(m)
            # run.json, metrics.json and metrics.md name the final places, not the partial directory
            try:
                res = track_sequence(run_dir, name, tdir, overrides,
                                     detections=None if dets_rel is None else tmp / dets_rel,
                                     detections_as=None if dets_rel is None else out_dir / dets_rel)
            except ParamError as exc:  # the method refuses this video (kalman2d: a moving camera)
                refused.append({"scenario": scen, "method": key, "reason": str(exc)})
                bar.update(1)
                continue
            bar.set_postfix_str(f"{scen}/{key}: scoring")
            r = evaluate(run_dir, tdir)
            r["scenario"], r["detections_source"] = scen, src.name
            if overrides:  # a variant: named as given (run.json keeps the method and its parameters)
                r["method"] = m
            r["tracks"] = str(out_dir / f["tracks_dir"])
            write_metrics(r, tdir)
            results.append(r)
            files.append(f)
            if overlays:
                bar.set_postfix_str(f"{scen}/{key}: overlay video")
                overlay_video(tmp / f["overlay"], run_dir, gt, list(res.frames))
            bar.update(1)
    plot_per_frame(tmp / "plots" / f"{scen}.png", scen, results)
    return results, files


def _plates_table(runs_dir: Path, scenarios, results, files, tmp: Path, bar) -> str:
    """Table I (tracker.plates.report.bench_section) into plates/ when plates_10 is benched: ground-truth
    mode, and tracker mode on kcmk3d's own tracks when it ran; '' otherwise."""
    if BENCH_SCENARIO not in scenarios:
        return ""
    bar.set_postfix_str(f"{BENCH_SCENARIO}: Table I")
    own = [f["tracks_dir"] for r, f in zip(results, files) if r["scenario"] == BENCH_SCENARIO
           and r.get("method") == "kcmk3d" and r.get("detections_source") == "own"]
    return bench_section(runs_dir / BENCH_SCENARIO, tmp / "plates", tmp / own[0] if own else None)


def _features_comparison(runs_dir: Path, scenarios, methods, results, tmp: Path, bar) -> str:
    """Roberts 2008 §3's comparison (:mod:`tracker.eval.features_comparison`) when features ran;
    written to features_comparison.md, and returned for index.md ('' when features did not run)."""
    if "features" not in methods:
        return ""
    from .eval.features_comparison import comparison_markdown, paper_comparison

    bar.set_postfix_str("the features comparison")
    both = [m for m in ("features", "klt") if m in methods]
    text = comparison_markdown({s: paper_comparison(runs_dir / s, both) for s in scenarios}, results)
    (tmp / "features_comparison.md").write_text(text)
    return "\n" + text


def _bench_json(results: list, files: list, meta: dict, runs: dict, refused: Sequence[dict] = ()) -> dict:
    """bench.json: the metadata, the runs and each result without its per-frame series,
    paths relative to the report."""
    slim = []
    for r, f in zip(results, files):
        row = {k: v for k, v in r.items() if k != "per_frame"}
        row["tracks"] = f["tracks_dir"]
        if "detections_dir" in f:
            row["detections"] = {**row["detections"], "dir": f["detections_dir"]}
        row["files"] = f
        slim.append(row)
    return {"bench": "tracker-bench", "paths": "relative to this report's directory, except run directories",
            "metadata": meta, "runs": runs, "results": slim, "table2": table2(labelled(results)),
            "refused": list(refused)}


NOTES = ("HOTA/CLEAR/Identity from TrackEval on box IoU ≥ 0.5 against bbox_visible; totally occluded "
         "vehicles are don't care (docs/evaluation.md). Recall per occlusion state; 'recall total' scores "
         "the amodal box of totally occluded vehicles. fps: the method's update() only, measured in this bench.")

T2_NOTE = ("Eq. 6: the sum over the 16 model vertices of the distance to the ground truth's (metres), averaged "
           "per vehicle over its matched frames, then over vehicles; 'all scenarios' pools every vehicle. By "
           "occlusion state: the ground truth's state of the frame. The paper (real video, 65 vehicles): "
           "3.172 m for its tracker, 4.729 m for the particle-filter baseline.")


def _is_run(run_dir: Path) -> bool:
    return (run_dir / "video.mp4").is_file() and (run_dir / "ground_truth.jsonl").is_file()


def render_command(scenario_file: Path, run_dir: Path, extra_args: Sequence[str] = ()) -> list[str]:
    """The ``synth render`` command that :func:`ensure_rendered` runs."""
    return synth_command() + ["render", str(scenario_file), "-o", str(run_dir), *extra_args]


def _run_info(run_dir: Path, rendered_with: str | None) -> dict:
    """What a run directory says about itself (synth's run.json), its path, and the render command
    when this bench rendered it."""
    try:
        info = json.loads((run_dir / RUN_JSON).read_text())
    except (OSError, ValueError):
        info = {}
    info = info if isinstance(info, dict) else {}
    info["run_dir"] = str(run_dir)
    if rendered_with:
        info["rendered_with"] = rendered_with
    return info


def _progress_bar(total: int, enabled: bool | None):
    from tqdm import tqdm

    return tqdm(total=total, desc="tracker bench", unit="run", file=sys.stderr,
                disable=None if enabled is None else not enabled, dynamic_ncols=True)


def _write_page(tmp: Path, results, files, scenarios, meta, runs, progress, plots=()) -> None:
    page = html_page("Tracker bench", results, files, scenarios, NOTES, meta, runs, progress, plots)
    part = tmp / ".index.html.part"
    part.write_text(page)
    part.replace(tmp / "index.html")  # a reader of the partial page never sees half of it


def _markdown(results, files, scenarios, meta, plots=(), refused=()) -> str:
    git = meta.get("git")
    m = meta["machine"]
    named = labelled(results)
    t2 = table2_markdown(named)
    t2 = ["## Lee 2013 Table II: eq. 6 average error per vehicle", "", T2_NOTE, "", t2, ""] if t2 else []
    no = ["## Runs a method refused", "", *(f"- {r['scenario']} / {r['method']}: {r['reason']}" for r in refused),
          ""] if refused else []
    md = ["# Tracker bench", "", NOTES, "", *_source_sections(results, plots), markdown_table(named), "", *no, *t2,
          f"`{meta['command']}` — {meta['started']}, {meta['wall_s']} s; "
          f"source {git['commit'] + (' (dirty)' if git['dirty'] else '') if git else 'not a git tree'}; "
          f"{m['cpu']}, {m['cores_usable']} cores, {m['os']}, {m['python']}. Details: bench.json, index.html.", ""]
    for scen in scenarios:
        md += [f"## {scen}", "", f"![{scen}](plots/{scen}.png)", ""]
        for r, f in zip(named, files):
            if r["scenario"] == scen:
                md.append(f"- {r['method']}: [metrics.json]({f['metrics_json']}), [metrics.md]({f['metrics_md']})"
                          + (f", [overlay]({f['overlay']})" if f.get("overlay") else ""))
        md.append("")
    return "\n".join(md)


def _select(methods: Sequence[str] | None, detectors: str | Sequence[str] | None
            ) -> tuple[list[DetectionSource], list[str]]:
    """The detection sources and the methods of a bench; a method named that can run on none
    of the sources is an error saying what to add."""
    try:
        sources = parse_sources(detectors if detectors else "own")
    except ParamError as exc:
        raise BenchError(str(exc)) from None
    for m in methods or ():
        method_spec(m)  # unknown, an anchor whose library is missing (say how to install it), bad parameters
    names = list(dict.fromkeys(methods)) if methods else method_names()
    files = [_file_name(m) for m in names]
    if len(set(files)) < len(files):
        raise BenchError(f"--methods {' '.join(names)}: two of them would share the files of one name "
                         f"({', '.join(sorted({f for f in files if files.count(f) > 1}))})")
    runnable = [m for m in names if any(s.takes(get_method(method_spec(m)[0])) for s in sources)]
    if methods:
        for m in names:
            if m not in runnable:
                need = ("tracks given detections only: add a detection source, e.g. --detectors own,mog2"
                        if get_method(method_spec(m)[0]).needs_detections
                        else "has its own detector only: add own to --detectors")
                raise BenchError(f"method {m!r} cannot run on --detectors {','.join(s.name for s in sources)}: "
                                 f"it {need}")
    if not runnable:
        raise BenchError(f"no registered method can run on --detectors {','.join(s.name for s in sources)}")
    return sources, runnable


def _source_sections(results: Sequence[dict], plots: Sequence[tuple[str, str]] = ()) -> list[str]:
    """index.md's tables per detection source (when the bench ran on more than the methods' own)."""
    if not ran_on_detections(results):
        return []
    md = ["## Mean over the scenarios", "", summary_table(results, "HOTA"), "", summary_table(results, "IDF1"), ""]
    md += [line for caption, png in plots for line in (f"![{caption}]({png})", "")]
    for src, table in source_tables(results):
        gt = " — oracle: made from the ground truth (association given detections of a known quality)" \
            if src.startswith("oracle") else ""
        md += [f"## Detections: {src}{gt}", "", table, ""]
    return md + ["## All figures", ""]
