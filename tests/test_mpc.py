"""I-SSMPC and NI-SSMPC: closed forms, LQR equivalence, terminal cost, backends, fallbacks, closed loop.

Reference values come from theory or from independent computations written here (explicit
matrix powers for (4.7–4.9), the LQR of ``control.lqr``, a direct simulation of the model);
nothing is compared against numbers copied from this code's own output.
"""

from __future__ import annotations

import logging

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from tests.mpc_oracle import oracle_qp
from tiltrotor_drake.control.linearization import DiscreteErrorModel, ModelKind, Weights, augment_incremental
from tiltrotor_drake.control.lqr import discrete_lqr
from tiltrotor_drake.control.mpc import (
    INPUT_LOWER,
    INPUT_UPPER,
    LOG_FIELDS,
    MPC_KINDS,
    STATE_LOWER,
    STATE_UPPER,
    ControllerKind,
    FallbackLevel,
    IncrementalMpc,
    IncrementalMpcSettings,
    IntegralLimit,
    MpcDesign,
    MpcSettings,
    NonIncrementalMpc,
    NonIncrementalMpcSettings,
    Plan,
    PredictionModel,
    build_design,
    make_mpc,
)
from tiltrotor_drake.control.qp import QpBackend, QpResult, QpSolverSettings, QpStatus, make_qp_solver
from tiltrotor_drake.experiments.diagram_config import closed_loop_config
from tiltrotor_drake.experiments.scenarios import chapter5_scenario, table_4_steps
from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.model.trajectories import Circle, Hover
from tiltrotor_drake.systems.closed_loop import MakeClosedLoopDiagram
from tiltrotor_drake.systems.disturbances import TABLE_4
from tiltrotor_drake.systems.mpc_controller import MpcController, extrapolate_reference
from tiltrotor_drake.systems.plant import TiltrotorPlant
from tiltrotor_drake.systems.reference import reference_vector, split_reference

TS = 0.012
INC, NONINC = ControllerKind.I_SSMPC, ControllerKind.NI_SSMPC


# ----------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def model() -> DiscreteErrorModel:
    return DiscreteErrorModel.build(TiltrotorParams())


@pytest.fixture(scope="module")
def weights() -> Weights:
    return Weights.dissertation()


@pytest.fixture(scope="module")
def designs() -> dict[ControllerKind, MpcDesign]:
    """The dissertation's designs (LMI terminal weight, from the shipped cache)."""
    return {kind: build_design(kind) for kind in MPC_KINDS}


def _settings(kind: ControllerKind, **changes) -> MpcSettings:
    """The dissertation's settings on the DAQP path (the default backend is Clarabel), with ``changes``."""
    base = IncrementalMpcSettings() if kind is INC else NonIncrementalMpcSettings()
    return base.replace(**{"backend": QpBackend.DAQP, **changes})


def _mpc(design: MpcDesign, **changes):
    return make_mpc(design, _settings(design.kind, **changes))


def _hover_reference():
    eq = hover_equilibrium()
    x_r = eq.state((0.0, 0.0, 2.0))
    return x_r, eq.u, np.zeros(3)


def _solve(mpc, x_error, u_prev, u_ref, x_ref, acc, plan=None):
    if isinstance(mpc, IncrementalMpc):
        return mpc.solve(x_error, u_prev, u_ref, x_ref, acc, plan)
    return mpc.solve(x_error, u_ref, x_ref, acc, plan)


# ----------------------------------------------------------------------------- settings
def test_settings_defaults_follow_the_dissertation():
    inc, ni = IncrementalMpcSettings(), NonIncrementalMpcSettings()
    assert (inc.prediction_horizon, inc.control_horizon) == (5, 1)
    assert (ni.prediction_horizon, ni.control_horizon) == (5, 2)
    assert inc.sample_time == pytest.approx(0.012)
    assert inc.input_lower == (0.0, 0.0, -2.0, -2.0) and inc.input_upper == (17.0, 17.0, 2.0, 2.0)
    # Table 3: the arena x, y ∈ [−4, 4] m, z ∈ [0, 5.5] m; ±30° on the angles and the heading error,
    # ±3 m/s and ±3 rad/s on the rates, ±0.5 on the integral states.
    assert (inc.arena.x, inc.arena.y, inc.arena.z) == ((-4.0, 4.0), (-4.0, 4.0), (0.0, 5.5))
    half = np.array(inc.state_box.half_widths())
    np.testing.assert_allclose(half[:7], np.radians(30.0), atol=1e-4)
    np.testing.assert_allclose(half[7:17], 3.0)
    np.testing.assert_allclose(half[17:], 0.5)
    np.testing.assert_allclose(np.array(STATE_UPPER[3:]), half)
    np.testing.assert_allclose(np.array(STATE_LOWER[3:]), -half)
    assert inc.backend is QpBackend.CLARABEL and inc.max_plan_shifts == 4
    assert inc.constraint_horizon == 0 and inc.integral_limit is IntegralLimit.ANTI_WINDUP


