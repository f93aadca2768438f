"""Wiring of the sensors, the estimator and the link into the closed loop (used by ``diagrams.py``).

::

    plant ─► IMU, sonar, mocap, encoders, camera ─► estimator ─► [link] ─► controller ─► [link] ─► saturation

Only what the scenario enables is added; with everything off the loop is unchanged.
The functions here build the math objects from a :class:`~tiltrotor_drake.experiments.scenarios.Scenario`
and connect the systems; the physics is in :mod:`tiltrotor_drake.sensing.sensors`,
:mod:`tiltrotor_drake.sensing.estimation` and :mod:`tiltrotor_drake.sensing.link`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from pydrake.systems.framework import DiagramBuilder, InputPort, OutputPort
from pydrake.systems.primitives import LogVectorOutput

from tiltrotor_drake.control.linearization import linearize
from tiltrotor_drake.model.dynamics import mass_matrix
from tiltrotor_drake.model.equilibrium import Equilibrium
from tiltrotor_drake.model.params import STATE_NAMES
from tiltrotor_drake.sensing.estimation import (
    AttitudeFilterSettings,
    LinearVehicleModel,
    StateEstimator,
    StateEstimatorSettings,
    camera_angle_variance,
)
from tiltrotor_drake.sensing.link import LinkDirection, LinkLossModel, LinkSettings, LossModel
from tiltrotor_drake.sensing.sensors import CameraModel, EncoderModel, ImuModel, MotionCaptureModel, SonarModel
from tiltrotor_drake.systems.estimators import StateEstimatorSystem
from tiltrotor_drake.systems.link import COUNTER_NAMES, Capture, LinkSystem
from tiltrotor_drake.systems.sensors import SampledSensor

if TYPE_CHECKING:  # the schema is a layer above; only its attributes are read here
    from tiltrotor_drake.experiments.scenarios import Scenario

#: Link noise streams (the two directions of one run draw independent packets).
SENSOR_LINK_STREAM, CONTROL_LINK_STREAM = 0, 1


def sensor_models(scenario: Scenario) -> dict[str, Any]:
    """The five sensor models of ``scenario``, keyed like the estimator's inputs."""
    s = scenario.sensors
    return {
        "imu": ImuModel(s.imu.rate_hz, s.imu.attitude_std, s.imu.gyro_std, s.imu.gyro_bias_std),
        "sonar": SonarModel(s.sonar.rate_hz, s.sonar.noise_std, s.sonar.resolution),
        "position": MotionCaptureModel(s.position.rate_hz, s.position.noise_std),
        "encoders": EncoderModel(s.encoders.rate_hz, s.encoders.resolution, s.encoders.velocity_std,
                                 s.encoders.lowpass_hz),
        "camera": CameraModel(s.camera.rate_hz, s.camera.focal_px, s.camera.noise_px, s.camera.quantize),
    }


def make_estimator(scenario: Scenario, equilibrium: Equilibrium) -> StateEstimator:
    """The estimator of ``scenario``, tuned to its sensors' noise model, with the hover pendulum model."""
    s, e = scenario.sensors, scenario.estimation
    period = scenario.estimator_period()
    attitude = AttitudeFilterSettings(
        attitude_std=s.imu.attitude_std, gyro_std=s.imu.gyro_std,
        gyro_rate=s.imu.rate_hz if math.isfinite(s.imu.rate_hz) else math.inf,
        bias_std=s.imu.gyro_bias_std, bias_walk=e.gyro_bias_walk if s.imu.gyro_bias_std > 0 else 0.0,
    )
    psd = [e.acceleration_psd] * 3 + [e.angular_acceleration_psd] * 3 + [e.servo_acceleration_psd] * 2 \
        + [e.load_acceleration_psd] * 2
    walk = [e.disturbance_walk] * 3 + [e.angular_disturbance_walk] * 5 + [e.load_disturbance_walk] * 2
    sonar_var = s.sonar.noise_std**2 + s.sonar.resolution**2 / 12.0
    settings = StateEstimatorSettings(
        period=period, attitude=attitude, position_std=s.position.noise_std, sonar_std=math.sqrt(sonar_var),
        encoder_std=s.encoders.resolution / math.sqrt(12.0),
        camera_var=camera_angle_variance(s.camera.focal_px, s.camera.noise_px, s.camera.quantize),
        acceleration_psd=tuple(psd), disturbance_walk=tuple(walk),
        continuous=tuple(math.isinf(getattr(s, n).rate_hz) for n in ("imu", "sonar", "position", "encoders", "camera")),
        rates=tuple(getattr(s, n).rate_hz for n in ("imu", "sonar", "position", "encoders", "camera")),
    )
    params = scenario.nominal_params()
    A, B = linearize(equilibrium.state(), equilibrium.u, params)
    M_inv = np.linalg.inv(np.asarray(mass_matrix(equilibrium.q(), params), dtype=float))
    return StateEstimator(settings, LinearVehicleModel.build(A, B, M_inv, equilibrium, period, psd, walk))


