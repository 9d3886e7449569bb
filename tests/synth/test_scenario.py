"""Scenario loading: the canonical files, malformed files, determinism, round trip."""
from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from synth.scenario import (Scenario, ScenarioError, lane_point, list_scenarios, load_scenario,
                            scenario_from_dict)
from synth.vehicle import SHAPE_PARAMETERS, preset

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
CANONICAL = ("demo", "partial_occlusion", "total_occlusion", "sign_occlusion", "turning", "passing",
             "highway_multi", "dense_50", "plates_10", "aerial_multi", "aerial_turning", "aerial_passing",
             "aerial_sign")

BASE = """\
name: t
duration_s: 2.0
camera: {position: [-20.0, -12.0, 7.0], look_at: [20.0, 0.0, 0.0], hfov_deg: 55.0}
vehicles:
  - type: sedan
    trajectory: {waypoints: [[-30.0, -1.75], [30.0, -1.75]], speed_mps: 10.0}
  - type: van
    plate: AB-1234
    trajectory: {route: straight, direction: west, lane: 1}
"""


def base() -> dict:
    return yaml.safe_load(BASE)


@pytest.mark.parametrize("name", CANONICAL)
def test_canonical_scenarios_load(name):
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    assert sc.name == name and sc.description
    # the aerial clips are low-resolution video at 15 fps, as the first paper's
    expected = (320, 240, 15.0) if name.startswith("aerial_") else (640, 480, 30.0)
    assert (sc.width, sc.height, sc.fps) == expected
    assert sc.n_frames >= 60
    json.dumps(sc.resolved)  # plain JSON


def test_list_scenarios_names_every_canonical_file():
    rows = list_scenarios(SCENARIOS)
    assert {name for _, name, _ in rows} >= set(CANONICAL)
    assert all(desc for _, _, desc in rows)


# -- malformed documents -----------------------------------------------------------
def _set(doc, path, value):
    """Set (or with value=DROP remove) the field at a dotted/indexed path."""
    keys = path.replace("[", ".").replace("]", "").split(".")
    node = doc
    for k in keys[:-1]:
        node = node[int(k)] if k.isdigit() else node[k]
    last = int(keys[-1]) if keys[-1].isdigit() else keys[-1]
    if value is DROP:
        del node[last]
    else:
        node[last] = value


