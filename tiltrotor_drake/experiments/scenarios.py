"""Scenario schema: one closed-loop diagram per YAML file, loaded strictly.

A scenario is a tree of dataclasses. :func:`load_scenario` reads the file with
:mod:`tiltrotor_drake.experiments.schema` (YAML syntax, duplicate keys, encoding and
empty files are one-line errors with the file and line), checks every key and type
against the schema, builds the dataclasses and :meth:`Scenario.validate` checks every
field of every block, enabled or not, against its rule, then the fields that depend on
each other. Each mistake is one :class:`~tiltrotor_drake.errors.ConfigError` (a
``ValueError``) naming the field: ``controller.horizon: expected an integer, got 'five'``,
``link.loss_probability: must be in [0, 1), got 1.5``.

Adding a field: declare it in its dataclass; a float is checked to be finite without
more ado; for a range, a vector length, a set of choices or a meaningful ``.inf`` add a
:class:`~tiltrotor_drake.experiments.schema.Rule` to the class's ``@rules(...)``
(``tests/test_fuzz_inputs.py`` then generates bad values for it).

Overrides use dotted paths: ``--set controller.horizon=8``; values are parsed as YAML.
"""

import dataclasses
import enum
import math
import pathlib
from dataclasses import dataclass, field
from typing import Any

import yaml

from tiltrotor_drake.control.kinds import ControllerKind
from tiltrotor_drake.control.qp import QpBackend
from tiltrotor_drake.errors import ConfigError
from tiltrotor_drake.experiments.schema import (
    NONNEGATIVE,
    POSITIVE,
    Rule,
    between,
    build,
    check_rules,
    check_types,
    load_yaml_file,
    one_of,
    parse_yaml,
    rules,
    vector,
)
from tiltrotor_drake.model import trajectories as traj
from tiltrotor_drake.model.params import COORDINATE_NAMES, TiltrotorParams
from tiltrotor_drake.sensing.link import LinkDirection, LinkLossModel
from tiltrotor_drake.systems.closed_loop import PlantModel

#: Range of ``controller.sample_time`` [s] in which every design exists: the LQR gain
#: stabilizes the model up to 2 s; the terminal-cost LMI (3.47) was solved at 1 ms, 50 ms,
#: 80 ms and 100 ms for both models and has no solution at 0.1 ms and 0.2 s.
SAMPLE_TIME_RANGE: tuple[float, float] = (1e-3, 0.1)
#: Shortest period [s] of anything sampled in a scenario (logging, link; sensors and the
#: estimator run at most at 1 / MIN_PERIOD Hz).
MIN_PERIOD = 1e-4
#: Most samples one logger may hold (duration / logging period): with ≈ 150 logged
#: columns this bounds the loggers' memory to ≈ 1.2 GB.
MAX_LOG_SAMPLES = 1_000_000
#: Largest prediction / constraint horizon [samples].
MAX_HORIZON = 100
#: Default wall-clock limit of one run [s] (the run stops with status ``timeout``).
DEFAULT_WALL_TIME_LIMIT = 3600.0

_RATE = Rule(low=0.0, low_open=True, high=1.0 / MIN_PERIOD, allow_inf=True, note=".inf: continuous")
_PERIOD = Rule(low=MIN_PERIOD, note=f"the shortest period is MIN_PERIOD = {MIN_PERIOD:g} s")


# ----------------------------------------------------------------------------- enums
def _parse_enum(enum_type: type[enum.Enum], value: str, where: str) -> enum.Enum:
    key = str(value).strip().lower().replace("-", "_")
    for member in enum_type:
        if member.value == key:
            return member
    choices = ", ".join(m.value for m in enum_type)
    raise ConfigError(f"{where}: unknown value {value!r} (choose one of: {choices})")


# ----------------------------------------------------------------------------- trajectories
@rules(radius=POSITIVE, period=POSITIVE, center=vector(2))
@dataclass
class CircleConfig:
    """The circle of (5.1–5.2): radius [m], period [s], center [m], z0 and z_amplitude [m], yaw [rad]."""

    radius: float = 3.0
    period: float = 100.0
    center: list[float] = field(default_factory=lambda: [0.0, 0.0])
    z0: float = 3.0
    z_amplitude: float = 2.0
    yaw: float = 0.0

    def build(self) -> traj.Circle:
        return traj.Circle(self.radius, self.period, tuple(self.center), self.z0, self.z_amplitude, self.yaw)


@rules(position=vector(3))
@dataclass
class HoverConfig:
    """Hover at ``position`` [m] with ``yaw`` [rad]."""

    position: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])
    yaw: float = 0.0

    def build(self) -> traj.Hover:
        return traj.Hover(tuple(self.position), self.yaw)


