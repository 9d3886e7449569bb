"""Issue 6's hostile scenarios and ``synth render`` flags, one named regression
test each: a ScenarioError naming the file and field (exit 2), never a traceback."""
from __future__ import annotations

import copy
import time
import tracemalloc

import numpy as np
import pytest
import yaml

from synth import cli
from synth.camera import Camera
from synth.scenario import SCHEMA_LIMITS, ScenarioError, load_scenario, scenario_from_dict
from synth.scenario.errors import describe_found

SCENARIOS_DIR = __import__("pathlib").Path(__file__).resolve().parents[2] / "scenarios"

BASE = {
    "name": "t", "duration_s": 2.0,
    "camera": {"position": [-20.0, -12.0, 7.0], "look_at": [20.0, 0.0, 0.0], "hfov_deg": 55.0},
    "vehicles": [{"type": "sedan", "trajectory": {"waypoints": [[-30.0, -1.75], [30.0, -1.75]], "speed_mps": 10.0}}],
}


def doc(**changes):
    d = copy.deepcopy(BASE)
    d.update(changes)
    return d


def vehicle(**changes):
    v = copy.deepcopy(BASE["vehicles"][0])
    v.update(changes)
    return v


def write(tmp_path, text, name="s.yaml"):
    path = tmp_path / name
    path.write_text(text if isinstance(text, str) else yaml.safe_dump(text))
    return path


def test_waypoints_alternating_far_apart_refused_in_bounded_memory():
    """200 waypoints alternating [1e4, 0] / [-1e4, 0] reached 6 GB inside validation."""
    wps = [[1e4, 0.0] if i % 2 == 0 else [-1e4, 0.0] for i in range(200)]
    tracemalloc.start()
    t0 = time.perf_counter()
    with pytest.raises(ScenarioError, match=r"vehicles\[0\]\.trajectory\.waypoints: expected a path of at most 20000 m"):
        scenario_from_dict(doc(vehicles=[vehicle(trajectory={"waypoints": wps})]))
    peak = tracemalloc.get_traced_memory()[1] / 2 ** 20
    tracemalloc.stop()
    assert peak < 50 and time.perf_counter() - t0 < 2


def test_too_many_waypoints_vehicles_occluders():
    with pytest.raises(ScenarioError, match=r"waypoints: expected a list of at least 2 waypoints of at most 1000"):
        scenario_from_dict(doc(vehicles=[vehicle(trajectory={"waypoints": [[i * 0.1, 0.0] for i in range(1001)]})]))
    with pytest.raises(ScenarioError, match=r"^<memory>: vehicles: expected a list of vehicles of at most 1000 entries"):
        scenario_from_dict(doc(vehicles=[vehicle()] * 1001))
    with pytest.raises(ScenarioError, match=r"occluders: expected a list of occluders of at most 1000"):
        scenario_from_dict(doc(occluders=[{"kind": "pole", "position": [0.0, 9.0]}] * 1001))


def test_fps_of_400_digits_is_a_clean_error():
    """Given as data (no YAML), an int past float's range was an OverflowError."""
    with pytest.raises(ScenarioError, match=r"fps: expected a finite number in \(0, 240\], found <a whole number of about 400"):
        scenario_from_dict(doc(fps=int("1" * 400)))


def test_seed_of_5000_digits_in_a_file(tmp_path):
    path = write(tmp_path, yaml.safe_dump(BASE) + "seed: " + "1" * 5000 + "\n")
    with pytest.raises(ScenarioError, match=r"s\.yaml: line \d+, column \d+: expected a number of at most 100"):
        load_scenario(path)


def test_nesting_1000_deep_names_file_and_line(tmp_path):
    path = write(tmp_path, "name: " + "[" * 1000 + "]" * 1000 + "\n")
    with pytest.raises(ScenarioError, match=r"s\.yaml: line 1, column \d+: expected at most 32 levels of nesting"):
        load_scenario(path)


def test_strong_distortion_refused_when_validated():
    """dist [-0.5, 0, 0, 0, 0] was a ValueError at render time asking for a 1479542×726584 px margin."""
    cam = dict(BASE["camera"], dist=[-0.5, 0.0, 0.0, 0.0, 0.0])
    with pytest.raises(ScenarioError, match=r"camera\.dist: expected a lens distortion the renderer can invert"):
        scenario_from_dict(doc(camera=cam))
    # a moderate one is fine (the tracker test below uses it)
    assert scenario_from_dict(doc(camera=dict(BASE["camera"], dist=[-0.28, 0.07, 0.0, 0.0, 0.0]))).camera.has_distortion


def test_distortion_remap_failure_is_a_camera_error():
    """The renderer's own check (the whole image) raises what the CLI reports cleanly."""
    from synth.camera import CameraError
    from synth.lens import DistortionRemap

    cam = scenario_from_dict(doc(resolution=[64, 48])).camera
    strong = Camera(K=cam.K, R=cam.R, t=cam.t, width=64, height=48, dist=np.array([-0.5, 0, 0, 0, 0.0]))
    with pytest.raises(CameraError):
        DistortionRemap(strong)


def test_vehicle_id_past_16_bits_refused():
    """id 70000 passed the schema (≤ 1e6) but the masks hold 16-bit ids."""
    assert SCHEMA_LIMITS.max_vehicle_id == 65535
    with pytest.raises(ScenarioError, match=r"vehicles\[0\]\.id: expected a whole number in \[1, 65535\], found 70000"):
        scenario_from_dict(doc(vehicles=[vehicle(id=70000)]))
    assert scenario_from_dict(doc(vehicles=[vehicle(id=65535)])).vehicles[0].id == 65535


