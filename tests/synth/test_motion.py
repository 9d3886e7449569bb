"""Trajectories: analytic straight motion, yaw from the tangent, speed profile bounds."""
from __future__ import annotations

import math

import numpy as np
import pytest

from synth.motion import MotionError, PathMotion


def test_straight_path_is_analytic_at_constant_speed():
    # x(t) = x₀ + v (t − t₀) along the segment, y and yaw constant
    m = PathMotion([[-10.0, 2.0], [90.0, 2.0]], speed_mps=12.5, start_s=1.0)
    t = np.linspace(1.0, 1.0 + 100.0 / 12.5, 57)
    state, present = m.states_at(t)
    assert present.all()
    np.testing.assert_allclose(state[:, 0], -10.0 + 12.5 * (t - 1.0), atol=1e-9)
    np.testing.assert_allclose(state[:, 1], 2.0, atol=1e-12)
    np.testing.assert_allclose(state[:, 2], 0.0, atol=1e-12)
    np.testing.assert_allclose(state[:, 3], 12.5, atol=1e-9)
    assert m.length_m == pytest.approx(100.0)
    assert m.end_s == pytest.approx(1.0 + 8.0)


@pytest.mark.parametrize("heading_deg", [0.0, 37.0, 90.0, 180.0, -135.0])
def test_yaw_is_the_heading_of_a_straight_path(heading_deg):
    h = math.radians(heading_deg)
    d = np.array([math.cos(h), math.sin(h)])
    m = PathMotion([[1.0, 1.0], (1.0, 1.0) + 40 * d], speed_mps=8.0)
    for t in (0.0, 2.0, 4.9):
        x, y, yaw, _ = m.state_at(t)
        # wrapped difference of the angles
        assert abs(math.remainder(yaw - h, 2 * math.pi)) < 1e-9
        np.testing.assert_allclose([x, y], (1.0, 1.0) + 8.0 * t * d, atol=1e-9)


def test_collinear_uneven_waypoints_stay_straight_and_monotone():
    # a centripetal spline through collinear points neither leaves the line nor turns back
    m = PathMotion([[0.0, 0.0], [1.0, 0.0], [10.0, 0.0], [10.5, 0.0], [40.0, 0.0]], speed_mps=10.0)
    x, y, yaw = m.path_at(np.linspace(0.0, m.length_m, 2000))
    assert np.all(np.diff(x) > 0)
    np.testing.assert_allclose(y, 0.0, atol=1e-12)
    np.testing.assert_allclose(yaw, 0.0, atol=1e-12)
    assert m.length_m == pytest.approx(40.0, abs=1e-9)


def test_path_passes_through_every_waypoint():
    P = np.array([[0.0, 0.0], [20.0, 0.0], [30.0, 8.0], [30.0, 30.0], [10.0, 45.0]])
    m = PathMotion(P, speed_mps=10.0)
    x, y, _ = m.path_at(m.waypoint_s)
    np.testing.assert_allclose(np.stack([x, y], axis=1), P, atol=1e-9)


def test_yaw_is_continuous_through_a_turn():
    # a right-angle turn: yaw goes from 0 to +π/2 without jumps
    m = PathMotion([[-30.0, 0.0], [-5.0, 0.0], [0.0, 5.0], [0.0, 30.0]], speed_mps=6.0)
    t = np.linspace(0.0, m.end_s, 4000)
    state, present = m.states_at(t)
    assert present.all()
    dyaw = np.diff(np.unwrap(state[:, 2]))
    assert np.max(np.abs(dyaw)) < 0.01  # about 2.4 ms apart: no step
    assert state[0, 2] == pytest.approx(0.0, abs=1e-9)
    assert state[-1, 2] == pytest.approx(math.pi / 2, abs=1e-9)
    # yaw = atan2 of the path's direction of motion (finite differences)
    step = np.diff(state[:, :2], axis=0)
    moving = np.linalg.norm(step, axis=1) > 1e-6
    heading = np.arctan2(step[moving, 1], step[moving, 0])
    mid = 0.5 * (state[:-1, 2] + state[1:, 2])[moving]
    assert np.max(np.abs(np.remainder(heading - mid + np.pi, 2 * np.pi) - np.pi)) < 0.02


def test_acceleration_bound_and_speed_changes():
    # slow to 4 m/s from waypoint 2 on, then back to cruise from waypoint 3; |dv/dt| ≤ a
    m = PathMotion([[0.0, 0.0], [50.0, 0.0], [80.0, 0.0], [140.0, 0.0]], speed_mps=15.0, accel_mps2=1.5,
                   waypoint_speeds_mps=[None, 4.0, 15.0, None])
    t = np.linspace(0.0, m.end_s, 20001)
    state, _ = m.states_at(t)
    acc = np.diff(state[:, 3]) / np.diff(t)
    assert np.max(np.abs(acc)) <= 1.5 + 1e-6
    # the lower speed is reached by its waypoint and held to the next
    s = m.profile_s
    v = m.profile_speed_mps
    on = (s >= 50.0) & (s <= 80.0)
    assert np.max(v[on]) == pytest.approx(4.0, abs=1e-9)
    # braking to 4 m/s over the first 50 m caps the entry speed: v₀ = √(4² + 2·1.5·50)
    assert v[0] == pytest.approx(math.sqrt(16.0 + 2 * 1.5 * 50.0))
    # from 4 m/s at waypoint 2, 60 m of acceleration: v_end = √(4² + 2·1.5·60) = 14
    assert v[-1] == pytest.approx(14.0)