@rules(radius=POSITIVE, period=POSITIVE, center=vector(2))
@dataclass
class HelixConfig:
    """Helix: radius [m], period [s], center [m], z0 [m], climb_rate [m/s], face_velocity."""

    radius: float = 1.5
    period: float = 30.0
    center: list[float] = field(default_factory=lambda: [0.0, 0.0])
    z0: float = 1.0
    climb_rate: float = 0.05
    face_velocity: bool = False

    def build(self) -> traj.Helix:
        return traj.Helix(self.radius, self.period, tuple(self.center), self.z0, self.climb_rate, self.face_velocity)


@rules(a=POSITIVE, b=POSITIVE, period=POSITIVE, center=vector(2))
@dataclass
class LemniscateConfig:
    """Figure eight: half-widths a, b [m], period [s], center [m], height z [m], yaw [rad]."""

    a: float = 2.0
    b: float = 1.5
    period: float = 40.0
    center: list[float] = field(default_factory=lambda: [0.0, 0.0])
    z: float = 2.0
    yaw: float = 0.0

    def build(self) -> traj.Lemniscate:
        return traj.Lemniscate(self.a, self.b, self.period, tuple(self.center), self.z, self.yaw)


@rules(points=vector(item=vector(3), min_length=2), durations=vector(item=POSITIVE, min_length=1))
@dataclass
class WaypointsConfig:
    """Minimum-jerk segments through ``points`` [m] with ``durations`` [s] (and optional ``yaws`` [rad])."""

    points: list[list[float]] = field(default_factory=lambda: [[0.0, 0.0, 1.0], [1.0, 0.0, 1.5]])
    durations: list[float] = field(default_factory=lambda: [5.0])
    yaws: list[float] | None = None

    def build(self) -> traj.Waypoints:
        return traj.Waypoints(
            tuple(tuple(p) for p in self.points), tuple(self.durations), None if self.yaws is None else tuple(self.yaws)
        )


@dataclass
class TrajectoryConfig:
    """Exactly one of the trajectory kinds (default: the circle of Chapter 5)."""

    circle: CircleConfig | None = None
    hover: HoverConfig | None = None
    helix: HelixConfig | None = None
    lemniscate: LemniscateConfig | None = None
    waypoints: WaypointsConfig | None = None

    def selected(self) -> tuple[str, Any]:
        chosen = [(f.name, getattr(self, f.name)) for f in dataclasses.fields(self) if getattr(self, f.name) is not None]
        if len(chosen) > 1:
            raise ConfigError(f"trajectory: give exactly one kind, got {[n for n, _ in chosen]}")
        return chosen[0] if chosen else ("circle", CircleConfig())

    def build(self) -> traj.Trajectory:
        name, config = self.selected()
        try:
            return config.build()
        except ValueError as err:
            raise ConfigError(f"trajectory.{name}: {err}") from None


# ----------------------------------------------------------------------------- plant
@rules(mass_scale=POSITIVE, inertia_scale=POSITIVE, load_mass_scale=POSITIVE, cable_length_scale=POSITIVE)
@dataclass
class UncertaintyConfig:
    """Parametric uncertainty of the *simulated* plant (the controllers keep nominal values).

    Scale factors: ``mass_scale`` on the main body and rotor masses, ``inertia_scale``
    on their inertia tensors, ``load_mass_scale`` on the load's mass and inertia,
    ``cable_length_scale`` on l. Section 5.4 uses 1.3 / 0.7 on the first three.
    """

    mass_scale: float = 1.0
    inertia_scale: float = 1.0
    load_mass_scale: float = 1.0
    cable_length_scale: float = 1.0

    def apply(self, params: TiltrotorParams) -> TiltrotorParams:
        def s(matrix, k):
            return tuple(tuple(k * v for v in row) for row in matrix)

        return params.replace(
            m1=params.m1 * self.mass_scale,
            m2=params.m2 * self.mass_scale,
            m3=params.m3 * self.mass_scale,
            I1=s(params.I1, self.inertia_scale),
            I2=s(params.I2, self.inertia_scale),
            I3=s(params.I3, self.inertia_scale),
            m4=params.m4 * self.load_mass_scale,
            I4=s(params.I4, self.load_mass_scale),
            cable_length=params.cable_length * self.cable_length_scale,
        )


@rules(model=one_of(PlantModel), fixed_step=POSITIVE, accuracy=between(0.0, 1.0, low_open=True, high_open=True),
       max_step=POSITIVE)
