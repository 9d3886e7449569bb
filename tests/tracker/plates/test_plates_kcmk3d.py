"""The plate matcher inside kcmk3d (tracker/methods/kcmk3d/reid.py) and the `reid` records of tracks.jsonl."""
import json
from types import SimpleNamespace

import numpy as np
import pytest

from synth.vehicle import preset
from tracker.eval import match_frames, read_ground_truth, reid_after_total_occlusion
from tracker.io import InputError, Sequence, TrackFrame, read_tracks, write_tracks
from tracker.methods import create_method
from tracker.methods.kcmk3d.reid import Reidentifier, ReidSettings, _Seen
from tracker.plates.localise import PlateCanvas
from tracker.plates.reid import Signature
from tracker.track import Track


def _track(run, overrides):
    seq = Sequence(run)
    m = create_method("kcmk3d", seq.camera, seq.fps, overrides)
    return [TrackFrame(k, tuple(m.update(f)), m.take_reid_records()) for k, f in seq]


NO_SCENE_RULE = {"occlusion.hidden_cover": "0", "occlusion.cover_drop": "0"}


@pytest.fixture(scope="module")
def hidden_tracks(hidden_run):
    return {name: _track(hidden_run, ov) for name, ov in
            (("matcher", {}), ("no plates", {"reid.plates": "false"}), ("own test", {"reid.matcher": "false"}),
             ("no scene rule", {**NO_SCENE_RULE, "reid.matcher": "false"}))}


def test_a_vehicle_behind_a_wall_keeps_its_id(hidden_run, hidden_tracks):
    """The vehicle drives behind a tall wall (total occlusion, 0.5 s) and out.  The wall is no
    tracked model (eq. 5's N_v is 0): the foreground leaving the model box says it is hidden
    (occlusion.scene_occlusion), the track coasts on its motion — partial, then total — and
    takes the vehicle again where it comes out, with or without the matcher."""
    gt = read_ground_truth(hidden_run)
    hidden = [k for k, g in enumerate(gt.frames) if len(g.ids) and g.occlusion[0] == 2]
    assert hidden, "the wall hides nothing"
    for name in ("matcher", "no plates", "own test"):
        frames = hidden_tracks[name]
        r = reid_after_total_occlusion(gt.frames, frames, match_frames(gt.frames, frames))
        assert r["scored"] == 1 and r["reidentified"] == 1, (name, r["details"])
        assert max(len(f.tracks) for f in frames) == 1, (name, "a second track")
        states = [f.tracks[0].occlusion if f.tracks else None for f in frames]
        assert all(states[k] == "total" for k in hidden), (name, [states[k] for k in hidden])
        x_true = [float(gt.frames[k].vertices_world[0][:, 0].mean()) for k in hidden]
        x_track = [frames[k].tracks[0].pose.x for k in hidden]
        assert np.max(np.abs(np.subtract(x_track, x_true))) < 1.0, (name, x_true, x_track)  # coasting, not stuck


def test_without_the_scene_rule_the_track_stops_at_the_wall(hidden_run, hidden_tracks):
    """With the foreground cue off, the FES refinement fits the visible part and the wall's edge
    as the wall starts to hide the car (still 'normal' to eq. 5): the track stays behind, its
    velocity falls, and the car comes out as a new id (kcmk3d's own test: a birth near a
    *coasting* track; this one is not)."""
    gt = read_ground_truth(hidden_run)
    frames = hidden_tracks["no scene rule"]
    r = reid_after_total_occlusion(gt.frames, frames, match_frames(gt.frames, frames))
    assert (r["scored"], r["reidentified"]) == (1, 0), r["details"]
    assert not any(f.reid for f in frames)


@pytest.mark.parametrize("inside_px, same_id", [(0, False), (3, True)])
def test_the_static_edges_with_the_foregrounds_rim_release_the_wall(hidden_run, inside_px, same_id):
    """The same without the scene rule, with ``refine.static_edges``: the wall's outline is in the
    background model and neutral to the refinement where the frame shows it — but the car's own side
    of the outline is foreground, and it holds the track (``static_inside_px`` 0, the default: a new
    id); with the foreground's rim 3 px wide static too, the track is not held at the wall, coasts
    through it and takes the car again where it comes out (kcmk3d's own test: same id)."""
    gt = read_ground_truth(hidden_run)
    frames = _track(hidden_run, {**NO_SCENE_RULE, "reid.matcher": "false", "refine.static_edges": "true",
                                 "refine.static_inside_px": str(inside_px)})
    r = reid_after_total_occlusion(gt.frames, frames, match_frames(gt.frames, frames))
    assert (r["scored"], r["reidentified"]) == (1, int(same_id)), r["details"]
    if same_id:
        assert max(len(f.tracks) for f in frames) == 1, "a second track"