DROP = object()
BAD_FIELDS = [
    # a required top-level field missing
    ("duration_s", DROP, "duration_s"),
    # a required vehicle field missing
    ("vehicles[0].type", DROP, "vehicles[0].type"),
    # wrong type: a string where a number goes
    ("fps", "thirty", "fps"),
    # a quoted number is a string too (and the message says so)
    ("duration_s", "2.0", "duration_s"),
    # wrong type: a mapping where a list goes
    ("vehicles", {"a": 1}, "vehicles"),
    # unknown top-level key (a typo)
    ("durations", 3.0, "durations"),
    # unknown nested key (a typo of color)
    ("vehicles[0].colour", "red", "vehicles[0].colour"),
    # unknown key inside a waypoint
    ("vehicles[0].trajectory.waypoints[0]", {"x": 1.0, "y": 2.0, "z": 0.0}, "vehicles[0].trajectory.waypoints[0].z"),
    # bad enum: vehicle type
    ("vehicles[0].type", "sedna", "vehicles[0].type"),
    # bad enum: plate style
    ("vehicles[0].plate_style", "mars", "vehicles[0].plate_style"),
    # bad enum: road kind
    ("road", {"kind": "roundabout"}, "road.kind"),
    # negative duration
    ("duration_s", -1.0, "duration_s"),
    # zero speed
    ("vehicles[0].trajectory.speed_mps", 0.0, "vehicles[0].trajectory.speed_mps"),
    # negative start time
    ("vehicles[0].trajectory.start_s", -0.5, "vehicles[0].trajectory.start_s"),
    # non-finite numbers
    ("vehicles[0].trajectory.waypoints[0]", [math.nan, 0.0], "vehicles[0].trajectory.waypoints[0][0]"),
    ("camera.position", [0.0, math.inf, 5.0], "camera.position[1]"),
    # a waypoint with three coordinates
    ("vehicles[0].trajectory.waypoints[1]", [1.0, 2.0, 3.0], "vehicles[0].trajectory.waypoints[1]"),
    # one waypoint only
    ("vehicles[0].trajectory.waypoints", [[0.0, 0.0]], "vehicles[0].trajectory.waypoints"),
    # two coincident waypoints
    ("vehicles[0].trajectory.waypoints", [[0.0, 0.0], [0.0, 0.0]], "vehicles[0].trajectory.waypoints[1]"),
    # a colour component outside 0..1
    ("vehicles[0].color", [1.2, 0.0, 0.0], "vehicles[0].color[0]"),
    # an unknown colour name
    ("vehicles[0].color", "octarine", "vehicles[0].color"),
    # a shape override that breaks validity: the message names the parameter
    ("vehicles[0].shape", {"roof_width": 3.0}, "vehicles[0].shape.roof_width"),
    # a negative shape length
    ("vehicles[0].shape", {"length": -4.0}, "vehicles[0].shape.length"),
    # an unknown shape parameter
    ("vehicles[0].shape", {"lenght": 4.0}, "vehicles[0].shape.lenght"),
    # a lowercase plate text
    ("vehicles[0].plate", "ab-12", "vehicles[0].plate"),
    # a lane that does not exist
    ("vehicles[1].trajectory.lane", 5, "vehicles[1].trajectory.lane"),
    # north on a straight road
    ("vehicles[1].trajectory.direction", "north", "vehicles[1].trajectory.direction"),
    # a turn on a straight road
    ("vehicles[1].trajectory", {"route": "right_turn", "from": "south"}, "vehicles[1].trajectory.route"),
    # waypoints and route at once
    ("vehicles[1].trajectory.waypoints", [[0.0, 0.0], [1.0, 0.0]], "vehicles[1].trajectory.route"),
    # a float id
    ("vehicles[0].id", 1.5, "vehicles[0].id"),
    # two camera intrinsics forms at once
    ("camera.K", [[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]], "camera"),
    # a K that is not upper triangular
    ("camera", {"position": [0.0, 0.0, 5.0], "look_at": [10.0, 0.0, 0.0],
                "K": [[500.0, 0.0, 320.0], [3.0, 500.0, 240.0], [0.0, 0.0, 1.0]]}, "camera.K"),
    # camera looking straight down with up parallel to the view
    ("camera", {"position": [0.0, 0.0, 10.0], "look_at": [0.0, 0.0, 0.0], "hfov_deg": 60.0}, "camera.look_at"),
    # camera looking at itself
    ("camera.look_at", [-20.0, -12.0, 7.0], "camera.look_at"),
    # field of view out of range
    ("camera.hfov_deg", 180.0, "camera.hfov_deg"),
    # sunlight going up
    ("lighting", {"sun_direction": [0.0, 0.3, 0.9]}, "lighting.sun_direction"),
    # ambient light outside [0, 1]
    ("lighting", {"ambient": 1.5}, "lighting.ambient"),
    # an occluder kind that does not exist
    ("occluders", [{"kind": "billboard", "position": [0.0, 0.0]}], "occluders[0].kind"),
    # a size key a kind does not take (a building has no panel)
    ("occluders", [{"kind": "building", "position": [0.0, 0.0], "panel_height_m": 1.0}],
     "occluders[0].panel_height_m"),
    # a sign panel taller than its pole
    ("occluders", [{"kind": "sign", "position": [0.0, 0.0], "height_m": 1.0, "panel_height_m": 1.2}],
     "occluders[0].panel_height_m"),
    # resolution with a float
    ("resolution", [640.5, 480], "resolution[0]"),
    # an odd height (H.264 in yuv420p needs even sizes)
    ("resolution", [640, 481], "resolution[1]"),
    # a negative seed
    ("seed", -3, "seed"),
    # a boolean where a number goes
    ("fps", True, "fps"),
    # a name with a slash (names become directory names)
    ("name", "a/b", "name"),
]


@pytest.mark.parametrize("path, value, field", BAD_FIELDS,
                         ids=[f"{p}={'<dropped>' if v is DROP else repr(v)}"[:60] for p, v, _ in BAD_FIELDS])
