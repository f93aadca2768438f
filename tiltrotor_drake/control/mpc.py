"""I-SSMPC (Sections 3.1, 4.1) and NI-SSMPC (Sections 3.2, 4.2) on the error model.

Plain math, no Diagram: :class:`IncrementalMpc` and :class:`NonIncrementalMpc` turn the
error state at one sample into the error input, through a dense QP (:mod:`.qp`) built
from the prediction matrices (:mod:`.prediction`). The Drake wrapper is
:mod:`tiltrotor_drake.systems.mpc_controller`.

Error coordinates (Section 2.7): x̃ = [x_s − x_r; ∫C·(x_s − x_r)] (24 states, SI,
order of (2.53) then ∫x̃, ∫ỹ, ∫z̃ [m·s], ∫ψ̃ [rad·s]); ũ = u − u_r [N, N·m]. The tracking
target of the error model is the origin (``SEED_NOTES.md``), so the cost is

    J = Σ_{i=1}^{N−1} x̂(k+i)ᵀ·Σ_ρ·x̂(k+i) + x̂(k+N)ᵀ·L·x̂(k+N) + Σ_{j=0}^{M−1} v(k+j)ᵀ·Σ_λ·v(k+j)

with v = Δũ and x̂ = [x̃; ũ(k−1)] (28 states) for I-SSMPC, v = ũ and x̂ = x̃ for NI-SSMPC:
(3.11)/(3.29) with W_y carrying L in its last block (4.12). Non-zero targets (x̂_r, û_r
of (4.13), (4.33)) are accepted by the math for completeness.

Constraints on every sample of the horizon: inputs u_min ≤ u_r(k+j) + ũ(k+j) ≤ u_max
(4.18), j = 0…M−1, and states x_min ≤ x_r(k+i) + x̃(k+i) ≤ x_max (4.20), i = 1…N, on the
24 states of x̃ (the integral states are bounded directly).

State rows that the fallback LQR's plan already violates are widened to that plan's
prediction (:class:`BoxRelaxation`, default): the box then asks no more than the fallback
achieves on states the 60 ms horizon cannot steer back, and the hard QP stays feasible.

Failure handling (:class:`FallbackLevel`), in order, each logged by name: the hard QP;
a soft QP with one slack per constrained state component (shared over the horizon,
exact ℓ₁ penalty plus a small quadratic term); the previous plan shifted by one
sample; the LQR input. Inputs are clipped to their bounds on the last two levels. The
next sample starts again at the hard QP.
"""

from __future__ import annotations

import dataclasses
import enum
import logging
import math
import time
from dataclasses import dataclass, field, fields
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tiltrotor_drake.control.fast_qp import FastQp, fallback_plan, fused_result, relax_rows_to_plan
from tiltrotor_drake.control.constraints import TABLE3_ANGLE, Arena, StateBox
from tiltrotor_drake.control.kinds import ControllerKind
from tiltrotor_drake.control.linearization import DiscreteErrorModel, ModelKind, Weights, default_weights
from tiltrotor_drake.control.lqr import discrete_lqr
from tiltrotor_drake.control.prediction import _input_response, free_response, input_response, validate_horizons
from tiltrotor_drake.control.qp import (
    _DAQP_STATUS,
    _UNCONSTRAINED,
    DaqpQpSolver,
    QpBackend,
    QpData,
    QpResult,
    QpSolverSettings,
    QpStatus,
    check_solution,
    make_qp_solver,
)
from tiltrotor_drake.control.terminal_cost import TerminalCostSettings, solve_terminal_cost
from tiltrotor_drake.model.params import TiltrotorParams

_log = logging.getLogger(__name__)

#: Physical states (2.53), error states (with the integrals) and inputs.
N_PHYSICAL: int = 20
N_ERROR: int = 24
N_INPUT: int = 4
#: The two MPCs.
MPC_KINDS: tuple[ControllerKind, ...] = (ControllerKind.I_SSMPC, ControllerKind.NI_SSMPC)

_ANGLE = TABLE3_ANGLE
#: The controller wrappers hand the MPC errors and references in the frame of the reference's
#: heading (:mod:`tiltrotor_drake.control.heading`), so the ψ entry bounds the heading *error* ψ − ψ_r
#: and the x, y entries the position in that frame; φ, θ, α, γ are bounded as themselves (a reading
#: of Table 3, whose ±30° on ψ read literally would forbid any heading beyond 30°).
#: Lower bounds of Section 4.3.4 (Table 3 with its columns swapped back): x, y, z [m], 7 angles [rad],
#: 3 velocities [m/s], 7 angular rates [rad/s], 4 integral states.
STATE_LOWER: tuple[float, ...] = (-4.0, -4.0, 0.0) + (-_ANGLE,) * 7 + (-3.0,) * 10 + (-0.5,) * 4
#: Upper bounds of Section 4.3.4, same order as :data:`STATE_LOWER`.
STATE_UPPER: tuple[float, ...] = (4.0, 4.0, 5.5) + (_ANGLE,) * 7 + (3.0,) * 10 + (0.5,) * 4
#: Input bounds of Section 4.3.4: f_r, f_l ∈ [0, 17] N; τ_r, τ_l ∈ [−2, 2] N·m.
INPUT_LOWER: tuple[float, ...] = (0.0, 0.0, -2.0, -2.0)
INPUT_UPPER: tuple[float, ...] = (17.0, 17.0, 2.0, 2.0)


class PredictionModel(enum.Enum):
    """A_z over the horizon."""

    FROZEN = "frozen"  #: A_z(k+j) = A_z(k), as the dissertation (4.7, 4.28)
    TIME_VARYING = "time_varying"  #: A_z(k+j) from the future reference accelerations (4.4, 4.25)


class IntegralLimit(enum.Enum):
    """How the integral-state bounds of Section 4.3.4 (±0.5) are enforced.

    The integral states ξ are the controller's own states, and the input moves ξ(k+i)
    only through four integrations (input → angle → velocity → position → ξ): over a
    60 ms horizon the QP has almost no authority over them. As QP rows, once ξ reaches
    its bound under a sustained disturbance (the Table 4 disturbances need ξ_x ≈ 0.5 m·s
    at hover), the hard QP becomes infeasible and any exact-penalty relaxation drives
    the inputs to their bounds trying to undo it.
    """

    ANTI_WINDUP = "anti_windup"  #: clamp the integrator to its bounds; no integral rows in the QP
    QP_ROWS = "qp_rows"  #: bound ξ(k+1…k+N) in the QP like the other states (literal (4.20))
    NONE = "none"  #: no bound on ξ: neither a clamp nor QP rows


class BoxRelaxation(enum.Enum):
    """What the state box (4.20) asks of a row that the horizon cannot bring back into the box.

    With N = 5 (60 ms) a load swing γ or an attitude already outside ±30° (or about to
    leave it) cannot be brought back within the horizon: the hard QP is infeasible, and the
    soft QP's exact penalty then spends every input on the violation, tilting the vehicle
    until it flips (the all-steps −30 % hover: both MPCs flip where the LQR survives).
    """

    #: Rows that the fallback LQR's plan (its clipped input, held) violates are widened to that
    #: plan's predicted value: the MPC may do no worse on them than its fallback, and is asked
    #: for no more. The hard QP stays feasible; rows the plan meets are unchanged.
    FALLBACK = "fallback"
    NONE = "none"  #: the literal box: a violated row makes the hard QP infeasible (soft QP next)


class FallbackLevel(enum.IntEnum):
    """Which level of the failure handling produced the applied input."""

    HARD_QP = 0
    SOFT_QP = 1
    SHIFTED_PLAN = 2
    LQR = 3


