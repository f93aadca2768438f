"""The ``sensors`` and ``estimation`` blocks: the sensors in the loop and the onboard estimator."""

from dataclasses import dataclass, field

from tiltrotor_drake.experiments.scenarios.common import MIN_PERIOD
from tiltrotor_drake.experiments.schema import NONNEGATIVE, POSITIVE, Rule, between, rules
from tiltrotor_drake.systems.config import EstimatorConfig

#: The estimator's defaults are the diagram builder's (one definition).
_ESTIMATOR = EstimatorConfig()

_RATE = Rule(low=0.0, low_open=True, high=1.0 / MIN_PERIOD, allow_inf=True, note=".inf: continuous")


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

    rate_hz: float = 1.0 / _ESTIMATOR.period
    in_loop: bool = _ESTIMATOR.in_loop
    acceleration_psd: float = _ESTIMATOR.acceleration_psd
    angular_acceleration_psd: float = _ESTIMATOR.angular_acceleration_psd
    servo_acceleration_psd: float = _ESTIMATOR.servo_acceleration_psd
    load_acceleration_psd: float = _ESTIMATOR.load_acceleration_psd
    disturbance_walk: float = _ESTIMATOR.disturbance_walk
    angular_disturbance_walk: float = _ESTIMATOR.angular_disturbance_walk
    load_disturbance_walk: float = _ESTIMATOR.load_disturbance_walk
    gyro_bias_walk: float = _ESTIMATOR.gyro_bias_walk

