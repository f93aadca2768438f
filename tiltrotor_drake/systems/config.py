"""What :func:`~tiltrotor_drake.systems.closed_loop.MakeClosedLoopDiagram` builds from: frozen config objects.

One :class:`ClosedLoopConfig` holds one config per part of the loop (plant, actuators,
controller, disturbances, initial state, sensor loop, Meshcat scene), each read by the
function that adds that part (``MakePlant(config.plant)``, ``InitialState(config.initial, …)``,
``AddSensorLoop(builder, config.sensor_loop, …)``). The objects are plain data: the math
objects they carry (:class:`~tiltrotor_drake.control.constraints.Arena`,
:class:`~tiltrotor_drake.control.constraints.StateBox`, the sensor models, the link settings,
the trajectory) validate themselves at construction, and the MPC settings built from them
validate the rest.

The defaults are a default scenario's: the Euler–Lagrange plant with nominal parameters, the
LQR at 12 ms, the actuator limits of Section 4.3.4 and the Table 3 boxes, the circle of
(5.1–5.2) from (3, 0, 1) m, no disturbance, no sensor loop.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

from tiltrotor_drake.control import mpc
from tiltrotor_drake.control.constraints import Arena, StateBox
from tiltrotor_drake.control.kinds import ControllerKind
from tiltrotor_drake.control.lqr import GainSchedule, LqrGain
from tiltrotor_drake.control.qp import QpBackend
from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.model.trajectories import Circle, Trajectory
from tiltrotor_drake.sensing.link import LinkDirection, LinkSettings
from tiltrotor_drake.sensing.sensors import CameraModel, EncoderModel, ImuModel, MotionCaptureModel, SonarModel
from tiltrotor_drake.systems.disturbances import DisturbanceStep, WindGust


class PlantModel(enum.Enum):
    """Which plant simulates the vehicle."""

    EULER_LAGRANGE = "euler_lagrange"
    MULTIBODY = "multibody"


@dataclass(frozen=True)
class PlantConfig:
    """The simulated plant: its model and its parameters (the vehicle's, with any uncertainty applied).

    With ``params.source_sdf`` set (a vehicle read from an SDF), the multibody twin is that file parsed by
    Drake (:class:`~tiltrotor_drake.systems.multibody.TiltrotorMultibodyPlant`).
    """

    model: PlantModel = PlantModel.EULER_LAGRANGE
    params: TiltrotorParams = field(default_factory=TiltrotorParams)


@dataclass(frozen=True)
class ActuatorConfig:
    """Actuator limits (Section 4.3.4): thrust [N], servo torque [N·m].

    They are the MPC's input bounds u_min, u_max and, with ``enabled``, the saturation
    between the controller and the plant.
    """

    thrust_min: float = 0.0
    thrust_max: float = 17.0
    torque_max: float = 2.0
    enabled: bool = True

    @property
    def lower(self) -> tuple[float, float, float, float]:
        """u_min = (f_r, f_l, τ_r, τ_l) [N, N, N·m, N·m]."""
        return (self.thrust_min, self.thrust_min, -self.torque_max, -self.torque_max)

    @property
    def upper(self) -> tuple[float, float, float, float]:
        """u_max, same order as :attr:`lower`."""
        return (self.thrust_max, self.thrust_max, self.torque_max, self.torque_max)


@dataclass(frozen=True)
class GovernorSettings:
    """The bounds of the reference governor (:class:`~tiltrotor_drake.control.heading.ReferenceGovernor`),
    which runs at the controller's sample time: position [m], velocity [m/s] and heading [rad] error
    bounds (``inf``: none) and the re-joining rate [rad/s]."""

    position: float = 0.3
    velocity: float = 0.5
    heading: float = 0.3
    rejoin_rate: float = 1.0


@dataclass(frozen=True)
class ControllerSettings:
    """The controller of the loop, designed on the nominal model.

    Attributes
    ----------
    kind : LQR, I-SSMPC or NI-SSMPC.
    sample_time : t_s [s].
    horizon : N (MPCs). control_horizon : M, or None for the kind's default (1 for I-SSMPC, 2 for NI-SSMPC).
    qp_solver : the MPC's QP backend.
    state_constraints : whether the state box (4.20) enters the QP.
    prediction : frozen A_z(k) or the time-varying A_z(k+j).
    terminal_cost : where the terminal weight L comes from.
    acceleration_box : (lower, upper) of ẍ_r, ÿ_r, z̈_r [m/s²] that the terminal-cost LMI (3.47) is designed
        over (``terminal_cost`` LMI only); None: the dissertation's ±0.5 m/s² (4.48).
    terminal_cost_reference : the reference the LMI's vertex models are linearized along (``dissertation``
        (2.60), the default, or ``full_state``).
    arena, state_box : Table 3: the position box (world frame) and the other state bounds.
    integral_limit : how the integral-state bound ``state_box.integral`` is enforced.
    constraint_horizon : extra samples after N on which the state box is imposed.
    box_relaxation : what the state box asks of rows the fallback LQR's plan violates.
    lqr_schedule, lqr_gain : the LQR's gain schedule and where its gain comes from.
    governor : the bounds on the error handed to the controller.
    weights : (group, factor) pairs multiplying the stage weights (4.43–4.45) of the nominal design
        (:meth:`~tiltrotor_drake.control.linearization.Weights.scaled`); empty: the dissertation's weights.
    """

    kind: ControllerKind = ControllerKind.LQR
    sample_time: float = 0.012
    horizon: int = 5
    control_horizon: int | None = None
    qp_solver: QpBackend = QpBackend.CLARABEL
    state_constraints: bool = True
    prediction: mpc.PredictionModel = mpc.PredictionModel.FROZEN
    terminal_cost: mpc.TerminalWeight = mpc.TerminalWeight.LMI
    acceleration_box: tuple[tuple[float, float], ...] | None = None
    terminal_cost_reference: str = "dissertation"
    arena: Arena = field(default_factory=Arena)
    state_box: StateBox = field(default_factory=StateBox)
    integral_limit: mpc.IntegralLimit = mpc.IntegralLimit.NONE
    constraint_horizon: int = 0
    box_relaxation: mpc.BoxRelaxation = mpc.BoxRelaxation.FALLBACK
    lqr_schedule: GainSchedule = GainSchedule.HOVER
    lqr_gain: LqrGain = LqrGain.RICCATI
    governor: GovernorSettings = field(default_factory=GovernorSettings)
    weights: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class DisturbanceConfig:
    """Steps and gusts on the generalized coordinates (none by default)."""

    steps: tuple[DisturbanceStep, ...] = ()
    gusts: tuple[WindGust, ...] = ()


@dataclass(frozen=True)
class InitialStateConfig:
    """x_s(0): ``state`` (20, order of (2.53)) when given; otherwise ``position`` [m] with the angles at
    zero or, with ``at_equilibrium``, at the hover equilibrium, plus ``load_offset`` [γ₁, γ₂] added to the
    load angles [rad], ``velocity`` [m/s], the heading ``yaw`` ψ(0) [rad] and its rate ``yaw_rate`` ψ̇(0)
    [rad/s]."""

    position: tuple[float, float, float] = (3.0, 0.0, 1.0)
    at_equilibrium: bool = False
    load_offset: tuple[float, float] = (0.0, 0.0)
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    state: tuple[float, ...] | None = None
    yaw: float = 0.0
    yaw_rate: float = 0.0


@dataclass(frozen=True)
class SensorSuite:
    """The five sensors feeding the onboard estimator, keyed like its inputs."""

    imu: ImuModel = field(default_factory=ImuModel)
    sonar: SonarModel = field(default_factory=SonarModel)
    position: MotionCaptureModel = field(default_factory=MotionCaptureModel)
    encoders: EncoderModel = field(default_factory=EncoderModel)
    camera: CameraModel = field(default_factory=CameraModel)


@dataclass(frozen=True)
class EstimatorConfig:
    """The onboard estimator: update ``period`` [s]; ``in_loop``: the controller uses the estimate (else it
    is only logged); the process noise of its linearized vehicle model (white-acceleration PSDs per
    coordinate group, random walks of the generalized-force disturbances, the gyro bias walk); ``params``:
    the parameters of that vehicle model (the controller's nominal ones)."""

    period: float = 1.0 / 250.0
    in_loop: bool = True
    acceleration_psd: float = 0.05
    angular_acceleration_psd: float = 0.05
    servo_acceleration_psd: float = 0.5
    load_acceleration_psd: float = 0.005
    disturbance_walk: float = 0.5
    angular_disturbance_walk: float = 0.05
    load_disturbance_walk: float = 0.005
    gyro_bias_walk: float = 1e-4
    params: TiltrotorParams = field(default_factory=TiltrotorParams)


@dataclass(frozen=True)
class LinkConfig:
    """The onboard link: the settings of each lossy direction and which directions are lossy."""

    settings: LinkSettings = field(default_factory=LinkSettings)
    direction: LinkDirection = LinkDirection.BOTH


@dataclass(frozen=True)
class SensorLoopConfig:
    """Sensors → estimator → link → controller → link → saturation; each part is absent when None.

    ``sensors`` None: the controller sees the plant's state (``estimator`` is then unused);
    ``link`` None: no link. ``seed`` seeds the sensors' noise and the link's packets.
    """

    sensors: SensorSuite | None = None
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    link: LinkConfig | None = None
    seed: int = 0

    @property
    def enabled(self) -> bool:
        """Whether anything sits between the plant and the controller or the controller and the saturation."""
        return self.sensors is not None or self.link is not None


@dataclass(frozen=True)
class SceneConfig:
    """The Meshcat scene (used only with a Meshcat): ``camera`` ``fixed`` or ``chase``, and whether the MPC's
    predicted horizon is drawn."""

    camera: str = "fixed"
    show_prediction: bool = True


@dataclass(frozen=True)
class ClosedLoopConfig:
    """The whole loop.

    Attributes
    ----------
    name : the Diagram's name.
    duration : the run's length [s] (the stretch of the reference path drawn in Meshcat).
    plant, actuators, controller, disturbances, initial, sensor_loop, scene : the parts.
    nominal_params : the controller's model parameters (the scenario's vehicle; Table 1 by default).
    trajectory : the reference trajectory.
    reference : ``dissertation`` ((2.60): attitude, tilts and load angles held at hover) or ``full_state``
        (consistent with the trajectory's acceleration and heading; :mod:`tiltrotor_drake.model.reference_grid`).
    log_period : the loggers' period [s]; None: the controller's sample time.
    """

    name: str = "closed_loop"
    duration: float = 100.0
    plant: PlantConfig = field(default_factory=PlantConfig)
    nominal_params: TiltrotorParams = field(default_factory=TiltrotorParams)
    actuators: ActuatorConfig = field(default_factory=ActuatorConfig)
    controller: ControllerSettings = field(default_factory=ControllerSettings)
    trajectory: Trajectory = field(default_factory=Circle)
    reference: str = "full_state"
    initial: InitialStateConfig = field(default_factory=InitialStateConfig)
    disturbances: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    sensor_loop: SensorLoopConfig = field(default_factory=SensorLoopConfig)
    log_period: float | None = None
    scene: SceneConfig = field(default_factory=SceneConfig)

    @property
    def period(self) -> float:
        """The loggers' period [s]."""
        return self.log_period or self.controller.sample_time
