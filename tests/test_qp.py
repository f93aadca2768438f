"""QP backends: optimality by the KKT conditions (independent of the solvers), checked statuses, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from tiltrotor_drake.control.qp import (
    DaqpQpSolver,
    DrakeQpSolver,
    QpBackend,
    QpData,
    QpSolverSettings,
    QpStatus,
    check_solution,
    make_qp_solver,
)


def _random_qp(rng: np.random.Generator, nz: int = 6, nc: int = 30, bounds: bool = True) -> QpData:
    """A strictly convex QP whose unconstrained minimum violates some constraints (so some are active)."""
    G = rng.standard_normal((nz, nz))
    H = G @ G.T + 0.5 * np.eye(nz)
    g = 5.0 * rng.standard_normal(nz)
    C = rng.standard_normal((nc, nz))
    lo = -rng.uniform(0.5, 2.0, nc)
    up = rng.uniform(0.5, 2.0, nc)
    lo[::7] = -np.inf  # one-sided rows
    if bounds:
        return QpData(H, g, C, lo, up, -0.4 * np.ones(nz), 0.4 * np.ones(nz))
    return QpData(H, g, C, lo, up)


def _kkt_residual(data: QpData, z: np.ndarray, tol: float = 1e-7) -> float:
    """Stationarity residual of H z + g + Aₐᵀ λ = 0 with the sign of λ fixed by the active side.

    Active constraints are read from z; λ is found by least squares; a multiplier of the
    wrong sign is counted as residual. Independent of any solver's own multipliers.
    """
    rows, lo, up = [data.C], [data.c_lower], [data.c_upper]
    if data.z_lower is not None:
        rows.insert(0, np.eye(data.n_var))
        lo.insert(0, data.z_lower)
        up.insert(0, data.z_upper)
    A, lo, up = np.vstack(rows), np.concatenate(lo), np.concatenate(up)
    r = A @ z
    at_up = np.isfinite(up) & (np.abs(r - up) <= tol * (1 + np.abs(up)))
    at_lo = np.isfinite(lo) & (np.abs(r - lo) <= tol * (1 + np.abs(lo)))
    grad = data.H @ z + data.g
    active = np.flatnonzero(at_up | at_lo)
    if active.size == 0:
        return float(np.abs(grad).max())
    Aa = A[active]
    lam = np.linalg.lstsq(Aa.T, -grad, rcond=None)[0]
    sign = np.where(at_up[active], 1.0, -1.0)  # upper: λ ≥ 0, lower: λ ≤ 0
    wrong_sign = np.maximum(-sign * lam, 0.0).max()
    return float(max(np.abs(grad + Aa.T @ lam).max(), wrong_sign))


@pytest.mark.parametrize("backend", list(QpBackend))
@pytest.mark.parametrize("bounds", [True, False])
def test_backends_reach_the_kkt_point(rng, backend, bounds):
    data = _random_qp(rng, bounds=bounds)
    data.validate()
    solver = make_qp_solver(backend, data.n_var, data.n_rows, data.has_bounds)
    result = solver.solve(data)
    assert result.success, result.detail
    assert result.backend is backend
    assert result.n_active > 0
    assert result.max_violation <= 1e-6
    assert _kkt_residual(data, result.z) < 1e-5
    assert result.objective == pytest.approx(data.objective(result.z))


def test_backends_agree(rng):
    for _ in range(5):
        data = _random_qp(rng)
        zs = [make_qp_solver(b, data.n_var, data.n_rows, True).solve(data).z for b in QpBackend]
        for z in zs[1:]:
            np.testing.assert_allclose(z, zs[0], atol=1e-6)


def test_drake_program_is_updated_in_place(rng):
    """One DrakeQpSolver solves a sequence of QPs of the same size; each answer is that QP's own."""
    first = _random_qp(rng)
    solver = DrakeQpSolver(QpBackend.CLARABEL, first.n_var, first.n_rows, True)
    program_id = id(solver._prog)
    for _ in range(3):
        data = _random_qp(rng)
        z = solver.solve(data).z
        np.testing.assert_allclose(z, DaqpQpSolver().solve(data).z, atol=1e-6)
    assert id(solver._prog) == program_id


