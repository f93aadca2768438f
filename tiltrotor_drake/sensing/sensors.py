"""Sensor models of Chapter 6 (plain math; the Drake samplers are in ``systems/sensors.py``).

Each model maps the true state x (20, order of (2.53)) to one sample of its
measurement vector, given a ``numpy.random.Generator`` for the noise of that sample
and the previous sample (for finite differences and filters). Noise is reproducible:
:func:`sample_generator` derives the generator of sample k from (seed, sensor, k), so
nothing random is kept outside the Context.

Measurement layouts (the sampler appends the sample index as a last entry):

========== ===================================================== =====================
sensor     channels                                              derivative channel
========== ===================================================== =====================
IMU        φ, θ, ψ [rad] (attitude solution), ω_B [rad/s] (gyro)   — (rates are measured)
sonar      z [m]                                                  ż [m/s]
mocap      x, y, z [m]                                            ẋ, ẏ, ż [m/s]
encoders   α_r, α_l [rad]                                         α̇ through a 5 Hz low-pass
camera     γ₁, γ₂ [rad] from quantized pixel coordinates          γ̇₁, γ̇₂ [rad/s]
========== ===================================================== =====================

The derivative channel of a sampled sensor is the finite difference of its last two
samples (the encoders: their noisy velocity through a first-order low-pass at
``lowpass_hz``, Section 6.3.1.3). A sensor with an infinite rate is *continuous*:
sampled whenever it is read, its derivative channel is the exact derivative (the limit
of the finite difference), and its noise is drawn per microsecond of time.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tiltrotor_drake.model import dynamics


class SensorKind(enum.Enum):
    """The five sensors; the value is the noise-stream id mixed into the seed."""

    IMU = 1
    SONAR = 2
    MOTION_CAPTURE = 3
    ENCODER = 4
    CAMERA = 5


#: Sample index used to draw the constant biases of a sensor (never a real sample index).
BIAS_STREAM = 2**40


def with_high_seed_bits(words: list[int], seed: int) -> list[int]:
    """The entropy ``words`` of a noise stream, which start with the low 32 bits of ``seed``, followed by the
    seed's higher bits when it has any (seeds from 2³² on), so that no two seeds of 0 … 2⁶³ − 1 share a
    stream; for a seed below 2³² (or a negative one, taken modulo 2³²) the words are returned as they are."""
    high = int(seed) >> 32
    return [*words, high] if high > 0 else words


def sample_generator(seed: int, kind: SensorKind, sample: int) -> np.random.Generator:
    """The generator of sample ``sample`` of sensor ``kind`` (independent of any other sample and seed)."""
    words = [int(seed) & 0xFFFFFFFF, kind.value, int(sample) & 0xFFFFFFFFFFFF]
    return np.random.default_rng(with_high_seed_bits(words, seed))


def _positive_rate(rate_hz: float, name: str) -> None:
    if not (rate_hz > 0):
        raise ValueError(f"{name}.rate_hz: must be positive (or .inf for continuous), got {rate_hz}")


def _non_negative(value: float, name: str) -> None:
    if not (value >= 0 and math.isfinite(value)):
        raise ValueError(f"{name}: must be a finite number >= 0, got {value}")


# ----------------------------------------------------------------------------- models
@dataclass(frozen=True)
class ImuModel:
    """IMU with its attitude solution (Section 6.3.1.1).

    rate_hz [Hz]; attitude_std [rad] per sample; gyro_std [rad/s] per sample;
    gyro_bias_std [rad/s]: standard deviation of the constant gyro bias drawn per seed.
    """

    rate_hz: float = 250.0
    attitude_std: float = 0.005
    gyro_std: float = 0.005
    gyro_bias_std: float = 0.01

    kind = SensorKind.IMU
    size = 6
    rate_channels = 0

    def __post_init__(self) -> None:
        _positive_rate(self.rate_hz, "imu")
        for n in ("attitude_std", "gyro_std", "gyro_bias_std"):
            _non_negative(getattr(self, n), f"imu.{n}")

    def biases(self, seed: int) -> NDArray[np.float64]:
        """The constant gyro bias (3) [rad/s] of this seed."""
        return sample_generator(seed, self.kind, BIAS_STREAM).normal(0.0, 1.0, 3) * self.gyro_bias_std

    def value(self, x: NDArray[np.float64], rng: np.random.Generator, bias: NDArray[np.float64]) -> NDArray[np.float64]:
        eta = x[3:6]
        W = np.array(dynamics.euler_rate_matrix(eta[0], eta[1], dynamics.trig_for(float(eta[0]))), dtype=float)
        omega = W @ x[13:16]
        noise = rng.normal(0.0, 1.0, 6)
        return np.concatenate([eta + self.attitude_std * noise[:3], omega + bias + self.gyro_std * noise[3:]])

    def exact_rate(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.zeros(0)


@dataclass(frozen=True)
class SonarModel:
    """Altitude sonar: rate_hz [Hz], noise_std [m], resolution [m] (0: none)."""

    rate_hz: float = 20.0
    noise_std: float = 0.01
    resolution: float = 0.0

    kind = SensorKind.SONAR
    size = 1
    rate_channels = 1

    def __post_init__(self) -> None:
        _positive_rate(self.rate_hz, "sonar")
        _non_negative(self.noise_std, "sonar.noise_std")
        _non_negative(self.resolution, "sonar.resolution")

    def biases(self, seed: int) -> NDArray[np.float64]:
        return np.zeros(0)

    def value(self, x: NDArray[np.float64], rng: np.random.Generator, bias: NDArray[np.float64]) -> NDArray[np.float64]:
        z = x[2] + self.noise_std * rng.normal()
        return np.array([quantize(z, self.resolution)])

    def exact_rate(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return x[[12]]


@dataclass(frozen=True)
class MotionCaptureModel:
    """Motion-capture position: rate_hz [Hz], noise_std [m] per axis."""

    rate_hz: float = 100.0
    noise_std: float = 0.0005

    kind = SensorKind.MOTION_CAPTURE
    size = 3
    rate_channels = 3

    def __post_init__(self) -> None:
        _positive_rate(self.rate_hz, "position")
        _non_negative(self.noise_std, "position.noise_std")

    def biases(self, seed: int) -> NDArray[np.float64]:
        return np.zeros(0)

    def value(self, x: NDArray[np.float64], rng: np.random.Generator, bias: NDArray[np.float64]) -> NDArray[np.float64]:
        return x[0:3] + self.noise_std * rng.normal(0.0, 1.0, 3)

    def exact_rate(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return x[10:13]


@dataclass(frozen=True)
class EncoderModel:
    """Servo encoders (Herkulex DRS-0201, Section 6.3.1.3).

    rate_hz [Hz] (83.3: every 12 ms); resolution [rad] of the angle; velocity_std
    [rad/s]: noise of the servo's velocity reading, which is low-passed at
    lowpass_hz [Hz] (5 Hz; .inf: no filter).
    """

    rate_hz: float = 1.0 / 0.012
    resolution: float = 0.0016
    velocity_std: float = 0.05
    lowpass_hz: float = 5.0

    kind = SensorKind.ENCODER
    size = 2
    rate_channels = 2

    def __post_init__(self) -> None:
        _positive_rate(self.rate_hz, "encoders")
        _non_negative(self.resolution, "encoders.resolution")
        _non_negative(self.velocity_std, "encoders.velocity_std")
        if not self.lowpass_hz > 0:
            raise ValueError(f"encoders.lowpass_hz: must be positive (or .inf), got {self.lowpass_hz}")

    def biases(self, seed: int) -> NDArray[np.float64]:
        return np.zeros(0)

    def value(self, x: NDArray[np.float64], rng: np.random.Generator, bias: NDArray[np.float64]) -> NDArray[np.float64]:
        return quantize(x[6:8], self.resolution)

    def exact_rate(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return x[16:18]

    def filtered_velocity(
        self, x: NDArray[np.float64], previous: NDArray[np.float64], rng: np.random.Generator,
    ) -> NDArray[np.float64]:
        """The servo's velocity reading (noisy) through the first-order low-pass, one sample on."""
        reading = x[16:18] + self.velocity_std * rng.normal(0.0, 1.0, 2)
        k = lowpass_gain(self.lowpass_hz, 1.0 / self.rate_hz)
        return previous + k * (reading - previous)