def test_malformed_field_names_file_and_field(path, value, field):
    doc = base()
    _set(doc, path, value)
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(doc, source="bad.yaml")
    msg = str(info.value)
    assert msg.startswith("bad.yaml: ") and info.value.source == "bad.yaml"
    assert info.value.field_path == field, msg
    assert f": {field}: expected " in msg


def test_shape_error_names_parameter_and_value():
    doc = base()
    doc["vehicles"][0]["shape"] = {"roof_width": 3.0}
    with pytest.raises(ScenarioError, match=r"roof_width: expected ≤ width = 1.8.*found 3"):
        scenario_from_dict(doc, source="s.yaml")


def test_duplicate_ids_name_both_vehicles():
    doc = base()
    doc["vehicles"][0]["id"] = 7
    doc["vehicles"][1]["id"] = 7
    with pytest.raises(ScenarioError, match=r"vehicles\[1\]\.id: .*vehicles\[0\] has id 7"):
        scenario_from_dict(doc, source="s.yaml")


def test_implicit_id_colliding_with_a_given_one():
    doc = base()
    doc["vehicles"][1]["id"] = 1  # vehicles[0] gets id 1 by position
    with pytest.raises(ScenarioError, match=r"vehicles\[1\]\.id"):
        scenario_from_dict(doc, source="s.yaml")


def test_duplicate_plates_name_both_vehicles():
    doc = base()
    doc["vehicles"][0]["plate"] = "AB-1234"
    with pytest.raises(ScenarioError, match=r"vehicles\[1\]\.plate: .*vehicles\[0\] has it too.*'AB-1234'"):
        scenario_from_dict(doc, source="s.yaml")


BAD_FILES = [
    # empty file
    ("", "<top level>", "empty"),
    # only a comment: also empty
    ("# nothing here\n", "<top level>", "empty"),
    # YAML syntax error: the message gives the line
    ("name: t\nduration_s: [1.0\ncamera: {}\n", "line 3", "YAML"),
    # a python-object tag is refused by the safe loader
    ("name: !!python/object/apply:os.system ['echo hi']\n", "line 1", "python/object/apply:os.system"),
    # a top level that is a list
    ("- 1\n- 2\n", "<top level>", "mapping"),
    # a key given twice (PyYAML would keep the last silently)
    (BASE + "duration_s: 3.0\n", "line", "given twice"),
    # two documents in one file
    (BASE + "---\n" + BASE, "line", "YAML"),
    # a tab-indented block
    ("name: t\n\tduration_s: 1.0\n", "line 2", "YAML"),
]


@pytest.mark.parametrize("text, where, words", BAD_FILES, ids=range(len(BAD_FILES)))
def test_malformed_files_name_the_file_and_place(tmp_path, text, where, words):
    p = tmp_path / "broken.yaml"
    p.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    msg = str(info.value)
    assert msg.startswith(f"{p}: ") and where in msg and words in msg, msg


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match=r"nope\.yaml: <file>: expected an existing scenario file"):
        load_scenario(tmp_path / "nope.yaml")


def test_undecodable_file(tmp_path):
    p = tmp_path / "latin1.yaml"
    p.write_bytes(b"name: caf\xe9\n")
    with pytest.raises(ScenarioError, match="UTF-8"):
        load_scenario(p)


def test_yaml_merge_keys_are_allowed(tmp_path):
    # anchors and merges are plain data: shared trajectory settings with an override
    text = BASE.replace("trajectory: {route: straight, direction: west, lane: 1}",
                        "trajectory: {<<: {route: straight, direction: west, lane: 0}, lane: 1}")
    p = tmp_path / "merge.yaml"
    p.write_text(text)
    assert load_scenario(p).vehicles[1].trajectory.waypoints[0].y_m == pytest.approx(5.25)


# -- hypothesis: mutated documents raise ScenarioError and nothing else ---------------
def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


VALID = yaml.safe_load((SCENARIOS / "turning.yaml").read_text())
VALID["vehicles"][0]["shape"] = {"length": 4.5}
VALID["vehicles"][1]["trajectory"] = {"waypoints": [[-40.0, -1.75], {"x": 0.0, "y": -1.75, "speed_mps": 5.0, "stop_s": 1.0},
                                                    {"direction": "east", "lane": 1, "at_m": 40.0}]}
