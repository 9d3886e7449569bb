"""The bench report as one static web page: ``index.html`` beside its plots, videos and metrics.

Every link is relative to the report directory, so the folder can be moved,
archived or served as it is (``python -m http.server -d report``).  No script,
no external resource: the page is HTML and CSS only.  While the bench runs,
the page in its partial directory says how far it got and reloads itself.
"""
from __future__ import annotations

import html
from urllib.parse import quote
from typing import Any, Mapping, Sequence

from .comparison import SOURCE_COLUMNS, labelled, ran_on_detections, source_rows, summary_rows
from .report import TABLE_COLUMNS, table_rows

__all__ = ["html_page", "result_files"]

_CSS = """
body{font-family:system-ui,sans-serif;margin:1.5em auto;max-width:1400px;padding:0 1em;color:#222}
h1{margin-bottom:.2em}h2{margin-top:1.6em;border-bottom:1px solid #ccc;padding-bottom:.2em}
.status{color:#555}.running{color:#a60}
.scroll{overflow-x:auto}
table{border-collapse:collapse;font-size:13px}
td,th{border:1px solid #bbb;padding:3px 7px;text-align:right;white-space:nowrap}
th{background:#eee;white-space:normal;vertical-align:bottom;max-width:6em}td.l,th.l{text-align:left}
tbody tr:nth-child(even){background:#f7f7f7}
a{color:#0550ae}
.videos{display:flex;flex-wrap:wrap;gap:12px}
figure{margin:0;display:table}figcaption{display:table-caption;caption-side:bottom;font-size:13px;color:#444}
video{max-width:100%;background:#000;display:block}
img.plot{max-width:100%;height:auto}
dl.meta{display:grid;grid-template-columns:max-content 1fr;gap:2px 14px;font-size:14px}
dl.meta dt{font-weight:600}dl.meta dd{margin:0}
code{background:#f2f2f2;padding:1px 4px;border-radius:3px;word-break:break-all}
.legend{font-size:13px;color:#444}
.tables{display:flex;flex-wrap:wrap;gap:24px;align-items:flex-start}
h3{margin:1em 0 .4em;font-size:16px}
"""


def _e(text: Any) -> str:
    return html.escape(str(text), quote=True)


def _url(path: str) -> str:
    """A report-relative path as an attribute value: percent-encoded (a scenario may be named ``a #1``)."""
    return _e(quote(path))


def result_files(scenario: str, method: str, overlays: bool, detections: str | None = None) -> dict[str, str]:
    """The report-relative paths of one (scenario, method)'s files.

    ``method``: the result's name in the report (``METHOD`` or ``METHOD+SOURCE``);
    ``detections``: the report-relative detections directory it tracked, if any."""
    tracks = f"tracks/{scenario}/{method}"
    files = {"tracks_dir": tracks, "metrics_json": f"{tracks}/metrics.json", "metrics_md": f"{tracks}/metrics.md",
             "tracks_jsonl": f"{tracks}/tracks.jsonl", "tracks_txt": f"{tracks}/tracks.txt",
             "run_json": f"{tracks}/run.json", "plot": f"plots/{scenario}.png"}
    if detections is not None:
        files |= {"detections_dir": detections, "detections_jsonl": f"{detections}/detections.jsonl",
                  "detect_json": f"{detections}/detect.json"}
    if overlays:
        files["overlay"] = f"overlays/{scenario}__{method}.mp4"
    return files


_LINKS = (("metrics_json", "metrics.json"), ("metrics_md", "metrics.md"), ("tracks_jsonl", "tracks.jsonl"),
          ("tracks_txt", "tracks.txt"), ("run_json", "parameters"), ("detections_jsonl", "detections"))


def _links(files: Mapping[str, str], which: Sequence[str] = tuple(k for k, _ in _LINKS)) -> str:
    return " · ".join(f"<a href='{_url(files[k])}'>{_e(label)}</a>" for k, label in _LINKS
                      if k in which and k in files)


def _table(results: Sequence[dict[str, Any]], files: Sequence[Mapping[str, str]]) -> str:
    left = {"scenario", "method", "re-id after total"}
    head = "".join(f"<th class='{'l' if c in left else ''}'>{_e(c)}</th>" for c in TABLE_COLUMNS)
    rows = []
    for row, f in zip(table_rows(results), files):
        cells = []
        for col, value in zip(TABLE_COLUMNS, row):
            cls = " class='l'" if col in left else ""
            if col == "scenario":
                value_html = f"<a href='#{_e(_anchor(value))}'>{_e(value)}</a>"
            else:
                value_html = _e(value)
            cells.append(f"<td{cls}>{value_html}</td>")
        cells.append(f"<td class='l'>{_links(f, ('metrics_json', 'metrics_md'))}</td>")
        rows.append("<tr>" + "".join(cells) + "</tr>")
    return (f"<div class='scroll'><table><thead><tr>{head}<th class='l'>metrics</th></tr></thead>"
            f"<tbody>{''.join(rows)}</tbody></table></div>")


