"""The ground-plane constant-velocity model: matrices, prediction, convergence."""
import numpy as np
import pytest

from tracker.kalman import (KalmanBank, MotionParams, ground_jacobian, mahalanobis_sq, make_filter, measurement_matrix,
                            measurement_noise, process_noise, transition_matrix)
from _synthetic_run import make_camera


def test_transition_moves_position_by_velocity_times_dt():
    F = transition_matrix(0.5)
    x = np.array([1.0, 2.0, 4.0, -2.0])
    # x' = x + dt v: (1 + 0.5·4, 2 + 0.5·(−2)), velocity unchanged
    np.testing.assert_allclose(F @ x, [3.0, 1.0, 4.0, -2.0])


def test_process_noise_is_white_acceleration():
    dt, s = 0.1, 2.0
    Q = process_noise(dt, s)
    # per axis: σ² [[dt⁴/4, dt³/2], [dt³/2, dt²]]
    np.testing.assert_allclose(Q[0, 0], s**2 * dt**4 / 4)
    np.testing.assert_allclose(Q[0, 2], s**2 * dt**3 / 2)
    np.testing.assert_allclose(Q[2, 2], s**2 * dt**2)
    assert Q[0, 1] == 0 and Q[0, 3] == 0  # x and y independent
    assert np.all(np.linalg.eigvalsh(Q) >= -1e-15)


def test_measurement_matrix_observes_position():
    np.testing.assert_array_equal(measurement_matrix() @ np.array([1.0, 2.0, 3.0, 4.0]), [1.0, 2.0])


def test_prediction_matches_the_analytic_form():
    p = MotionParams()
    R = 0.04 * np.eye(2)
    kf = make_filter(np.array([5.0, -1.0]), R, 0.1, p)
    kf.x[2:, 0] = [10.0, 0.0]
    P0 = kf.P.copy()
    kf.predict()
    F, Q = transition_matrix(0.1), process_noise(0.1, p.accel_std_mps2)
    np.testing.assert_allclose(kf.x[:, 0], [6.0, -1.0, 10.0, 0.0])
    np.testing.assert_allclose(kf.P, F @ P0 @ F.T + Q)  # P⁻ = F P Fᵀ + Q


def test_converges_on_constant_velocity():
    rng = np.random.default_rng(7)
    dt, v = 0.04, np.array([12.0, -3.0])
    R = 0.2**2 * np.eye(2)
    kf = make_filter(np.array([0.0, 0.0]), R, dt, MotionParams(accel_std_mps2=0.5))
    for k in range(1, 150):
        kf.predict()
        kf.update((v * k * dt + rng.normal(0, 0.2, 2)).reshape(2, 1))
    np.testing.assert_allclose(kf.x[2:, 0], v, atol=0.4)
    np.testing.assert_allclose(kf.x[:2, 0], v * 149 * dt, atol=0.25)
    assert np.all(np.sqrt(np.diag(kf.P))[2:] < 0.5)  # the velocity became certain


def test_measurement_noise_grows_with_distance():
    cam = make_camera(320, 240)
    near, far = np.array([[160.0, 230.0]]), np.array([[160.0, 110.0]])
    Rn, Rf = measurement_noise(cam, near)[0], measurement_noise(cam, far)[0]
    assert np.trace(Rf) > 4 * np.trace(Rn)
    # R = σ² J Jᵀ + σ_min² I
    J = ground_jacobian(cam, near)[0]
    p = MotionParams()
    np.testing.assert_allclose(Rn, p.pixel_std_px**2 * J @ J.T + p.min_measurement_std_m**2 * np.eye(2))


def test_mahalanobis_of_hand_made_case():
    x = np.array([[0.0, 0.0, 0.0, 0.0]])
    P = np.diag([1.0, 4.0, 1.0, 1.0])[None]
    z = np.array([[1.0, 0.0], [0.0, 2.0]])
    R = np.tile(np.zeros((2, 2)), (2, 1, 1)) + 1e-12 * np.eye(2)
    # d² = y² / σ²: 1/1 and 4/4
    np.testing.assert_allclose(mahalanobis_sq(x, P, z, R), [[1.0, 1.0]], rtol=1e-9)


def test_params_reject_bad_values():
    with pytest.raises(ValueError, match="accel_std_mps2"):
        MotionParams(accel_std_mps2=0.0)


def test_bank_matches_filterpy_step_for_step():
    """The batched bank runs filterpy's equations on every row: same states, same covariances."""
    rng = np.random.default_rng(3)
    dt, p = 1 / 30, MotionParams()
    starts = rng.normal(0, 10, (4, 2))
    Rs = np.array([np.diag(rng.uniform(0.05, 0.5, 2)) for _ in range(4)])
    kfs = [make_filter(s, R, dt, p) for s, R in zip(starts, Rs)]
    bank = KalmanBank(dt, p)
    bank.add(starts, Rs)
    for k in range(20):
        for kf in kfs:
            kf.predict()
        bank.predict()
        rows = np.nonzero(rng.random(4) < 0.7)[0]  # some tracks miss
        z = rng.normal(0, 10, (rows.size, 2))
        R = np.array([np.diag(rng.uniform(0.05, 0.5, 2)) for _ in rows]).reshape(-1, 2, 2)
        for r, zi, Ri in zip(rows, z, R):
            kfs[r].update(zi.reshape(2, 1), R=Ri)
        bank.update(rows, z, R)
    np.testing.assert_allclose(bank.x, np.array([kf.x[:, 0] for kf in kfs]), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(bank.P, np.array([kf.P for kf in kfs]), rtol=1e-10, atol=1e-12)


def test_bank_keep_drops_rows():
    bank = KalmanBank(0.1)
    bank.add(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]), np.tile(np.eye(2), (3, 1, 1)))
    bank.keep(np.array([True, False, True]))
    np.testing.assert_array_equal(bank.x[:, 0], [0.0, 2.0])
    assert len(bank) == 2 and bank.P.shape == (2, 4, 4)


def test_mahalanobis_of_a_measurement_per_pair_equals_the_shared_form():
    """z (T, D, 2), R (T, D, 2, 2) — a measurement that depends on the track — gives the shared
    form's distances when every track sees the same measurement; non-finite z: non-finite d²."""
    rng = np.random.default_rng(5)
    x = rng.normal(0, 3, (3, 4))
    P = np.array([np.diag(rng.uniform(0.1, 2.0, 4)) for _ in range(3)])
    z = rng.normal(0, 3, (2, 2))
    R = np.array([np.diag(rng.uniform(0.1, 1.0, 2)) for _ in range(2)])
    shared = mahalanobis_sq(x, P, z, R)
    per_pair = mahalanobis_sq(x, P, np.broadcast_to(z, (3, 2, 2)), np.broadcast_to(R, (3, 2, 2, 2)))
    np.testing.assert_array_equal(per_pair, shared)
    z[1] = np.nan
    d2 = mahalanobis_sq(x, P, z, R)
    assert np.all(np.isfinite(d2[:, 0])) and not np.any(np.isfinite(d2[:, 1]))
