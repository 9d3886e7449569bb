"""The `synth` command line: list, overrides, argument errors (no GL needed)."""
from pathlib import Path

import numpy as np
import pytest

from synth.cli import apply_overrides, main
from synth.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def test_list_names_every_canonical_scenario(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    names = [line.split()[0] for line in out.splitlines()]
    for name in ("demo", "partial_occlusion", "total_occlusion", "sign_occlusion", "turning", "passing",
                 "highway_multi", "dense_50", "plates_10"):
        assert name in names


def test_resolution_override_scales_K_and_keeps_the_view():
    sc = load_scenario(SCENARIOS / "demo.yaml")
    small = apply_overrides(sc, (320, 240), 1.0)
    assert (small.width, small.height, small.duration_s) == (320, 240, 1.0)
    assert small.n_frames == 30
    P = np.array([[10.0, -3.0, 0.5], [30.0, 2.0, 1.0]])
    uv, _ = sc.camera.project(P)
    uv_small, _ = small.camera.project(P)
    # same view at half the size: (u + ½)/2 − ½
    np.testing.assert_allclose(uv_small, (uv + 0.5) / 2 - 0.5, atol=1e-9)
    assert small.resolved["resolution"] == [320, 240]


@pytest.mark.parametrize("argv", [
    ["render", "x.yaml"],  # no -o
    ["render", "x.yaml", "-o", "out", "--resolution", "321"],  # not WxH (an odd size is checked like the file: test_scenario_limits.py)
    ["render", "x.yaml", "-o", "out", "--platform", "vulkan"],  # unknown platform
])
def test_argument_errors_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as err:
        main(argv)
    assert err.value.code == 2
