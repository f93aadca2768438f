"""Solving a formulated terminal-cost program: the backends of :class:`SdpBackend` and the verified result."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pydrake.solvers import ClarabelSolver, CsdpSolver, ScsSolver

from tiltrotor_drake.control.terminal_cost.cvxopt_backend import near_optimal, solve_cvxopt
from tiltrotor_drake.control.terminal_cost.formulation import (
    TerminalCostProgram,
    cost_vector,
    lmi_min_eigenvalues,
    program_lmis,
)
from tiltrotor_drake.control.terminal_cost.problem import SdpBackend, TerminalCostError
from tiltrotor_drake.control.terminal_cost.verification import Verification, verify_terminal_cost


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
    F0s, Fs, _ = program_lmis(tcp.prog)
    residuals: dict[str, Any] = {"lmi_min_eigenvalues": lmi_min_eigenvalues(F0s, Fs, x)}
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
        x, status, residuals = solve_cvxopt(tcp, backend is SdpBackend.CVXOPT, verbose)
        ok = status == "optimal"
        if status == "unknown" and near_optimal(residuals):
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
    kappa = float(cost_vector(tcp.prog) @ x)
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


def _short(residuals: dict) -> dict:
    return {k: v for k, v in residuals.items() if k != "lmi_min_eigenvalues"}

