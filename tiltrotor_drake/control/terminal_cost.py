"""Terminal cost of Section 3.3: the discrete LMI (3.47) → L = M⁻¹, K = Y·M⁻¹.

For the vertices A_i (i = 1…8) of the acceleration box (4.48) and the common B of the
sampled error model (24 states, input ũ; or the 28-state incremental model, input Δu),

    min κ  s.t.  [κ x₀ᵀ; x₀ M] ⪰ 0,
                 [−M, (C_z M + D_z Y)ᵀ, (A_i M + B Y)ᵀ;
                  C_z M + D_z Y, −I, 0;
                  A_i M + B Y, 0, −M] ≼ −ε·I      (i = 1…8),

with z = [C_z x; D_z u], C_zᵀC_z = Q (Σ_ρ), D_zᵀD_z = R (Σ_λ), C_zᵀD_z = 0 (SEED_NOTES).
The vertex LMI is the Schur complement of (A_i + B K)ᵀ L (A_i + B K) − L + Q + KᵀRK ≺ 0
(3.45), so L is a common Lyapunov matrix of every A_i + B K and an upper bound of the
infinite-horizon cost; the first LMI makes κ ≥ x₀ᵀ L x₀ (the objective (3.46)).
ε > 0 makes the decrease strictly negative (the top-left block also gives M ⪰ εI, so the
separate M ≻ 0 of (3.47) is implied).

The program is written in balanced coordinates (x = D x̂ with D from the Riccati solution
at one vertex, u = Σ_λ^(−1/2) û): without that the interior-point iterates stall (eig(L)
spans six decades). The objective can also be the weighted trace tr(diag(x₀)² L)
(:class:`TerminalObjective`), which, unlike x₀ᵀ L x₀, determines every direction of L.

The program is formulated in Drake's ``MathematicalProgram``
(:func:`formulate_terminal_cost_program`). Backends (:class:`SdpBackend`) read the program's
``LinearMatrixInequalityConstraint`` bindings:

* ``CVXOPT`` (default): cvxopt's ``conelp`` on the bindings' matrices with a KKT solver
  that forms the Schur complement from the Kronecker structure of the LMI (the matrix
  variables enter as sym(L·X·Rᵀ)): ≈ 3–5 s for either default design on 2 cores.
* ``CVXOPT_DENSE``: cvxopt's own dense KKT solver on the same data (≈ 20–40 s).
* ``DRAKE_CLARABEL``, ``DRAKE_SCS``, ``DRAKE_CSDP``: Drake's ``Solve`` (impractically slow or
  inaccurate at this size; kept for comparison on small problems).

cvxopt is GPL-3 and an optional extra (``pip install tiltrotor_drake[sdp]``); it is imported
only when needed. Designs are cached as ``.npz`` keyed by a hash of everything that defines
them; the package ships the default designs in ``tiltrotor_drake/data/terminal_cost/``.
Every returned design is verified (:func:`verify_terminal_cost`).
"""

from __future__ import annotations

import contextlib
import ctypes
import enum
import glob
import hashlib
import importlib.util
import json
import math
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg
import scipy.sparse
from numpy.typing import ArrayLike, NDArray
from pydrake.solvers import ClarabelSolver, CsdpSolver, MathematicalProgram, ScsSolver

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
from tiltrotor_drake.errors import ArgumentParser
from tiltrotor_drake.model.params import TiltrotorParams

#: Bump when the formulation changes so old cache files are not reused.
FORMULATION_VERSION = 1
#: Package directory of the committed default designs.
PACKAGE_DATA_DIR = Path(__file__).resolve().parent.parent / "data" / "terminal_cost"
#: Environment variable overriding the user cache directory.
CACHE_ENV = "TILTROTOR_CACHE_DIR"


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
    backend: SdpBackend = SdpBackend.CVXOPT

    def __post_init__(self) -> None:
        if not isinstance(self.kind, ModelKind):
            raise ValueError(f"TerminalCostSettings.kind must be a ModelKind, got {self.kind!r}")
        box = validate_acceleration_box(self.acceleration_box)
        object.__setattr__(self, "acceleration_box", tuple(tuple(float(v) for v in row) for row in box))
        if not (math.isfinite(self.sample_time) and self.sample_time > 0):
            raise ValueError(f"TerminalCostSettings.sample_time must be positive, got {self.sample_time}")
        if not isinstance(self.discretization, Discretization):
            raise ValueError(f"TerminalCostSettings.discretization must be a Discretization, got {self.discretization!r}")
        if not (math.isfinite(self.margin) and self.margin > 0):
            raise ValueError(f"TerminalCostSettings.margin must be positive, got {self.margin}")
        if not isinstance(self.objective, TerminalObjective):
            raise ValueError(f"TerminalCostSettings.objective must be a TerminalObjective, got {self.objective!r}")
        if not isinstance(self.backend, SdpBackend):
            raise ValueError(f"TerminalCostSettings.backend must be an SdpBackend, got {self.backend!r}")
        if not math.isfinite(self.yaw):
            raise ValueError(f"TerminalCostSettings.yaw must be finite, got {self.yaw}")
        if not isinstance(self.x0, InitialState):
            x0 = np.asarray(self.x0, dtype=float)
            if x0.shape != (self.kind.num_states,) or not np.all(np.isfinite(x0)) or not np.any(x0):
                raise ValueError(
                    f"TerminalCostSettings.x0 must be an InitialState or {self.kind.num_states} finite numbers "
                    f"(not all zero), got shape {x0.shape}"
                )
            object.__setattr__(self, "x0", tuple(float(v) for v in x0))


