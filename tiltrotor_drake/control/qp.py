"""Dense convex QPs of the MPCs and the solvers behind one small interface.

Every QP here has the form::

    minimize    ½·zᵀ·H·z + gᵀ·z
    subject to  z_lower ≤ z ≤ z_upper          (optional simple bounds)
                c_lower ≤ C·z ≤ c_upper        (general rows, ±inf allowed)

which is (3.16)/(3.32) with 𝒢 = H, f′ = g and A_r·z ≤ b_r written two-sided.

Backends (:class:`QpBackend`):

- ``DAQP`` — the ``daqp`` package, a dual active-set solver made for small dense MPC
  QPs: the fast path.
- ``CLARABEL`` — Drake's ``ClarabelSolver`` (interior point), the accurate default
  for Drake users.
- ``OSQP`` — Drake's ``OsqpSolver`` (ADMM), with tight tolerances.

The Drake backends build one ``MathematicalProgram`` per solver object and update its
cost and constraint coefficients in place at every solve. Every result is checked:
the solver's own status (Drake reports OSQP's "solved inaccurate" and Clarabel's
"AlmostSolved" as success, so the details are read), finiteness and the primal
residual of the returned point. A result whose ``success`` is ``False`` must not be
applied.
"""

from __future__ import annotations

import enum
import functools
import math
import time
from dataclasses import dataclass
from typing import Protocol

import daqp
import numpy as np
from numpy.typing import NDArray
from pydrake.solvers import ClarabelSolver, MathematicalProgram, OsqpSolver, SolverOptions

__all__ = [
    "QpBackend",
    "QpStatus",
    "QpData",
    "QpResult",
    "QpSolver",
    "QpSolverSettings",
    "DaqpQpSolver",
    "DrakeQpSolver",
    "make_qp_solver",
    "check_solution",
    "stacked_bounds",
]


class QpBackend(enum.Enum):
    """Which QP solver runs the MPC's optimization."""

    DAQP = "daqp"
    CLARABEL = "clarabel"
    OSQP = "osqp"

    @classmethod
    def parse(cls, value: QpBackend | str) -> QpBackend:
        """From a YAML/CLI string (case-insensitive) or an existing member."""
        if isinstance(value, cls):
            return value
        try:
            return cls(str(value).strip().lower())
        except ValueError:
            choices = ", ".join(m.value for m in cls)
            raise ValueError(f"backend must be one of {choices}, got {value!r}") from None

    @property
    def code(self) -> int:
        """A small integer for vector logs (0 DAQP, 1 Clarabel, 2 OSQP)."""
        return _BACKEND_CODES[self]


_BACKEND_CODES: dict[QpBackend, int] = {b: i for i, b in enumerate(QpBackend)}


class QpStatus(enum.IntEnum):
    """Outcome of one QP solve, after checking (the integer goes into vector logs)."""

    OPTIMAL = 0
    INACCURATE = 1
    INFEASIBLE = 2
    ITERATION_LIMIT = 3
    NUMERICAL_ERROR = 4
    CHECK_FAILED = 5
    NOT_SOLVED = 6


