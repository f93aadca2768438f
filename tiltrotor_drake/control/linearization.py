"""The linear error model of Section 2.7: A(a), B of (2.62), integral and incremental augmentation.

Everything here is plain math (numpy + Drake's AutoDiffXd); no Drake system is built.

* :func:`linearize` differentiates the plant's own equations of motion
  (:func:`tiltrotor_drake.model.dynamics.state_derivative`, the code ``TiltrotorPlant_[AutoDiffXd]``
  runs) at a point (x_r, u_r) with AutoDiffXd. Nothing is typed in from Appendix A.
  Where the two differ, Appendix A.1 is the one that is off: its load-damping entries
  (∂γ̈₁/∂γ̇₁ = −0.00031661, ∂θ̈/∂γ̇₂ = 0.00051) are 1000× smaller than μ_γ = 0.005 N·m·s
  gives here (−0.3166): the dissertation's simulation probably entered 0.005 in mN·m·s.
  μ_α agrees. Measured with A.1's damping in the plant: it does not change the Chapter 5
  γ MSEs (they sit on the static floor); it makes the MPCs' x MSE worse.
* Along a reference with constant φ*, θ*, ψ, α*, γ* (2.60) the Jacobian is affine in
  a = [ẍ_r, ÿ_r, z̈_r, 1]: the dynamics do not depend on the translational velocity
  (Galilean invariance, μ_x = μ_y = μ_z = 0), the reference has zero angular rates, and
  u_r (2.61) is linear in q̈_r. :class:`AffineErrorModel` evaluates the basis once and
  combines it per step; :func:`online_error_model` linearizes at the actual reference
  for the cases where this does not hold (a yaw-varying reference).
* :func:`augment_integral` is (2.63–2.64) (24 states, C selects x, y, z, ψ);
  :func:`discretize` is (2.65) with the sign erratum fixed (forward Euler
  A_z = I + A_a·t_s, B_z = B_a·t_s) or an exact zero-order hold;
  :func:`augment_incremental` is (4.1–4.2): state [x̃_a(k); ũ(k−1)] (28), input Δu.
* :class:`Weights` holds Σ_ρ (24) and Σ_λ (4) of (4.43–4.45) in SI units.

Units: states in the order of (2.53) (m, rad, m/s, rad/s) followed by the integral
states (m·s, rad·s); inputs (f_r, f_l, τ_r, τ_l) in N and N·m; time in s.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

from tiltrotor_drake.model import dynamics
from tiltrotor_drake.model.equilibrium import Equilibrium, hover_equilibrium, reference_input, reference_state
from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.model.trajectories import TrajectorySample

#: Sample time of the controllers [s] (Sections 4.3.3, 6.4.3).
SAMPLE_TIME: float = 0.012
#: Indices (in the 20-state vector) of the integrated outputs x, y, z, ψ (C of (2.62)).
INTEGRATED_STATES: tuple[int, ...] = (0, 1, 2, 5)
#: Number of states of the error model (2.62), the integral-augmented model (2.64), the incremental model (4.1).
NX: int = dynamics.NX
NX_AUGMENTED: int = NX + len(INTEGRATED_STATES)
NX_INCREMENTAL: int = NX_AUGMENTED + dynamics.NU
NU: int = dynamics.NU
#: Acceleration box of (4.48) [m/s²]: each of ẍ_r, ÿ_r, z̈_r in [−0.5, 0.5].
DEFAULT_ACCELERATION_BOX: tuple[tuple[float, float], ...] = ((-0.5, 0.5), (-0.5, 0.5), (-0.5, 0.5))


class Discretization(enum.Enum):
    """How the continuous error model is sampled."""

    FORWARD_EULER = "forward_euler"  #: A_z = I + A·t_s, B_z = B·t_s, as in (2.65) (sign corrected)
    ZERO_ORDER_HOLD = "zoh"  #: exact: [A_z B_z; 0 I] = expm([A B; 0 0]·t_s)


class ModelKind(enum.Enum):
    """Which discrete prediction model a design is for."""

    NONINCREMENTAL = "nonincremental"  #: 24 states x̃_a, input ũ (NI-SSMPC, LQR)
    INCREMENTAL = "incremental"  #: 28 states [x̃_a; ũ(k−1)], input Δu (I-SSMPC)

    @property
    def num_states(self) -> int:
        """Number of states of the model (24 or 28)."""
        return NX_AUGMENTED if self is ModelKind.NONINCREMENTAL else NX_INCREMENTAL


# ----------------------------------------------------------------------------- validation helpers
def _matrix(name: str, value: ArrayLike, shape: tuple[int, ...]) -> NDArray[np.float64]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a numeric array of shape {shape}, got {value!r}") from None
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def validate_acceleration_box(box: ArrayLike) -> NDArray[np.float64]:
    """Check an acceleration box ((lo, hi) for ẍ, ÿ, z̈) [m/s²]; returns a 3×2 array.

    Raises ``ValueError`` for a wrong shape, non-finite bounds or lower > upper.
    """
    arr = _matrix("acceleration box", box, (3, 2))
    for axis, (lo, hi) in zip("xyz", arr):
        if lo > hi:
            raise ValueError(f"acceleration box: lower bound {lo} > upper bound {hi} on {axis}dd")
    return arr


def box_vertices(box: ArrayLike = DEFAULT_ACCELERATION_BOX) -> NDArray[np.float64]:
    """The 2³ = 8 vertices (8×3) of an acceleration box [m/s²] (duplicates kept if lo == hi)."""
    arr = validate_acceleration_box(box)
    return np.array([[arr[0, i], arr[1, j], arr[2, k]] for i in (0, 1) for j in (0, 1) for k in (0, 1)])


# ----------------------------------------------------------------------------- linearization
def linearize(
    x: ArrayLike, u: ArrayLike, params: TiltrotorParams
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A = ∂f/∂x_s and B = ∂f/∂u of (2.55) at (x, u), by AutoDiffXd.

    Parameters
    ----------
    x : (20,) state (2.53) [m, rad, m/s, rad/s].
    u : (4,) input [N, N, N·m, N·m].
    params : the plant's parameters.

    Returns
    -------
    A : (20, 20) [1/s, 1/s²]; B : (20, 4) [1/(kg·s)…].
    """
    x = _matrix("x", x, (NX,))
    u = _matrix("u", u, (NU,))
    z = InitializeAutoDiff(np.concatenate([x, u])).ravel()
    f = dynamics.state_derivative(z[:NX], z[NX:], params)
    J = ExtractGradient(np.asarray(f))
    if not np.all(np.isfinite(ExtractValue(np.asarray(f)))):
        raise ValueError("linearize: the state derivative is not finite at this point")
    return J[:, :NX].copy(), J[:, NX:].copy()


