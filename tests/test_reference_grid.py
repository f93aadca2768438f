"""The reference on the sample grid: ``evaluate_many`` against ``evaluate``, ReferenceGrid rows against the
per-call reference vector, ReferenceSource's grid and off-grid paths, and the MPC horizon from the grid."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tiltrotor_drake.model.equilibrium import hover_equilibrium, reference_state
from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.model.reference_grid import REFERENCE_INPUT, ReferenceGrid
from tiltrotor_drake.model.trajectories import (
    Circle,
    Helix,
    Hover,
    Lemniscate,
    TrajectorySample,
    Waypoints,
    evaluate_many,
    sample_trajectory,
)
from tiltrotor_drake.systems.reference import REFERENCE_SIZE, ReferenceSource, _FastReference, reference_vector

TS = 0.012
PARAMS = TiltrotorParams()
EQ = hover_equilibrium(PARAMS)
FIELDS = ("position", "velocity", "acceleration", "yaw", "yaw_rate", "yaw_acceleration")


class EvaluateOnly:
    """A user trajectory with ``evaluate`` alone (the Trajectory protocol): a slow climb with a turning yaw."""

    def __init__(self) -> None:
        self.calls = 0

    def evaluate(self, t: float) -> TrajectorySample:
        self.calls += 1
        pos = np.array([0.3 * t, -0.1 * t * t, 1.0 + math.sin(t)])
        vel = np.array([0.3, -0.2 * t, math.cos(t)])
        acc = np.array([0.0, -0.2, -math.sin(t)])
        return TrajectorySample(pos, vel, acc, 0.2 * math.sin(0.5 * t), 0.1 * math.cos(0.5 * t), -0.05 * math.sin(0.5 * t))


def _waypoints() -> Waypoints:
    # segment boundaries on grid points (50·t_s, 50·t_s + 30·t_s) and a yaw that accelerates
    return Waypoints(points=((0.0, 0.0, 1.0), (1.0, -0.5, 1.5), (1.0, 1.0, 1.0)), durations=(50 * TS, 30 * TS),
                     yaws=(0.0, 1.2, -0.4))


TRAJECTORIES = {
    "hover": Hover((0.5, -1.0, 2.0), yaw=0.3),
    "circle": Circle(radius=3.0, period=10.0, yaw=0.2),
    "helix": Helix(radius=1.5, period=8.0),
    "helix-facing-velocity": Helix(radius=1.5, period=8.0, face_velocity=True),
    "lemniscate": Lemniscate(period=12.0, yaw=-0.4),
    "waypoints": _waypoints(),
    "waypoints-no-yaw": Waypoints(),
    "evaluate-only": EvaluateOnly(),
}


def _times(trajectory) -> np.ndarray:
    t = [-0.5, 0.0, 0.3, 1.7, 12.5, 99.99, 1234.5]
    if isinstance(trajectory, Waypoints):
        for b in np.cumsum((0.0,) + trajectory.durations):
            t += [b - 1e-12, b, b + 1e-12, np.nextafter(b, -np.inf), np.nextafter(b, np.inf)]
    return np.array(t)


@pytest.mark.parametrize("name", TRAJECTORIES)
def test_evaluate_many_equals_evaluate(name):
    """numpy's cos/sin/pow against math's differ by an ulp at most: 1e-14 absolute and relative."""
    trajectory = TRAJECTORIES[name]
    times = _times(trajectory)
    many = evaluate_many(trajectory, times)
    assert many.position.shape == (len(times), 3) and many.yaw.shape == (len(times),) and len(many) == len(times)
    for j, t in enumerate(times):
        one = trajectory.evaluate(float(t))
        for f in FIELDS:
            np.testing.assert_allclose(getattr(many, f)[j], getattr(one, f), rtol=1e-14, atol=1e-14, err_msg=f"{f} t={t}")
    table = sample_trajectory(trajectory, times)
    assert set(table) == set(FIELDS)
    for f in FIELDS:
        np.testing.assert_array_equal(table[f], getattr(many, f))


def test_evaluate_only_objects_are_looped_and_empty_times_work():
    trajectory = EvaluateOnly()
    evaluate_many(trajectory, [0.0, 1.0, 2.0])
    assert trajectory.calls == 3
    empty = evaluate_many(trajectory, [])
    assert empty.position.shape == (0, 3) and empty.yaw.shape == (0,)
    assert evaluate_many(Circle(), np.array([])).position.shape == (0, 3)
    with pytest.raises(ValueError, match="1-D"):
        evaluate_many(Circle(), np.zeros((2, 2)))


def test_heading_offset_evaluate_many_keeps_the_offset():
    """HeadingOffset forwards unknown attributes to its base: evaluate_many must not be the base's."""
    from tiltrotor_drake.systems.meshcat_scene import HeadingOffset

    heading = HeadingOffset(Circle(radius=3.0, period=10.0), rate=0.5)
    heading.Retarget(0.5, 1.0)
    times = np.linspace(0.0, 4.0, 41)
    many = evaluate_many(heading, times)
    for j, t in enumerate(times):
        one = heading.evaluate(float(t))
        for f in FIELDS:
            np.testing.assert_allclose(getattr(many, f)[j], getattr(one, f), rtol=1e-14, atol=1e-14, err_msg=f)
    assert many.yaw[-1] == pytest.approx(1.0)


