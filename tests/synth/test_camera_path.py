"""Camera paths (synth.camera_path): keyframes, a straight pass, the seeded jitter.  No OpenGL."""
from __future__ import annotations

import math

import numpy as np
import pytest

from synth.camera import look_at_rotation
from synth.camera_path import (CameraJitter, CameraKeyframe, CameraPath, CameraPathError, look_at_rotations,
                               rotations_from_vectors)

START = np.array([-10.0, -20.0, 80.0])
TARGET = np.array([0.0, 0.0, 0.0])
UP = np.array([0.0, 0.0, 1.0])
KEYS = (CameraKeyframe(4.0, [5.0, -15.0, 70.0], [8.0, 2.0, 0.0]), CameraKeyframe(10.0, [20.0, -5.0, 75.0],
                                                                                 [20.0, 10.0, 0.0]))


def _centres(R, t):
    """C = −Rᵀ t."""
    return -np.einsum("fji,fj->fi", R, t)


def _assert_rotations(R):
    assert np.allclose(R @ np.swapaxes(R, -1, -2), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(R), 1.0, atol=1e-12)


def test_look_at_rotations_are_the_cameras_one_by_one():
    P = np.array([START, [3.0, 4.0, 50.0], [-7.0, 1.0, 120.0]])
    L = np.array([TARGET, [0.0, 9.0, 0.0], [2.0, -3.0, 1.0]])
    R = look_at_rotations(P, L, UP)
    for i in range(3):
        assert R[i] == pytest.approx(look_at_rotation(P[i], L[i], UP), abs=1e-15)


def test_rotation_vectors():
    assert rotations_from_vectors(np.zeros((1, 3)))[0] == pytest.approx(np.eye(3))
    # a quarter turn about z takes x to y
    R = rotations_from_vectors(np.array([[0.0, 0.0, math.pi / 2]]))[0]
    assert R @ [1.0, 0.0, 0.0] == pytest.approx([0.0, 1.0, 0.0], abs=1e-15)
    w = np.random.default_rng(0).normal(size=(50, 3))
    R = rotations_from_vectors(w)
    _assert_rotations(R)
    # the axis is kept: R ω = ω
    assert np.einsum("fij,fj->fi", R, w) == pytest.approx(w, abs=1e-12)


def test_keyframes_pass_through_every_pose_and_hold_after_the_last():
    path = CameraPath(START, TARGET, UP, KEYS)
    R, t = path.poses_at(np.array([0.0, 4.0, 10.0, 12.0, 40.0]))
    _assert_rotations(R)
    C = _centres(R, t)
    assert C[0] == pytest.approx(START, abs=1e-12)
    assert C[1] == pytest.approx(KEYS[0].position, abs=1e-12)
    assert C[2] == pytest.approx(KEYS[1].position, abs=1e-12)
    assert C[3] == pytest.approx(KEYS[1].position, abs=1e-12) and C[4] == pytest.approx(KEYS[1].position, abs=1e-12)
    assert R[1] == pytest.approx(look_at_rotation(KEYS[0].position, KEYS[0].look_at, UP), abs=1e-12)
    assert path.moves


def test_keyframes_are_smooth_and_ease_in_and_out():
    path = CameraPath(START, TARGET, UP, KEYS)
    h = 1e-5
    C, _ = path.centres_and_targets(np.array([0.0, h, 4.0 - h, 4.0, 4.0 + h, 10.0 - h, 10.0]))
    # zero velocity at the first and the last keyframe (one-sided differences)
    assert np.linalg.norm(C[1] - C[0]) / h < 1e-3
    assert np.linalg.norm(C[6] - C[5]) / h < 1e-3
    # C¹ at the inner keyframe: the velocity before and after agree, and is the Catmull-Rom tangent
    v_before, v_after = (C[3] - C[2]) / h, (C[4] - C[3]) / h
    assert v_before == pytest.approx(v_after, abs=1e-3)
    assert v_after == pytest.approx((KEYS[1].position - START) / 10.0, abs=1e-3)
    # two keyframes: the midpoint in time is the midpoint in space
    two = CameraPath(START, TARGET, UP, KEYS[:1])
    mid, _ = two.centres_and_targets(np.array([2.0]))
    assert mid[0] == pytest.approx((START + KEYS[0].position) / 2, abs=1e-12)


def test_a_straight_pass_moves_at_its_speed_along_its_heading_and_keeps_the_view():
    path = CameraPath(START, TARGET, UP, pass_speed_mps=6.0, pass_heading_deg=30.0)
    times = np.linspace(0.0, 5.0, 11)
    R, t = path.poses_at(times)
    C = _centres(R, t)
    step = np.diff(C, axis=0)
    assert np.linalg.norm(step, axis=1) == pytest.approx(6.0 * 0.5)
    assert step[:, :2] / np.linalg.norm(step[:, :2], axis=1, keepdims=True) == pytest.approx(
        np.tile([math.cos(math.radians(30.0)), math.sin(math.radians(30.0))], (10, 1)))
    assert C[:, 2] == pytest.approx(START[2])  # at its height
    assert R == pytest.approx(np.repeat(R[:1], len(times), axis=0), abs=1e-12)  # translation only


