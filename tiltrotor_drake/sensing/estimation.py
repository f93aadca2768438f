"""State estimation math (no Drake wiring): Kalman steps, the attitude filter, the vehicle/load filter.

The onboard estimate of the 20-state vector (2.53) is built in two stages, as on the
vehicle (Section 6.3: the sensor board filters the IMU, the state goes on from there):

* **attitude filter** (Section 6.3.1.1): a complementary / Mahony-type filter written
  as a Kalman filter on [η (3), b (3)], η = (φ, θ, ψ) [rad], b the gyro bias [rad/s].
  The gyro propagates η̇ = W_η⁻¹(ω_m − b) (2.30); the IMU's attitude solution corrects
  it. In steady state the gain is the complementary cross-over (high frequencies from
  the gyro, low from the attitude, :func:`attitude_predict`); the bias state is
  Mahony's integral term.
* **vehicle and load filter**: a Kalman filter on the hover linearization of (2.55),
  z = [δx (20), d (10)] with d a random-walk generalized-force disturbance
  (:class:`LinearVehicleModel`). It fuses the attitude filter's output, motion capture,
  sonar, the servo encoders and the camera. The γ̈ rows of the model are the linearized
  pendulum driven by the vehicle's attitude, rotor tilt, thrust and the disturbance
  forces: between camera frames the load angles are predicted from the vehicle's
  estimated motion and the applied input, which is what makes a 10 Hz camera usable.

Samples are dated (sample k of a sensor at k / rate) and brought to the update instant
with the estimated rate before they are fused. A measurement with zero variance is
treated as exact: the measured components are set to it and their covariance rows are
zeroed. With noise-free sensors sampled continuously (each then also provides its
derivative channel, the limit of its finite difference) the estimate is the true state
exactly, which is what makes the sensor loop reduce to the full-state loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from tiltrotor_drake.model import dynamics
from tiltrotor_drake.model.equilibrium import Equilibrium


# ----------------------------------------------------------------------------- generic Kalman steps
def kalman_predict(
    x: NDArray[np.float64], P: NDArray[np.float64], F: NDArray[np.float64], w: NDArray[np.float64],
    Q: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """x⁺ = F x + w, P⁺ = F P Fᵀ + Q."""
    return F @ x + w, F @ P @ F.T + Q


def kalman_update(
    x: NDArray[np.float64], P: NDArray[np.float64], index: ArrayLike, y: ArrayLike, R: ArrayLike,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Correct (x, P) with y = x[index] + v, v ~ N(0, diag(R)).

    Components with R = 0 are exact: after the update x[index] = y on them and their
    covariance rows and columns are zero (also when the prior covariance is zero).
    """
    index = np.asarray(index, dtype=int)
    y = np.asarray(y, dtype=float)
    R = np.asarray(R, dtype=float) * np.ones(len(index))
    S = P[np.ix_(index, index)] + np.diag(R)
    PHt = P[:, index]
    if np.all(R > 0.0):  # S is positive definite
        K = np.linalg.solve(S, PHt.T).T
    else:
        K = PHt @ np.linalg.pinv(S, hermitian=True)
    x = x + K @ (y - x[index])
    P = P - K @ PHt.T
    exact = index[R == 0.0]
    if len(exact):
        x[exact] = y[R == 0.0]
        P[exact, :] = 0.0
        P[:, exact] = 0.0
    return x, 0.5 * (P + P.T)