@pytest.mark.parametrize(
    "changes, match",
    [
        ({"control_horizon": 6}, "control_horizon|M"),
        ({"prediction_horizon": 0}, "N"),
        ({"sample_time": -0.01}, "sample_time"),
        ({"input_lower": (0, 0, 3, -2)}, "input_lower"),
        ({"arena": ((-4, 4),) * 3}, "arena"),
        ({"state_box": {"angle": 0.5}}, "state_box"),
        ({"constraints": ("vz",)}, "constraints"),
        ({"backend": "gurobi"}, "backend"),
        ({"prediction": "sometimes"}, "prediction"),
        ({"integral_limit": "never"}, "integral_limit"),
        ({"soft_penalty": 0.0}, "soft_penalty"),
        ({"max_plan_shifts": -1}, "max_plan_shifts"),
        ({"constraint_horizon": -2}, "constraint_horizon"),
        ({"state_constraints": "yes"}, "state_constraints"),
    ],
)
def test_bad_settings_raise_naming_the_field(changes, match):
    with pytest.raises(ValueError, match=match):
        NonIncrementalMpcSettings(**changes)


def test_strings_are_parsed_at_the_boundary():
    s = NonIncrementalMpcSettings(backend="Clarabel", prediction="time_varying", integral_limit="qp_rows")
    assert s.backend is QpBackend.CLARABEL
    assert s.prediction is PredictionModel.TIME_VARYING
    assert s.integral_limit is IntegralLimit.QP_ROWS


def test_design_validation(designs):
    d = designs[NONINC]
    with pytest.raises(ValueError, match="terminal_weight"):
        d.replace(terminal_weight=-np.eye(24))
    with pytest.raises(ValueError, match="A_basis"):
        d.replace(A_basis=np.zeros((4, 28, 28)))
    with pytest.raises(ValueError, match="kind"):
        IncrementalMpc(d)


# ----------------------------------------------------------------------------- closed forms
def _dissertation_P_Q(A: np.ndarray, B: np.ndarray, N: int, M: int) -> tuple[np.ndarray, np.ndarray]:
    """P and Q of (4.7–4.9)/(4.28–4.30), written out block by block with matrix powers."""
    n, m = B.shape
    power = np.linalg.matrix_power
    P = np.zeros((N * n, M * m))
    for i in range(1, N + 1):
        for j in range(1, M + 1):
            if j < M:
                block = power(A, i - j) @ B if i >= j else np.zeros((n, m))
            else:  # last column: A^(i−M)·B + ε, ε = Σ_{l=1}^{i−M} A^(i−M−l)·B
                block = power(A, i - M) @ B if i >= M else np.zeros((n, m))
                for ll in range(1, i - M + 1):
                    block = block + power(A, i - M - ll) @ B
            P[(i - 1) * n:i * n, (j - 1) * m:j * m] = block
    Q = np.vstack([power(A, i) for i in range(1, N + 1)])
    return P, Q


def _block_diag(blocks):
    n = sum(b.shape[0] for b in blocks)
    out = np.zeros((n, n))
    k = 0
    for b in blocks:
        out[k:k + b.shape[0], k:k + b.shape[0]] = b
        k += b.shape[0]
    return out


@pytest.mark.parametrize("kind", list(MPC_KINDS))
def test_first_move_equals_closed_form(kind, designs, model, weights, rng):
    """Constraints inactive: the QP's moves equal (4.14) (I-SSMPC) / (4.34) (NI-SSMPC) to 1e-8."""
    design = designs[kind]
    mpc = _mpc(design)
    N, M = mpc.N, mpc.M
    acc = np.array([0.2, -0.1, 0.3])
    mk = ModelKind.INCREMENTAL if kind is INC else ModelKind.NONINCREMENTAL
    A, B = model.model(acc, mk)  # straight from the linearization, not from the design's basis
    P, Q = _dissertation_P_Q(A, B, N, M)
    n = A.shape[0]
    Wy = _block_diag([weights.state_weight(mk)] * (N - 1) + [design.terminal_weight])
    Wu = _block_diag([weights.input_weight()] * M)
    x_r, u_r, _ = _hover_reference()
    x_error = 1e-3 * rng.standard_normal(24)
    u_prev = 1e-3 * rng.standard_normal(4)
    x0 = np.concatenate([x_error, u_prev]) if kind is INC else x_error
    # Non-zero targets x̂_r (4.13) and û_r (4.33), small enough to keep every constraint inactive.
    x_target = 1e-4 * rng.standard_normal((N, n))
    v_target = 1e-4 * rng.standard_normal((M, 4))
    G = P.T @ Wy @ P + Wu
    if kind is INC:
        closed = np.linalg.solve(G, P.T @ Wy @ (x_target.reshape(-1) - Q @ x0))  # (4.14), û_r = 0
        data, *_ = oracle_qp(mpc, x_error, u_r, x_r, acc, u_prev, x_target=x_target)
    else:
        closed = np.linalg.solve(G, P.T @ Wy @ (x_target.reshape(-1) - Q @ x0) + Wu @ v_target.reshape(-1))  # (4.34)
        data, *_ = oracle_qp(mpc, x_error, u_r, x_r, acc, x_target=x_target, v_target=v_target)
    result = make_qp_solver(QpBackend.DAQP, data.n_var, data.n_rows, data.has_bounds).solve(data)
    assert result.success and result.n_active == 0
    np.testing.assert_allclose(result.z, closed, rtol=1e-8, atol=1e-8 * np.abs(closed).max())
    # The controller's own sample (zero targets) applies the first move of the closed form.
    closed0 = np.linalg.solve(G, -P.T @ Wy @ Q @ x0)
    step = _solve(mpc, x_error, u_prev, u_r, x_r, acc)
    assert step.level is FallbackLevel.HARD_QP and step.hard.n_active == 0
    expected_u_error = (u_prev + closed0[:4]) if kind is INC else closed0[:4]  # (4.15) / (4.35)
    np.testing.assert_allclose(step.u_error, expected_u_error, rtol=1e-8, atol=1e-8 * np.abs(closed0).max())
    np.testing.assert_allclose(step.u, u_r + step.u_error, atol=1e-12)  # (4.16)


