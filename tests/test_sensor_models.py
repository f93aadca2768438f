"""Sensor models' plain math: the derivative channel is the time derivative of the value channel,
quantization rounds to the nearest step, and each sensor draws its own noise stream."""

import numpy as np
import pytest

from tiltrotor_drake.sensing.sensors import (
    CameraModel,
    EncoderModel,
    MotionCaptureModel,
    SensorKind,
    SonarModel,
    quantize,
    sample_generator,
)

NOISELESS = [SonarModel(noise_std=0.0), MotionCaptureModel(noise_std=0.0), EncoderModel(resolution=0.0),
             CameraModel(noise_px=0.0, quantize=False)]


@pytest.mark.parametrize("model", NOISELESS, ids=lambda m: type(m).__name__)
def test_exact_rate_is_the_derivative_of_the_value(model):
    """Along x(t) = x + t·(q̇, 0) the value channel changes at exact_rate(x) (central difference, h = 1e-6)."""
    rng = np.random.default_rng(7)
    x = np.concatenate([rng.uniform(-0.4, 0.4, 10), rng.uniform(-1.0, 1.0, 10)])
    x[2] = 1.5
    move = np.concatenate([x[10:], np.zeros(10)])
    h = 1e-6
    value = lambda s: model.value(s, np.random.default_rng(0), np.zeros(0))  # noqa: E731
    numeric = (value(x + h * move) - value(x - h * move)) / (2 * h)
    np.testing.assert_allclose(model.exact_rate(x), numeric, rtol=1e-6, atol=1e-8)
    assert np.all(np.abs(numeric) > 1e-3)  # the channels do move


def test_quantize_rounds_to_the_nearest_step():
    np.testing.assert_allclose(quantize([0.26, -0.26, 0.24, -0.24, 0.0], 0.1), [0.3, -0.3, 0.2, -0.2, 0.0], atol=1e-15)
    v = np.random.default_rng(3).uniform(-5, 5, 20000)
    err = quantize(v, 0.1) - v
    assert np.abs(err).max() <= 0.05 + 1e-12  # within half a step
    assert abs(err.mean()) < 3 * 0.1 / np.sqrt(12 * len(v))  # unbiased: uniform error of variance step²/12
    np.testing.assert_array_equal(quantize(v, 0.0), v)


def test_each_sensor_has_its_own_noise_stream():
    draws = {kind: sample_generator(11, kind, 5).normal(size=4) for kind in SensorKind}
    for a in SensorKind:
        np.testing.assert_array_equal(sample_generator(11, a, 5).normal(size=4), draws[a])  # reproducible
        for b in SensorKind:
            if a is not b:
                assert not np.array_equal(draws[a], draws[b]), (a, b)
    assert not np.array_equal(sample_generator(11, SensorKind.IMU, 6).normal(size=4), draws[SensorKind.IMU])
    assert not np.array_equal(sample_generator(12, SensorKind.IMU, 5).normal(size=4), draws[SensorKind.IMU])
