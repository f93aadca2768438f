"""Property-based tests of the random streams: every sensor, the gyro bias and each direction of the
link draw from their own stream of the seed; streams of different components (or seeds) are neither
identical nor correlated, and one component's seed does not change another component's draws.

Correlations are checked against the sampling spread of independent draws: for n pairs the sample
correlation of independent variables has a standard deviation of about 1/√n, so |r| < 5/√n."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.sensing.link import LinkSettings, packet_fate
from tiltrotor_drake.sensing.sensors import (
    BIAS_STREAM,
    ImuModel,
    MotionCaptureModel,
    SensorKind,
    sample_generator,
)
from tiltrotor_drake.systems.link import Capture, LinkSystem
from tiltrotor_drake.systems.sensors import SampledSensor

PROPERTY = settings(max_examples=12, deadline=None, derandomize=True, database=None)

#: Scenario seeds (Scenario.seed accepts 0 … 2⁶³ − 1).
seeds = st.integers(min_value=0, max_value=2**63 - 1)
#: A link with a uniform delay: delay = jitter·U(0, 1), so the delays are the stream's uniform draws.
UNIFORM_DELAY = LinkSettings(period=0.012, jitter=1.0, timeout=0.003)


def _uncorrelated(a: np.ndarray, b: np.ndarray) -> bool:
    return abs(float(np.corrcoef(a, b)[0, 1])) < 5.0 / math.sqrt(len(a))


def _delays(seed: int, stream: int, n: int) -> np.ndarray:
    return np.array([packet_fate(UNIFORM_DELAY, seed, stream, k, False).delay for k in range(n)])


@PROPERTY
@given(seeds, st.sampled_from(list(SensorKind)), st.integers(0, 10**6),
       st.one_of(st.integers(1, 2**31 - 1).map(lambda k: k * 2**32), st.integers(1, 2**40)))
def test_distinct_seeds_draw_distinct_sensor_noise(seed, kind, sample, shift):
    """Two different scenario seeds (among them seeds 2³²·k apart) never share a sensor's noise."""
    other = (seed + shift) % 2**63
    a = sample_generator(seed, kind, sample).normal(size=4)
    b = sample_generator(other, kind, sample).normal(size=4)
    assert other == seed or not np.array_equal(a, b)
    np.testing.assert_array_equal(sample_generator(seed, kind, sample).normal(size=4), a)  # and reproducible


@PROPERTY
@given(seeds, st.integers(0, 1), st.integers(0, 10**6),
       st.one_of(st.integers(1, 2**31 - 1).map(lambda k: k * 2**32), st.integers(1, 2**40)))
def test_distinct_seeds_draw_distinct_packets(seed, stream, k, shift):
    other = (seed + shift) % 2**63
    a = packet_fate(UNIFORM_DELAY, seed, stream, k, False).delay
    b = packet_fate(UNIFORM_DELAY, other, stream, k, False).delay
    assert other == seed or a != b


@PROPERTY
@given(seeds)
def test_the_two_link_directions_draw_uncorrelated_packets(seed):
    """The sensor (stream 0) and control (stream 1) directions of one run: packet by packet, uncorrelated."""
    n = 600
    sensors, control = _delays(seed, 0, n), _delays(seed, 1, n)
    assert not np.array_equal(sensors, control)
    assert _uncorrelated(sensors, control)
    assert _uncorrelated(sensors[1:], sensors[:-1])  # nor is one direction correlated with its own next packet


@PROPERTY
@given(st.integers(0, 2**62), st.integers(0, 5000))
def test_gyro_bias_is_uncorrelated_with_the_imu_noise(first_seed, sample):
    """Over many seeds, the bias draw of each seed is uncorrelated with the IMU's noise of any sample, and the
    biases of neighbouring seeds with each other."""
    n = 300
    model = ImuModel(gyro_bias_std=1.0)
    bias = np.array([model.biases(first_seed + i) for i in range(n)])
    for k in sorted({0, sample}):  # the first sample and any other
        noise = np.array([sample_generator(first_seed + i, SensorKind.IMU, k).normal(0.0, 1.0, 6) for i in range(n)])
        for axis in range(3):
            for channel in range(6):  # the attitude noise (0–2) and the gyro noise (3–5) of that sample
                assert _uncorrelated(bias[:, axis], noise[:, channel]), (k, axis, channel)
    for axis in range(3):
        assert _uncorrelated(bias[1:, axis], bias[:-1, axis])
    assert not np.array_equal(model.biases(first_seed), sample_generator(first_seed, SensorKind.IMU, BIAS_STREAM - 1)
                              .normal(0.0, 1.0, 3))


