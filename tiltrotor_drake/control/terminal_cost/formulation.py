"""The semidefinite program of (3.47) in Drake's ``MathematicalProgram``, with its LMI structure.

Every LMI block is h − G(x) ⪰ 0 with G(x) = Σ sym(L·X·Rᵀ) over the matrix variables X
(M, Y, κ or the trace bound X); :func:`formulate_terminal_cost_program` adds each block as a
``LinearMatrixInequalityConstraint`` and keeps the structure for the cvxopt KKT solver.
:func:`program_lmis` reads the bindings of a program back as dense matrices for the backends.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pydrake.solvers import MathematicalProgram

from tiltrotor_drake.control.terminal_cost.problem import (
    Scaling,
    TerminalCostProblem,
    TerminalObjective,
    apply_scaling,
    balancing_scaling,
)


@dataclass
class MatrixVariable:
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
class StructuredLmi:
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


def _vertex_lmi(A: NDArray, B: NDArray, Cz: NDArray, Dz: NDArray, margin: float) -> StructuredLmi:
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
    return StructuredLmi(h, terms)


def _objective_lmi(x0: NDArray) -> StructuredLmi:
    n = x0.size
    e0 = np.zeros((n + 1, 1))
    e0[0] = 1.0
    E = np.zeros((n + 1, n))
    E[1:] = np.eye(n)
    h = np.zeros((n + 1, n + 1))
    h[0, 1:] = x0
    h[1:, 0] = x0
    return StructuredLmi(h, [_Term("kappa", -0.5 * e0, e0), _Term("M", -0.5 * E, E)])


def _trace_lmi(n: int) -> StructuredLmi:
    """[X I; I M] ⪰ 0, i.e. X ⪰ M⁻¹ = L."""
    E1 = np.zeros((2 * n, n))
    E1[:n] = np.eye(n)
    E2 = np.zeros((2 * n, n))
    E2[n:] = np.eye(n)
    h = E1 @ E2.T + E2 @ E1.T
    return StructuredLmi(h, [_Term("X", -0.5 * E1, E1), _Term("M", -0.5 * E2, E2)])


def _drake_matrices(lmi: StructuredLmi, variables: dict[str, MatrixVariable], num_vars: int) -> list[NDArray]:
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
    structured: list[StructuredLmi] = field(repr=False, default_factory=list)
    variables: dict[str, MatrixVariable] = field(repr=False, default_factory=dict)
    scaling: Scaling | None = field(repr=False, default=None)
    scaled_problem: TerminalCostProblem | None = field(repr=False, default=None)


def formulate_terminal_cost_program(problem: TerminalCostProblem, balance: bool = True) -> TerminalCostProgram:
    """Build the MathematicalProgram of (3.47) for ``problem`` (see the module docstring).

    With ``balance`` (default) the program is written in balanced coordinates x = D x̂,
    u = E û (D from the Riccati solution at the first vertex, E = R^(−1/2)) and x₀ is
    normalized; :func:`solve_program` maps M, Y, κ back (M = D M̂ D, Y = E Ŷ D, κ = s² κ̂).
    The margin ε then applies to M̂.
    """
    original = problem
    scaling = balancing_scaling(problem) if balance else Scaling(
        np.eye(problem.num_states), np.eye(problem.num_inputs), 1.0
    )
    problem = apply_scaling(problem, scaling)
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

    variables = {"M": MatrixVariable("M", indices(M)), "Y": MatrixVariable("Y", indices(Y))}
    if trace:
        variables["X"] = MatrixVariable("X", indices(X))
        objective_lmi = _trace_lmi(n)
    else:
        variables["kappa"] = MatrixVariable("kappa", indices(kappa.reshape(1, 1)))
        objective_lmi = _objective_lmi(problem.x0)
    Cz, Dz = problem.output_matrices()
    structured = [objective_lmi] + [_vertex_lmi(A, B, Cz, Dz, problem.margin) for A, B in problem.vertex_models()]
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


def program_lmis(prog: MathematicalProgram) -> tuple[list[NDArray], list[NDArray], NDArray[np.float64]]:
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
    return F0s, Fs, cost_vector(prog)


def cost_vector(prog: MathematicalProgram) -> NDArray[np.float64]:
    c = np.zeros(prog.num_vars())
    for b in prog.linear_costs():
        c[prog.FindDecisionVariableIndices(b.variables())] += b.evaluator().a()
    return c


def lmi_min_eigenvalues(F0s: list[NDArray], Fs: list[NDArray], x: NDArray) -> list[float]:
    return [float(np.linalg.eigvalsh(F0 + np.tensordot(x, F, axes=1)).min()) for F0, F in zip(F0s, Fs)]

