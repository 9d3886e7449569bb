"""Fuzz: hostile camera.json, ground_truth.jsonl, tracks.jsonl and ``tracker``
flags give the tracker's own errors (InputError, EvalError, ParamError: each names
the file and the field) or a valid result — never another exception, never a hang.
Settings and tally: tests/_fuzz.py."""
from __future__ import annotations

import copy
import json
import math
import shutil

import pytest
from hypothesis import given
from hypothesis import strategies as st

from _fuzz import FUZZ, HOSTILE_VALUES, outcome
from _synthetic_run import SynthVehicle, make_run
from tracker import cli
from tracker.eval import EvalError, evaluate_frames
from tracker.eval.groundtruth import read_ground_truth
from tracker.io import InputError, Sequence, read_tracks
from tracker.methods import ParamError


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """Six frames, one vehicle, tracks of it (kalman2d)."""
    run = make_run(tmp_path_factory.mktemp("tiny"), [SynthVehicle(1, -12.0, -2.0, 0.0, 10.0)], n_frames=6)
    assert cli.main(["run", str(run), "-m", "kalman2d", "-o", str(run / "tracks")]) == 0
    return run


def _paths(node, prefix=()):
    yield prefix
    if len(prefix) > 12:  # (a value nested 3000 deep by an earlier mutation)
        return
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node[:3]):
            yield from _paths(v, prefix + (i,))


def _mutate(draw, doc):
    """1–3 mutations of a JSON document: a value replaced by a hostile one, a key
    dropped or added, a value nested deeply."""
    doc = copy.deepcopy(doc)
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _paths(doc) if p]
        if not paths:
            return draw(HOSTILE_VALUES)
        path = draw(st.sampled_from(paths))
        parent = doc
        for k in path[:-1]:
            parent = parent[k]
        action = draw(st.sampled_from(["replace", "replace", "replace", "drop", "add", "deep"]))
        if action == "replace":
            parent[path[-1]] = draw(HOSTILE_VALUES)
        elif action == "drop":
            del parent[path[-1]]
        elif action == "add" and isinstance(parent, dict):
            parent[draw(st.text(max_size=10))] = draw(HOSTILE_VALUES)
        elif action == "deep":
            v = draw(HOSTILE_VALUES)
            for _ in range(draw(st.integers(1, 3000))):
                v = [v]
            parent[path[-1]] = v
    return doc


def _dumps(draw, obj) -> bytes:
    try:
        text = json.dumps(obj, allow_nan=True)
    except (ValueError, RecursionError, TypeError):
        text = "[" * 100_000
    raw = text.encode("utf-8", "surrogatepass")
    if draw(st.integers(0, 4)) == 0:
        at = draw(st.integers(0, len(raw)))
        raw = raw[:at] + draw(st.one_of(st.binary(max_size=12), st.sampled_from(
            [b"\xff", b"\n", b"NaN", b"Infinity", b"-Infinity", b"[" * 5000, b"1" * 5000, b"}", b'"']))) + raw[at:]
    return raw


@st.composite
def jsonl_files(draw, lines):
    out = []
    for k, line in enumerate(lines):
        obj = json.loads(line)
        if draw(st.integers(0, len(lines))) == 0:
            obj = _mutate(draw, obj)
        out.append(_dumps(draw, obj))
    if draw(st.integers(0, 6)) == 0:
        out = draw(st.permutations(out))
    return b"\n".join(out) + b"\n"


@FUZZ
@given(data=st.data())
def test_fuzz_camera_json_fails_cleanly(data, tiny_run, tmp_path_factory):
    cam = json.loads((tiny_run / "camera.json").read_text())
    d = tmp_path_factory.mktemp("cam", numbered=True)
    shutil.copy(tiny_run / "video.mp4", d / "video.mp4")
    raw = _dumps(data.draw, _mutate(data.draw, cam) if data.draw(st.integers(0, 5)) else data.draw(HOSTILE_VALUES))
    (d / "camera.json").write_bytes(raw)
    with outcome("camera.json", (InputError,)):
        seq = Sequence(d)
        assert seq.fps > 0 and math.isfinite(seq.fps) and seq.size == (320, 240)


@FUZZ
@given(data=st.data())
def test_fuzz_ground_truth_fails_cleanly(data, tiny_run, tmp_path_factory):
    lines = (tiny_run / "ground_truth.jsonl").read_text().splitlines()
    d = tmp_path_factory.mktemp("gt", numbered=True)
    (d / "ground_truth.jsonl").write_bytes(data.draw(jsonl_files(lines)))
    tracks = read_tracks(tiny_run / "tracks")
    with outcome("ground_truth.jsonl", (EvalError,)):
        gt = read_ground_truth(d)
        evaluate_frames(gt, tracks)  # what is accepted is scored without failing


@FUZZ
@given(data=st.data())
def test_fuzz_tracks_fail_cleanly(data, tiny_run, tmp_path_factory):
    lines = (tiny_run / "tracks" / "tracks.jsonl").read_text().splitlines()
    d = tmp_path_factory.mktemp("tracks", numbered=True)
    (d / "tracks.jsonl").write_bytes(data.draw(jsonl_files(lines)))
    gt = read_ground_truth(tiny_run)
    with outcome("tracks.jsonl", (InputError, EvalError)):
        evaluate_frames(gt, read_tracks(d))


FLAG_TEXT = st.one_of(st.text(max_size=10), st.sampled_from(
    ["nan", "inf", "-1", "2", "0", "1", "0.5", "1e-400", "1e400", "1" * 5000, "-0", "true", "x=1", "=", "9" * 30]))
def _param_keys():
    from tracker.methods import get_method
    from tracker.methods.base import _all_keys

    return sorted(_all_keys(get_method("kalman2d").Params)) + ["detector", "nope", ""]


PARAM_KEYS = st.sampled_from(_param_keys())


@FUZZ
@given(fraction=FLAG_TEXT, key=PARAM_KEYS, value=FLAG_TEXT)
def test_fuzz_tracker_flags_fail_cleanly(fraction, key, value, tiny_run, tmp_path_factory, capsys):
    """``tracker eval --min-visible-fraction`` and ``tracker run --param``: exit 0 or 2, no traceback."""
    d = tmp_path_factory.mktemp("flags", numbered=True)
    with outcome("tracker flags", (SystemExit,)):
        code = cli.main(["eval", str(tiny_run), str(tiny_run / "tracks"), "-o", str(d / "m"),
                         f"--min-visible-fraction={fraction}"])
        assert code in (0, 2)
        if code == 0:
            assert 0.0 <= float(fraction) <= 1.0
        code = cli.main(["run", str(tiny_run), "-m", "kalman2d", "-o", str(d / "t"), "-p", f"{key}={value}"])
        assert code in (0, 2)
        if code == 2:
            raise SystemExit(2)
