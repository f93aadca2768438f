"""A scenario as the diagram builder's config: :func:`closed_loop_config` maps a
:class:`~tiltrotor_drake.experiments.scenarios.Scenario` onto a
:class:`~tiltrotor_drake.systems.config.ClosedLoopConfig`.

This is the one place where the scenario's fields (strings, lists, ``enabled`` flags, the
defaults that depend on other fields) become the systems layer's objects (enums, tuples,
sensor models, link settings, Table 3 boxes); the builder never reads a scenario.
"""

from __future__ import annotations

import warnings

import numpy as np

from tiltrotor_drake.control import mpc
from tiltrotor_drake.control.kinds import ControllerKind
from tiltrotor_drake.control.lqr import GainSchedule, LqrGain
from tiltrotor_drake.control.terminal_cost import TerminalCostBoxWarning, design_box, reference_box, samples_outside
from tiltrotor_drake.experiments.scenarios import Scenario
from tiltrotor_drake.model.trajectories import Trajectory, evaluate_many
from tiltrotor_drake.sensing.link import LinkLossModel, LinkSettings, LossModel
from tiltrotor_drake.sensing.sensors import CameraModel, EncoderModel, ImuModel, MotionCaptureModel, SonarModel
from tiltrotor_drake.systems import config as sc
from tiltrotor_drake.systems.disturbances import DisturbanceStep, WindGust

#: The scenario's ``controller.terminal_cost`` → the MPC's terminal weight.
TERMINAL_COST: dict[str, mpc.TerminalWeight] = {
    "lmi": mpc.TerminalWeight.LMI, "lmi_robust": mpc.TerminalWeight.LMI_ROBUST, "riccati": mpc.TerminalWeight.RICCATI,
    "none": mpc.TerminalWeight.STAGE}


def closed_loop_config(scenario: Scenario) -> sc.ClosedLoopConfig:
    """The :class:`~tiltrotor_drake.systems.config.ClosedLoopConfig` of ``scenario`` (validated first)."""
    scenario.validate()
    a, v = scenario.actuators, scenario.visualization
    return sc.ClosedLoopConfig(
        name=scenario.name,
        duration=scenario.duration,
        plant=sc.PlantConfig(model=scenario.plant_model(), params=scenario.plant_params()),
        nominal_params=scenario.nominal_params(),
        actuators=sc.ActuatorConfig(a.thrust_min, a.thrust_max, a.torque_max, a.enabled),
        controller=controller_settings(scenario),
        trajectory=scenario.trajectory.build(),
        reference=scenario.trajectory.reference,
        initial=initial_state_config(scenario),
        disturbances=disturbance_config(scenario),
        sensor_loop=sensor_loop_config(scenario),
        log_period=scenario.logging.period,
        scene=sc.SceneConfig(camera=v.camera, show_prediction=v.show_prediction),
    )


def initial_state_config(scenario: Scenario) -> sc.InitialStateConfig:
    """``scenario.initial`` as the builder's initial state (the heading fields included)."""
    ini = scenario.initial
    return sc.InitialStateConfig(
        position=tuple(ini.position), at_equilibrium=ini.at_equilibrium, load_offset=tuple(ini.load_offset),
        velocity=tuple(ini.velocity), state=None if ini.state is None else tuple(ini.state), yaw=ini.yaw,
        yaw_rate=ini.yaw_rate)


def controller_settings(scenario: Scenario) -> sc.ControllerSettings:
    """``scenario.controller`` with the Table 3 boxes as the control layer's objects (and the weight factors
    that are not 1 as (group, factor) pairs)."""
    c, g = scenario.controller, scenario.controller.governor
    return sc.ControllerSettings(
        kind=scenario.controller_kind(),
        sample_time=c.sample_time,
        horizon=c.horizon,
        control_horizon=c.control_horizon,
        qp_solver=scenario.qp_solver(),
        state_constraints=c.state_constraints,
        prediction=mpc.PredictionModel.TIME_VARYING if c.time_varying_prediction else mpc.PredictionModel.FROZEN,
        terminal_cost=TERMINAL_COST[c.terminal_cost],
        acceleration_box=terminal_cost_box(scenario),
        terminal_cost_reference=c.terminal_cost_reference,
        arena=scenario.arena_box(),
        state_box=scenario.state_box(),
        integral_limit=mpc.IntegralLimit(c.integral_limit),
        constraint_horizon=c.constraint_horizon,
        box_relaxation=mpc.BoxRelaxation(c.box_relaxation),
        lqr_schedule=GainSchedule.REFERENCE_ACCELERATION if c.lqr_scheduled else GainSchedule.HOVER,
        lqr_gain=LqrGain(c.gain),
        governor=sc.GovernorSettings(g.position, g.velocity, g.heading, g.rejoin_rate),
        weights=c.weights.factors(),
    )


#: Most reference samples :func:`terminal_cost_box` takes over a run (at the controller's sample time, or
#: evenly spread when the run has more).
MAX_BOX_SAMPLES = 200_001
_AXIS_NAMES = {"x": "ẍ_r", "y": "ÿ_r", "z": "z̈_r"}


