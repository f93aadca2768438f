"""Targeted regression tests for slips in the sensing layer: independence of the random streams (the two
link directions, a packet's loss and its delay, the IMU's constant bias and its per-sample noise, the
sensors of one seed) and the estimator's removal of the gyro bias with a biased but otherwise exact IMU.

Expectations come from theory: independent Bernoulli sequences agree on p² + (1 − p)² of the packets,
independent loss and delay give p + (1 − p)·P(late) timeouts, independent normals are uncorrelated, and
with exact attitude and exact rates but for a constant bias the estimated Euler rates are W⁻¹(ω_m − b) = η̇.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tiltrotor_drake.sensing.link import LinkSettings, packet_fate
from tiltrotor_drake.sensing.sensors import ImuModel, MotionCaptureModel, SensorKind, SonarModel, sample_generator

# ----------------------------------------------------------------------------- the two link directions
LOSS = 0.3


def _link_losses(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-packet loss indicators (sensor link, control link) of a 1.2 s LQR hover with a lossy link."""
    from tiltrotor_drake.experiments.scenarios import scenario_from_dict
    from tiltrotor_drake.experiments.simulate import run_scenario

    s = scenario_from_dict({"duration": 1.2, "seed": seed, "trajectory": {"hover": {"position": [0, 0, 1]}},
                            "link": {"enabled": True, "loss_probability": LOSS}})
    results = run_scenario(s)
    assert results.status == "ok", results.reason
    f = results.frame
    assert f["link_sensors_sent"].iloc[-1] == f["link_control_sent"].iloc[-1] == 100
    return np.diff(f["link_sensors_lost"].to_numpy()), np.diff(f["link_control_lost"].to_numpy())


def test_the_two_link_directions_lose_independent_packets():
    """Independent directions agree on p² + (1 − p)² = 58 % of the packets (sd 5 %); one shared stream on all."""
    sensors, control = _link_losses(seed=3)
    assert len(sensors) == len(control) == 100
    for lost in (sensors, control):
        assert set(np.unique(lost)) <= {0.0, 1.0}
        assert 10 <= lost.sum() <= 50  # Binomial(100, 0.3): 30 ± 4.6
    agree = float(np.mean(sensors == control))
    assert agree < 0.8, agree
    # and another seed draws other packets (the seed is part of the stream)
    other, _ = _link_losses(seed=4)
    assert np.mean(other == sensors) < 0.8


def test_a_packets_loss_and_delay_are_independent_draws():
    """Loss p = 0.5 and a delay uniform over twice the timeout (late with probability 0.5): a packet times out
    with probability p + (1 − p)·0.5 = 0.75, and the received packets' delays stay uniform on [0, timeout]."""
    settings = LinkSettings(period=0.012, loss_probability=0.5, latency=0.0, jitter=0.006, timeout=0.003)
    fates = [packet_fate(settings, 11, 0, k, False) for k in range(4000)]
    lost = np.array([f.lost for f in fates])
    received = np.array([f.received for f in fates])
    delays = np.array([f.delay for f in fates])
    assert abs(lost.mean() - 0.5) < 0.04  # sd 0.008
    assert abs((~received).mean() - 0.75) < 0.03  # sd 0.007
    late = delays > settings.timeout
    assert abs(late[lost].mean() - 0.5) < 0.05 and abs(late[~lost].mean() - 0.5) < 0.05
    got = delays[received]
    assert abs(got.mean() - 0.0015) < 1e-4  # uniform on [0, 3 ms]: mean 1.5 ms (sd 0.03 ms)


# ----------------------------------------------------------------------------- the IMU's bias and its noise
def _imu_noise(seed: int, k: int) -> np.ndarray:
    """The 6 standard normals of IMU sample k (attitude, gyro) of ``seed``: its reading at rest with unit stds."""
    model = ImuModel(attitude_std=1.0, gyro_std=1.0, gyro_bias_std=1.0)
    return model.value(np.zeros(20), sample_generator(seed, SensorKind.IMU, k), np.zeros(3))


def test_the_imu_bias_is_not_drawn_from_any_samples_noise():
    model = ImuModel(gyro_bias_std=1.0)
    for seed in (0, 7, 123):
        b = model.biases(seed)
        for k in range(0, 64):
            noise = _imu_noise(seed, k)
            assert not np.allclose(b, noise[:3]) and not np.allclose(b, noise[3:]), (seed, k)


def test_the_imu_bias_is_uncorrelated_with_the_noise_of_the_first_samples():
    """Over 400 seeds the bias and the noise of samples 0 and 1 are uncorrelated (|r| < 0.2, 4 sd)."""
    seeds = range(400)
    bias = np.array([ImuModel(gyro_bias_std=1.0).biases(s) for s in seeds])
    for k in (0, 1):
        noise = np.array([_imu_noise(s, k) for s in seeds])
        for i in range(3):
            for j in range(6):
                r = np.corrcoef(bias[:, i], noise[:, j])[0, 1]
                assert abs(r) < 0.2, (k, i, j, r)