def test_stop_dwell_time():
    # decelerate to 0 at the stop, wait stop_s there, go on
    a, v0, stop = 2.0, 10.0, 3.0
    m = PathMotion([[0.0, 0.0], [60.0, 0.0], [100.0, 0.0]], speed_mps=v0, accel_mps2=a, stop_s=[0.0, stop, 0.0])
    # braking distance v²/2a = 25 m: cruise 35 m, brake v/a = 5 s
    t_arrive = 35.0 / v0 + v0 / a
    for t in np.linspace(t_arrive + 1e-6, t_arrive + stop - 1e-6, 7):
        x, y, _, v = m.state_at(t)
        assert x == pytest.approx(60.0, abs=1e-6) and v == pytest.approx(0.0, abs=1e-5)
    x, _, _, v = m.state_at(t_arrive - 1.0)
    assert v == pytest.approx(a * 1.0, abs=1e-3) and x < 60.0
    x, _, _, v = m.state_at(t_arrive + stop + 1.0)
    assert v == pytest.approx(a * 1.0, abs=1e-3) and x == pytest.approx(60.0 + 0.5 * a, abs=1e-3)
    # 40 m from rest: v = √(2·a·40) ≤ v0? √160 ≈ 12.6 > 10, so it accelerates 5 s to v0 then cruises
    assert m.end_s == pytest.approx(t_arrive + stop + v0 / a + (40.0 - 25.0) / v0, abs=1e-6)


def test_absent_before_start_and_after_end():
    m = PathMotion([[0.0, 0.0], [30.0, 0.0]], speed_mps=10.0, start_s=2.0)
    assert m.state_at(1.999) is None
    assert m.state_at(2.0) is not None
    assert m.state_at(5.0) is not None  # exactly at the end: still there
    assert m.state_at(5.001) is None
    state, present = m.states_at([0.0, 3.0, 10.0])
    assert present.tolist() == [False, True, False]
    assert np.isnan(state[0]).all() and np.isnan(state[2]).all()


@pytest.mark.parametrize("kwargs, words", [
    # one waypoint only
    ({"waypoints_xy": [[0.0, 0.0]], "speed_mps": 5.0}, "N ≥ 2"),
    # two coincident waypoints
    ({"waypoints_xy": [[0.0, 0.0], [0.0, 0.0], [5.0, 0.0]], "speed_mps": 5.0}, "apart"),
    # zero cruise speed
    ({"waypoints_xy": [[0.0, 0.0], [5.0, 0.0]], "speed_mps": 0.0}, "speed_mps"),
    # negative acceleration bound
    ({"waypoints_xy": [[0.0, 0.0], [5.0, 0.0]], "speed_mps": 5.0, "accel_mps2": -1.0}, "accel_mps2"),
])
def test_bad_motion_is_rejected(kwargs, words):
    kwargs = dict(kwargs)  # the case's dict is shared by every run of the test in a process
    P = kwargs.pop("waypoints_xy")
    with pytest.raises(MotionError, match=words):
        PathMotion(P, **kwargs)


@pytest.mark.parametrize("stop", [True, False])
def test_speed_is_the_derivative_of_the_position_around_stops_and_starts(stop):
    # A straight road (arc length = distance travelled) with a stop or a slow-down in the
    # middle: braking, standing, then accelerating again at 2 m/s².
    wps = np.array([[0.0, 0.0], [40.0, 0.0], [50.0, 0.0], [100.0, 0.0]])
    m = PathMotion(wps, speed_mps=12.0, accel_mps2=2.0, waypoint_speeds_mps=[None, None if stop else 3.0, 12.0, None],
                   stop_s=[0.0, 1.5 if stop else 0.0, 0.0, 0.0])
    h = 1e-3
    t = np.arange(0.05, m.end_s - 0.05, 0.013)
    st, present = m.states_at(t)
    assert present.all()
    ahead, _ = m.states_at(t + h)
    behind, _ = m.states_at(t - h)
    # v(t) = dx/dt: central difference, exact for constant acceleration (O(h) where it jumps)
    np.testing.assert_allclose((ahead[:, 0] - behind[:, 0]) / (2 * h), st[:, 3], atol=2 * 2.0 * h + 1e-6)
    assert np.all(np.diff(st[:, 0]) >= -1e-12)  # never backwards
    v = st[:, 3]
    assert v.min() < (1e-9 if stop else 3.0 + 1e-6) and v.max() > 11.9  # it did slow down and speed up
    # the position is the integral of the speed (trapezoid rule on a fine grid)
    tt = np.linspace(0.0, m.end_s, 200001)
    s_, _ = m.states_at(tt)
    travelled = np.concatenate([[0.0], np.cumsum(0.5 * (s_[1:, 3] + s_[:-1, 3]) * np.diff(tt))])
    np.testing.assert_allclose(s_[:, 0], travelled, atol=1e-4)