_LMI_WEIGHTS = (mpc.TerminalWeight.LMI, mpc.TerminalWeight.LMI_ROBUST)


def terminal_cost_box(scenario: Scenario, trajectory: Trajectory | None = None) -> tuple[tuple[float, float], ...] | None:
    """The acceleration box [m/s²] the terminal-cost LMI of ``scenario``'s MPC is designed over (None: no LMI).

    ``controller.terminal_cost_box`` when given (with a :class:`TerminalCostBoxWarning` when the reference
    leaves it); otherwise the box of the reference accelerations sampled over ``[0, duration]`` at the
    controller's sample time, with its margin (:func:`~tiltrotor_drake.control.terminal_cost.reference_box`),
    or the shipped design's ±0.5 m/s² when that covers it
    (:func:`~tiltrotor_drake.control.terminal_cost.design_box`).
    """
    c = scenario.controller
    if scenario.controller_kind() is ControllerKind.LQR or TERMINAL_COST[c.terminal_cost] not in _LMI_WEIGHTS:
        return None
    trajectory = trajectory if trajectory is not None else scenario.trajectory.build()
    n = min(MAX_BOX_SAMPLES, int(np.ceil(scenario.duration / c.sample_time)) + 1)
    accelerations = evaluate_many(trajectory, np.linspace(0.0, scenario.duration, max(n, 2))).acceleration
    if c.terminal_cost_box is None:
        return design_box(reference_box(accelerations))
    box = tuple((float(lo), float(hi)) for lo, hi in c.terminal_cost_box)
    outside = samples_outside(box, accelerations)
    if outside:
        where = ", ".join(f"{_AXIS_NAMES[axis]} reaches {a:.3g} m/s²" for axis, a in outside)
        warnings.warn(f"controller.terminal_cost_box: the reference leaves the design box ({where}); the terminal "
                      "cost's guarantee does not hold there", TerminalCostBoxWarning, stacklevel=2)
    return box


def disturbance_config(scenario: Scenario) -> sc.DisturbanceConfig:
    """The steps and gusts of ``scenario.disturbances``."""
    d = scenario.disturbances
    return sc.DisturbanceConfig(steps=tuple(DisturbanceStep(s.dof, s.time, s.value) for s in d.steps),
                                gusts=tuple(WindGust(g.dof, g.start, g.duration, g.value) for g in d.gusts))


def sensor_loop_config(scenario: Scenario) -> sc.SensorLoopConfig:
    """The sensors (when ``sensors.enabled``), the estimator and the link (when ``link.enabled``) of ``scenario``."""
    e = scenario.estimation
    estimator = sc.EstimatorConfig(
        period=scenario.estimator_period(), in_loop=e.in_loop, acceleration_psd=e.acceleration_psd,
        angular_acceleration_psd=e.angular_acceleration_psd, servo_acceleration_psd=e.servo_acceleration_psd,
        load_acceleration_psd=e.load_acceleration_psd, disturbance_walk=e.disturbance_walk,
        angular_disturbance_walk=e.angular_disturbance_walk, load_disturbance_walk=e.load_disturbance_walk,
        gyro_bias_walk=e.gyro_bias_walk, params=scenario.nominal_params())
    return sc.SensorLoopConfig(
        sensors=sensor_suite(scenario) if scenario.sensors.enabled else None,
        estimator=estimator,
        link=sc.LinkConfig(link_settings(scenario), scenario.link_direction()) if scenario.link.enabled else None,
        seed=scenario.seed,
    )


def sensor_suite(scenario: Scenario) -> sc.SensorSuite:
    """The five sensor models of ``scenario.sensors``."""
    s = scenario.sensors
    return sc.SensorSuite(
        imu=ImuModel(s.imu.rate_hz, s.imu.attitude_std, s.imu.gyro_std, s.imu.gyro_bias_std),
        sonar=SonarModel(s.sonar.rate_hz, s.sonar.noise_std, s.sonar.resolution),
        position=MotionCaptureModel(s.position.rate_hz, s.position.noise_std),
        encoders=EncoderModel(s.encoders.rate_hz, s.encoders.resolution, s.encoders.velocity_std,
                              s.encoders.lowpass_hz),
        camera=CameraModel(s.camera.rate_hz, s.camera.focal_px, s.camera.noise_px, s.camera.quantize),
    )


def link_settings(scenario: Scenario) -> LinkSettings:
    """The :class:`~tiltrotor_drake.sensing.link.LinkSettings` of ``scenario.link`` (period: the link's, or the
    controller's sample time)."""
    k = scenario.link
    model = LossModel.GILBERT_ELLIOTT if scenario.link_loss_model() is LinkLossModel.GILBERT_ELLIOTT else LossModel.BERNOULLI
    return LinkSettings(period=scenario.link_period(), loss_probability=k.loss_probability, loss_model=model,
                        burst_length=k.burst_length, latency=k.latency, jitter=k.jitter, timeout=k.timeout)