#: Bound once for the per-sample fast path of :meth:`_SsMpc._solve` (frozen dataclasses built without
#: their per-field ``__setattr__``, as ``QpResult.new``, ``Plan.new`` and ``MpcStep.new`` do).
_new_object = object.__new__
_set_attribute = object.__setattr__
_OPTIMAL = QpStatus.OPTIMAL
_DAQP = QpBackend.DAQP
_HARD_QP = FallbackLevel.HARD_QP
_contiguous = np.ascontiguousarray
_FLOAT64 = np.dtype(np.float64)
_X_ERROR_SHAPE = (N_ERROR,)
_U_SHAPE = (N_INPUT,)
#: fused_result's detail of a checked DAQP optimum (exit flag 1).
_DAQP_OPTIMAL = "daqp: " + _DAQP_STATUS[1][1]


def _tuple(name: str, value: ArrayLike, n: int) -> tuple[float, ...]:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (n,) or np.any(np.isnan(arr)):
        raise ValueError(f"{name} must have {n} numbers, got {value!r}")
    return tuple(float(v) for v in arr)


def _positive(name: str, value: float) -> float:
    if isinstance(value, bool) or not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class MpcSettings:
    """Settings of one MPC, validated at construction (errors name the field).

    Attributes
    ----------
    prediction_horizon : int
        N, samples predicted (default 5, Section 4.3.3).
    control_horizon : int
        M ≤ N, moves optimized; the last one is held to the end of the horizon
        (1 for I-SSMPC, 2 for NI-SSMPC: see the two subclasses).
    sample_time : float
        t_s [s] (12 ms); must match the design's discretization.
    input_lower, input_upper : 4 floats
        u_min, u_max [N, N, N·m, N·m] (Section 4.3.4).
    state_lower, state_upper : 24 floats
        x_min, x_max on x_s (20, units of (2.53)) and on the integral states (4);
        ±inf disables a bound.
    input_constraints, state_constraints : bool
        Whether (4.18) and (4.20) enter the QP.
    prediction : PredictionModel
        Frozen A_z(k) or the time-varying A_z(k+j).
    integral_limit : IntegralLimit
        How the integral-state bounds are enforced (default: anti-windup clamp).
    constraint_horizon : int
        Extra samples T after k+N on which the state box is also imposed, predicted with
        the design's terminal policy v = K_t·x̂ (the policy L is designed for). Default 0,
        the dissertation: x̂(k+1…k+N) only. With N = 5 (60 ms) that box on the attitude
        is not recursively feasible: from ≥ 0.8 m of error the MPC drives θ onto its
        bound, holds it there while the rotor tilts drift, and flips (measured, both
        controllers); T = 4…10 recovers from 1.5 m, outside the box. The price: the tail
        ignores the input bounds, so aggressive transients make the hard QP infeasible
        more often, and the tail rows carry larger multipliers (raise ``soft_penalty``
        for an exact soft QP).
    backend : QpBackend
        QP solver (a string is parsed once, here): Clarabel by default (accurate),
        DAQP for the fast path, OSQP.
    soft_penalty : float
        ℓ₁ weight per unit of normalized slack in the soft QP (an exact penalty: it must
        exceed the multipliers of the state constraints).
    soft_quadratic : float
        Quadratic weight on the normalized slacks (keeps the soft QP strictly convex).
    max_plan_shifts : int or None
        Consecutive samples a previous plan may be shifted (default N − 1).
    box_relaxation : BoxRelaxation
        State rows the fallback LQR's plan violates are widened to that plan (default
        ``FALLBACK``), or the literal box (``NONE``).
    qp : QpSolverSettings
        Solver tolerances and the result check.
    """

    prediction_horizon: int = 5
    control_horizon: int = 1
    sample_time: float = 0.012
    input_lower: tuple[float, ...] = INPUT_LOWER
    input_upper: tuple[float, ...] = INPUT_UPPER
    state_lower: tuple[float, ...] = STATE_LOWER
    state_upper: tuple[float, ...] = STATE_UPPER
    input_constraints: bool = True
    state_constraints: bool = True
    prediction: PredictionModel = PredictionModel.FROZEN
    integral_limit: IntegralLimit = IntegralLimit.ANTI_WINDUP
    constraint_horizon: int = 0
    backend: QpBackend = QpBackend.CLARABEL
    soft_penalty: float = 1e3
    soft_quadratic: float = 1.0
    max_plan_shifts: int | None = None
    box_relaxation: BoxRelaxation = BoxRelaxation.FALLBACK
    qp: QpSolverSettings = field(default_factory=QpSolverSettings)
    arena: Arena | None = None
    state_box: StateBox | None = None

    def __post_init__(self) -> None:
        validate_horizons(self.prediction_horizon, self.control_horizon)
        if self.arena is not None or self.state_box is not None:
            arena = self.arena if self.arena is not None else Arena()
            box = self.state_box if self.state_box is not None else StateBox()
            if not isinstance(arena, Arena) or not isinstance(box, StateBox):
                raise ValueError(f"arena must be an Arena and state_box a StateBox, got {arena!r}, {box!r}")
            half = box.half_widths()
            object.__setattr__(self, "state_lower", arena.lower + tuple(-h for h in half))
            object.__setattr__(self, "state_upper", arena.upper + half)
        _positive("sample_time", self.sample_time)
        for name, n in (("input_lower", N_INPUT), ("input_upper", N_INPUT),
                        ("state_lower", N_ERROR), ("state_upper", N_ERROR)):
            object.__setattr__(self, name, _tuple(name, getattr(self, name), n))
        for lo, up in (("input_lower", "input_upper"), ("state_lower", "state_upper")):
            a, b = np.array(getattr(self, lo)), np.array(getattr(self, up))
            if np.any(a > b):
                bad = int(np.argmax(a > b))
                raise ValueError(f"{lo}[{bad}] = {a[bad]} exceeds {up}[{bad}] = {b[bad]}")
        if not np.all(np.isfinite(self.input_lower + self.input_upper)):
            raise ValueError("input_lower and input_upper must be finite")
        for name in ("input_constraints", "state_constraints"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be a bool, got {getattr(self, name)!r}")
        if isinstance(self.prediction, str):
            try:
                object.__setattr__(self, "prediction", PredictionModel(self.prediction.strip().lower()))
            except ValueError:
                raise ValueError(f"prediction must be one of {[p.value for p in PredictionModel]}, "
                                 f"got {self.prediction!r}") from None
        if not isinstance(self.prediction, PredictionModel):
            raise ValueError(f"prediction must be a PredictionModel, got {self.prediction!r}")
        if isinstance(self.integral_limit, str):
            try:
                object.__setattr__(self, "integral_limit", IntegralLimit(self.integral_limit.strip().lower()))
            except ValueError:
                raise ValueError(f"integral_limit must be one of {[p.value for p in IntegralLimit]}, "
                                 f"got {self.integral_limit!r}") from None
        if not isinstance(self.integral_limit, IntegralLimit):
            raise ValueError(f"integral_limit must be an IntegralLimit, got {self.integral_limit!r}")
        if isinstance(self.constraint_horizon, bool) or not isinstance(self.constraint_horizon, int) \
                or self.constraint_horizon < 0:
            raise ValueError(f"constraint_horizon must be a non-negative integer, got {self.constraint_horizon!r}")
        if isinstance(self.box_relaxation, str):
            try:
                object.__setattr__(self, "box_relaxation", BoxRelaxation(self.box_relaxation.strip().lower()))
            except ValueError:
                raise ValueError(f"box_relaxation must be one of {[p.value for p in BoxRelaxation]}, "
                                 f"got {self.box_relaxation!r}") from None
        if not isinstance(self.box_relaxation, BoxRelaxation):
            raise ValueError(f"box_relaxation must be a BoxRelaxation, got {self.box_relaxation!r}")
        object.__setattr__(self, "backend", QpBackend.parse(self.backend))
        _positive("soft_penalty", self.soft_penalty)
        _positive("soft_quadratic", self.soft_quadratic)
        if self.max_plan_shifts is None:
            object.__setattr__(self, "max_plan_shifts", self.prediction_horizon - 1)
        if isinstance(self.max_plan_shifts, bool) or not isinstance(self.max_plan_shifts, int) \
                or self.max_plan_shifts < 0:
            raise ValueError(f"max_plan_shifts must be a non-negative integer, got {self.max_plan_shifts!r}")
        if not isinstance(self.qp, QpSolverSettings):
            raise ValueError(f"qp must be a QpSolverSettings, got {self.qp!r}")

    def replace(self, **changes) -> MpcSettings:
        """A validated copy with ``changes``."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        if "prediction_horizon" in changes and "max_plan_shifts" not in changes:
            values["max_plan_shifts"] = None
        values.update(changes)
        return type(self)(**values)


@dataclass(frozen=True)
class IncrementalMpcSettings(MpcSettings):
    """:class:`MpcSettings` with the I-SSMPC default M = 1 (Section 4.3.3)."""

    control_horizon: int = 1


@dataclass(frozen=True)
class NonIncrementalMpcSettings(MpcSettings):
    """:class:`MpcSettings` with the NI-SSMPC default M = 2 (Section 4.3.3)."""

    control_horizon: int = 2


def _array(name: str, value: ArrayLike, shape: tuple[int, ...]) -> NDArray[np.float64]:
    arr = np.array(value, dtype=float)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    arr.setflags(write=False)
    return arr


def _symmetric_psd(name: str, value: ArrayLike, n: int, strict: bool) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if arr.shape == (n,):
        arr = np.diag(arr)
    arr = np.array(_array(name, arr, (n, n)))
    if not np.allclose(arr, arr.T, rtol=1e-9, atol=1e-12):
        raise ValueError(f"{name} must be symmetric")
    arr = 0.5 * (arr + arr.T)
    lam = float(np.linalg.eigvalsh(arr).min())
    if (strict and lam <= 0) or lam < -1e-10 * max(1.0, float(np.abs(arr).max())):
        raise ValueError(f"{name} must be positive {'definite' if strict else 'semidefinite'} "
                         f"(smallest eigenvalue {lam:.3g})")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class MpcDesign:
    """Model and weights of one MPC, as arrays (from the error model, the LMI and the LQR designs).

    Attributes
    ----------
    kind : ControllerKind
        Which MPC the design is for; fixes n = 28 (incremental) or 24.
    A_basis : (4, n, n)
        Discrete A_z(a) = A_basis[0] + Σⱼ aⱼ·A_basis[1+j] for the reference
        acceleration a = (ẍ_r, ÿ_r, z̈_r) [m/s²] (forward Euler keeps A_z affine in a).
    B : (n, 4)
        Discrete B_z (or B̄_z) [state units per N or N·m].
    state_weight : (n, n)
        Stage weight Σ_ρ (or blkdiag(Σ_ρ, weight on ũ(k−1)) for I-SSMPC).
    input_weight : (4, 4)
        Σ_λ, on ũ (NI-SSMPC) or on Δũ (I-SSMPC).
    terminal_weight : (n, n)
        L, the last block of W_y (4.12).
    lqr_gain : (4, 24)
        K of the LQR fallback, ũ = −K·x̃ (24-state error).
    terminal_gain : (4, n) or None
        K_t of the terminal policy v = K_t·x̂ that L is designed for (the LMI's K = Y·M⁻¹);
        needed only with ``MpcSettings.constraint_horizon`` > 0.
    """

    kind: ControllerKind
    A_basis: NDArray[np.float64]
    B: NDArray[np.float64]
    state_weight: NDArray[np.float64]
    input_weight: NDArray[np.float64]
    terminal_weight: NDArray[np.float64]
    lqr_gain: NDArray[np.float64]
    terminal_gain: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.kind, ControllerKind) or not self.kind.is_mpc:
            raise ValueError(f"MpcDesign.kind must be ControllerKind.I_SSMPC or NI_SSMPC, got {self.kind!r}")
        n = self.num_states
        object.__setattr__(self, "A_basis", _array("MpcDesign.A_basis", self.A_basis, (4, n, n)))
        object.__setattr__(self, "B", _array("MpcDesign.B", self.B, (n, N_INPUT)))
        object.__setattr__(self, "state_weight",
                           _symmetric_psd("MpcDesign.state_weight", self.state_weight, n, False))
        object.__setattr__(self, "input_weight",
                           _symmetric_psd("MpcDesign.input_weight", self.input_weight, N_INPUT, True))
        object.__setattr__(self, "terminal_weight",
                           _symmetric_psd("MpcDesign.terminal_weight", self.terminal_weight, n, False))
        object.__setattr__(self, "lqr_gain", _array("MpcDesign.lqr_gain", self.lqr_gain, (N_INPUT, N_ERROR)))
        if self.terminal_gain is not None:
            object.__setattr__(self, "terminal_gain",
                               _array("MpcDesign.terminal_gain", self.terminal_gain, (N_INPUT, n)))

    @property
    def num_states(self) -> int:
        """n: 28 for I-SSMPC, 24 for NI-SSMPC."""
        return N_ERROR + N_INPUT if self.kind is ControllerKind.I_SSMPC else N_ERROR

    def A(self, acceleration: ArrayLike) -> NDArray[np.float64]:
        """A_z(a) for one acceleration (3,) → (n, n), or a sequence (N, 3) → (N, n, n)."""
        a = np.asarray(acceleration, dtype=float)
        n = self.num_states
        flat = self.A_basis.reshape(4, n * n)
        return (flat[0] + a @ flat[1:]).reshape(a.shape[:-1] + (n, n))

    def replace(self, **changes) -> MpcDesign:
        """A validated copy with ``changes`` (e.g. another ``terminal_weight``)."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        values.update(changes)
        return MpcDesign(**values)

    @classmethod
    def from_matrices(
        cls,
        kind: ControllerKind,
        A: ArrayLike,
        B: ArrayLike,
        state_weight: ArrayLike,
        input_weight: ArrayLike,
        terminal_weight: ArrayLike,
        lqr_gain: ArrayLike,
        terminal_gain: ArrayLike | None = None,
    ) -> MpcDesign:
        """A design whose A_z does not depend on the reference acceleration."""
        A = np.asarray(A, dtype=float)
        basis = np.zeros((4,) + A.shape)
        basis[0] = A
        return cls(kind, basis, B, state_weight, input_weight, terminal_weight, lqr_gain, terminal_gain)


@dataclass(frozen=True)
class Plan:
    """The moves of the last accepted QP and how many samples ago they were computed.

    Attributes
    ----------
    moves : (M, 4) Δũ (I-SSMPC) or ũ (NI-SSMPC) [N, N·m].
    age : samples since the plan was computed (0 = this sample).
    """

    moves: NDArray[np.float64]
    age: int = 0

    @classmethod
    def new(cls, moves: NDArray[np.float64], age: int) -> Plan:
        """``Plan(moves, age)`` without the frozen dataclass's per-field ``__setattr__`` (unchecked)."""
        obj = object.__new__(cls)
        object.__setattr__(obj, "__dict__", {"moves": moves, "age": age})
        return obj


#: Names of the entries of :meth:`MpcStep.log_vector` (the controller's ``mpc_log`` output).
LOG_FIELDS: tuple[str, ...] = (
    "solve_time_s", "qp_backend", "qp_status", "qp_iterations", "qp_active_constraints",
    "fallback_level", "cost", "soft_qp_status", "predicted_violation",
)


@dataclass(frozen=True)
class MpcStep:
    """Result of one MPC sample.

    Attributes
    ----------
    u : (4,) input to apply, u = u_r(k) + ũ(k) [N, N, N·m, N·m].
    u_error : (4,) ũ(k) (the I-SSMPC keeps it as ũ(k−1) of the next sample).
    level : FallbackLevel that produced it.
    plan : Plan to keep for the next sample (``None`` when no plan is valid).
    hard : checked result of the hard QP.
    soft : checked result of the soft QP, if it ran.
    predicted_states : (N, n) x̂(k+1…k+N) of the applied QP solution (NaN on levels 2–3).
    cost : J of the applied solution including its constant term, slacks excluded
        (NaN on levels 2–3).
    solve_time_s : wall time of the whole sample (build + every solve) [s].
    predicted_violation : largest violation of the hard constraints (input box and the
        moving state box over the horizon) by the applied plan, in the rows' units
        (≈ 0 on level 0, the relaxation actually used on level 1, NaN on levels 2–3).
    """

    u: NDArray[np.float64]
    u_error: NDArray[np.float64]
    level: FallbackLevel
    plan: Plan | None
    hard: QpResult
    soft: QpResult | None
    predicted_states: NDArray[np.float64]
    cost: float
    solve_time_s: float
    predicted_violation: float = math.nan

    @classmethod
    def new(cls, u, u_error, level, plan, hard, soft, predicted_states, cost, solve_time_s,
            predicted_violation=math.nan) -> MpcStep:
        """``MpcStep(...)`` without the frozen dataclass's per-field ``__setattr__`` (unchecked; one per sample)."""
        obj = object.__new__(cls)
        object.__setattr__(obj, "__dict__", {
            "u": u, "u_error": u_error, "level": level, "plan": plan, "hard": hard, "soft": soft,
            "predicted_states": predicted_states, "cost": cost, "solve_time_s": solve_time_s,
            "predicted_violation": predicted_violation})
        return obj

    @property
    def applied(self) -> QpResult | None:
        """The QP result that produced the input (``None`` on levels 2–3)."""
        if self.level is FallbackLevel.HARD_QP:
            return self.hard
        if self.level is FallbackLevel.SOFT_QP:
            return self.soft
        return None

    def log_vector(self) -> NDArray[np.float64]:
        """The per-step log in the order of :data:`LOG_FIELDS` (enums as their integer codes).

        Status, iterations and active constraints are those of the applied QP, or of the
        hard QP on levels 2–3; ``soft_qp_status`` is −1 when the soft QP did not run.
        """
        r = self.applied or self.hard
        return np.array([
            self.solve_time_s, r.backend.code, int(r.status), r.iterations, r.n_active,
            int(self.level), self.cost, int(self.soft.status) if self.soft is not None else -1,
            self.predicted_violation,
        ], dtype=float)


class _KernelStep(MpcStep):
    """An :class:`MpcStep` of the fused hard QP whose ``u``, ``u_error``, ``plan``, ``hard`` and
    ``predicted_states`` are made on first access, all at once, from the kernel's result vector (views of
    it, the values the eager construction gives). A caller of ``mpc.solve`` that reads only ``u`` does not
    pay ~2 µs per sample for a QpResult, a Plan and four array views it never looks at."""

    def __getattr__(self, name: str):
        d = object.__getattribute__(self, "__dict__")
        if name in _KERNEL_STEP_LAZY:
            lazy = d.get("_lazy")
            if lazy is not None:
                result, nz, M, N, n, hard = lazy
                z = result[8:8 + nz]
                qp = _new_object(QpResult)
                _set_attribute(qp, "__dict__", {**hard, "z": z})  # z first, as QpResult's fields
                plan = _new_object(Plan)
                _set_attribute(plan, "__dict__", {"moves": z.reshape(M, 4), "age": 0})
                d.update(u=result[0:4], u_error=result[4:8], plan=plan, hard=qp,
                         predicted_states=result[8 + nz:].reshape(N, n))
                d.pop("_lazy", None)  # only once the fields are in (another thread may be reading them)
            if name in d:  # made here, or by another thread since this lookup failed
                return d[name]
        raise AttributeError(f"'MpcStep' object has no attribute {name!r}")

    def __repr__(self) -> str:
        return "MpcStep" + super().__repr__()[len(type(self).__name__):]


_KERNEL_STEP_LAZY = frozenset(("u", "u_error", "plan", "hard", "predicted_states"))


def _stack(value: ArrayLike, rows: int, cols: int, name: str) -> NDArray[np.float64]:
    """A held (cols,) or a full (rows, cols) reference, checked (held values broadcast in use)."""
    arr = np.asarray(value, dtype=float)
    if arr.shape == (cols,) or arr.shape == (rows, cols):
        return arr
    raise ValueError(f"{name} must have shape ({cols},) or ({rows}, {cols}), got {arr.shape}")


class _SsMpc:
    """The machinery common to both MPCs (see the module docstring)."""

    kind: ClassVar[ControllerKind]
    settings_type: ClassVar[type[MpcSettings]] = MpcSettings

    def __init__(self, design: MpcDesign, settings: MpcSettings | None = None) -> None:
        if not isinstance(design, MpcDesign) or design.kind is not self.kind:
            raise ValueError(f"{type(self).__name__} needs an MpcDesign of kind {self.kind}")
        settings = settings if settings is not None else self.settings_type()
        if not isinstance(settings, MpcSettings):
            raise ValueError(f"settings must be an MpcSettings, got {settings!r}")
        self.design, self.settings = design, settings
        N, M, m = settings.prediction_horizon, settings.control_horizon, N_INPUT
        n = design.num_states
        self.N, self.M, self.n, self.m, self.nz = N, M, n, m, M * m
        #: The accepted shapes of u_r, x_r and a_r (held or per sample), checked by :meth:`_fast_inputs`.
        self._input_shapes = ((m,), (M, m)), ((N_PHYSICAL,), (N, N_PHYSICAL)), ((3,), (N, 3))
        self._time_varying = settings.prediction is PredictionModel.TIME_VARYING
        # Weights: Σ_ρ on samples 1…N−1, L on sample N (4.12); W_u = blkdiag(Σ_λ, …) (3.13).
        W = np.array(design.state_weight)
        self._W = W
        self._W_diag = np.diag(W).copy() if np.count_nonzero(W - np.diag(np.diag(W))) == 0 else None
        self._w_tiled = np.tile(self._W_diag, N - 1) if self._W_diag is not None else None
        self._L = np.array(design.terminal_weight)
        self._Wu = np.zeros((self.nz, self.nz))
        for j in range(M):
            self._Wu[j * m:(j + 1) * m, j * m:(j + 1) * m] = design.input_weight
        # Constraint data.
        self._u_lo = np.array(settings.input_lower)
        self._u_hi = np.array(settings.input_upper)
        lo, hi = np.array(settings.state_lower), np.array(settings.state_upper)
        # The first nc error states are constrained (an infinite bound is a row that never binds).
        self._clamp_integral = settings.integral_limit is IntegralLimit.ANTI_WINDUP
        nc = N_ERROR if settings.integral_limit is IntegralLimit.QP_ROWS else N_PHYSICAL
        self._nx_c = nc if settings.state_constraints else 0
        self._x_lo, self._x_hi = lo, hi
        self._input_rows = self._num_input_rows()
        self._has_bounds = settings.input_constraints and self._input_rows == 0
        # Constraint horizon: T more samples under the terminal policy (closed loop A + B·K_t).
        self._T = settings.constraint_horizon if self._nx_c else 0
        if self._T and design.terminal_gain is None:
            raise ValueError("constraint_horizon > 0 needs MpcDesign.terminal_gain (the terminal policy K_t)")
        n_state_samples = N + self._T
        self._hard = make_qp_solver(settings.backend, self.nz, self._input_rows + n_state_samples * self._nx_c,
                                    self._has_bounds, settings.qp)
        # Soft QP: [z; s], one slack per constrained component, scaled by the half-width of its box.
        self._soft = None
        if self._nx_c:
            width = np.where(np.isfinite(hi - lo), 0.5 * (hi - lo), 1.0)[:nc]
            width = np.where(width > 0, width, 1.0)
            self._E = np.tile(np.diag(width), (n_state_samples, 1))  # ((N+T)·nc, nc), constant
            self._soft = make_qp_solver(settings.backend, self.nz + self._nx_c,
                                        self._input_rows + 2 * n_state_samples * self._nx_c, True, settings.qp)
        relax = settings.box_relaxation is BoxRelaxation.FALLBACK and self._nx_c
        self._relax_gain = np.array(design.lqr_gain) if relax else None
        self._fast = self._make_fast_qp()
        # DAQP's C entry on the fast buffers: build, relaxation and solve in one numba call (control.daqp_c);
        # used while the hard solver is this one (a test may swap it).
        self._fused = None
        if isinstance(self._hard, DaqpQpSolver):
            q = self._hard.settings
            if self._fast.bind_daqp(q.iteration_limit, q.try_unconstrained, q.warm_start, q.feasibility_tol,
                                    q.active_tol):
                self._fused = self._hard

    def _make_fast_qp(self) -> FastQp:
        """The hard QP's buffers and kernels (:mod:`.fast_qp`), sized once for this controller."""
        s = self.settings
        mode = 0 if not s.input_constraints else (2 if self._input_rows else 1)
        return FastQp(self.design, self.N, self.M, N_ERROR, self._nx_c, self._T, self._time_varying, mode,
                      self._input_row_matrix() if mode == 2 else None, self._Wu, self._x_lo, self._x_hi,
                      self._u_lo, self._u_hi, self._relax_gain)

    # ------------------------------------------------------------------ per-controller hooks
    def _num_input_rows(self) -> int:
        return 0

    def _input_row_matrix(self) -> NDArray[np.float64] | None:
        """The constant rows of (4.19) on the decision vector (I-SSMPC with M > 1 only)."""
        return None

    def _initial_state(self, x_error: NDArray[np.float64], u_error_prev: NDArray[np.float64] | None
                       ) -> NDArray[np.float64]:
        return x_error

    def _input_constraint(self, lo: NDArray[np.float64], hi: NDArray[np.float64],
                          u_error_prev: NDArray[np.float64] | None):
        """(z_lower, z_upper, rows, row_lower, row_upper) of (4.18) on the decision vector."""
        return lo, hi, np.zeros((0, self.nz)), np.zeros(0), np.zeros(0)

    def _u_error_from_move(self, move0: NDArray[np.float64], u_error_prev: NDArray[np.float64] | None
                           ) -> NDArray[np.float64]:
        return move0

    # ------------------------------------------------------------------ prediction and QP data
    def model_matrices(self, acceleration: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(A, B) of the prediction: A is (n, n) frozen or (N, n, n) time-varying.

        ``acceleration`` is (3,) (held) or (N, 3): a_r(k), …, a_r(k+N−1) [m/s²]; the
        frozen model uses a_r(k).
        """
        a = np.asarray(acceleration, dtype=float)
        if self._time_varying:
            a = _stack(a, self.N, 3, "acceleration")
            return self.design.A(np.broadcast_to(a, (self.N, 3))), self.design.B
        if a.ndim == 2:
            a = a[0]
        if a.shape != (3,):
            raise ValueError(f"acceleration must have shape (3,) or ({self.N}, 3), got {a.shape}")
        return self.design.A(a), self.design.B

    def cost_terms(
        self,
        P: NDArray[np.float64],
        f: NDArray[np.float64],
        x_target: NDArray[np.float64] | None = None,
        v_target: NDArray[np.float64] | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
        """H, g, c with J = ½zᵀHz + gᵀz + c (3.16, 4.17, 4.36).

        H = 2(PᵀW_yP + W_u), g = 2Pᵀ·W_y·(f − x̂_r) − 2W_u·û_r, c = ‖f − x̂_r‖²_{W_y} + ‖û_r‖²_{W_u},
        with f = Q·x̂(k) the free response (N·n).
        """
        n, N = self.n, self.N
        e = f if x_target is None else f - np.asarray(x_target, dtype=float).reshape(-1)
        k = (N - 1) * n
        WP = np.empty_like(P)  # W_y·P with W_y = blkdiag(Σ_ρ, …, Σ_ρ, L) (4.12)
        We = np.empty_like(e)
        if self._w_tiled is not None:
            np.multiply(self._w_tiled[:, None], P[:k], out=WP[:k])
            np.multiply(self._w_tiled, e[:k], out=We[:k])
        else:
            WP[:k] = np.matmul(self._W, P[:k].reshape(N - 1, n, -1)).reshape(k, -1)
            We[:k] = (e[:k].reshape(N - 1, n) @ self._W).reshape(k)
        np.matmul(self._L, P[k:], out=WP[k:])
        np.matmul(self._L, e[k:], out=We[k:])
        H = P.T @ WP
        H += self._Wu
        H = H + H.T  # 2·(PᵀW_yP + W_u), symmetrized
        g = 2.0 * (P.T @ We)
        c = float(e @ We)
        if v_target is not None:
            vt = np.asarray(v_target, dtype=float).reshape(-1)
            Wv = self._Wu @ vt
            g = g - 2.0 * Wv
            c += float(vt @ Wv)
        return H, g, c

    def _state_rows(self, P: NDArray[np.float64], f: NDArray[np.float64], x_ref: NDArray[np.float64],
                    A: NDArray[np.float64] | None = None):
        """Rows and bounds of (4.20): x_min − x_r(k+i) − (Q·x̂)_i ≤ (P·z)_i ≤ x_max − x_r(k+i) − (Q·x̂)_i.

        Only the first nc states are bounded (not ũ(k−1), nor ξ with the anti-windup clamp).
        With a constraint horizon T, rows for x̂(k+N+j) = Φʲ·x̂(k+N), Φ = A + B·K_t, j = 1…T
        follow (reference held at x_r(k+N); ``A`` is the frozen A or the last of the sequence).
        """
        N, n, nz, nc, T = self.N, self.n, self.nz, self._nx_c, self._T
        if T == 0 and n == nc:
            C, free = P, f.reshape(N, n)
        elif T == 0:
            C = np.ascontiguousarray(P.reshape(N, n, nz)[:, :nc, :]).reshape(N * nc, nz)
            free = f.reshape(N, n)[:, :nc]
        else:
            X = np.empty((N + T, n, nz + 1))  # [P | f] per predicted sample
            X[:N, :, :nz] = P.reshape(N, n, nz)
            X[:N, :, nz] = f.reshape(N, n)
            if T:
                Phi = (A if A.ndim == 2 else A[-1]) + self.design.B @ self.design.terminal_gain
                for j in range(N, N + T):
                    np.matmul(Phi, X[j - 1], out=X[j])
            C = np.ascontiguousarray(X[:, :nc, :nz]).reshape((N + T) * nc, nz)
            free = X[:, :nc, nz]
        lo = np.empty((N + T, nc))
        hi = np.empty((N + T, nc))
        np.subtract(self._x_lo[:N_PHYSICAL], x_ref, out=lo[:N, :N_PHYSICAL])
        np.subtract(self._x_hi[:N_PHYSICAL], x_ref, out=hi[:N, :N_PHYSICAL])
        if T:
            x_last = x_ref if x_ref.ndim == 1 else x_ref[-1]
            lo[N:, :N_PHYSICAL] = self._x_lo[:N_PHYSICAL] - x_last
            hi[N:, :N_PHYSICAL] = self._x_hi[:N_PHYSICAL] - x_last
        if nc > N_PHYSICAL:
            lo[:, N_PHYSICAL:] = self._x_lo[N_PHYSICAL:nc]
            hi[:, N_PHYSICAL:] = self._x_hi[N_PHYSICAL:nc]
        lo -= free
        hi -= free
        return C, lo.reshape(-1), hi.reshape(-1)

    def qp_data(
        self,
        x_error: ArrayLike,
        u_ref: ArrayLike,
        x_ref: ArrayLike,
        acceleration: ArrayLike = (0.0, 0.0, 0.0),
        u_error_prev: ArrayLike | None = None,
        x_target: ArrayLike | None = None,
        v_target: ArrayLike | None = None,
    ) -> tuple[QpData, NDArray[np.float64], NDArray[np.float64], float]:
        """The hard QP of one sample, with P, the free response f = Q·x̂(k) and the constant c.

        Parameters
        ----------
        x_error : (24,) x̃(k).
        u_ref : (4,) held, or (M, 4): u_r(k…k+M−1) [N, N·m].
        x_ref : (20,) held, or (N, 20): x_r(k+1…k+N) (units of (2.53)).
        acceleration : (3,) held, or (N, 3): a_r(k…k+N−1) [m/s²].
        u_error_prev : (4,) ũ(k−1) (I-SSMPC only).
        x_target, v_target : optional targets x̂_r (N, n) and û_r (M, 4) (default zero).
        """
        x_error = np.asarray(x_error, dtype=float)
        if x_error.shape != (N_ERROR,):
            raise ValueError(f"x_error must have {N_ERROR} entries, got shape {x_error.shape}")
        u_prev = None if u_error_prev is None else np.asarray(u_error_prev, dtype=float)
        x0 = self._initial_state(x_error, u_prev)
        A, B = self.model_matrices(acceleration)
        P = _input_response(A, B, self.N, self.M, self._time_varying)
        f = free_response(A, x0, self.N)
        xt = None if x_target is None else np.broadcast_to(_stack(x_target, self.N, self.n, "x_target"),
                                                            (self.N, self.n))
        vt = None if v_target is None else np.broadcast_to(_stack(v_target, self.M, self.m, "v_target"),
                                                            (self.M, self.m))
        H, g, c = self.cost_terms(P, f, xt, vt)
        if self.settings.input_constraints:
            u_ref = _stack(u_ref, self.M, self.m, "u_ref")
            if u_ref.ndim == 1:
                lo, hi = self._u_lo - u_ref, self._u_hi - u_ref
                if self.M > 1:
                    lo, hi = np.concatenate([lo] * self.M), np.concatenate([hi] * self.M)
            else:
                lo, hi = (self._u_lo - u_ref).reshape(-1), (self._u_hi - u_ref).reshape(-1)
            z_lo, z_hi, Ci, ci_lo, ci_hi = self._input_constraint(lo, hi, u_prev)
        else:
            z_lo = z_hi = None
            Ci, ci_lo, ci_hi = np.zeros((0, self.nz)), np.zeros(0), np.zeros(0)
        if self._nx_c:
            C, c_lo, c_hi = self._state_rows(P, f, _stack(x_ref, self.N, N_PHYSICAL, "x_ref"), A)
            if self._relax_gain is not None:  # BoxRelaxation.FALLBACK: rows the LQR's plan violates
                u_r0 = np.asarray(u_ref, dtype=float).reshape(-1, self.m)[0]
                lo_u, hi_u = (self._u_lo, self._u_hi) if self.settings.input_constraints else (-np.inf, np.inf)
                z_fb = fallback_plan(self._relax_gain, x_error, u_prev if u_prev is not None else np.zeros(self.m),
                                     u_r0, lo_u, hi_u, self.M, self.kind is ControllerKind.I_SSMPC)
                relax_rows_to_plan(C, c_lo, c_hi, z_fb)
            if Ci.shape[0]:
                C, c_lo, c_hi = np.vstack([Ci, C]), np.concatenate([ci_lo, c_lo]), np.concatenate([ci_hi, c_hi])
        else:
            C, c_lo, c_hi = Ci, ci_lo, ci_hi
        return QpData(H, g, C, c_lo, c_hi, z_lo, z_hi), P, f, c

    def unconstrained_gain(self, acceleration: ArrayLike = (0.0, 0.0, 0.0)) -> NDArray[np.float64]:
        """K_mpc (4 × n): the unconstrained first move v(k) = K_mpc·x̂(k), zero targets.

        From (3.25)/(3.34): v̂ = −H⁻¹·2PᵀW_yQ·x̂(k); x̂ = [x̃; ũ(k−1)] and v = Δũ for
        I-SSMPC, x̂ = x̃ and v = ũ for NI-SSMPC.
        """
        A, B = self.model_matrices(acceleration)
        P = input_response(A, B, self.N, self.M)
        H, _, _ = self.cost_terms(P, np.zeros(self.N * self.n))
        G = np.column_stack([self.cost_terms(P, free_response(A, e, self.N))[1] for e in np.eye(self.n)])
        return -np.linalg.solve(H, G)[: self.m]

    def integral_rows(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(A (4, 24), B (4, 4), lower, upper): the integral rows of A_z(0) and B_z and the integral box, sliced once
        (used by :meth:`next_integral` and the controller sample kernel, :mod:`.fast_mpc`)."""
        rows = getattr(self, "_integral_rows", None)
        if rows is None:
            A0 = self.design.A_basis[0]
            B24 = self.design.B[:N_ERROR] if self.n == N_ERROR else A0[:N_ERROR, N_ERROR:]
            r = slice(N_PHYSICAL, N_ERROR)
            rows = self._integral_rows = (np.ascontiguousarray(A0[r, :N_ERROR]), np.ascontiguousarray(B24[r]),
                                          self._x_lo[N_PHYSICAL:].copy(), self._x_hi[N_PHYSICAL:].copy())
        return rows

    def next_integral(self, x_error: ArrayLike, u_error: ArrayLike) -> NDArray[np.float64]:
        """ξ(k+1) (4) from the integral rows of the sampled model: ξ(k+1) = [A_z x̃(k) + B_z ũ(k)]_{20:24}.

        With forward Euler this is ξ(k) + t_s·C·(x_s(k) − x_r(k)) (2.63–2.65); ``x_error``
        is x̃(k) (24) including ξ(k), ``u_error`` the applied ũ(k) (4). With
        ``IntegralLimit.ANTI_WINDUP`` the result is clipped to the integral-state bounds.
        """
        A, B, lo, hi = self.integral_rows()
        xi = A @ np.asarray(x_error, dtype=float) + B @ np.asarray(u_error, dtype=float)
        if self._clamp_integral:
            np.minimum(np.maximum(xi, lo, out=xi), hi, out=xi)
        return xi

    # ------------------------------------------------------------------ one sample
    def _fast_inputs(self, x_error, u_ref, x_ref, acceleration, u_error_prev):
        """The sample's vectors as C-contiguous float arrays (copies only when they are not), shapes checked
        like :meth:`qp_data` (the kernels then see one array layout: one compiled signature)."""
        x_error = _contiguous(x_error, _FLOAT64)
        if x_error.shape != _X_ERROR_SHAPE:
            raise ValueError(f"x_error must have {N_ERROR} entries, got shape {x_error.shape}")
        u_shapes, x_shapes, a_shapes = self._input_shapes
        u_ref = _contiguous(u_ref, _FLOAT64)
        if u_ref.shape not in u_shapes:
            u_ref = _stack(u_ref, self.M, self.m, "u_ref")
        x_ref = _contiguous(x_ref, _FLOAT64)
        if x_ref.shape not in x_shapes:
            x_ref = _stack(x_ref, self.N, N_PHYSICAL, "x_ref")
        acc = _contiguous(acceleration, _FLOAT64)
        if acc.shape not in a_shapes:
            if self._time_varying:
                _stack(acc, self.N, 3, "acceleration")
            raise ValueError(f"acceleration must have shape (3,) or ({self.N}, 3), got {acc.shape}")
        return x_error, u_ref, x_ref, acc

    def _solve(self, x_error, u_ref, x_ref, acceleration, u_error_prev, plan: Plan | None) -> MpcStep:
        t0 = time.perf_counter()
        x_error, u_ref, x_ref, acc = self._fast_inputs(x_error, u_ref, x_ref, acceleration, u_error_prev)
        fast = self._fast
        if self._hard is self._fused and self._fused is not None:
            # fast_qp.daqp_step with fused_result's OPTIMAL cases inlined: the same result, fewer Python calls
            # per sample. result = [u; ũ(k); z; P·z + f] of the kernel, a new array each sample (views of it
            # are returned).
            result = np.empty(fast.result_size)
            t1 = time.perf_counter()
            values = fast.step(x_error, u_error_prev, u_ref, x_ref, acc, result)  # inputs checked above
            elapsed = time.perf_counter() - t1
            nz = self.nz
            c, by, exitflag, iterations, n_active, violation, objective, feasible, _ = values
            if by == 0.0:  # the shortcut
                iterations, detail = 0, _UNCONSTRAINED
            elif by == 1.0 and exitflag == 1.0 and feasible != 0.0:  # DAQP's optimum, checked
                iterations, detail = int(iterations), _DAQP_OPTIMAL
                if not math.isfinite(violation):
                    objective = math.nan
            else:
                detail = None
            if detail is not None:  # fused_result's OPTIMAL results: the step's arrays and objects made on use
                step = _new_object(_KernelStep)
                _set_attribute(step, "__dict__", {
                    "level": _HARD_QP, "soft": None, "cost": objective + c, "solve_time_s": time.perf_counter() - t0,
                    "predicted_violation": violation, "_lazy": (result, nz, self.M, self.N, self.n, {
                        "z": None, "status": _OPTIMAL, "backend": _DAQP, "iterations": iterations,
                        "solve_time_s": elapsed, "objective": objective, "n_active": int(n_active),
                        "max_violation": violation, "detail": detail})})
                return step
            hard, c = fused_result(fast, values, result, elapsed)  # not OPTIMAL (those are the cases above)
            u_ref0 = u_ref if u_ref.ndim == 1 else u_ref[0]
        else:
            u_ref0 = u_ref if u_ref.ndim == 1 else u_ref[0]
            c = fast.build(x_error, u_error_prev, u_ref, x_ref, acc)
            solve_fast = getattr(self._hard, "solve_fast", None)  # DAQP (a test may swap the solver)
            if solve_fast is not None:
                hard = solve_fast(fast)
            else:
                hard = self._hard.solve(fast.data)
                if hard.success:
                    fast.check(hard.z, 0.0, 0.0)  # the predicted states P·z + f
        if hard.success:
            moves = hard.z.reshape(self.M, self.m)
            u_err = self._u_error_from_move(moves[0], u_error_prev)
            return MpcStep.new(u_ref0 + u_err, u_err, FallbackLevel.HARD_QP, Plan.new(moves, 0), hard, None,
                               fast.pred.reshape(self.N, self.n).copy(), hard.objective + c,
                               time.perf_counter() - t0, hard.max_violation)
        return self._after_hard_failure(hard, c, x_error, u_ref0, u_error_prev, plan, t0)

    def _after_hard_failure(self, hard: QpResult, c: float, x_error, u_ref0, u_error_prev, plan: Plan | None,
                            t0: float) -> MpcStep:
        """Levels 1–3 of the sample whose hard QP (still in the fast buffers) failed with ``hard``."""
        fast = self._fast
        data, P, f = fast.data, fast.P, fast.f
        name = type(self).__name__
        _log.info("%s: %s failed (%s: %s); trying %s", name, FallbackLevel.HARD_QP.name, hard.status.name,
                  hard.detail, FallbackLevel.SOFT_QP.name)
        soft = None
        if self._soft is not None:
            soft = self._soft.solve(self._soften(data))
            if soft.success:
                return self._accept(FallbackLevel.SOFT_QP, hard, soft, data, P, f, c, soft.z[: self.nz], u_ref0,
                                    u_error_prev, t0)
            _log.warning("%s: %s failed (%s: %s); trying %s", name, FallbackLevel.SOFT_QP.name, soft.status.name,
                         soft.detail, FallbackLevel.SHIFTED_PLAN.name)
        nan_states = np.full((self.N, self.n), np.nan)
        if plan is not None and plan.age + 1 <= self.settings.max_plan_shifts:
            move = plan.moves[min(plan.age + 1, self.M - 1)]
            u_err = self._clip(self._u_error_from_move(move, u_error_prev), u_ref0)
            _log.warning("%s: applying %s (age %d)", name, FallbackLevel.SHIFTED_PLAN.name, plan.age + 1)
            return MpcStep(u_ref0 + u_err, u_err, FallbackLevel.SHIFTED_PLAN, Plan(plan.moves, plan.age + 1), hard,
                           soft, nan_states, math.nan, time.perf_counter() - t0)
        _log.warning("%s: no plan to shift; applying %s", name, FallbackLevel.LQR.name)
        u_err = self._clip(-self.design.lqr_gain @ x_error, u_ref0)
        return MpcStep(u_ref0 + u_err, u_err, FallbackLevel.LQR, None, hard, soft, nan_states, math.nan,
                       time.perf_counter() - t0)

    def _clip(self, u_err: NDArray[np.float64], u_ref0: NDArray[np.float64]) -> NDArray[np.float64]:
        if not self.settings.input_constraints:
            return u_err
        return np.clip(u_err, self._u_lo - u_ref0, self._u_hi - u_ref0)

    def _soften(self, data: QpData) -> QpData:
        """The soft QP: [z; s], s ≥ 0, state rows relaxed by E·s, cost + ρ·1ᵀs + ½·ε·sᵀs."""
        nz, ns, ni = self.nz, self._nx_c, self._input_rows
        s = self.settings
        H = np.zeros((nz + ns, nz + ns))
        H[:nz, :nz] = data.H
        H[nz:, nz:] = s.soft_quadratic * np.eye(ns)
        g = np.concatenate([data.g, np.full(ns, s.soft_penalty)])
        Ci, Cs = data.C[:ni], data.C[ni:]
        C = np.block([[Ci, np.zeros((ni, ns))], [Cs, self._E], [Cs, -self._E]])
        inf = np.full(Cs.shape[0], np.inf)
        lo = np.concatenate([data.c_lower[:ni], data.c_lower[ni:], -inf])
        hi = np.concatenate([data.c_upper[:ni], inf, data.c_upper[ni:]])
        z_lo = np.concatenate([data.z_lower if data.z_lower is not None else np.full(nz, -np.inf), np.zeros(ns)])
        z_hi = np.concatenate([data.z_upper if data.z_upper is not None else np.full(nz, np.inf),
                               np.full(ns, np.inf)])
        return QpData(H, g, C, lo, hi, z_lo, z_hi)

    def _accept(self, level, hard, soft, data, P, f, c, z, u_ref0, u_error_prev, t0) -> MpcStep:
        moves = z.reshape(self.M, self.m)
        u_err = self._u_error_from_move(moves[0], u_error_prev)
        predicted = (P @ z + f).reshape(self.N, self.n)
        # J of (3.15)/(4.32) with its constant, slacks excluded.
        if level is FallbackLevel.HARD_QP:
            cost, violation = hard.objective + c, hard.max_violation
        else:
            cost = data.objective(z) + c
            violation = check_solution(data, z, self.settings.qp)[0]
        if level is not FallbackLevel.HARD_QP:
            _log.info("%s: applied %s", type(self).__name__, level.name)
        return MpcStep(u_ref0 + u_err, u_err, level, Plan(moves.copy(), 0), hard, soft, predicted, cost,
                       time.perf_counter() - t0, violation)


class NonIncrementalMpc(_SsMpc):
    """NI-SSMPC (Sections 3.2, 4.2): decision variables ũ(k…k+M−1), 24-state error model.

    Parameters
    ----------
    design : MpcDesign of kind ``NONINCREMENTAL``.
    settings : NonIncrementalMpcSettings (default N = 5, M = 2).
    """

    kind = ControllerKind.NI_SSMPC
    settings_type = NonIncrementalMpcSettings

    def solve(
        self,
        x_error: ArrayLike,
        u_ref: ArrayLike,
        x_ref: ArrayLike,
        acceleration: ArrayLike = (0.0, 0.0, 0.0),
        plan: Plan | None = None,
    ) -> MpcStep:
        """One sample: ũ(k) (4.35) from x̃(k) (24), the reference and the previous plan.

        Shapes as in :meth:`qp_data`; the returned ``u`` = u_r(k) + ũ(k) [N, N·m] is the
        input to apply, ``plan`` the plan to pass next time.
        """
        return self._solve(x_error, u_ref, x_ref, acceleration, None, plan)


class IncrementalMpc(_SsMpc):
    """I-SSMPC (Sections 3.1, 4.1): decision variables Δũ(k…k+M−1), 28-state model [x̃; ũ(k−1)].

    Parameters
    ----------
    design : MpcDesign of kind ``INCREMENTAL``.
    settings : IncrementalMpcSettings (default N = 5, M = 1).
    """

    kind = ControllerKind.I_SSMPC
    settings_type = IncrementalMpcSettings

    def __init__(self, design: MpcDesign, settings: MpcSettings | None = None) -> None:
        super().__init__(design, settings)
        self._Tm = self._input_row_matrix()

    def _input_row_matrix(self) -> NDArray[np.float64]:
        """T_m of (3.19): block lower-triangular matrix of identities (M·4 × M·4)."""
        Tm = np.tril(np.ones((self.M, self.M)))
        return (Tm[:, None, :, None] * np.eye(self.m)[None, :, None, :]).reshape(self.nz, self.nz)

    def _num_input_rows(self) -> int:
        # (4.19): simple bounds when M = 1 (T_m = I), general rows otherwise.
        return 0 if self.M == 1 or not self.settings.input_constraints else self.M * self.m

    def _initial_state(self, x_error, u_error_prev):
        if u_error_prev is None or u_error_prev.shape != (N_INPUT,):
            raise ValueError(f"IncrementalMpc needs u_error_prev = ũ(k−1) with {N_INPUT} entries")
        return np.concatenate([x_error, u_error_prev])

    def _input_constraint(self, lo, hi, u_error_prev):
        """(4.19): ũ_min(k+j) − ũ(k−1) ≤ Σ_{l≤j} Δũ(k+l) ≤ ũ_max(k+j) − ũ(k−1)."""
        u_prev = u_error_prev if self.M == 1 else np.concatenate([u_error_prev] * self.M)
        if self.M == 1:
            return lo - u_prev, hi - u_prev, np.zeros((0, self.nz)), np.zeros(0), np.zeros(0)
        return None, None, self._Tm, lo - u_prev, hi - u_prev

    def _u_error_from_move(self, move0, u_error_prev):
        return u_error_prev + move0  # (4.15)

    def solve(
        self,
        x_error: ArrayLike,
        u_error_prev: ArrayLike,
        u_ref: ArrayLike,
        x_ref: ArrayLike,
        acceleration: ArrayLike = (0.0, 0.0, 0.0),
        plan: Plan | None = None,
    ) -> MpcStep:
        """One sample: ũ(k) = ũ(k−1) + Δũ(k) (4.15) from x̃(k) (24) and ũ(k−1) (4).

        Shapes as in :meth:`qp_data`; the returned ``u`` = u_r(k) + ũ(k) (4.16) [N, N·m]
        is the input to apply, ``u_error`` the ũ(k) to pass as ``u_error_prev`` next time.
        """
        u_prev = _contiguous(u_error_prev, _FLOAT64)
        if u_prev.shape != _U_SHAPE:
            raise ValueError(f"IncrementalMpc needs u_error_prev = ũ(k−1) with {N_INPUT} entries, got "
                             + ("None" if u_error_prev is None else f"shape {u_prev.shape}"))
        return self._solve(x_error, u_ref, x_ref, acceleration, u_prev, plan)


Mpc = IncrementalMpc | NonIncrementalMpc


# ----------------------------------------------------------------------------- designs from the error model
class TerminalWeight(enum.Enum):
    """Where the terminal weight L of (4.12) comes from."""

    LMI = "lmi"  #: the terminal-cost LMI (3.47) over the acceleration polytope (the dissertation)
    RICCATI = "riccati"  #: the discrete Riccati solution of the hover model (LQR cost-to-go)
    STAGE = "stage"  #: L = Σ_ρ (no terminal cost beyond the stage weight)


def affine_basis(model: DiscreteErrorModel, kind: ControllerKind) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(A_basis (4, n, n), B) of a :class:`~tiltrotor_drake.control.linearization.DiscreteErrorModel`.

    A_basis[0] = A_z(0), A_basis[1+j] = A_z(e_j) − A_z(0). Exact for forward Euler (A_z is
    then affine in a); for a zero-order hold this is the linearization of A_z in a.
    """
    mk = kind.model_kind
    A0, B = model.model(np.zeros(3), mk)
    basis = [A0] + [model.model(e, mk)[0] - A0 for e in np.eye(3)]
    return np.stack(basis), B


def build_design(
    kind: ControllerKind,
    params: TiltrotorParams | None = None,
    weights: Weights | None = None,
    terminal: TerminalWeight = TerminalWeight.LMI,
    model: DiscreteErrorModel | None = None,
    terminal_settings: TerminalCostSettings | None = None,
) -> MpcDesign:
    """The dissertation's design of one MPC from the plant parameters.

    Parameters
    ----------
    kind : ControllerKind
    params : TiltrotorParams (default Table 1).
    weights : linearization.Weights (default (4.43–4.45) at the hover equilibrium).
    terminal : TerminalWeight; ``LMI`` solves (or loads from the cache) the terminal-cost
        design of :mod:`tiltrotor_drake.control.terminal_cost` for the matching model kind.
    model : linearization.DiscreteErrorModel (default: built from ``params``, forward
        Euler at t_s = 12 ms).
    terminal_settings : terminal_cost.TerminalCostSettings (``LMI`` only; its kind is set
        to match ``kind``).

    The LQR fallback gain is the discrete LQR of the 24-state hover model with the same
    Σ_ρ, Σ_λ (the LQR baseline of Section 4.3). The terminal policy K_t is the LMI's K
    (``LMI``) or the LQR gain of the controller's own model (``RICCATI``, ``STAGE``).
    """
    if not isinstance(kind, ControllerKind) or not kind.is_mpc:
        raise ValueError(f"kind must be ControllerKind.I_SSMPC or NI_SSMPC, got {kind!r}")
    if not isinstance(terminal, TerminalWeight):
        raise ValueError(f"terminal must be a TerminalWeight, got {terminal!r}")
    params = params if params is not None else TiltrotorParams()
    weights = weights if weights is not None else default_weights(params)
    model = model if model is not None else DiscreteErrorModel.build(params)
    mk = kind.model_kind
    basis, B = affine_basis(model, kind)
    Q, R = weights.state_weight(mk), weights.input_weight()
    A24, B24 = model.model(np.zeros(3), ModelKind.NONINCREMENTAL)
    K_lqr, _ = discrete_lqr(A24, B24, weights.state_weight(ModelKind.NONINCREMENTAL), R)
    K_model, S_model = discrete_lqr(basis[0], B, Q, R)
    K_t = -K_model  # terminal policy v = K_t·x̂ (the model's LQR unless the LMI supplies its own)
    if terminal is TerminalWeight.STAGE:
        L = Q
    elif terminal is TerminalWeight.RICCATI:
        L = S_model
    else:
        ts = terminal_settings if terminal_settings is not None else TerminalCostSettings()
        ts = dataclasses.replace(ts, kind=mk, sample_time=model.sample_time, discretization=model.method)
        result = solve_terminal_cost(params, weights, ts)
        L, K_t = result.L, result.K  # u = K·x (terminal_cost's convention)
    return MpcDesign(kind, basis, B, Q, R, L, K_lqr, K_t)


def make_mpc(design: MpcDesign, settings: MpcSettings | None = None) -> IncrementalMpc | NonIncrementalMpc:
    """The MPC class matching ``design.kind``."""
    cls = IncrementalMpc if design.kind is ControllerKind.I_SSMPC else NonIncrementalMpc
    return cls(design, settings)