@pytest.mark.parametrize("N", [1, 2, 3, 5, 8])
def test_riccati_terminal_weight_and_M_equal_N_give_the_lqr_gain(N, model, weights):
    """With L = the Riccati solution and M = N, the unconstrained NI-SSMPC *is* the LQR (to 1e-6)."""
    A, B = model.model(np.zeros(3))
    Q, R = weights.state_weight(), weights.input_weight()
    K, S = discrete_lqr(A, B, Q, R)
    design = MpcDesign.from_matrices(NONINC, A, B, Q, R, S, K)
    mpc = NonIncrementalMpc(design, NonIncrementalMpcSettings(prediction_horizon=N, control_horizon=N, backend="daqp",
                                                              state_constraints=False, input_constraints=False))
    np.testing.assert_allclose(mpc.unconstrained_gain(), -K, rtol=1e-6, atol=1e-6 * np.abs(K).max())
    x_r, u_r, acc = _hover_reference()
    x_error = 0.05 * np.random.default_rng(N).standard_normal(24)
    step = mpc.solve(x_error, u_r, x_r, acc)
    np.testing.assert_allclose(step.u_error, -K @ x_error, rtol=1e-6, atol=1e-6 * np.abs(K @ x_error).max())


def _spectral_radius(mpc, model) -> float:
    K = mpc.unconstrained_gain()
    A, B = model.model(np.zeros(3))
    if isinstance(mpc, IncrementalMpc):
        A, B = augment_incremental(A, B)
    return float(np.max(np.abs(np.linalg.eigvals(A + B @ K))))


@pytest.mark.parametrize("kind", list(MPC_KINDS))
def test_terminal_cost_is_what_makes_the_short_horizon_stable(kind, designs, model):
    """Hover model, unconstrained, N = 5 (M = 1 / 2): stable with the LMI's L, unstable with L = Σ_ρ."""
    with_lmi = _spectral_radius(_mpc(designs[kind]), model)
    stage_only = designs[kind].replace(terminal_weight=designs[kind].state_weight)
    without = _spectral_radius(_mpc(stage_only), model)
    assert with_lmi < 1.0 < without


def test_time_varying_prediction_uses_the_future_accelerations(designs, model):
    """TV prediction with a constant acceleration sequence equals the frozen one; a varying one differs."""
    design = designs[NONINC]
    frozen = _mpc(design)
    tv = make_mpc(design, _settings(NONINC, prediction=PredictionModel.TIME_VARYING))
    x_r, u_r, _ = _hover_reference()
    x_error = 0.01 * np.ones(24)
    a = np.array([0.3, -0.2, 0.1])
    z_frozen = frozen.qp_data(x_error, u_r, x_r, a)[0].g
    np.testing.assert_allclose(tv.qp_data(x_error, u_r, x_r, np.tile(a, (5, 1)))[0].g, z_frozen, rtol=1e-12)
    seq = np.outer(np.linspace(0.0, 1.0, 5), [0.5, -0.5, 0.5])
    _, P, f, _ = tv.qp_data(x_error, u_r, x_r, seq)
    # Independent: simulate the linearized model with A_z(a_j) taken from the linearization.
    x = x_error.copy()
    for j in range(5):
        x = model.model(seq[j])[0] @ x
        np.testing.assert_allclose(f[j * 24:(j + 1) * 24], x, rtol=1e-10, atol=1e-12)