@PROPERTY
@given(seeds, st.sampled_from(list(SensorKind)), st.sampled_from(list(SensorKind)))
def test_two_sensors_of_one_seed_draw_uncorrelated_noise(seed, a, b):
    n = 400
    first = np.array([sample_generator(seed, a, k).normal() for k in range(n)])
    second = np.array([sample_generator(seed, b, k).normal() for k in range(n)])
    if a is b:
        np.testing.assert_array_equal(first, second)
    else:
        assert _uncorrelated(first, second), (a, b)


def _run_two_sensors_and_two_links(imu_seed: int, position_seed: int, sensor_link_seed: int, control_link_seed: int):
    """An IMU, a motion-capture sensor and two lossy links fed by constants, 0.3 s: their logs."""
    eq = hover_equilibrium()
    x = eq.state((0.3, -0.2, 1.5))
    x[13:16] = [0.1, -0.2, 0.05]  # body rates the gyro sees
    lossy = LinkSettings(loss_probability=0.3, latency=0.001, jitter=0.003, timeout=0.003)
    builder = DiagramBuilder()
    state = builder.AddSystem(ConstantVectorSource(x))
    command = builder.AddSystem(ConstantVectorSource(eq.u))
    imu = builder.AddSystem(SampledSensor(ImuModel(), seed=imu_seed))
    position = builder.AddSystem(SampledSensor(MotionCaptureModel(), seed=position_seed))
    sensor_link = builder.AddSystem(LinkSystem(20, lossy, initial=x, capture=Capture.AT_SEND, seed=sensor_link_seed,
                                               stream=0))
    control_link = builder.AddSystem(LinkSystem(4, lossy, initial=eq.u, capture=Capture.HELD, seed=control_link_seed,
                                                stream=1))
    for sensor in (imu, position):
        builder.Connect(state.get_output_port(), sensor.get_state_input_port())
    builder.Connect(state.get_output_port(), sensor_link.get_link_input_port())
    builder.Connect(command.get_output_port(), control_link.get_link_input_port())
    logs = [LogVectorOutput(imu.get_measurement_output_port(), builder, 0.004),
            LogVectorOutput(position.get_measurement_output_port(), builder, 0.004),
            LogVectorOutput(sensor_link.GetOutputPort("counters"), builder, 0.012),
            LogVectorOutput(control_link.GetOutputPort("counters"), builder, 0.012)]
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.3)
    context = simulator.get_context()
    return [log.FindLog(context).data().copy() for log in logs]


@settings(max_examples=6, deadline=None, derandomize=True, database=None)
@given(st.integers(0, 2**40), st.integers(0, 2**40), st.integers(0, 2**40), st.integers(0, 2**40))
def test_changing_one_components_seed_leaves_the_others_draws_unchanged(a, b, c, d):
    """Reseed the motion-capture sensor and the control link (and disturb numpy's global generator): the
    IMU's samples and the sensor link's packets stay bit for bit the same; the reseeded ones change."""
    imu, position, sensor_link, control_link = _run_two_sensors_and_two_links(a, b, c, d)
    np.random.seed(b % 2**32)
    np.random.normal(size=17)  # nothing may draw from the global generator
    imu2, position2, sensor_link2, control_link2 = _run_two_sensors_and_two_links(a, b + 1, c, d + 1)
    np.testing.assert_array_equal(imu2, imu)
    np.testing.assert_array_equal(sensor_link2, sensor_link)
    assert not np.array_equal(position2, position)
    assert not np.array_equal(control_link2, control_link)
    sent, received = sensor_link[0, -1], sensor_link[1, -1]
    assert sent == control_link[0, -1] >= 24 and received < sent  # packets were lost: the draws mattered
