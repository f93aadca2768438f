"""The MPC's constraints as data (control/formulation.py) and the one builder that compiles them.

The builder (control/qp_kernels.py through FastQp) is checked against the numpy oracle of
tests/mpc_oracle.py on random samples for every kind of block; each kind of block is then checked
by what it does to the solution (a bound the plan must meet), and the declared data by its errors.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.mpc_oracle import oracle_qp
from tiltrotor_drake.control.constraints import Arena, StateBox
from tiltrotor_drake.control.formulation import InputConstraint, StateConstraint, table3_constraints, unit_rows
from tiltrotor_drake.control.memory import ControllerMemory, MemoryLayout
from tiltrotor_drake.control.mpc import (
    MPC_KINDS,
    ControllerKind,
    FallbackLevel,
    IncrementalMpcSettings,
    NonIncrementalMpcSettings,
    Plan,
    build_design,
    make_mpc,
)

INC, NONINC = ControllerKind.I_SSMPC, ControllerKind.NI_SSMPC
HOVER_U = np.array([10.28, 10.26, 0.0, 0.0])


@pytest.fixture(scope="module")
def designs():
    return {kind: build_design(kind) for kind in MPC_KINDS}


def _mpc(designs, kind, **changes):
    base = IncrementalMpcSettings() if kind is INC else NonIncrementalMpcSettings()
    return make_mpc(designs[kind], base.replace(backend="daqp", **changes))


def _solve(mpc, x_error, u_prev=None, x_ref=None, acc=(0.0, 0.0, 0.0), heading=0.0):
    x_ref = np.zeros(20) if x_ref is None else x_ref
    if mpc.kind is INC:
        return mpc.solve(x_error, np.zeros(4) if u_prev is None else u_prev, HOVER_U, x_ref, acc, heading=heading)
    return mpc.solve(x_error, HOVER_U, x_ref, acc, heading=heading, u_error_prev=u_prev)


VERTICAL_SPEED = StateConstraint("vertical_speed", unit_rows([12]), [-0.05], [0.05])
CASES = [
    ("table 3", {}),
    ("integral rows", {"integral_limit": "qp_rows"}),
    ("tail", {"constraint_horizon": 3}),
    ("time varying", {"prediction": "time_varying"}),
    ("M = 3", {"control_horizon": 3}),
    ("vertical speed and increments", {"constraints": (VERTICAL_SPEED, InputConstraint("rate", [-0.5] * 4, [0.5] * 4,
                                                                                        increment=True))}),
    ("literal box", {"box_relaxation": "none"}),
    ("narrow arena", {"arena": Arena(x=(-1.0, 1.0), y=(-0.5, 0.7), z=(0.2, 3.0))}),
    ("no input box", {"input_constraints": False}),
]


@pytest.mark.parametrize("kind", MPC_KINDS, ids=["I", "NI"])
@pytest.mark.parametrize("name, changes", CASES, ids=[c[0] for c in CASES])
def test_builder_equals_the_numpy_oracle(designs, kind, name, changes):
    """H, g, c, P, f, every row and bound of the builder's QP equal the oracle's, at random headings."""
    mpc = _mpc(designs, kind, **changes)
    rng = np.random.default_rng(abs(hash((kind.value, name))) % 2**32)
    for _ in range(6):
        args = (rng.normal(0, 0.2, 24), HOVER_U + rng.normal(0, 0.1, 4), rng.normal(0, 0.5, (mpc.N, 20)),
                rng.normal(0, 0.3, (mpc.N, 3)), rng.normal(0, 0.3, 4) if kind is INC else None,
                rng.uniform(-math.pi, math.pi))
        built, P, f, c = mpc.qp_data(*args)
        want, P0, f0, c0 = oracle_qp(mpc, *args)
        for got, ref in ((built.H, want.H), (built.g, want.g), (P, P0), (f, f0), (built.C, want.C),
                         (built.c_lower, want.c_lower), (built.c_upper, want.c_upper)):
            assert got.shape == ref.shape
            np.testing.assert_allclose(got, ref, rtol=1e-11, atol=1e-11)
        assert c == pytest.approx(c0, rel=1e-11, abs=1e-12)
        assert (built.z_lower is None) == (want.z_lower is None)
        if want.z_lower is not None:
            np.testing.assert_allclose(built.z_lower, want.z_lower, rtol=1e-13, atol=1e-13)
            np.testing.assert_allclose(built.z_upper, want.z_upper, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("kind", MPC_KINDS, ids=["I", "NI"])
def test_a_vertical_speed_block_bounds_the_predicted_climb(designs, kind):
    """The worked example of the docs: 0.3 m below the reference, the MPC plans a climb faster than 0.05 m/s
    within its horizon; with the block every predicted ż stays within ±0.05 m/s. Alone it is met by the hard QP;
    beside Table 3 (whose rows the fallback's plan violates are widened to that plan) by the soft QP."""
    x_error = np.zeros(24)
    x_error[2] = -0.3
    free = _solve(_mpc(designs, kind), x_error)
    assert free.level is FallbackLevel.HARD_QP and np.abs(free.predicted_states[:, 12]).max() > 0.3
    alone = _solve(_mpc(designs, kind, state_constraints=False, constraints=(VERTICAL_SPEED,)), x_error)
    assert alone.level is FallbackLevel.HARD_QP
    assert np.abs(alone.predicted_states[:, 12]).max() <= 0.05 + 1e-9
    beside = _solve(_mpc(designs, kind, constraints=(VERTICAL_SPEED,)), x_error)
    assert beside.level in (FallbackLevel.HARD_QP, FallbackLevel.SOFT_QP)
    assert np.abs(beside.predicted_states[:, 12]).max() <= 0.05 + 1e-6


@pytest.mark.parametrize("kind", MPC_KINDS, ids=["I", "NI"])
def test_an_input_increment_block_bounds_every_move(designs, kind):
    """|Δũ| ≤ 0.02 N (N·m) on every move: the first one against ũ(k−1), the next ones against each other
    (Table 3's box left out: a 60 ms horizon with such slow inputs cannot meet it from this error)."""
    limit = 0.02
    mpc = _mpc(designs, kind, control_horizon=3, state_constraints=False,
               constraints=(InputConstraint("rate", [-limit] * 4, [limit] * 4, increment=True),))
    x_error = np.zeros(24)
    x_error[0], x_error[2] = 0.3, -0.2
    u_prev = np.array([0.1, -0.1, 0.01, 0.0])
    step = _solve(mpc, x_error, u_prev)
    assert step.level is FallbackLevel.HARD_QP
    moves = step.plan.moves
    if kind is INC:  # the moves are the increments Δũ
        deltas = moves
    else:  # the moves are ũ(k…k+M−1), the first against the ũ(k−1) the sampled controller keeps
        deltas = np.diff(np.vstack([u_prev, moves]), axis=0)
    assert np.abs(deltas).max() <= limit + 1e-9
    assert np.abs(deltas).max() > 0.5 * limit  # the block binds


@pytest.mark.parametrize("psi", [0.0, math.pi / 2, 2.5, -math.pi])
@pytest.mark.parametrize("kind", MPC_KINDS, ids=["I", "NI"])
def test_the_arena_bounds_the_world_position_at_any_heading(designs, kind, psi):
    """On the reference at world (0.5, 0, 1) m, facing ψ_r: an arena x ≤ 0.3 m is violated on every predicted sample
    (a 60 ms horizon cannot move the vehicle 0.2 m), so the x rows, and only they, are widened to the fallback's plan,
    whatever the heading the errors are given in; with x ≤ 0.6 m nothing is relaxed. Read in the heading frame
    (x' = 0, y' = −0.5 m at ψ_r = π/2) the same box would have held."""
    c, s = math.cos(-psi), math.sin(-psi)
    x_ref = np.zeros(20)
    x_ref[0:3] = [c * 0.5, s * 0.5, 1.0]  # the world reference position in the heading frame: R_z(−ψ_r)·p
    x_ref[5] = 0.0  # the heading error frame: ψ − ψ_r
    tight = _solve(_mpc(designs, kind, arena=Arena(x=(-4.0, 0.3))), np.zeros(24), x_ref=x_ref, heading=psi)
    wide = _solve(_mpc(designs, kind, arena=Arena(x=(-4.0, 0.6))), np.zeros(24), x_ref=x_ref, heading=psi)
    assert tight.level is FallbackLevel.HARD_QP and wide.level is FallbackLevel.HARD_QP
    assert tight.relaxed_rows == 5  # the x row of each of the N = 5 predicted samples
    assert wide.relaxed_rows == 0


def test_a_row_the_fallback_plan_violates_is_counted_as_relaxed(designs):
    """6.5 m above the ground under a 5.5 m ceiling: every z row is violated by the fallback's plan too; the rows
    are widened to it and the step says how many."""
    mpc = _mpc(designs, NONINC)
    x_ref = np.zeros(20)
    x_ref[2] = 6.5
    step = _solve(mpc, np.zeros(24), x_ref=x_ref)
    assert step.level is FallbackLevel.HARD_QP
    assert step.relaxed_rows == mpc.N  # the z row of each predicted sample
    assert step.log_vector()[-1] == mpc.N
    raised = _solve(_mpc(designs, NONINC, arena=Arena(z=(0.0, 8.0))), np.zeros(24), x_ref=x_ref)
    assert raised.relaxed_rows == 0


def test_table3_blocks_are_the_dissertations_box():
    blocks = table3_constraints(Arena(), StateBox(), integral_rows=True)
    assert [b.name for b in blocks] == ["arena", "state_box", "integral"]
    assert blocks[0].world_frame and not blocks[1].world_frame and not blocks[2].absolute
    np.testing.assert_array_equal(blocks[0].lower, [-4.0, -4.0, 0.0])
    np.testing.assert_array_equal(blocks[0].upper, [4.0, 4.0, 5.5])
    np.testing.assert_allclose(blocks[1].upper[:7], math.radians(30.0), atol=1e-4)  # φ, θ, ψ − ψ_r, α, γ
    np.testing.assert_array_equal(blocks[1].upper[7:], 3.0)  # ẋ, ẏ, ż, the 7 angular rates
    np.testing.assert_array_equal(blocks[2].upper, 0.5)
    np.testing.assert_array_equal(np.vstack([b.selector for b in blocks]), np.eye(24)[:24])
    assert len(table3_constraints(Arena(), StateBox(), integral_rows=False)) == 2


@pytest.mark.parametrize("make, match", [
    (lambda: StateConstraint("s", np.zeros((1, 20)), [0.0], [1.0]), "s.selector"),
    (lambda: StateConstraint("s", unit_rows([12]), [1.0], [0.0]), r"s.lower\[0\] = 1.0 exceeds"),
    (lambda: StateConstraint("s", unit_rows([12]), [math.nan], [0.0]), "s.lower"),
    (lambda: StateConstraint("s", unit_rows([12, 13]), [0.0], [1.0]), "s.lower must have 2"),
    (lambda: StateConstraint("s", unit_rows([12]), [0.0], [1.0], penalty=-1.0), "s.penalty"),
    (lambda: StateConstraint("s", unit_rows([12]), [0.0], [1.0], world_frame="yes"), "s.world_frame"),
    (lambda: InputConstraint("i", [0.0] * 3, [1.0] * 4), "i.lower must have 4"),
    (lambda: InputConstraint("i", [2.0] * 4, [1.0] * 4), "i.lower"),
    (lambda: Arena(x=(1.0, -1.0)), "arena.x"),
    (lambda: Arena(z="high"), "arena.z"),
    (lambda: StateBox(angle=0.0), "state_box.angle"),
    (lambda: NonIncrementalMpcSettings(constraints=("vz",)), "constraints"),
])
def test_bad_blocks_raise_naming_the_field(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_memory_record_round_trips_through_its_layout():
    layout = MemoryLayout(control_horizon=2)
    assert layout.size == 4 + 4 + 8 + 2 + 8
    memory = ControllerMemory(np.arange(4.0), np.arange(4.0) + 10, Plan(np.arange(8.0).reshape(2, 4), 3),
                              np.arange(8.0) + 20)
    vector = layout.pack(memory)
    back = layout.unpack(vector)
    np.testing.assert_array_equal(back.integral, memory.integral)
    np.testing.assert_array_equal(back.u_error, memory.u_error)
    np.testing.assert_array_equal(back.plan.moves, memory.plan.moves)
    assert back.plan.age == 3
    np.testing.assert_array_equal(back.governor, memory.governor)
    assert layout.unpack(layout.pack(ControllerMemory(np.zeros(4), np.zeros(4), None, np.zeros(8)))).plan is None
    with pytest.raises(ValueError, match="26 entries"):
        layout.unpack(np.zeros(5))


def test_a_widened_row_takes_in_the_reference_when_the_box_excludes_it(designs):
    """On the reference at 6.5 m under a 5.5 m ceiling, 2 cm below it: every z row is violated by any plan and is
    widened to the fallback's plan and to the reference, so the MPC climbs back as it would without the ceiling
    (held to the fallback's held plan, it would climb only as that plan predicts)."""
    x_ref = np.zeros(20)
    x_ref[2] = 6.5
    x_error = np.zeros(24)
    x_error[2] = -0.02
    ceiling = _solve(_mpc(designs, NONINC), x_error, x_ref=x_ref)
    raised = _solve(_mpc(designs, NONINC, arena=Arena(z=(0.0, 8.0))), x_error, x_ref=x_ref)
    assert ceiling.relaxed_rows == 5 and raised.relaxed_rows == 0
    np.testing.assert_allclose(ceiling.u, raised.u, atol=1e-9)


@pytest.mark.parametrize("kind", ["ni_ssmpc", "i_ssmpc"])
def test_a_hover_above_the_ceiling_is_flown_as_well_as_by_the_lqr(kind):
    """diagrams/hover_high.yaml (6.5 m, 1 N gust) on Table 3's 5.5 m ceiling, the arena given to the controller
    directly (a scenario is refused at load): every sample relaxes the z rows, and the MPC's position RMSE is within
    10 % of the LQR's on the same loop (before the rows took in the reference, NI-SSMPC sagged 8 cm: 1.7×)."""
    import dataclasses

    from pydrake.systems.analysis import Simulator

    from tiltrotor_drake.experiments.diagram_config import closed_loop_config
    from tiltrotor_drake.experiments.scenarios import load_scenario
    from tiltrotor_drake.systems.closed_loop import MakeClosedLoopDiagram, SetInitialConditions

    def fly(controller_kind):
        scenario = load_scenario("diagrams/hover_high.yaml", [f"controller.kind={controller_kind}",
                                                              "controller.qp_solver=daqp", "duration=5.0"])
        config = closed_loop_config(scenario)
        config = dataclasses.replace(config, controller=dataclasses.replace(config.controller, arena=Arena()))
        loop = MakeClosedLoopDiagram(config)
        simulator = Simulator(loop.diagram)
        SetInitialConditions(config, loop, simulator.get_mutable_context())
        simulator.AdvanceTo(scenario.duration)
        frame = loop.frame(simulator.get_context())
        rmse = float(np.sqrt(sum(np.mean((frame[a] - frame[f"{a}_ref"]) ** 2) for a in "xyz")))
        return rmse, frame

    lqr, _ = fly("lqr")
    mpc, frame = fly(kind)
    assert (frame["relaxed_rows"].iloc[1:] > 0).all()
    assert mpc <= 1.1 * lqr, (mpc, lqr)
