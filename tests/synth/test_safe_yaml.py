"""The bounded YAML loader: every limit is checked while composing, before anything is built."""
from __future__ import annotations

import time
import tracemalloc

import pytest
import yaml

from synth.safe_yaml import YamlLimitError, YamlLimits, load_bounded
from synth.scenario import ScenarioError, load_scenario

# The 594-byte alias bomb of issue 6 (9 levels of 9 aliases: 9⁹ ≈ 387 million strings)
ALIAS_BOMB = "\n".join(
    [f'a0: &a0 [{", ".join(["lol"] * 9)}]']
    + [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, 9)]
    + ["name: *a8", ""])


def _bounded(fn):
    """(result or exception, seconds, peak traced MiB) of fn()."""
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        out = fn()
    except Exception as exc:  # noqa: BLE001 - returned for the test to judge
        out = exc
    dt = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1] / 2 ** 20
    tracemalloc.stop()
    return out, dt, peak


def test_alias_bomb_refused_quickly_and_small(tmp_path):
    path = tmp_path / "bomb.yaml"
    path.write_text(ALIAS_BOMB)
    assert len(ALIAS_BOMB) < 700
    err, dt, peak = _bounded(lambda: load_scenario(path))
    assert isinstance(err, ScenarioError), err
    assert "nodes with aliases expanded" in str(err) and str(path) in str(err) and "line " in str(err)
    assert dt < 2.0 and peak < 20, (dt, peak)  # was 37 s and 3.1 GB (repr of the expanded value)


def test_recursive_alias_refused():
    with pytest.raises(YamlLimitError, match="inside its own anchor"):
        load_bounded("a: &a [1, *a]\n")


def test_merge_keys_count_at_their_expanded_size():
    text = "b: &b {" + ", ".join(f"k{i}: {i}" for i in range(50)) + "}\n" + \
           "".join(f"c{i}: {{<<: *b}}\n" for i in range(20))
    assert len(load_bounded(text)) == 21
    with pytest.raises(YamlLimitError, match="nodes with aliases expanded"):
        load_bounded(text, YamlLimits(max_nodes=1000))


@pytest.mark.parametrize("depth", [33, 1000, 100_000])
def test_deep_nesting_refused_with_a_line(depth):
    """Nesting ≥ 1000 deep was a RecursionError with no file or line."""
    with pytest.raises(YamlLimitError, match="levels of nesting") as info:
        load_bounded("x: " + "[" * depth + "]" * depth)
    assert info.value.problem_mark.line == 0


def test_nesting_through_aliases_counts():
    inner = "[" * 20 + "1" + "]" * 20
    with pytest.raises(YamlLimitError, match="aliases expanded"):
        load_bounded(f"a: &a {inner}\nb: {'[' * 15}*a{']' * 15}\n")


def test_too_many_aliases():
    text = "a: &a 1\nb: [" + ", ".join(["*a"] * 1001) + "]\n"
    with pytest.raises(YamlLimitError, match="aliases"):
        load_bounded(text)


def test_long_scalars_refused():
    with pytest.raises(YamlLimitError, match="a value of at most 10000 characters"):
        load_bounded("name: " + "n" * 10_001)
    with pytest.raises(YamlLimitError, match="a number of at most 100 characters"):
        load_bounded("fps: " + "1" * 400)  # was an OverflowError
    with pytest.raises(YamlLimitError, match="a number of at most 100 characters"):
        load_bounded("seed: " + "1" * 5000)  # was a ValueError inside PyYAML


@pytest.mark.parametrize("text, value", [
    ("1:30", "1:30"),  # YAML 1.1 sexagesimal: was 90
    ("-1:30", "-1:30"),
    ("1:30.5", "1:30.5"),
    ("190:20:30", "190:20:30"),
    ("30", 30), ("1_000", 1000), ("0x1f", 31), ("1.5", 1.5), ("1.0e+3", 1000.0), ("1e3", "1e3"), (".inf", float("inf")),
])
def test_numbers_without_sexagesimal(text, value):
    assert load_bounded(f"v: {text}") == {"v": value}


def test_duplicate_keys_and_tags_refused():
    with pytest.raises(yaml.constructor.ConstructorError, match="given twice"):
        load_bounded("a: 1\na: 2\n")
    with pytest.raises(yaml.constructor.ConstructorError):
        load_bounded("a: !!python/object/apply:os.system ['true']\n")


def test_file_size_and_kind_checked_before_parsing(tmp_path):
    big = tmp_path / "big.yaml"
    big.write_text("description: '" + "x" * (2 << 20) + "'\n")  # the 5 MB `type:` of issue 6 was echoed whole
    err, dt, peak = _bounded(lambda: load_scenario(big))
    assert isinstance(err, ScenarioError) and "at most 1048576 bytes" in str(err) and len(str(err)) < 300
    with pytest.raises(ScenarioError, match="a regular scenario file"):
        load_scenario("/dev/zero")
    with pytest.raises(ScenarioError, match="a directory"):
        load_scenario(tmp_path)


def test_limits_are_validated():
    with pytest.raises(ValueError, match="max_depth"):
        YamlLimits(max_depth=0)