def test_the_sensors_of_one_seed_draw_independent_noise():
    """Sonar, motion capture and the IMU share the run's seed but not their noise: the first normal of each
    sample differs between the sensors, and between consecutive samples."""
    x = np.zeros(20)
    sonar = np.array([SonarModel(noise_std=1.0).value(x, sample_generator(5, SensorKind.SONAR, k), np.zeros(0))[0]
                      for k in range(200)])
    mocap = np.array([MotionCaptureModel(noise_std=1.0).value(x, sample_generator(5, SensorKind.MOTION_CAPTURE, k),
                                                              np.zeros(0))[0] for k in range(200)])
    imu = np.array([_imu_noise(5, k)[0] for k in range(200)])
    for a, b in ((sonar, mocap), (sonar, imu), (mocap, imu)):
        assert abs(np.corrcoef(a, b)[0, 1]) < 0.3  # 200 pairs: sd 0.07
    assert abs(np.corrcoef(sonar[:-1], sonar[1:])[0, 1]) < 0.3
    assert np.std(sonar) == pytest.approx(1.0, abs=0.2)


# ----------------------------------------------------------------------------- gyro-bias removal
BIAS = np.array([0.02, -0.015, 0.01])
YAW_RATE = 0.4
#: Every sensor exact; the IMU's gyro carries the constant bias BIAS (default rates: IMU 250 Hz, ...).
EXACT = {"enabled": True, "imu": {"attitude_std": 0.0, "gyro_std": 0.0, "gyro_bias_std": 0.02},
         "sonar": {"noise_std": 0.0}, "position": {"noise_std": 0.0},
         "encoders": {"resolution": 0.0, "velocity_std": 0.0}, "camera": {"noise_px": 0.0, "quantize": False}}


def _truth(t: float, eq) -> np.ndarray:
    """Tilted (φ = 0.12, θ = −0.08 rad) and turning at a constant yaw rate: η̇ = (0, 0, YAW_RATE), so that
    ω = W(η)·η̇ is constant and W is not the identity."""
    x = eq.state([0.0, 0.0, 1.0])
    x[3], x[4], x[5] = 0.12, -0.08, 0.3 + YAW_RATE * t
    x[15] = YAW_RATE
    return x


def test_the_estimator_removes_the_gyro_bias_of_an_otherwise_exact_imu():
    from tiltrotor_drake.experiments.diagram_config import closed_loop_config
    from tiltrotor_drake.experiments.scenarios import scenario_from_dict
    from tiltrotor_drake.model import dynamics
    from tiltrotor_drake.model.equilibrium import hover_equilibrium
    from tiltrotor_drake.sensing.estimation import Measurements
    from tiltrotor_drake.sensing.sensors import next_sample
    from tiltrotor_drake.systems.sensor_loop import make_estimator, sensor_models

    loop = closed_loop_config(scenario_from_dict({"sensors": EXACT})).sensor_loop
    eq = hover_equilibrium()
    est = make_estimator(loop.sensors, loop.estimator, eq)
    models = sensor_models(loop.sensors)
    period = est.settings.period
    last = {n: None for n in models}
    index = {n: -1 for n in models}
    memory = est.initial_memory()
    # The biased gyro reads ω_m = W(η)·η̇ + b; uncorrected, the Euler rates would be off by W⁻¹b.
    eta = _truth(0.0, eq)[3:6]
    W = np.array(dynamics.euler_rate_matrix(eta[0], eta[1], dynamics.trig_for(float(eta[0]))), dtype=float)
    assert np.abs(np.linalg.solve(W, BIAS)).max() > 0.015
    worst = 0.0
    for tick in range(int(1.0 / period) + 1):
        t = tick * period
        for name, model in models.items():  # each sensor's latest sample, taken at its own rate
            k = int(math.floor(t * model.rate_hz + 1e-9))
            if k != index[name]:
                bias = BIAS if name == "imu" else np.zeros(0)
                last[name] = next_sample(model, _truth(k / model.rate_hz, eq), last[name],
                                         sample_generator(0, model.kind, k), bias)
                index[name] = k
        memory = est.step(memory, Measurements(**{n: np.append(last[n], float(index[n])) for n in models}),
                          eq.u, t)
        if t >= 0.1:
            x_hat, x = est.estimate(memory), _truth(t, eq)
            worst = max(worst, float(np.abs(x_hat[13:16] - x[13:16]).max()))
            d = x_hat[3:6] - x[3:6]
            assert np.abs(np.arctan2(np.sin(d), np.cos(d))).max() < 1e-6, t
    assert worst < 1e-6, worst  # measured ~1e-10: exact attitude, bias learned
