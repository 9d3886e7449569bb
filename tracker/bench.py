"""``tracker bench``: every method on every scenario, one report.

For each scenario a run directory ``RUNS/NAME`` is used, rendered first with
``synth render scenarios/NAME.yaml -o RUNS/NAME`` (a subprocess) when it
does not exist.  Every method tracks it, is evaluated, and the report
directory receives ``index.md``, ``index.html``, ``bench.json``, per-scenario
plots, overlay videos and each method's tracks and metrics.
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
from .eval.report import html_report, markdown_table, overlay_video, plot_per_frame
from synth import interrupts
from synth.outputs import OutputDir

from .io import InputError, read_tracks
from .methods import method_names
from .runner import track_sequence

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
              overwrite: bool = False) -> Path:
    """Run the bench; returns the path of ``index.html``.

    ``out_dir`` is checked before any work: an existing one is replaced only if it
    is a previous report holding nothing else, or with ``overwrite`` (then only
    the bench's own files are replaced; :class:`synth.outputs.OutputDir`)."""
    if not scenarios:
        scenarios = sorted(p.stem for p in Path(scenario_dir).glob("*.yaml"))
        if not scenarios:
            raise BenchError(f"{scenario_dir}: no scenario files (*.yaml)")
    methods = list(methods or method_names())
    for m in methods:
        if m not in method_names():
            raise BenchError(f"unknown method {m!r}; registered: {', '.join(method_names())}")
    results, plots, videos = [], {}, {}
    output = OutputDir(out_dir, "tracker-bench", overwrite=overwrite,
                       planned=("index.md", "index.html", "bench.json", "tracks/", "plots/", "overlays/"))
    with output as tmp:
        for dname in ("tracks", "plots", "overlays"):
            (tmp / dname).mkdir()
        for scen in scenarios:
            run_dir = ensure_rendered(Path(scenario_dir) / f"{scen}.yaml", Path(runs_dir) / scen, render_args)
            gt = read_ground_truth(run_dir)
            scen_results = []
            for m in methods:
                tdir = tmp / "tracks" / scen / m
                res = track_sequence(run_dir, m, tdir)
                r = evaluate(run_dir, tdir)
                r["scenario"] = scen
                write_metrics(r, tdir)
                scen_results.append(r)
                if overlays:
                    rel = f"overlays/{scen}__{m}.mp4"
                    overlay_video(tmp / rel, run_dir, gt, list(res.frames))
                    videos.setdefault(scen, []).append(rel)
            plot_per_frame(tmp / "plots" / f"{scen}.png", scen, scen_results)
            plots[scen] = f"plots/{scen}.png"
            results += scen_results
        notes = ("HOTA/CLEAR/Identity from TrackEval on box IoU ≥ 0.5 against bbox_visible; totally occluded "
                 "vehicles are don't care (docs/evaluation.md). Recall per occlusion state; 'recall total' scores "
                 "the amodal box of totally occluded vehicles. fps: the method's update() only, measured in this bench.")
        md = ["# Tracker bench", "", notes, "", markdown_table(results), ""]
        for scen in plots:
            md += [f"## {scen}", "", f"![{scen}]({plots[scen]})", ""] + [f"- [{v}]({v})" for v in videos.get(scen, [])] + [""]
        (tmp / "index.md").write_text("\n".join(md))
        (tmp / "index.html").write_text(html_report("Tracker bench", results, plots, videos, notes))
        slim = [{k: v for k, v in r.items() if k != "per_frame"} for r in results]
        (tmp / "bench.json").write_text(json.dumps(_jsonable(slim), indent=1) + "\n")
    return Path(out_dir) / "index.html"
