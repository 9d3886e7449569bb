"""The bench report page in a real headless browser (Debian's chromium driven by Playwright).

A two-method bench on the synthetic passing run (40 frames, 320×240) is copied
elsewhere (the page must not depend on where it was written) and served on
127.0.0.1; the page must load with no console error and no failed request,
every image must decode, every video must play, every link must reach a file
inside the report.  Skipped, with the reason, where Playwright or a Chromium
is missing (``make test`` installs both: Debian's ``chromium`` and the pinned
``playwright`` of requirements.txt; Playwright's own browser download is not
used).
"""
from __future__ import annotations

import functools
import http.server
import json
import os
import shutil
import threading
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest

from tracker.bench import run_bench

#: a scenario name that must be percent-encoded in a link
SCEN = "pass #1"

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def _chromium() -> str | None:
    env = os.environ.get("CHROMIUM")
    if env:
        return env
    for name in BROWSERS:
        found = shutil.which(name)
        if found:
            return found
    return None


@pytest.fixture(scope="module")
def report(passing_run, tmp_path_factory) -> Path:
    """A finished bench report, moved away from where it was written."""
    base = tmp_path_factory.mktemp("bench_page")
    runs = base / "runs"
    runs.mkdir()
    shutil.copytree(passing_run, runs / SCEN)
    index = run_bench([SCEN], ["kalman2d", "klt"], runs, base / "written", scenario_dir=base, progress=False,
                      command="tracker bench --scenarios 'pass #1' --methods kalman2d klt")
    moved = base / "moved" / "report"
    shutil.copytree(index.parent, moved)
    return moved


class _Refs(HTMLParser):
    """Every href / src of a page."""

    def __init__(self):
        super().__init__()
        self.refs: list[str] = []

    def handle_starttag(self, tag, attrs):
        for key, value in attrs:
            if key in ("href", "src") and value:
                self.refs.append(value)


def test_every_link_is_relative_and_reaches_a_file_in_the_report(report):
    parser = _Refs()
    parser.feed((report / "index.html").read_text())
    local = [unquote(r) for r in parser.refs if not r.startswith(("#", "data:"))]
    assert local, "the page links nothing"
    for ref in (r for r in parser.refs if not r.startswith(("#", "data:"))):
        parts = urlsplit(ref)
        assert not parts.scheme and not parts.netloc and not ref.startswith("/"), ref
        target = (report / unquote(parts.path)).resolve()
        assert target.is_relative_to(report.resolve()) and target.is_file(), ref
    # each method's metrics, and each overlay, is linked
    for m in ("kalman2d", "klt"):
        for f in (f"tracks/{SCEN}/{m}/metrics.json", f"tracks/{SCEN}/{m}/metrics.md", f"overlays/{SCEN}__{m}.mp4"):
            assert f in local


def test_no_temporary_path_in_the_report(report):
    """bench.json and every method's metrics name the final places, never the partial directory."""
    for path in report.rglob("*"):
        if path.suffix in (".json", ".md", ".html", ".jsonl", ".txt"):
            text = path.read_text()
            assert ".partial-" not in text, path
    bench = json.loads((report / "bench.json").read_text())
    assert [r["tracks"] for r in bench["results"]] == [f"tracks/{SCEN}/kalman2d", f"tracks/{SCEN}/klt"]
    assert bench["results"][0]["files"]["metrics_json"] == f"tracks/{SCEN}/kalman2d/metrics.json"
    meta = bench["metadata"]
    assert meta["command"] == "tracker bench --scenarios 'pass #1' --methods kalman2d klt"
    assert meta["versions"]["traffic-synth"] and meta["versions"]["numpy"] and meta["machine"]["cores_logical"] >= 1
    assert meta["finished"] >= meta["started"] and meta["wall_s"] > 0


def test_the_overlay_videos_start_with_their_index(report):
    """MP4 'faststart': the moov atom comes before the media data, so a browser plays while loading."""
    for video in (report / "overlays").glob("*.mp4"):
        data = video.read_bytes()
        assert 0 < data.find(b"moov") < data.find(b"mdat"), video