def test_jitter_is_bounded_smooth_and_seeded():
    j = CameraJitter(position_m=0.5, rotation_deg=0.3, frequency_hz=0.8, seed=7)
    times = np.arange(0, 600) / 30.0
    dC, dtheta = j.offsets(times)
    assert np.abs(dC).max() <= 0.5 + 1e-12 and np.abs(dC).max() > 0.25
    assert np.abs(dtheta).max() <= math.radians(0.3) + 1e-15
    # |da/dt| ≤ 2π f_max A (f_max = 1.5 f): the change per frame is bounded
    assert np.abs(np.diff(dC, axis=0)).max() <= 2 * math.pi * 1.2 * 0.5 / 30.0
    again = CameraJitter(position_m=0.5, rotation_deg=0.3, frequency_hz=0.8, seed=7).offsets(times)
    assert np.array_equal(again[0], dC) and np.array_equal(again[1], dtheta)
    other = CameraJitter(position_m=0.5, rotation_deg=0.3, frequency_hz=0.8, seed=8).offsets(times)
    assert not np.allclose(other[0], dC)


def test_a_hovering_camera_shakes_about_its_pose():
    j = CameraJitter(position_m=0.3, rotation_deg=0.2, seed=3)
    path = CameraPath(START, TARGET, UP, jitter=j)
    assert path.moves
    times = np.arange(0, 300) / 15.0
    R, t = path.poses_at(times)
    _assert_rotations(R)
    C = _centres(R, t)
    dC, dtheta = j.offsets(times)
    assert C == pytest.approx(START + dC, abs=1e-9)
    # R = exp([δθ]×) R₀: the angle between R and R₀ is |δθ|
    R0 = look_at_rotation(START, TARGET, UP)
    cos_angle = (np.trace(R @ R0.T, axis1=1, axis2=2) - 1.0) / 2.0
    assert np.arccos(np.clip(cos_angle, -1, 1)) == pytest.approx(np.linalg.norm(dtheta, axis=1), abs=1e-7)
    assert not CameraPath(START, TARGET, UP, jitter=CameraJitter(0.0, 0.0)).moves
    assert not CameraPath(START, TARGET, UP).moves


@pytest.mark.parametrize("make, message", [
    (lambda: CameraPath(START, TARGET, UP, (CameraKeyframe(4.0, START, TARGET), CameraKeyframe(3.0, START, TARGET))),
     "strictly increasing"),
    (lambda: CameraPath(START, TARGET, UP, (CameraKeyframe(0.0, START, TARGET),)), "strictly increasing"),
    (lambda: CameraPath(START, TARGET, UP, KEYS, pass_speed_mps=3.0), "not both"),
    (lambda: CameraPath(START, TARGET, UP, pass_speed_mps=-1.0), "speed_mps"),
    (lambda: CameraPath(START, START, UP), "coincide"),
    (lambda: CameraPath([0.0, 0.0, 50.0], [0.0, 0.0, 0.0], UP), "parallel"),
    (lambda: CameraPath(START, TARGET, UP, (CameraKeyframe(2.0, [0.0, 0.0, 50.0], [0.0, 0.0, 0.0]),)), "parallel"),
    (lambda: CameraKeyframe(1.0, [0.0, np.nan, 1.0], TARGET), "finite"),
    (lambda: CameraJitter(position_m=-1.0), "position_m"),
    (lambda: CameraJitter(frequency_hz=0.0), "frequency_hz"),
])
def test_bad_paths_are_refused_with_what_is_wrong(make, message):
    with pytest.raises(CameraPathError, match=message):
        make()


def test_a_view_that_turns_along_up_between_keyframes_is_refused_where_evaluated():
    # from looking north-down to looking south-down through a frame looking straight down
    path = CameraPath([0.0, -10.0, 50.0], [0.0, 0.0, 0.0], UP, (CameraKeyframe(2.0, [0.0, 10.0, 50.0],
                                                                                [0.0, 0.0, 0.0]),))
    with pytest.raises(CameraPathError, match="parallel"):
        path.poses_at(np.array([1.0]))


def test_as_dict_and_equality():
    a = CameraPath(START, TARGET, UP, KEYS, jitter=CameraJitter(0.1, 0.2, 0.5, 9))
    b = CameraPath(START.copy(), TARGET.copy(), UP.copy(), KEYS, jitter=CameraJitter(0.1, 0.2, 0.5, 9))
    assert a == b
    assert a.as_dict() == {"keyframes": [k.as_dict() for k in KEYS],
                           "jitter": {"position_m": 0.1, "rotation_deg": 0.2, "frequency_hz": 0.5, "seed": 9}}
    assert CameraPath(START, TARGET, UP, pass_speed_mps=4.0).as_dict() == {"pass": {"speed_mps": 4.0,
                                                                                     "heading_deg": 0.0}}
    assert a != CameraPath(START, TARGET, UP, KEYS)
