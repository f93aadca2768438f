"""Targeted regression tests for slips in the closed loop's wiring and its sampled controllers: what the onboard
estimator is fed when the saturation clips, how the estimator system uses that input, and the MPC system's plan
age and shift limit over several failing samples.

Expectations are independent computations: the saturation's clip of the delivered command by numpy, the
estimator's math module replayed by hand, and the shifted plan's inputs from the plan's own moves with the
last move held (docs/dissertation.md: "with M < N the last decision variable is held to the end of the
horizon", the increment for I-SSMPC).
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from tiltrotor_drake.control.mpc import LOG_FIELDS, FallbackLevel
from tiltrotor_drake.control.qp import QpBackend, QpResult, QpStatus
from tiltrotor_drake.experiments.diagram_config import closed_loop_config
from tiltrotor_drake.experiments.scenarios import scenario_from_dict
from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.systems.closed_loop import MakeClosedLoopDiagram, SetInitialConditions

# ----------------------------------------------------------------------------- the estimator's input
LOWER = np.array([9.5, 9.5, -0.05, -0.05])
UPPER = np.array([11.0, 11.0, 0.05, 0.05])
#: Bounds tight around hover (10.28 N, 0 N·m), an offset start and two opposite z steps: the command leaves
#: the box; the control link loses packets, so that what the plant gets is not what the controller sends.
CLIPPING = {
    "duration": 0.8, "actuators": {"thrust_min": 9.5, "thrust_max": 11.0, "torque_max": 0.05},
    "trajectory": {"hover": {"position": [0, 0, 1]}},
    "initial": {"position": [0.4, -0.3, 0.8], "at_equilibrium": True, "load_offset": [0.1, -0.1]},
    "disturbances": {"steps": [{"dof": "z", "value": -4.0, "time": 0.2}, {"dof": "z", "value": 14.0, "time": 0.5}]},
    "sensors": {"enabled": True},
    "link": {"enabled": True, "directions": "control", "loss_probability": 0.3},
}


def test_the_onboard_estimator_is_fed_the_clipped_input_the_plant_gets():
    config = closed_loop_config(scenario_from_dict(CLIPPING))
    loop = MakeClosedLoopDiagram(config)
    simulator = Simulator(loop.diagram)
    root = simulator.get_mutable_context()
    SetInitialConditions(config, loop, root)
    simulator.Initialize()
    estimator, link = loop.systems["estimator"], loop.systems["control_link"]

    def value(system, port):
        return port.Eval(system.GetMyContextFromRoot(root)).copy()

    clipped = lost = 0
    times = np.arange(0.0, 0.8, 0.0047)  # on and between the samples
    for t in times:
        simulator.AdvanceTo(t)
        fed = value(estimator, estimator.GetInputPort("control"))
        applied = value(loop.plant, loop.plant.GetInputPort("control"))
        delivered = value(link, link.GetOutputPort("output"))
        sent = value(loop.controller, loop.controller.GetOutputPort("control"))
        np.testing.assert_array_equal(applied, np.clip(delivered, LOWER, UPPER), err_msg=f"t = {t}")
        np.testing.assert_array_equal(fed, applied, err_msg=f"t = {t}")
        clipped += bool(np.abs(delivered - applied).max() > 1e-3)
        lost += bool(np.abs(delivered - sent).max() > 1e-3)
    assert clipped > len(times) // 2 and lost > 10, (clipped, lost)  # the test really clips and loses packets


def test_the_estimator_system_steps_its_math_with_the_input_on_its_control_port():
    """The system's estimate after each update is StateEstimator.step with the input on its ``control`` port
    (replayed here); between camera frames that input drives the predicted load, so another input gives
    another estimate."""
    from tiltrotor_drake.sensing.estimation import Measurements
    from tiltrotor_drake.sensing.sensors import next_sample, sample_generator
    from tiltrotor_drake.systems.estimators import StateEstimatorSystem
    from tiltrotor_drake.systems.sensor_loop import make_estimator, sensor_models

    loop = closed_loop_config(scenario_from_dict({"sensors": {"enabled": True}})).sensor_loop
    eq = hover_equilibrium()
    math_ = make_estimator(loop.sensors, loop.estimator, eq)
    x = eq.state([0.1, -0.2, 1.0])
    meas = {name: np.append(next_sample(m, x, None, sample_generator(2, m.kind, 0), m.biases(2)), 0.0)
            for name, m in sensor_models(loop.sensors).items()}
    estimates = {}
    for label, u in (("clipped", np.array([11.0, 9.5, 0.05, -0.05])), ("hover", eq.u.copy())):
        system = StateEstimatorSystem(math_)
        context = system.CreateDefaultContext()
        for name, y in meas.items():
            system.GetInputPort(name).FixValue(context, y)
        system.GetInputPort("control").FixValue(context, u)
        memory = math_.initial_memory()
        for k in range(6):
            t = k * system.period
            context.SetTime(t)
            memory = math_.step(memory, Measurements(**meas), u, t)
            np.testing.assert_array_equal(system.get_state_estimate_output_port().Eval(context),
                                          math_.estimate(memory), err_msg=f"{label}, update {k}")
            context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context).value(0))
        estimates[label] = math_.estimate(memory)
    assert np.abs(estimates["clipped"] - estimates["hover"]).max() > 1e-6


# ----------------------------------------------------------------------------- plan age and shift limit
class _Failing:
    """A QP solver that always fails (drives the fallback ladder past the soft QP)."""

    backend = QpBackend.DAQP

    def solve(self, data):
        return QpResult(np.full(data.n_var, np.nan), QpStatus.NUMERICAL_ERROR, self.backend, 0, 0.0,
                        float("nan"), 0, float("inf"), "stub: forced failure")


LEVEL = LOG_FIELDS.index("fallback_level")


def _controller(kind: str, horizon: int, shifts: int | None = None):
    """The scenario's MPC system of ``kind`` at horizon N = ``horizon`` (its max_plan_shifts ``shifts``, default
    N − 1) and the loop's reference source."""
    from tiltrotor_drake.control.mpc import make_mpc
    from tiltrotor_drake.systems.mpc_controller import MpcController

    scenario = scenario_from_dict({"controller": {"kind": kind, "qp_solver": "daqp", "horizon": horizon},
                                   "trajectory": {"hover": {"position": [0, 0, 1]}}})
    loop = MakeClosedLoopDiagram(closed_loop_config(scenario))
    system = loop.controller
    if shifts is not None:
        mpc = make_mpc(system.mpc.design, system.mpc.settings.replace(max_plan_shifts=shifts))
        system = MpcController(mpc, initial_input=hover_equilibrium().u, reference_grid=loop.reference.grid)
    return system, loop.reference