# ----------------------------------------------------------------------------- recorded closed loop
def _plain_closed_loop(mpc, x0, trajectory, steps, params):
    """Run the plain class against TiltrotorPlant (advanced sample by sample): records per step."""
    eq = hover_equilibrium(params)
    plant = TiltrotorPlant(params)
    sim = Simulator(plant)
    ctx = sim.get_mutable_context()
    plant.SetState(ctx, x0)
    xi, u_prev, plan = np.zeros(4), np.zeros(4), None
    records = []
    for k in range(steps):
        t = k * TS
        x = ctx.get_continuous_state_vector().CopyToVector()
        x_r, u_r, a_r = split_reference(reference_vector(trajectory, t, params, eq))
        x_error = np.concatenate([x - x_r, xi])
        x_ref = extrapolate_reference(x_r, a_r, TS, mpc.N)
        step = _solve(mpc, x_error, u_prev, u_r, x_ref, a_r, plan)
        qp, *_ = mpc.qp_data(x_error, u_r, x_ref, a_r, u_prev if isinstance(mpc, IncrementalMpc) else None)
        records.append({"qp": qp, "step": step, "x_error": x_error, "u_prev": u_prev.copy(), "x_ref": x_ref,
                        "u_ref": u_r, "acc": a_r})
        plan, u_prev = step.plan, step.u_error
        xi = mpc.next_integral(x_error, step.u_error)
        plant.get_input_port(0).FixValue(ctx, step.u)
        sim.AdvanceTo(t + TS)
    return records


@pytest.fixture(scope="module")
def recorded_run(designs):
    """200 samples of NI-SSMPC with servo torques limited to ±0.3 N·m, from 0.3 m off the circle."""
    params = TiltrotorParams()
    settings = _settings(NONINC, input_lower=(0.0, 0.0, -0.3, -0.3), input_upper=(17.0, 17.0, 0.3, 0.3))
    mpc = make_mpc(designs[NONINC], settings)
    x0 = hover_equilibrium(params).state((3.3, 0.0, 1.0))
    return mpc, _plain_closed_loop(mpc, x0, Circle(), 200, params)


def test_backends_agree_on_200_recorded_closed_loop_qps(recorded_run):
    """DAQP, Clarabel and OSQP: same moves to 1e-6 (Clarabel's gap tolerance tightened from 1e-8 to 1e-10)."""
    mpc, records = recorded_run
    qps = [r["qp"] for r in records]
    assert len(qps) == 200
    n_with_active = 0
    tight = QpSolverSettings(clarabel_tol=1e-10)
    solvers = {b: make_qp_solver(b, mpc.nz, qps[0].n_rows, qps[0].has_bounds, tight) for b in QpBackend}
    n_feasible = 0
    for qp in qps:
        results = {b: s.solve(qp) for b, s in solvers.items()}
        if not results[QpBackend.DAQP].success:  # an infeasible sample: nobody may claim success
            assert not any(r.success for r in results.values()), {b: r.detail for b, r in results.items()}
            continue
        n_feasible += 1
        for b, r in results.items():
            assert r.success, (b, r.detail)
        n_with_active += results[QpBackend.DAQP].n_active > 0
        for b in (QpBackend.CLARABEL, QpBackend.OSQP):
            np.testing.assert_allclose(results[b].z, results[QpBackend.DAQP].z, atol=1e-6)
    assert n_feasible >= 150 and n_with_active >= 50


def _simulate_prediction(design, x0_hat, moves, acc, N):
    """x̂(k+1…k+N) by stepping the design's model with the last move held (independent of P, Q)."""
    A = design.A(acc)
    x, out = x0_hat.copy(), []
    for j in range(N):
        x = A @ x + design.B @ moves[min(j, moves.shape[0] - 1)]
        out.append(x.copy())
    return np.array(out)


def test_constraints_hold_on_the_recorded_run(recorded_run):
    """Inputs always within bounds; predicted states inside the moving box whenever the hard QP is feasible."""
    mpc, records = recorded_run
    lo, hi = np.array(mpc.settings.input_lower), np.array(mpc.settings.input_upper)
    x_lo, x_hi = np.array(STATE_LOWER[:20]), np.array(STATE_UPPER[:20])
    checked = 0
    for r in records:
        step = r["step"]
        assert np.all(step.u >= lo - 1e-9) and np.all(step.u <= hi + 1e-9)
        if step.level is FallbackLevel.HARD_QP:
            pred = _simulate_prediction(mpc.design, r["x_error"], step.plan.moves, r["acc"], mpc.N)
            physical = pred[:, :20] + r["x_ref"]
            assert np.all(physical >= x_lo - 1e-6) and np.all(physical <= x_hi + 1e-6)
            np.testing.assert_allclose(step.predicted_states, pred, atol=1e-9)
            checked += 1
    assert checked > 100


