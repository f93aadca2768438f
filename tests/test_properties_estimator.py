"""Property-based tests of the estimator's convergence: with exact sensors (no noise, the gyro with a
constant bias) and a vehicle at rest, the estimate reaches the truth from any initial error in a box.

The filters are tuned to the default (noisy) sensors, so they do not simply copy the exact samples:
what is checked is that the error dies out — the attitude filter learns the gyro bias, the vehicle
filter recovers from a first sample of every sensor that is wrong."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.sensing.estimation import (
    AttitudeFilterSettings,
    Measurements,
    attitude_initial,
    attitude_predict,
    kalman_update,
)
from tiltrotor_drake.sensing.sensors import (
    CameraModel,
    EncoderModel,
    ImuModel,
    MotionCaptureModel,
    SonarModel,
    next_sample,
)
from tiltrotor_drake.systems.config import EstimatorConfig, SensorSuite
from tiltrotor_drake.systems.sensor_loop import SENSOR_NAMES, make_estimator


def _vector(n: int, bound: float):
    return st.lists(st.floats(min_value=-bound, max_value=bound), min_size=n, max_size=n).map(np.array)


biases = _vector(3, 0.05)  # [rad/s], five times the default bias spread


@settings(max_examples=3, deadline=None, derandomize=True, database=None)
@given(_vector(2, 0.5), st.floats(-math.pi, math.pi), _vector(3, 0.3), biases)
@example(tilt=np.array([0.45, -0.4]), yaw=-3.0, initial_error=np.array([0.3, -0.3, 0.3]),
         bias=np.array([-0.05, 0.05, 0.04]))
def test_attitude_filter_converges_to_the_attitude_and_the_gyro_bias(tilt, yaw, initial_error, bias):
    """At rest at attitude η, the IMU reads η exactly and ω = b; from η̂(0) = η + δ and b̂(0) = 0, after 5 s
    |η̂ − η| and |b̂ − b| are below 1e-3 (from errors of up to 0.3 rad and 0.05 rad/s), and still shrinking."""
    s = AttitudeFilterSettings()  # tuned to the default IMU noise
    eta = np.array([tilt[0], tilt[1], yaw])
    x, P = attitude_initial(eta + initial_error, s)
    history = []
    for k in range(1250):  # 5 s at 250 Hz
        x, P = attitude_predict(x, P, bias, 0.004, s)
        x, P = kalman_update(x, P, [0, 1, 2], eta, s.attitude_std**2)
        if k in (624, 1249):
            history.append(max(np.abs(x[:3] - eta).max(), np.abs(x[3:] - bias).max()))
    assert history[1] < 1e-3
    assert history[1] < 0.8 * history[0] or history[1] < 1e-9


EXACT = {"imu": ImuModel(attitude_std=0.0, gyro_std=0.0, gyro_bias_std=0.0), "sonar": SonarModel(noise_std=0.0),
         "position": MotionCaptureModel(noise_std=0.0), "encoders": EncoderModel(resolution=0.0, velocity_std=0.0),
         "camera": CameraModel(noise_px=0.0, quantize=False)}
EQ = hover_equilibrium()
ESTIMATOR = make_estimator(SensorSuite(), EstimatorConfig(), EQ)  # tuned to the default, noisy sensors

#: The first sample's error: position [m], attitude, rotor tilts, load angles [rad].
glitches = st.tuples(_vector(3, 0.2), _vector(3, 0.1), _vector(2, 0.1), _vector(2, 0.1)).map(
    lambda p: np.concatenate([p[0], p[1], p[2], p[3], np.zeros(10)]))


@settings(max_examples=2, deadline=None, derandomize=True, database=None)
@given(_vector(2, 1.0), st.floats(-math.pi, math.pi), glitches, biases)
@example(position=np.array([0.6, -0.4]), yaw=2.5, bias=np.array([0.04, -0.05, 0.03]),
         glitch=np.r_[0.2, -0.15, 0.1, 0.1, -0.08, 0.1, 0.1, -0.1, 0.1, -0.1, np.zeros(10)])  # every error near its bound
def test_vehicle_estimate_recovers_from_a_wrong_first_sample_of_every_sensor(position, yaw, glitch, bias):
    """Hover at rest, exact sensors at their own rates (gyro biased); every sensor's first sample is off by up to
    0.2 m / 0.1 rad. After 2 s the positions and vehicle angles are within 5 mm / 5 mrad, the load angles within
    20 mrad, the body rates (which carry the bias) within 5 mrad/s, and the other rates within 0.2 (from a start
    that moves them by up to ~1 m/s)."""
    x = EQ.state((position[0], position[1], 1.5))
    x[5] = yaw
    rates = ESTIMATOR.settings.rates
    period = ESTIMATOR.settings.period
    memory = ESTIMATOR.initial_memory()
    last = {name: None for name in SENSOR_NAMES}
    index = {name: -1 for name in SENSOR_NAMES}
    rng = np.random.default_rng(0)  # the exact models draw nothing that matters (every noise is 0)
    for tick in range(500):  # 2 s at 250 Hz
        t = tick * period
        for name, rate in zip(SENSOR_NAMES, rates):
            k = math.floor(t * rate + 1e-9)
            if k != index[name]:
                seen = x + glitch if k == 0 else x
                last[name] = next_sample(EXACT[name], seen, last[name], rng, bias if name == "imu" else np.zeros(0))
                index[name] = k
        meas = Measurements(**{name: np.append(last[name], index[name]) for name in SENSOR_NAMES})
        memory = ESTIMATOR.step(memory, meas, EQ.u, t)
    error = np.abs(ESTIMATOR.estimate(memory) - x)
    assert error[0:8].max() < 5e-3, error[0:8]
    assert error[8:10].max() < 2e-2, error[8:10]  # the load angles, seen at 10 Hz only, settle slowest
    assert error[13:16].max() < 5e-3, error[13:16]
    assert max(error[10:13].max(), error[16:20].max()) < 0.2, error[10:20]
