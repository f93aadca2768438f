"""The data of the terminal-cost LMI (3.47): settings, the vertex models and weights, and the balancing scaling.

:class:`TerminalCostSettings` names a design (model kind, acceleration box, t_s, margin, x₀,
objective, parametric uncertainty, backend); :func:`build_problem` linearizes the plant at the
vertices of the box (times the vertices of the mass and inertia scaling, :func:`scaling_vertices`,
for a robust design) and returns the numeric :class:`TerminalCostProblem`.
:func:`balancing_scaling` is the change of coordinates the program is written in (see :mod:`.formulation`).
"""

from __future__ import annotations

import enum
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from tiltrotor_drake.control.linearization import (
    DEFAULT_ACCELERATION_BOX,
    SAMPLE_TIME,
    DiscreteErrorModel,
    Discretization,
    ModelKind,
    Weights,
    box_vertices,
    default_weights,
    validate_acceleration_box,
)
from tiltrotor_drake.model.equilibrium import validate_reference_kind
from tiltrotor_drake.model.params import TiltrotorParams


class TerminalCostError(RuntimeError):
    """The LMI is infeasible, the solver failed, or a design failed verification."""


class SdpBackend(enum.Enum):
    """How the program of :func:`formulate_terminal_cost_program` is solved."""

    CVXOPT = "cvxopt"  #: cvxopt conelp + structured (Kronecker) Schur-complement KKT solver
    CVXOPT_DENSE = "cvxopt-dense"  #: cvxopt conelp with its default dense KKT solver
    DRAKE_CLARABEL = "clarabel"  #: pydrake ClarabelSolver
    DRAKE_SCS = "scs"  #: pydrake ScsSolver
    DRAKE_CSDP = "csdp"  #: pydrake CsdpSolver


class InitialState(enum.Enum):
    """Choice of x₀ in the objective κ ≥ x₀ᵀ L x₀ of (3.47)."""

    BRYSON = "bryson"  #: x₀ᵢ = 1/√Qᵢᵢ (each state costs 1); 1/√R for the ũ(k−1) block when Q is 0 there
    ONES = "ones"  #: x₀ = [1, …, 1]


class TerminalObjective(enum.Enum):
    """What (3.47) minimizes besides satisfying the vertex LMIs."""

    INITIAL_STATE = "initial_state"  #: κ ≥ x₀ᵀ L x₀ (the dissertation's objective)
    WEIGHTED_TRACE = "weighted_trace"  #: tr(diag(x₀)² L): the mean of x₀ᵀ L x₀ over independent errors of scale x₀ᵢ