def link_settings(scenario: Scenario) -> LinkSettings:
    """The :class:`~tiltrotor_drake.sensing.link.LinkSettings` of ``scenario.link``."""
    k = scenario.link
    model = LossModel.GILBERT_ELLIOTT if scenario.link_loss_model() is LinkLossModel.GILBERT_ELLIOTT else LossModel.BERNOULLI
    return LinkSettings(period=scenario.link_period(), loss_probability=k.loss_probability, loss_model=model,
                        burst_length=k.burst_length, latency=k.latency, jitter=k.jitter, timeout=k.timeout)


@dataclass
class SensorLoop:
    """What :func:`AddSensorLoop` added: the port the controller's ``state`` input takes, the port the
    saturation takes, the estimator's ``control`` input (to be connected by the caller to the input
    applied to the plant, which the onboard board knows), the systems, and the loggers' (handle key,
    column names)."""

    state: OutputPort
    command: OutputPort
    estimator_control: InputPort | None = None
    systems: dict[str, Any] = field(default_factory=dict)
    loggers: dict[str, tuple[Any, list[str]]] = field(default_factory=dict)


def AddSensorLoop(
    builder: DiagramBuilder, scenario: Scenario, plant_state: OutputPort, command: OutputPort,
    initial_state: NDArray[np.float64], equilibrium: Equilibrium, log_period: float,
) -> SensorLoop:
    """Add the sensors, the estimator and the links that ``scenario`` enables; log their signals.

    The returned loop's ``loggers`` maps ``estimate``, ``camera``, ``link_<direction>`` to
    (logger, column names) for the Results frame: ``<state>_est``, ``gamma_1_cam``,
    ``gamma_2_cam``, …, ``link_<direction>_<counter>``.
    """
    loop = SensorLoop(state=plant_state, command=command)
    estimate = None
    if scenario.sensors.enabled:
        models = sensor_models(scenario)
        estimator = builder.AddNamedSystem("estimator", StateEstimatorSystem(make_estimator(scenario, equilibrium)))
        for name, model in models.items():
            sensor = builder.AddNamedSystem(f"{name}_sensor", SampledSensor(model, seed=scenario.seed))
            builder.Connect(plant_state, sensor.get_state_input_port())
            builder.Connect(sensor.get_measurement_output_port(), estimator.GetInputPort(name))
            loop.systems[f"{name}_sensor"] = sensor
        loop.estimator_control = estimator.GetInputPort("control")
        loop.systems["estimator"] = estimator
        estimate = estimator.get_state_estimate_output_port()
        loop.loggers["estimate"] = (LogVectorOutput(estimate, builder, log_period), [f"{n}_est" for n in STATE_NAMES])
        loop.loggers["camera"] = (
            LogVectorOutput(loop.systems["camera_sensor"].get_measurement_output_port(), builder, log_period),
            ["gamma_1_cam", "gamma_2_cam", "gamma_1_dot_cam", "gamma_2_dot_cam", "camera_frame"])
        if scenario.estimation.in_loop:
            loop.state = estimate
    if scenario.link.enabled:
        settings = link_settings(scenario)
        direction = scenario.link_direction()
        if direction in (LinkDirection.BOTH, LinkDirection.SENSORS):
            link = builder.AddNamedSystem("sensor_link", LinkSystem(
                20, settings, initial=initial_state, capture=Capture.AT_SEND, seed=scenario.seed,
                stream=SENSOR_LINK_STREAM))
            builder.Connect(loop.state, link.get_link_input_port())
            loop.state = link.GetOutputPort("output")
            loop.systems["sensor_link"] = link
            loop.loggers["link_sensors"] = (LogVectorOutput(link.GetOutputPort("counters"), builder, log_period),
                                            [f"link_sensors_{c}" for c in COUNTER_NAMES])
        if direction in (LinkDirection.BOTH, LinkDirection.CONTROL):
            link = builder.AddNamedSystem("control_link", LinkSystem(
                4, settings, initial=equilibrium.u, capture=Capture.HELD, seed=scenario.seed,
                stream=CONTROL_LINK_STREAM))
            builder.Connect(command, link.get_link_input_port())
            loop.command = link.GetOutputPort("output")
            loop.systems["control_link"] = link
            loop.loggers["link_control"] = (LogVectorOutput(link.GetOutputPort("counters"), builder, log_period),
                                            [f"link_control_{c}" for c in COUNTER_NAMES])
    return loop