@pytest.mark.parametrize("backend", list(QpBackend))
def test_infeasible_qp_is_reported(backend):
    # z₁ ≥ 1 and z₁ ≤ −1.
    data = QpData(np.eye(2), np.zeros(2), np.array([[1.0, 0.0], [1.0, 0.0]]), np.array([1.0, -np.inf]),
                  np.array([np.inf, -1.0]))
    result = make_qp_solver(backend, 2, 2, False).solve(data)
    assert not result.success
    assert result.status in (QpStatus.INFEASIBLE, QpStatus.CHECK_FAILED, QpStatus.NUMERICAL_ERROR,
                             QpStatus.INACCURATE, QpStatus.ITERATION_LIMIT)


@pytest.mark.parametrize("backend", [QpBackend.CLARABEL, QpBackend.OSQP])
def test_iteration_limit_is_not_success(rng, backend):
    """A solver stopped early (Drake may still call it a success) is never accepted."""
    data = _random_qp(rng, nz=8, nc=60)
    solver = make_qp_solver(backend, data.n_var, data.n_rows, True, QpSolverSettings(iteration_limit=2))
    result = solver.solve(data)
    assert not result.success
    assert result.status is QpStatus.ITERATION_LIMIT, result.detail  # and said as such, not "unknown"
    if backend is QpBackend.OSQP:
        assert result.detail == "osqp: maximum iterations reached"


def test_osqp_statuses_are_read_in_the_numbering_of_the_osqp_inside_drake():
    """OSQP 1.x renumbered its statuses (its 3 is 0.6's −3, its 7 no code of 0.6): an infeasible QP is
    'primal infeasible' (not 0.6's 3, 'primal infeasible inaccurate') and the table is the one whose
    iteration-limit code Drake's OSQP returns."""
    from tiltrotor_drake.control.qp import _OSQP_STATUS_0_6, _OSQP_STATUS_1, osqp_status_table

    table = osqp_status_table()
    assert table in (_OSQP_STATUS_0_6, _OSQP_STATUS_1)
    for codes in (_OSQP_STATUS_0_6, _OSQP_STATUS_1):  # each numbering names every status once
        assert len({text for _, text in codes.values()}) == len(codes)
    data = QpData(np.eye(2), np.zeros(2), np.array([[1.0, 0.0], [1.0, 0.0]]), np.array([-1.0, 2.0]),
                  np.array([1.0, 3.0]))  # z₀ ≤ 1 and z₀ ≥ 2
    result = make_qp_solver(QpBackend.OSQP, 2, 2, False).solve(data)
    assert result.status is QpStatus.INFEASIBLE and result.detail == "osqp: primal infeasible", result.detail


def test_check_solution_flags_violations_and_counts_active():
    data = QpData(np.eye(2), np.zeros(2), np.array([[1.0, 1.0]]), np.array([-1.0]), np.array([1.0]),
                  np.array([-2.0, -2.0]), np.array([2.0, 2.0]))
    settings = QpSolverSettings()
    violation, active, feasible = check_solution(data, np.array([0.5, 0.5]), settings)
    assert feasible and violation == 0.0 and active == 1  # the row at its upper bound
    violation, active, feasible = check_solution(data, np.array([2.0, 0.1]), settings)
    assert not feasible and violation == pytest.approx(1.1)
    assert check_solution(data, np.array([np.nan, 0.0]), settings)[2] is False


def test_backend_parse_and_bad_input():
    assert QpBackend.parse("DAQP") is QpBackend.DAQP
    assert QpBackend.parse(" clarabel ") is QpBackend.CLARABEL
    with pytest.raises(ValueError, match="backend must be one of"):
        QpBackend.parse("gurobi")
    with pytest.raises(ValueError, match="iteration_limit"):
        QpSolverSettings(iteration_limit=0)
    with pytest.raises(ValueError, match="feasibility_tol"):
        QpSolverSettings(feasibility_tol=-1.0)
    solver = DrakeQpSolver(QpBackend.OSQP, 2, 1, False)
    with pytest.raises(ValueError, match="does not fit"):
        solver.solve(QpData(np.eye(3), np.zeros(3), np.zeros((1, 3)), np.zeros(1), np.ones(1)))
    with pytest.raises(ValueError, match="QpData.H"):
        QpData(np.eye(3), np.zeros(2), np.zeros((1, 2)), np.zeros(1), np.ones(1)).validate()