def _samples(kind: str, horizon: int, failing: range, n: int, shifts: int | None = None):
    """n samples of the MPC system at a fixed state 5 cm off the hover, its QPs failing on the ``failing``
    samples: (the system, levels, applied inputs, memory after each sample)."""
    system, reference = _controller(kind, horizon, shifts)
    mpc = system.mpc
    hard, soft = mpc._hard, mpc._soft
    eq = hover_equilibrium()
    x = eq.state([0.05, -0.03, 1.02])
    context = system.CreateDefaultContext()
    ref_context = reference.CreateDefaultContext()
    system.get_state_input_port().FixValue(context, x)
    levels, inputs, memories = [], [], []
    for k in range(n):
        t = k * mpc.settings.sample_time
        ref_context.SetTime(t)
        system.get_reference_input_port().FixValue(context, reference.GetOutputPort("reference").Eval(ref_context))
        context.SetTime(t)
        if k in failing:
            mpc._hard = mpc._soft = _Failing()
        state = system.EvalUniquePeriodicDiscreteUpdate(context)
        mpc._hard, mpc._soft = hard, soft
        context.SetDiscreteState(state)
        levels.append(int(context.get_discrete_state(2).get_value()[LEVEL]))
        inputs.append(system.get_control_output_port().Eval(context).copy())
        memories.append(context.get_discrete_state(1).get_value().copy())
    return system, levels, np.array(inputs), memories


@pytest.mark.parametrize("kind, horizon", [("ni_ssmpc", 5), ("i_ssmpc", 5), ("ni_ssmpc", 3), ("i_ssmpc", 2)])
def test_a_plan_is_shifted_for_at_most_n_minus_1_failing_samples_then_the_lqr(kind, horizon):
    fail = range(1, horizon + 2)  # N + 1 failing samples in a row, then a working solver again
    system, levels, inputs, memories = _samples(kind, horizon, fail, horizon + 3)
    mpc, lay = system.mpc, system.sampled.layout
    shifts = horizon - 1  # max_plan_shifts: N − 1 by default
    assert mpc.settings.max_plan_shifts == shifts
    expected = ([FallbackLevel.HARD_QP] + [FallbackLevel.SHIFTED_PLAN] * shifts + [FallbackLevel.LQR] * 2
                + [FallbackLevel.HARD_QP])
    assert levels == [int(v) for v in expected]
    # the plan's age counts the samples since it was made; no plan is kept once the LQR took over
    for k in range(shifts + 1):
        assert memories[k][lay.valid] == 1.0 and memories[k][lay.age] == k, k
    assert memories[shifts + 1][lay.valid] == 0.0 and memories[shifts + 2][lay.valid] == 0.0
    assert memories[-1][lay.valid] == 1.0 and memories[-1][lay.age] == 0
    # the shifted samples apply the plan of sample 0: ũ(k+a|k), its last move held (the increment for I-SSMPC)
    M = mpc.M
    moves = memories[0][lay.plan].reshape(M, 4)
    u_r = hover_equilibrium().u
    u_error = inputs[0] - u_r
    assert np.abs(moves).max() > 1e-4  # the plan moves
    for a in range(1, shifts + 1):
        move = moves[min(a, M - 1)]
        u_error = u_error + move if kind == "i_ssmpc" else move
        np.testing.assert_allclose(inputs[a], u_r + u_error, rtol=0, atol=1e-12, err_msg=f"age {a}")


@pytest.mark.parametrize("shifts", [0, 1, 6])
def test_the_shift_limit_is_the_number_of_consecutive_shifted_samples(shifts):
    """max_plan_shifts = s: s shifted samples, then the LQR (s = 0: straight to the LQR; s ≥ N: the held last
    move keeps being applied)."""
    system, levels, _, memories = _samples("ni_ssmpc", 5, range(1, 10), 10, shifts)
    assert system.mpc.settings.max_plan_shifts == shifts
    assert levels == [0] + [int(FallbackLevel.SHIFTED_PLAN)] * shifts + [int(FallbackLevel.LQR)] * (9 - shifts)
    lay = system.sampled.layout
    assert [int(m[lay.age]) for m in memories[:shifts + 1]] == list(range(shifts + 1))