ALL_PATHS = [p for p in _paths(VALID) if p]
WRONG = st.one_of(st.none(), st.booleans(), st.integers(-10 ** 6, 10 ** 6), st.floats(allow_nan=True),
                  st.text(max_size=8), st.lists(st.integers(), max_size=4),
                  st.dictionaries(st.text(max_size=4), st.integers(), max_size=2))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.sampled_from(ALL_PATHS), st.one_of(st.just(DROP), WRONG)), min_size=1, max_size=3))
def test_mutated_documents_raise_only_scenario_errors(mutations):
    doc = copy.deepcopy(VALID)
    for path, value in mutations:
        node = doc
        try:
            for k in path[:-1]:
                node = node[k]
            if value is DROP:
                del node[path[-1]]
            else:
                node[path[-1]] = value
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation removed this path
    try:
        sc = scenario_from_dict(doc, source="mutated.yaml")
    except ScenarioError as exc:
        assert str(exc).startswith("mutated.yaml: ")
    else:
        assert isinstance(sc, Scenario)


# -- randomness, determinism, round trip ---------------------------------------------
def test_same_file_and_seed_give_equal_scenarios():
    a = load_scenario(SCENARIOS / "dense_50.yaml")
    b = load_scenario(SCENARIOS / "dense_50.yaml")
    assert a == b and a.resolved == b.resolved
    c = load_scenario(SCENARIOS / "dense_50.yaml", seed=12345)
    assert c.seed == 12345 and c.resolved["seed"] == 12345
    assert [v.plate_text for v in c.vehicles] != [v.plate_text for v in a.vehicles]
    assert [v.shape for v in c.vehicles] != [v.shape for v in a.vehicles]  # random_shape: true there
    assert a != c


def test_random_choices_come_from_the_seed_per_vehicle():
    doc = base()
    doc["seed"] = 5
    a = scenario_from_dict(copy.deepcopy(doc))
    # adding a vehicle at the end leaves the others' draws alone
    doc["vehicles"].append({"type": "suv", "random_shape": True,
                            "trajectory": {"route": "straight", "direction": "east", "lane": 0}})
    b = scenario_from_dict(doc)
    assert b.vehicles[:2] == a.vehicles
    # a given colour leaves the drawn plate of the same vehicle alone
    doc["vehicles"][0]["color"] = "red"
    c = scenario_from_dict(doc)
    assert c.vehicles[0].plate_text == b.vehicles[0].plate_text
    assert c.vehicles[0].color_rgb != b.vehicles[0].color_rgb or b.vehicles[0].color_rgb == (0.65, 0.06, 0.06)


def test_random_shape_is_valid_and_overrides_apply_on_top():
    doc = base()
    doc["vehicles"][0].update(random_shape=True, shape={"length": 4.4})
    sc = scenario_from_dict(doc)
    shape = sc.vehicles[0].shape
    assert shape.length == 4.4 and shape != preset("sedan").replace(length=4.4)


def test_generated_plates_are_unique_in_dense_traffic():
    sc = load_scenario(SCENARIOS / "dense_50.yaml")
    plates = [v.plate_text for v in sc.vehicles]
    assert len(set(plates)) == len(plates) == 50


@pytest.mark.parametrize("name", CANONICAL)
def test_resolved_round_trip(name):
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    # through JSON, as it is written next to the outputs
    again = scenario_from_dict(json.loads(json.dumps(sc.resolved)), source="resolved.json")
    assert again == sc
    assert again.resolved == sc.resolved
    for v in sc.resolved["vehicles"]:
        assert set(v["shape"]) == set(SHAPE_PARAMETERS)
    # plain Python types only: safe YAML can write it, and it reads back equal
    text = yaml.safe_dump(sc.resolved, sort_keys=False)
    assert scenario_from_dict(yaml.safe_load(text)) == sc

    def types(node):
        if isinstance(node, dict):
            return set().union({str}, *map(types, node.values()))
        if isinstance(node, list):
            return set().union(*map(types, node)) if node else set()
        return {type(node)}
    assert types(sc.resolved) <= {dict, list, str, int, float, bool, type(None)}


