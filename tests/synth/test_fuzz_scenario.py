"""Fuzz: hostile scenario files and ``synth render`` flags give a ScenarioError
(naming the file and the field) or a valid scenario — never another exception,
never a hang.  Settings and tally: tests/_fuzz.py."""
from __future__ import annotations

import copy

import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from _fuzz import FUZZ, HOSTILE_VALUES, outcome
from synth import cli
from synth.budget import BudgetError, check_budget
from synth.scenario import ScenarioError, load_scenario

BASE = {
    "name": "fuzz", "seed": 3, "fps": 10, "duration_s": 2.0, "resolution": [320, 240],
    "camera": {"position": [-20.0, -12.0, 7.0], "look_at": [20.0, 0.0, 0.0], "hfov_deg": 55.0,
               "dist": [-0.05, 0.01, 0.0, 0.0, 0.0]},
    "road": {"kind": "intersection", "lanes_per_direction": 2},
    "lighting": {"sun_direction": [0.3, 0.4, -0.866], "ambient": 0.3},
    "occluders": [{"kind": "sign", "position": [10.0, -9.0], "yaw_deg": 90.0}, {"kind": "tree", "position": [5.0, 9.0]}],
    "vehicles": [
        {"type": "sedan", "id": 4, "color": "red", "plate": "AB-1234", "shape": {"length": 4.6},
         "trajectory": {"waypoints": [[-30.0, -1.75], {"x": 0.0, "y": -1.75, "speed_mps": 6.0, "stop_s": 1.0},
                                      {"direction": "east", "lane": 0, "at_m": 30.0}], "speed_mps": 10.0}},
        {"type": "van", "random_shape": True, "trajectory": {"route": "right_turn", "from": "south", "stop_s": 1.0}},
        {"type": "bus", "trajectory": {"route": "lane_change", "direction": "west", "to_lane": 1, "at_m": 20.0}},
    ],
}


def _paths(node, prefix=()):
    """Every path into the document (keys and list indices)."""
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


PATHS = [p for p in _paths(BASE) if p]


@st.composite
def mutated_documents(draw):
    doc = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(PATHS))
        parent = doc
        try:
            for k in path[:-1]:
                parent = parent[k]
            last = path[-1]
            parent[last]  # noqa: B018 - the path may be gone after an earlier mutation
        except (KeyError, IndexError, TypeError):
            continue
        action = draw(st.sampled_from(["replace", "replace", "replace", "drop", "unknown key", "deep", "huge list"]))
        if action == "replace":
            parent[last] = draw(HOSTILE_VALUES)
        elif action == "drop":
            del parent[last]
        elif action == "unknown key" and isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=12))] = draw(HOSTILE_VALUES)
        elif action == "deep":
            v = draw(HOSTILE_VALUES)
            for _ in range(draw(st.integers(1, 40))):
                v = [v]
            parent[last] = v
        elif action == "huge list":
            parent[last] = [draw(HOSTILE_VALUES)] * draw(st.integers(0, 3000))
    return doc


@st.composite
def scenario_texts(draw):
    """YAML text of a mutated document, sometimes spliced with raw text (tags,
    aliases, broken syntax, bytes that are not UTF-8)."""
    text = yaml.safe_dump(draw(mutated_documents()), sort_keys=False, allow_unicode=True).encode("utf-8")
    if draw(st.booleans()):
        at = draw(st.integers(0, len(text)))
        piece = draw(st.one_of(
            st.binary(max_size=20),
            st.sampled_from([b"&a ", b"*a", b"*zz", b"!!python/object:os.system ", b"<<: *a\n", b"[", b"{", b"\t",
                             b"\xff\xfe", b"\n---\n", b"%YAML 1.1\n", b"!!binary ", b"? ", b": ", b"1:30", b"- "]),
            st.text(max_size=20).map(lambda s: s.encode("utf-8"))))
        text = text[:at] + piece + text[at:]
    if draw(st.booleans()) and text:  # truncated
        text = text[:draw(st.integers(0, len(text)))]
    return text


@FUZZ
@given(text=scenario_texts())
def test_fuzz_scenario_files_fail_cleanly(text, tmp_path_factory):
    path = tmp_path_factory.mktemp("fuzz", numbered=True) / "s.yaml"
    path.write_bytes(text)
    with outcome("scenario YAML", (ScenarioError,)):
        sc = load_scenario(path)
        check_budget(sc)  # an accepted scenario's estimate never fails either


FLAG_TEXT = st.one_of(st.text(max_size=12), st.sampled_from(
    ["nan", "inf", "-inf", "1e-9", "0", "-1", "1e400", "2x2", "0x0", "-320x240", "321x240", "8194x8192", "16384x16384",
     "100000x100000", "320x240x3", "320X240", "1" * 5000, "1" * 25, "9" * 400 + "x240", "1180591620717411303424",
     "320x240", "2.5", "1"]))


@FUZZ
@given(resolution=st.none() | FLAG_TEXT, duration=st.none() | FLAG_TEXT, seed=st.none() | FLAG_TEXT,
       budget=st.none() | FLAG_TEXT)
def test_fuzz_render_flags_fail_cleanly(resolution, duration, seed, budget, tmp_path_factory, monkeypatch):
    """``synth render`` with any flag values: exit 0 (the render stubbed out) or 2
    with a message — flags are checked like the file's keys."""
    import synth.generate

    rendered = []
    monkeypatch.setattr(synth.generate, "render_scenario", lambda sc, out, opts, **kw: rendered.append(sc) or out)
    d = tmp_path_factory.mktemp("flags", numbered=True)
    (d / "s.yaml").write_text(yaml.safe_dump(BASE))
    argv = ["render", str(d / "s.yaml"), "-o", str(d / "out"), "-q"]
    for flag, value in (("--resolution", resolution), ("--duration", duration), ("--seed", seed),
                        ("--max-memory-gib", budget)):
        if value is not None:
            argv.append(f"{flag}={value}")
    with outcome("synth render flags", (SystemExit,)):
        code = cli.main(argv)
        assert code in (0, 2)
        if code == 2:
            raise SystemExit(2)
        sc = rendered[0]
        if resolution is not None:
            w, h = (int(x) for x in resolution.lower().split("x"))
            assert (sc.width, sc.height) == (w, h) and 16 <= w <= 8192 and w % 2 == 0
        assert sc.n_frames >= 1 and 0 <= sc.seed < 2 ** 63
        # the resolved scenario the run would hold loads back
        again = cli.scenario_from_dict(yaml.safe_load(yaml.safe_dump(sc.resolved)))
        assert again == sc


@pytest.mark.parametrize("seed", range(3))
def test_fuzz_budget_never_fails_on_a_valid_scenario(seed):
    """(A fixed check beside the fuzzers: the shipped-like base is within the default budget.)"""
    from synth.scenario import scenario_from_dict

    doc = copy.deepcopy(BASE)
    doc["seed"] = seed
    est = check_budget(scenario_from_dict(doc))
    assert est.frames == 20 and est.memory_bytes > 0
    with pytest.raises(BudgetError):
        check_budget(scenario_from_dict({**doc, "resolution": [8192, 8192], "fps": 240, "duration_s": 3600.0}))