@dataclass
class QpData:
    """Data of one QP (see the module docstring). Arrays are float64, C-contiguous.

    Attributes
    ----------
    H : (nz, nz) symmetric positive definite Hessian.
    g : (nz,) linear term.
    C : (nc, nz) general constraint rows (nc may be 0).
    c_lower, c_upper : (nc,) row bounds (±inf allowed).
    z_lower, z_upper : (nz,) simple bounds, or ``None`` for none.
    """

    H: NDArray[np.float64]
    g: NDArray[np.float64]
    C: NDArray[np.float64]
    c_lower: NDArray[np.float64]
    c_upper: NDArray[np.float64]
    z_lower: NDArray[np.float64] | None = None
    z_upper: NDArray[np.float64] | None = None

    @property
    def n_var(self) -> int:
        """Number of decision variables."""
        return int(self.g.shape[0])

    @property
    def n_rows(self) -> int:
        """Number of general constraint rows."""
        return int(self.C.shape[0])

    @property
    def has_bounds(self) -> bool:
        """Whether simple bounds are present."""
        return self.z_lower is not None

    def validate(self) -> None:
        """Raise ``ValueError`` on inconsistent shapes or non-finite H, g, C."""
        nz = self.n_var
        if self.H.shape != (nz, nz):
            raise ValueError(f"QpData.H must be ({nz}, {nz}), got {self.H.shape}")
        if self.C.ndim != 2 or self.C.shape[1] != nz:
            raise ValueError(f"QpData.C must have {nz} columns, got {self.C.shape}")
        nc = self.C.shape[0]
        if self.c_lower.shape != (nc,) or self.c_upper.shape != (nc,):
            raise ValueError(f"QpData.c_lower/c_upper must have {nc} entries")
        if (self.z_lower is None) != (self.z_upper is None):
            raise ValueError("QpData.z_lower and z_upper must both be given or both be None")
        if self.z_lower is not None and (self.z_lower.shape != (nz,) or self.z_upper.shape != (nz,)):
            raise ValueError(f"QpData.z_lower/z_upper must have {nz} entries")
        for name in ("H", "g", "C"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"QpData.{name} has non-finite entries")

    def objective(self, z: NDArray[np.float64]) -> float:
        """½·zᵀHz + gᵀz."""
        return float(0.5 * z @ self.H @ z + self.g @ z)


@dataclass(frozen=True)
class QpResult:
    """A checked QP result.

    Attributes
    ----------
    z : (nz,) solution (NaN when none was returned).
    status : QpStatus after checking.
    success : bool, ``status is OPTIMAL``: the only results that may be applied.
    backend : QpBackend that produced it.
    iterations : solver iterations.
    solve_time_s : wall time of the solver call [s] (including Drake's setup for the
        Drake backends).
    objective : ½·zᵀHz + gᵀz at z (NaN without a solution).
    n_active : constraints (rows and bounds) within the activity tolerance of a bound.
    max_violation : largest absolute primal violation of the returned point (rows' units).
    detail : the solver's own status text.
    """

    z: NDArray[np.float64]
    status: QpStatus
    backend: QpBackend
    iterations: int
    solve_time_s: float
    objective: float
    n_active: int
    max_violation: float
    detail: str

    @property
    def success(self) -> bool:
        """True only for a checked optimal solution."""
        return self.status is QpStatus.OPTIMAL

    @classmethod
    def new(cls, z, status, backend, iterations, solve_time_s, objective, n_active, max_violation, detail) -> QpResult:
        """The same object as ``QpResult(...)``, made without the frozen dataclass's per-field ``__setattr__``
        (about 1 µs less: the MPC makes one per sample). Arguments are taken as given, unchecked."""
        obj = object.__new__(cls)
        object.__setattr__(obj, "__dict__", {
            "z": z, "status": status, "backend": backend, "iterations": iterations, "solve_time_s": solve_time_s,
            "objective": objective, "n_active": n_active, "max_violation": max_violation, "detail": detail})
        return obj