def test_soft_qp_is_exact_when_the_hard_qp_is_feasible(recorded_run):
    """The ℓ₁ penalty is exact: on feasible hard QPs the soft QP returns the same moves and zero slack."""
    mpc, records = recorded_run
    soft = make_qp_solver(QpBackend.DAQP, mpc.nz + 20, 2 * records[0]["qp"].n_rows, True)
    compared = 0
    for r in records[::4]:
        if r["step"].level is not FallbackLevel.HARD_QP:
            continue
        res = soft.solve(mpc._soften(r["qp"]))
        assert res.success
        np.testing.assert_allclose(res.z[: mpc.nz], r["step"].hard.z, atol=1e-6)
        assert res.z[mpc.nz:].max() <= 1e-6
        compared += 1
    assert compared > 20


# ----------------------------------------------------------------------------- fallbacks
class _FailingSolver:
    """A QpSolver stub that always fails (to drive the fallback chain)."""

    backend = QpBackend.DAQP

    def solve(self, data):
        return QpResult(np.full(data.n_var, np.nan), QpStatus.NUMERICAL_ERROR, self.backend, 0, 0.0,
                        float("nan"), 0, float("inf"), "stub: forced failure")


@pytest.mark.parametrize("kind", list(MPC_KINDS))
def test_fallback_chain_shifted_plan_then_lqr(kind, designs, caplog):
    design = designs[kind]
    good = _mpc(design)
    x_r, u_r, acc = _hover_reference()
    x_error = np.zeros(24)
    x_error[0] = 0.05
    u_prev = np.zeros(4)
    first = _solve(good, x_error, u_prev, u_r, x_r, acc)
    assert first.level is FallbackLevel.HARD_QP and first.plan.age == 0
    broken = _mpc(design)
    broken._hard = broken._soft = _FailingSolver()
    with caplog.at_level(logging.INFO, logger="tiltrotor_drake.control.mpc"):
        shifted = _solve(broken, x_error, first.u_error, u_r, x_r, acc, first.plan)
    assert shifted.level is FallbackLevel.SHIFTED_PLAN and shifted.plan.age == 1
    move = first.plan.moves[min(1, broken.M - 1)]
    expected = first.u_error + move if kind is INC else move
    np.testing.assert_allclose(shifted.u_error, expected, atol=1e-12)
    assert np.isnan(shifted.cost)
    text = caplog.text
    assert "HARD_QP failed" in text and "SOFT_QP failed" in text and "SHIFTED_PLAN" in text
    # A plan older than max_plan_shifts is not used: the LQR input, clipped to the bounds.
    old = Plan(first.plan.moves, broken.settings.max_plan_shifts)
    with caplog.at_level(logging.INFO, logger="tiltrotor_drake.control.mpc"):
        lqr = _solve(broken, 10.0 * x_error, u_prev, u_r, x_r, acc, old)
    assert lqr.level is FallbackLevel.LQR and lqr.plan is None
    expected = np.clip(-design.lqr_gain @ (10.0 * x_error), np.array(INPUT_LOWER) - u_r, np.array(INPUT_UPPER) - u_r)
    np.testing.assert_allclose(lqr.u_error, expected, atol=1e-12)
    assert "LQR" in caplog.text
    # Nothing sticks: the next sample with a working solver is back at level 0.
    assert _solve(good, x_error, shifted.u_error, u_r, x_r, acc, lqr.plan).level is FallbackLevel.HARD_QP


def test_log_vector_layout(designs):
    mpc = _mpc(designs[NONINC])
    x_r, u_r, acc = _hover_reference()
    step = mpc.solve(np.zeros(24), u_r, x_r, acc)
    log = dict(zip(LOG_FIELDS, step.log_vector()))
    assert log["fallback_level"] == 0 and log["qp_status"] == int(QpStatus.OPTIMAL)
    assert log["qp_backend"] == QpBackend.DAQP.code and log["soft_qp_status"] == -1
    assert 0 < log["solve_time_s"] < 1.0 and log["cost"] == pytest.approx(0.0, abs=1e-12)
    assert log["predicted_violation"] == 0.0


# ----------------------------------------------------------------------------- Drake controller
def _closed_loop(mpc, trajectory, duration, disturbances=None, log_period=None, use_future_reference=False):
    """The common closed-loop builder around ``mpc``: TiltrotorPlant, no saturation, ``disturbances``
    (only ``TABLE_4`` or None), loggers at ``log_period`` (default t_s), the prediction logged."""
    assert disturbances is None or tuple(disturbances) == tuple(TABLE_4)
    scenario = chapter5_scenario("ni_ssmpc", duration=duration)
    scenario.actuators.enabled = False
    scenario.disturbances.steps = table_4_steps() if disturbances is not None else []
    scenario.logging.period = log_period
    eq = hover_equilibrium()
    controller = MpcController(mpc, eq.u, trajectory if use_future_reference else None, eq)
    return MakeClosedLoopDiagram(closed_loop_config(scenario), controller=controller, trajectory=trajectory,
                                 log_prediction=True)