# ----------------------------------------------------------------------------- problem data
@dataclass(frozen=True, eq=False)
class TerminalCostProblem:
    """The numeric data of (3.47): vertex models, weights and x₀ (all in the model's units)."""

    A_vertices: tuple[NDArray[np.float64], ...]
    B: NDArray[np.float64]
    Q: NDArray[np.float64]
    R: NDArray[np.float64]
    x0: NDArray[np.float64]
    margin: float
    vertices: NDArray[np.float64] | None = None
    objective: TerminalObjective = TerminalObjective.INITIAL_STATE

    def __post_init__(self) -> None:
        n, p = np.shape(self.B)
        for i, A in enumerate(self.A_vertices):
            if np.shape(A) != (n, n):
                raise ValueError(f"A_vertices[{i}] must be {n}×{n}, got {np.shape(A)}")
        if not self.A_vertices:
            raise ValueError("A_vertices must not be empty")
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
class _Scaling:
    """x = D x̂, u = E û, x₀ = s·x̂₀ (a preconditioner: the design is mapped back and verified)."""

    D: NDArray[np.float64]
    E: NDArray[np.float64]
    s: float


def _balancing_scaling(problem: TerminalCostProblem) -> _Scaling:
    """D = diag(P)^(−1/2) from the Riccati solution at the first vertex, E = R^(−1/2), s = √(x₀ᵀ P x₀).

    Without it the interior-point iterates of the 24/28-state LMI lose accuracy (eig(L) spans ~6 decades).
    """
    try:
        P = scipy.linalg.solve_discrete_are(problem.A_vertices[0], problem.B, problem.Q, problem.R)
        d = np.diag(P)
        if not np.all(np.isfinite(d)) or d.min() <= 0:
            raise ValueError
    except (ValueError, np.linalg.LinAlgError):
        n = problem.num_states
        return _Scaling(np.eye(n), np.eye(problem.num_inputs), 1.0)
    D = np.diag(1.0 / np.sqrt(d))
    wr, Vr = np.linalg.eigh(problem.R)
    E = (Vr / np.sqrt(wr)) @ Vr.T
    s = float(np.sqrt(problem.x0 @ P @ problem.x0))
    return _Scaling(D, E, s if s > 0 else 1.0)


def _apply_scaling(problem: TerminalCostProblem, sc: _Scaling) -> TerminalCostProblem:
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


def build_problem(
    params: TiltrotorParams | None = None,
    weights: Weights | None = None,
    settings: TerminalCostSettings | None = None,
) -> TerminalCostProblem:
    """Linearize the plant and assemble the vertex models and weights for ``settings``."""
    params = params if params is not None else TiltrotorParams()
    weights = weights if weights is not None else default_weights(params)
    settings = settings if settings is not None else TerminalCostSettings()
    if not isinstance(weights, Weights):
        raise ValueError(f"weights must be a Weights, got {type(weights).__name__}")
    model = DiscreteErrorModel.build(params, settings.sample_time, settings.discretization, yaw=settings.yaw)
    A_list, B = model.vertices(settings.acceleration_box, settings.kind)
    Q = weights.state_weight(settings.kind)
    R = weights.input_weight()
    x0 = initial_state_vector(settings.x0, Q, R)
    return TerminalCostProblem(
        tuple(A_list), B, Q, R, x0, settings.margin, box_vertices(settings.acceleration_box), settings.objective
    )


# ----------------------------------------------------------------------------- structured LMIs
@dataclass
class _MatrixVariable:
    """A matrix of decision variables; ``index[i, j]`` is the decision-variable index of X[i, j]."""

    name: str
    index: NDArray[np.int64]


@dataclass
class _Term:
    """Contribution sym(L·X·Rᵀ) = L X Rᵀ + R Xᵀ Lᵀ of matrix variable ``var`` to G(x)."""

    var: str
    L: NDArray[np.float64]
    R: NDArray[np.float64]


@dataclass
class _StructuredLmi:
    """h − G(x) ⪰ 0 with G(x) = Σ_t sym(L_t X_t R_tᵀ): a cvxopt-style LMI with its structure."""

    h: NDArray[np.float64]
    terms: list[_Term]

    def merged(self) -> list[_Term]:
        """Terms with the same variable and R merged (fewer Kronecker products)."""
        out: list[_Term] = []
        for t in self.terms:
            for o in out:
                if o.var == t.var and o.R.shape == t.R.shape and np.array_equal(o.R, t.R):
                    o.L = o.L + t.L
                    break
            else:
                out.append(_Term(t.var, t.L.copy(), t.R.copy()))
        return out


def _vertex_lmi(A: NDArray, B: NDArray, Cz: NDArray, Dz: NDArray, margin: float) -> _StructuredLmi:
    n, p = B.shape
    nz = Cz.shape[0]
    N = 2 * n + nz
    E1 = np.zeros((N, n))
    E1[:n] = np.eye(n)
    E2 = np.zeros((N, nz))
    E2[n : n + nz] = np.eye(nz)
    E3 = np.zeros((N, n))
    E3[n + nz :] = np.eye(n)
    h = -margin * np.eye(N)
    h[n : n + nz, n : n + nz] += np.eye(nz)
    P = E2 @ Cz + E3 @ A
    Qy = E2 @ Dz + E3 @ B
    terms = [_Term("M", -0.5 * E1, E1), _Term("M", -0.5 * E3, E3), _Term("M", P, E1), _Term("Y", Qy, E1)]
    return _StructuredLmi(h, terms)


def _objective_lmi(x0: NDArray) -> _StructuredLmi:
    n = x0.size
    e0 = np.zeros((n + 1, 1))
    e0[0] = 1.0
    E = np.zeros((n + 1, n))
    E[1:] = np.eye(n)
    h = np.zeros((n + 1, n + 1))
    h[0, 1:] = x0
    h[1:, 0] = x0
    return _StructuredLmi(h, [_Term("kappa", -0.5 * e0, e0), _Term("M", -0.5 * E, E)])


