"""The pre-flight budget: estimates grow with the request, a request past a limit
is refused before anything is built (naming the flag and variable that raise it)."""
from __future__ import annotations

import copy

import pytest
import yaml

from synth import cli
from synth.budget import Budget, BudgetError, budget_from_env, check_budget, estimate_run
from synth.scenario import list_scenarios, scenario_from_dict
from test_scenario_limits import BASE, SCENARIOS_DIR, doc, vehicle  # noqa: F401


def test_estimate_grows_with_frames_pixels_and_vehicles():
    small = estimate_run(scenario_from_dict(doc()))
    for bigger in (doc(duration_s=20.0), doc(resolution=[1280, 960]), doc(vehicles=[vehicle()] * 50)):
        e = estimate_run(scenario_from_dict(bigger))
        assert e.memory_bytes >= small.memory_bytes and e.disk_bytes > small.disk_bytes and e.time_s > small.time_s
    assert estimate_run(scenario_from_dict(doc()), frames_png=True).disk_bytes > small.disk_bytes


def test_every_shipped_scenario_is_within_the_default_budget():
    for path, name, _ in list_scenarios(SCENARIOS_DIR):
        from synth.scenario import load_scenario

        check_budget(load_scenario(path), Budget())


@pytest.mark.parametrize("case, figure", [
    # the largest scenario validation allows reached 6 GB in 38 s
    (dict(resolution=[8192, 8192], fps=240, duration_s=3600.0), "memory"),
    # 1000 vehicles reached 6 GB in 32 s (14 GiB measured on one spot)
    (dict(vehicles=[vehicle()] * 1000), "memory"),
    # a long run at full HD: disk
    (dict(resolution=[1920, 1080], fps=60, duration_s=3600.0), "GiB of disk"),
    # an hour of 40 vehicles at 640×480: time
    (dict(resolution=[640, 480], fps=30, duration_s=3600.0, vehicles=[vehicle()] * 40), "h of rendering"),
])
def test_huge_requests_refused(case, figure):
    with pytest.raises(BudgetError, match=rf"budget: expected a render within .* {figure}.*raise the limit with --max-"):
        check_budget(scenario_from_dict(doc(**case)))


def test_the_limit_can_be_raised_by_flag_or_environment():
    sc = scenario_from_dict(doc(vehicles=[vehicle()] * 1000))
    with pytest.raises(BudgetError) as info:
        check_budget(sc)
    assert "--max-memory-gib" in str(info.value) and "SYNTH_MAX_MEMORY_GIB=" in str(info.value)
    check_budget(sc, budget_from_env({}, memory_gib=64.0))
    check_budget(sc, budget_from_env({"SYNTH_MAX_MEMORY_GIB": "64"}))
    assert budget_from_env({"SYNTH_MAX_MEMORY_GIB": "64"}, memory_gib=1.0).memory_gib == 1.0  # the flag wins


@pytest.mark.parametrize("env, flags, where", [
    ({"SYNTH_MAX_TIME_H": "abc"}, {}, "SYNTH_MAX_TIME_H"),
    ({"SYNTH_MAX_DISK_GIB": "nan"}, {}, "SYNTH_MAX_DISK_GIB"),
    ({}, {"memory_gib": -1.0}, "--max-memory-gib"),
    ({}, {"time_h": float("inf")}, "--max-time-h"),
])
def test_bad_budget_values_are_clean_errors(env, flags, where):
    with pytest.raises(BudgetError, match=rf"{where}: expected a finite number > 0"):
        budget_from_env(env, **flags)


def test_render_refuses_past_budget_before_writing(tmp_path, monkeypatch, capsys):
    import synth.generate

    monkeypatch.setattr(synth.generate, "render_scenario", lambda *a, **kw: pytest.fail("rendered"))
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(doc(resolution=[8192, 8192], fps=240, duration_s=3600.0)))
    assert cli.main(["render", str(path), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "budget: expected a render within 4 GiB of memory" in err and "--max-memory-gib" in err
    assert not (tmp_path / "out").exists()
    assert cli.main(["render", str(path), "-o", str(tmp_path / "out"), "--max-memory-gib", "nan"]) == 2
    assert "--max-memory-gib: expected a finite number > 0" in capsys.readouterr().err