def _vehicle(vid, x):
    return SimpleNamespace(id=vid, lost=0, state=0, unsupported=0, shape=preset("sedan").as_array(),
                           pose=np.array([x, -2.0, 0.0]), kf=SimpleNamespace(x=np.array([[x], [-2.0], [0], [10.0], [0], [0]])))


def test_a_deferred_candidate_is_not_output_until_decided(hidden_run):
    """A stored vehicle with a readable plate, a candidate whose plate is still unreadable: the
    matcher defers, the candidate is tentative (hidden) until it has waited max_defer_s, then decided."""
    seq = Sequence(hidden_run)
    reid = Reidentifier(seq.camera, seq.fps, ReidSettings())
    plate = np.random.default_rng(0).random(PlateCanvas().shape)
    reid.matcher.lost(Signature(1, 0, 0.0, preset("sedan").as_array(), np.array([-30.0, -2.0]), np.array([10.0, 0.0]),
                                None, plate, 120.0, 3.0))
    frame = np.zeros((seq.camera.height, seq.camera.width, 3), np.uint8)
    v = _vehicle(2, -20.0)
    outcomes = []
    for k in range(1, 40):
        v.pose = np.array([-30.0 + k, -2.0, 0.0])
        vehicles = reid.step([v], k, frame)
        outcomes += [r["outcome"] for r in reid.take_records()]
        if outcomes[-1] == "defer":
            assert reid.hides(v)
        else:
            break
    assert outcomes[0] == "defer" and outcomes[-1] in ("accept", "reject"), outcomes
    assert not reid.hides(v) and vehicles == [v]
    assert (len(outcomes) - 1) / seq.fps >= ReidSettings().matching.max_defer_s - 1 / seq.fps


def test_reid_records_round_trip(tmp_path):
    rec = {"outcome": "accept", "id": 7, "candidate": 12, "frame": 1, "lost_frame": 0,
           "evidence": {"7": {"s_shape": 1.0, "s_ssd": None}}}
    tr = Track(id=7, bbox=(1.0, 2.0, 30.0, 40.0))
    write_tracks(tmp_path, [TrackFrame(0, (tr,)), TrackFrame(1, (tr,), (rec,))], {"method": "x"})
    lines = [json.loads(s) for s in (tmp_path / "tracks.jsonl").read_text().splitlines()]
    assert "reid" not in lines[0] and lines[1]["reid"] == [rec]
    frames = read_tracks(tmp_path)
    assert frames[0].reid == () and frames[1].reid == (rec,)
    lines[1]["reid"] = {"not": "a list"}
    (tmp_path / "tracks.jsonl").write_text("\n".join(json.dumps(o) for o in lines) + "\n")
    with pytest.raises(InputError, match=r"tracks.jsonl:2: 'reid': expected a list"):
        read_tracks(tmp_path)


def test_the_plate_switch_is_a_parameter():
    from tracker.methods import get_method
    from tracker.methods.base import ParamError, parse_params
    P = get_method("kcmk3d").Params
    assert parse_params(P, {"reid.plates": "false"}).reid.plates is False
    assert parse_params(P, {"reid.matching.tau_ssd": "0.8"}).reid.matching.tau_ssd == 0.8
    with pytest.raises(ParamError, match="plate_memory_s"):
        parse_params(P, {"reid.plate_memory_s": "0"}, "kcmk3d")


@pytest.mark.parametrize("plate_px, plates, decides", [(80.0, True, True), (50.0, True, False), (80.0, False, False)])
def test_a_lost_track_whose_plate_could_decide_is_not_revived_on_motion(plate_px, plates, decides):
    """kcmk3d's own revive (a birth near a coasting track's prediction, a similar shape) gives way to
    the plate matcher where the lost track's plate alone would weigh ≥ w_decide (65 px, sharp): a
    look-alike near the prediction is the matcher's candidate, which waits for its plate."""
    from synth.camera import Camera
    cam = Camera.look_at((0.0, -20.0, 6.0), (0.0, 0.0, 0.0), 640, 480, hfov_deg=40.0)
    m = create_method("kcmk3d", cam, 10.0, {"reid.plates": str(plates).lower()})
    v = _vehicle(1, 3.0)
    v.lost = 1  # coasting
    m.vehicles = [v]
    m._frame = 12
    seen = m.reid._seen.setdefault(1, _Seen())
    seen.frame, seen.pose, seen.velocity_mps = 10, v.pose.copy(), np.array([10.0, 0.0])
    seen.plate, seen.plate_px, seen.sharpness, seen.plate_frame = np.zeros(PlateCanvas().shape), plate_px, 3.0, 10
    assert m.reid.plate_decides(v, m._frame) is decides
    revived = m._reidentify(np.array([3.5, -2.0, 0.0]), preset("sedan").as_array())
    assert (revived is None) is decides, revived