def _trace_lmi(n: int) -> _StructuredLmi:
    """[X I; I M] ⪰ 0, i.e. X ⪰ M⁻¹ = L."""
    E1 = np.zeros((2 * n, n))
    E1[:n] = np.eye(n)
    E2 = np.zeros((2 * n, n))
    E2[n:] = np.eye(n)
    h = E1 @ E2.T + E2 @ E1.T
    return _StructuredLmi(h, [_Term("X", -0.5 * E1, E1), _Term("M", -0.5 * E2, E2)])


def _drake_matrices(lmi: _StructuredLmi, variables: dict[str, _MatrixVariable], num_vars: int) -> list[NDArray]:
    """F₀ = h and F_p = −∂G/∂x_p for Drake's LMI F₀ + Σ x_p F_p ⪰ 0 (over all ``num_vars`` variables)."""
    N = lmi.h.shape[0]
    F = np.zeros((num_vars, N, N))
    for t in lmi.terms:
        idx = variables[t.var].index
        rows, cols = idx.shape
        # ∂ sym(L X Rᵀ)/∂X_ij = L[:, i] R[:, j]ᵀ + R[:, j] L[:, i]ᵀ
        outer = np.einsum("ai,bj->ijab", t.L, t.R).reshape(rows * cols, N, N)
        outer = outer + outer.transpose(0, 2, 1)
        np.add.at(F, idx.reshape(-1), -outer)
    return [lmi.h] + list(F)


@dataclass
class TerminalCostProgram:
    """A Drake program for (3.47) and the structure the fast backend uses.

    Attributes
    ----------
    prog : MathematicalProgram with decision variables M (symmetric n×n), Y (p×n), κ,
        a linear cost κ and one LinearMatrixInequalityConstraint per vertex plus one for
        the objective.
    M, Y, kappa : the decision-variable arrays (of the balanced program, see
        :func:`formulate_terminal_cost_program`); ``kappa`` is None for the trace objective.
    problem : the numeric data (original coordinates).
    """

    prog: MathematicalProgram
    M: NDArray[Any]
    Y: NDArray[Any]
    kappa: Any
    problem: TerminalCostProblem
    structured: list[_StructuredLmi] = field(repr=False, default_factory=list)
    variables: dict[str, _MatrixVariable] = field(repr=False, default_factory=dict)
    scaling: _Scaling | None = field(repr=False, default=None)
    scaled_problem: TerminalCostProblem | None = field(repr=False, default=None)


def formulate_terminal_cost_program(problem: TerminalCostProblem, balance: bool = True) -> TerminalCostProgram:
    """Build the MathematicalProgram of (3.47) for ``problem`` (see the module docstring).

    With ``balance`` (default) the program is written in balanced coordinates x = D x̂,
    u = E û (D from the Riccati solution at the first vertex, E = R^(−1/2)) and x₀ is
    normalized; :func:`solve_program` maps M, Y, κ back (M = D M̂ D, Y = E Ŷ D, κ = s² κ̂).
    The margin ε then applies to M̂.
    """
    original = problem
    scaling = _balancing_scaling(problem) if balance else _Scaling(
        np.eye(problem.num_states), np.eye(problem.num_inputs), 1.0
    )
    problem = _apply_scaling(problem, scaling)
    n, p = problem.num_states, problem.num_inputs
    prog = MathematicalProgram()
    M = prog.NewSymmetricContinuousVariables(n, "M")
    Y = prog.NewContinuousVariables(p, n, "Y")
    trace = problem.objective is TerminalObjective.WEIGHTED_TRACE
    if trace:
        X = prog.NewSymmetricContinuousVariables(n, "X")
    else:
        kappa = prog.NewContinuousVariables(1, "kappa")
    all_vars = prog.decision_variables()

    def indices(mat: NDArray[Any]) -> NDArray[np.int64]:
        flat = prog.FindDecisionVariableIndices(mat.reshape(-1))
        return np.asarray(flat, dtype=np.int64).reshape(mat.shape)

    variables = {"M": _MatrixVariable("M", indices(M)), "Y": _MatrixVariable("Y", indices(Y))}
    if trace:
        variables["X"] = _MatrixVariable("X", indices(X))
        objective_lmi = _trace_lmi(n)
    else:
        variables["kappa"] = _MatrixVariable("kappa", indices(kappa.reshape(1, 1)))
        objective_lmi = _objective_lmi(problem.x0)
    Cz, Dz = problem.output_matrices()
    structured = [objective_lmi] + [_vertex_lmi(A, problem.B, Cz, Dz, problem.margin) for A in problem.A_vertices]
    m = prog.num_vars()
    for lmi in structured:
        prog.AddLinearMatrixInequalityConstraint(_drake_matrices(lmi, variables, m), all_vars)
    if trace:
        prog.AddLinearCost(problem.x0**2, 0.0, np.diag(X))
        objective = None
    else:
        prog.AddLinearCost(kappa[0])
        objective = kappa[0]
    return TerminalCostProgram(prog, M, Y, objective, original, structured, variables, scaling, problem)


# ----------------------------------------------------------------------------- results
@dataclass
class Verification:
    """Checks of one design (L, K) against its vertex models.

    Attributes
    ----------
    L_eigenvalue_range : (min, max) eigenvalues of L.
    spectral_radii : spectral radius of A_i + B K per vertex (< 1 required).
    decrease_max_eigenvalues : max eigenvalue of (A_i+BK)ᵀL(A_i+BK) − L + Q + KᵀRK per vertex (< 0 required).
    decrease_margin : −max over vertices of the above (> 0 means the decrease is strictly negative).
    relative_decrease_margin : decrease_margin / λ_max(L).
    """

    L_eigenvalue_range: tuple[float, float]
    spectral_radii: list[float]
    decrease_max_eigenvalues: list[float]
    decrease_margin: float
    relative_decrease_margin: float

    @property
    def ok(self) -> bool:
        return (
            self.L_eigenvalue_range[0] > 0
            and max(self.spectral_radii) < 1.0
            and self.decrease_margin > 0.0
        )

    def as_dict(self) -> dict[str, Any]:
        return {
            "L_eigenvalue_range": list(self.L_eigenvalue_range),
            "spectral_radii": list(self.spectral_radii),
            "decrease_max_eigenvalues": list(self.decrease_max_eigenvalues),
            "decrease_margin": self.decrease_margin,
            "relative_decrease_margin": self.relative_decrease_margin,
            "ok": self.ok,
        }