# ----------------------------------------------------------------------------- the grid
def _check_row(row, trajectory, k, fast=None):
    """A grid row against the per-call reference vector at t = k·t_s (u_r to 1e-12 relative)."""
    t = k * TS
    expected = reference_vector(trajectory, t, PARAMS, EQ)
    assert row.shape == (REFERENCE_SIZE,)
    np.testing.assert_allclose(row, expected, rtol=1e-13, atol=1e-13, err_msg=f"k={k}")
    scale = np.abs(expected[REFERENCE_INPUT]).max()
    assert np.abs(row[REFERENCE_INPUT] - expected[REFERENCE_INPUT]).max() <= 1e-12 * scale, k
    if fast is not None:
        assert np.abs(row[REFERENCE_INPUT] - fast.vector(t)[REFERENCE_INPUT]).max() <= 1e-12 * scale, k


@pytest.mark.parametrize("name", TRAJECTORIES)
def test_grid_rows_equal_the_reference_vector(name):
    trajectory = TRAJECTORIES[name]
    chunk = 64
    dut = ReferenceGrid(trajectory, PARAMS, EQ, TS, chunk=chunk)
    fast = _FastReference(trajectory, PARAMS, EQ)
    ks = [0, 1, 2, 29, 30, 31, 49, 50, 51, 62, 63, 64, 65, 79, 80, 81, 127, 128, 129, 200, 5000, 100_000, 3]
    for k in ks:  # single rows, forward, across chunk boundaries, far ahead and back again
        _check_row(dut.row(k), trajectory, k, fast)
    N = 7
    for k in range(0, 3 * chunk, 5):  # windows k…k+N crossing the chunk boundaries while rolling forward
        block = dut.rows(k, N + 1)
        assert block.shape == (N + 1, REFERENCE_SIZE)
        for i in range(N + 1):
            _check_row(block[i], trajectory, k + i)


def test_grid_rows_are_read_only_views_and_bad_arguments_raise():
    dut = ReferenceGrid(Circle(), PARAMS, EQ, TS, chunk=16)
    with pytest.raises(ValueError, match="read-only"):
        dut.row(3)[0] = 1.0
    with pytest.raises(ValueError, match="k >= 0"):
        dut.rows(-1, 2)
    with pytest.raises(ValueError, match="sample_time"):
        ReferenceGrid(Circle(), PARAMS, EQ, 0.0)
    with pytest.raises(ValueError, match="chunk"):
        ReferenceGrid(Circle(), PARAMS, EQ, TS, chunk=0)
    with pytest.raises(ValueError, match="evaluate"):
        ReferenceGrid(object(), PARAMS, EQ, TS)


def test_grid_index_is_exact():
    dut = ReferenceGrid(Circle(), PARAMS, EQ, TS)
    for k in (0, 1, 7, 8333, 10**6):
        assert dut.index(k * TS) == k
    for t in (0.5 * TS, 70 * TS + 1e-9, np.nextafter(70 * TS, 1.0), -TS, math.nan, math.inf):
        assert dut.index(t) is None, t


def test_grid_memory_stays_bounded_over_1e5_samples():
    chunk, N = 256, 10
    trajectory = Circle(radius=3.0, period=10.0)
    dut = ReferenceGrid(trajectory, PARAMS, EQ, TS, chunk=chunk)
    largest = 0
    for k in range(100_000):  # the closed loop's pattern: row k (reference source), rows k…k+N (MPC)
        dut.row(k)
        dut.rows(k, N + 1)
        largest = max(largest, dut.stored_rows)
        if k % 9973 == 0:
            _check_row(dut.rows(k, N + 1)[N], trajectory, k + N)
    assert largest <= chunk


# ----------------------------------------------------------------------------- ReferenceSource
def test_reference_source_reads_the_grid_on_grid_and_computes_off_grid():
    trajectory = TRAJECTORIES["waypoints"]
    dut = ReferenceSource(trajectory, PARAMS, EQ, sample_time=TS, chunk=32)
    plain = ReferenceSource(trajectory, PARAMS, EQ)
    assert plain.grid is None and dut.grid.sample_time == TS
    context, plain_context = dut.CreateDefaultContext(), plain.CreateDefaultContext()
    port, plain_port = dut.GetOutputPort("reference"), plain.GetOutputPort("reference")
    for k in (0, 5, 31, 32, 33, 50, 80, 500):
        context.SetTime(k * TS)
        np.testing.assert_array_equal(port.Eval(context), dut.grid.row(k))
        _check_row(port.Eval(context), trajectory, k)
    stored = dut.grid.stored_rows, dut.grid._start
    for t in (0.5 * TS, 50 * TS + 1e-6, 0.3337, 81 * TS - 1e-6, -0.2):  # off the grid: exactly the per-call path
        context.SetTime(t)
        plain_context.SetTime(t)
        np.testing.assert_array_equal(port.Eval(context), plain_port.Eval(plain_context))
        np.testing.assert_allclose(port.Eval(context), reference_vector(trajectory, t, PARAMS, EQ), rtol=1e-12, atol=1e-12)
    assert (dut.grid.stored_rows, dut.grid._start) == stored  # the grid was not consulted


