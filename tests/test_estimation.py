"""Estimation math: Kalman steps against closed forms, the attitude filter's bias estimate,
the exact-measurement limit, and the load-angle RMS with a 10 Hz camera on the Chapter 5 run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tiltrotor_drake.sensing.estimation import (
    AttitudeFilterSettings,
    attitude_initial,
    attitude_predict,
    kalman_predict,
    kalman_update,
    translation_model,
    zoh,
)


def test_scalar_kalman_update_matches_the_closed_form():
    x, P = np.array([1.0]), np.array([[4.0]])
    x1, P1 = kalman_update(x, P, [0], [3.0], 1.0)
    np.testing.assert_allclose(x1, [1.0 + 4.0 / 5.0 * 2.0])
    np.testing.assert_allclose(P1, [[4.0 / 5.0]])


def test_exact_measurements_are_imposed_even_with_a_zero_prior():
    x, P = np.array([1.0, 2.0]), np.zeros((2, 2))
    x1, P1 = kalman_update(x, P, [1], [5.0], 0.0)
    np.testing.assert_array_equal(x1, [1.0, 5.0])
    np.testing.assert_array_equal(P1, 0.0)
    x, P = np.array([0.0, 0.0]), np.array([[2.0, 1.0], [1.0, 2.0]])
    x1, P1 = kalman_update(x, P, [0], [1.0], 0.0)
    np.testing.assert_allclose(x1, [1.0, 0.5])  # the correlated state moves by P10/P00
    np.testing.assert_allclose(P1, [[0.0, 0.0], [0.0, 1.5]])


def test_zoh_and_translation_model_match_the_double_integrator():
    dt = 0.01
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    Phi, Gamma = zoh(A, np.array([[0.0], [1.0]]), dt)
    np.testing.assert_allclose(Phi, [[1.0, dt], [0.0, 1.0]], atol=1e-15)
    np.testing.assert_allclose(Gamma, [[dt**2 / 2], [dt]], atol=1e-15)
    F, Q = translation_model(dt, 2.0)
    # white acceleration of PSD q on [p, v]: Q = q·[[dt³/3, dt²/2], [dt²/2, dt]] per axis. (The two checks were
    # joined by `and`; assert_allclose returns None, so the cross term was never checked.)
    block = 2.0 * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    np.testing.assert_allclose(Q, np.kron(block, np.eye(3)), rtol=1e-14, atol=0)
    np.testing.assert_array_equal(F, np.block([[np.eye(3), dt * np.eye(3)], [np.zeros((3, 3)), np.eye(3)]]))
    x, P = kalman_predict(np.array([0, 0, 0, 1.0, 2.0, 3.0]), np.zeros((6, 6)), F, np.zeros(6), Q)
    np.testing.assert_allclose(x[:3], [dt, 2 * dt, 3 * dt])


def test_attitude_filter_estimates_a_constant_gyro_bias():
    """Complementary/Mahony-type behaviour: the gyro bias is the integral term, learned from the attitude."""
    rng = np.random.default_rng(4)
    s = AttitudeFilterSettings(attitude_std=0.01, gyro_std=0.002, gyro_rate=250.0, bias_std=0.05, bias_walk=0.0)
    dt, bias = 0.004, np.array([0.03, -0.02, 0.01])
    eta = np.array([0.02, -0.01, 0.3])
    x, P = attitude_initial(eta + 0.01 * rng.normal(size=3), s)
    for _ in range(5000):  # 20 s at rest
        x, P = attitude_predict(x, P, bias + 0.002 * rng.normal(size=3), dt, s)
        x, P = kalman_update(x, P, [0, 1, 2], eta + 0.01 * rng.normal(size=3), s.attitude_std**2)
    np.testing.assert_allclose(x[3:], bias, atol=2e-3)
    assert np.abs(x[:3] - eta).max() < 0.01  # better than one attitude sample
    assert np.sqrt(P[0, 0]) < 0.01 / 3


def test_attitude_filter_gain_is_a_complementary_crossover():
    """Steady state: the attitude gain K (per sample) lies strictly between the gyro-only and attitude-only
    limits and grows with the gyro noise, as a complementary filter's crossover should."""
    gains = []
    for gyro_std in (0.001, 0.01, 0.1):
        s = AttitudeFilterSettings(attitude_std=0.01, gyro_std=gyro_std, gyro_rate=250.0, bias_std=0.0, bias_walk=0.0)
        x, P = attitude_initial(np.zeros(3), s)
        for _ in range(3000):
            x, P = attitude_predict(x, P, np.zeros(3), 0.004, s)
            prior = P[0, 0]
            x, P = kalman_update(x, P, [0, 1, 2], np.zeros(3), s.attitude_std**2)
        gains.append(prior / (prior + s.attitude_std**2))
    assert 0 < gains[0] < gains[1] < gains[2] < 1
    q = (0.01**2 / 250.0) * 0.004  # per-step process variance for gyro_std = 0.01
    r = 0.01**2
    p = (-q + math.sqrt(q * q + 4 * q * r)) / 2  # steady-state posterior of the random walk
    np.testing.assert_allclose(gains[1], (p + q) / (p + q + r), rtol=1e-6)


@pytest.mark.slow
def test_load_angle_estimate_beats_holding_the_10hz_camera_by_3x():
    """Chapter 5 circle (20 s, Table 4 steps up to 20 s), default sensors, 10 Hz camera: RMS error of the
    estimated load angles against holding the last camera sample (controller on the true state)."""
    from tiltrotor_drake.experiments.scenarios import chapter5_scenario, scenario_from_dict
    from tiltrotor_drake.experiments.simulate import run_scenario

    data = chapter5_scenario("lqr", duration=20.0).to_dict()
    data["sensors"] = {"enabled": True, "camera": {"rate_hz": 10.0}}
    data["estimation"] = {"in_loop": False}
    frame = run_scenario(scenario_from_dict(data)).frame
    truth = frame[["gamma_1", "gamma_2"]].to_numpy()
    kf = np.sqrt(np.mean((frame[["gamma_1_est", "gamma_2_est"]].to_numpy() - truth) ** 2, axis=0))
    hold = np.sqrt(np.mean((frame[["gamma_1_cam", "gamma_2_cam"]].to_numpy() - truth) ** 2, axis=0))
    ratio = np.sqrt(np.mean(hold**2)) / np.sqrt(np.mean(kf**2))
    assert ratio >= 3.0, f"load-angle RMS error [rad]: Kalman {kf}, hold-last-camera {hold}, ratio {ratio:.2f}"
    assert np.all(kf < hold / 2.5), (kf, hold)