@dataclass(frozen=True)
class QpSolverSettings:
    """Tolerances of the QP solvers and of the result check.

    Attributes
    ----------
    feasibility_tol : float
        Largest accepted primal violation, absolute plus relative to the bound's
        magnitude (|violation| ≤ tol·(1 + |bound|)).
    active_tol : float
        A constraint counts as active when within active_tol·(1 + |bound|) of a bound.
    iteration_limit : int
        Iteration cap passed to every solver.
    clarabel_tol : float
        Clarabel's gap and feasibility tolerances (tol_gap_abs, tol_gap_rel, tol_feas,
        tol_ktratio). Measured on 200 closed-loop NI-SSMPC QPs: moves within 3e-5 of DAQP
        at 1e-8, 3e-8 at 1e-10; at 1e-10 Clarabel stalls ("InsufficientProgress") on most
        28-state I-SSMPC QPs, hence the default 1e-8.
    osqp_tol : float
        OSQP's eps_abs and eps_rel.
    try_unconstrained : bool
        DAQP fast path only: first test the unconstrained minimizer z* = −H⁻¹g; when it
        meets every bound and row exactly it is the QP's solution (zero multipliers satisfy
        the KKT conditions of a strictly convex QP) and DAQP is not called (the result
        then reports 0 iterations and says so in ``detail``).
    warm_start : bool
        DAQP: start from the active set of the previous solve of the same size (the sign
        of its multipliers picks the bound), retrying cold if DAQP rejects that start.
    """

    feasibility_tol: float = 1e-6
    active_tol: float = 1e-6
    iteration_limit: int = 10_000
    clarabel_tol: float = 1e-8
    osqp_tol: float = 1e-9
    try_unconstrained: bool = True
    warm_start: bool = True

    def __post_init__(self) -> None:
        for name in ("feasibility_tol", "active_tol", "clarabel_tol", "osqp_tol"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"QpSolverSettings.{name} must be a positive number, got {v!r}")
        if not isinstance(self.iteration_limit, int) or self.iteration_limit < 1:
            raise ValueError(f"QpSolverSettings.iteration_limit must be a positive integer, got {self.iteration_limit!r}")
        for name in ("try_unconstrained", "warm_start"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"QpSolverSettings.{name} must be a bool, got {getattr(self, name)!r}")


