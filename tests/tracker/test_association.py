"""Gating, Hungarian assignment, boxes and the life-cycle, on hand-made cases."""
import numpy as np
import pytest

from tracker.association import IdCounter, LifeCycle, LifeCycleParams, assign, box_iou, box_overlap_fraction


@pytest.mark.parametrize("cost, gate, matches, un_r, un_c", [
    # the diagonal is cheapest
    ([[1, 5], [5, 1]], 10, [(0, 0), (1, 1)], [], []),
    # greedy would take (0, 0) = 1 and leave (1, 1) = 9: Hungarian takes 2 + 2
    ([[1, 2], [2, 9]], 10, [(0, 1), (1, 0)], [], []),
    # a pair beyond the gate is never matched, even when it is the only one
    ([[1, 50], [50, 20]], 10, [(0, 0)], [1], [1]),
    # more detections than tracks
    ([[3, 1, 2]], 10, [(0, 1)], [], [0, 2]),
    # an infinite cost is forbidden
    ([[np.inf], [4]], 10, [(1, 0)], [0], []),
])
def test_assign(cost, gate, matches, un_r, un_c):
    m, r, c = assign(np.array(cost, dtype=float), gate)
    assert (m, r, c) == (matches, un_r, un_c)


def test_assign_empty():
    assert assign(np.zeros((0, 3)), 1.0) == ([], [], [0, 1, 2])


def test_gate_is_not_bypassed_by_a_cheaper_global_solution():
    # rows 0 and 1 both want column 0; row 1 has no other allowed column
    m, r, c = assign(np.array([[1.0, 2.0], [1.5, 99.0]]), 5.0)
    assert m == [(0, 1), (1, 0)]


def test_box_iou_and_overlap():
    a = np.array([[0, 0, 10, 10]])
    b = np.array([[5, 0, 15, 10], [20, 20, 30, 30], [0, 0, 10, 10]])
    # 50 / 150, disjoint, identical
    np.testing.assert_allclose(box_iou(a, b), [[1 / 3, 0.0, 1.0]])
    np.testing.assert_allclose(box_overlap_fraction(a, b), [[0.5, 0.0, 1.0]])


def test_life_cycle_confirm_coast_delete():
    ids = IdCounter()
    life = LifeCycle(LifeCycleParams(n_init=3, max_age=2))
    life.hit(ids)
    assert not life.confirmed
    life.hit(ids)
    assert life.confirmed and life.id == 1
    life.miss(), life.miss()
    assert not life.dead  # coasting
    life.hit(ids)
    assert life.misses == 0 and life.id == 1
    for _ in range(3):
        life.miss()
    assert life.dead


def test_tentative_track_dies_on_first_miss_and_uses_no_id():
    ids = IdCounter()
    life = LifeCycle(LifeCycleParams(n_init=3))
    life.miss()
    assert life.dead and not life.confirmed
    assert ids.next() == 1


def test_ids_belong_to_the_instance():
    a, b = IdCounter(), IdCounter()
    assert [a.next(), a.next()] == [1, 2]
    assert b.next() == 1