def test_resolved_writes_defaults_out():
    r = scenario_from_dict(base()).resolved
    assert r["fps"] == 30.0 and r["resolution"] == [640, 480] and r["seed"] == 0
    assert r["road"] == {"kind": "straight", "lanes_per_direction": 2, "lane_width_m": 3.5, "length_m": 200.0,
                         "shoulder_m": 2.0}
    assert len(r["camera"]["K"]) == 3 and r["camera"]["dist"] == [0.0] * 5
    assert all(isinstance(v["plate"], str) and v["plate_style"] for v in r["vehicles"])


# -- camera and road helpers -----------------------------------------------------------
def test_camera_forms_agree():
    doc = base()
    k = scenario_from_dict(doc).camera.K
    doc["camera"] = {"position": [-20.0, -12.0, 7.0], "look_at": [20.0, 0.0, 0.0],
                     "fx": float(k[0, 0]), "fy": float(k[1, 1]), "cx": float(k[0, 2]), "cy": float(k[1, 2])}
    assert np.allclose(scenario_from_dict(doc).camera.K, k)
    doc["camera"] = {"position": [0.0, 0.0, 10.0], "look_at": [0.0, 0.0, 0.0], "hfov_deg": 60.0, "up": [0.0, 1.0, 0.0]}
    cam = scenario_from_dict(doc).camera
    uv, _ = cam.project(np.array([[0.0, 0.0, 0.0]]))
    np.testing.assert_allclose(uv[0], [319.5, 239.5], atol=1e-9)


def test_sun_direction_is_normalised():
    doc = base()
    doc["lighting"] = {"sun_direction": [0.0, 3.0, -4.0]}
    assert scenario_from_dict(doc).lighting.sun_direction == pytest.approx((0.0, 0.6, -0.8))


@pytest.mark.parametrize("direction, lane, along, xy", [
    # east-bound lanes at y < 0 (drive on the right)
    ("east", 0, 10.0, (10.0, -1.75)),
    ("east", 1, -5.0, (-5.0, -5.25)),
    ("west", 0, 3.0, (3.0, 1.75)),
    # north-bound lanes at x > 0, south-bound at x < 0
    ("north", 1, 7.0, (5.25, 7.0)),
    ("south", 0, -2.0, (-1.75, -2.0)),
])
def test_lane_point_drives_on_the_right(direction, lane, along, xy):
    from synth.scenario import Road
    assert lane_point(Road(), direction, lane, along) == pytest.approx(xy)


def test_road_term_waypoints_and_routes():
    doc = base()
    doc["vehicles"][0]["trajectory"] = {"waypoints": [{"direction": "east", "lane": 1, "at_m": -50.0},
                                                      {"direction": "east", "lane": 1, "at_m": 50.0, "stop_s": 2.0}]}
    w = scenario_from_dict(doc).vehicles[0].trajectory.waypoints
    assert [(p.x_m, p.y_m, p.stop_s) for p in w] == [(-50.0, -5.25, 0.0), (50.0, -5.25, 2.0)]
    # lane change: starts on lane 0, ends on lane 1, stays between the lanes
    doc["vehicles"][0]["trajectory"] = {"route": "lane_change", "direction": "east", "from_lane": 0, "to_lane": 1,
                                        "at_m": 0.0, "length_m": 30.0}
    w = scenario_from_dict(doc).vehicles[0].trajectory.waypoints
    ys = [p.y_m for p in w]
    assert ys[0] == -1.75 and ys[-1] == -5.25 and min(ys) >= -5.25 and max(ys) <= -1.75
    assert w[0].x_m == -100.0 and w[-1].x_m == 100.0


