"""Behaviour of the estimation math that mutmut's survivors showed untested: the Euler-rate inversion
against its closed form, the settings' validation, the attitude propagation, the camera variance, and
the exact limit of the full-state estimator (noise-free continuous sensors give the true state)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tiltrotor_drake.model.equilibrium import Equilibrium
from tiltrotor_drake.sensing.estimation import (
    AttitudeFilterSettings,
    LinearVehicleModel,
    Measurements,
    StateEstimator,
    StateEstimatorSettings,
    attitude_predict,
    camera_angle_variance,
    euler_rates,
)


def _euler_rates_closed_form(eta, omega):
    """ZYX Euler angles: φ̇ = p + (q sinφ + r cosφ) tanθ, θ̇ = q cosφ − r sinφ, ψ̇ = (q sinφ + r cosφ) / cosθ."""
    phi, theta = eta[0], eta[1]
    p, q, r = omega
    s = q * math.sin(phi) + r * math.cos(phi)
    return np.array([p + s * math.tan(theta), q * math.cos(phi) - r * math.sin(phi), s / math.cos(theta)])


@pytest.mark.parametrize("eta", [(0.3, -0.4, 1.2), (-0.7, 0.5, -2.0), (0.1, 1.1, 0.0)])
def test_euler_rates_match_the_closed_form(eta):
    omega = (0.2, -0.5, 0.9)
    np.testing.assert_allclose(euler_rates(np.array(eta), omega), _euler_rates_closed_form(eta, omega), rtol=1e-12)


def test_attitude_propagation_integrates_the_bias_corrected_euler_rates():
    s = AttitudeFilterSettings(gyro_std=0.01, gyro_rate=200.0, bias_walk=0.02)
    eta, bias, omega, dt = np.array([0.2, -0.3, 0.5]), np.array([0.01, -0.02, 0.03]), np.array([0.4, 0.1, -0.6]), 0.01
    x, P = attitude_predict(np.concatenate([eta, bias]), np.zeros((6, 6)), omega, dt, s)
    np.testing.assert_allclose(x[:3], eta + dt * _euler_rates_closed_form(eta, omega - bias), rtol=1e-12)
    np.testing.assert_array_equal(x[3:], bias)
    # Q: the gyro's white noise (PSD σ²/rate) through W⁻¹ on η, the bias random walk on b.
    W_inv = np.column_stack([_euler_rates_closed_form(eta, e) for e in np.eye(3)])
    np.testing.assert_allclose(P[:3, :3], W_inv @ W_inv.T * 0.01**2 / 200.0 * dt, rtol=1e-12, atol=1e-20)
    np.testing.assert_allclose(P[3:, 3:], np.eye(3) * 0.02**2 * dt, rtol=1e-12)
    np.testing.assert_array_equal(P[:3, 3:], 0.0)


def test_camera_angle_variance_is_pixel_noise_plus_quantization_over_the_focal_length():
    assert camera_angle_variance(500.0, 0.3, False) == pytest.approx(0.09 / 500.0**2, rel=1e-15)
    assert camera_angle_variance(500.0, 0.3, True) == pytest.approx((0.09 + 1 / 12) / 500.0**2, rel=1e-15)


@pytest.mark.parametrize(("cls", "kwargs", "field"), [
    (AttitudeFilterSettings, {"attitude_std": -1e-3}, "attitude_std"),
    (AttitudeFilterSettings, {"gyro_std": -1e-3}, "gyro_std"),
    (AttitudeFilterSettings, {"bias_std": -1e-3}, "bias_std"),
    (AttitudeFilterSettings, {"bias_walk": -1e-3}, "bias_walk"),
    (AttitudeFilterSettings, {"gyro_rate": 0.0}, "gyro_rate"),
    (StateEstimatorSettings, {"period": 0.0}, "period"),
    (StateEstimatorSettings, {"period": math.inf}, "period"),
    (StateEstimatorSettings, {"rates": (250.0, 20.0, 100.0, 80.0)}, "rates"),
    (StateEstimatorSettings, {"rates": (250.0, 20.0, 0.0, 80.0, 10.0)}, "rates"),
    (StateEstimatorSettings, {"position_std": -1e-3}, "position_std"),
    (StateEstimatorSettings, {"sonar_std": math.inf}, "sonar_std"),
    (StateEstimatorSettings, {"encoder_std": -1e-3}, "encoder_std"),
    (StateEstimatorSettings, {"camera_var": math.nan}, "camera_var"),
    (StateEstimatorSettings, {"acceleration_psd": (0.1,) * 9}, "acceleration_psd"),
    (StateEstimatorSettings, {"acceleration_psd": (0.1,) * 9 + (-0.1,)}, "acceleration_psd"),
    (StateEstimatorSettings, {"disturbance_walk": (0.1,) * 9 + (math.inf,)}, "disturbance_walk"),
])
def test_invalid_settings_are_refused_naming_the_field(cls, kwargs, field):
    with pytest.raises(ValueError, match=f"^{field}: "):
        cls(**kwargs)


def test_the_bounds_of_the_settings_are_accepted():
    AttitudeFilterSettings(attitude_std=0.0, gyro_std=0.0, bias_std=0.0, bias_walk=0.0)
    StateEstimatorSettings(position_std=0.0, sonar_std=0.0, encoder_std=0.0, camera_var=0.0,
                           acceleration_psd=(0.0,) * 10, disturbance_walk=(0.0,) * 10)
    StateEstimatorSettings(rates=(0.5,) * 5)  # any positive rate, below 1 Hz too


# ----------------------------------------------------------------------------- exact limit of the estimator
EQUILIBRIUM = Equilibrium(phi=0.02, theta=-0.03, alpha_r=0.1, alpha_l=-0.05, gamma_1=0.01, gamma_2=-0.02,
                          f_r=10.0, f_l=10.5, tau_r=0.1, tau_l=-0.1, psi=0.4)


def _kinematic_model(dt: float) -> LinearVehicleModel:
    """q̈ = d: the integrator chains (the estimator's math does not depend on the plant's A)."""
    A = np.zeros((20, 20))
    A[:10, 10:] = np.eye(10)
    return LinearVehicleModel.build(A, np.zeros((20, 4)), np.eye(10), EQUILIBRIUM, dt, (0.05,) * 10, (0.5,) * 10)


def _truth(t: float) -> np.ndarray:
    """A vehicle moving at constant generalized velocity v from q0 (so q̈ = 0, the model's prediction)."""
    q0 = EQUILIBRIUM.q((0.5, -0.3, 1.2)) + np.array([0, 0, 0, 0.1, -0.05, 0.2, 0.05, -0.04, 0.03, -0.02])
    v = np.array([0.3, -0.2, 0.1, 0.05, -0.04, 0.1, 0.2, -0.1, 0.3, -0.25])
    return np.concatenate([q0 + v * t, v])


def _exact_continuous_measurements(x: np.ndarray) -> Measurements:
    from tiltrotor_drake.model import dynamics

    eta, eta_dot = x[3:6], x[13:16]
    omega = np.array(dynamics.euler_rate_matrix(eta[0], eta[1], dynamics.trig_for(eta[0])), dtype=float) @ eta_dot
    return Measurements(
        imu=np.concatenate([eta, omega, [-1.0]]),
        sonar=np.array([x[2], x[12], -1.0]),
        position=np.concatenate([x[0:3], x[10:13], [-1.0]]),
        encoders=np.concatenate([x[6:8], x[16:18], [-1.0]]),
        camera=np.concatenate([x[8:10], x[18:20], [-1.0]]),
    )


def test_noise_free_continuous_sensors_give_the_true_state_at_every_step():
    dt = 0.004
    settings = StateEstimatorSettings(
        period=dt, attitude=AttitudeFilterSettings(attitude_std=0.0, gyro_std=0.0, bias_std=0.0, bias_walk=0.0),
        position_std=0.0, sonar_std=0.0, encoder_std=0.0, camera_var=0.0, continuous=(True,) * 5,
        rates=(math.inf,) * 5)
    estimator = StateEstimator(settings, _kinematic_model(dt))
    memory = estimator.initial_memory()
    u = EQUILIBRIUM.u + np.array([0.5, -0.3, 0.02, 0.01])
    for k in range(5):
        t = k * dt
        memory = estimator.step(memory, _exact_continuous_measurements(_truth(t)), u, t)
        np.testing.assert_allclose(estimator.estimate(memory), _truth(t), rtol=0, atol=1e-9)
        assert StateEstimator.tick(memory) == k + 1


def test_the_model_is_driven_by_the_input_offset_from_hover():
    """z⁺ = Φ z + Γ (u − u*): at u = u* nothing moves; an offset δu on the integrator chains q̈ = B_v δu gives
    q⁺ = dt²/2·B_v δu, q̇⁺ = dt·B_v δu (the zero-order hold of a constant acceleration)."""
    dt = 0.01
    A = np.zeros((20, 20))
    A[:10, 10:] = np.eye(10)
    B = np.zeros((20, 4))
    B[10:] = np.arange(40.0).reshape(10, 4) / 40.0
    model = LinearVehicleModel.build(A, B, np.eye(10), EQUILIBRIUM, dt, (0.0,) * 10, (0.0,) * 10)
    z, P = model.predict(np.zeros(30), np.zeros((30, 30)), EQUILIBRIUM.u)
    np.testing.assert_allclose(z, 0.0, atol=1e-15)
    du = np.array([0.5, -0.2, 0.03, 0.01])
    z, _ = model.predict(np.zeros(30), np.zeros((30, 30)), list(EQUILIBRIUM.u + du))
    np.testing.assert_allclose(z[:10], dt**2 / 2 * B[10:] @ du, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(z[10:20], dt * B[10:] @ du, rtol=1e-12, atol=1e-18)
    np.testing.assert_array_equal(z[20:], 0.0)


def test_the_first_sample_of_each_sensor_starts_the_filter_with_its_noise_variance():
    """The first step takes every state from its sensor, with the sensor's variance (σ² of motion capture,
    encoders, attitude; the camera's variance; gyro plus bias σ² for the Euler rates), 0.25 for a rate a
    sampled sensor does not measure, 1 for the disturbances."""
    s = StateEstimatorSettings(position_std=0.3, encoder_std=0.2, camera_var=0.05,
                               attitude=AttitudeFilterSettings(attitude_std=0.1, gyro_std=0.4, bias_std=0.5))
    estimator = StateEstimator(s, _kinematic_model(s.period))
    x = _truth(0.0)
    z, P = estimator._initial_kf(_exact_continuous_measurements(x))
    delta = x - EQUILIBRIUM.state()
    delta[[10, 11, 12, 16, 17, 18, 19]] = 0.0  # sampled sensors: no rate channel, the rates start at 0
    np.testing.assert_allclose(z[:20], delta, atol=1e-12)
    expected = np.ones(30)
    expected[[0, 1, 2]], expected[[6, 7]], expected[[8, 9]], expected[[3, 4, 5]] = 0.09, 0.04, 0.05, 0.01
    expected[[13, 14, 15]] = 0.4**2 + 0.5**2
    expected[[10, 11, 12, 16, 17, 18, 19]] = 0.25
    np.testing.assert_allclose(P, np.diag(expected), rtol=1e-14)


def test_continuous_sensors_start_their_rates_exact():
    s = StateEstimatorSettings(continuous=(False, False, True, True, True))
    estimator = StateEstimator(s, _kinematic_model(s.period))
    x = _truth(0.0)
    z, P = estimator._initial_kf(_exact_continuous_measurements(x))
    rates = [10, 11, 12, 16, 17, 18, 19]
    np.testing.assert_allclose(z[rates], x[rates], rtol=1e-14)
    np.testing.assert_array_equal(np.diag(P)[rates], 0.0)


def test_a_sample_is_dated_at_its_index_over_the_rate():
    """Sample k of a sensor sampled at r Hz was taken at k / r: at time t its age is t − k / r (never negative);
    a continuous sensor's samples (and the index −1) are current."""
    s = StateEstimatorSettings(rates=(250.0, 20.0, 100.0, 80.0, 10.0), continuous=(False, False, False, False, True))
    estimator = StateEstimator(s, _kinematic_model(s.period))
    assert estimator._age(2, 3.0, 0.05) == pytest.approx(0.02, rel=1e-12)
    assert estimator._age(1, 0.0, 0.05) == pytest.approx(0.05, rel=1e-12)
    assert estimator._age(0, 1.0, 0.01) == pytest.approx(0.006, rel=1e-12)
    assert estimator._age(2, 9.0, 0.05) == 0.0  # a sample dated after ``time``
    assert estimator._age(2, -1.0, 0.05) == 0.0
    assert estimator._age(4, 7.0, 5.0) == 0.0


@pytest.mark.parametrize(("sensor", "index"), [("sonar", 2), ("position", 0), ("encoders", 6), ("camera", 8)])
def test_only_new_samples_are_fused(sensor, index):
    """One coordinate moves at 0.5 per second; every sensor but one repeats its first sample (same index, so it
    is not fused again) and that one delivers a new exact sample every period: the estimate follows it."""
    dt = 0.004
    s = StateEstimatorSettings(period=dt, sonar_std=1e-4, position_std=1e-4, encoder_std=1e-4, camera_var=1e-8)
    estimator = StateEstimator(s, _kinematic_model(dt))
    x0 = _truth(0.0)
    first = _exact_continuous_measurements(x0)
    names = ("imu", "sonar", "position", "encoders", "camera")
    stale = {name: np.append(getattr(first, name)[:-1], 0.0) for name in names if name != sensor}
    memory = estimator.initial_memory()
    for k in range(60):
        x = x0.copy()
        x[index] += 0.5 * k * dt
        x[index + 10] = 0.5
        channels = getattr(_exact_continuous_measurements(x), sensor)[:-1]
        memory = estimator.step(memory, Measurements(**stale, **{sensor: np.append(channels, float(k))}),
                                EQUILIBRIUM.u)
    assert abs(estimator.estimate(memory)[index] - x[index]) < 0.01  # 0.12 away from the stale samples
