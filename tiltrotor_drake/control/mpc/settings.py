"""The settings of one MPC and the choices they name, validated at construction (errors name the field)."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, fields

import numpy as np
from numpy.typing import ArrayLike

from tiltrotor_drake.control.constraints import TABLE3_ANGLE, Arena, StateBox
from tiltrotor_drake.control.formulation import (
    N_ERROR,
    N_INPUT,
    N_PHYSICAL,
    Constraint,
    InputConstraint,
    StateConstraint,
    table3_constraints,
)
from tiltrotor_drake.control.kinds import ControllerKind
from tiltrotor_drake.control.prediction import validate_horizons
from tiltrotor_drake.control.qp import QpBackend, QpSolverSettings

__all__ = [
    "N_PHYSICAL", "N_ERROR", "N_INPUT", "MPC_KINDS", "STATE_LOWER", "STATE_UPPER", "INPUT_LOWER", "INPUT_UPPER",
    "PredictionModel", "IntegralLimit", "BoxRelaxation", "FallbackLevel", "MpcSettings", "IncrementalMpcSettings",
    "NonIncrementalMpcSettings",
]

#: The two MPCs.
MPC_KINDS: tuple[ControllerKind, ...] = (ControllerKind.I_SSMPC, ControllerKind.NI_SSMPC)

#: Table 3 (Section 4.3.4, its columns swapped back) on x̃ in the order of (2.53), then the 4 integral
#: states: x, y, z [m] (the default :class:`~tiltrotor_drake.control.constraints.Arena`), 7 angles [rad]
#: (ψ read as the heading error), 3 velocities [m/s], 7 angular rates [rad/s], ξ (the default
#: :class:`~tiltrotor_drake.control.constraints.StateBox`).
STATE_LOWER: tuple[float, ...] = (-4.0, -4.0, 0.0) + (-TABLE3_ANGLE,) * 7 + (-3.0,) * 10 + (-0.5,) * 4
#: Upper bounds, same order as :data:`STATE_LOWER`.
STATE_UPPER: tuple[float, ...] = (4.0, 4.0, 5.5) + (TABLE3_ANGLE,) * 7 + (3.0,) * 10 + (0.5,) * 4
#: Input bounds of Section 4.3.4: f_r, f_l ∈ [0, 17] N; τ_r, τ_l ∈ [−2, 2] N·m.
INPUT_LOWER: tuple[float, ...] = (0.0, 0.0, -2.0, -2.0)
INPUT_UPPER: tuple[float, ...] = (17.0, 17.0, 2.0, 2.0)


class PredictionModel(enum.Enum):
    """A_z over the horizon."""

    FROZEN = "frozen"  #: A_z(k+j) = A_z(k), as the dissertation (4.7, 4.28)
    TIME_VARYING = "time_varying"  #: A_z(k+j) from the future reference accelerations (4.4, 4.25)


class IntegralLimit(enum.Enum):
    """How the integral-state bounds of Section 4.3.4 (``StateBox.integral``, ±0.5) are enforced.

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
    #: for no more. The hard QP stays feasible; rows the plan meets are unchanged. Applies to the
    #: state blocks whose ``relax_to_fallback`` is set (Table 3's are).
    FALLBACK = "fallback"
    NONE = "none"  #: the literal box: a violated row makes the hard QP infeasible (soft QP next)


class FallbackLevel(enum.IntEnum):
    """Which level of the failure handling produced the applied input."""

    HARD_QP = 0
    SOFT_QP = 1
    SHIFTED_PLAN = 2
    LQR = 3


def _tuple(name: str, value: ArrayLike, n: int) -> tuple[float, ...]:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (n,) or np.any(np.isnan(arr)):
        raise ValueError(f"{name} must have {n} numbers, got {value!r}")
    return tuple(float(v) for v in arr)


def _positive(name: str, value: float) -> float:
    if isinstance(value, bool) or not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return float(value)


def _count(name: str, value) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ValueError(f"{name} must be a non-negative integer, got {value!r}")


