"""The track table of the 2-D methods: rows in lock-step, the life-cycle moves, the hold
policy and the boxes drawn from ground states, on hand-made cases."""
import numpy as np
import pytest

from tracker.association import LifeCycleParams
from tracker.ground import GroundPlane
from tracker.kalman import MotionParams
from tracker.tracktable import BoxTrackTable, GroundTrackTable, HoldPolicy, TrackTable
from _synthetic_run import make_camera

LIFE = LifeCycleParams(n_init=2, max_age=3)


def box_table(n: int = 3, hold: HoldPolicy = HoldPolicy(0.5, 2)) -> BoxTrackTable:
    """``n`` tracks born on frame 4, track i at box [10 i, 0, 10 i + 8, 6]."""
    t = BoxTrackTable(LIFE, hold)
    t.add(4, np.array([[10.0 * i, 0.0, 10.0 * i + 8, 6.0] for i in range(n)]))
    return t


def ground_table() -> GroundTrackTable:
    cam = make_camera(320, 240)
    return GroundTrackTable(LIFE, HoldPolicy(1.0, 2), 0.1, MotionParams(), GroundPlane(cam),
                            np.array([cam.K[0, 0], cam.K[1, 1]]))


def confirm(t: TrackTable, rows) -> None:
    for _ in range(LIFE.n_init - 1):
        t.hit(rows)


def test_add_appends_rows_with_fresh_keys_and_their_birth():
    t = box_table(2)
    rows = t.add(7, np.array([[0.0, 0.0, 4.0, 2.0]]))
    assert rows.tolist() == [2] and len(t) == 3
    assert t.key.tolist() == [1, 2, 3]  # stable names, never reused
    assert t.birth_frame.tolist() == [4, 4, 7]
    np.testing.assert_array_equal(t.birth_px[2], [2.0, 1.0])  # a box track is born at its centre
    np.testing.assert_array_equal(t.vel_px, np.zeros((3, 2)))
    assert not t.confirmed.any() and t.age.tolist() == [1, 1, 1]


def test_add_names_the_columns_it_expects():
    t = TrackTable(LIFE, HoldPolicy(1.0, 1))
    with pytest.raises(TypeError, match="birth_frame.*birth_px"):
        t.add(0, np.zeros((1, 2)), size_m=np.zeros((1, 2)))


def test_keep_removes_rows_from_every_column_and_the_life_cycles_together():
    t = box_table(4)
    t.hit([2])
    t.keep(np.array([True, False, True, False]))
    assert t.key.tolist() == [1, 3]
    np.testing.assert_array_equal(t.box[:, 0], [0.0, 20.0])
    assert [lc.hits for lc in t.life] == [1, 2]
    # keys stay names: rows_of finds them after the renumbering
    assert t.rows_of(np.array([3, 1, 3])).tolist() == [1, 0, 1]
    # a new track never takes a dead one's key
    t.add(5, np.zeros((1, 4)) + [0, 0, 1, 1])
    assert t.key.tolist() == [1, 3, 5]


def test_keep_of_a_ground_table_keeps_the_filters_in_step():
    t = ground_table()
    xy = np.array([[0.0, 0.0], [3.0, 1.0], [-4.0, 2.0]])
    t.add(0, np.zeros((3, 2)), xy, np.tile(0.01 * np.eye(2), (3, 1, 1)), np.ones((3, 2)))
    t.keep(np.array([True, False, True]))
    np.testing.assert_array_equal(t.x[:, :2], xy[[0, 2]])
    np.testing.assert_array_equal(t.birth_xy_m, xy[[0, 2]])
    assert t.P.shape == (2, 4, 4) and t.size_m.shape == (2, 2) and len(t.life) == 2


def test_ids_are_handed_out_at_confirmation_in_row_order():
    t = box_table(3)
    t.hit([0, 2])  # n_init = 2: rows 0 and 2 are confirmed now, 0 first
    assert [lc.id for lc in t.life] == [1, 0, 2]
    t.hit([1], may_confirm=[False])  # not yet moved: held back although it has its hits
    assert t.life[1].id == 0
    t.hit([1])
    assert t.life[1].id == 3
    t2 = box_table(1)  # ids come from the table, not from a class
    t2.hit([0])
    assert t2.life[0].id == 1