@dataclass
class PlantConfig:
    """The simulated plant: ``model`` is ``euler_lagrange`` (default) or ``multibody`` (the SDF twin).

    ``integrator``: Drake's integration scheme (``runge_kutta3``, ``runge_kutta2``,
    ``runge_kutta5``, …). ``fixed_step`` [s]: run it with this fixed step, which must divide
    the controller's sample time; ``null``: error-controlled at ``accuracy``, steps ≤
    ``max_step`` [s]. The default RK3 at 1e-3 stays within 6.5e-7 m of RK3 at 1e-6 on the
    100 s Chapter 5 runs with 28 % fewer derivatives than at 1e-4; a fixed step needs
    t_s/2 (RK3) or RK5 at t_s for 1e-6 m, i.e. more derivatives (README, Benchmarks).
    """

    model: str = "euler_lagrange"
    integrator: str = "runge_kutta3"
    fixed_step: float | None = None
    accuracy: float = 1e-3
    max_step: float = 0.1


@rules(thrust_min=NONNEGATIVE, thrust_max=POSITIVE, torque_max=POSITIVE)
@dataclass
class ActuatorLimits:
    """Actuator limits (Section 4.3.4): thrust [N], servo torque [N·m]. They are the MPC's input
    bounds u_min, u_max and, with ``enabled``, the saturation between the controller and the plant."""

    thrust_min: float = 0.0
    thrust_max: float = 17.0
    torque_max: float = 2.0
    enabled: bool = True


# ----------------------------------------------------------------------------- controller
@rules(position=Rule(low=0.0, low_open=True, allow_inf=True, note=".inf: no bound"),
       velocity=Rule(low=0.0, low_open=True, allow_inf=True, note=".inf: no bound"),
       heading=Rule(low=0.0, low_open=True, allow_inf=True, note=".inf: no bound"), rejoin_rate=POSITIVE)
@dataclass
class GovernorConfig:
    """The reference governor of every controller (``control.heading.ReferenceGovernor``).

    The error handed to the controller is bounded: position [m] and velocity [m/s] error
    norms, heading error [rad] (``.inf`` disables a bound); beyond them the controller is
    given a reference that re-joins the trajectory at ``rejoin_rate`` [rad/s]. The defaults
    lie above every error of the Chapter 5 runs (≤ 0.26 m, ≤ 0.45 m/s), which they do not change.
    """

    position: float = 0.3
    velocity: float = 0.5
    heading: float = 0.3
    rejoin_rate: float = 1.0


@rules(kind=one_of(ControllerKind), sample_time=between(*SAMPLE_TIME_RANGE, note="the range where the designs exist"),
       horizon=between(1, MAX_HORIZON), control_horizon=between(1, MAX_HORIZON), qp_solver=one_of(QpBackend),
       terminal_cost=one_of(("lmi", "riccati", "none")), integral_limit=one_of(("anti_windup", "qp_rows", "none")),
       box_relaxation=one_of(("fallback", "none")),
       integral_bound=POSITIVE, constraint_horizon=between(0, MAX_HORIZON), gain=one_of(("riccati", "appendix_a2")))
@dataclass
class ControllerConfig:
    """Controller choice and settings.

    kind: ``lqr``, ``i_ssmpc`` or ``ni_ssmpc``. sample_time [s] (t_s = 12 ms).
    horizon N and control_horizon M (default 1 for I-SSMPC, 2 for NI-SSMPC).
    qp_solver: ``clarabel`` (default), ``osqp`` or ``daqp``. state_constraints: apply the
    Section 4.3.4 state box. time_varying_prediction: build A_z(k+j) from the future
    reference accelerations instead of freezing A_z(k). terminal_cost: ``lmi`` (3.47),
    ``riccati`` (the LQR cost-to-go of the hover model) or ``none`` (L = Σ_ρ).
    integral_limit: how the ±``integral_bound`` bound on the integral states (Section
    4.3.4) is enforced: ``none`` (not enforced, default), ``anti_windup`` (clamp the
    integrator) or ``qp_rows`` (bound ξ(k+i) in the QP, literally (4.20)). The clamp caps
    the integral action below what the −30 % plant under the Table 4 steps needs (x RMSE
    0.17 m against the LQR's 0.035 m, whose integrator is not clamped), so it is not the default.
    governor: the bound on the error handed to the controller (:class:`GovernorConfig`).
    constraint_horizon: extra samples after N on which the state box is imposed
    through the terminal gain (0 = the dissertation). lqr_scheduled: re-schedule the
    LQR gain with the reference acceleration. gain (``lqr`` only): ``riccati`` (the
    Riccati design for the weights (4.43–4.45), default) or ``appendix_a2`` (the gain
    printed in the dissertation's Appendix A.2, see :mod:`tiltrotor_drake.control.lqr`).
    box_relaxation (MPCs): ``fallback`` (default) widens the state-box rows that the
    fallback LQR's plan violates to that plan (the MPC does no worse than its LQR on them;
    the horizon cannot steer them back), ``none`` is the literal box.
    """

    kind: str = "lqr"
    sample_time: float = 0.012
    horizon: int = 5
    control_horizon: int | None = None
    qp_solver: str = "clarabel"
    state_constraints: bool = True
    time_varying_prediction: bool = False
    terminal_cost: str = "lmi"
    integral_limit: str = "none"
    integral_bound: float = 0.5
    constraint_horizon: int = 0
    lqr_scheduled: bool = False
    box_relaxation: str = "fallback"
    governor: GovernorConfig = field(default_factory=GovernorConfig)
    gain: str = "riccati"


