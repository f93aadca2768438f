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
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

from tiltrotor_drake.model import dynamics
from tiltrotor_drake.model.equilibrium import (
    Equilibrium,
    hover_equilibrium,
    reference_input,
    reference_state,
    validate_reference_kind,
)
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


class _ConstantAcceleration:
    """A trajectory from rest at the origin with constant acceleration and heading (a linearization point)."""

    def __init__(self, acceleration: NDArray[np.float64], yaw: float) -> None:
        self.acceleration, self.yaw = acceleration, yaw

    def evaluate(self, t: float) -> TrajectorySample:
        a = self.acceleration
        return TrajectorySample(0.5 * a * t * t, a * t, a.copy(), self.yaw)


def reference_linearization(
    params: TiltrotorParams,
    acceleration: ArrayLike,
    yaw: float = 0.0,
    reference: str = "dissertation",
    equilibrium: Equilibrium | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Continuous A (20×20) and B (20×4) of (2.62) at the reference point of a constant acceleration
    ``acceleration`` = (ẍ_r, ÿ_r, z̈_r) [m/s²] and heading ``yaw`` [rad], the vehicle at rest.

    ``reference``: ``dissertation`` linearizes at (2.60–2.61) (attitude, tilts and load angles of
    hover); ``full_state`` at the angles and inputs that balance the acceleration
    (:func:`~tiltrotor_drake.model.reference_grid.full_state_reference`). At zero acceleration both
    are the hover equilibrium.
    """
    from tiltrotor_drake.model.reference_grid import full_state_reference

    acc = _matrix("acceleration", acceleration, (3,))
    if validate_reference_kind(reference) == "dissertation":
        return online_error_model(_sample_with_acceleration(acc, yaw), params, equilibrium)
    row = full_state_reference(_ConstantAcceleration(acc, float(yaw)), [0.0], params, equilibrium)[0]
    return linearize(row[:NX], row[NX:], params)


def _fit_points(box: ArrayLike) -> NDArray[np.float64]:
    """The 3×3×3 grid of accelerations over ``box`` that the full-state basis is fitted on (each axis
    spread to at least ±:data:`FIT_MIN_HALF_WIDTH` about its centre, so that every slope is determined)."""
    arr = validate_acceleration_box(box)
    axes = []
    for lo, hi in arr:
        c, h = 0.5 * (lo + hi), max(0.5 * (hi - lo), FIT_MIN_HALF_WIDTH)
        axes.append((c - h, c, c + h))
    return np.array([[x, y, z] for x in axes[0] for y in axes[1] for z in axes[2]])


#: Smallest half-width [m/s²] of an axis of the grid the full-state basis is fitted on.
FIT_MIN_HALF_WIDTH: float = 0.05


@dataclass(frozen=True, eq=False)
class AffineErrorModel:
    """A(a) = A₀ + Σⱼ aⱼ·Aⱼ and constant B along a trajectory's reference.

    Build with :meth:`build`. For the ``dissertation`` reference (2.60, constant angles) the basis
    is exact (not a fit): the AutoDiff Jacobian at a = 0 and the differences at a = eⱼ, and A is
    affine in a along such references. For the ``full_state`` reference the angles and inputs of
    the linearization point move with a, and A is not affine: A₀ is the Jacobian at hover
    (a = 0, exact), and the Aⱼ are the least-squares slopes of A(a) − A₀ over a 3×3×3 grid of the
    design box; :attr:`fit_residual` is the largest entry of the fit's error on that grid. B is
    the input Jacobian at hover for both (``full_state``: it moves with the rotor tilts; the
    largest change on the grid is :attr:`B_variation`).

    Attributes
    ----------
    A0 : (20, 20) Jacobian at zero reference acceleration (hover at ``yaw``).
    A_acceleration : (3, 20, 20) ∂A/∂ẍ_r, ∂A/∂ÿ_r, ∂A/∂z̈_r [per m/s²].
    B : (20, 4) input Jacobian at hover.
    yaw : reference yaw ψ_r [rad] the basis was computed at.
    reference : ``dissertation`` or ``full_state``: the reference it is linearized along.
    box : the acceleration box the ``full_state`` basis was fitted over (None for ``dissertation``).
    fit_residual : largest |A(a) − (A₀ + Σ aⱼAⱼ)| over the fit grid (0 for ``dissertation``).
    B_variation : largest |B(a) − B| over the fit grid (0 for ``dissertation``).
    vertex_A, vertex_B : ``full_state`` only: the exact (A, B) at the 8 vertices of ``box``
        (order of :func:`box_vertices`), which the terminal-cost LMI is imposed on
        (:meth:`DiscreteErrorModel.vertices`): the fit is off by up to :attr:`fit_residual` there,
        enough to move A_z + B_z·K's eigenvalues across the unit circle.
    """

    A0: NDArray[np.float64]
    A_acceleration: NDArray[np.float64]
    B: NDArray[np.float64]
    yaw: float = 0.0
    reference: str = "dissertation"
    box: tuple[tuple[float, float], ...] | None = None
    fit_residual: float = 0.0
    B_variation: float = 0.0
    vertex_A: NDArray[np.float64] | None = None
    vertex_B: NDArray[np.float64] | None = None

    @classmethod
    def build(
        cls, params: TiltrotorParams | None = None, yaw: float = 0.0, equilibrium: Equilibrium | None = None,
        reference: str = "dissertation", box: ArrayLike = DEFAULT_ACCELERATION_BOX,
    ) -> "AffineErrorModel":
        """Linearize at a = 0 and a = e_x, e_y, e_z (``dissertation``: four AutoDiff evaluations) or
        fit over the grid of ``box`` (``full_state``: 27 full-state points) at yaw ``yaw`` [rad]."""
        params = params if params is not None else TiltrotorParams()
        equilibrium = equilibrium if equilibrium is not None else hover_equilibrium(params)
        if validate_reference_kind(reference) == "full_state":
            return cls._fit_full_state(params, float(yaw), equilibrium, box)
        A0, B = online_error_model(_sample_with_acceleration(np.zeros(3), yaw), params, equilibrium)
        basis = []
        for j in range(3):
            e = np.zeros(3)
            e[j] = 1.0
            Aj, _ = online_error_model(_sample_with_acceleration(e, yaw), params, equilibrium)
            basis.append(Aj - A0)
        return cls(A0, np.array(basis), B, float(yaw))

    @classmethod
    def _fit_full_state(cls, params: TiltrotorParams, yaw: float, equilibrium: Equilibrium,
                        box: ArrayLike) -> "AffineErrorModel":
        A0, B = reference_linearization(params, np.zeros(3), yaw, "full_state", equilibrium)
        points = _fit_points(box)
        pairs = [reference_linearization(params, a, yaw, "full_state", equilibrium) for a in points]
        dA = np.array([A - A0 for A, _ in pairs]).reshape(len(points), -1)
        slopes, *_ = np.linalg.lstsq(points, dA, rcond=None)
        basis = slopes.reshape(3, NX, NX)
        residual = float(np.abs(dA - points @ slopes).max())
        b_var = float(max(np.abs(Bp - B).max() for _, Bp in pairs))
        box_t = tuple((float(lo), float(hi)) for lo, hi in validate_acceleration_box(box))
        corners = [reference_linearization(params, a, yaw, "full_state", equilibrium) for a in box_vertices(box_t)]
        return cls(A0, basis, B, yaw, "full_state", box_t, residual, b_var,
                   np.array([A for A, _ in corners]), np.array([Bv for _, Bv in corners]))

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
        reference: str = "dissertation",
        box: ArrayLike = DEFAULT_ACCELERATION_BOX,
    ) -> "DiscreteErrorModel":
        """Linearize the plant along ``reference`` (:meth:`AffineErrorModel.build`; ``box`` is the
        acceleration box a ``full_state`` basis is fitted over) and wrap the basis."""
        return cls(AffineErrorModel.build(params, yaw=yaw, reference=reference, box=box), sample_time, method)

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
        """The discrete A at the 8 vertices of ``box`` and the (common) discrete B (at hover).

        ``dissertation``: A_z(a) of the affine basis (exact). ``full_state`` over the box the basis
        was fitted on: the exact linearizations at the vertices (:attr:`AffineErrorModel.vertex_A`);
        over another box, ``ValueError`` (build the model for that box).
        """
        if self.affine.reference == "full_state":
            arr = validate_acceleration_box(box)
            if self.affine.vertex_A is None or not np.array_equal(arr, np.asarray(self.affine.box)):
                raise ValueError(f"this full-state error model was fitted over {self.affine.box}, not {arr.tolist()}: "
                                 "build one for that box (DiscreteErrorModel.build(..., box=...))")
            mats = [self.from_continuous(A, self.affine.B, kind) for A in self.affine.vertex_A]
            return [m[0] for m in mats], mats[0][1]
        mats = [self.model(a, kind) for a in box_vertices(box)]
        return [m[0] for m in mats], mats[0][1]

    def vertex_models(
        self, box: ArrayLike = DEFAULT_ACCELERATION_BOX, kind: ModelKind = ModelKind.NONINCREMENTAL
    ) -> tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]]:
        """The discrete (A, B) at each of the 8 vertices of ``box``: for ``full_state`` each with its own
        exact B (the rotor tilts move with the acceleration), else the common B of :meth:`vertices`."""
        A_list, B = self.vertices(box, kind)
        if self.affine.reference != "full_state":
            return A_list, [B] * len(A_list)
        mats = [self.from_continuous(A, Bv, kind) for A, Bv in zip(self.affine.vertex_A, self.affine.vertex_B)]
        return [m[0] for m in mats], [m[1] for m in mats]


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
#: Groups of the 24 weighted states (indices into x̃_a) that :meth:`Weights.scaled` scales together.
STATE_WEIGHT_GROUPS: dict[str, tuple[int, ...]] = {
    "position": (0, 1, 2),
    "attitude": (3, 4),
    "heading": (5,),
    "tilt": (6, 7),
    "load": (8, 9),
    "velocity": (10, 11, 12),
    "angular_rate": (13, 14, 15),
    "tilt_rate": (16, 17),
    "load_rate": (18, 19),
    "integral_position": (20, 21, 22),
    "integral_heading": (23,),
}
#: Groups of the 4 inputs (f_r, f_l, τ_r, τ_l) that :meth:`Weights.scaled` scales together.
INPUT_WEIGHT_GROUPS: dict[str, tuple[int, ...]] = {"thrust": (0, 1), "torque": (2, 3)}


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
    def dissertation(cls, equilibrium: Equilibrium | None = None, thrust_max: float = MAX_THRUST,
                     torque_max: float = MAX_SERVO_TORQUE) -> "Weights":
        """(4.43–4.45) in SI: Σ_λ = diag(1/(f_max − f_r*)², 1/(f_max − f_l*)², 1/τ_max², 1/τ_max²),
        Σ_ρ = (4.44) followed by [6, 6, 6, 150/π²]. ``equilibrium`` defaults to the hover
        equilibrium of the default parameters (f_r* ≈ 10.28 N); f_max = ``thrust_max`` [N] and
        τ_max = ``torque_max`` [N·m] are the vehicle's capability (17 N and 2 N·m in (4.43)).
        Raises ``ValueError`` when f_max does not exceed the hover thrusts (the vehicle cannot hover)."""
        eq = equilibrium if equilibrium is not None else hover_equilibrium(TiltrotorParams())
        thrust_max, torque_max = float(thrust_max), float(torque_max)
        if not (math.isfinite(torque_max) and torque_max > 0.0):
            raise ValueError(f"torque_max must be positive, got {torque_max}")
        if not (math.isfinite(thrust_max) and thrust_max > max(eq.f_r, eq.f_l)):
            raise ValueError(f"thrust_max {thrust_max:g} N must exceed the hover thrusts "
                             f"({eq.f_r:.4g} N, {eq.f_l:.4g} N): the vehicle cannot hover")
        lam = (
            1 / (thrust_max - eq.f_r) ** 2,
            1 / (thrust_max - eq.f_l) ** 2,
            1 / torque_max**2,
            1 / torque_max**2,
        )
        return cls(np.array(SIGMA_RHO_STATES + SIGMA_RHO_INTEGRALS), np.array(lam))

    def scaled(self, groups: Mapping[str, float]) -> "Weights":
        """A copy with the weights of named groups multiplied by their factors (rows and columns
        of Σ_ρ or Σ_λ scaled by √factor, so a diagonal entry is multiplied by the factor).

        ``groups`` maps names of :data:`STATE_WEIGHT_GROUPS` and :data:`INPUT_WEIGHT_GROUPS` to
        positive factors; groups left out keep their weights. Raises ``ValueError`` for an
        unknown group or a factor that is not positive and finite.
        """
        rho = np.ones(NX_AUGMENTED)
        lam = np.ones(NU)
        for name, factor in dict(groups).items():
            factor = float(factor)
            if not (math.isfinite(factor) and factor > 0.0):
                raise ValueError(f"weight group {name!r}: the factor must be positive and finite, got {factor}")
            if name in STATE_WEIGHT_GROUPS:
                rho[list(STATE_WEIGHT_GROUPS[name])] *= factor
            elif name in INPUT_WEIGHT_GROUPS:
                lam[list(INPUT_WEIGHT_GROUPS[name])] *= factor
            else:
                known = sorted(STATE_WEIGHT_GROUPS) + sorted(INPUT_WEIGHT_GROUPS)
                raise ValueError(f"unknown weight group {name!r}; one of {known}")
        r, q = np.sqrt(rho), np.sqrt(lam)
        return Weights(self.sigma_rho * np.outer(r, r), self.sigma_lambda * np.outer(q, q), self.previous_input)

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
    """:meth:`Weights.dissertation` at the hover equilibrium of ``params``, with its actuator capability
    (``thrust_max``, ``torque_max``)."""
    params = params if params is not None else TiltrotorParams()
    return Weights.dissertation(hover_equilibrium(params), params.thrust_max, params.torque_max)


def matrix_square_root(name: str, value: ArrayLike) -> NDArray[np.float64]:
    """Symmetric S with SᵀS = value (value symmetric PSD); used for C_z, D_z of (4.46–4.47)."""
    value = np.asarray(value, dtype=float)
    w, V = np.linalg.eigh(0.5 * (value + value.T))
    if w.min() < -1e-12 * max(1.0, abs(w).max()):
        raise ValueError(f"{name} must be positive semidefinite")
    return (V * np.sqrt(np.clip(w, 0.0, None))) @ V.T