@pytest.mark.parametrize("plate", ["DM-1234\n", "DM-1234\n\n", "\nDM-1234"])
def test_plate_with_a_trailing_newline_refused(plate):
    with pytest.raises(ScenarioError, match=r"vehicles\[0\]\.plate: expected a plate text"):
        scenario_from_dict(doc(vehicles=[vehicle(plate=plate)]))


def test_name_fullmatch_and_length():
    with pytest.raises(ScenarioError, match="name: expected a name of 1–64"):
        scenario_from_dict(doc(name="ok\n"))
    with pytest.raises(ScenarioError, match="name: expected a name of 1–64"):
        scenario_from_dict(doc(name="n" * 1_000_000))  # a 1 MB name was accepted
    assert scenario_from_dict(doc(name="n" * 64)).name == "n" * 64
    with pytest.raises(ScenarioError, match="description: expected a string of at most 1000 characters"):
        scenario_from_dict(doc(description="d" * 1001))


def test_sexagesimal_fps_is_a_string(tmp_path):
    """`fps: 1:30` meant 90 fps (YAML 1.1 sexagesimal)."""
    path = write(tmp_path, yaml.safe_dump(BASE) + "fps: 1:30\n")
    with pytest.raises(ScenarioError, match=r"fps: expected a number in \(0, 240\], found '1:30' \(a string\)"):
        load_scenario(path)


def test_a_5mb_value_is_not_echoed():
    err = pytest.raises(ScenarioError, scenario_from_dict, doc(vehicles=[vehicle(type="x" * 5_000_000)])).value
    assert len(str(err)) < 1000 and "vehicles[0].type" in str(err)


def test_found_of_an_alias_expanded_value_is_built_in_bounded_time():
    """`describe_found()` built repr(value) of the whole expanded value before cutting it."""
    v = ["lol"] * 9
    for _ in range(12):
        v = [v] * 9  # 9¹³ strings by reference
    t0 = time.perf_counter()
    text = describe_found(v)
    assert time.perf_counter() - t0 < 0.1 and len(text) < 200
    assert len(describe_found("x" * 10 ** 7)) < 200 and "digits" in describe_found(10 ** 5000)


# -- synth render flags: checked like the file's keys ---------------------------------
@pytest.fixture
def stub_render(monkeypatch):
    """``synth render`` with the render stubbed out: the scenarios it would render."""
    import synth.generate

    calls = []
    monkeypatch.setattr(synth.generate, "render_scenario", lambda sc, out, opts, **kw: calls.append(sc) or out)
    return calls


@pytest.mark.parametrize("flags, message", [
    # --duration 1e-9 wrote a 0-frame run with no video and exit 0
    (["--duration", "1e-9"], r"--duration: expected at least one frame"),
    (["--duration", "nan"], r"--duration: expected a finite number"),
    (["--duration", "-1"], r"--duration: expected a number in \(0, 3600\]"),
    # --resolution 2x2 was accepted; 100000x100000 a GLError; 16384x16384 4.3 GB then an av.error
    (["--resolution", "2x2"], r"--resolution \(width\): expected a whole number in \[16, 8192\], found 2"),
    (["--resolution", "100000x100000"], r"--resolution \(width\): expected a whole number in \[16, 8192\]"),
    (["--resolution", "16384x16384"], r"--resolution \(width\): expected a whole number in \[16, 8192\]"),
    (["--resolution", "320x241"], r"--resolution \(height\): expected an even number of pixels"),
    (["--resolution", "9" * 400 + "x240"], r"--resolution \(width\): expected a whole number in \[16, 8192\]"),
    # --seed 2**70 wrote a run whose own scenario.resolved.yaml was then refused
    (["--seed", str(2 ** 70)], r"--seed: expected a whole number in \[0, 9\.22337e\+18\]"),
    (["--seed", "-1"], r"--seed: expected a whole number in \[0, "),
])
def test_render_flags_checked_like_the_file(flags, message, tmp_path, stub_render, capsys):
    path = write(tmp_path, BASE)
    assert cli.main(["render", str(path), "-o", str(tmp_path / "out"), "-q", *flags]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"synth: error: {path}: ") and len(err.splitlines()) == 1
    import re
    assert re.search(message, err), err
    assert not stub_render and not (tmp_path / "out").exists()


def test_render_flags_within_range_give_a_resolved_scenario_that_loads_back(tmp_path, stub_render):
    path = write(tmp_path, BASE)
    assert cli.main(["render", str(path), "-o", str(tmp_path / "out"), "-q", "--seed", str(2 ** 63 - 1),
                     "--resolution", "16x16", "--duration", "0.04"]) == 0
    sc = stub_render[0]
    assert (sc.width, sc.height, sc.n_frames, sc.seed) == (16, 16, 1, 2 ** 63 - 1)
    assert scenario_from_dict(yaml.safe_load(yaml.safe_dump(sc.resolved))) == sc
    resolved = write(tmp_path, sc.resolved, "resolved.yaml")
    assert load_scenario(resolved) == sc


def test_argparse_form_errors_exit_2(tmp_path, capsys):
    path = write(tmp_path, BASE)
    for flags in (["--resolution", "big"], ["--seed", "1" * 5000], ["--duration", "soon"]):
        with pytest.raises(SystemExit) as info:
            cli.main(["render", str(path), "-o", str(tmp_path / "o"), *flags])
        assert info.value.code == 2
    assert "Traceback" not in capsys.readouterr().err
