"""Behaviour of the sensor models that mutmut's survivors showed untested: the validation of every model
(each bound and the field it names), the layout of a continuous reading (values, exact derivatives, the
bias of the IMU only), against the states they measure."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from tiltrotor_drake.model import dynamics
from tiltrotor_drake.sensing.sensors import (
    CameraModel,
    EncoderModel,
    ImuModel,
    MotionCaptureModel,
    SonarModel,
    continuous_sample,
    lowpass_gain,
    output_size,
)


@pytest.mark.parametrize(("cls", "kwargs", "field"), [
    (ImuModel, {"rate_hz": 0.0}, "imu.rate_hz"),
    (ImuModel, {"attitude_std": -1.0}, "imu.attitude_std"),
    (ImuModel, {"gyro_std": math.inf}, "imu.gyro_std"),
    (ImuModel, {"gyro_bias_std": -1.0}, "imu.gyro_bias_std"),
    (SonarModel, {"rate_hz": -1.0}, "sonar.rate_hz"),
    (SonarModel, {"noise_std": -1.0}, "sonar.noise_std"),
    (SonarModel, {"resolution": math.nan}, "sonar.resolution"),
    (MotionCaptureModel, {"rate_hz": 0.0}, "position.rate_hz"),
    (MotionCaptureModel, {"noise_std": -1.0}, "position.noise_std"),
    (EncoderModel, {"rate_hz": 0.0}, "encoders.rate_hz"),
    (EncoderModel, {"resolution": -1.0}, "encoders.resolution"),
    (EncoderModel, {"velocity_std": -1.0}, "encoders.velocity_std"),
    (EncoderModel, {"lowpass_hz": 0.0}, "encoders.lowpass_hz"),
    (CameraModel, {"rate_hz": 0.0}, "camera.rate_hz"),
    (CameraModel, {"focal_px": 0.0}, "camera.focal_px"),
    (CameraModel, {"focal_px": math.inf}, "camera.focal_px"),
    (CameraModel, {"noise_px": -1.0}, "camera.noise_px"),
])
def test_invalid_models_are_refused_naming_the_field(cls, kwargs, field):
    with pytest.raises(ValueError, match=f"^{re.escape(field)}: "):
        cls(**kwargs)


def test_the_bounds_of_the_models_are_accepted():
    ImuModel(rate_hz=0.5, attitude_std=0.0, gyro_std=0.0, gyro_bias_std=0.0)
    SonarModel(rate_hz=math.inf, noise_std=0.0, resolution=0.0)
    MotionCaptureModel(rate_hz=0.5, noise_std=0.0)
    EncoderModel(rate_hz=0.5, resolution=0.0, velocity_std=0.0, lowpass_hz=math.inf)
    CameraModel(rate_hz=0.5, focal_px=0.5, noise_px=0.0)


STATE = np.array([0.5, -0.3, 1.2, 0.1, -0.2, 0.7, 0.05, -0.04, 0.03, -0.02,
                  0.3, -0.2, 0.1, 0.05, -0.04, 0.1, 0.2, -0.1, 0.3, -0.25])


@pytest.mark.parametrize(("model", "values", "rates"), [
    (SonarModel(noise_std=0.0), [2], [12]),
    (MotionCaptureModel(noise_std=0.0), [0, 1, 2], [10, 11, 12]),
    (EncoderModel(resolution=0.0, velocity_std=0.0), [6, 7], [16, 17]),
    (CameraModel(noise_px=0.0, quantize=False), [8, 9], [18, 19]),
])
def test_a_noise_free_continuous_reading_is_the_state_and_its_derivative(model, values, rates):
    rng = np.random.default_rng(0)
    bias = model.biases(3)
    assert bias.shape == (0,)  # only the IMU has a bias
    reading = continuous_sample(model, STATE, rng, bias)
    assert reading.shape == (output_size(model) - 1,)
    np.testing.assert_allclose(reading, STATE[values + rates], rtol=1e-12)


def test_a_continuous_imu_reading_is_the_attitude_and_the_biased_body_rates():
    model = ImuModel(attitude_std=0.0, gyro_std=0.0, gyro_bias_std=0.02)
    bias = model.biases(7)
    assert bias.shape == (3,) and np.all(bias != 0.0)
    reading = continuous_sample(model, STATE, np.random.default_rng(0), bias)
    assert reading.shape == (output_size(model) - 1,) == (6,)
    eta = STATE[3:6]
    W = np.array(dynamics.euler_rate_matrix(eta[0], eta[1], dynamics.trig_for(eta[0])), dtype=float)
    np.testing.assert_allclose(reading, np.concatenate([eta, W @ STATE[13:16] + bias]), rtol=1e-12)


def _residuals(model, n: int = 4000) -> np.ndarray:
    """value − truth of n readings from independent generators (for the camera: in pixels)."""
    from tiltrotor_drake.sensing.sensors import camera_pixels, sample_generator

    bias = model.biases(1)
    out = []
    for k in range(n):
        value = model.value(STATE, sample_generator(1, model.kind, k), bias)
        if isinstance(model, CameraModel):
            out.append(camera_pixels(value, model.focal_px) - camera_pixels(STATE[8:10], model.focal_px))
        elif isinstance(model, ImuModel):
            eta = STATE[3:6]
            W = np.array(dynamics.euler_rate_matrix(eta[0], eta[1], dynamics.trig_for(eta[0])), dtype=float)
            out.append(value - np.concatenate([eta, W @ STATE[13:16] + bias]))
        else:
            out.append(value - STATE[{SonarModel: [2], MotionCaptureModel: [0, 1, 2]}[type(model)]])
    return np.array(out)


@pytest.mark.parametrize(("model", "std"), [
    (ImuModel(attitude_std=0.01, gyro_std=0.03), [0.01] * 3 + [0.03] * 3),
    (SonarModel(noise_std=0.02), [0.02]),
    (MotionCaptureModel(noise_std=0.004), [0.004] * 3),
    (CameraModel(noise_px=0.7, quantize=False), [0.7] * 2),
])
def test_the_noise_of_each_channel_is_zero_mean_independent_with_the_configured_std(model, std):
    r = _residuals(model)
    n = len(r)
    std = np.array(std)
    assert np.all(np.abs(r.mean(axis=0)) < 4 * std / math.sqrt(n))
    np.testing.assert_allclose(r.std(axis=0), std, rtol=0.06)  # ±4 standard errors of a sample std
    if r.shape[1] > 1:
        corr = np.corrcoef(r.T) - np.eye(r.shape[1])
        assert np.abs(corr).max() < 4 / math.sqrt(n)


def test_the_lowpass_gain_is_the_exact_first_order_discretization():
    assert lowpass_gain(math.inf, 0.012) == 1.0  # no filter: the reading itself
    assert lowpass_gain(5.0, 0.012) == pytest.approx(1.0 - math.exp(-2.0 * math.pi * 5.0 * 0.012), rel=1e-15)


def test_the_servo_velocity_reading_is_noisy_around_the_rate_then_low_passed():
    """Unfiltered (lowpass .inf): reading − α̇ is N(0, σ²) per servo, independently; noise-free at 5 Hz:
    one sample moves the filter k = 1 − exp(−2π·5·dt) of the way from the previous value to α̇."""
    from tiltrotor_drake.sensing.sensors import sample_generator

    model = EncoderModel(velocity_std=0.05, lowpass_hz=math.inf)
    r = np.array([model.filtered_velocity(STATE, np.zeros(2), sample_generator(2, model.kind, k)) - STATE[16:18]
                  for k in range(4000)])
    assert np.all(np.abs(r.mean(axis=0)) < 4 * 0.05 / math.sqrt(4000))
    np.testing.assert_allclose(r.std(axis=0), 0.05, rtol=0.06)
    assert abs(np.corrcoef(r.T)[0, 1]) < 4 / math.sqrt(4000)
    model = EncoderModel(velocity_std=0.0, lowpass_hz=5.0)
    previous = np.array([0.4, 0.1])
    k = 1.0 - math.exp(-2.0 * math.pi * 5.0 / model.rate_hz)
    out = model.filtered_velocity(STATE, previous, np.random.default_rng(0))
    np.testing.assert_allclose(out, previous + k * (STATE[16:18] - previous), rtol=1e-14)


def test_a_seeds_high_bits_extend_the_stream_words_only_when_it_has_any():
    from tiltrotor_drake.sensing.sensors import with_high_seed_bits

    assert with_high_seed_bits([5, 1, 9], 5) == [5, 1, 9]
    assert with_high_seed_bits([0, 1, 9], 0) == [0, 1, 9]
    assert with_high_seed_bits([5, 1, 9], 2**32 + 5) == [5, 1, 9, 1]
    assert with_high_seed_bits([5, 1, 9], 3 * 2**40 + 5) == [5, 1, 9, 3 * 2**8]


def test_a_sampled_rate_channel_is_the_finite_difference_of_the_last_two_samples():
    from tiltrotor_drake.sensing.sensors import next_sample

    model = MotionCaptureModel(rate_hz=50.0, noise_std=0.0)
    rng, x1 = np.random.default_rng(0), STATE.copy()
    first = next_sample(model, STATE, None, rng, model.biases(0))
    np.testing.assert_array_equal(first, np.concatenate([STATE[0:3], np.zeros(3)]))  # no previous sample
    x1[0:3] += np.array([0.02, -0.01, 0.005])
    second = next_sample(model, x1, first, rng, model.biases(0))
    np.testing.assert_allclose(second, np.concatenate([x1[0:3], np.array([0.02, -0.01, 0.005]) * 50.0]), rtol=1e-9)