def reference_point(
    sample: TrajectorySample, equilibrium: Equilibrium, params: TiltrotorParams
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(x_r, u_r) of (2.60–2.61) for one trajectory sample."""
    return reference_state(sample, equilibrium), reference_input(sample, equilibrium, params)


def online_error_model(
    sample: TrajectorySample, params: TiltrotorParams, equilibrium: Equilibrium | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A(t), B of (2.62) linearized at this sample's (x_r, u_r) (any reference, ~4 ms)."""
    equilibrium = equilibrium if equilibrium is not None else hover_equilibrium(params)
    x_r, u_r = reference_point(sample, equilibrium, params)
    return linearize(x_r, u_r, params)


def _sample_with_acceleration(acceleration: ArrayLike, yaw: float) -> TrajectorySample:
    acc = np.asarray(acceleration, dtype=float)
    return TrajectorySample(np.zeros(3), np.zeros(3), acc.copy(), float(yaw))


@dataclass(frozen=True, eq=False)
class AffineErrorModel:
    """A(a) = A₀ + Σⱼ aⱼ·Aⱼ and constant B, for references with constant angles (2.60).

    Build with :meth:`build`. The basis is exact (not a fit): it is the AutoDiff Jacobian
    at a = 0 and the differences at a = eⱼ, and A is affine in a along such references.

    Attributes
    ----------
    A0 : (20, 20) Jacobian at zero reference acceleration (hover at ``yaw``).
    A_acceleration : (3, 20, 20) ∂A/∂ẍ_r, ∂A/∂ÿ_r, ∂A/∂z̈_r [per m/s²].
    B : (20, 4) input Jacobian (independent of a).
    yaw : reference yaw ψ_r [rad] the basis was computed at.
    """

    A0: NDArray[np.float64]
    A_acceleration: NDArray[np.float64]
    B: NDArray[np.float64]
    yaw: float = 0.0

    @classmethod
    def build(
        cls, params: TiltrotorParams | None = None, yaw: float = 0.0, equilibrium: Equilibrium | None = None
    ) -> "AffineErrorModel":
        """Linearize at a = 0 and a = e_x, e_y, e_z (four AutoDiff evaluations) at yaw ``yaw`` [rad]."""
        params = params if params is not None else TiltrotorParams()
        equilibrium = equilibrium if equilibrium is not None else hover_equilibrium(params)
        A0, B = online_error_model(_sample_with_acceleration(np.zeros(3), yaw), params, equilibrium)
        basis = []
        for j in range(3):
            e = np.zeros(3)
            e[j] = 1.0
            Aj, _ = online_error_model(_sample_with_acceleration(e, yaw), params, equilibrium)
            basis.append(Aj - A0)
        return cls(A0, np.array(basis), B, float(yaw))

    def A(self, acceleration: ArrayLike) -> NDArray[np.float64]:
        """A(a) (20×20) for the reference acceleration (ẍ_r, ÿ_r, z̈_r) [m/s²]."""
        a = _matrix("acceleration", acceleration, (3,))
        return self.A0 + np.tensordot(a, self.A_acceleration, axes=1)

    def appendix_columns(self) -> NDArray[np.float64]:
        """The basis in the layout of Appendix A.1: (20, 20, 4), last axis over a = [ẍ, ÿ, z̈, 1]."""
        return np.concatenate([np.moveaxis(self.A_acceleration, 0, -1), self.A0[:, :, None]], axis=-1)


# ----------------------------------------------------------------------------- augmentation
def output_matrix() -> NDArray[np.float64]:
    """C of (2.62) (4×20): selects x, y, z, ψ."""
    C = np.zeros((len(INTEGRATED_STATES), NX))
    for row, col in enumerate(INTEGRATED_STATES):
        C[row, col] = 1.0
    return C


def augment_integral(A: ArrayLike, B: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(2.63): A_a = [A 0; C 0] (24×24), B_a = [B; 0] (24×4)."""
    A = _matrix("A", A, (NX, NX))
    B = _matrix("B", B, (NX, NU))
    Aa = np.zeros((NX_AUGMENTED, NX_AUGMENTED))
    Aa[:NX, :NX] = A
    Aa[NX:, :NX] = output_matrix()
    Ba = np.zeros((NX_AUGMENTED, NU))
    Ba[:NX] = B
    return Aa, Ba


def discretize(
    A: ArrayLike,
    B: ArrayLike,
    sample_time: float = SAMPLE_TIME,
    method: Discretization = Discretization.FORWARD_EULER,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Sample ẋ = A x + B u with period ``sample_time`` [s] (2.65).

    ``FORWARD_EULER``: A_z = I + A·t_s, B_z = B·t_s. ``ZERO_ORDER_HOLD``: exact for a
    piecewise-constant input.
    """
    A = np.asarray(A, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"A must be square, got shape {A.shape}")
    n = A.shape[0]
    B = np.asarray(B, dtype=float)
    if B.ndim != 2 or B.shape[0] != n:
        raise ValueError(f"B must have {n} rows, got shape {B.shape}")
    if not (math.isfinite(sample_time) and sample_time > 0.0):
        raise ValueError(f"sample_time must be positive, got {sample_time}")
    if not isinstance(method, Discretization):
        raise ValueError(f"method must be a Discretization, got {method!r}")
    if method is Discretization.FORWARD_EULER:
        return np.eye(n) + A * sample_time, B * sample_time
    m = B.shape[1]
    big = np.zeros((n + m, n + m))
    big[:n, :n] = A
    big[:n, n:] = B
    E = scipy.linalg.expm(big * sample_time)
    return E[:n, :n], E[:n, n:]


def augment_incremental(A_z: ArrayLike, B_z: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(4.1): Ā_z = [A_z B_z; 0 I] (28×28), B̄_z = [B_z; I] (28×4); state [x̃_a(k); ũ(k−1)], input Δu(k)."""
    A_z = _matrix("A_z", A_z, (NX_AUGMENTED, NX_AUGMENTED))
    B_z = _matrix("B_z", B_z, (NX_AUGMENTED, NU))
    A_bar = np.zeros((NX_INCREMENTAL, NX_INCREMENTAL))
    A_bar[:NX_AUGMENTED, :NX_AUGMENTED] = A_z
    A_bar[:NX_AUGMENTED, NX_AUGMENTED:] = B_z
    A_bar[NX_AUGMENTED:, NX_AUGMENTED:] = np.eye(NU)
    B_bar = np.vstack([B_z, np.eye(NU)])
    return A_bar, B_bar


@dataclass(frozen=True, eq=False)
class DiscreteErrorModel:
    """The sampled, augmented error model of Chapter 4 built on an :class:`AffineErrorModel`.

    ``model(a, kind)`` returns (A_z(a), B_z) for the 24-state model (input ũ) or
    (Ā_z(a), B̄_z) for the 28-state incremental model (input Δu).

    Attributes
    ----------
    affine : the continuous affine basis.
    sample_time : t_s [s].
    method : discretization.
    """

    affine: AffineErrorModel
    sample_time: float = SAMPLE_TIME
    method: Discretization = Discretization.FORWARD_EULER

    def __post_init__(self) -> None:
        if not (math.isfinite(self.sample_time) and self.sample_time > 0.0):
            raise ValueError(f"DiscreteErrorModel.sample_time must be positive, got {self.sample_time}")
        if not isinstance(self.method, Discretization):
            raise ValueError(f"DiscreteErrorModel.method must be a Discretization, got {self.method!r}")

    @classmethod
    def build(
        cls,
        params: TiltrotorParams | None = None,
        sample_time: float = SAMPLE_TIME,
        method: Discretization = Discretization.FORWARD_EULER,
        yaw: float = 0.0,
    ) -> "DiscreteErrorModel":
        """Linearize the plant (four AutoDiff evaluations) and wrap the basis."""
        return cls(AffineErrorModel.build(params, yaw=yaw), sample_time, method)

    def from_continuous(
        self, A: ArrayLike, B: ArrayLike, kind: ModelKind = ModelKind.NONINCREMENTAL
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Augment and sample a continuous (A, B) (e.g. from :func:`online_error_model`)."""
        Az, Bz = discretize(*augment_integral(A, B), self.sample_time, self.method)
        if kind is ModelKind.INCREMENTAL:
            return augment_incremental(Az, Bz)
        if kind is not ModelKind.NONINCREMENTAL:
            raise ValueError(f"kind must be a ModelKind, got {kind!r}")
        return Az, Bz

    def model(
        self, acceleration: ArrayLike, kind: ModelKind = ModelKind.NONINCREMENTAL
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(A_z(a), B_z) or (Ā_z(a), B̄_z) at reference acceleration a = (ẍ_r, ÿ_r, z̈_r) [m/s²]."""
        return self.from_continuous(self.affine.A(acceleration), self.affine.B, kind)

    def vertices(
        self, box: ArrayLike = DEFAULT_ACCELERATION_BOX, kind: ModelKind = ModelKind.NONINCREMENTAL
    ) -> tuple[list[NDArray[np.float64]], NDArray[np.float64]]:
        """The discrete A at the 8 vertices of ``box`` and the (common) discrete B."""
        mats = [self.model(a, kind) for a in box_vertices(box)]
        return [m[0] for m in mats], mats[0][1]


# ----------------------------------------------------------------------------- weights
def _diagonal_or_matrix(name: str, value: ArrayLike, n: int) -> NDArray[np.float64]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {n} numbers or a {n}×{n} matrix, got {value!r}") from None
    if arr.shape == (n,):
        arr = np.diag(arr)
    if arr.shape != (n, n):
        raise ValueError(f"{name} must be {n} numbers or a {n}×{n} matrix, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    if not np.allclose(arr, arr.T, rtol=1e-12, atol=1e-14):
        raise ValueError(f"{name} must be symmetric")
    return 0.5 * (arr + arr.T)


def _check_definite(name: str, value: NDArray[np.float64], strict: bool) -> None:
    lam = float(np.linalg.eigvalsh(value).min())
    if strict and lam <= 0.0:
        raise ValueError(f"{name} must be positive definite (smallest eigenvalue {lam:.3g})")
    if not strict and lam < -1e-12 * max(1.0, float(np.abs(value).max())):
        raise ValueError(f"{name} must be positive semidefinite (smallest eigenvalue {lam:.3g})")


#: The 20 state weights of (4.44) (dimensionless per unit of each state, SI).
SIGMA_RHO_STATES: tuple[float, ...] = (
    2.0, 2.0, 2.0, 3 / math.pi**2, 4 / math.pi**2, 5 / math.pi**2, 1 / math.pi**2, 1 / math.pi**2,
    5 / math.pi**2, 5 / math.pi**2,
    1 / 4, 1 / 4, 1 / 4, 1 / (9 * math.pi**2), 1 / (9 * math.pi**2), 1 / (9 * math.pi**2),
    1 / (100 * math.pi**2), 1 / (100 * math.pi**2), 1 / (9 * math.pi**2), 1 / (9 * math.pi**2),
)  # fmt: skip
#: The 4 integral weights of (4.45).
SIGMA_RHO_INTEGRALS: tuple[float, ...] = (6.0, 6.0, 6.0, 150 / math.pi**2)
#: Maximum thrust [N] and servo torque [N·m] used in (4.43) (17000 mN, 2000 mN·m).
MAX_THRUST: float = 17.0
MAX_SERVO_TORQUE: float = 2.0


@dataclass(frozen=True, eq=False)
class Weights:
    """Stage weights Σ_ρ (states) and Σ_λ (inputs) of the error model, SI units.

    Attributes
    ----------
    sigma_rho : (24, 24) symmetric positive definite; a 24-vector is read as a diagonal.
        Weight on x̃_a = [x̃_s (2.53 units); ∫x̃, ∫ỹ, ∫z̃ [m·s]; ∫ψ̃ [rad·s]].
    sigma_lambda : (4, 4) symmetric positive definite; a 4-vector is read as a diagonal.
        Weight on ũ = (f̃_r, f̃_l [N], τ̃_r, τ̃_l [N·m]) (or on Δu for the incremental model).
    previous_input : (4, 4) symmetric positive semidefinite, default 0: weight on the
        ũ(k−1) block of the 28-state incremental state (the dissertation weighs only x̃_a).
    """

    sigma_rho: NDArray[np.float64]
    sigma_lambda: NDArray[np.float64]
    previous_input: NDArray[np.float64] = field(default_factory=lambda: np.zeros((NU, NU)))

    def __post_init__(self) -> None:
        rho = _diagonal_or_matrix("Weights.sigma_rho", self.sigma_rho, NX_AUGMENTED)
        lam = _diagonal_or_matrix("Weights.sigma_lambda", self.sigma_lambda, NU)
        prev = _diagonal_or_matrix("Weights.previous_input", self.previous_input, NU)
        _check_definite("Weights.sigma_rho", rho, strict=True)
        _check_definite("Weights.sigma_lambda", lam, strict=True)
        _check_definite("Weights.previous_input", prev, strict=False)
        for name, value in (("sigma_rho", rho), ("sigma_lambda", lam), ("previous_input", prev)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @classmethod
    def dissertation(cls, equilibrium: Equilibrium | None = None) -> "Weights":
        """(4.43–4.45) in SI: Σ_λ = diag(1/(17 − f_r*)², 1/(17 − f_l*)², 1/2², 1/2²),
        Σ_ρ = (4.44) followed by [6, 6, 6, 150/π²]. ``equilibrium`` defaults to the hover
        equilibrium of the default parameters (f_r* ≈ 10.28 N)."""
        eq = equilibrium if equilibrium is not None else hover_equilibrium(TiltrotorParams())
        lam = (
            1 / (MAX_THRUST - eq.f_r) ** 2,
            1 / (MAX_THRUST - eq.f_l) ** 2,
            1 / MAX_SERVO_TORQUE**2,
            1 / MAX_SERVO_TORQUE**2,
        )
        return cls(np.array(SIGMA_RHO_STATES + SIGMA_RHO_INTEGRALS), np.array(lam))

    def state_weight(self, kind: ModelKind = ModelKind.NONINCREMENTAL) -> NDArray[np.float64]:
        """Q for the model: Σ_ρ (24×24) or blkdiag(Σ_ρ, previous_input) (28×28)."""
        if kind is ModelKind.INCREMENTAL:
            return scipy.linalg.block_diag(self.sigma_rho, self.previous_input)
        return np.array(self.sigma_rho)

    def input_weight(self) -> NDArray[np.float64]:
        """R = Σ_λ (4×4), on ũ or on Δu."""
        return np.array(self.sigma_lambda)

    def as_vector(self) -> NDArray[np.float64]:
        """All entries flattened (for hashing)."""
        return np.concatenate([self.sigma_rho.ravel(), self.sigma_lambda.ravel(), self.previous_input.ravel()])


def default_weights(params: TiltrotorParams | None = None) -> Weights:
    """:meth:`Weights.dissertation` at the hover equilibrium of ``params``."""
    return Weights.dissertation(hover_equilibrium(params if params is not None else TiltrotorParams()))


def matrix_square_root(name: str, value: ArrayLike) -> NDArray[np.float64]:
    """Symmetric S with SᵀS = value (value symmetric PSD); used for C_z, D_z of (4.46–4.47)."""
    value = np.asarray(value, dtype=float)
    w, V = np.linalg.eigh(0.5 * (value + value.T))
    if w.min() < -1e-12 * max(1.0, abs(w).max()):
        raise ValueError(f"{name} must be positive semidefinite")
    return (V * np.sqrt(np.clip(w, 0.0, None))) @ V.T