_LOGGER_KEYS = {"state": "state", "reference": "reference", "control": "command", "mpc_log": "controller",
                "mpc_prediction": "prediction"}


class _Log:
    """A logged signal's rows and times, as a VectorLog reads (data(), sample_times())."""

    def __init__(self, signal, ctx):
        self.data = lambda: signal.data(ctx)
        self.sample_times = lambda: signal.sample_times(ctx)


def _run_diagram(mpc, trajectory, x0, duration, disturbances=None, log_period=None, use_future_reference=False):
    loop = _closed_loop(mpc, trajectory, duration, disturbances, log_period, use_future_reference)
    sim = Simulator(loop.diagram)
    ctx = sim.get_mutable_context()
    loop.set_initial_state(ctx, x0)
    sim.AdvanceTo(duration)
    logs = {k: _Log(loop.loggers[v], ctx) for k, v in _LOGGER_KEYS.items()}
    return logs, loop.controller, loop.controller.GetMyContextFromRoot(ctx)


def test_controller_ports_and_names(designs):
    dut = MpcController(_mpc(designs[INC]), hover_equilibrium().u)
    assert dut.get_name() == "i_ssmpc"
    assert dut.get_input_port(0).get_name() == "state" and dut.get_input_port(0).size() == 20
    assert dut.get_input_port(1).get_name() == "reference" and dut.get_input_port(1).size() == 27
    assert dut.GetOutputPort("control").size() == 4
    assert dut.GetOutputPort("mpc_log").size() == len(LOG_FIELDS)
    assert dut.GetOutputPort("mpc_prediction").size() == 3 * 5
    with pytest.raises(ValueError, match="initial_input"):
        MpcController(_mpc(designs[INC]), np.zeros(3))


@pytest.mark.parametrize("kind", list(MPC_KINDS))
def test_zero_order_hold_and_discrete_memory(kind, designs):
    """The input changes only at multiples of t_s; ξ is the Euler integral of the sampled errors."""
    params = TiltrotorParams()
    x0 = np.zeros(20)
    x0[0], x0[2] = 3.0, 1.0
    logs, controller, cctx = _run_diagram(_mpc(designs[kind]), Circle(), x0, 0.25, log_period=0.001)
    u, t = logs["control"].data(), logs["control"].sample_times()
    changes = t[1:][np.any(np.abs(np.diff(u, axis=1)) > 0, axis=0)]
    assert changes.size >= 10
    # Each change lies in a logging interval [t − 1 ms, t] that contains a sample time k·t_s (the logger
    # may publish at k·t_s before the update).
    eps = 1e-9
    assert np.all(np.floor((changes + eps) / TS) > np.floor((changes - 0.001 - eps) / TS))
    # ξ: the running sum of t_s·(x − x_r) at the sample times 0, t_s, …
    X, R = logs["state"].data(), logs["reference"].data()
    samples = np.round(np.arange(0.0, 0.25 - 1e-9, TS) / 0.001).astype(int)
    err = X[[0, 1, 2, 5]][:, samples] - R[[0, 1, 2, 5]][:, samples]
    np.testing.assert_allclose(controller.integral_state(cctx), TS * err.sum(axis=1), atol=2e-6)
    if kind is INC:  # ũ(k−1) in the memory equals the held u minus u_r at the last sample
        last = samples[-1]
        np.testing.assert_allclose(controller.previous_input_error(cctx), u[:, -1] - R[20:24, last], atol=1e-9)
    del params


@pytest.mark.parametrize("kind", list(MPC_KINDS))
def test_start_outside_the_state_box_falls_back_and_recovers(kind, designs, caplog):
    """x(0) = 4.1 m > 4 m with the literal box: the hard QP is infeasible, the soft QP flies back
    inside, then level 0 again. With the default relaxation (rows the fallback LQR's plan violates
    widened to it) the hard QP stays feasible throughout and the vehicle comes back as well."""
    x0 = np.zeros(20)
    x0[0], x0[2] = 4.1, 1.0
    relaxed, *_ = _run_diagram(_mpc(designs[kind]), Hover((3.9, 0.0, 1.0)), x0, 3.0)
    assert np.all(relaxed["mpc_log"].data()[LOG_FIELDS.index("fallback_level")][1:] == 0)
    X = relaxed["state"].data()
    assert np.all(np.isfinite(X)) and abs(X[0, -1] - 3.9) < 0.05
    with caplog.at_level(logging.INFO, logger="tiltrotor_drake.control.mpc"):
        logs, *_ = _run_diagram(_mpc(designs[kind], box_relaxation="none"), Hover((3.9, 0.0, 1.0)), x0, 3.0)
    # The logger publishes at t = 0 before the first update: drop that entry.
    levels = logs["mpc_log"].data()[LOG_FIELDS.index("fallback_level")][1:]
    assert levels[0] == FallbackLevel.SOFT_QP  # from the first sample
    assert "HARD_QP failed" in caplog.text
    first_ok = int(np.argmax(levels == 0))
    assert 0 < first_ok < levels.size // 2
    assert np.all(levels[first_ok:] == 0)  # back at level 0 and staying there
    X = logs["state"].data()[:, 1:]
    assert np.all(np.isfinite(X))
    assert np.all(X[0, first_ok + 5:] <= 4.0 + 1e-6)
    assert abs(X[0, -1] - 3.9) < 0.05