def verify_terminal_cost(
    L: ArrayLike, K: ArrayLike, problem: TerminalCostProblem, raise_on_failure: bool = True
) -> Verification:
    """Check L ≻ 0, the Lyapunov decrease (3.45) at every vertex and Schur stability of A_i + B K.

    Raises :class:`TerminalCostError` naming the failed check unless ``raise_on_failure`` is False.
    """
    L = np.asarray(L, dtype=float)
    K = np.asarray(K, dtype=float)
    n, p = problem.num_states, problem.num_inputs
    if L.shape != (n, n) or K.shape != (p, n):
        raise TerminalCostError(f"design has L {L.shape}, K {K.shape}; expected ({n}, {n}) and ({p}, {n})")
    if not (np.all(np.isfinite(L)) and np.all(np.isfinite(K))):
        raise TerminalCostError("design contains non-finite entries")
    Ls = 0.5 * (L + L.T)
    eig = np.linalg.eigvalsh(Ls)
    stage = problem.Q + K.T @ problem.R @ K
    radii, decrease = [], []
    for A in problem.A_vertices:
        Acl = A + problem.B @ K
        radii.append(float(np.max(np.abs(np.linalg.eigvals(Acl)))))
        D = Acl.T @ Ls @ Acl - Ls + stage
        decrease.append(float(np.linalg.eigvalsh(0.5 * (D + D.T)).max()))
    margin = -max(decrease)
    ver = Verification((float(eig[0]), float(eig[-1])), radii, decrease, margin, margin / float(eig[-1]))
    if raise_on_failure and not ver.ok:
        what = []
        if eig[0] <= 0:
            what.append(f"L is not positive definite (λ_min = {eig[0]:.3g})")
        if max(radii) >= 1:
            what.append(f"A_i + B K not Schur stable (max spectral radius {max(radii):.6f})")
        if margin <= 0:
            what.append(f"Lyapunov decrease not negative at every vertex (worst max eigenvalue {-margin:.3g})")
        raise TerminalCostError("terminal cost verification failed: " + "; ".join(what))
    return ver


@dataclass
class TerminalCostResult:
    """A verified terminal-cost design.

    Attributes
    ----------
    L : (n, n) terminal weight M⁻¹ (cost units per state unit²).
    K : (p, n) stabilizing gain Y M⁻¹ (u = K x, input units per state unit).
    M, Y : the SDP solution.
    kappa : optimal objective (κ ≥ x₀ᵀ L x₀, or tr(diag(x₀)² X) ≥ tr(diag(x₀)² L) for the trace objective).
    solver : backend name; status : solver status string.
    residuals : solver residuals (primal/dual infeasibility, gap) and the minimum eigenvalue
        of every LMI binding of the program evaluated at the solution.
    solve_time_s : wall time of the solve [s] (of the original solve for cached designs).
    verification : :class:`Verification`.
    from_cache : where the design came from (None if solved now).
    key : cache key.
    """

    L: NDArray[np.float64]
    K: NDArray[np.float64]
    M: NDArray[np.float64]
    Y: NDArray[np.float64]
    kappa: float
    solver: str
    status: str
    residuals: dict[str, Any]
    solve_time_s: float
    verification: Verification
    from_cache: Path | None = None
    key: str = ""
    load_time_s: float = 0.0

    def summary(self) -> dict[str, Any]:
        """A JSON-friendly summary (used by the CLI)."""
        return {
            "solver": self.solver,
            "status": self.status,
            "solve_time_s": self.solve_time_s,
            "from_cache": str(self.from_cache) if self.from_cache else None,
            "load_time_s": self.load_time_s,
            "kappa": self.kappa,
            "key": self.key,
            **self.verification.as_dict(),
            "residuals": self.residuals,
        }


# ----------------------------------------------------------------------------- backends
def _import_cvxopt():
    try:
        import cvxopt  # noqa: F401  (optional extra `sdp`, GPL-3)
        from cvxopt import solvers
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise ImportError(
            "The terminal-cost SDP backend needs cvxopt (GPL-3), an optional extra: "
            "pip install 'tiltrotor_drake[sdp]' (or pip install cvxopt), "
            "or use a cached design / another SdpBackend."
        ) from err
    return cvxopt, solvers


def _program_lmis(prog: MathematicalProgram) -> tuple[list[NDArray], list[NDArray], NDArray[np.float64]]:
    """(F₀ list, stacked F_p per binding as (m, N, N) over all decision variables, cost vector c)."""
    m = prog.num_vars()
    F0s, Fs = [], []
    for b in prog.linear_matrix_inequality_constraints():
        F = b.evaluator().F()
        idx = prog.FindDecisionVariableIndices(b.variables())
        N = F[0].shape[0]
        stack = np.zeros((m, N, N))
        for k, i in enumerate(idx):
            stack[i] += F[k + 1]
        F0s.append(np.asarray(F[0]))
        Fs.append(stack)
    if prog.positive_semidefinite_constraints() or prog.linear_equality_constraints() or prog.linear_constraints():
        raise ValueError("the cvxopt backend supports programs with LMI constraints and linear costs only")
    return F0s, Fs, _cost_vector(prog)


def _cost_vector(prog: MathematicalProgram) -> NDArray[np.float64]:
    c = np.zeros(prog.num_vars())
    for b in prog.linear_costs():
        c[prog.FindDecisionVariableIndices(b.variables())] += b.evaluator().a()
    return c


