"""The terminal-cost LMI (3.47): committed designs, independent checks of L and K, backends, cache, CLI."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from tiltrotor_drake.control import terminal_cost as tc
from tiltrotor_drake.control.linearization import DiscreteErrorModel, ModelKind, Weights, default_weights
from tiltrotor_drake.control.terminal_cost import (
    InitialState,
    SdpBackend,
    TerminalCostError,
    TerminalCostProblem,
    TerminalCostSettings,
    TerminalObjective,
    design_key,
    formulate_terminal_cost_program,
    solve_program,
    solve_terminal_cost,
    verify_terminal_cost,
)
from tiltrotor_drake.control.terminal_cost.cache import load_design
from tiltrotor_drake.control.terminal_cost.cvxopt_backend import _import_cvxopt
from tiltrotor_drake.errors import UsageError
from tiltrotor_drake.model.params import TiltrotorParams


@pytest.fixture(autouse=True)
def _isolated_cache(tmp_path, monkeypatch):
    # Never read or write the developer's cache; the committed package designs are still found.
    monkeypatch.setenv(tc.CACHE_ENV, str(tmp_path / "cache"))


def _vertex_lmi_matrix(A, B, Cz, Dz, M, Y):
    """(3.47) written out from the dissertation, independently of the module's formulation."""
    n, nz = M.shape[0], Cz.shape[0]
    G = Cz @ M + Dz @ Y
    H = A @ M + B @ Y
    return np.block([[-M, G.T, H.T], [G, -np.eye(nz), np.zeros((nz, n))], [H, np.zeros((n, nz)), -M]])


@pytest.mark.parametrize("kind", list(ModelKind))
def test_committed_design_loads_and_satisfies_the_lmi(kind):
    settings = TerminalCostSettings(kind=kind)
    result = solve_terminal_cost(settings=settings, write_cache=False)
    assert result.from_cache is not None and result.from_cache.parent == tc.PACKAGE_DATA_DIR
    n = kind.num_states
    L, K = result.L, result.K
    assert L.shape == (n, n) and K.shape == (4, n)
    np.testing.assert_allclose(L, L.T, atol=1e-9 * np.abs(L).max())
    assert np.linalg.eigvalsh(L).min() > 0
    # Independent vertex models: the 8 corners of (4.48), linearized afresh.
    model = DiscreteErrorModel.build(TiltrotorParams())
    weights = default_weights()
    Q, R = weights.state_weight(kind), weights.input_weight()
    w, V = np.linalg.eigh(Q)
    Cz = np.vstack([(V * np.sqrt(np.clip(w, 0, None))).T, np.zeros((4, n))])
    Dz = np.vstack([np.zeros((n, 4)), np.diag(np.sqrt(np.diag(R)))])
    np.testing.assert_allclose(Cz.T @ Cz, Q, atol=1e-12)
    np.testing.assert_allclose(Dz.T @ Dz, R, atol=1e-15)
    np.testing.assert_array_equal(Cz.T @ Dz, 0.0)
    M, Y = np.linalg.inv(L), K @ np.linalg.inv(L)
    lines = []
    for sx in (-0.5, 0.5):
        for sy in (-0.5, 0.5):
            for sz in (-0.5, 0.5):
                A, B = model.model([sx, sy, sz], kind)
                Acl = A + B @ K
                rho = np.max(np.abs(np.linalg.eigvals(Acl)))
                decrease = Acl.T @ L @ Acl - L + Q + K.T @ R @ K  # (3.45)
                d_max = np.linalg.eigvalsh(0.5 * (decrease + decrease.T)).max()
                lmi_max = np.linalg.eigvalsh(_vertex_lmi_matrix(A, B, Cz, Dz, M, Y)).max()
                lines.append(f"a=({sx:+.1f},{sy:+.1f},{sz:+.1f}) rho={rho:.6f} max eig decrease={d_max:.3e} LMI={lmi_max:.3e}")
                assert rho < 1.0, lines[-1]
                assert d_max < 0.0, lines[-1]
                assert lmi_max < 0.0, lines[-1]
    # L bounds the infinite-horizon cost of u = K x from any vertex: compare with a rollout at the worst vertex.
    A, B = model.model([0.5, 0.5, 0.5], kind)
    x = result_x0 = np.ones(n) * 0.01
    cost = 0.0
    for _ in range(20000):
        u = K @ x
        cost += x @ Q @ x + u @ R @ u
        x = (A + B @ K) @ x
    assert cost <= result_x0 @ L @ result_x0 * (1 + 1e-9)