def test_closed_loop_shares_one_grid_at_the_controller_sample_time():
    from tiltrotor_drake.experiments.diagram_config import closed_loop_config
    from tiltrotor_drake.experiments.scenarios import chapter5_scenario
    from tiltrotor_drake.systems.closed_loop import MakeClosedLoopDiagram
    from tiltrotor_drake.systems.meshcat_scene import HeadingOffset

    for kind in ("lqr", "ni_ssmpc"):
        scenario = chapter5_scenario(kind, duration=1.0)
        loop = MakeClosedLoopDiagram(closed_loop_config(scenario))
        assert loop.reference.grid is not None and loop.reference.grid.sample_time == scenario.controller.sample_time
        sample_time = getattr(loop.controller, "sample_time", None) or loop.controller.mpc.settings.sample_time
        assert sample_time == scenario.controller.sample_time
        if kind == "ni_ssmpc":
            assert loop.controller._grid is loop.reference.grid
    heading = MakeClosedLoopDiagram(closed_loop_config(chapter5_scenario("ni_ssmpc", duration=1.0)),
                                    trajectory=HeadingOffset(Circle()))  # can be retargeted: no grid
    assert heading.reference.grid is None and heading.controller._grid is None


# ----------------------------------------------------------------------------- the MPC horizon
def _mpc(N: int = 6):
    from tiltrotor_drake.control import mpc
    from tiltrotor_drake.control.design import NominalDesign

    design = NominalDesign.build(sample_time=TS)
    return mpc.make_mpc(design.mpc_design(mpc.ControllerKind.NI_SSMPC, mpc.TerminalWeight.STAGE),
                        mpc.NonIncrementalMpcSettings(prediction_horizon=N, control_horizon=2, sample_time=TS))


@pytest.mark.parametrize("name", ["waypoints", "helix-facing-velocity", "evaluate-only"])
def test_mpc_horizon_from_the_grid_equals_the_per_sample_path(name):
    from tiltrotor_drake.systems.mpc_controller import MpcController

    trajectory = TRAJECTORIES[name]
    controller = _mpc()
    N = controller.N
    grid = ReferenceGrid(trajectory, PARAMS, EQ, TS, chunk=16)
    dut = MpcController(controller, reference_grid=grid)
    per_sample = MpcController(controller, trajectory=trajectory, equilibrium=EQ)
    zeros20, zeros3 = np.zeros(20), np.zeros(3)
    times = [k * TS for k in range(0, 60)] + [0.5 * TS, 33 * TS + 1e-6] + [k * TS for k in (400, 401, 90, 91)]
    for t in times:
        states, accs = dut._horizon_reference(t, zeros20, zeros3)
        ref_states, ref_accs = per_sample._horizon_reference(t, zeros20, zeros3)
        assert states.shape == (N, 20) and accs.shape == (N, 3)
        # The per-sample path evaluates at k·t_s + i·t_s, the grid at (k+i)·t_s: an ulp of t apart, which the
        # Waypoints' jerk at a segment end (~2e3 m/s³) turns into ~2e-13 m/s²; hence 1e-12 here.
        np.testing.assert_allclose(states, ref_states, rtol=1e-12, atol=1e-12, err_msg=f"t={t}")
        np.testing.assert_allclose(accs, ref_accs, rtol=1e-12, atol=1e-12, err_msg=f"t={t}")
        k = dut._grid.index(t)
        for i in range(1, N + 1):  # and against the trajectory itself: x_r(k+i), a_r(k+i−1)
            t_i, t_j = ((k + i) * TS, (k + i - 1) * TS) if k is not None else (t + i * TS, t + (i - 1) * TS)
            np.testing.assert_allclose(states[i - 1], reference_state(trajectory.evaluate(t_i), EQ),
                                       rtol=1e-14, atol=1e-14)
            np.testing.assert_allclose(accs[i - 1], trajectory.evaluate(t_j).acceleration, rtol=1e-14, atol=1e-14)
        states[:] = np.nan  # copies: the grid and the next call are untouched
    assert np.all(np.isfinite(grid.rows(0, 10)))


def test_mpc_grid_must_match_the_controller():
    from tiltrotor_drake.systems.mpc_controller import MpcController

    controller = _mpc()
    with pytest.raises(ValueError, match="sample_time"):
        MpcController(controller, reference_grid=ReferenceGrid(Circle(), PARAMS, EQ, 2 * TS))
    grid = ReferenceGrid(Circle(), PARAMS, EQ, TS)
    with pytest.raises(ValueError, match="trajectory"):
        MpcController(controller, trajectory=Circle(radius=2.0), reference_grid=grid)
    assert MpcController(controller, trajectory=grid.trajectory, equilibrium=EQ, reference_grid=grid)._grid is grid
