"""The fast paths (numba kernels, fused steps, cached designs) against independent computations.

- the numba QP build (control/fast_qp.py and qp_kernels.py) against the numpy reference path ``qp_data``;
- the MPC step (shortcut, warm-started DAQP) against cold DAQP and Clarabel on the same QPs;
- a closed loop through the fast path against one through the reference path;
- the event-driven disturbance steps against the closed-form integral of a step;
- the reference source's cached B⁺ against lstsq, the horizon cache against direct evaluation;
- the integrator option: validation, and fixed-step / error-controlled runs against a tight one.
"""

from __future__ import annotations

import logging
import time

import numpy as np
import pytest
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Integrator

from tests.mpc_oracle import oracle_qp
from tiltrotor_drake.control.memory import ControllerMemory
from tiltrotor_drake.control.mpc import (
    INPUT_LOWER,
    INPUT_UPPER,
    MPC_KINDS,
    ControllerKind,
    FallbackLevel,
    IncrementalMpcSettings,
    MpcStep,
    NonIncrementalMpc,
    NonIncrementalMpcSettings,
    Plan,
    build_design,
    make_mpc,
)
from tiltrotor_drake.control.qp import DaqpQpSolver, QpBackend, QpSolverSettings, make_qp_solver
from tiltrotor_drake.experiments.diagram_config import closed_loop_config
from tiltrotor_drake.experiments.scenarios import chapter5_scenario, scenario_from_dict
from tiltrotor_drake.experiments.simulate import run_scenario
from tiltrotor_drake.model.equilibrium import hover_equilibrium, reference_state
from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.model.trajectories import Circle, Helix
from tiltrotor_drake.systems.closed_loop import MakeClosedLoopDiagram, MakeNominalDesign, SetInitialConditions
from tiltrotor_drake.systems.disturbances import TABLE_4, DisturbanceSource, DisturbanceStep, step_disturbance
from tiltrotor_drake.systems.mpc_controller import MpcController
from tiltrotor_drake.systems.reference import _FastReference, reference_vector, split_reference

INC, NONINC = ControllerKind.I_SSMPC, ControllerKind.NI_SSMPC
COLD = QpSolverSettings(try_unconstrained=False, warm_start=False)


@pytest.fixture(scope="module")
def designs():
    return {kind: build_design(kind) for kind in MPC_KINDS}


def _samples(n: int, constrained_every: int = 2, seed: int = 5):
    """Samples along the circle; every ``constrained_every``-th with 0.3 m position errors."""
    params = TiltrotorParams()
    eq = hover_equilibrium(params)
    trajectory = Circle()
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        x_r, u_r, a_r = split_reference(reference_vector(trajectory, 0.25 * k, params, eq))
        x_error = np.concatenate([0.02 * rng.standard_normal(20), 0.01 * rng.standard_normal(4)])
        if k % constrained_every == 1:
            x_error[:3] = 0.3 * rng.standard_normal(3)
        acc_tv = a_r + 0.05 * rng.standard_normal((5, 3))
        x_ref = x_r + 0.01 * rng.standard_normal((5, 20))
        out.append((x_error, 0.05 * rng.standard_normal(4), u_r, x_r, x_ref, a_r, acc_tv))
    return out


CASES = [
    ("NI frozen", NONINC, {}),
    ("NI time-varying", NONINC, {"prediction": "time_varying"}),
    ("NI constraint horizon", NONINC, {"constraint_horizon": 4}),
    ("NI integral rows", NONINC, {"integral_limit": "qp_rows"}),
    ("NI M=3 no input box", NONINC, {"control_horizon": 3, "input_constraints": False}),
    ("I frozen", INC, {}),
    ("I M=3 time-varying tail", INC, {"control_horizon": 3, "prediction": "time_varying", "constraint_horizon": 2}),
]


def _mpc(designs, kind, kw, backend="daqp", qp=None):
    base = IncrementalMpcSettings if kind is INC else NonIncrementalMpcSettings
    extra = {"qp": qp} if qp is not None else {}
    return make_mpc(designs[kind], base(backend=backend, **kw, **extra))


def _args(kind, kw, sample):
    x_error, u_prev, u_r, x_r, x_ref, a_r, acc_tv = sample
    acc = acc_tv if kw.get("prediction") == "time_varying" else a_r
    return x_error, u_r, x_ref, acc, (u_prev if kind is INC else None)