def test_terminal_cost_is_at_least_the_riccati_cost_to_go():
    # A common Lyapunov bound for 8 models cannot beat the optimal LQR cost of one of them.
    import scipy.linalg

    result = solve_terminal_cost(write_cache=False)
    model = DiscreteErrorModel.build(TiltrotorParams())
    A, B = model.model([0.5, -0.5, 0.5], ModelKind.NONINCREMENTAL)
    w = default_weights()
    P = scipy.linalg.solve_discrete_are(A, B, w.state_weight(), w.input_weight())
    assert np.linalg.eigvalsh(result.L - P).min() > -1e-6 * np.abs(P).max()


def _small_problem(seed=1, n=5, p=2, vertices=3):
    rng = np.random.default_rng(seed)
    A0 = np.eye(n) + 0.05 * rng.standard_normal((n, n))
    B = 0.1 * rng.standard_normal((n, p))
    As = tuple(A0 + 0.02 * rng.standard_normal((n, n)) for _ in range(vertices))
    return TerminalCostProblem(As, B, np.diag(rng.uniform(0.5, 2, n)), 0.3 * np.eye(p), np.ones(n), 1e-6)


@pytest.mark.parametrize("objective", list(TerminalObjective))
def test_structured_backend_agrees_with_independent_solvers(objective):
    problem = dataclasses.replace(_small_problem(), objective=objective)
    prog = formulate_terminal_cost_program(problem)
    fast = solve_program(prog, SdpBackend.CVXOPT)
    dense = solve_program(prog, SdpBackend.CVXOPT_DENSE)
    clarabel = solve_program(prog, SdpBackend.DRAKE_CLARABEL)
    assert fast.kappa == pytest.approx(dense.kappa, rel=1e-5)
    assert fast.kappa == pytest.approx(clarabel.kappa, rel=1e-4)
    bound = problem.x0 @ fast.L @ problem.x0 if objective is TerminalObjective.INITIAL_STATE else np.sum(
        problem.x0**2 * np.diag(fast.L)
    )
    assert fast.kappa >= bound * (1 - 1e-6)
    np.testing.assert_allclose(fast.L, dense.L, rtol=1e-3, atol=1e-3 * np.abs(dense.L).max())
    # Without balancing the program is the literal (3.47); the optimum is the same up to the margin.
    literal = solve_program(formulate_terminal_cost_program(problem, balance=False), SdpBackend.CVXOPT)
    assert literal.kappa == pytest.approx(fast.kappa, rel=5e-3)  # ε acts on M̂ vs M: 0.1 % here


def test_program_is_a_drake_mathematical_program_with_one_lmi_per_vertex():
    problem = _small_problem(vertices=4)
    prog = formulate_terminal_cost_program(problem).prog
    lmis = prog.linear_matrix_inequality_constraints()
    assert len(lmis) == 4 + 1  # vertices + objective (κ ≥ x₀ᵀ M⁻¹ x₀)
    n, p = 5, 2
    assert prog.num_vars() == n * (n + 1) // 2 + p * n + 1
    assert len(prog.linear_costs()) == 1


def test_infeasible_lmi_fails_loudly():
    # An unstable mode that the input cannot reach: no K, no Lyapunov matrix.
    A = np.diag([1.1, 0.5])
    B = np.array([[0.0], [1.0]])
    problem = TerminalCostProblem((A, A), B, np.eye(2), np.eye(1), np.ones(2), 1e-6)
    with pytest.raises(TerminalCostError, match="not solved"):
        solve_program(formulate_terminal_cost_program(problem), SdpBackend.CVXOPT)


def test_verification_rejects_bad_designs():
    result = solve_terminal_cost(write_cache=False)
    problem = tc.build_problem()
    verify_terminal_cost(result.L, result.K, problem)
    with pytest.raises(TerminalCostError, match="decrease"):
        verify_terminal_cost(0.5 * result.L, result.K, problem)
    with pytest.raises(TerminalCostError, match="Schur stable"):
        verify_terminal_cost(result.L, 0.0 * result.K, problem)
    with pytest.raises(TerminalCostError, match="positive definite"):
        verify_terminal_cost(-result.L, result.K, problem)


def test_cache_key_depends_on_everything_that_defines_a_design():
    p, w, s = TiltrotorParams(), default_weights(), TerminalCostSettings()
    base = design_key(p, w, s)
    assert design_key(p, w, TerminalCostSettings(backend=SdpBackend.CVXOPT_DENSE)) == base
    variants = [
        design_key(p.scaled(1.1), w, s),
        design_key(p, Weights(np.diag(w.sigma_rho) * 2, np.diag(w.sigma_lambda)), s),
        design_key(p, w, TerminalCostSettings(acceleration_box=((-0.4, 0.5), (-0.5, 0.5), (-0.5, 0.5)))),
        design_key(p, w, TerminalCostSettings(kind=ModelKind.INCREMENTAL)),
        design_key(p, w, TerminalCostSettings(sample_time=0.01)),
        design_key(p, w, TerminalCostSettings(x0=InitialState.ONES)),
        design_key(p, w, TerminalCostSettings(margin=1e-4)),
        design_key(p, w, TerminalCostSettings(objective=TerminalObjective.WEIGHTED_TRACE)),
    ]
    assert len(set(variants + [base])) == len(variants) + 1