# ----------------------------------------------------------------------------- disturbances
@rules(dof=one_of(COORDINATE_NAMES))
@dataclass
class StepDisturbance:
    """A generalized force ``value`` on coordinate ``dof`` switched on at ``time`` [s] (and kept)."""

    dof: str = "x"
    value: float = 0.0
    time: float = 0.0


@rules(dof=one_of(COORDINATE_NAMES), duration=POSITIVE)
@dataclass
class Gust:
    """A (1 − cos) gust on ``dof``: peak ``value`` from ``start`` [s] for ``duration`` [s]."""

    dof: str = "x"
    value: float = 0.0
    start: float = 0.0
    duration: float = 1.0


@dataclass
class DisturbanceConfig:
    """Steps (Table 4) and gusts on the generalized coordinates [N or N·m]."""

    steps: list[StepDisturbance] = field(default_factory=list)
    gusts: list[Gust] = field(default_factory=list)


def table_4_steps() -> list[StepDisturbance]:
    """Table 4 of the dissertation (steps that switch on and stay on)."""
    rows = [("x", 1.0, 15.0), ("y", 1.0, 25.0), ("z", 2.0, 50.0), ("phi", 0.2, 30.0), ("theta", 0.2, 35.0),
            ("psi", 0.2, 40.0), ("alpha_r", 0.1, 45.0), ("alpha_l", 0.2, 60.0), ("gamma_1", 0.1, 65.0),
            ("gamma_2", 0.1, 75.0)]
    return [StepDisturbance(d, v, t) for d, v, t in rows]


# ----------------------------------------------------------------------------- initial state
@rules(position=vector(3), load_offset=vector(2), velocity=vector(3), state=vector(20))
@dataclass
class InitialConfig:
    """Initial state.

    Either ``state`` (20 values, order of (2.53)) or ``position`` [m] with the angles at
    zero (Chapter 5) or, with ``at_equilibrium``, at the hover equilibrium; plus
    ``load_offset`` [γ₁, γ₂] added to the load angles [rad] and ``velocity`` [m/s].
    """

    position: list[float] = field(default_factory=lambda: [3.0, 0.0, 1.0])
    at_equilibrium: bool = False
    load_offset: list[float] = field(default_factory=lambda: [0.0, 0.0])
    velocity: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    state: list[float] | None = None


@rules(period=_PERIOD)
@dataclass
class LoggingConfig:
    """Logging: ``period`` [s] of the time series (default: the controller's sample time)."""

    period: float | None = None


@rules(trail_length=between(1, 100_000), camera=one_of(("fixed", "chase")))
@dataclass
class VisualizationConfig:
    """Meshcat options: show the vehicle, the reference path, the load trail, the MPC prediction.

    camera: ``fixed`` (looks at the bounding box of the reference and the start) or
    ``chase`` (follows the vehicle in a live view; recordings keep the framing camera).
    """

    meshcat: bool = False
    record: bool = False
    show_prediction: bool = True
    trail_length: int = 400
    camera: str = "fixed"


# ----------------------------------------------------------------------------- sensors, estimation, link
@rules(rate_hz=_RATE, attitude_std=NONNEGATIVE, gyro_std=NONNEGATIVE, gyro_bias_std=NONNEGATIVE)
@dataclass
class ImuConfig:
    """IMU (Section 6.3.1.1): rate_hz [Hz] (.inf: continuous), attitude_std [rad], gyro_std [rad/s],
    gyro_bias_std [rad/s] (constant bias drawn per seed)."""

    rate_hz: float = 250.0
    attitude_std: float = 0.005
    gyro_std: float = 0.005
    gyro_bias_std: float = 0.01


@rules(rate_hz=_RATE, noise_std=NONNEGATIVE, resolution=NONNEGATIVE)
@dataclass
class SonarConfig:
    """Altitude sonar: rate_hz [Hz], noise_std [m], resolution [m] (0: none)."""

    rate_hz: float = 20.0
    noise_std: float = 0.01
    resolution: float = 0.0


@rules(rate_hz=_RATE, noise_std=NONNEGATIVE)
@dataclass
class PositionSensorConfig:
    """Motion-capture position: rate_hz [Hz], noise_std [m] per axis."""

    rate_hz: float = 100.0
    noise_std: float = 0.0005


@rules(rate_hz=_RATE, resolution=NONNEGATIVE, velocity_std=NONNEGATIVE,
       lowpass_hz=Rule(low=0.0, low_open=True, allow_inf=True, note=".inf: no filter"))