def stacked_bounds(data: QpData) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(lower, upper) over [z (if it has simple bounds); C·z], as DAQP takes them."""
    if data.z_lower is None:
        return data.c_lower, data.c_upper
    return np.concatenate([data.z_lower, data.c_lower]), np.concatenate([data.z_upper, data.c_upper])


def check_solution(
    data: QpData,
    z: NDArray[np.float64],
    settings: QpSolverSettings,
    bounds: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
) -> tuple[float, int, bool]:
    """Check ``z`` against the constraints of ``data``.

    For each bounded quantity r (z itself if it has simple bounds, then C·z) the
    violation is v = max(lower − r, r − upper); the bound is met when
    v ≤ feasibility_tol·(1 + |r|) and active when v ≥ −active_tol·(1 + |r|). Infinite
    bounds are never violated nor active. ``bounds`` may pass :func:`stacked_bounds`.

    Returns
    -------
    (max_violation, n_active, feasible) : the largest absolute violation (``inf`` for a
    non-finite z), the number of active rows and bounds, and whether every bound is met.
    """
    lo, up = bounds if bounds is not None else stacked_bounds(data)
    r = data.C @ z
    if data.z_lower is not None:
        r = np.concatenate([z, r])
    if r.size == 0:
        finite = bool(np.isfinite(z).all())
        return (0.0 if finite else math.inf), 0, finite
    margin = np.minimum(r - lo, up - r)  # ≥ 0 when met; +inf for infinite bounds; NaN for a NaN z
    worst = float(-margin.min())
    scale = np.abs(r)
    scale += 1.0
    margin /= scale
    feasible = bool(margin.min() >= -settings.feasibility_tol)  # False for NaN
    if not math.isfinite(worst):
        return math.inf, 0, False
    n_active = int(np.count_nonzero(margin <= settings.active_tol))
    return max(worst, 0.0), n_active, feasible


class QpSolver(Protocol):
    """Anything that solves a :class:`QpData` of fixed size into a checked :class:`QpResult`."""

    backend: QpBackend

    def solve(self, data: QpData) -> QpResult: ...


def _finish(
    data: QpData,
    z: NDArray[np.float64],
    status: QpStatus,
    backend: QpBackend,
    iterations: int,
    elapsed: float,
    detail: str,
    settings: QpSolverSettings,
    bounds: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
    objective: float | None = None,
) -> QpResult:
    z = np.asarray(z, dtype=float).reshape(-1)
    if z.shape != (data.n_var,):
        z = np.full(data.n_var, np.nan)
        status = QpStatus.NUMERICAL_ERROR if status is QpStatus.OPTIMAL else status
    violation, n_active, feasible = check_solution(data, z, settings, bounds)
    if status is QpStatus.OPTIMAL and not feasible:
        status = QpStatus.CHECK_FAILED
        detail = f"{detail}; primal violation {violation:.3g} above tolerance"
    if not math.isfinite(violation):
        objective = math.nan
    elif objective is None:
        objective = data.objective(z)
    return QpResult(z, status, backend, int(iterations), float(elapsed), objective, n_active, violation, detail)


#: DAQP exit flags (daqp/include/constants.h).
DAQP_STATUS: dict[int, tuple[QpStatus, str]] = {
    1: (QpStatus.OPTIMAL, "optimal"),
    2: (QpStatus.INACCURATE, "soft optimal"),
    -1: (QpStatus.INFEASIBLE, "infeasible"),
    -2: (QpStatus.NUMERICAL_ERROR, "cycling"),
    -3: (QpStatus.INFEASIBLE, "unbounded"),
    -4: (QpStatus.ITERATION_LIMIT, "iteration limit"),
    -5: (QpStatus.NUMERICAL_ERROR, "nonconvex"),
    -6: (QpStatus.NUMERICAL_ERROR, "initial active set overdetermined"),
}


class DaqpQpSolver:
    """DAQP on the dense QP (the fast path).

    Simple bounds are passed as DAQP's leading bounds; general rows follow. With
    ``settings.warm_start`` the active set of the previous solve of the same size (from
    the signs of its multipliers) is DAQP's initial working set (its ``sense`` flags);
    if DAQP rejects it, the QP is solved again from the empty set.
    """

    backend: QpBackend = QpBackend.DAQP

    def __init__(self, settings: QpSolverSettings | None = None) -> None:
        self.settings = settings if settings is not None else QpSolverSettings()
        self._sense: NDArray[np.int32] | None = None  # working set of the last solve

    def _daqp(self, H, g, C, upper_d, lower_d):
        """(x, fval, exitflag, iterations) with the warm start and its cold retry."""
        m = upper_d.shape[0]
        sense = self._sense if self.settings.warm_start and self._sense is not None \
            and self._sense.shape[0] == m else None
        cold = np.zeros(m, dtype=np.int32)
        x, fval, exitflag, info = daqp.solve(H, g, C, upper_d, lower_d, cold if sense is None else sense,
                                             iter_limit=self.settings.iteration_limit)
        iterations = int(info.get("iterations", 0))
        if sense is not None and exitflag < 0 and np.any(sense):
            x, fval, exitflag, info = daqp.solve(H, g, C, upper_d, lower_d, cold,
                                                 iter_limit=self.settings.iteration_limit)
            iterations += int(info.get("iterations", 0))
        if exitflag >= 1:
            lam = info["lam"]
            # DAQP's flags: 1 active, 2 at the lower bound (a negative multiplier).
            cold[lam > 0] = 1
            cold[lam < 0] = 3
            self._sense = cold
        else:
            self._sense = None
        return x, fval, exitflag, iterations

    def solve(self, data: QpData) -> QpResult:
        """Solve ``data`` and check the result."""
        H = np.ascontiguousarray(data.H)
        g = np.ascontiguousarray(data.g)
        C = np.ascontiguousarray(data.C)
        lower, upper = stacked_bounds(data)
        # DAQP wants finite numbers; ±1e30 is its "no bound".
        upper_d = np.minimum(upper, 1e30)
        lower_d = np.maximum(lower, -1e30)
        t0 = time.perf_counter()
        try:
            x, _fval, exitflag, iterations = self._daqp(H, g, C, upper_d, lower_d)
        except Exception as err:  # noqa: BLE001 — any solver crash is a failed solve, reported
            elapsed = time.perf_counter() - t0
            return _finish(data, np.full(data.n_var, np.nan), QpStatus.NUMERICAL_ERROR, self.backend, 0, elapsed,
                           f"daqp raised {type(err).__name__}: {err}", self.settings)
        elapsed = time.perf_counter() - t0
        status, detail = DAQP_STATUS.get(int(exitflag), (QpStatus.NUMERICAL_ERROR, f"exitflag {exitflag}"))
        return _finish(data, x, status, self.backend, iterations, elapsed,
                       f"daqp: {detail}", self.settings, (lower, upper), float(_fval))

    def solve_fast(self, fast) -> QpResult:
        """Solve the QP held in a :class:`~tiltrotor_drake.control.fast_qp.FastQp`'s buffers.

        Same checks as :meth:`solve` (numba kernels on the buffers); the predicted states
        P·z + f are left in ``fast.pred``.
        """
        s = self.settings
        t0 = time.perf_counter()
        if s.try_unconstrained:
            ok, objective, n_active, violation = fast.solve_unconstrained(s.feasibility_tol, s.active_tol)
            if ok:
                self._sense = None
                return QpResult(fast.z.copy(), QpStatus.OPTIMAL, self.backend, 0, time.perf_counter() - t0,
                                objective, n_active, violation, UNCONSTRAINED)
        try:
            x, fval, exitflag, iterations = self._daqp(fast.H, fast.g, fast.C, fast.bu, fast.bl)
        except Exception as err:  # noqa: BLE001 — any solver crash is a failed solve, reported
            return _finish(fast.data, np.full(fast.nz, np.nan), QpStatus.NUMERICAL_ERROR, self.backend, 0,
                           time.perf_counter() - t0, f"daqp raised {type(err).__name__}: {err}", s)
        elapsed = time.perf_counter() - t0
        status, detail = DAQP_STATUS.get(int(exitflag), (QpStatus.NUMERICAL_ERROR, f"exitflag {exitflag}"))
        detail = "daqp: " + detail
        if x.shape != (fast.nz,):
            x = np.full(fast.nz, np.nan)
            status = QpStatus.NUMERICAL_ERROR if status is QpStatus.OPTIMAL else status
        violation, n_active, feasible = fast.check(x, s.feasibility_tol, s.active_tol)
        if status is QpStatus.OPTIMAL and not feasible:
            status = QpStatus.CHECK_FAILED
            detail = f"{detail}; primal violation {violation:.3g} above tolerance"
        objective = float(fval) if math.isfinite(violation) else math.nan
        return QpResult(x, status, self.backend, iterations, elapsed, objective, n_active, violation, detail)


#: The detail of a QpResult solved by the unconstrained shortcut.
UNCONSTRAINED = "unconstrained minimizer meets every constraint (DAQP not called)"


#: Clarabel status strings (Drake's ClarabelSolverDetails.status).
_CLARABEL_STATUS: dict[str, QpStatus] = {
    "Solved": QpStatus.OPTIMAL,
    "AlmostSolved": QpStatus.INACCURATE,
    "PrimalInfeasible": QpStatus.INFEASIBLE,
    "AlmostPrimalInfeasible": QpStatus.INFEASIBLE,
    "DualInfeasible": QpStatus.INFEASIBLE,
    "AlmostDualInfeasible": QpStatus.INFEASIBLE,
    "MaxIterations": QpStatus.ITERATION_LIMIT,
    "MaxTime": QpStatus.ITERATION_LIMIT,
    "NumericalError": QpStatus.NUMERICAL_ERROR,
    "InsufficientProgress": QpStatus.NUMERICAL_ERROR,
}

#: OSQP's status_val codes before 1.0 (include/constants.h of OSQP 0.6; Drake bundled it until mid-2025).
_OSQP_STATUS_0_6: dict[int, tuple[QpStatus, str]] = {
    1: (QpStatus.OPTIMAL, "solved"),
    2: (QpStatus.INACCURATE, "solved inaccurate"),
    -2: (QpStatus.ITERATION_LIMIT, "maximum iterations reached"),
    -3: (QpStatus.INFEASIBLE, "primal infeasible"),
    3: (QpStatus.INFEASIBLE, "primal infeasible inaccurate"),
    -4: (QpStatus.INFEASIBLE, "dual infeasible"),
    4: (QpStatus.INFEASIBLE, "dual infeasible inaccurate"),
    -5: (QpStatus.NUMERICAL_ERROR, "interrupted"),
    -6: (QpStatus.ITERATION_LIMIT, "time limit reached"),
    -7: (QpStatus.NUMERICAL_ERROR, "problem non convex"),
    -10: (QpStatus.NUMERICAL_ERROR, "unsolved"),
}
#: OSQP 1.x's codes (enum osqp_status_type of include/public/osqp_api_constants.h): 1…11, so 3 and 4 mean
#: other things than in 0.6 and its iteration limit (7) was no code of 0.6's at all.
_OSQP_STATUS_1: dict[int, tuple[QpStatus, str]] = {
    1: (QpStatus.OPTIMAL, "solved"),
    2: (QpStatus.INACCURATE, "solved inaccurate"),
    3: (QpStatus.INFEASIBLE, "primal infeasible"),
    4: (QpStatus.INFEASIBLE, "primal infeasible inaccurate"),
    5: (QpStatus.INFEASIBLE, "dual infeasible"),
    6: (QpStatus.INFEASIBLE, "dual infeasible inaccurate"),
    7: (QpStatus.ITERATION_LIMIT, "maximum iterations reached"),
    8: (QpStatus.ITERATION_LIMIT, "time limit reached"),
    9: (QpStatus.NUMERICAL_ERROR, "problem non convex"),
    10: (QpStatus.NUMERICAL_ERROR, "interrupted"),
    11: (QpStatus.NUMERICAL_ERROR, "unsolved"),
}


@functools.cache
def osqp_status_table() -> dict[int, tuple[QpStatus, str]]:
    """OSQP's status codes as the OSQP inside this Drake numbers them (``OsqpSolverDetails.status_val``).

    Drake 1.40 and later may bundle OSQP 0.6 or 1.x (which renumbered the statuses); one solve stopped by
    its iteration limit tells them apart (−2 in 0.6, 7 in 1.x), once per process.
    """
    prog = MathematicalProgram()
    z = prog.NewContinuousVariables(2)
    prog.AddQuadraticCost(np.diag([1.0, 2.0]), np.array([1.0, -1.0]), z, is_convex=True)
    prog.AddLinearConstraint(np.eye(2), np.zeros(2), np.ones(2), z)
    solver, options = OsqpSolver(), SolverOptions()
    options.SetOption(solver.solver_id(), "max_iter", 1)
    options.SetOption(solver.solver_id(), "polishing", 0)
    code = int(solver.Solve(prog, None, options).get_solver_details().status_val)
    if code == 7:
        return _OSQP_STATUS_1
    if code == -2:
        return _OSQP_STATUS_0_6
    raise RuntimeError(f"OSQP inside Drake gave status {code} for an iteration limit: neither OSQP 0.6 (-2) nor 1.x (7)")


class DrakeQpSolver:
    """A Drake ``MathematicalProgram`` built once and updated in place, solved by Clarabel or OSQP.

    Parameters
    ----------
    backend : QpBackend
        ``CLARABEL`` or ``OSQP``.
    n_var, n_rows : int
        Size of the QPs this solver accepts (fixed at construction).
    has_bounds : bool
        Whether the QPs carry simple bounds.
    settings : QpSolverSettings
        Tolerances.
    """

    def __init__(
        self,
        backend: QpBackend,
        n_var: int,
        n_rows: int,
        has_bounds: bool,
        settings: QpSolverSettings | None = None,
    ) -> None:
        if backend not in (QpBackend.CLARABEL, QpBackend.OSQP):
            raise ValueError(f"DrakeQpSolver backend must be CLARABEL or OSQP, got {backend}")
        self.backend = backend
        self.settings = settings if settings is not None else QpSolverSettings()
        self.n_var, self.n_rows, self.has_bounds = int(n_var), int(n_rows), bool(has_bounds)
        self._prog = MathematicalProgram()
        self._z = self._prog.NewContinuousVariables(self.n_var, "z")
        self._cost = self._prog.AddQuadraticCost(np.eye(self.n_var), np.zeros(self.n_var), self._z, is_convex=True)
        self._rows = (
            self._prog.AddLinearConstraint(
                np.zeros((self.n_rows, self.n_var)), -np.ones(self.n_rows), np.ones(self.n_rows), self._z
            )
            if self.n_rows
            else None
        )
        self._box = (
            self._prog.AddBoundingBoxConstraint(-np.ones(self.n_var), np.ones(self.n_var), self._z)
            if self.has_bounds
            else None
        )
        self._options = SolverOptions()
        s = self.settings
        if backend is QpBackend.CLARABEL:
            self._solver = ClarabelSolver()
            sid = self._solver.solver_id()
            for name in ("tol_gap_abs", "tol_gap_rel", "tol_feas", "tol_ktratio"):
                self._options.SetOption(sid, name, s.clarabel_tol)
            self._options.SetOption(sid, "max_iter", s.iteration_limit)
        else:
            self._solver = OsqpSolver()
            sid = self._solver.solver_id()
            self._options.SetOption(sid, "eps_abs", s.osqp_tol)
            self._options.SetOption(sid, "eps_rel", s.osqp_tol)
            self._options.SetOption(sid, "max_iter", s.iteration_limit)
            self._options.SetOption(sid, "polishing", 0)
            self._options.SetOption(sid, "verbose", 0)
        if not self._solver.available() or not self._solver.enabled():
            raise RuntimeError(f"Drake solver {sid.name()} is not available in this build")
        self._osqp_status = osqp_status_table() if backend is QpBackend.OSQP else {}

    def solve(self, data: QpData) -> QpResult:
        """Update the program's coefficients from ``data``, solve and check."""
        if data.n_var != self.n_var or data.n_rows != self.n_rows or data.has_bounds != self.has_bounds:
            raise ValueError(
                f"QP of size ({data.n_var} vars, {data.n_rows} rows, bounds={data.has_bounds}) does not fit "
                f"this solver ({self.n_var}, {self.n_rows}, bounds={self.has_bounds})"
            )
        self._cost.evaluator().UpdateCoefficients(data.H, data.g, 0.0, True)
        if self._rows is not None:
            self._rows.evaluator().UpdateCoefficients(data.C, data.c_lower, data.c_upper)
        if self._box is not None:
            self._box.evaluator().set_bounds(data.z_lower, data.z_upper)
        t0 = time.perf_counter()
        result = self._solver.Solve(self._prog, None, self._options)
        elapsed = time.perf_counter() - t0
        details = result.get_solver_details()
        if self.backend is QpBackend.CLARABEL:
            text = str(details.status)
            status = _CLARABEL_STATUS.get(text, QpStatus.NUMERICAL_ERROR)
            iterations = int(details.iterations)
        else:
            code = int(details.status_val)
            status, text = self._osqp_status.get(code, (QpStatus.NUMERICAL_ERROR, f"unknown status {code}"))
            iterations = int(details.iter)
        if status is QpStatus.OPTIMAL and not result.is_success():
            status = QpStatus.CHECK_FAILED
            text = f"{text}; Drake: {result.get_solution_result()}"
        z = result.GetSolution(self._z) if result.is_success() or status is QpStatus.INACCURATE else None
        if z is None:
            z = np.full(self.n_var, np.nan)
        return _finish(data, z, status, self.backend, iterations, elapsed,
                       f"{self._solver.solver_id().name().lower()}: {text}", self.settings)


def make_qp_solver(
    backend: QpBackend | str,
    n_var: int,
    n_rows: int,
    has_bounds: bool,
    settings: QpSolverSettings | None = None,
) -> QpSolver:
    """The solver for ``backend`` and QPs of the given size (strings parsed here, once)."""
    backend = QpBackend.parse(backend)
    settings = settings if settings is not None else QpSolverSettings()
    if backend is QpBackend.DAQP:
        return DaqpQpSolver(settings)
    return DrakeQpSolver(backend, n_var, n_rows, has_bounds, settings)