@pytest.fixture(scope="module")
def browser():
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright (pip) is not installed: `make venv` "
                                                                 "installs it from requirements.txt")
    exe = _chromium()
    if exe is None:
        pytest.skip(f"no Chromium ({', '.join(BROWSERS)} or $CHROMIUM): `apt-get install chromium`")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, args=["--no-sandbox", "--autoplay-policy=no-user-gesture-required"])
        yield b
        b.close()


@pytest.fixture(scope="module")
def served(report):
    """The report on http://127.0.0.1:PORT/ (a thread of this process: nothing forks)."""
    handler = functools.partial(_QuietHandler, directory=str(report))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}/"
    server.shutdown()
    server.server_close()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


_PLAY_EVERY_VIDEO = """async () => {
  const out = [];
  for (const v of document.querySelectorAll('video')) {
    v.muted = true;
    let error = null;
    const late = new Promise((_, fail) => setTimeout(() => fail(new Error('play() did not settle in 5 s')), 5000));
    try { await Promise.race([v.play(), late]); } catch (e) { error = String(e); }
    const t0 = performance.now();
    while (!error && v.currentTime <= 0 && performance.now() - t0 < 5000) {
      await new Promise(r => setTimeout(r, 50));
    }
    v.pause();
    out.push({src: v.currentSrc, error: error || (v.error && v.error.message), readyState: v.readyState,
              duration: v.duration, currentTime: v.currentTime, width: v.videoWidth, height: v.videoHeight});
  }
  return out;
}"""


@pytest.mark.parametrize("how", ["http", "file"])
def test_the_page_in_a_headless_browser(browser, report, served, how, tmp_path):
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    problems: list[str] = []
    page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
    page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    page.on("requestfailed", lambda r: problems.append(f"request failed: {r.url} {r.failure}"))
    page.on("response", lambda r: problems.append(f"HTTP {r.status}: {r.url}") if r.status >= 400 else None)
    url = served if how == "http" else (report / "index.html").as_uri()
    page.goto(url, wait_until="load")

    images = page.evaluate("Array.from(document.images).map(i => [i.getAttribute('src'), i.complete, i.naturalWidth])")
    assert images and all(ok and w > 0 for _, ok, w in images), images
    videos = page.evaluate(_PLAY_EVERY_VIDEO)
    assert len(videos) == 2
    for v in videos:
        assert v["error"] is None and v["readyState"] >= 2 and v["duration"] > 0 and v["currentTime"] > 0, v
        assert (v["width"], v["height"]) == (320, 240), v
    assert page.title() == "Tracker bench"
    assert "kalman2d" in page.inner_text("table") and "This run" in page.inner_text("body")
    page.screenshot(path=str(tmp_path / "report.png"), full_page=True)
    page.close()
    assert problems == []


def test_progress_on_stderr_and_the_partial_page(passing_run, tmp_path, capsys):
    runs = tmp_path / "runs"
    runs.mkdir()
    shutil.copytree(passing_run, runs / SCEN)
    run_bench([SCEN], ["kalman2d"], runs, tmp_path / "report", scenario_dir=tmp_path, overlays=False, progress=True)
    err = capsys.readouterr().err
    assert "tracker bench" in err and "1/1" in err and "partial report" in err and "index.html" in err
    assert not list(tmp_path.glob(".*partial*"))  # gone once finished
    page = (tmp_path / "report" / "index.html").read_text()
    assert "http-equiv='refresh'" not in page and "<video" not in page


def test_the_partial_page_says_how_far_the_bench_got():
    from tracker.eval.page import html_page

    meta = {"command": "tracker bench -o r", "started": "2026-01-01T00:00:00+00:00", "machine": {}, "versions": {}}
    page = html_page("Tracker bench", [], [], ["a", "b"], "notes", meta, {}, progress=(1, 4))
    assert "http-equiv='refresh'" in page and "1 of 4 runs done" in page and page.count("not done yet") == 2