@dataclass
class EncoderConfig:
    """Servo encoders (Section 6.3.1.3): rate_hz [Hz] (every 12 ms), resolution [rad],
    velocity_std [rad/s] of the servo's velocity reading, lowpass_hz [Hz] of its filter (.inf: none)."""

    rate_hz: float = 1.0 / 0.012
    resolution: float = 0.0016
    velocity_std: float = 0.05
    lowpass_hz: float = 5.0


@rules(rate_hz=_RATE, focal_px=POSITIVE, noise_px=NONNEGATIVE)
@dataclass
class CameraConfig:
    """Load camera (Section 6.4.3.2): rate_hz [Hz] (frame rate), focal_px [px], noise_px [px],
    quantize (whole-pixel centroids)."""

    rate_hz: float = 10.0
    focal_px: float = 600.0
    noise_px: float = 0.2
    quantize: bool = True


@dataclass
class SensorsConfig:
    """Sensors in the loop (off by default: the controllers see the true state).

    With ``enabled`` the controller's ``state`` input is the estimator's output, fed by
    the five sensors, each with its own rate and a noise stream seeded from ``seed``.
    """

    enabled: bool = False
    imu: ImuConfig = field(default_factory=ImuConfig)
    sonar: SonarConfig = field(default_factory=SonarConfig)
    position: PositionSensorConfig = field(default_factory=PositionSensorConfig)
    encoders: EncoderConfig = field(default_factory=EncoderConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)


@rules(rate_hz=between(0.0, 1.0 / MIN_PERIOD, low_open=True), acceleration_psd=NONNEGATIVE,
       angular_acceleration_psd=NONNEGATIVE, servo_acceleration_psd=NONNEGATIVE, load_acceleration_psd=NONNEGATIVE,
       disturbance_walk=NONNEGATIVE, angular_disturbance_walk=NONNEGATIVE, load_disturbance_walk=NONNEGATIVE,
       gyro_bias_walk=NONNEGATIVE)
@dataclass
class EstimationConfig:
    """The onboard estimator (used when ``sensors.enabled``).

    rate_hz [Hz]: update rate (the controller's sample time must be a whole number of
    its periods). in_loop: the controller uses the estimate (false: it is only logged,
    the controller sees the true state). Process noise of the linearized vehicle model:
    white-acceleration PSDs acceleration_psd [m²/s³] (x, y, z),
    angular_acceleration_psd [rad²/s³] (φ, θ, ψ), servo_acceleration_psd (α_r, α_l),
    load_acceleration_psd (γ₁, γ₂); random walks of the generalized-force disturbances
    disturbance_walk [N/√s] (x, y, z), angular_disturbance_walk [N·m/√s] (φ … α_l),
    load_disturbance_walk [N·m/√s] (γ₁, γ₂). gyro_bias_walk [rad/s/√s]: random walk assumed for
    the gyro bias by the attitude filter.
    """

    rate_hz: float = 250.0
    in_loop: bool = True
    acceleration_psd: float = 0.05
    angular_acceleration_psd: float = 0.05
    servo_acceleration_psd: float = 0.5
    load_acceleration_psd: float = 0.005
    disturbance_walk: float = 0.5
    angular_disturbance_walk: float = 0.05
    load_disturbance_walk: float = 0.005
    gyro_bias_walk: float = 1e-4


@rules(directions=one_of(LinkDirection), period=_PERIOD, loss_probability=between(0.0, 1.0, high_open=True),
       loss_model=one_of(LinkLossModel), burst_length=Rule(low=1.0, note="packets"), latency=NONNEGATIVE,
       jitter=NONNEGATIVE, timeout=NONNEGATIVE)
@dataclass
class LinkConfig:
    """The onboard link (MultiWii, Section 6.3; off by default).

    directions: ``both``, ``control`` (controller → plant) or ``sensors`` (estimate →
    controller). period [s] (default: the controller's sample time). loss_probability
    in [0, 1); loss_model ``bernoulli`` or ``gilbert_elliott`` with burst_length
    [packets]; latency and jitter [s] (delay = latency + jitter·U(0, 1)); timeout [s]
    (3 ms): a packet not received within it is a timeout and the last value is held.
    """

    enabled: bool = False
    directions: str = "both"
    period: float | None = None
    loss_probability: float = 0.0
    loss_model: str = "bernoulli"
    burst_length: float = 1.0
    latency: float = 0.0
    jitter: float = 0.0
    timeout: float = 0.003


@rules(duration=POSITIVE, seed=between(0, 2**63 - 1),
       wall_time_limit=Rule(low=0.0, low_open=True, allow_inf=True, note=".inf: no limit"))
