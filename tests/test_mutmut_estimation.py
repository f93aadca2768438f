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