def zoh(A: NDArray[np.float64], B: NDArray[np.float64], dt: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Exact zero-order-hold discretization (Φ, Γ) of ẋ = A x + B w over dt [s]."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    E = scipy.linalg.expm(M * dt)
    return E[:n, :n], E[:n, n:]


# ----------------------------------------------------------------------------- attitude
@dataclass(frozen=True)
class AttitudeFilterSettings:
    """Noise model the attitude filter is tuned to.

    attitude_std [rad]: noise of the IMU's attitude solution per sample.
    gyro_std [rad/s]: gyro noise per sample at ``gyro_rate`` [Hz] (white-noise PSD σ²/rate).
    bias_std [rad/s]: prior standard deviation of the constant gyro bias.
    bias_walk [rad/s/√s]: random walk of the bias (0: constant).
    """

    attitude_std: float = 0.01
    gyro_std: float = 0.005
    gyro_rate: float = 250.0
    bias_std: float = 0.01
    bias_walk: float = 1e-4

    def __post_init__(self) -> None:
        for name in ("attitude_std", "gyro_std", "bias_std", "bias_walk"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name}: must be >= 0, got {getattr(self, name)}")
        if not self.gyro_rate > 0:
            raise ValueError(f"gyro_rate: must be positive, got {self.gyro_rate}")


def attitude_initial(eta: ArrayLike, settings: AttitudeFilterSettings) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """x = [η_m, 0], P = diag(σ_att², σ_b²) from the first attitude sample."""
    x = np.concatenate([np.asarray(eta, dtype=float), np.zeros(3)])
    P = np.diag([settings.attitude_std**2] * 3 + [settings.bias_std**2] * 3)
    return x, P


def euler_rates(eta: ArrayLike, omega: ArrayLike) -> NDArray[np.float64]:
    """η̇ = W_η⁻¹·ω (2.30) [rad/s] from body rates ω [rad/s]."""
    phi, theta = float(eta[0]), float(eta[1])
    W = np.array(dynamics.euler_rate_matrix(phi, theta, dynamics.trig_for(phi)), dtype=float)
    return np.linalg.solve(W, np.asarray(omega, dtype=float))


def attitude_predict(
    x: NDArray[np.float64], P: NDArray[np.float64], omega: ArrayLike, dt: float, settings: AttitudeFilterSettings,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Propagate [η, b] over dt [s] with the body rates ω_m [rad/s]: η⁺ = η + dt·W⁻¹(η)(ω_m − b)."""
    phi, theta = float(x[0]), float(x[1])
    W_inv = np.linalg.inv(np.array(dynamics.euler_rate_matrix(phi, theta, dynamics.trig_for(phi)), dtype=float))
    F = np.eye(6)
    F[:3, 3:] = -dt * W_inv
    w = np.zeros(6)
    # F @ x already subtracts dt·W⁻¹·b; w adds the measured-rate term.
    w[:3] = dt * W_inv @ np.asarray(omega, dtype=float)
    Q = np.zeros((6, 6))
    Q[:3, :3] = W_inv @ W_inv.T * (settings.gyro_std**2 / settings.gyro_rate) * dt
    Q[3:, 3:] = np.eye(3) * settings.bias_walk**2 * dt
    return kalman_predict(x, P, F, w, Q)


# ----------------------------------------------------------------------------- translation
def translation_model(dt: float, acceleration_psd: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(F, Q) of [p, v] with white acceleration of PSD ``acceleration_psd`` [m²/s³] over dt [s]."""
    F = np.eye(6)
    F[:3, 3:] = dt * np.eye(3)
    q = acceleration_psd
    block = np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]]) * q
    Q = np.kron(block, np.eye(3))
    return F, Q


# ----------------------------------------------------------------------------- linearized vehicle + load
#: Number of states of the vehicle Kalman filter: δx (20) and acceleration disturbances d (10).
KF_SIZE = dynamics.NX + dynamics.NQ