@dataclass
class Scenario:
    """One closed-loop run: plant, controller, trajectory, disturbances, duration [s], seed."""

    name: str = "scenario"
    description: str = ""
    duration: float = 100.0
    seed: int = 0
    wall_time_limit: float = DEFAULT_WALL_TIME_LIMIT
    plant: PlantConfig = field(default_factory=PlantConfig)
    uncertainty: UncertaintyConfig = field(default_factory=UncertaintyConfig)
    actuators: ActuatorLimits = field(default_factory=ActuatorLimits)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    trajectory: TrajectoryConfig = field(default_factory=TrajectoryConfig)
    initial: InitialConfig = field(default_factory=InitialConfig)
    disturbances: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    logging: LoggingConfig = field(default_factory=LoggingConfig)
    visualization: VisualizationConfig = field(default_factory=VisualizationConfig)
    sensors: SensorsConfig = field(default_factory=SensorsConfig)
    estimation: EstimationConfig = field(default_factory=EstimationConfig)
    link: LinkConfig = field(default_factory=LinkConfig)

    # ------------------------------------------------------------------ derived, validated
    def plant_model(self) -> PlantModel:
        return _parse_enum(PlantModel, self.plant.model, "plant.model")  # type: ignore[return-value]

    def controller_kind(self) -> ControllerKind:
        return _parse_enum(ControllerKind, self.controller.kind, "controller.kind")  # type: ignore[return-value]

    def qp_solver(self) -> QpBackend:
        return _parse_enum(QpBackend, self.controller.qp_solver, "controller.qp_solver")  # type: ignore[return-value]

    def control_horizon(self) -> int:
        if self.controller.control_horizon is not None:
            return self.controller.control_horizon
        return 1 if self.controller_kind() is ControllerKind.I_SSMPC else 2

    def link_direction(self) -> LinkDirection:
        return _parse_enum(LinkDirection, self.link.directions, "link.directions")  # type: ignore[return-value]

    def link_loss_model(self) -> LinkLossModel:
        return _parse_enum(LinkLossModel, self.link.loss_model, "link.loss_model")  # type: ignore[return-value]

    def link_period(self) -> float:
        """Packet period [s] of the link (default: the controller's sample time)."""
        return self.link.period if self.link.period is not None else self.controller.sample_time

    def estimator_period(self) -> float:
        """Update period [s] of the estimator."""
        return 1.0 / self.estimation.rate_hz

    def _validate_integrator(self) -> None:
        from pydrake.systems.analysis import GetIntegrationSchemes

        p = self.plant
        schemes = GetIntegrationSchemes()
        _check(p.integrator in schemes, "plant.integrator", f"must be one of {', '.join(schemes)}, got {p.integrator!r}")
        if p.fixed_step is not None:
            ratio = self.controller.sample_time / p.fixed_step if p.fixed_step > 0 else math.nan
            _check(math.isfinite(p.fixed_step) and p.fixed_step > 0 and abs(ratio - round(ratio)) < 1e-9 and ratio >= 1,
                   "plant.fixed_step", f"must divide the controller's sample time ({self.controller.sample_time} s), "
                   f"got {p.fixed_step}")
        _check(math.isfinite(p.accuracy) and 0 < p.accuracy < 1, "plant.accuracy", f"must be in (0, 1), got {p.accuracy}")
        _check(math.isfinite(p.max_step) and p.max_step > 0, "plant.max_step", f"must be positive, got {p.max_step}")

    def _validate_sensors(self) -> None:
        """Checks that relate the sensor loop to the controller (field ranges: :func:`check_rules`)."""
        e = self.estimation
        ratio = self.controller.sample_time * e.rate_hz
        _check(abs(ratio - round(ratio)) < 1e-6 and round(ratio) >= 1, "estimation.rate_hz",
               f"the controller's sample time ({self.controller.sample_time} s) must be a whole number of estimator periods, got {ratio:.4g}")

    def _validate_link(self) -> None:
        """Checks that relate the link to the controller (field ranges: :func:`check_rules`)."""
        k = self.link
        period = self.link_period()
        ratio = self.controller.sample_time / period
        _check(abs(ratio - round(ratio)) < 1e-6 and round(ratio) >= 1, "link.period",
               f"the controller's sample time ({self.controller.sample_time} s) must be a whole number of link periods, got {ratio:.4g}")
        _check(k.timeout < period, "link.timeout", f"must be in [0, link period = {period} s), got {k.timeout}")

    def nominal_params(self) -> TiltrotorParams:
        """The controller's model parameters (Table 1)."""
        return TiltrotorParams()

    def plant_params(self) -> TiltrotorParams:
        """The simulated plant's parameters (nominal with the uncertainty applied)."""
        try:
            return self.uncertainty.apply(self.nominal_params())
        except ValueError as err:
            raise ValueError(f"uncertainty: {err}") from None

    def log_period(self) -> float:
        """Period [s] of the logged time series (default: the controller's sample time)."""
        return self.logging.period if self.logging.period is not None else self.controller.sample_time

    def validate(self) -> "Scenario":
        """Check every field of every block (enabled or not), then the fields that depend on each other.

        Raises :class:`~tiltrotor_drake.errors.ConfigError` (a ``ValueError``) naming the first bad field.
        """
        check_rules(self)
        self._validate_integrator()
        c = self.controller
        M = self.control_horizon()
        _check(M <= c.horizon, "controller.control_horizon", f"must be in [1, horizon={c.horizon}], got {M}")
        if c.gain == "appendix_a2":
            _check(self.controller_kind() is ControllerKind.LQR, "controller.gain", "appendix_a2 is an LQR gain (kind: lqr)")
            _check(not c.lqr_scheduled, "controller.gain", "appendix_a2 is one hover gain: lqr_scheduled must be false")
            _check(abs(c.sample_time - 0.012) < 1e-12, "controller.gain",
                   f"appendix_a2 is designed for sample_time 0.012 s, got {c.sample_time}")
        a = self.actuators
        _check(a.thrust_min < a.thrust_max, "actuators.thrust_max", f"must exceed thrust_min ({a.thrust_min}), got {a.thrust_max}")
        self.trajectory.build()
        samples = self.duration / self.log_period()
        _check(samples <= MAX_LOG_SAMPLES, "logging.period",
               f"{self.duration:g} s logged every {self.log_period():g} s is {samples:.3g} samples per logger, more than "
               f"{MAX_LOG_SAMPLES:,}; set logging.period >= {self.duration / MAX_LOG_SAMPLES:.3g} s")
        if self.sensors.enabled:
            self._validate_sensors()
        if self.link.enabled:
            self._validate_link()
        return self

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (YAML-able; what sweep workers receive)."""
        return dataclasses.asdict(self)

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.to_dict(), sort_keys=False)


def _check(ok: bool, where: str, message: str) -> None:
    if not ok:
        raise ConfigError(f"{where}: {message}")


# ----------------------------------------------------------------------------- strict loading
def _schema_check(schema: Any, data: Any, where: str) -> None:
    """Walk ``data`` against the dataclass ``schema``; raise a one-line ConfigError naming the field."""
    check_types(schema, data, where)


def apply_overrides(data: dict[str, Any], overrides: list[str] | None) -> dict[str, Any]:
    """Apply ``key.sub=value`` overrides (values parsed as YAML) to a copy of a raw scenario dict.

    Only the mappings on an override's path are copied (a deep copy of a 10 MB scenario
    costs more than parsing it); ``data`` itself is not changed.
    """
    data = dict(data) if data else {}
    for item in overrides or []:
        if "=" not in item:
            raise ConfigError(f"--set {item!r}: expected key=value, e.g. controller.horizon=8")
        path, raw = item.split("=", 1)
        keys = [k.strip() for k in path.strip().split(".")]
        if not path.strip() or not all(keys):
            raise ConfigError(f"--set {item!r}: empty key")
        node = data
        for i, k in enumerate(keys[:-1]):
            child = node.get(k)
            if child is not None and not isinstance(child, dict):
                raise ConfigError(f"--set {path}: {'.'.join(keys[:i + 1])} is not a mapping")
            node[k] = child = dict(child) if child else {}
            node = child
        node[keys[-1]] = parse_yaml(raw, f"--set {item}", lines=False)
    return data


def scenario_from_dict(data: dict[str, Any] | None, overrides: list[str] | None = None) -> Scenario:
    """Build and validate a :class:`Scenario` from a plain dict (strictly typed)."""
    data = apply_overrides(data or {}, overrides)
    check_types(Scenario, data, "")
    return build(Scenario, data).validate()


# ----------------------------------------------------------------------------- scenarios by name
#: The scenario YAMLs of the repository (a source checkout or an editable install) ...
SOURCE_SCENARIO_DIR = pathlib.Path(__file__).resolve().parents[2] / "diagrams"
#: ... and the copy a wheel carries (setup.py copies diagrams/ into the package).
PACKAGED_SCENARIO_DIR = pathlib.Path(__file__).resolve().parents[1] / "scenario_files"


def scenario_directories() -> list[pathlib.Path]:
    """Where scenarios are found by name: the checkout's ``diagrams/``, then the installed copy."""
    return [d for d in (SOURCE_SCENARIO_DIR, PACKAGED_SCENARIO_DIR) if d.is_dir()]


