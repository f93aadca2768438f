"""Sensors: sampling rates (zero-order hold), noise statistics against the configured values,
reproducibility, the encoders' 5 Hz low-pass and the camera's pixel quantization."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.sensing.sensors import (
    CameraModel,
    EncoderModel,
    ImuModel,
    MotionCaptureModel,
    SonarModel,
    camera_angles,
    camera_pixels,
    lowpass_gain,
    next_sample,
    sample_generator,
)
from tiltrotor_drake.systems.sensors import SampledSensor


def _state(params) -> np.ndarray:
    x = hover_equilibrium(params).state((1.0, -2.0, 3.0))
    x[8:10] += [0.05, -0.08]
    x[10:20] = np.linspace(-0.3, 0.3, 10)
    return x


def _simulate(dut: SampledSensor, x: np.ndarray, duration: float, log_period: float):
    builder = DiagramBuilder()
    builder.AddSystem(dut)
    source = builder.AddSystem(ConstantVectorSource(x))
    builder.Connect(source.get_output_port(), dut.get_state_input_port())
    logger = LogVectorOutput(dut.get_measurement_output_port(), builder, log_period)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(duration)
    return logger.FindLog(simulator.get_context()), simulator, diagram


@pytest.mark.parametrize("rate_hz", [200.0, 1.0 / 0.012, 10.0])
def test_sampled_sensor_updates_at_its_rate_and_holds(params, rate_hz):
    dut = SampledSensor(ImuModel(rate_hz=rate_hz), seed=3)
    log, _, _ = _simulate(dut, _state(params), duration=0.5, log_period=0.001)
    index = log.data()[-1]
    times = log.sample_times()
    # Sample k is taken at k / rate and held; a logger publishing at the same instant sees the value
    # before that instant's update (Drake's event order), so the index is ceil(t·rate) − 1 (and 0 at t = 0).
    expected = np.maximum(0.0, np.ceil(times * rate_hz - 1e-9) - 1.0)
    np.testing.assert_array_equal(index, expected)
    # Between samples the output is held: it changes only where the index changes.
    changed = np.any(np.diff(log.data()[:-1], axis=1) != 0.0, axis=0)
    np.testing.assert_array_equal(changed, np.diff(index) != 0)


def test_noise_statistics_match_the_configured_values(params):
    x = _state(params)
    model = ImuModel(attitude_std=0.02, gyro_std=0.03, gyro_bias_std=0.0)
    samples = np.array([model.value(x, sample_generator(5, model.kind, k), np.zeros(3)) for k in range(4000)])
    W = np.array([[1, 0, -math.sin(x[4])], [0, math.cos(x[3]), math.sin(x[3]) * math.cos(x[4])],
                  [0, -math.sin(x[3]), math.cos(x[3]) * math.cos(x[4])]])
    truth = np.concatenate([x[3:6], W @ x[13:16]])
    err = samples - truth
    np.testing.assert_allclose(err.mean(axis=0), 0.0, atol=4 * 0.03 / math.sqrt(4000))
    np.testing.assert_allclose(err[:, :3].std(axis=0), 0.02, rtol=0.06)
    np.testing.assert_allclose(err[:, 3:].std(axis=0), 0.03, rtol=0.06)
    for m, std in ((SonarModel(noise_std=0.015), 0.015), (MotionCaptureModel(noise_std=0.001), 0.001)):
        ys = np.array([m.value(x, sample_generator(1, m.kind, k), np.zeros(0)) for k in range(4000)])
        truth = x[[2]] if isinstance(m, SonarModel) else x[0:3]
        np.testing.assert_allclose((ys - truth).std(axis=0), std, rtol=0.06)


def test_gyro_bias_is_constant_per_seed_with_the_configured_spread(params):
    model = ImuModel(gyro_bias_std=0.01)
    biases = np.array([model.biases(seed) for seed in range(600)])
    np.testing.assert_allclose(biases.std(axis=0), 0.01, rtol=0.12)
    np.testing.assert_array_equal(model.biases(7), model.biases(7))
    # The bias is what a noise-free gyro reads on top of the truth, at every sample.
    dut = SampledSensor(ImuModel(rate_hz=100.0, attitude_std=0.0, gyro_std=0.0, gyro_bias_std=0.01), seed=7)
    x = _state(params)
    x[13:16] = 0.0
    log, _, _ = _simulate(dut, x, duration=0.1, log_period=0.01)
    np.testing.assert_allclose(log.data()[3:6].T, np.tile(model.biases(7), (log.data().shape[1], 1)), atol=1e-15)


def test_runs_are_reproducible_and_seeds_differ(params):
    x = _state(params)
    a, sim_a, diagram = _simulate(SampledSensor(MotionCaptureModel(), seed=11), x, 0.2, 0.01)
    b, _, _ = _simulate(SampledSensor(MotionCaptureModel(), seed=11), x, 0.2, 0.01)
    c, _, _ = _simulate(SampledSensor(MotionCaptureModel(), seed=12), x, 0.2, 0.01)
    np.testing.assert_array_equal(a.data(), b.data())
    assert np.abs(a.data()[:3] - c.data()[:3]).max() > 1e-5
    # A fresh context on the same system replays the same samples (nothing random lives on self).
    context = diagram.CreateDefaultContext()
    sim2 = Simulator(diagram, context)
    first = a.data()[:, -1].copy()
    sim2.AdvanceTo(0.2)
    sensor = [s for s in diagram.GetSystems() if isinstance(s, SampledSensor)][0]
    np.testing.assert_array_equal(sensor.get_measurement_output_port().Eval(sensor.GetMyContextFromRoot(context)), first)


def test_encoder_velocity_is_a_5hz_first_order_low_pass(params):
    model = EncoderModel(resolution=0.0, velocity_std=0.0, lowpass_hz=5.0)
    x = _state(params)
    previous = None
    out = []
    for k in range(60):
        previous = next_sample(model, x, previous, sample_generator(0, model.kind, k), np.zeros(0))
        out.append(previous[2:4])
    out = np.array(out)
    k = lowpass_gain(5.0, 0.012)
    n = np.arange(1, 61)[:, None]
    np.testing.assert_allclose(out, (1 - (1 - k) ** n) * x[16:18], rtol=1e-12)
    # Time constant 1/(2π·5 Hz) ≈ 31.8 ms: after ~3 samples (36 ms) the step is at 1 − e^(−36/31.8) ≈ 68 %.
    assert abs(out[2, 0] / x[16] - (1 - math.exp(-2 * math.pi * 5 * 0.036))) < 1e-12
    # The velocity noise is attenuated by the filter: var ratio k / (2 − k).
    noisy = EncoderModel(resolution=0.0, velocity_std=0.1, lowpass_hz=5.0)
    previous, vs = None, []
    for j in range(6000):
        previous = next_sample(noisy, x, previous, sample_generator(1, noisy.kind, j), np.zeros(0))
        vs.append(previous[2] - x[16])
    np.testing.assert_allclose(np.std(vs[100:]), 0.1 * math.sqrt(k / (2 - k)), rtol=0.1)


def test_camera_quantizes_to_whole_pixels_and_inverts_the_projection():
    gamma = np.array([0.031, -0.047])
    np.testing.assert_allclose(camera_angles(camera_pixels(gamma, 600.0), 600.0), gamma, atol=1e-15)
    model = CameraModel(focal_px=600.0, noise_px=0.4, quantize=True)
    x = np.zeros(20)
    x[8:10] = gamma
    for k in range(50):
        y = model.value(x, sample_generator(2, model.kind, k), np.zeros(0))
        pixels = camera_pixels(y, 600.0)
        np.testing.assert_allclose(pixels, np.round(pixels), atol=1e-9)
        assert np.abs(y - gamma).max() < (0.5 + 5 * 0.4) / 600.0


def test_continuous_sensor_reads_the_truth_and_its_derivative(params):
    x = _state(params)
    dut = SampledSensor(CameraModel(rate_hz=math.inf, noise_px=0.0, quantize=False))
    context = dut.CreateDefaultContext()
    dut.get_state_input_port().FixValue(context, x)
    y = dut.get_measurement_output_port().Eval(context)
    np.testing.assert_allclose(y[:2], x[8:10], atol=1e-15)
    np.testing.assert_array_equal(y[2:4], x[18:20])
    assert y[-1] == -1.0


@pytest.mark.parametrize("bad, match", [
    (lambda: ImuModel(rate_hz=0.0), "imu.rate_hz"),
    (lambda: SonarModel(noise_std=-1.0), "sonar.noise_std"),
    (lambda: CameraModel(focal_px=0.0), "camera.focal_px"),
    (lambda: EncoderModel(lowpass_hz=0.0), "encoders.lowpass_hz"),
])
def test_bad_sensor_settings_name_the_field(bad, match):
    with pytest.raises(ValueError, match=match):
        bad()