def _lmi_min_eigenvalues(F0s: list[NDArray], Fs: list[NDArray], x: NDArray) -> list[float]:
    return [float(np.linalg.eigvalsh(F0 + np.tensordot(x, F, axes=1)).min()) for F0, F in zip(F0s, Fs)]


_CLIP = 1e-15


class _StructuredKkt:
    """KKT solver for cvxopt's conelp exploiting G(x) = Σ sym(L X Rᵀ) per LMI block.

    With the NT scaling W_k(Z) = r_kᵀ Z r_k of block k and S_k = rti_k rti_kᵀ, the reduced
    system is H·u_x = b_x + Gᵀ(S b_z S) with H_pq = Σ_k ⟨G_kp, S_k G_kq S_k⟩; for terms
    sym(L X Rᵀ), sym(L' X' R'ᵀ) the Hessian block (over vec X, vec X') is
    2·kron(R'ᵀSR, LᵀSL') + 2·kron(L'ᵀSR, LᵀSR')·T (T: vec X' → vec X'ᵀ).
    """

    def __init__(self, structured: list[_StructuredLmi], variables: dict[str, _MatrixVariable], num_vars: int, G, dims):
        self._blocks = [lmi.merged() for lmi in structured]
        self._G = G
        self._dims = dims
        # full vector: concatenation of vec(X) (column-major) per variable
        self._offsets: dict[str, int] = {}
        self._shapes: dict[str, tuple[int, int]] = {}
        rows, cols = [], []
        off = 0
        for name, var in variables.items():
            r, c = var.index.shape
            self._offsets[name], self._shapes[name] = off, (r, c)
            cols.append(var.index.reshape(-1, order="F"))
            rows.append(off + np.arange(r * c))
            off += r * c
        rows_a, cols_a = np.concatenate(rows), np.concatenate(cols)
        self._nfull = off
        self._T = scipy.sparse.csr_matrix((np.ones(rows_a.size), (rows_a, cols_a)), shape=(off, num_vars))
        self._perm: dict[str, NDArray[np.int64]] = {}
        for name, (r, c) in self._shapes.items():
            q = np.empty(r * c, dtype=np.int64)
            for i in range(r):
                for j in range(c):
                    q[i + j * r] = j + i * c
            self._perm[name] = q
        self._m = num_vars

    def hessian(self, rti_list: list[NDArray]) -> NDArray[np.float64]:
        """H over the decision variables for the block scalings rti_k (see the class docstring).

        Products LᵀSL' are formed as (rtiᵀL)ᵀ(rtiᵀL') (Gram form, S = rti·rtiᵀ never formed),
        which keeps the accuracy of the dense solver near the optimum where S is ill-conditioned.

        The Kronecker products of all blocks are summed per (variable, variable, kind) with one
        matrix product: Σ_k kron(P_k, Q_k) = reshuffle(Σ_k vec(P_k) vec(Q_k)ᵀ).
        """
        groups: dict[tuple[str, str, bool], tuple[list[NDArray], list[NDArray]]] = {}
        for terms, rti in zip(self._blocks, rti_list):
            Lh = [rti.T @ t.L for t in terms]
            Rh = [rti.T @ t.R for t in terms]
            for a, ta in enumerate(terms):
                for b, tb in enumerate(terms):
                    plain = groups.setdefault((ta.var, tb.var, False), ([], []))
                    plain[0].append(Rh[a].T @ Rh[b])  # c_a × c_b: (R_bᵀ S R_a)ᵀ
                    plain[1].append(Lh[a].T @ Lh[b])  # r_a × r_b: L_aᵀ S L_b
                    cross = groups.setdefault((ta.var, tb.var, True), ([], []))
                    cross[0].append(Rh[a].T @ Lh[b])  # c_a × r_b: (L_bᵀ S R_a)ᵀ
                    cross[1].append(Lh[a].T @ Rh[b])  # r_a × c_b: L_aᵀ S R_b
        Hf = np.zeros((self._nfull, self._nfull))
        for (va, vb, is_cross), (Ps, Qs) in groups.items():
            p0, q0 = Ps[0].shape, Qs[0].shape
            P = np.stack(Ps).reshape(len(Ps), -1)
            Q = np.stack(Qs).reshape(len(Qs), -1)
            summed = (P.T @ Q).reshape(p0[0], p0[1], q0[0], q0[1]).transpose(0, 2, 1, 3)
            blk = 2.0 * summed.reshape(p0[0] * q0[0], p0[1] * q0[1])
            if is_cross:
                blk = blk[:, self._perm[vb]]
            oa, ob = self._offsets[va], self._offsets[vb]
            Hf[oa : oa + blk.shape[0], ob : ob + blk.shape[1]] += blk
        T = self._T
        return np.asarray((T.T @ (T.T @ Hf).T).T)

    def __call__(self, W):
        from cvxopt import matrix, misc  # optional extra `sdp`

        rti = [np.array(r) for r in W["rti"]]
        H = self.hessian(rti)
        H = 0.5 * (H + H.T)
        try:
            chol = scipy.linalg.cho_factor(H, lower=True, check_finite=False)
            solve_h = lambda rhs: scipy.linalg.cho_solve(chol, rhs, check_finite=False)
        except np.linalg.LinAlgError:
            # Near the optimum H is ill-conditioned beyond double precision and rounding makes it
            # indefinite; the Gram form used by dense solvers is PSD by construction. Restore
            # that: clip the spectrum (cvxopt's iterative refinement corrects the rest).
            w, V = np.linalg.eigh(H)
            w = np.maximum(w, _CLIP * w[-1])
            solve_h = lambda rhs: V @ ((V.T @ rhs) / w)
        dims, G = self._dims, self._G
        sizes = dims["s"]

        def blocks(vec: NDArray) -> list[NDArray]:
            out, off = [], 0
            for N in sizes:
                Z = vec[off : off + N * N].reshape(N, N, order="F")
                Zl = np.tril(Z)
                out.append(Zl + np.tril(Z, -1).T)
                off += N * N
            return out

        def solve(x, y, z):
            bx = np.array(x).ravel()
            bz = blocks(np.array(z).ravel())
            scaled = np.concatenate([(r @ ((r.T @ Z @ r) @ r.T)).ravel(order="F") for r, Z in zip(rti, bz)])
            gt = matrix(0.0, (self._m, 1))
            misc.sgemv(G, matrix(scaled), gt, dims, trans="T")
            ux = solve_h(bx + np.array(gt).ravel())
            gx = matrix(0.0, (sum(N * N for N in sizes), 1))
            misc.sgemv(G, matrix(ux), gx, dims, trans="N")
            gxb = blocks(np.array(gx).ravel())
            v = np.concatenate([(r.T @ (Gx - Z) @ r).ravel(order="F") for r, Gx, Z in zip(rti, gxb, bz)])
            x[:] = matrix(ux)
            z[:] = matrix(v)

        return solve