def find_scenario(name_or_path: str | pathlib.Path) -> pathlib.Path:
    """The YAML file of a scenario given by path (``diagrams/helix.yaml``) or by name (``helix``).

    A path that exists wins; otherwise the name (with or without ``.yaml``) is looked up in
    :func:`scenario_directories`. Raises :class:`~tiltrotor_drake.errors.ConfigError` listing the embedded names.
    """
    path = pathlib.Path(name_or_path)
    if path.is_file():
        return path
    if path.is_dir():
        raise ConfigError(f"{path}: is a directory, not a scenario file")
    if path.parent == pathlib.Path("."):
        stem = path.name[:-5] if path.name.endswith(".yaml") else path.name
        for directory in scenario_directories():
            candidate = directory / f"{stem}.yaml"
            if candidate.is_file():
                return candidate
    names = ", ".join(name for name, _, _ in list_scenarios())
    raise ConfigError(f"{name_or_path}: no such scenario file or embedded scenario (embedded: {names})")


def list_scenarios() -> list[tuple[str, str, pathlib.Path]]:
    """The embedded scenarios: (name, one-line description, path), sorted by name."""
    found: dict[str, tuple[str, str, pathlib.Path]] = {}
    for directory in scenario_directories():
        for path in sorted(directory.glob("*.yaml")):
            if path.stem in found:
                continue
            try:
                data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
            except yaml.YAMLError:
                data = {}
            description = str(data.get("description", "")) if isinstance(data, dict) else ""
            found[path.stem] = (path.stem, description.strip().splitlines()[0] if description.strip() else "", path)
    return [found[k] for k in sorted(found)]