@pytest.mark.slow
@pytest.mark.parametrize(
    "kind, backend",
    [(INC, QpBackend.DAQP), (NONINC, QpBackend.DAQP), (NONINC, QpBackend.CLARABEL)],
)
def test_tracks_the_circle_with_table_4_disturbances(kind, backend, designs):
    """Chapter 5: 100 s circle, Table 4 steps, TiltrotorPlant: MSE of x, y, z < 0.005 m² and inputs in bounds."""
    x0 = np.zeros(20)
    x0[0], x0[2] = 3.0, 1.0  # q(0) = [3, 0, 1, 0, …], angles at zero (Chapter 5)
    logs, *_ = _run_diagram(_mpc(designs[kind], backend=backend), Circle(), x0, 100.0, TABLE_4)
    X, R, U = logs["state"].data(), logs["reference"].data(), logs["control"].data()
    assert X.shape[1] >= 8334
    mse = np.mean((X[:3] - R[:3]) ** 2, axis=1)
    assert np.all(mse < 0.005), mse
    assert np.all(U >= np.array(INPUT_LOWER)[:, None] - 1e-9) and np.all(U <= np.array(INPUT_UPPER)[:, None] + 1e-9)
    log = logs["mpc_log"].data()[:, 1:]  # entry 0 is published before the first update
    levels = log[LOG_FIELDS.index("fallback_level")]
    assert np.mean(levels == 0) > 0.99
    # Whenever the hard QP was feasible, the applied plan keeps the predicted states in the moving box.
    violation = log[LOG_FIELDS.index("predicted_violation")]
    assert np.all(violation[levels == 0] <= 1e-5)


def test_integral_limit_modes(designs):
    """Anti-windup clamps ξ and leaves the integral rows out of the QP; QP_ROWS bounds the predicted ξ."""
    design = designs[NONINC]
    x_r, u_r, acc = _hover_reference()
    clamp = _mpc(design)
    rows = make_mpc(design, _settings(NONINC, integral_limit=IntegralLimit.QP_ROWS, box_relaxation="none"))
    x_error = np.zeros(24)
    x_error[0], x_error[20] = 0.3, 0.499  # ξ_x close to its bound 0.5 and growing
    assert clamp.qp_data(x_error, u_r, x_r, acc)[0].n_rows == 5 * 20
    assert rows.qp_data(x_error, u_r, x_r, acc)[0].n_rows == 5 * 24
    xi = clamp.next_integral(x_error, np.zeros(4))
    assert xi[0] == pytest.approx(0.5)  # 0.499 + 0.012·0.3 = 0.5026, clipped
    np.testing.assert_allclose(rows.next_integral(x_error, np.zeros(4))[0], 0.499 + TS * 0.3, rtol=1e-12)
    # Literal (4.20): ξ_x(k+1) = 0.5026 > 0.5 whatever the input, so the hard QP is infeasible.
    step = rows.solve(x_error, u_r, x_r, acc)
    assert step.hard.status is QpStatus.INFEASIBLE and step.level is FallbackLevel.SOFT_QP
    assert clamp.solve(x_error, u_r, x_r, acc).level is FallbackLevel.HARD_QP
    # Relaxed (the default): the fallback LQR's plan violates that row too, so it is widened to it.
    relaxed = make_mpc(design, _settings(NONINC, integral_limit=IntegralLimit.QP_ROWS))
    assert relaxed.solve(x_error, u_r, x_r, acc).level is FallbackLevel.HARD_QP


@pytest.mark.parametrize("kind", list(MPC_KINDS))
def test_logged_cost_is_the_objective_of_the_applied_moves(kind, designs, rng):
    """cost = Σ x̂ᵀΣ_ρx̂ + x̂_NᵀLx̂_N + Σ vᵀΣ_λv, recomputed from a simulation of the model."""
    design = designs[kind]
    mpc = _mpc(design)
    x_r, u_r, acc = _hover_reference()
    x_error = 0.02 * rng.standard_normal(24)
    u_prev = 0.05 * rng.standard_normal(4)
    step = _solve(mpc, x_error, u_prev, u_r, x_r, acc)
    x0 = np.concatenate([x_error, u_prev]) if kind is INC else x_error
    pred = _simulate_prediction(design, x0, step.plan.moves, acc, mpc.N)
    J = sum(x @ design.state_weight @ x for x in pred[:-1]) + pred[-1] @ design.terminal_weight @ pred[-1]
    J += sum(v @ design.input_weight @ v for v in step.plan.moves)
    assert step.cost == pytest.approx(J, rel=1e-9)