@pytest.mark.slow
def test_resolve_reproduces_the_committed_design_and_caches_it(tmp_path):
    settings = TerminalCostSettings()
    committed = solve_terminal_cost(settings=settings, write_cache=False)
    fresh = solve_terminal_cost(settings=settings, use_cache=False)
    assert fresh.from_cache is None and fresh.verification.ok
    assert fresh.kappa == pytest.approx(committed.kappa, rel=1e-3)
    # The optimum fixes x₀ᵀ L x₀ (the objective), not every entry of L: compare what is unique.
    x0 = tc.build_problem(settings=settings).x0
    assert x0 @ fresh.L @ x0 == pytest.approx(x0 @ committed.L @ x0, rel=1e-3)
    assert x0 @ fresh.L @ x0 <= fresh.kappa * (1 + 1e-6)
    cached = list((tmp_path / "cache" / "terminal_cost").glob("*.npz"))
    assert len(cached) == 1
    hit = load_design(cached[0], tc.build_problem(settings=settings), fresh.key)
    assert hit is not None and np.array_equal(hit.L, fresh.L)


@pytest.mark.slow
def test_weighted_trace_design_of_the_tiltrotor():
    settings = TerminalCostSettings(objective=TerminalObjective.WEIGHTED_TRACE)
    a = solve_terminal_cost(settings=settings, use_cache=False, write_cache=False)
    assert a.status == "optimal" and a.verification.ok
    x0 = tc.build_problem(settings=settings).x0
    assert a.kappa >= np.sum(x0**2 * np.diag(a.L)) * (1 - 1e-6)
    # (that the trace objective fixes all of L is checked against cvxopt-dense and Clarabel on a small problem)


def test_settings_and_problem_validation():
    with pytest.raises(ValueError, match="lower bound 0.5 > upper bound -0.5 on zdd"):
        TerminalCostSettings(acceleration_box=((-0.5, 0.5), (-0.5, 0.5), (0.5, -0.5)))
    with pytest.raises(ValueError, match="margin must be positive"):
        TerminalCostSettings(margin=0.0)
    with pytest.raises(ValueError, match="x0 must be an InitialState or 24"):
        TerminalCostSettings(x0=(1.0, 2.0))
    with pytest.raises(ValueError, match="objective must be a TerminalObjective"):
        TerminalCostSettings(objective="trace")
    with pytest.raises(ValueError, match="kind must be a ModelKind"):
        TerminalCostSettings(kind="incremental")
    with pytest.raises(ValueError, match="Q must be 2×2"):
        TerminalCostProblem((np.eye(2),), np.ones((2, 1)), np.eye(3), np.eye(1), np.ones(2), 1e-6)
    with pytest.raises(ValueError, match="R must be positive definite"):
        TerminalCostProblem((np.eye(2),), np.ones((2, 1)), np.eye(2), np.zeros((1, 1)), np.ones(2), 1e-6)


def test_missing_cvxopt_gives_a_clear_error(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "cvxopt", None)
    with pytest.raises(ImportError, match=r"tiltrotor_drake\[sdp\]"):
        _import_cvxopt()


def test_cli_prints_the_design(capsys):
    assert tc.cli_main(["--model", "incremental"]) == 0
    out = capsys.readouterr().out
    assert "28 states" in out and "spectral radius" in out and "worst decrease margin" in out
    assert "when it was designed (loaded now, not solved)" in out  # the shipped design: no solve in this call
    assert tc.cli_main(["--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["model"] == "nonincremental" and len(data["spectral_radii"]) == 8
    assert max(data["spectral_radii"]) < 1 and data["decrease_margin"] > 0


def test_cli_takes_the_acceleration_box(capsys):
    assert tc.cli_main(["--box", "0.5", "0.5", "0.5", "--json"]) == 0  # the dissertation's box: the shipped design
    data = json.loads(capsys.readouterr().out)
    assert data["acceleration_box"] == [[-0.5, 0.5]] * 3 and data["from_cache"].startswith(str(tc.PACKAGE_DATA_DIR))
    assert tc.cli_main(["--model", "incremental", "--box", "0.5", "0.5", "0.5"]) == 0
    assert "accelerations ±0.5, ±0.5, ±0.5 m/s²" in capsys.readouterr().out
    with pytest.raises(UsageError, match="--box: acceleration box must be finite"):
        tc.cli_main(["--box", "0.5", "nan", "0.5"])