def _simple_table(headers: Sequence[str], rows: Sequence[Sequence[str]], left: int = 1,
                  links: Sequence[str] | None = None) -> str:
    """A table of text cells, the first ``left`` columns left-aligned; ``links``: a last
    column of HTML per row.  A first column named ``scenario`` links the scenario's section."""
    head = "".join(f"<th class='{'l' if i < left else ''}'>{_e(c)}</th>" for i, c in enumerate(headers))
    if links is not None:
        head += "<th class='l'>metrics</th>"
    body, cls_l = [], " class='l'"
    for j, row in enumerate(rows):
        cells = []
        for i, value in enumerate(row):
            text = (f"<a href='#{_e(_anchor(value))}'>{_e(value)}</a>" if i == 0 and headers[0] == "scenario"
                    else _e(value))
            cells.append(f"<td{cls_l if i < left else ''}>{text}</td>")
        if links is not None:
            cells.append(f"<td class='l'>{links[j]}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _source_title(src: str) -> str:
    return "Each method's own detector" if src == "own" else f"Detections: {src}"


def _source_note(src: str) -> str:
    """A line under a source's heading: what its figures measure (the oracle's), else nothing."""
    if not src.startswith("oracle"):
        return ""
    return ("<p class='status'>The oracle: made from the ground truth — these figures measure association "
            "given detections of a known quality.</p>")


def _comparison(results: Sequence[dict[str, Any]], files: Sequence[Mapping[str, str]],
                plots: Sequence[tuple[str, str]]) -> list[str]:
    """The sections comparing detection sources: mean HOTA and IDF1 (method × source), the
    bench-wide plots, one table per source."""
    parts = ["<h2 id='sources'>Mean over the scenarios</h2>", "<div class='tables scroll'>"]
    for key in ("HOTA", "IDF1"):
        headers, rows = summary_rows(results, key)
        parts.append(_simple_table(headers, rows))
    parts.append("</div>")
    for caption, png in plots:
        parts.append(f"<figure><img class='plot' src='{_url(png)}' alt='{_e(caption)}'>"
                     f"<figcaption>{_e(caption)}</figcaption></figure>")
    for src, idx, rows in source_rows(results):
        parts.append(f"<h2 id='{_e(_anchor(src, 'source-'))}'>{_e(_source_title(src))}</h2>{_source_note(src)}")
        parts.append(_simple_table(SOURCE_COLUMNS, rows, left=2,
                                   links=[_links(files[i], ("metrics_json", "metrics_md")) for i in idx]))
    return parts + ["<h2 id='all'>All figures</h2>"]


def _anchor(scenario: str, prefix: str = "scenario-") -> str:
    return prefix + "".join(ch if ch.isalnum() or ch in "-_" else "-" for ch in scenario)


def _meta_list(meta: Mapping[str, Any], runs: Mapping[str, Mapping[str, Any]]) -> str:
    m = meta.get("machine") or {}
    git = meta.get("git")
    git_s = (f"{git['commit']}" + (" (with uncommitted changes)" if git.get("dirty") else "")) if git else "–"
    cores = f"{m.get('cores_usable')} usable of {m.get('cores_logical')}" if m else "–"
    items = [("command", f"<code>{_e(meta.get('command') or '–')}</code>"),
             ("in", f"<code>{_e(meta.get('cwd') or '–')}</code>"),
             ("started", _e(meta.get("started") or "–")),
             ("finished", _e(meta.get("finished") or "(running)")),
             ("wall time", _e(f"{meta['wall_s']:.1f} s") if meta.get("wall_s") is not None else "–"),
             ("source commit", f"<code>{_e(git_s)}</code>"),
             ("machine", _e(f"{m.get('cpu') or '?'}, {cores} cores, {m.get('memory_gib') or '?'} GiB, "
                            f"{m.get('arch') or '?'}") if m else "–"),
             ("OS", _e(f"{m.get('os')} ({m.get('kernel')})") if m else "–"),
             ("Python", _e(m.get("python") or "–"))]
    versions = meta.get("versions") or {}
    items.append(("versions", _e(", ".join(f"{k} {v}" for k, v in versions.items() if k != "python" and v)) or "–"))
    if meta.get("detection_sources"):
        items.append(("detection sources", _e(", ".join(meta["detection_sources"]))))
    for scen, info in runs.items():
        items.append((f"run {scen}", _run_summary(info, prefix="")))
    return "<dl class='meta'>" + "".join(f"<dt>{_e(k)}</dt><dd>{v}</dd>" for k, v in items) + "</dl>"


def _plural(n: int, noun: str) -> str:
    return f"{n} {noun}" + ("" if n == 1 else "s")


def _run_summary(info: Mapping[str, Any], prefix: str = "run ") -> str:
    """One line of HTML: a run directory, what its run.json says, the command that rendered it."""
    if not info:
        return ""
    desc = ", ".join(x for x in (
        f"{info.get('width')}×{info.get('height')}" if info.get("width") else None,
        f"{info.get('frames')} frames" if info.get("frames") else None,
        f"{info.get('fps'):g} fps" if info.get("fps") else None,
        f"seed {info.get('seed')}" if info.get("seed") is not None else None,
        f"synth {info.get('synth_version')}" if info.get("synth_version") else None,
        f"GL {info.get('platform')}" if info.get("platform") else None) if x)
    text = f"{prefix}<code>{_e(info.get('run_dir', ''))}</code>" + (f": {_e(desc)}" if desc else "")
    if info.get("rendered_with"):
        text += f"; rendered by this bench: <code>{_e(info['rendered_with'])}</code>"
    return text


def html_page(title: str, results: Sequence[dict[str, Any]], files: Sequence[Mapping[str, str]],
              scenarios: Sequence[str], notes: str, meta: Mapping[str, Any],
              runs: Mapping[str, Mapping[str, Any]], progress: tuple[int, int] | None = None,
              plots: Sequence[tuple[str, str]] = ()) -> str:
    """The report page.

    Parameters
    ----------
    results : one evaluation per (scenario, method, detection source), in table order;
        ``method`` the method's name, ``detections_source`` its source (default ``own``)
    files : for each result, its report-relative paths (:func:`result_files`)
    scenarios : every scenario of the bench, finished or not, in order
    notes : how to read the figures (one paragraph)
    meta : :func:`tracker.provenance.run_metadata`, with ``finished`` and ``wall_s`` once done
    runs : per scenario, what its run directory says about itself (run.json) and ``run_dir``
    progress : ``(done, total)`` (scenario × method steps) while running — the page then
        says so and reloads itself every 10 s; None for the finished report
    plots : bench-wide plots, (caption, report-relative path): shown with the comparison of
        detection sources (when any result tracked given detections)
    """
    running = progress is not None
    refresh = "<meta http-equiv='refresh' content='10'>" if running else ""
    parts = ["<!doctype html><html lang='en'><head><meta charset='utf-8'>",
             "<meta name='viewport' content='width=device-width, initial-scale=1'>",
             "<link rel='icon' href='data:,'>",  # no favicon request (a 404 is a console error)
             f"{refresh}<title>{_e(title)}</title><style>{_CSS}</style></head><body>",
             f"<h1>{_e(title)}</h1>"]
    if running:
        done, total = progress
        parts.append(f"<p class='status running'>running: {done} of {total} runs done "
                     f"<progress value='{done}' max='{total}'></progress> — this page reloads every 10 s</p>")
    else:
        n_methods = len({r["method"] for r in results})
        n_sources = len({r.get("detections_source", "own") for r in results})
        on = f" on {_plural(n_sources, 'detection source')}" if ran_on_detections(results) else ""
        parts.append(f"<p class='status'>{_plural(len(scenarios), 'scenario')} × {_plural(n_methods, 'method')}{on}, "
                     f"finished {_e(meta.get('finished') or '')} — machine-readable: "
                     f"<a href='bench.json'>bench.json</a>, also <a href='index.md'>index.md</a></p>")
    parts.append(f"<p>{_e(notes)}</p>")
    if ran_on_detections(results):
        parts += _comparison(results, files, plots)
    named = labelled(results)  # METHOD+SOURCE where not the method's own detector
    parts += [_table(named, files),
              "<p class='legend'>Overlays: white — visible ground-truth box; grey — amodal box of a totally "
              "occluded vehicle; colours — tracks, labelled with their id.</p>"]
    by_scen: dict[str, list[tuple[dict[str, Any], Mapping[str, str]]]] = {}
    for r, raw, f in zip(named, results, files):
        by_scen.setdefault(r["scenario"], []).append((r, raw.get("detections_source", "own"), f))
    for scen in scenarios:
        parts.append(f"<h2 id='{_e(_anchor(scen))}'>{_e(scen)}</h2>")
        info = _run_summary(runs.get(scen, {}))
        if info:
            parts.append(f"<p class='status'>{info}</p>")
        entries = by_scen.get(scen)
        if not entries:
            parts.append("<p class='status running'>not done yet</p>")
            continue
        plot = entries[0][2].get("plot")
        if plot:
            parts.append(f"<img class='plot' src='{_url(plot)}' alt='per-frame errors on {_e(scen)}'>")
        by_source: dict[str, list] = {}
        for r, src, f in entries:
            if f.get("overlay"):
                by_source.setdefault(src, []).append((r, f))
        for src, vids in by_source.items():
            if len(by_source) > 1 or src != "own":
                det = vids[0][1].get("detect_json")
                parts.append(f"<h3>{_e(_source_title(src))}"
                             + (f" <small>(<a href='{_url(det)}'>detect.json</a>)</small>" if det else "") + "</h3>")
            parts.append("<div class='videos'>")
            for r, f in vids:
                parts.append("<figure><video controls muted loop playsinline preload='auto'>"
                             f"<source src='{_url(f['overlay'])}' type='video/mp4'></video>"
                             f"<figcaption>{_e(r['method'])} — <a href='{_url(f['overlay'])}'>video</a> · "
                             f"{_links(f)}</figcaption></figure>")
            parts.append("</div>")
    parts += ["<h2 id='run'>This run</h2>", _meta_list(meta, runs), "</body></html>"]
    return "\n".join(parts)
