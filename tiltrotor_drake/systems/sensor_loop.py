"""Wiring of the sensors, the estimator and the link into the closed loop (used by ``closed_loop.py``).

::

    plant ─► IMU, sonar, mocap, encoders, camera ─► estimator ─► [link] ─► controller ─► [link] ─► saturation

Only what the :class:`~tiltrotor_drake.systems.config.SensorLoopConfig` holds is added; with
neither sensors nor link the loop is unchanged. The functions here tune the estimator to the
sensors and connect the systems; the physics is in :mod:`tiltrotor_drake.sensing.sensors`,
:mod:`tiltrotor_drake.sensing.estimation` and :mod:`tiltrotor_drake.sensing.link`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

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
from tiltrotor_drake.sensing.link import LinkDirection
from tiltrotor_drake.systems.config import EstimatorConfig, LinkConfig, SensorLoopConfig, SensorSuite
from tiltrotor_drake.systems.estimators import StateEstimatorSystem
from tiltrotor_drake.systems.link import COUNTER_NAMES, Capture, LinkSystem
from tiltrotor_drake.systems.sensors import SampledSensor

#: Link noise streams (the two directions of one run draw independent packets).
SENSOR_LINK_STREAM, CONTROL_LINK_STREAM = 0, 1
#: The sensors in the order of the estimator's inputs (and of its ``continuous`` and ``rates`` settings).
SENSOR_NAMES: tuple[str, ...] = ("imu", "sonar", "position", "encoders", "camera")


def sensor_models(sensors: SensorSuite) -> dict[str, Any]:
    """The five sensor models of ``sensors``, keyed like the estimator's inputs."""
    return {name: getattr(sensors, name) for name in SENSOR_NAMES}


def make_estimator(sensors: SensorSuite, estimator: EstimatorConfig, equilibrium: Equilibrium) -> StateEstimator:
    """The estimator of ``estimator``, tuned to the noise model of ``sensors``, with the hover pendulum model."""
    s, e = sensors, estimator
    period = e.period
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
        continuous=tuple(math.isinf(getattr(s, n).rate_hz) for n in SENSOR_NAMES),
        rates=tuple(getattr(s, n).rate_hz for n in SENSOR_NAMES),
    )
    params = e.params
    A, B = linearize(equilibrium.state(), equilibrium.u, params)
    M_inv = np.linalg.inv(np.asarray(mass_matrix(equilibrium.q(), params), dtype=float))
    return StateEstimator(settings, LinearVehicleModel.build(A, B, M_inv, equilibrium, period, psd, walk))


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
    builder: DiagramBuilder, config: SensorLoopConfig, plant_state: OutputPort, command: OutputPort,
    initial_state: NDArray[np.float64], equilibrium: Equilibrium, log_period: float,
) -> SensorLoop:
    """Add the sensors, the estimator and the links of ``config``; log their signals.

    The returned loop's ``loggers`` maps ``estimate``, ``camera``, ``link_<direction>`` to
    (logger, column names) for the Results frame: ``<state>_est``, ``gamma_1_cam``,
    ``gamma_2_cam``, …, ``link_<direction>_<counter>``.
    """
    loop = SensorLoop(state=plant_state, command=command)
    if config.sensors is not None:
        _add_estimator(builder, config, loop, plant_state, equilibrium, log_period)
    if config.link is not None:
        _add_links(builder, config.link, config.seed, loop, initial_state, equilibrium, log_period)
    return loop


def _add_estimator(builder: DiagramBuilder, config: SensorLoopConfig, loop: SensorLoop, plant_state: OutputPort,
                   equilibrium: Equilibrium, log_period: float) -> None:
    """The sampled sensors and the estimator they feed; with ``estimator.in_loop`` the estimate becomes
    the loop's state."""
    estimator = builder.AddNamedSystem("estimator", StateEstimatorSystem(
        make_estimator(config.sensors, config.estimator, equilibrium)))
    for name, model in sensor_models(config.sensors).items():
        sensor = builder.AddNamedSystem(f"{name}_sensor", SampledSensor(model, seed=config.seed))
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
    if config.estimator.in_loop:
        loop.state = estimate


def _add_links(builder: DiagramBuilder, link: LinkConfig, seed: int, loop: SensorLoop,
               initial_state: NDArray[np.float64], equilibrium: Equilibrium, log_period: float) -> None:
    """The lossy link on the loop's state (``sensor_link``) and on its command (``control_link``), as
    ``link.direction`` says."""
    settings, direction = link.settings, link.direction
    if direction in (LinkDirection.BOTH, LinkDirection.SENSORS):
        system = builder.AddNamedSystem("sensor_link", LinkSystem(
            20, settings, initial=initial_state, capture=Capture.AT_SEND, seed=seed, stream=SENSOR_LINK_STREAM))
        builder.Connect(loop.state, system.get_link_input_port())
        loop.state = system.GetOutputPort("output")
        loop.systems["sensor_link"] = system
        loop.loggers["link_sensors"] = (LogVectorOutput(system.GetOutputPort("counters"), builder, log_period),
                                        [f"link_sensors_{c}" for c in COUNTER_NAMES])
    if direction in (LinkDirection.BOTH, LinkDirection.CONTROL):
        system = builder.AddNamedSystem("control_link", LinkSystem(
            4, settings, initial=equilibrium.u, capture=Capture.HELD, seed=seed, stream=CONTROL_LINK_STREAM))
        builder.Connect(loop.command, system.get_link_input_port())
        loop.command = system.GetOutputPort("output")
        loop.systems["control_link"] = system
        loop.loggers["link_control"] = (LogVectorOutput(system.GetOutputPort("counters"), builder, log_period),
                                        [f"link_control_{c}" for c in COUNTER_NAMES])