@pytest.mark.parametrize("gain", [1.0, 1.05])
def test_a_plate_barely_longer_does_not_replace_the_stored_one(gain):
    """The plate memory keeps a view until one ``reid.plate_gain`` times longer comes (or it is stale): a
    vehicle creeping towards the camera before something hides it keeps an early view, not the last one
    before the loss (with gain 1, every view a hair longer replaced it)."""
    from synth.camera import Camera
    from synth.vehicle import Pose, VehicleShape
    from tracker.plates.localise import plate_view
    cam = Camera.look_at((30.0, -2.0, 2.0), (0.0, -2.0, 0.5), 640, 480, hfov_deg=12.0)
    reid = Reidentifier(cam, 30.0, ReidSettings(plate_gain=gain))
    frame = np.full((480, 640, 3), 90, np.uint8)
    shape = preset("sedan").as_array()
    stored, lengths = [], []
    for k, x in enumerate(np.linspace(0.0, 2.5, 11)):  # 2.5 m closer, the plate ~60 px and 9 % longer
        v = _vehicle(1, x)
        reid._remember(v, k, frame, frame[..., 0].copy())
        lengths.append(plate_view(cam, VehicleShape.from_array(shape), Pose(x, -2.0, 0.0)).length_px)
        stored.append(reid._seen[1].plate_frame)
    assert np.all(np.diff(lengths) > 0) and 1.05 < lengths[-1] / lengths[0] < 1.1 and lengths[0] > 40, lengths
    expected = [0] * 11
    for k in range(1, 11):  # the rule itself, from the lengths
        expected[k] = k if lengths[k] >= gain * lengths[expected[k - 1]] else expected[k - 1]
    assert stored == expected
    assert stored[-1] == 10 if gain == 1.0 else 0 < stored[-1] < 10, (stored, lengths)


@pytest.mark.parametrize("window_s", [0.0, 2.0])
def test_a_lost_tracks_motion_is_the_line_through_its_clear_views(window_s):
    """A track drives straight at 10 m/s for 2 s, then, as an occluder starts to hide it, its last
    clear views slide 0.9 m sideways in 0.5 s (its filter's lateral velocity 2.75 m/s; measured on
    total_occlusion, docs/kcmk3d-tracking.md): with ``reid.motion_window_s`` the lost signature's
    velocity is the line fitted to the last 2 s of clear views (sideways 0.29 m/s, its position 0.5 m
    back towards the lane), with 0 the filter's state at the last view."""
    from synth.camera import Camera
    cam = Camera.look_at((0.0, -20.0, 6.0), (0.0, 0.0, 0.0), 640, 480, hfov_deg=40.0)
    fps = 30.0
    reid = Reidentifier(cam, fps, ReidSettings(plates=False, motion_window_s=window_s))
    frame = np.full((480, 640, 3), 90, np.uint8)
    for k in range(75):
        y = -2.0 + (0.9 * (k - 59) / 15 if k > 59 else 0.0)  # the slide over the last 15 frames
        v = _vehicle(1, -10.0 + 10.0 * k / fps)
        v.pose[1] = y
        v.kf.x[4, 0] = 2.75 if k > 59 else 0.0
        reid._remember(v, k, frame, None)
    s = reid._signature(v, 80, 80 / fps, lost=True)
    if window_s == 0:
        assert np.allclose(s.velocity_mps, [10.0, 2.75]) and s.position_xy_m[1] == pytest.approx(-1.1)
    else:
        assert abs(s.velocity_mps[0] - 10.0) < 0.5 and 0 < s.velocity_mps[1] < 0.5, s.velocity_mps
        assert -1.8 < s.position_xy_m[1] < -1.4, s.position_xy_m
        assert abs(s.position_xy_m[0] - (-10.0 + 10.0 * 74 / fps)) < 0.2, s.position_xy_m
