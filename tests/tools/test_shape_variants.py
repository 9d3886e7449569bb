"""tools/shape_variants.py: seeded random-shape variants of scenarios, validated, never replacing a file."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from synth.scenario.yaml_io import load_scenario
from synth.vehicle import preset

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("shape_variants", ROOT / "tools" / "shape_variants.py")
shape_variants = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(shape_variants)


def test_a_variant_draws_every_vehicles_shape_from_its_seed(tmp_path):
    src = ROOT / "scenarios" / "passing.yaml"
    assert shape_variants.main([str(src), "--seeds", "101", "102", "-o", str(tmp_path)]) == 0
    a, b = load_scenario(tmp_path / "passing_r101.yaml"), load_scenario(tmp_path / "passing_r102.yaml")
    base = load_scenario(src)
    assert a.name == "passing_r101" and a.seed == 101 and b.seed == 102
    for va, vb, v0 in zip(a.vehicles, b.vehicles, base.vehicles):
        assert va.vehicle_type == v0.vehicle_type and va.trajectory == v0.trajectory  # the same scripted motion
        p = preset(va.vehicle_type).as_array()
        assert np.allclose(v0.shape.as_array(), p)  # the canonical scenario: the preset itself
        assert not np.allclose(va.shape.as_array(), p) and not np.allclose(va.shape.as_array(), vb.shape.as_array())
    again = tmp_path / "again"
    shape_variants.main([str(src), "--seeds", "101", "-o", str(again)])
    assert (again / "passing_r101.yaml").read_text() == (tmp_path / "passing_r101.yaml").read_text()  # seeded


def test_an_existing_file_is_never_replaced_and_bad_input_is_named(tmp_path, capsys):
    src = ROOT / "scenarios" / "turning.yaml"
    mine = tmp_path / "turning_r7.yaml"
    mine.write_text("not mine to replace\n")
    assert shape_variants.main([str(src), "--seeds", "6", "7", "-o", str(tmp_path)]) == 1
    assert mine.read_text() == "not mine to replace\n" and not (tmp_path / "turning_r6.yaml").exists()
    assert "turning_r7.yaml: exists" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nvehicles: 3\n")
    assert shape_variants.main([str(bad), "--seeds", "1", "-o", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert "bad.yaml" in err and "vehicles" in err and not (tmp_path / "out").exists()
    bad.write_text("name: x\nvehicles:\n  - {type: spaceship}\n")
    assert shape_variants.main([str(bad), "--seeds", "1", "-o", str(tmp_path / "out")]) == 1
    assert "duration_s" in capsys.readouterr().err and not (tmp_path / "out").exists()  # validated in full