_OPENBLAS_THREAD_FUNCTIONS = (
    ("scipy_openblas_set_num_threads64_", "scipy_openblas_get_num_threads64_"),
    ("scipy_openblas_set_num_threads", "scipy_openblas_get_num_threads"),
    ("openblas_set_num_threads", "openblas_get_num_threads"),
)


@contextlib.contextmanager
def single_threaded_blas():
    """Run the block with one BLAS thread (numpy's, scipy's and cvxopt's OpenBLAS).

    The SDP's dense kernels are small (≤ 520²); on a 2-core machine that is also running
    other work, OpenBLAS threads contend and a 400×400 Cholesky takes 14 ms instead of 1 ms
    (the whole 24-state solve 17 s instead of 4 s). Uses threadpoolctl when installed,
    otherwise OpenBLAS's own thread-count functions through ctypes.
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        threadpool_limits = None
    if threadpool_limits is not None:
        with threadpool_limits(limits=1, user_api="blas"):
            yield
        return
    restore = []
    for package in ("numpy", "scipy", "cvxopt"):
        spec = importlib.util.find_spec(package)
        if spec is None or not spec.submodule_search_locations:
            continue
        libs_dir = Path(list(spec.submodule_search_locations)[0]).parent / f"{package}.libs"
        for path in glob.glob(str(libs_dir / "*openblas*.so*")):
            try:
                lib = ctypes.CDLL(path)
            except OSError:
                continue
            for set_name, get_name in _OPENBLAS_THREAD_FUNCTIONS:
                if hasattr(lib, set_name) and hasattr(lib, get_name):
                    setter, getter = getattr(lib, set_name), getattr(lib, get_name)
                    setter.argtypes, getter.restype = [ctypes.c_int], ctypes.c_int
                    restore.append((setter, getter()))
                    setter(1)
                    break
    try:
        yield
    finally:
        for setter, count in restore:
            setter(count)


def _solve_cvxopt(tcp: TerminalCostProgram, structured: bool, verbose: bool) -> tuple[NDArray, str, dict]:
    with single_threaded_blas():
        return _solve_cvxopt_impl(tcp, structured, verbose)


def _solve_cvxopt_impl(tcp: TerminalCostProgram, structured: bool, verbose: bool) -> tuple[NDArray, str, dict]:
    cvxopt, solvers = _import_cvxopt()
    F0s, Fs, c = _program_lmis(tcp.prog)
    m = c.size
    # cvxopt: h − G x ⪰ 0 with G_p = −F_p, h = F₀ (full symmetric columns, column-major)
    rows, cols, vals = [], [], []
    offset = 0
    for F in Fs:
        N = F.shape[1]
        p, i, j = np.nonzero(F)
        rows.append(offset + i + j * N)
        cols.append(p)
        vals.append(-F[p, i, j])
        offset += N * N
    G = cvxopt.spmatrix(np.concatenate(vals).tolist(), np.concatenate(rows).tolist(), np.concatenate(cols).tolist(), size=(offset, m))
    h = cvxopt.matrix(np.concatenate([F0.ravel(order="F") for F0 in F0s]))
    dims = {"l": 0, "q": [], "s": [F0.shape[0] for F0 in F0s]}
    options = {"show_progress": verbose, "maxiters": 60, "refinement": 3 if structured else 1, **CVXOPT_TOLERANCES}
    kkt = _StructuredKkt(tcp.structured, tcp.variables, m, G, dims) if structured else "chol"
    sol = solvers.conelp(cvxopt.matrix(c), G, h, dims, kktsolver=kkt, options=options)
    x = np.array(sol["x"]).ravel() if sol["x"] is not None else np.full(m, np.nan)
    residuals = {
        "primal_infeasibility": sol.get("primal infeasibility"),
        "dual_infeasibility": sol.get("dual infeasibility"),
        "gap": sol.get("gap"),
        "relative_gap": sol.get("relative gap"),
        "iterations": sol.get("iterations"),
    }
    if np.all(np.isfinite(x)):
        residuals["lmi_min_eigenvalues"] = _lmi_min_eigenvalues(F0s, Fs, x)
    return x, str(sol["status"]), residuals


def _solve_drake(tcp: TerminalCostProgram, backend: SdpBackend) -> tuple[NDArray, str, dict]:
    solver = {SdpBackend.DRAKE_CLARABEL: ClarabelSolver, SdpBackend.DRAKE_SCS: ScsSolver, SdpBackend.DRAKE_CSDP: CsdpSolver}[
        backend
    ]()
    if not solver.available():
        raise TerminalCostError(f"{backend.value} is not available in this pydrake build")
    result = solver.Solve(tcp.prog)
    details = result.get_solver_details()
    status = f"{result.get_solution_result().name}"
    for attr in ("status", "scs_status", "primal_value", "solution_status"):
        if hasattr(details, attr):
            status += f" ({attr}={getattr(details, attr)})"
    x = result.GetSolution(tcp.prog.decision_variables())
    F0s, Fs, _ = _program_lmis(tcp.prog)
    residuals: dict[str, Any] = {"lmi_min_eigenvalues": _lmi_min_eigenvalues(F0s, Fs, x)}
    if not result.is_success():
        status = "failed: " + status
    return np.asarray(x, dtype=float), status, residuals


def solve_program(tcp: TerminalCostProgram, backend: SdpBackend = SdpBackend.CVXOPT, verbose: bool = False) -> TerminalCostResult:
    """Solve a formulated program with ``backend`` and verify the design (no caching).

    Raises :class:`TerminalCostError` if the solver does not report an optimal solution
    (e.g. the LMI is infeasible) or the design fails :func:`verify_terminal_cost`.
    """
    if not isinstance(backend, SdpBackend):
        raise ValueError(f"backend must be an SdpBackend, got {backend!r}")
    t0 = time.perf_counter()
    if backend in (SdpBackend.CVXOPT, SdpBackend.CVXOPT_DENSE):
        x, status, residuals = _solve_cvxopt(tcp, backend is SdpBackend.CVXOPT, verbose)
        ok = status == "optimal"
        if status == "unknown" and _near_optimal(residuals):
            # cvxopt reached the accuracy limit of its normal equations before its (tight)
            # stopping test; the residuals are small and the design is verified below.
            status = "unknown (accuracy limit reached; residuals within near-optimal tolerances)"
            ok = True
    else:
        x, status, residuals = _solve_drake(tcp, backend)
        ok = not status.startswith("failed")
    elapsed = time.perf_counter() - t0
    if not ok or not np.all(np.isfinite(x)):
        raise TerminalCostError(
            f"terminal-cost SDP not solved by {backend.value}: status {status!r} "
            f"(infeasible LMI or solver failure); residuals {_short(residuals)}"
        )
    M = x[tcp.variables["M"].index]
    Y = x[tcp.variables["Y"].index]
    kappa = float(_cost_vector(tcp.prog) @ x)
    if tcp.scaling is not None:
        sc = tcp.scaling
        M = sc.D @ M @ sc.D
        Y = sc.E @ Y @ sc.D
        kappa *= sc.s**2
    L = np.linalg.inv(0.5 * (M + M.T))
    L = 0.5 * (L + L.T)
    K = Y @ L
    ver = verify_terminal_cost(L, K, tcp.problem)
    return TerminalCostResult(L, K, M, Y, kappa, backend.value, status, residuals, elapsed, ver)


#: cvxopt stopping tolerances. The normal equations of this SDP lose accuracy once the relative
#: gap is ~1e-4 (the iterates then wander), so ask for what double precision delivers here:
#: feasibility 1e-6 and an objective within 0.1 % of the optimum. The decrease and stability
#: of the design are verified independently afterwards.
CVXOPT_TOLERANCES = {"abstol": 1e-7, "reltol": 1e-3, "feastol": 1e-6}
#: Residuals accepted when cvxopt stops with status 'unknown' at its accuracy limit.
NEAR_OPTIMAL_TOLERANCES = {"primal_infeasibility": 1e-5, "dual_infeasibility": 1e-3, "relative_gap": 1e-3}


def _near_optimal(residuals: dict) -> bool:
    for key, tol in NEAR_OPTIMAL_TOLERANCES.items():
        value = residuals.get(key)
        if value is None or not (abs(value) <= tol):
            return False
    return True


def _short(residuals: dict) -> dict:
    return {k: v for k, v in residuals.items() if k != "lmi_min_eigenvalues"}


# ----------------------------------------------------------------------------- cache
def design_key(params: TiltrotorParams, weights: Weights, settings: TerminalCostSettings) -> str:
    """SHA-256 (hex) of everything that defines a design (the backend excluded)."""
    payload = {
        "version": FORMULATION_VERSION,
        "params": [repr(float(v)) for v in params.as_vector()] + [repr(float(v)) for v in params.friction],
        "weights": [repr(float(v)) for v in weights.as_vector()],
        "box": [[repr(v) for v in row] for row in settings.acceleration_box],
        "kind": settings.kind.value,
        "sample_time": repr(float(settings.sample_time)),
        "discretization": settings.discretization.value,
        "margin": repr(float(settings.margin)),
        "x0": settings.x0.value if isinstance(settings.x0, InitialState) else [repr(v) for v in settings.x0],
        "yaw": repr(float(settings.yaw)),
    }
    if settings.objective is not TerminalObjective.INITIAL_STATE:  # keeps the keys of the shipped designs
        payload["objective"] = settings.objective.value
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


def cache_dir() -> Path:
    """User cache directory: ``$TILTROTOR_CACHE_DIR/terminal_cost`` or ``~/.cache/tiltrotor_drake/terminal_cost``."""
    base = os.environ.get(CACHE_ENV)
    root = Path(base).expanduser() if base else Path.home() / ".cache" / "tiltrotor_drake"
    return root / "terminal_cost"


def cache_filename(settings: TerminalCostSettings, key: str) -> str:
    return f"{settings.kind.value}-{key[:20]}.npz"


def _save(path: Path, result: TerminalCostResult) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez(
        tmp,
        L=result.L,
        K=result.K,
        M=result.M,
        Y=result.Y,
        kappa=result.kappa,
        meta=json.dumps(
            {
                "solver": result.solver,
                "status": result.status,
                "solve_time_s": result.solve_time_s,
                "residuals": _jsonable(result.residuals),
                "key": result.key,
            }
        ),
    )
    os.replace(tmp, path)


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    return obj


def _load(path: Path, problem: TerminalCostProblem, key: str) -> TerminalCostResult | None:
    t0 = time.perf_counter()
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            if meta.get("key") != key:
                return None
            L, K, M, Y = (np.array(data[k]) for k in ("L", "K", "M", "Y"))
            kappa = float(data["kappa"])
    except (OSError, KeyError, ValueError):
        return None
    ver = verify_terminal_cost(L, K, problem)
    return TerminalCostResult(
        L, K, M, Y, kappa, meta["solver"], meta["status"], meta["residuals"], meta["solve_time_s"], ver,
        from_cache=path, key=key, load_time_s=time.perf_counter() - t0,
    )


def solve_terminal_cost(
    params: TiltrotorParams | None = None,
    weights: Weights | None = None,
    settings: TerminalCostSettings | None = None,
    use_cache: bool = True,
    write_cache: bool = True,
    verbose: bool = False,
) -> TerminalCostResult:
    """The verified terminal cost (L, K) for a design, from the cache or by solving (3.47).

    Looks first in the package data directory, then in :func:`cache_dir`; solves with
    ``settings.backend`` otherwise and (if ``write_cache``) stores the result in the user
    cache. A cached design is re-verified against freshly linearized vertex models.

    Parameters
    ----------
    params : plant parameters (default Table 1).
    weights : Σ_ρ, Σ_λ (default (4.43–4.45) at the hover equilibrium of ``params``).
    settings : model kind, box, t_s, margin, x₀, backend.
    use_cache, write_cache : read / write the on-disk cache.
    verbose : print solver progress.

    Raises
    ------
    TerminalCostError : the SDP is infeasible, the solver fails, or verification fails.
    ImportError : cvxopt is needed and missing.
    """
    params = params if params is not None else TiltrotorParams()
    weights = weights if weights is not None else default_weights(params)
    settings = settings if settings is not None else TerminalCostSettings()
    problem = build_problem(params, weights, settings)
    key = design_key(params, weights, settings)
    name = cache_filename(settings, key)
    if use_cache:
        for directory in (PACKAGE_DATA_DIR, cache_dir()):
            path = directory / name
            if path.is_file():
                hit = _load(path, problem, key)
                if hit is not None:
                    return hit
    tcp = formulate_terminal_cost_program(problem)
    result = solve_program(tcp, settings.backend, verbose=verbose)
    result.key = key
    if write_cache:
        _save(cache_dir() / name, result)
    return result


# ----------------------------------------------------------------------------- CLI and bench
def cli_main(argv: Sequence[str] | None = None) -> int:
    """``tiltrotor terminal-cost [--model incremental|nonincremental] [--json] [--no-cache] [--backend B]``.

    Prints the solve time, the eigenvalue range of L, the spectral radius of A_i + B K at
    each vertex and the worst Lyapunov decrease margin. Returns the exit code.
    """
    parser = ArgumentParser(
        prog="tiltrotor terminal-cost",
        description="Solve (or load from the cache) the terminal-cost LMI (3.47) and print the solve time, the "
                    "eigenvalues of L, the closed-loop spectral radii and the Lyapunov decrease margin.")
    parser.add_argument("--model", choices=[k.value for k in ModelKind], default=ModelKind.NONINCREMENTAL.value,
                        help="which error model the terminal cost is for (default: nonincremental)")
    parser.add_argument("--backend", choices=[b.value for b in SdpBackend], default=SdpBackend.CVXOPT.value,
                        help="SDP solver for the LMI (default: cvxopt)")
    parser.add_argument("--no-cache", action="store_true", help="solve even if a cached design exists")
    parser.add_argument("--json", action="store_true", help="print a JSON summary")
    parser.add_argument("--verbose", action="store_true", help="print solver progress")
    args = parser.parse_args(list(argv) if argv is not None else None)
    settings = TerminalCostSettings(kind=ModelKind(args.model), backend=SdpBackend(args.backend))
    t0 = time.perf_counter()
    try:
        result = solve_terminal_cost(settings=settings, use_cache=not args.no_cache, verbose=args.verbose)
    except (TerminalCostError, ImportError) as err:
        print(f"terminal-cost: {err}", file=sys.stderr)
        return 1
    total = time.perf_counter() - t0
    summary = {"model": args.model, "wall_time_s": total, **result.summary()}
    if args.json:
        print(json.dumps(_jsonable(summary), indent=2))
        return 0
    v = result.verification
    src = f"cache {result.from_cache} (loaded in {result.load_time_s * 1e3:.1f} ms)" if result.from_cache else "solved now"
    print(f"terminal cost, {args.model} model ({result.L.shape[0]} states), {src}")
    print(f"  solver {result.solver}: {result.status}, solve time {result.solve_time_s:.2f} s, wall {total:.2f} s")
    print(f"  eig(L) in [{v.L_eigenvalue_range[0]:.4g}, {v.L_eigenvalue_range[1]:.4g}]")
    for i, (rho, d) in enumerate(zip(v.spectral_radii, v.decrease_max_eigenvalues)):
        print(f"  vertex {i}: spectral radius of A_i + B K = {rho:.6f}, max eig of decrease = {d:.3g}")
    print(f"  worst decrease margin {v.decrease_margin:.3g} (relative to λ_max(L): {v.relative_decrease_margin:.3g})")
    return 0


__all__ = [
    "CACHE_ENV",
    "PACKAGE_DATA_DIR",
    "InitialState",
    "TerminalObjective",
    "SdpBackend",
    "TerminalCostError",
    "TerminalCostProblem",
    "TerminalCostProgram",
    "TerminalCostResult",
    "TerminalCostSettings",
    "Verification",
    "build_problem",
    "cache_dir",
    "cli_main",
    "design_key",
    "formulate_terminal_cost_program",
    "solve_program",
    "solve_terminal_cost",
    "verify_terminal_cost",
]
