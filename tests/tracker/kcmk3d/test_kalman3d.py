"""The pose filter's motion models (constant velocity, coordinated turn) and the velocity-heading
pseudo-measurement in its two forms."""
import math

import numpy as np
import pytest

from tracker.methods.kcmk3d.kalman3d import PoseMotionParams, make_pose_filter, measure_heading, predict_pose

DT = 0.1
CV, CT = PoseMotionParams(), PoseMotionParams(turn_model="ct")


def _filter(params, yaw=0.0, v=(10.0, 0.0), w=0.0):
    kf = make_pose_filter(np.array([0.0, 0.0, yaw]), np.eye(3) * 0.01, DT, params, velocity_mps=np.array(v))
    kf.x[5, 0] = w
    return kf


def test_the_coordinated_turn_without_yaw_rate_moves_as_constant_velocity():
    a, b = _filter(CV), _filter(CT)
    predict_pose(a, DT, CV)
    predict_pose(b, DT, CT)
    np.testing.assert_allclose(a.x, b.x, atol=1e-12)


def test_the_coordinated_turn_drives_a_circle():
    # 10 m/s at 0.5 rad/s: a circle of radius 20 m about (0, 20); half of it in π / 0.5 s
    kf = _filter(CT, w=0.5)
    n = 100
    dt = math.pi / 0.5 / n
    for _ in range(n):
        predict_pose(kf, dt, CT)
    x, y, yaw, vx, vy, w = kf.x[:, 0]
    np.testing.assert_allclose([x, y, vx, vy], [0.0, 40.0, -10.0, 0.0], atol=1e-9)
    assert yaw == pytest.approx(math.pi) and w == 0.5


def test_constant_velocity_keeps_the_velocity_direction_in_a_turn():
    kf = _filter(CV, w=0.5)
    for _ in range(10):
        predict_pose(kf, DT, CV)
    assert kf.x[4, 0] == 0.0 and kf.x[2, 0] == pytest.approx(0.5)  # the yaw turned, the velocity not


def test_the_turn_prediction_propagates_the_covariance_with_its_jacobian():
    kf = _filter(CT, yaw=0.3, v=(8.0, 3.0), w=0.7)
    x0 = kf.x[:, 0].copy()

    def f(x):
        k = _filter(CT)
        k.x = x.reshape(6, 1).copy()
        predict_pose(k, DT, CT)
        return k.x[:, 0]

    h = 1e-6
    J = np.stack([(f(x0 + e) - f(x0 - e)) / (2 * h) for e in np.eye(6) * h], axis=1)
    kf.P = np.eye(6)
    predict_pose(kf, DT, CT)
    np.testing.assert_allclose(kf.P - kf.Q, J @ J.T, atol=1e-5)


@pytest.mark.parametrize("form, velocity_turns", [("yaw", False), ("constraint", True)])
def test_the_heading_constraint_turns_the_velocity_towards_the_yaw(form, velocity_turns):
    kf = _filter(CT, yaw=0.2)  # the yaw measured 0.2 rad left of a velocity along x
    assert measure_heading(kf, 0.1, 2.0, form)
    heading = math.atan2(kf.x[4, 0], kf.x[3, 0])
    assert 0.0 < kf.x[2, 0] < 0.2  # the yaw pulled towards the velocity either way
    assert (heading > 0.05) == velocity_turns, heading


def test_the_heading_is_not_measured_below_the_speed():
    kf = _filter(CT, v=(1.0, 0.0), yaw=0.2)
    assert not measure_heading(kf, 0.1, 2.0, "constraint")
    assert kf.x[2, 0] == 0.2


def test_an_unknown_heading_form_is_an_error():
    with pytest.raises(ValueError, match="form"):
        measure_heading(_filter(CT), 0.1, 2.0, "velocity")


def test_the_motion_settings_are_checked():
    with pytest.raises(ValueError, match="turn_model"):
        PoseMotionParams(turn_model="bicycle")
    with pytest.raises(ValueError, match="heading"):
        PoseMotionParams(heading="velocity")