@dataclass(frozen=True)
class CameraModel:
    """Down-looking camera tracking the load (CMUcam2, Section 6.4.3.2).

    rate_hz [Hz] (frame rate); focal_px [px] (focal length in pixels); noise_px [px]
    (centroid noise); quantize: round the centroid to whole pixels.
    """

    rate_hz: float = 10.0
    focal_px: float = 600.0
    noise_px: float = 0.2
    quantize: bool = True

    kind = SensorKind.CAMERA
    size = 2
    rate_channels = 2

    def __post_init__(self) -> None:
        _positive_rate(self.rate_hz, "camera")
        if not (self.focal_px > 0 and math.isfinite(self.focal_px)):
            raise ValueError(f"camera.focal_px: must be positive, got {self.focal_px}")
        _non_negative(self.noise_px, "camera.noise_px")

    def biases(self, seed: int) -> NDArray[np.float64]:
        return np.zeros(0)

    def value(self, x: NDArray[np.float64], rng: np.random.Generator, bias: NDArray[np.float64]) -> NDArray[np.float64]:
        pixels = camera_pixels(x[8:10], self.focal_px) + self.noise_px * rng.normal(0.0, 1.0, 2)
        if self.quantize:
            pixels = np.round(pixels)
        return camera_angles(pixels, self.focal_px)

    def exact_rate(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return x[18:20]


SensorModel = ImuModel | SonarModel | MotionCaptureModel | EncoderModel | CameraModel


# ----------------------------------------------------------------------------- helpers
def quantize(value: ArrayLike, resolution: float) -> NDArray[np.float64]:
    """Round to a multiple of ``resolution`` (unchanged when it is 0)."""
    v = np.asarray(value, dtype=float)
    return v if resolution <= 0 else np.round(v / resolution) * resolution


def lowpass_gain(cutoff_hz: float, dt: float) -> float:
    """Gain k of y⁺ = y + k(u − y): the exact discretization of a first-order low-pass at ``cutoff_hz``."""
    return 1.0 if math.isinf(cutoff_hz) else 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * dt)