@pytest.mark.parametrize("name, kind, kw", CASES, ids=[c[0] for c in CASES])
def test_fast_build_equals_the_numpy_reference_path(designs, name, kind, kw):
    mpc = _mpc(designs, kind, kw)
    fast = mpc.qp
    for sample in _samples(12):
        x_error, u_r, x_ref, acc, u_prev = _args(kind, kw, sample)
        data, P, f, c = oracle_qp(mpc, x_error, u_r, x_ref, acc, u_prev)
        x_e, u_r2, x_ref2, acc2 = mpc._fast_inputs(x_error, u_r, x_ref, acc)
        c_fast = fast.build(x_e, u_prev, u_r2, x_ref2, acc2)
        scale = max(1.0, float(np.abs(data.H).max()))
        np.testing.assert_allclose(fast.H, data.H, rtol=1e-12, atol=1e-12 * scale)
        np.testing.assert_allclose(fast.g, data.g, rtol=1e-11, atol=1e-11 * max(1.0, float(np.abs(data.g).max())))
        assert c_fast == pytest.approx(c, rel=1e-11, abs=1e-12)
        np.testing.assert_allclose(fast.P, P, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(fast.f, f, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(fast.C, data.C, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(fast.data.c_lower, data.c_lower, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(fast.data.c_upper, data.c_upper, rtol=1e-12, atol=1e-12)
        assert (fast.data.z_lower is None) == (data.z_lower is None)
        if data.z_lower is not None:
            np.testing.assert_allclose(fast.data.z_lower, data.z_lower, rtol=1e-13, atol=1e-13)
            np.testing.assert_allclose(fast.data.z_upper, data.z_upper, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("kind", [NONINC, INC], ids=["NI", "I"])
def test_box_rows_the_fallback_plan_violates_are_widened_to_it_on_both_paths(designs, kind):
    """A load swing γ₁ = 0.7, γ₂ = −0.7 rad (outside ±30° on both sides): the literal box makes the hard QP infeasible
    (γ₁(k+1) does not depend on the input); relaxed, the rows equal the literal ones except
    where the LQR's clipped, held plan violates them, that plan meets every row, and the fast
    build gives the same rows as the numpy reference path."""
    literal, relaxed = _mpc(designs, kind, {"box_relaxation": "none"}), _mpc(designs, kind, {})
    x_error, u_prev, u_r, x_r, x_ref, a_r, _ = _samples(1)[0]
    x_error = x_error.copy()
    x_error[8], x_error[9] = 0.7, -0.7
    u_prev = u_prev if kind is INC else None
    d0 = oracle_qp(literal, x_error, u_r, x_ref, a_r, u_prev)[0]
    d1 = oracle_qp(relaxed, x_error, u_r, x_ref, a_r, u_prev)[0]
    # the fallback plan, recomputed here: ũ_L = clip(−K·x̃) in the input box, held
    u_l = np.clip(-designs[kind].lqr_gain @ x_error, np.array(INPUT_LOWER) - u_r, np.array(INPUT_UPPER) - u_r)
    z = np.tile(u_l, literal.M) if kind is NONINC else np.concatenate([u_l - u_prev, np.zeros(4 * (literal.M - 1))])
    y = d0.C @ z
    below, above = y < d0.c_lower - 1e-12, y > d0.c_upper + 1e-12
    violated = below | above
    assert below.any() and above.any()
    assert np.all(d1.c_lower[~violated] == d0.c_lower[~violated]) and np.all(d1.c_upper[~violated] == d0.c_upper[~violated])
    assert np.all(d1.c_lower - 1e-9 <= y) and np.all(y <= d1.c_upper + 1e-9)
    assert literal.solve(*_solve_args(kind, x_error, u_prev, u_r, x_ref, a_r)).level is FallbackLevel.SOFT_QP
    assert relaxed.solve(*_solve_args(kind, x_error, u_prev, u_r, x_ref, a_r)).level is FallbackLevel.HARD_QP
    x_e, u_r2, x_ref2, acc2 = relaxed._fast_inputs(x_error, u_r, x_ref, a_r)
    relaxed.qp.build(x_e, u_prev, u_r2, x_ref2, acc2)
    assert relaxed.qp.relaxed_rows == int(violated.sum())
    np.testing.assert_allclose(relaxed.qp.data.c_lower, d1.c_lower, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(relaxed.qp.data.c_upper, d1.c_upper, rtol=1e-12, atol=1e-12)


def _solve_args(kind, x_error, u_prev, u_r, x_ref, a_r):
    return (x_error, u_r, x_ref, a_r) if kind is NONINC else (x_error, u_prev, u_r, x_ref, a_r)


@pytest.mark.parametrize("name, kind, kw", CASES, ids=[c[0] for c in CASES])
def test_fast_step_solves_the_same_qp_as_cold_daqp_and_clarabel(designs, name, kind, kw):
    logging.disable(logging.WARNING)
    try:
        mpc = _mpc(designs, kind, kw)
        cold = DaqpQpSolver(COLD)
        clarabel = None
        shortcut = solved = 0
        for sample in _samples(16):
            x_error, u_r, x_ref, acc, u_prev = _args(kind, kw, sample)
            data, P, f, c = oracle_qp(mpc, x_error, u_r, x_ref, acc, u_prev)
            ref = cold.solve(data)
            step = mpc._solve(x_error, u_r, x_ref, acc, u_prev, None, 0.0)
            assert step.hard.status is ref.status
            if not ref.success:
                continue
            solved += 1
            np.testing.assert_allclose(step.hard.z, ref.z, atol=1e-9)
            assert step.hard.objective == pytest.approx(ref.objective, rel=1e-9, abs=1e-9)
            assert step.hard.n_active == ref.n_active
            assert step.hard.max_violation == pytest.approx(ref.max_violation, abs=1e-9)
            assert step.cost == pytest.approx(ref.objective + c, rel=1e-9, abs=1e-9)
            np.testing.assert_allclose(step.predicted_states, (P @ ref.z + f).reshape(mpc.N, mpc.n), atol=1e-9)
            u_error = ref.z[:4] + (u_prev if kind is INC else 0.0)  # (4.15) for I-SSMPC
            np.testing.assert_allclose(step.u_error, u_error, atol=1e-9)
            np.testing.assert_allclose(step.u, (u_r if u_r.ndim == 1 else u_r[0]) + u_error, atol=1e-9)
            np.testing.assert_allclose(step.plan.moves, ref.z.reshape(mpc.M, 4), atol=1e-9)
            assert step.plan.age == 0 and step.level is FallbackLevel.HARD_QP and step.soft is None
            if step.hard.iterations == 0:  # the shortcut: only when nothing is active, and then z = −H⁻¹g
                shortcut += 1
                assert ref.n_active == 0
                np.testing.assert_allclose(step.hard.z, -np.linalg.solve(data.H, data.g), atol=1e-9)
            if clarabel is None:
                clarabel = make_qp_solver(QpBackend.CLARABEL, data.n_var, data.n_rows, data.has_bounds)
            other = clarabel.solve(data)
            if other.success:
                np.testing.assert_allclose(step.hard.z, other.z, atol=2e-4 * max(1.0, float(np.abs(other.z).max())))
        assert solved >= 4
        assert shortcut >= 1 and shortcut < solved  # both paths ran (unconstrained and constrained samples)
    finally:
        logging.disable(logging.NOTSET)


def test_warm_start_flags_the_active_set_and_reuses_it(designs):
    mpc = _mpc(designs, NONINC, {})
    samples = _samples(20)
    warm = DaqpQpSolver(QpSolverSettings(try_unconstrained=False, warm_start=True))
    cold = DaqpQpSolver(COLD)
    checked = 0
    for sample in samples:
        x_error, u_r, x_ref, acc, _ = _args(NONINC, {}, sample)
        data = mpc.qp_data(x_error, u_r, x_ref, acc)[0]
        a, b = cold.solve(data), warm.solve(data)
        if not a.success:
            continue
        np.testing.assert_allclose(b.z, a.z, atol=1e-9)
        if a.n_active:  # the same QP again starts from its own optimal working set: at most one iteration
            assert np.count_nonzero(warm._sense) == a.n_active
            again = warm.solve(data)
            np.testing.assert_allclose(again.z, a.z, atol=1e-9)
            assert again.iterations <= 1 < a.iterations
            checked += 1
    assert checked >= 2


def test_a_step_of_the_fused_path_makes_its_fields_on_first_access_and_behaves_as_an_mpc_step(designs):
    """mpc.solve's common case returns an MpcStep whose arrays and QpResult/Plan objects are made when first
    read: before, they are not there; after, every field is, with nothing private left; the object pickles,
    copies, replaces and prints as an MpcStep, and stays frozen."""
    import copy
    import dataclasses
    import pickle

    mpc = _mpc(designs, INC, {})
    x_error, u_r, x_ref, acc, u_prev = _args(INC, {}, _samples(1)[0])
    step = mpc.solve(x_error, u_prev, u_r, x_ref, acc)
    assert isinstance(step, MpcStep) and step.level is FallbackLevel.HARD_QP
    fields = [f.name for f in dataclasses.fields(MpcStep)]
    assert "hard" not in vars(step) and "u" not in vars(step)  # not made yet
    for other in (pickle.loads(pickle.dumps(step)), copy.deepcopy(step), copy.copy(step)):
        assert np.array_equal(other.u, step.u) and other.hard.z.tolist() == step.hard.z.tolist()
    assert set(vars(step)) == set(fields)  # all made at the first access, nothing private left
    assert type(step).__getattr__(step, "hard") is step.hard  # a second thread whose lookup failed before that
    views = (step.u, step.u_error, step.hard.z, step.plan.moves, step.predicted_states)
    assert all(v.base is not None and v.base is step.u.base for v in views)  # of one result vector, as before
    assert repr(step).startswith("MpcStep(u=array(")
    again = dataclasses.replace(step, cost=1.0)
    assert again.cost == 1.0 and again.hard is step.hard
    with pytest.raises(dataclasses.FrozenInstanceError):
        step.u = step.u_error
    with pytest.raises(AttributeError, match="no attribute 'moves'"):
        step.moves  # noqa: B018 — a name that is no field is an AttributeError as on any MpcStep
    fresh = mpc.solve(x_error, u_prev, u_r, x_ref, acc)
    assert fresh.hard.status is step.hard.status and fresh.solve_time_s > 0


class _ReferencePathMpc(NonIncrementalMpc):
    """The step as it was before the fast path: the numpy ``qp_data`` and a cold DAQP solve."""

    def _solve(self, x_error, u_ref, x_ref, acceleration, u_error_prev, plan, heading):
        t0 = time.perf_counter()
        data, P, f, c = oracle_qp(self, x_error, u_ref, x_ref, acceleration, u_error_prev, heading)
        hard = self._cold.solve(data)
        assert hard.success
        u_ref0 = np.asarray(u_ref, dtype=float)
        u_ref0 = u_ref0 if u_ref0.ndim == 1 else u_ref0[0]
        moves = hard.z.reshape(self.M, self.m)
        return MpcStep(u_ref0 + moves[0], moves[0].copy(), FallbackLevel.HARD_QP, Plan(moves.copy(), 0), hard, None,
                       (P @ hard.z + f).reshape(self.N, self.n), hard.objective + c, time.perf_counter() - t0,
                       hard.max_violation)


def test_closed_loop_through_the_fast_path_equals_the_reference_path():
    scenario = chapter5_scenario("ni_ssmpc", duration=1.5)
    scenario.controller.qp_solver = "daqp"
    scenario.initial.position = [3.4, 0.0, 0.7]  # off the reference: the thrust bounds bind at first
    design = MakeNominalDesign(closed_loop_config(scenario))
    trajectory = scenario.trajectory.build()
    mpc_design = build_design(NONINC, design.params, model=design.error_model)
    settings = NonIncrementalMpcSettings(backend="daqp")
    frames = []
    for mpc in (make_mpc(mpc_design, settings), _ReferencePathMpc(mpc_design, settings)):
        mpc._cold = DaqpQpSolver(COLD)
        controller = MpcController(mpc, initial_input=design.equilibrium.u, trajectory=trajectory,
                                   equilibrium=design.equilibrium)
        loop = MakeClosedLoopDiagram(closed_loop_config(scenario), design=design, controller=controller,
                                     trajectory=trajectory)
        simulator = Simulator(loop.diagram)
        root = simulator.get_mutable_context()
        SetInitialConditions(closed_loop_config(scenario), loop, root)
        simulator.AdvanceTo(scenario.duration)
        frames.append(loop.frame(root))
    fast, ref = frames
    assert len(fast) == len(ref) > 100
    assert (fast["qp_active_constraints"] > 0).any()  # constrained samples included
    for column in fast.columns:
        if column in ("solve_time_s", "qp_iterations"):  # wall time; the shortcut reports 0 iterations
            continue
        np.testing.assert_allclose(fast[column], ref[column], atol=1e-9, rtol=0, err_msg=column)


# ----------------------------------------------------------------------------- disturbances
def test_event_driven_steps_integrate_exactly_where_a_time_function_does_not():
    """∫F dt of a step at T = 0.0123 s (inside a step of a fixed-step RK2) is value·(t − T)."""
    steps = [DisturbanceStep("x", 0.0123, 2.0), DisturbanceStep("x", 0.05, -0.5), DisturbanceStep("psi", 0.0, 0.3)]
    errors = {}
    for event_driven in (False, True):
        builder = DiagramBuilder()
        source = builder.AddSystem(DisturbanceSource(steps, event_driven=event_driven))
        integral = builder.AddSystem(Integrator(10))
        builder.Connect(source.get_output_port(), integral.get_input_port())
        simulator = Simulator(builder.Build())
        ResetIntegratorFromFlags(simulator, "runge_kutta2", 0.01)
        simulator.get_mutable_integrator().set_fixed_step_mode(True)
        t_end = 0.1
        simulator.AdvanceTo(t_end)
        x = integral.get_output_port().Eval(integral.GetMyContextFromRoot(simulator.get_context()))
        exact = 2.0 * (t_end - 0.0123) - 0.5 * (t_end - 0.05)
        errors[event_driven] = abs(x[0] - exact)
        assert x[5] == pytest.approx(0.3 * t_end, abs=1e-12)
    assert errors[True] < 1e-12
    assert errors[False] > 1e-4  # the last stage of the step before T sees the new value


def test_event_driven_source_holds_the_left_limit_until_its_event():
    src = DisturbanceSource(TABLE_4, event_driven=True)
    simulator = Simulator(src)
    context = simulator.get_mutable_context()
    for t in (0.0, 14.9, 15.0, 15.001, 24.99, 25.2, 100.0):
        simulator.AdvanceTo(t)
        expected = step_disturbance(TABLE_4, t if t not in (15.0,) else 14.999)
        np.testing.assert_array_equal(src.get_output_port().Eval(context), expected)
    plain = DisturbanceSource(TABLE_4)
    ctx = plain.CreateDefaultContext()
    for t in np.linspace(-1.0, 101.0, 409):
        ctx.SetTime(t)
        np.testing.assert_array_equal(plain.get_output_port().Eval(ctx), step_disturbance(TABLE_4, t))
    with pytest.raises(ValueError, match="event_driven"):
        DisturbanceSource(TABLE_4, event_driven=1)


# ----------------------------------------------------------------------------- reference
@pytest.mark.parametrize("trajectory", [Circle(), Helix(face_velocity=True)], ids=["circle", "helix_yaw"])
def test_fast_reference_equals_lstsq(trajectory):
    params = TiltrotorParams()
    eq = hover_equilibrium(params)
    fast = _FastReference(trajectory, params, eq)
    for t in np.linspace(0.0, 60.0, 97):
        np.testing.assert_allclose(fast.vector(t), reference_vector(trajectory, t, params, eq), rtol=1e-12, atol=1e-12)


def test_horizon_cache_equals_direct_evaluation(designs):
    trajectory = Circle()
    eq = hover_equilibrium()
    controller = MpcController(make_mpc(designs[NONINC], NonIncrementalMpcSettings(backend="daqp")),
                               trajectory=trajectory, equilibrium=eq)
    ts, N = 0.012, 5
    for t in [k * ts for k in range(40)] + [0.0071, 1.0003, 0.012 * 7]:
        x_ref, acc = controller._horizon_reference(t, None, None)
        direct = [trajectory.evaluate(t + i * ts) for i in range(N + 1)]
        np.testing.assert_allclose(x_ref, [reference_state(s, eq) for s in direct[1:]], atol=1e-12)
        np.testing.assert_allclose(acc, [s.acceleration for s in direct[:-1]], atol=1e-14)


# ----------------------------------------------------------------------------- integrator option
@pytest.mark.parametrize("plant, field", [
    ({"integrator": "rk4"}, "plant.integrator"),
    ({"fixed_step": 0.005}, "plant.fixed_step"),
    ({"fixed_step": -0.006}, "plant.fixed_step"),
    ({"accuracy": 0.0}, "plant.accuracy"),
    ({"max_step": 0.0}, "plant.max_step"),
])
def test_integrator_option_bad_values_name_the_field(plant, field):
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        scenario_from_dict({"controller": {"kind": "ni_ssmpc"}, "plant": plant})


def _short_run(plant: dict) -> np.ndarray:
    scenario = scenario_from_dict({
        "duration": 2.0, "controller": {"kind": "ni_ssmpc", "qp_solver": "daqp"},
        "trajectory": {"circle": {}}, "initial": {"position": [3.0, 0.0, 1.0]},
        "disturbances": {"steps": [{"dof": "x", "value": 1.0, "time": 0.5}, {"dof": "z", "value": 2.0, "time": 1.01}]},
        "plant": plant,
    })
    result = run_scenario(scenario)
    assert result.status == "ok"
    return result.frame[["x", "y", "z"]].to_numpy()


@pytest.mark.slow
def test_fixed_step_and_default_accuracy_within_a_micrometre_of_a_tight_run():
    tight = _short_run({"accuracy": 1e-7})
    default = _short_run({})
    fixed = _short_run({"fixed_step": 0.006})
    coarse = _short_run({"fixed_step": 0.012, "integrator": "runge_kutta2"})
    assert np.abs(default - tight).max() < 1e-6
    assert np.abs(fixed - tight).max() < 1e-6
    assert np.abs(coarse - tight).max() > 1e-6  # the check can fail: RK2 at t_s does not hold it


def test_shortcut_refuses_a_minimizer_outside_a_bound_or_row_by_a_hair(designs):
    mpc = _mpc(designs, NONINC, {})
    fast = mpc.qp
    x_error, u_r, x_ref, acc, _ = _args(NONINC, {}, _samples(1)[0])
    fast.build(*mpc._fast_inputs(x_error, u_r, x_ref, acc)[:1], None,
               *mpc._fast_inputs(x_error, u_r, x_ref, acc)[1:])
    z_star = -np.linalg.solve(fast.H, fast.g)
    ok, objective, _, violation = fast.solve_unconstrained(1e-6, 1e-6)
    assert ok and violation == 0.0
    np.testing.assert_allclose(fast.z, z_star, atol=1e-12)
    assert objective == pytest.approx(0.5 * z_star @ fast.H @ z_star + fast.g @ z_star, rel=1e-12)
    upper = fast.views["zhi"]
    saved = upper[0]
    upper[0] = z_star[0] - 1e-9  # the box now excludes z* by 1 nm-equivalent
    assert not fast.solve_unconstrained(1e-6, 1e-6)[0]
    upper[0] = saved
    row = int(np.argmin(fast.views["rhi"] - fast.C @ z_star))
    fast.views["rhi"][row] = fast.C[row] @ z_star - 1e-9
    assert not fast.solve_unconstrained(1e-6, 1e-6)[0]


# ----------------------------------------------------------------------------- the fused heading frame
class _NumpyHeadingController(MpcController):
    """The controller update as it was before control/fast_heading.py: control.heading's numpy functions."""

    def _update(self, context, discrete_state):
        from tiltrotor_drake.control import heading
        from tiltrotor_drake.systems.reference import REFERENCE_ACCELERATION, REFERENCE_INPUT, REFERENCE_STATE

        x = self._state_port.Eval(context)
        ref = self._reference_port.Eval(context)
        x_r, u_r, a_r = ref[REFERENCE_STATE], ref[REFERENCE_INPUT], ref[REFERENCE_ACCELERATION]
        memory = context.get_discrete_state(self._memory_index).get_value()
        lay = self.sampled.layout
        xi = memory[lay.integral]
        plan = lay.unpack(memory).plan
        governed, governor = self.governor.step(heading.world_error(x, x_r), memory[lay.governor])
        psi_r = float(x_r[heading.PSI]) + governor[6]
        x_error = np.empty(24)
        x_error[:20] = heading.to_heading_frame(governed, psi_r)
        x_error[20:] = heading.integral_to_heading(xi, psi_r)
        x_ref_world, acc = self._horizon_reference(context.get_time(), x_r, a_r)
        x_ref_world[:, heading.POSITION] += governor[0:3]
        x_ref_world[:, heading.VELOCITY] += governor[3:6]
        x_ref_world[:, heading.PSI] += governor[6]
        x_ref_world[:, heading.PSI + 10] += governor[7]
        x_ref = heading.reference_horizon(x_ref_world, psi_r)
        acc = heading.rotate_xy(acc, -psi_r)
        step = self.mpc.solve(x_error, u_r, x_ref, acc, plan, psi_r)
        new_memory = lay.pack(ControllerMemory(
            heading.integral_to_world(self.mpc.next_integral(x_error, step.u_error), psi_r), step.u_error, step.plan,
            governor))
        discrete_state.get_mutable_vector(self._u_index).SetFromVector(step.u)
        discrete_state.get_mutable_vector(self._memory_index).SetFromVector(new_memory)
        discrete_state.get_mutable_vector(self._log_index).SetFromVector(step.log_vector())
        positions = heading.rotate_xy(x_ref[:, 0:3] + step.predicted_states[:, 0:3], psi_r)
        if not np.isfinite(positions.sum()):
            positions = x_ref_world[:, 0:3]
        discrete_state.get_mutable_vector(self._prediction_index).SetFromVector(positions.reshape(-1))


def test_fused_controller_update_equals_the_numpy_heading_path():
    """A closed loop that binds the governor (3 m off the path) along a helix whose heading
    passes ±π (face_velocity), through the fused kernels and through control.heading's numpy."""
    from tiltrotor_drake.control.heading import ReferenceGovernor

    scenario = chapter5_scenario("ni_ssmpc", duration=1.5)
    scenario.controller.qp_solver = "daqp"
    scenario.initial.position = [3.0, -1.0, 0.7]
    design = MakeNominalDesign(closed_loop_config(scenario))
    trajectory = Helix(radius=1.5, period=2.0, face_velocity=True)  # ψ_r = ωt + π/2 wraps at t = 0.5 s
    mpc_design = build_design(NONINC, design.params, model=design.error_model)
    settings = NonIncrementalMpcSettings(backend="daqp")
    governor = ReferenceGovernor(position=0.3, velocity=0.5, heading=0.3, sample_time=0.012)
    frames = []
    for cls in (MpcController, _NumpyHeadingController):
        controller = cls(make_mpc(mpc_design, settings), initial_input=design.equilibrium.u, trajectory=trajectory,
                         equilibrium=design.equilibrium, governor=governor)
        loop = MakeClosedLoopDiagram(closed_loop_config(scenario), design=design, controller=controller,
                                     trajectory=trajectory)
        simulator = Simulator(loop.diagram)
        root = simulator.get_mutable_context()
        SetInitialConditions(closed_loop_config(scenario), loop, root)
        simulator.AdvanceTo(scenario.duration)
        frames.append(loop.frame(root))
        memory = controller.GetMyContextFromRoot(root).get_discrete_state(controller._memory_index).get_value()
        if cls is MpcController:  # the governor was holding an offset: its path was exercised
            assert np.abs(memory[-8:]).max() > 0.1
            assert controller.sampled.kernel is not None  # the one-call sample ran
    fused, ref = frames
    assert len(fused) == len(ref) > 100
    for column in fused.columns:
        if column == "solve_time_s":
            continue
        np.testing.assert_allclose(fused[column], ref[column], atol=1e-9, rtol=0, err_msg=column)


def test_fused_heading_kernels_equal_control_heading_on_random_samples():
    from tiltrotor_drake.control import fast_heading, heading
    from tiltrotor_drake.control.heading import ReferenceGovernor

    rng = np.random.default_rng(11)
    bounded = ReferenceGovernor(position=0.2, velocity=0.3, heading=0.25)
    for k in range(200):
        governor = bounded if k % 3 else ReferenceGovernor()
        x, x_r = rng.standard_normal(20), rng.standard_normal(20)
        x[3:10] += rng.choice([-7.0, 0.0, 7.0], 7)  # angle errors outside (−π, π]
        x_r[5] = rng.uniform(-4.0, 4.0)
        xi, g = rng.standard_normal(4), 0.3 * rng.standard_normal(8)
        states, accs = rng.standard_normal((5, 20)), rng.standard_normal((5 if k % 2 else 1, 3))
        states[:, 5] += rng.uniform(-6.0, 6.0, 5)
        x_error, x_ref, acc, d, psi_r = fast_heading.prepare(x, x_r, xi, g, fast_heading.governor_vector(governor),
                                                             states, accs)
        governed, d_ref = governor.step(heading.world_error(x, x_r), g)
        psi_ref = x_r[5] + d_ref[6]
        world = states.copy()
        world[:, 0:3] += d_ref[0:3]
        world[:, 10:13] += d_ref[3:6]
        world[:, 5] += d_ref[6]
        world[:, 15] += d_ref[7]
        np.testing.assert_allclose(d, d_ref, atol=1e-12, rtol=0)
        assert abs(psi_r - psi_ref) <= 1e-12
        np.testing.assert_allclose(x_error[:20], heading.to_heading_frame(governed, psi_ref), atol=1e-12, rtol=0)
        np.testing.assert_allclose(x_error[20:], heading.integral_to_heading(xi, psi_ref), atol=1e-12, rtol=0)
        np.testing.assert_allclose(x_ref, heading.reference_horizon(world, psi_ref), atol=1e-12, rtol=0)
        np.testing.assert_allclose(acc, heading.rotate_xy(accs, -psi_ref), atol=1e-12, rtol=0)
        xi_h, predicted = rng.standard_normal(4), rng.standard_normal((5, 24))
        xi_w, positions, finite = fast_heading.finish(xi_h, x_ref, predicted, psi_r)
        np.testing.assert_allclose(xi_w, heading.integral_to_world(xi_h, psi_ref), atol=1e-12, rtol=0)
        np.testing.assert_allclose(positions, heading.rotate_xy(x_ref[:, 0:3] + predicted[:, 0:3], psi_ref).ravel(),
                                   atol=1e-12, rtol=0)
        assert finite
    predicted[2, 1] = np.nan
    assert not fast_heading.finish(xi_h, x_ref, predicted, psi_r)[2]


def test_checked_kernel_equals_the_generic_model_and_flags_non_finite_values():
    from tiltrotor_drake.model import dynamics
    from tiltrotor_drake.model.kernel import float_kernel

    kernel = float_kernel()
    params = TiltrotorParams()
    p, mu = np.asarray(params.as_vector(), dtype=float), np.asarray(params.friction, dtype=float)
    eq = hover_equilibrium(params)
    rng = np.random.default_rng(2)
    out = np.empty(20)
    for _ in range(20):
        x = eq.state((0.0, 0.0, 1.0)) + 0.1 * rng.standard_normal(20)
        u, f = eq.u + rng.standard_normal(4), rng.standard_normal(10)
        assert kernel.checked_state_derivative(x, u, f, p, mu, out) == 0
        np.testing.assert_allclose(out, dynamics.state_derivative(x, u, params, f), atol=1e-9, rtol=1e-9)
    for bad in ("x", "u", "f"):
        args = {"x": x.copy(), "u": u.copy(), "f": f.copy()}
        args[bad][1] = np.inf if bad == "u" else np.nan
        out[:] = 7.0
        assert kernel.checked_state_derivative(args["x"], args["u"], args["f"], p, mu, out) == 1
        assert np.all(out == 7.0)  # untouched
    huge = f.copy()
    huge[3] = 1e308  # finite input, non-finite derivative
    assert kernel.checked_state_derivative(x, u, huge * 1.0, p, mu, out) in (0, 2)
    big = np.full(10, 1e308)  # the sum overflows although every entry is finite: the slow path decides
    assert kernel.checked_state_derivative(x, u, big, p, mu, out) == 1
    indefinite = p.copy()
    indefinite[0:4] = -indefinite[0:4]  # negative masses: M is not positive definite, every input finite
    assert kernel.checked_state_derivative(x, u, f, indefinite, mu, out) == 3
    with pytest.raises(ValueError, match="not positive definite"):
        kernel.state_derivative(x, u, f, indefinite, mu)


def test_nominal_design_is_built_once_per_parameters_and_read_only():
    from tiltrotor_drake.control.design import NominalDesign

    params = TiltrotorParams()
    a, b = NominalDesign.cached(params, 0.012), NominalDesign.cached(TiltrotorParams(), 0.012)
    assert a is b
    assert NominalDesign.cached(params.replace(m1=params.m1 * 1.1), 0.012) is not a
    assert NominalDesign.cached(params, 0.01) is not a
    fresh = NominalDesign.build(params, 0.012)
    np.testing.assert_array_equal(a.weights.sigma_rho, fresh.weights.sigma_rho)
    shared = a.mpc_design(NONINC)
    with pytest.raises(ValueError, match="read-only"):
        shared.A_basis[0, 0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        a.error_model.affine.A0[0, 0] = 1.0
    np.testing.assert_array_equal(shared.terminal_weight, fresh.mpc_design(NONINC).terminal_weight)


def _numpy_lqr_update(self, context, discrete_state):
    """LqrControllerSystem._update as it was before control/fast_heading.py (control.heading's numpy)."""
    from tiltrotor_drake.control import heading

    x = self._state.Eval(context)
    x_r, u_r, acc = split_reference(self._reference.Eval(context))
    xi = context.get_discrete_state(self._xi_index).get_value()
    governed, governor = self.governor.step(heading.world_error(x, x_r),
                                            context.get_discrete_state(self._governor_index).get_value())
    psi_r = float(x_r[heading.PSI]) + governor[6]
    err = heading.to_heading_frame(governed, psi_r)
    x_aug = np.concatenate([err, heading.integral_to_heading(xi, psi_r)])
    u = u_r + self.controller.compute(x_aug, heading.rotate_xy(acc, -psi_r))
    discrete_state.get_mutable_vector(self._xi_index).SetFromVector(
        xi + self.sample_time * heading.integral_to_world(err[self._integrated], psi_r))
    discrete_state.get_mutable_vector(self._u_index).SetFromVector(u)
    discrete_state.get_mutable_vector(self._governor_index).SetFromVector(governor)


def test_fused_lqr_update_equals_the_numpy_heading_path(monkeypatch):
    """The LQR from q(0) = [3, 0, 1] (the governor binds) along a helix turning its heading past ±π."""
    from tiltrotor_drake.systems.controllers import LqrControllerSystem

    scenario = scenario_from_dict(chapter5_scenario("lqr", duration=1.5).to_dict(),
                                  ["trajectory.circle=null", "trajectory.helix.period=2.0",
                                   "trajectory.helix.face_velocity=true"])
    fused = run_scenario(scenario).frame
    monkeypatch.setattr(LqrControllerSystem, "_update", _numpy_lqr_update)
    ref = run_scenario(scenario).frame
    assert len(fused) == len(ref) > 40
    assert fused["psi_ref"].max() > np.pi  # the reference heading passed π
    for column in fused.columns:
        np.testing.assert_allclose(fused[column], ref[column], atol=1e-9, rtol=0, err_msg=column)