@pytest.mark.parametrize("turn, came_from, end_heading", [
    ("right_turn", "south", 0.0),  # northbound → east
    ("left_turn", "south", math.pi),  # northbound → west
    ("right_turn", "west", -math.pi / 2),  # eastbound → south
    ("left_turn", "east", -math.pi / 2),  # westbound → south
])
def test_turn_routes_end_in_the_right_lane(turn, came_from, end_heading):
    doc = base()
    doc["road"] = {"kind": "intersection"}
    doc["vehicles"][0]["trajectory"] = {"route": turn, "from": came_from, "lane": 0, "approach_m": 40.0,
                                        "exit_m": 40.0}
    w = scenario_from_dict(doc).vehicles[0].trajectory.waypoints
    (x0, y0), (x1, y1) = (w[-2].x_m, w[-2].y_m), (w[-1].x_m, w[-1].y_m)
    assert math.atan2(y1 - y0, x1 - x0) == pytest.approx(end_heading)
    heading_out = {0.0: "east", math.pi: "west", -math.pi / 2: "south"}[end_heading]
    from synth.scenario import Road
    expected = lane_point(Road(kind="intersection"), heading_out, 0, x1 if heading_out in ("east", "west") else y1)
    assert (x1, y1) == pytest.approx(expected)


def test_the_documented_example_loads():
    import re
    text = (SCENARIOS.parent / "docs" / "scenarios.md").read_text()
    example = re.search(r"## Example\n\n```yaml\n(.*?)```", text, re.S).group(1)
    sc = scenario_from_dict(yaml.safe_load(example), source="docs/scenarios.md")
    assert sc.vehicles[1].shape.roof_height == 2.1 and sc.vehicles[0].plate_text == "AB-1234"


# -- the seeded draws ---------------------------------------------------------------
DRAWS = """\
name: t
duration_s: 2.0
camera: {position: [-20.0, -12.0, 7.0], look_at: [20.0, 0.0, 0.0], hfov_deg: 55.0}
vehicles:
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 1}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: west, lane: 1}}
  - {type: van, trajectory: {route: straight, direction: east, lane: 1, from_m: -40}}
"""


def test_golden_values_of_the_first_seeded_draws():
    # Pinned: a change to any stream (its key [seed, vehicle index, stream], the order of
    # the draws, the weights, the sampler) changes these.  Regenerate only on purpose,
    # and say so: every scenario's colours, plates and shapes change with them.
    from synth.scenario import COLOR_PALETTE

    sc = scenario_from_dict(yaml.safe_load(DRAWS), seed=2024)
    name_of = {tuple(v): k for k, v in COLOR_PALETTE.items()}
    got = [(name_of[tuple(v.color_rgb)], v.plate_style, v.plate_text) for v in sc.vehicles]
    assert got == [("blue", "kr", "95P 8885"), ("blue", "kr", "81F 9586"), ("black", "us", "6KWC 562")]
    a, b, c = (v.shape.as_dict() for v in sc.vehicles)
    assert a["length"] == pytest.approx(5.23594, abs=1e-6) and a["roof_width"] == pytest.approx(1.443027, abs=1e-6)
    assert a["roof_rear_x"] == pytest.approx(-0.769836, abs=1e-6)
    assert b["length"] == pytest.approx(4.338006, abs=1e-6) and b["clearance"] == pytest.approx(0.275195, abs=1e-6)
    assert b["rear_window_x"] == pytest.approx(-2.025616, abs=1e-6)
    assert c == preset("van").as_dict()  # no random_shape: the preset


def test_seeded_colours_differ_between_vehicles():
    # 50 vehicles with no given colour: the paint is drawn per vehicle (its own stream)
    sc = load_scenario(SCENARIOS / "dense_50.yaml")
    doc = yaml.safe_load((SCENARIOS / "dense_50.yaml").read_text())
    drawn = [v for v, d in zip(sc.vehicles, doc["vehicles"]) if "color" not in d]
    assert len(drawn) >= 40
    colours = [v.color_rgb for v in drawn]
    assert len(set(colours)) >= 8  # 12 paints, weighted: all but the rarest show up
    # … and independently of the plate style (one stream each): some style wears several paints
    by_style: dict[str, set] = {}
    for v in drawn:
        by_style.setdefault(v.plate_style, set()).add(v.color_rgb)
    assert max(len(s) for s in by_style.values()) >= 4
    assert len(by_style) >= 4
    # another seed, other paints
    other = load_scenario(SCENARIOS / "dense_50.yaml", seed=sc.seed + 1)
    assert [v.color_rgb for v in other.vehicles] != [v.color_rgb for v in sc.vehicles]