@pytest.mark.parametrize("confirmed, missed_before, speed, held", [
    (True, False, 0.1, True),    # a stopped vehicle that just lost its blob: held
    (True, False, 0.9, False),   # moving: it misses
    (False, False, 0.1, False),  # tentative: never held
    (True, True, 0.1, False),    # it had already missed: the hold starts only from a hit
])
def test_coast_holds_only_stopped_confirmed_tracks_just_hit(confirmed, missed_before, speed, held):
    t = box_table(1)
    t.vel_px[0] = [0.3, 0.0]
    if confirmed:
        confirm(t, [0])
    if missed_before:
        t.coast([0], [9.0])
    misses = t.life[0].misses
    out = t.coast([0], [speed])
    assert out.tolist() == [held]
    assert t.life[0].misses == (misses if held else misses + 1)
    # a held track is stopped in place
    np.testing.assert_array_equal(t.vel_px[0], [0.0, 0.0] if held else [0.3, 0.0])


def test_a_hold_lasts_at_most_max_frames_then_the_track_misses():
    t = box_table(1, HoldPolicy(0.5, 2))
    confirm(t, [0])
    assert [bool(t.coast([0], [0.0])[0]) for _ in range(4)] == [True, True, False, False]
    assert t.life[0].misses == 2 and t.life[0].held == 2
    t.hit([0])  # seen again: a new hold may follow
    assert t.life[0].held == 0 and t.coast([0], [0.0]).tolist() == [True]


def test_hold_policy_from_seconds_rounds_to_frames():
    assert HoldPolicy.from_seconds(1.0, 0.5, 25.0) == HoldPolicy(1.0, 12)  # round(12.5) → 12 (to even)
    assert HoldPolicy.from_seconds(0.3, 20.0, 30.0).max_frames == 600
    assert HoldPolicy.from_seconds(1.0, 0.0, 30.0).max_frames == 0


def test_bury_deletes_the_dead_and_the_missed_that_are_gone():
    t = box_table(4)
    confirm(t, [0, 1, 2])
    t.coast([1, 2], [9.0, 9.0])  # rows 1, 2 miss once; row 3 (tentative) is hit
    t.hit([0, 3])
    t.bury(np.array([True, True, False, False]))
    # row 0: gone but hit → kept; row 1: missed and gone → deleted; row 2: missed, in view → kept
    assert t.key.tolist() == [1, 3, 4]
    for _ in range(LIFE.max_age):
        t.coast([1], [9.0])
    t.bury(np.zeros(3, dtype=bool))
    assert t.key.tolist() == [1, 4]  # more than max_age misses: dead


def test_reported_tracks_are_confirmed_and_coasting_at_most_output_coast():
    t = box_table(3)
    confirm(t, [0, 1])
    t.coast([1], [9.0])
    t.coast([1], [9.0])
    assert t.reported(2).tolist() == [True, True, False]
    assert t.reported(1).tolist() == [True, False, False]


def test_box_table_predicts_by_one_frame_of_motion():
    t = box_table(2)
    t.vel_px[:] = [[1.5, -2.0], [0.0, 0.0]]
    # b⁻ = b + (vx, vy, vx, vy)
    np.testing.assert_array_equal(t.predicted_boxes(), [[1.5, -2.0, 9.5, 4.0], [10.0, 0.0, 18.0, 6.0]])
    np.testing.assert_allclose(t.speed(), [2.5, 0.0])


def test_ground_table_draws_boxes_from_the_state():
    t = ground_table()
    cam = t.ground.camera
    xy = np.array([[0.0, 0.0], [0.0, 20.0]])  # a near and a far vehicle on the road's middle
    t.add(0, np.zeros((2, 2)), xy, np.tile(0.01 * np.eye(2), (2, 1, 1)), np.full((2, 2), 50.0))
    box, foot, z = t.boxes()
    # the foot is the bottom centre of the box, and it projects from (x, y, 0)
    uv, _ = cam.project(np.column_stack([xy, np.zeros(2)]))
    np.testing.assert_allclose(foot, uv, atol=1e-9)
    np.testing.assert_allclose((box[:, 0] + box[:, 2] - 1) / 2, uv[:, 0], atol=1e-9)
    np.testing.assert_allclose(box[:, 3] - 1, uv[:, 1], atol=1e-9)
    # size_px = s · f / z: the far vehicle's box is smaller by the ratio of the depths
    w = box[:, 2] - box[:, 0]
    np.testing.assert_allclose(w * z, 50.0 * cam.K[0, 0])
    assert z[1] > z[0] and w[1] < w[0]


def test_ground_table_stops_a_held_track_and_predicts_the_others():
    t = ground_table()
    t.add(0, np.zeros((2, 2)), np.zeros((2, 2)), np.tile(0.01 * np.eye(2), (2, 1, 1)), np.ones((2, 2)))
    t.x[:, 2:] = [[0.5, 0.0], [8.0, 0.0]]
    confirm(t, [0, 1])
    held = t.coast([0, 1], t.speed())
    assert held.tolist() == [True, False]
    t.predict()  # x = x + dt v: the held track stays put, the other moves 0.8 m
    np.testing.assert_allclose(t.x[:, 0], [0.0, 0.8])