def test_start_from_a_stop_is_half_a_t_squared():
    # at rest at the first waypoint for 1 s, then accelerating at a: x = ½ a τ², v = a τ
    m = PathMotion(np.array([[0.0, 0.0], [100.0, 0.0]]), speed_mps=10.0, accel_mps2=2.5, stop_s=[1.0, 0.0],
                   start_s=0.5)
    tau = np.array([0.0, 0.1, 0.37, 1.0, 2.0, 3.9])
    st, present = m.states_at(0.5 + 1.0 + tau)
    assert present.all()
    np.testing.assert_allclose(st[:, 0], 0.5 * 2.5 * tau ** 2, atol=1e-9)
    np.testing.assert_allclose(st[:, 3], 2.5 * tau, atol=1e-9)
    still, _ = m.states_at(np.array([0.5, 1.0, 1.49]))
    np.testing.assert_allclose(still[:, [0, 3]], 0.0, atol=1e-12)  # standing during the dwell


def test_from_trajectory_keeps_every_setting():
    from synth.scenario import Trajectory, Waypoint

    traj = Trajectory(waypoints=(Waypoint(0.0, 0.0), Waypoint(30.0, 0.0, speed_mps=4.0), Waypoint(60.0, 0.0, stop_s=0.0),
                                 Waypoint(70.0, 0.0)), speed_mps=12.0, start_s=1.25, accel_mps2=1.5)
    m = PathMotion.from_trajectory(traj, sample_step_m=0.2)
    ref = PathMotion(np.array([[0.0, 0.0], [30.0, 0.0], [60.0, 0.0], [70.0, 0.0]]), speed_mps=12.0, start_s=1.25,
                     accel_mps2=1.5, waypoint_speeds_mps=[None, 4.0, None, None], stop_s=[0, 0, 0, 0],
                     sample_step_m=0.2)
    assert (m.speed_mps, m.start_s, m.accel_mps2) == (12.0, 1.25, 1.5)
    np.testing.assert_array_equal(m.profile_s, ref.profile_s)
    np.testing.assert_array_equal(m.profile_speed_mps, ref.profile_speed_mps)
    assert m.profile_speed_mps.min() == pytest.approx(4.0)  # the waypoint's speed
    dv = np.diff(m.profile_speed_mps ** 2) / np.diff(m.profile_s)
    assert np.abs(dv).max() == pytest.approx(2 * 1.5, rel=1e-6)  # v² changes at 2a: the accel bound kept
    # the dense samples are the step's (0.2 m), not the default 0.05 m
    assert np.median(np.diff(m.profile_s)) == pytest.approx(0.2, abs=0.01)


def test_yaw_is_wrapped_into_minus_pi_to_pi():
    # a path heading about −170°, then about +170°: yaw stays in (−π, π]
    for end in ([-30.0, -5.0], [-30.0, 5.0], [-30.0, 0.0]):
        m = PathMotion(np.array([[0.0, 0.0], end]), speed_mps=10.0)
        _, _, yaw = m.path_at(np.linspace(0.0, m.length_m, 50))
        assert np.all(yaw > -np.pi) and np.all(yaw <= np.pi)
        np.testing.assert_allclose(yaw, np.arctan2(end[1], end[0]), atol=1e-9)
    # westbound, turning left (south): the heading passes 180° while it turns
    m = PathMotion(np.array([[0.0, 0.0], [-20.0, 0.0], [-30.0, -10.0], [-30.0, -30.0]]), speed_mps=10.0)
    _, _, yaw = m.path_at(np.linspace(0.0, m.length_m, 400))
    assert np.all(yaw > -np.pi) and np.all(yaw <= np.pi)
    assert yaw[-1] == pytest.approx(-np.pi / 2, abs=1e-6) and (yaw > 3.0).any() and (yaw < -3.0).any()


def test_centripetal_knots_of_an_uneven_turn():
    # a sharp corner with very uneven legs: the centripetal spline (knots Δt = ‖ΔP‖^½)
    # stays close to the polyline, without the overshoot of a uniform or chordal one
    P = np.array([[0.0, 0.0], [20.0, 0.0], [20.5, 0.5], [20.5, 20.0]])
    m = PathMotion(P, speed_mps=5.0)
    x, y, _ = m.path_at(np.linspace(0.0, m.length_m, 4000))
    # measured: overshoot 0.33 m past x = 20.5 and 0.33 m below y = 0, arc 40.30 m (chordal
    # knots: 1.97 m, 2.02 m, 41.5 m; uniform: 1.13 m, 1.09 m, 44.0 m)
    assert x.max() < 20.5 + 0.4 and y.min() > -0.4
    assert 40.2 < m.length_m < 40.4