@dataclass(frozen=True)
class TerminalCostSettings:
    """Everything that defines a terminal-cost design besides the plant parameters and weights.

    Attributes
    ----------
    kind : ModelKind
        ``NONINCREMENTAL`` (24 states, input ũ) or ``INCREMENTAL`` (28 states, input Δu).
    acceleration_box : 3×2
        (lower, upper) of ẍ_r, ÿ_r, z̈_r [m/s²] (4.48); lower ≤ upper.
    sample_time : float
        t_s [s].
    discretization : Discretization
        Forward Euler (the dissertation) or exact zero-order hold.
    margin : float
        ε > 0: each vertex LMI is imposed as ≼ −ε·I (dimensionless, in the units of M).
    x0 : InitialState or sequence of n floats
        x₀ of the objective (state units of the model).
    objective : TerminalObjective
        ``INITIAL_STATE`` (3.47), or ``WEIGHTED_TRACE``, which determines every direction
        of L (the x₀ objective fixes only x₀ᵀ L x₀; other directions of L are whatever
        the interior-point path leaves) at the price of n(n+1)/2 more variables.
    yaw : float
        Constant reference yaw of the linearization [rad].
    reference : str
        The reference the error model is linearized along: ``dissertation`` (2.60) or
        ``full_state`` (fitted over ``acceleration_box``,
        :class:`~tiltrotor_drake.control.linearization.AffineErrorModel`).
    uncertainty : float
        u ∈ [0, 1): 0 designs for the nominal plant; u > 0 imposes the LMI at every acceleration
        vertex of every plant of :func:`scaling_vertices` (masses, inertias and the load scaled by
        1 ± u independently, as a scenario's ``uncertainty`` block scales them), 64 vertices.
    backend : SdpBackend
        Solver (not part of the cache key: every backend solves the same program).
    """

    kind: ModelKind = ModelKind.NONINCREMENTAL
    acceleration_box: tuple[tuple[float, float], ...] = DEFAULT_ACCELERATION_BOX
    sample_time: float = SAMPLE_TIME
    discretization: Discretization = Discretization.FORWARD_EULER
    margin: float = 1e-5
    x0: InitialState | tuple[float, ...] = InitialState.BRYSON
    objective: TerminalObjective = TerminalObjective.INITIAL_STATE
    yaw: float = 0.0
    reference: str = "dissertation"
    backend: SdpBackend = SdpBackend.CVXOPT
    uncertainty: float = 0.0

    def __post_init__(self) -> None:
        _require_enum("kind", self.kind, ModelKind)
        box = validate_acceleration_box(self.acceleration_box)
        object.__setattr__(self, "acceleration_box", tuple(tuple(float(v) for v in row) for row in box))
        _require_positive("sample_time", self.sample_time)
        _require_enum("discretization", self.discretization, Discretization)
        _require_positive("margin", self.margin)
        _require_enum("objective", self.objective, TerminalObjective)
        _require_enum("backend", self.backend, SdpBackend, article="an")
        try:
            validate_reference_kind(self.reference)
        except ValueError as err:
            raise ValueError(f"TerminalCostSettings.{err}") from None
        if not (isinstance(self.uncertainty, int | float) and 0.0 <= self.uncertainty < 1.0):
            raise ValueError(f"TerminalCostSettings.uncertainty must be in [0, 1), got {self.uncertainty!r}")
        object.__setattr__(self, "uncertainty", float(self.uncertainty))
        if not math.isfinite(self.yaw):
            raise ValueError(f"TerminalCostSettings.yaw must be finite, got {self.yaw}")
        if not isinstance(self.x0, InitialState):
            object.__setattr__(self, "x0", _explicit_x0(self.x0, self.kind.num_states))


def _require_enum(name: str, value: object, cls: type[enum.Enum], article: str = "a") -> None:
    if not isinstance(value, cls):
        raise ValueError(f"TerminalCostSettings.{name} must be {article} {cls.__name__}, got {value!r}")


def _require_positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"TerminalCostSettings.{name} must be positive, got {value}")


def _explicit_x0(values: Sequence[float], n: int) -> tuple[float, ...]:
    """An explicit x₀ of ``TerminalCostSettings``: n finite numbers, not all zero."""
    x0 = np.asarray(values, dtype=float)
    if x0.shape != (n,) or not np.all(np.isfinite(x0)) or not np.any(x0):
        raise ValueError(
            f"TerminalCostSettings.x0 must be an InitialState or {n} finite numbers (not all zero), got shape {x0.shape}"
        )
    return tuple(float(v) for v in x0)