@dataclass(frozen=True)
class LinearVehicleModel:
    """Discrete model of the vehicle, rotors and pendulum over one estimator period.

    z = [δx (20), d (10)], δx = x − x* (hover, x* at the origin), d [N, N·m] a
    random-walk generalized-force disturbance (F_ext of (2.16): Table 4 steps, gusts,
    model error), entering through the hover mass matrix: q̈ = A_q̈·δx + B_q̈·δu + M*⁻¹d.
    z⁺ = Φ z + Γ δu; Q from white accelerations of PSD ``acceleration_psd`` (10)
    [m²/s³, rad²/s³] and a random walk of ``disturbance_walk`` (10) [N/√s, N·m/√s] on d
    (Van Loan). A force on x thus also moves the predicted load angles. The rows of γ̈ are the linearized
    pendulum: they couple the load angles to the vehicle's attitude, rotor tilt and
    thrust, which is how the camera is fused with the vehicle's motion.
    """

    Phi: NDArray[np.float64]
    Gamma: NDArray[np.float64]
    Q: NDArray[np.float64]
    x_star: NDArray[np.float64]
    u_star: NDArray[np.float64]

    @staticmethod
    def build(
        A: NDArray[np.float64], B: NDArray[np.float64], M_inv: NDArray[np.float64], equilibrium: Equilibrium,
        dt: float, acceleration_psd: ArrayLike, disturbance_walk: ArrayLike,
    ) -> LinearVehicleModel:
        """From the hover linearization A (20×20), B (20×4) of (2.55) and M(q*)⁻¹ (10×10)."""
        nx, nq = dynamics.NX, dynamics.NQ
        n = nx + nq
        Ac = np.zeros((n, n))
        Ac[:nx, :nx] = A
        Ac[nq:nx, nx:] = M_inv
        Bc = np.zeros((n, dynamics.NU))
        Bc[:nx] = B
        Phi, Gamma = zoh(Ac, Bc, dt)
        Qc = np.zeros((n, n))
        Qc[nq:nx, nq:nx] = np.diag(np.asarray(acceleration_psd, dtype=float) * np.ones(nq))
        Qc[nx:, nx:] = np.diag(np.asarray(disturbance_walk, dtype=float) ** 2 * np.ones(nq))
        M = np.zeros((2 * n, 2 * n))
        M[:n, :n] = -Ac
        M[:n, n:] = Qc
        M[n:, n:] = Ac.T
        E = scipy.linalg.expm(M * dt)
        Q = E[n:, n:].T @ E[:n, n:]
        return LinearVehicleModel(Phi, Gamma, 0.5 * (Q + Q.T), equilibrium.state(), equilibrium.u)

    def predict(
        self, z: NDArray[np.float64], P: NDArray[np.float64], u: ArrayLike,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """One period with the commanded input u (4) [N, N·m] held over it."""
        return kalman_predict(z, P, self.Phi, self.Gamma @ (np.asarray(u, dtype=float) - self.u_star), self.Q)


def camera_angle_variance(focal_px: float, noise_px: float, quantized: bool) -> float:
    """Variance [rad²] of a load angle seen through the camera: pixel noise plus quantization (1 px²/12)."""
    return (noise_px**2 + (1.0 / 12.0 if quantized else 0.0)) / focal_px**2


# ----------------------------------------------------------------------------- the full-state estimator
@dataclass(frozen=True)
class Measurements:
    """The latest output of each sensor, in the layouts of :mod:`tiltrotor_drake.sensing.sensors`
    (channels, derivative channels, sample index; the index is −1 for a continuous sensor)."""

    imu: NDArray[np.float64]
    sonar: NDArray[np.float64]
    position: NDArray[np.float64]
    encoders: NDArray[np.float64]
    camera: NDArray[np.float64]


@dataclass(frozen=True)
class StateEstimatorSettings:
    """Tuning of :class:`StateEstimator` (matched to the sensors' noise model).

    period [s]: estimator update period. attitude: the attitude filter's noise model.
    position_std [m], sonar_std [m], encoder_std [rad]: measurement noise (0: exact).
    camera_var [rad²]: variance of a camera angle (0: exact). acceleration_psd (10)
    [m²/s³, rad²/s³]: white-acceleration PSD per coordinate of the vehicle model;
    disturbance_walk (10) [N/√s, N·m/√s]: random walk of the generalized-force
    disturbances. continuous: which sensors are continuous (imu, sonar, position,
    encoders, camera); their derivative channels are then used as exact measurements.
    rates [Hz]: the sensors' sample rates, which date each sample (sample k at k / rate).
    """

    period: float = 0.004
    attitude: AttitudeFilterSettings = AttitudeFilterSettings()
    position_std: float = 0.0005
    sonar_std: float = 0.01
    encoder_std: float = 0.0016 / math.sqrt(12.0)
    camera_var: float = camera_angle_variance(600.0, 0.2, True)
    acceleration_psd: tuple[float, ...] = (0.05,) * 3 + (0.05,) * 3 + (0.5,) * 2 + (0.005,) * 2
    disturbance_walk: tuple[float, ...] = (0.5,) * 3 + (0.05,) * 5 + (0.005,) * 2
    continuous: tuple[bool, bool, bool, bool, bool] = (False, False, False, False, False)
    rates: tuple[float, float, float, float, float] = (250.0, 20.0, 100.0, 1.0 / 0.012, 10.0)

    def __post_init__(self) -> None:
        if not (self.period > 0 and math.isfinite(self.period)):
            raise ValueError(f"period: must be positive, got {self.period}")
        if len(self.rates) != 5 or not all(r > 0 for r in self.rates):
            raise ValueError(f"rates: must be 5 positive sensor rates [Hz], got {self.rates}")
        for name in ("position_std", "sonar_std", "encoder_std", "camera_var"):
            v = getattr(self, name)
            if not (v >= 0 and math.isfinite(v)):
                raise ValueError(f"{name}: must be a finite number >= 0, got {v}")
        for name in ("acceleration_psd", "disturbance_walk"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (dynamics.NQ,) or not np.all(np.isfinite(v)) or np.any(v < 0):
                raise ValueError(f"{name}: must be {dynamics.NQ} finite numbers >= 0, got {getattr(self, name)}")


# Memory layout (a flat vector so that it lives in a Context's discrete state).
_M_TICK, _M_INIT = 0, 1
_M_ATT_X, _M_ATT_P = slice(2, 8), slice(8, 44)
_M_KF_X = slice(44, 44 + KF_SIZE)
_M_KF_P = slice(44 + KF_SIZE, 44 + KF_SIZE + KF_SIZE**2)
_M_COUNTS = slice(44 + KF_SIZE + KF_SIZE**2, 49 + KF_SIZE + KF_SIZE**2)
MEMORY_SIZE = 49 + KF_SIZE + KF_SIZE**2

_POSITION, _ATTITUDE, _ATTITUDE_RATE = [0, 1, 2], [3, 4, 5], [13, 14, 15]
_SERVO, _SERVO_RATE, _LOAD, _LOAD_RATE = [6, 7], [16, 17], [8, 9], [18, 19]


class StateEstimator:
    """The onboard estimate of the 20 states from the five sensors (math only).

    Two stages, as on the vehicle (Section 6.3): the attitude filter turns the IMU into
    an attitude and bias-corrected Euler rates; a Kalman filter on the linearized
    vehicle-and-pendulum model (:class:`LinearVehicleModel`) fuses them with motion
    capture, sonar, encoders and the camera. Between camera frames the load angles are
    predicted by the pendulum rows of the model from the vehicle's estimated motion and
    the commanded input.

    ``step(memory, measurements, u)`` advances both by one period and fuses every
    sensor whose sample index changed (or that is continuous); ``estimate(memory)``
    returns x̂ (20, order of (2.53)). The memory is a flat vector (:data:`MEMORY_SIZE`).
    """

    def __init__(self, settings: StateEstimatorSettings, model: LinearVehicleModel) -> None:
        self.settings = settings
        self.model = model

    def initial_memory(self) -> NDArray[np.float64]:
        m = np.zeros(MEMORY_SIZE)
        m[_M_COUNTS] = -2.0
        return m

    @staticmethod
    def _fresh(count: float, last: float) -> bool:
        return count < 0 or count != last

    def _initial_kf(self, meas: Measurements) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        s, cont, xs = self.settings, self.settings.continuous, self.model.x_star
        z = np.zeros(KF_SIZE)
        var = np.ones(KF_SIZE)
        z[_POSITION], var[_POSITION] = meas.position[:3] - xs[_POSITION], s.position_std**2
        z[_SERVO], var[_SERVO] = meas.encoders[:2] - xs[_SERVO], s.encoder_std**2
        z[_LOAD], var[_LOAD] = meas.camera[:2] - xs[_LOAD], s.camera_var
        z[_ATTITUDE], var[_ATTITUDE] = meas.imu[:3] - xs[_ATTITUDE], s.attitude.attitude_std**2
        z[_ATTITUDE_RATE] = euler_rates(meas.imu[:3], meas.imu[3:6])
        var[_ATTITUDE_RATE] = s.attitude.gyro_std**2 + s.attitude.bias_std**2
        for channel, rates, size in ((2, [10, 11, 12], 3), (3, _SERVO_RATE, 2), (4, _LOAD_RATE, 2)):
            if cont[channel]:
                source = (meas.position, meas.sonar, meas.position, meas.encoders, meas.camera)[channel]
                z[rates], var[rates] = source[size:2 * size], 0.0
            else:
                var[rates] = 0.25
        var[dynamics.NX:] = 1.0
        return z, np.diag(var)

    def _age(self, sensor: int, count: float, time: float) -> float:
        """How long before ``time`` [s] the sample ``count`` of ``sensor`` was taken (0 if continuous)."""
        return 0.0 if count < 0 or self.settings.continuous[sensor] else max(0.0, time - count / self.settings.rates[sensor])

    def step(
        self, memory: NDArray[np.float64], meas: Measurements, u: ArrayLike, time: float | None = None,
    ) -> NDArray[np.float64]:
        """One estimator period ending at ``time`` [s]: predict with the gyro and the linearized model, then
        correct with every fresh sample. A sample taken ``age`` s before ``time`` is brought to ``time`` with
        the estimated rate (y + age·ẏ̂) before it is fused; ``time`` None: samples are taken as current."""
        s = self.settings
        m = np.array(memory, dtype=float)
        cont = s.continuous
        xs = self.model.x_star
        counts = np.array([meas.imu[-1], meas.sonar[-1], meas.position[-1], meas.encoders[-1], meas.camera[-1]])
        fresh = [self._fresh(c, last_c) for c, last_c in zip(counts, m[_M_COUNTS])]
        if m[_M_INIT] == 0.0:
            xa, Pa = attitude_initial(meas.imu[:3], s.attitude)
            z, P = self._initial_kf(meas)
            m[_M_INIT] = 1.0
        else:
            xa, Pa = m[_M_ATT_X].copy(), m[_M_ATT_P].reshape(6, 6).copy()
            z, P = m[_M_KF_X].copy(), m[_M_KF_P].reshape(KF_SIZE, KF_SIZE).copy()
            xa, Pa = attitude_predict(xa, Pa, meas.imu[3:6], s.period, s.attitude)
            z, P = self.model.predict(z, P, u)
            if fresh[0]:
                xa, Pa = kalman_update(xa, Pa, [0, 1, 2], meas.imu[:3], s.attitude.attitude_std**2)
                z, P = kalman_update(z, P, _ATTITUDE, xa[:3] - xs[_ATTITUDE], np.diag(Pa)[:3])
                rate_var = s.attitude.gyro_std**2 + np.diag(Pa)[3:]
                z, P = kalman_update(z, P, _ATTITUDE_RATE, euler_rates(xa[:3], meas.imu[3:6] - xa[3:]), rate_var)
            t = (self.tick(m) * s.period) if time is None else time
            age = [0.0] * 5 if time is None else [self._age(i, counts[i], t) for i in range(5)]
            if fresh[2]:
                y = meas.position[:3] - xs[_POSITION] + age[2] * z[[10, 11, 12]]
                z, P = kalman_update(z, P, _POSITION, y, s.position_std**2)
                if cont[2]:
                    z, P = kalman_update(z, P, [10, 11, 12], meas.position[3:6], 0.0)
            if fresh[1]:
                z, P = kalman_update(z, P, [2], meas.sonar[:1] - xs[2] + age[1] * z[[12]], s.sonar_std**2)
            if fresh[3]:
                y = meas.encoders[:2] - xs[_SERVO] + age[3] * z[_SERVO_RATE]
                z, P = kalman_update(z, P, _SERVO, y, s.encoder_std**2)
                if cont[3]:
                    z, P = kalman_update(z, P, _SERVO_RATE, meas.encoders[2:4], 0.0)
            if fresh[4]:
                y = meas.camera[:2] - xs[_LOAD] + age[4] * z[_LOAD_RATE]
                z, P = kalman_update(z, P, _LOAD, y, s.camera_var)
                if cont[4]:
                    z, P = kalman_update(z, P, _LOAD_RATE, meas.camera[2:4], 0.0)
        m[_M_ATT_X], m[_M_ATT_P] = xa, Pa.ravel()
        m[_M_KF_X], m[_M_KF_P] = z, P.ravel()
        m[_M_COUNTS] = counts
        m[_M_TICK] += 1.0
        return m

    def estimate(self, memory: NDArray[np.float64]) -> NDArray[np.float64]:
        """x̂ (20) = x* + δx̂."""
        return self.model.x_star + memory[_M_KF_X][: dynamics.NX]

    @staticmethod
    def tick(memory: NDArray[np.float64]) -> int:
        """Number of periods already processed."""
        return int(memory[_M_TICK])
