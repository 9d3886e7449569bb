"""A scenario's moving camera (``camera.motion``): read, resolved, refused with the field's path."""
from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from synth.cli import apply_overrides
from synth.scenario import ScenarioError, scenario_from_dict

BASE = """\
name: t
seed: 5
fps: 10
duration_s: 3.0
camera: {position: [0.0, -20.0, 80.0], look_at: [0.0, 0.0, 0.0], hfov_deg: 45.0}
vehicles:
  - type: sedan
    trajectory: {route: straight, direction: east}
"""


def _doc(motion=None) -> dict:
    doc = yaml.safe_load(BASE)
    if motion is not None:
        doc["camera"]["motion"] = motion
    return doc


def test_a_static_camera_has_no_motion_and_one_pose():
    sc = scenario_from_dict(_doc())
    assert not sc.camera_moves and "motion" not in sc.resolved["camera"]
    R, t = sc.camera_poses()
    assert R.shape == (30, 3, 3) and np.all(R == sc.camera.R) and np.all(t == sc.camera.t)
    assert sc.camera_at(17) is sc.camera


def test_keyframes_pass_and_jitter_are_read_and_resolved():
    sc = scenario_from_dict(_doc({"keyframes": [{"time_s": 2.0, "position": [10.0, -15.0, 70.0],
                                                 "look_at": [10.0, 0.0, 0.0]}],
                                  "jitter": {"position_m": 0.2, "rotation_deg": 0.1}}))
    assert sc.camera_moves
    motion = sc.resolved["camera"]["motion"]
    # every default written out; the jitter's seed is the scenario's
    assert motion["jitter"] == {"position_m": 0.2, "rotation_deg": 0.1, "frequency_hz": 0.5, "seed": 5}
    again = scenario_from_dict(json.loads(json.dumps(sc.resolved)))
    assert again == sc and again.resolved == sc.resolved
    # frame 0's camera is the scenario's camera; frame k's moves
    assert sc.camera_at(0) == sc.camera
    assert np.linalg.norm(sc.camera_at(20).center_world - [10.0, -15.0, 70.0]) < 1.0
    assert not np.allclose(sc.camera_at(5).R, sc.camera.R)
    passing = scenario_from_dict(_doc({"pass": {"speed_mps": 4.0, "heading_deg": 90.0}}))
    assert passing.camera_at(10).center_world == pytest.approx([0.0, -16.0, 80.0])
    assert passing.resolved["camera"]["motion"] == {"pass": {"speed_mps": 4.0, "heading_deg": 90.0}}


def test_a_motion_that_moves_nothing_is_a_static_camera():
    sc = scenario_from_dict(_doc({"pass": {"speed_mps": 0.0}, "jitter": {}}))
    assert not sc.camera_moves and sc == scenario_from_dict(_doc())


def test_overrides_keep_the_motion():
    sc = scenario_from_dict(_doc({"pass": {"speed_mps": 4.0}}))
    small = apply_overrides(sc, (160, 120), 1.0)
    assert small.camera_moves and small.n_frames == 10
    assert small.camera_at(9).center_world == pytest.approx(sc.camera_at(9).center_world)
    assert small.camera_at(9).K[0, 0] == pytest.approx(sc.camera.K[0, 0] / 4)  # 640 → 160 px


@pytest.mark.parametrize("motion, path, expected", [
    ({"keyframes": [], "pass": {"speed_mps": 1.0}}, "camera.motion", "not both"),
    ({"keyframes": []}, "camera.motion.keyframes", "a list of keyframes"),
    ({"keyframes": [{"time_s": 0.0, "position": [0, 0, 50], "look_at": [1, 1, 0]}]},
     "camera.motion.keyframes[0].time_s", "a number in (0, 3600]"),
    ({"keyframes": [{"time_s": 2.0, "position": [0, 0, 50], "look_at": [1, 1, 0]},
                    {"time_s": 1.0, "position": [0, 0, 50], "look_at": [1, 1, 0]}]},
     "camera.motion.keyframes[1].time_s", "a number in (2, 3600]"),
    ({"keyframes": [{"time_s": 2.0, "position": [0, 0, 50]}]}, "camera.motion.keyframes[0].look_at", "required"),
    ({"pass": {"speed_mps": -1.0}}, "camera.motion.pass.speed_mps", "a number in [0, 300]"),
    ({"pass": {"heading_deg": 3.0}}, "camera.motion.pass.speed_mps", "required"),
    ({"jitter": {"rotation_deg": 20.0}}, "camera.motion.jitter.rotation_deg", "a number in [0, 10]"),
    ({"jitter": {"amplitude": 1.0}}, "camera.motion.jitter.amplitude", "a known key"),
    ({"orbit": {}}, "camera.motion.orbit", "a known key"),
    # through a view straight down (parallel to up) at frame 15 (t = 1.5 s)
    ({"keyframes": [{"time_s": 3.0, "position": [0.0, 20.0, 80.0], "look_at": [0.0, 0.0, 0.0]}]},
     "camera.motion", "defined at every frame"),
])
def test_bad_motions_are_refused_naming_the_field(motion, path, expected):
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(_doc(motion), source="x.yaml")
    assert err.value.field_path == path
    assert expected in err.value.expected