def yaml_error(path: pathlib.Path | str, err: yaml.YAMLError) -> ValueError:
    """A ValueError ``FILE:LINE:COLUMN: not valid YAML: PROBLEM`` (lines and columns from 1)."""
    mark = getattr(err, "problem_mark", None) or getattr(err, "context_mark", None)
    where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark is not None else str(path)
    problem = " ".join(str(p) for p in (getattr(err, "context", None), getattr(err, "problem", None)) if p)
    return ValueError(f"{where}: not valid YAML: {problem or str(err).splitlines()[0]}")


def _field_lines(text: str) -> dict[str, int]:
    """Dotted field path (``controller.horizon``, ``disturbances.steps[2].value``) -> line (from 1)."""
    lines: dict[str, int] = {}

    def walk(node, where: str) -> None:
        if isinstance(node, yaml.MappingNode):
            for key, value in node.value:
                path = f"{where}.{key.value}" if where else str(key.value)
                lines.setdefault(path, key.start_mark.line + 1)
                walk(value, path)
        elif isinstance(node, yaml.SequenceNode):
            for i, item in enumerate(node.value):
                lines.setdefault(f"{where}[{i}]", item.start_mark.line + 1)
                walk(item, f"{where}[{i}]")

    try:
        walk(yaml.compose(text), "")
    except yaml.YAMLError:
        pass
    return lines


def load_scenario(path: str | pathlib.Path, overrides: list[str] | None = None) -> Scenario:
    """Load a scenario YAML strictly, by path or by embedded name (``"helix"``, see :func:`list_scenarios`).

    ``overrides`` as ``["controller.horizon=8", ...]``. Every problem is one
    :class:`~tiltrotor_drake.errors.ConfigError` line naming the file and, where the YAML
    has it, the line: ``helix.yaml:7: controller.horizon: expected an integer``.
    """
    path = find_scenario(path)
    data = load_yaml_file(path, "scenario")
    try:
        return scenario_from_dict(data, overrides)
    except ConfigError as err:
        message = str(err)
        field = message.split(":", 1)[0].strip()
        line = _field_lines(path.read_text(encoding="utf-8")).get(field) if path.stat().st_size < 1_000_000 else None
        overridden = any(o.split("=", 1)[0].strip() == field for o in overrides or [])
        where = f"{path.name}:{line}" if line is not None and not overridden else path.name  # the line that says it
        raise ConfigError(f"{where}: {message}") from None


def chapter5_scenario(controller: str = "lqr", uncertainty: float = 0.0, duration: float = 100.0,
                      gain: str = "riccati") -> Scenario:
    """The Chapter 5 protocol: circle, Table 4 steps, q(0) = [3, 0, 1, 0…], ±uncertainty on masses and inertias.

    ``gain``: the LQR gain, ``riccati`` or ``appendix_a2`` (the dissertation's; LQR only).
    """
    k = 1.0 + uncertainty
    tag = f"{controller}_a2" if gain == "appendix_a2" else controller
    s = Scenario(
        name=f"ch5_{tag}_{'nominal' if uncertainty == 0 else f'{uncertainty:+.0%}'}",
        description="Chapter 5: circular trajectory (5.1-5.2), Table 4 disturbances, actuator saturation",
        duration=duration,
        controller=ControllerConfig(kind=controller, gain=gain),
        trajectory=TrajectoryConfig(circle=CircleConfig()),
        disturbances=DisturbanceConfig(steps=table_4_steps()),
        uncertainty=UncertaintyConfig(mass_scale=k, inertia_scale=k, load_mass_scale=k),
    )
    return s.validate()