def test_time_varying_prediction_with_the_future_reference_in_closed_loop(designs):
    """TV prediction fed from the trajectory flies the circle at level 0, and ``mpc_prediction``
    forecasts the (nonlinear) plant's position N samples ahead to within 2 mm (off by one sample: ≈ 3 mm)."""
    mpc = make_mpc(designs[NONINC], _settings(NONINC, prediction=PredictionModel.TIME_VARYING))
    x0 = hover_equilibrium().state((3.0, 0.0, 1.0))
    logs, *_ = _run_diagram(mpc, Circle(), x0, 3.0, use_future_reference=True)
    levels = logs["mpc_log"].data()[LOG_FIELDS.index("fallback_level")]
    assert np.all(levels == 0)
    X = logs["state"].data()
    pred = logs["mpc_prediction"].data()
    N = mpc.N
    # The logger publishes at j·t_s before that sample's update: entry j holds the prediction made
    # at (j−1)·t_s, whose last block is the position at (j−1+N)·t_s.
    j = np.arange(1, X.shape[1] - N + 1)
    err = pred[3 * (N - 1):3 * N, j] - X[0:3, j - 1 + N]
    assert np.abs(err).max() < 2e-3
    assert np.abs(err).max() > 0.0  # a forecast, not a copy of the state


def test_incremental_input_rows_bound_every_move_of_the_control_horizon(designs):
    """I-SSMPC with M = 3: (4.19) T_m rows keep ũ(k−1) + Σ_{l≤j} Δũ(k+l) inside the moving input box."""
    mpc = make_mpc(designs[INC], _settings(INC, control_horizon=3))
    x_r, u_r, acc = _hover_reference()
    x_error = np.zeros(24)
    x_error[4] = 0.2  # 0.2 rad of pitch error: the servo torques want to saturate
    u_prev = np.array([0.5, -0.5, 1.9, -1.9])
    step = mpc.solve(x_error, u_prev, u_r, x_r, acc)
    assert step.level is FallbackLevel.HARD_QP
    planned = u_prev + np.cumsum(step.plan.moves, axis=0)  # ũ(k), ũ(k+1), ũ(k+2)
    lo, hi = np.array(INPUT_LOWER) - u_r, np.array(INPUT_UPPER) - u_r
    assert np.all(planned >= lo - 1e-7) and np.all(planned <= hi + 1e-7)
    assert step.hard.n_active > 0
    np.testing.assert_allclose(step.u_error, planned[0], atol=1e-12)


@pytest.mark.parametrize("kind", list(MPC_KINDS))
def test_large_initial_error_outside_the_box_recovers(kind, designs):
    """x(0) = 4.5 m (outside the box, 1.5 m from the circle), with the state box also imposed on 5 samples
    after the horizon, literal box: soft QPs first, then level 0, on the circle (with the box on
    x̂(k+1…k+5) only, the vehicle flips; see ``MpcSettings.constraint_horizon``)."""
    x0 = np.zeros(20)
    x0[0], x0[2] = 4.5, 1.0
    logs, *_ = _run_diagram(_mpc(designs[kind], constraint_horizon=5, box_relaxation="none"), Circle(), x0, 8.0)
    levels = logs["mpc_log"].data()[LOG_FIELDS.index("fallback_level")][1:]
    assert levels[0] == FallbackLevel.SOFT_QP
    assert np.all(levels[-100:] == 0)
    X, R = logs["state"].data(), logs["reference"].data()
    assert np.all(np.isfinite(X))
    assert np.abs(X[:3, -1] - R[:3, -1]).max() < 0.05


def test_constraint_horizon_rows_follow_the_terminal_policy(designs, model):
    """Rows N+1…N+T are x̂(k+N+j) = (A + B·K_t)ʲ·x̂(k+N), checked by stepping the closed loop."""
    design = designs[NONINC]
    mpc = _mpc(design, constraint_horizon=3, input_constraints=False)
    x_r, u_r, acc = _hover_reference()
    x_error = 0.01 * np.arange(24) / 24
    data, P, f, _ = mpc.qp_data(x_error, u_r, x_r, acc)
    assert data.n_rows == (5 + 3) * 20
    z = np.array([0.1, -0.2, 0.05, 0.02, 0.0, 0.1, -0.03, 0.01])
    x = (P @ z + f)[-24:]
    A = model.model(acc)[0]
    for j in range(3):
        x = A @ x + design.B @ (design.terminal_gain @ x)
        rows = slice((5 + j) * 20, (6 + j) * 20)
        # C·z − (bound offset) reproduces the predicted state: upper − C·z = x_max − x_r − x̂.
        np.testing.assert_allclose(data.C[rows] @ z + (np.array(STATE_UPPER[:20]) - x_r) - data.c_upper[rows],
                                   x[:20], atol=1e-10)