@dataclass(frozen=True, eq=False)
class TerminalCostProblem:
    """The numeric data of (3.47): vertex models, weights and x₀ (all in the model's units).

    Vertex i is the model (A_vertices[i], B_vertices[i]); without ``B_vertices`` every vertex has
    the common ``B`` (the nominal design: B does not depend on the reference acceleration).
    With ``B_vertices`` (a robust design: the masses scale B) ``B`` is the first vertex's.
    ``vertices`` (k×3) are the vertices' reference accelerations [m/s²]; ``parameter_scales``
    (k×3) their (mass, inertia, load) scale factors (None: nominal plant).
    """

    A_vertices: tuple[NDArray[np.float64], ...]
    B: NDArray[np.float64]
    Q: NDArray[np.float64]
    R: NDArray[np.float64]
    x0: NDArray[np.float64]
    margin: float
    vertices: NDArray[np.float64] | None = None
    objective: TerminalObjective = TerminalObjective.INITIAL_STATE
    B_vertices: tuple[NDArray[np.float64], ...] | None = None
    parameter_scales: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        n, p = np.shape(self.B)
        for i, A in enumerate(self.A_vertices):
            if np.shape(A) != (n, n):
                raise ValueError(f"A_vertices[{i}] must be {n}×{n}, got {np.shape(A)}")
        if not self.A_vertices:
            raise ValueError("A_vertices must not be empty")
        if self.B_vertices is not None:
            if len(self.B_vertices) != len(self.A_vertices):
                raise ValueError(f"B_vertices must have one B per vertex ({len(self.A_vertices)}), "
                                 f"got {len(self.B_vertices)}")
            for i, Bi in enumerate(self.B_vertices):
                if np.shape(Bi) != (n, p):
                    raise ValueError(f"B_vertices[{i}] must be {n}×{p}, got {np.shape(Bi)}")
        if np.shape(self.Q) != (n, n):
            raise ValueError(f"Q must be {n}×{n}, got {np.shape(self.Q)}")
        if np.shape(self.R) != (p, p):
            raise ValueError(f"R must be {p}×{p}, got {np.shape(self.R)}")
        if np.shape(self.x0) != (n,):
            raise ValueError(f"x0 must have {n} entries, got {np.shape(self.x0)}")
        if np.linalg.eigvalsh(self.R).min() <= 0:
            raise ValueError("R must be positive definite")
        if np.linalg.eigvalsh(self.Q).min() < -1e-12:
            raise ValueError("Q must be positive semidefinite")

    @property
    def num_vertices(self) -> int:
        return len(self.A_vertices)

    def vertex_B(self, i: int) -> NDArray[np.float64]:
        """B of vertex ``i``."""
        return self.B if self.B_vertices is None else self.B_vertices[i]

    def vertex_models(self) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """(A_i, B_i) of every vertex."""
        return [(A, self.vertex_B(i)) for i, A in enumerate(self.A_vertices)]

    @property
    def num_states(self) -> int:
        return int(self.B.shape[0])

    @property
    def num_inputs(self) -> int:
        return int(self.B.shape[1])

    def output_matrices(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """C_z ((r+p)×n) and D_z ((r+p)×p) with C_zᵀC_z = Q, D_zᵀD_z = R, C_zᵀD_z = 0 (r = rank Q)."""
        w, V = np.linalg.eigh(0.5 * (self.Q + self.Q.T))
        keep = w > 1e-14 * max(1.0, w.max())
        Cq = (V[:, keep] * np.sqrt(w[keep])).T
        wr, Vr = np.linalg.eigh(0.5 * (self.R + self.R.T))
        Dr = (Vr * np.sqrt(wr)).T
        r, n, p = Cq.shape[0], self.num_states, self.num_inputs
        Cz = np.vstack([Cq, np.zeros((p, n))])
        Dz = np.vstack([np.zeros((r, p)), Dr])
        return Cz, Dz


@dataclass(frozen=True, eq=False)
class Scaling:
    """x = D x̂, u = E û, x₀ = s·x̂₀ (a preconditioner: the design is mapped back and verified)."""

    D: NDArray[np.float64]
    E: NDArray[np.float64]
    s: float


def balancing_scaling(problem: TerminalCostProblem) -> Scaling:
    """D = diag(P)^(−1/2) from the Riccati solution at the first vertex, E = R^(−1/2), s = √(x₀ᵀ P x₀).

    Without it the interior-point iterates of the 24/28-state LMI lose accuracy (eig(L) spans ~6 decades).
    """
    try:
        P = scipy.linalg.solve_discrete_are(problem.A_vertices[0], problem.vertex_B(0), problem.Q, problem.R)
        d = np.diag(P)
        if not np.all(np.isfinite(d)) or d.min() <= 0:
            raise ValueError
    except (ValueError, np.linalg.LinAlgError):
        n = problem.num_states
        return Scaling(np.eye(n), np.eye(problem.num_inputs), 1.0)
    D = np.diag(1.0 / np.sqrt(d))
    wr, Vr = np.linalg.eigh(problem.R)
    E = (Vr / np.sqrt(wr)) @ Vr.T
    s = float(np.sqrt(problem.x0 @ P @ problem.x0))
    return Scaling(D, E, s if s > 0 else 1.0)


def apply_scaling(problem: TerminalCostProblem, sc: Scaling) -> TerminalCostProblem:
    Di = np.diag(1.0 / np.diag(sc.D))
    return TerminalCostProblem(
        tuple(Di @ A @ sc.D for A in problem.A_vertices),
        Di @ problem.B @ sc.E,
        sc.D @ problem.Q @ sc.D,
        sc.E @ problem.R @ sc.E,
        Di @ problem.x0 / sc.s,
        problem.margin,
        problem.vertices,
        problem.objective,
        None if problem.B_vertices is None else tuple(Di @ B @ sc.E for B in problem.B_vertices),
        problem.parameter_scales,
    )


def initial_state_vector(choice: InitialState | Sequence[float], Q: NDArray, R: NDArray) -> NDArray[np.float64]:
    """x₀ for the objective: see :class:`InitialState`."""
    n = Q.shape[0]
    if not isinstance(choice, InitialState):
        return np.asarray(choice, dtype=float)
    if choice is InitialState.ONES:
        return np.ones(n)
    d = np.diag(Q).copy()
    x0 = np.zeros(n)
    pos = d > 0
    x0[pos] = 1.0 / np.sqrt(d[pos])
    zero = np.flatnonzero(~pos)
    if zero.size:  # the ũ(k−1) block of the incremental model: input Bryson scale
        r = 1.0 / np.sqrt(np.diag(R))
        x0[zero] = r[np.arange(zero.size) % r.size]
    return x0


def scaling_vertices(uncertainty: float) -> NDArray[np.float64]:
    """The 2³ = 8 (mass, inertia, load) scale factors 1 ± ``uncertainty`` (8×3): ``mass`` on the body and
    rotor masses, ``inertia`` on their inertia tensors, ``load`` on the load's mass and inertia (the factors
    of a scenario's ``uncertainty`` block, which scales them independently)."""
    lo, hi = 1.0 - uncertainty, 1.0 + uncertainty
    return np.array(list(itertools.product((lo, hi), repeat=3)))


def scaled_params(params: TiltrotorParams, mass: float, inertia: float, load: float) -> TiltrotorParams:
    """``params`` with the body and rotor masses times ``mass``, their inertias times ``inertia`` and the
    load's mass and inertia times ``load`` (geometry, friction and the cable unchanged)."""

    def s(matrix, k):
        return tuple(tuple(k * v for v in row) for row in matrix)

    return params.replace(
        m1=params.m1 * mass, m2=params.m2 * mass, m3=params.m3 * mass,
        I1=s(params.I1, inertia), I2=s(params.I2, inertia), I3=s(params.I3, inertia),
        m4=params.m4 * load, I4=s(params.I4, load),
    )


def _vertex_models(params: TiltrotorParams, settings: TerminalCostSettings):
    """(A list, B list, accelerations k×3, parameter scales k×3 or None) of the vertices of ``settings``."""
    box = settings.acceleration_box
    accelerations = box_vertices(box)
    scales = scaling_vertices(settings.uncertainty) if settings.uncertainty > 0 else np.ones((1, 3))
    A_list, B_list = [], []
    for mass, inertia, load in scales:
        plant = params if settings.uncertainty == 0 else scaled_params(params, mass, inertia, load)
        model = DiscreteErrorModel.build(plant, settings.sample_time, settings.discretization, yaw=settings.yaw,
                                         reference=settings.reference, box=box)
        As, B = model.vertices(box, settings.kind)
        A_list += As
        B_list += [B] * len(As)
    if settings.uncertainty == 0:
        return A_list, B_list, accelerations, None
    k = len(accelerations)
    return A_list, B_list, np.tile(accelerations, (len(scales), 1)), np.repeat(scales, k, axis=0)


def build_problem(
    params: TiltrotorParams | None = None,
    weights: Weights | None = None,
    settings: TerminalCostSettings | None = None,
) -> TerminalCostProblem:
    """Linearize the plant and assemble the vertex models and weights for ``settings``.

    The weights are the nominal design's (``weights``, default :func:`default_weights` of ``params``) at every
    vertex; with ``settings.uncertainty`` > 0 the plant of each vertex is ``params`` scaled by one of
    :func:`scaling_vertices`, linearized along its own reference.
    """
    params = params if params is not None else TiltrotorParams()
    weights = weights if weights is not None else default_weights(params)
    settings = settings if settings is not None else TerminalCostSettings()
    if not isinstance(weights, Weights):
        raise ValueError(f"weights must be a Weights, got {type(weights).__name__}")
    A_list, B_list, accelerations, scales = _vertex_models(params, settings)
    Q = weights.state_weight(settings.kind)
    R = weights.input_weight()
    x0 = initial_state_vector(settings.x0, Q, R)
    return TerminalCostProblem(
        tuple(A_list), B_list[0], Q, R, x0, settings.margin, accelerations, settings.objective,
        None if scales is None else tuple(B_list), scales,
    )