def test_a_generated_plate_that_collides_is_drawn_again():
    from synth.plates import random_plate_text

    doc = yaml.safe_load(DRAWS)
    doc["vehicles"][1]["plate_style"] = "eu"
    # vehicle 1's first draw, from its own stream [seed, 1, 3] …
    stream = np.random.default_rng([77, 1, 3])
    first, second = random_plate_text(stream, "eu"), random_plate_text(stream, "eu")
    assert first != second
    # … given to vehicle 0 explicitly: vehicle 1 must take the next draw of its stream
    doc["vehicles"][0]["plate"] = first
    sc = scenario_from_dict(doc, seed=77)
    plates = [v.plate_text for v in sc.vehicles]
    assert plates[0] == first and plates[1] == second
    assert len(set(plates)) == len(plates)
    # without the collision, vehicle 1 keeps its first draw
    assert scenario_from_dict(yaml.safe_load(DRAWS.replace("suv, ", "suv, plate_style: eu, ")), seed=77) \
        .vehicles[1].plate_text == first


# -- shape overrides: the ±50 m bound and the error that names the overrides --------
@pytest.mark.parametrize("shape, field, expected", [
    # beyond the bound on either side: refused as a number, naming the parameter
    ({"length": 50.5}, "vehicles[0].shape.length", "a number in [-50, 50]"),
    ({"length": -50.5}, "vehicles[0].shape.length", "a number in [-50, 50]"),
    # inside the bound: the number is accepted and the shape check decides
    ({"length": -49.5}, "vehicles[0].shape.length",
     "> 0 for a valid sedan shape (overrides: length = -49.5)"),
    # the overrides are listed, each once, in the order given
    ({"width": 1.0, "roof_width": 2.0}, "vehicles[0].shape.roof_width",
     "≤ width = 1 for a valid sedan shape (overrides: width = 1, roof_width = 2)"),
])
def test_shape_override_errors_name_the_bound_and_the_overrides(shape, field, expected):
    doc = base()
    doc["vehicles"][0]["shape"] = shape
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(doc)
    assert (err.value.field_path, err.value.expected) == (field, expected)


@pytest.mark.parametrize("length", [49.5, 50.0])
def test_shape_overrides_up_to_50_m_are_accepted(length):
    doc = base()
    doc["vehicles"][0]["shape"] = {"length": length}
    assert scenario_from_dict(doc).vehicles[0].shape.length == length


def test_two_generated_plates_that_collide_are_drawn_again(monkeypatch):
    # the draws scripted (patched wherever the scenario package holds random_plate_text):
    # vehicle 1's first draw repeats vehicle 0's generated plate, so it takes its next one
    import sys
    script = iter(["AB-1000", "AB-1000", "AB-2000", "AB-3000"])
    for name, mod in list(sys.modules.items()):
        if name.startswith("synth.scenario") and hasattr(mod, "random_plate_text"):
            monkeypatch.setattr(mod, "random_plate_text", lambda rng, style: next(script))
    sc = scenario_from_dict(yaml.safe_load(DRAWS), seed=5)
    assert [v.plate_text for v in sc.vehicles] == ["AB-1000", "AB-2000", "AB-3000"]


def test_parsed_vehicles_keep_their_type_and_resolve_to_a_fixed_shape():
    sc = scenario_from_dict(yaml.safe_load(DRAWS), seed=5)
    assert [v.vehicle_type for v in sc.vehicles] == ["sedan", "suv", "van"]
    # resolved.json holds the drawn shape itself: reading it back draws nothing
    assert [v["random_shape"] for v in sc.resolved["vehicles"]] == [False, False, False]
    assert [v["type"] for v in sc.resolved["vehicles"]] == ["sedan", "suv", "van"]


def test_random_shape_must_be_true_or_false():
    doc = yaml.safe_load(DRAWS)
    doc["vehicles"][1]["random_shape"] = "yes"
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(doc)
    assert (err.value.field_path, err.value.expected) == ("vehicles[1].random_shape", "true or false")