def _choice(settings, name: str, enum_type: type[enum.Enum]) -> None:
    """Parse the string ``settings.name`` into ``enum_type`` once (the YAML/CLI boundary), or check the member."""
    value = getattr(settings, name)
    if isinstance(value, str):
        try:
            value = enum_type(value.strip().lower())
        except ValueError:
            raise ValueError(f"{name} must be one of {[p.value for p in enum_type]}, got {value!r}") from None
        object.__setattr__(settings, name, value)
    if not isinstance(value, enum_type):
        raise ValueError(f"{name} must be a {enum_type.__name__}, got {value!r}")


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
    arena : Arena
        Table 3's position box, world frame [m].
    state_box : StateBox
        Table 3's other bounds (angles, heading error, velocities, angular rates, integral states).
    constraints : tuple of InputConstraint / StateConstraint
        More constraint blocks (:mod:`~tiltrotor_drake.control.formulation`), after Table 3's.
    input_constraints, state_constraints : bool
        Whether the input box (4.18) and Table 3's state blocks (4.20) enter the QP (the blocks of
        ``constraints`` always do).
    prediction : PredictionModel
        Frozen A_z(k) or the time-varying A_z(k+j).
    integral_limit : IntegralLimit
        How the integral-state bounds are enforced (default: anti-windup clamp).
    constraint_horizon : int
        Extra samples T after k+N on which the state blocks are also imposed, predicted with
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
        exceed the multipliers of the state constraints), for blocks without a penalty of their own.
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
    arena: Arena = field(default_factory=Arena)
    state_box: StateBox = field(default_factory=StateBox)
    constraints: tuple[Constraint, ...] = ()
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

    def __post_init__(self) -> None:
        validate_horizons(self.prediction_horizon, self.control_horizon)
        _positive("sample_time", self.sample_time)
        self._check_boxes()
        for name in ("input_constraints", "state_constraints"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be a bool, got {getattr(self, name)!r}")
        _choice(self, "prediction", PredictionModel)
        _choice(self, "integral_limit", IntegralLimit)
        _choice(self, "box_relaxation", BoxRelaxation)
        _count("constraint_horizon", self.constraint_horizon)
        object.__setattr__(self, "backend", QpBackend.parse(self.backend))
        _positive("soft_penalty", self.soft_penalty)
        _positive("soft_quadratic", self.soft_quadratic)
        if self.max_plan_shifts is None:
            object.__setattr__(self, "max_plan_shifts", self.prediction_horizon - 1)
        _count("max_plan_shifts", self.max_plan_shifts)
        if not isinstance(self.qp, QpSolverSettings):
            raise ValueError(f"qp must be a QpSolverSettings, got {self.qp!r}")

    def _check_boxes(self) -> None:
        for name in ("input_lower", "input_upper"):
            object.__setattr__(self, name, _tuple(name, getattr(self, name), N_INPUT))
        lo, hi = np.array(self.input_lower), np.array(self.input_upper)
        if np.any(lo > hi):
            bad = int(np.argmax(lo > hi))
            raise ValueError(f"input_lower[{bad}] = {lo[bad]} exceeds input_upper[{bad}] = {hi[bad]}")
        if not np.all(np.isfinite(self.input_lower + self.input_upper)):
            raise ValueError("input_lower and input_upper must be finite")
        if not isinstance(self.arena, Arena):
            raise ValueError(f"arena must be an Arena, got {self.arena!r}")
        if not isinstance(self.state_box, StateBox):
            raise ValueError(f"state_box must be a StateBox, got {self.state_box!r}")
        blocks = tuple(self.constraints) if isinstance(self.constraints, tuple | list) else None
        if blocks is None or not all(isinstance(b, InputConstraint | StateConstraint) for b in blocks):
            raise ValueError(f"constraints must be a tuple of InputConstraint / StateConstraint, got {self.constraints!r}")
        object.__setattr__(self, "constraints", blocks)

    def constraint_blocks(self) -> tuple[Constraint, ...]:
        """Every constraint block of the QP, in row order: the input box, Table 3's state blocks (the
        integral states among them only with ``IntegralLimit.QP_ROWS``), then :attr:`constraints`."""
        blocks: list[Constraint] = []
        if self.input_constraints:
            blocks.append(InputConstraint("input_box", self.input_lower, self.input_upper))
        if self.state_constraints:
            blocks += table3_constraints(self.arena, self.state_box, self.integral_limit is IntegralLimit.QP_ROWS)
        return tuple(blocks) + self.constraints

    def integral_bounds(self) -> tuple[float, float]:
        """(lower, upper) of the integral states [m·s, rad·s] (±inf with ``IntegralLimit.NONE``)."""
        bound = math.inf if self.integral_limit is IntegralLimit.NONE else self.state_box.integral
        return -bound, bound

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