def camera_pixels(gamma: ArrayLike, focal_px: float) -> NDArray[np.float64]:
    """Image coordinates [px] of the load seen from the origin of B looking down −z_B.

    The load is at d = [−l cγ₁ sγ₂, l sγ₁, −l cγ₁ cγ₂] (2.9); its projection is
    f·(d_x, d_y)/(−d_z) = f·(−tan γ₂, tan γ₁ / cos γ₂), independent of l.
    """
    g1, g2 = float(gamma[0]), float(gamma[1])
    return focal_px * np.array([-math.tan(g2), math.tan(g1) / math.cos(g2)])


def camera_angles(pixels: ArrayLike, focal_px: float) -> NDArray[np.float64]:
    """Inverse of :func:`camera_pixels`: (γ₁, γ₂) [rad] from image coordinates [px]."""
    u, v = float(pixels[0]) / focal_px, float(pixels[1]) / focal_px
    g2 = math.atan(-u)
    return np.array([math.atan(v * math.cos(g2)), g2])


def next_sample(
    model: SensorModel, x: NDArray[np.float64], previous: NDArray[np.float64] | None,
    rng: np.random.Generator, bias: NDArray[np.float64],
) -> NDArray[np.float64]:
    """One sample [value; derivative channel] of a sampled sensor (``previous``: the last one, or None)."""
    value = model.value(x, rng, bias)
    if model.rate_channels == 0:
        return value
    if isinstance(model, EncoderModel):
        last = np.zeros(2) if previous is None else previous[2:4]
        return np.concatenate([value, model.filtered_velocity(x, last, rng)])
    if previous is None:
        rate = np.zeros(model.rate_channels)
    else:
        rate = (value - previous[: model.size]) * model.rate_hz
    return np.concatenate([value, rate])


def continuous_sample(
    model: SensorModel, x: NDArray[np.float64], rng: np.random.Generator, bias: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The reading of a continuous (infinite-rate) sensor: value and exact derivative channel."""
    return np.concatenate([model.value(x, rng, bias), model.exact_rate(x)])


def output_size(model: SensorModel) -> int:
    """Entries of a sensor's ``measurement`` output: channels, derivative channels, sample index."""
    return model.size + model.rate_channels + 1
