"""DAQP's C entry point called from the fused numba step (control/daqp_c.py, control/fast_qp.py and qp_kernels.py).

- the structs laid out by ``CDaqp`` give ``daqp.solve``'s numbers bit for bit on random QPs;
- the fused MPC step (build, relaxation, shortcut, C solve, check, warm start) equals the
  Python path (``FastQp.build`` + ``DaqpQpSolver.solve_fast``) sample by sample, with the
  same warm-start sequence, on every MPC variant of the speed tests;
- an unknown DAQP release (or ``TILTROTOR_DAQP_C=0``) falls back to the Python path.
"""

from __future__ import annotations

import logging

import daqp
import numba
import numpy as np
import pytest

from tiltrotor_drake.control import daqp_c
from tiltrotor_drake.control.fast_qp import daqp_step
from tiltrotor_drake.control.mpc import (
    ControllerKind,
    FallbackLevel,
    IncrementalMpcSettings,
    NonIncrementalMpcSettings,
    build_design,
    make_mpc,
)
from tiltrotor_drake.control.qp import DaqpQpSolver, QpSolverSettings

from .test_speed_paths import CASES, INC, _args, _samples


def test_the_pinned_daqp_release_has_the_c_path():
    """pyproject.toml pins daqp to a release in ABI_VERSIONS: the fast path must be on in CI."""
    assert daqp_c.installed_version() in daqp_c.ABI_VERSIONS
    assert daqp_c.available() and daqp_c.quadprog_address()


@numba.njit(cache=False)
def _call(addresses):
    daqp_c.call3(addresses[0], addresses[1], addresses[2], addresses[3])


@pytest.mark.parametrize("seed", range(6))
def test_c_entry_equals_daqp_solve_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    n, ms, mA = 6 + seed, 3 + seed, 20 + 5 * seed
    R = rng.standard_normal((n, n))
    H = R @ R.T + 0.5 * np.eye(n)
    f = 10.0 * rng.standard_normal(n)
    A = rng.standard_normal((mA, n))
    bu = np.concatenate([np.full(ms, 0.3), rng.uniform(0.2, 1.0, mA)])
    bl = -np.concatenate([np.full(ms, 0.3), rng.uniform(0.2, 1.0, mA)])
    bl[ms + 1] = -1e30  # a one-sided row
    m = ms + mA
    x, lam, sense = np.zeros(n), np.zeros(m), np.zeros(m, dtype=np.int32)
    c = daqp_c.CDaqp(H, f, A, bu, bl, x, lam, sense, iteration_limit=1000)
    _call(c.addresses)
    x_ref, fval, exitflag, info = daqp.solve(H, f, A, bu, bl, np.zeros(m, dtype=np.int32), iter_limit=1000)
    assert exitflag == 1
    assert np.array_equal(x, x_ref) and np.array_equal(lam, info["lam"])
    assert c.fval[daqp_c.RESULT_FVAL] == fval
    assert c.flags[daqp_c.RESULT_EXITFLAG] == exitflag and c.flags[daqp_c.RESULT_ITER] == info["iterations"]
    assert info["iterations"] > 1  # constraints were active: the test exercised the working set


def test_c_entry_reports_infeasibility_like_daqp_solve():
    H, f = np.eye(2), np.zeros(2)
    A = np.array([[1.0, 0.0], [1.0, 0.0]])
    bu, bl = np.array([1.0, -1.0]), np.array([0.5, -2.0])  # x0 ≥ 0.5 and x0 ≤ −1
    x, lam, sense = np.zeros(2), np.zeros(2), np.zeros(2, dtype=np.int32)
    c = daqp_c.CDaqp(H, f, A, bu, bl, x, lam, sense, iteration_limit=100)
    _call(c.addresses)
    exitflag = daqp.solve(H, f, A, bu, bl, np.zeros(2, dtype=np.int32), iter_limit=100)[2]
    assert exitflag < 0 and c.flags[daqp_c.RESULT_EXITFLAG] == exitflag


def test_cdaqp_refuses_buffers_it_cannot_pass_to_c():
    H, f, A = np.eye(2), np.zeros(2), np.zeros((1, 2))
    bu, bl, x, lam = np.ones(1), -np.ones(1), np.zeros(2), np.zeros(1)
    with pytest.raises(ValueError, match="sense must be a C-contiguous int32"):
        daqp_c.CDaqp(H, f, A, bu, bl, x, lam, np.zeros(1, dtype=np.int64), 10)
    with pytest.raises(ValueError, match="H must be a C-contiguous float64"):
        daqp_c.CDaqp(np.eye(4)[::2, ::2], f, A, bu, bl, x, lam, np.zeros(1, dtype=np.int32), 10)


def _python_path(mpc):
    """The hard QP of each sample by FastQp.build + DaqpQpSolver.solve_fast (its own warm-start state)."""
    solver = DaqpQpSolver(mpc._hard.settings)

    def solve(x_error, u_r, x_ref, acc, u_prev):
        x_e, u_r2, x_ref2, acc2 = mpc._fast_inputs(x_error, u_r, x_ref, acc)
        c = mpc.qp.build(x_e, u_prev, u_r2, x_ref2, acc2)
        return solver.solve_fast(mpc.qp), c, mpc.qp.pred.copy()

    return solve


@pytest.mark.parametrize("shortcut", [True, False], ids=["shortcut", "every sample by DAQP"])
@pytest.mark.parametrize("name, kind, kw", CASES, ids=[c[0] for c in CASES])
def test_fused_step_equals_the_python_path_sample_by_sample(name, kind, kw, shortcut):
    """Without the shortcut every sample goes to DAQP, so each solve is warm-started from the last one."""
    logging.disable(logging.WARNING)
    try:
        design = build_design(kind)
        base = IncrementalMpcSettings if kind is INC else NonIncrementalMpcSettings
        qp = QpSolverSettings(try_unconstrained=shortcut, active_tol=1e-3)  # not the default: bound by bind_daqp
        fused = make_mpc(design, base(backend="daqp", qp=qp, **kw))
        other = make_mpc(design, base(backend="daqp", qp=qp, **kw))
        assert fused._fused is fused._hard  # the C path is in use
        python = _python_path(other)
        ran_daqp = warm_reused = 0
        warm_flags = False
        for sample in _samples(40, constrained_every=2):
            x_error, u_r, x_ref, acc, u_prev = _args(kind, kw, sample)
            step = fused._solve(x_error, u_r, x_ref, acc, u_prev, None, 0.0)
            ref, c, pred = python(x_error, u_r, x_ref, acc, u_prev)
            a = step.hard
            assert a.status is ref.status and a.detail == ref.detail
            assert a.iterations == ref.iterations and a.n_active == ref.n_active
            assert np.array_equal(a.z, ref.z, equal_nan=True)
            if ref.success:
                assert a.objective == ref.objective and a.max_violation == ref.max_violation
                assert step.cost == ref.objective + c
                assert np.array_equal(step.predicted_states.reshape(-1), pred)
                moves = ref.z.reshape(fused.M, 4)
                u_err = moves[0] + (u_prev if kind is INC else 0.0)
                np.testing.assert_array_equal(step.u_error, u_err)
                np.testing.assert_array_equal(step.u, (u_r if u_r.ndim == 1 else u_r[0]) + u_err)
            if a.iterations > 0:
                ran_daqp += 1
            if a.iterations > 0 and warm_flags:
                warm_reused += 1
            warm_flags = bool(np.any(fused.qp.sense)) and a.iterations > 0
        assert ran_daqp >= 2  # DAQP ran
        if not shortcut:
            assert warm_reused >= 2  # warm-started from the previous sample's working set
    finally:
        logging.disable(logging.NOTSET)


def _same(a, b):
    """Bit-identical and of the same type (arrays: dtype, shape and bytes; floats: their bytes)."""
    if isinstance(a, np.ndarray):
        return type(b) is np.ndarray and a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    if isinstance(a, float):
        return type(b) is float and np.float64(a).tobytes() == np.float64(b).tobytes()  # −0.0 is not 0.0
    return type(a) is type(b) and a == b


_QP_FIELDS = ("z", "status", "backend", "iterations", "objective", "n_active", "max_violation", "detail")


@pytest.mark.parametrize("qp", [QpSolverSettings(), QpSolverSettings(try_unconstrained=False),
                                QpSolverSettings(iteration_limit=1), QpSolverSettings(feasibility_tol=1e-300)],
                         ids=["shortcut", "every sample by DAQP", "iteration limit", "check failed"])
@pytest.mark.parametrize("name, kind, kw", [c for c in CASES if c[0] in ("NI frozen", "I M=3 time-varying tail")],
                         ids=["NI frozen", "I M=3 time-varying tail"])
def test_the_inlined_fused_branch_of_solve_equals_daqp_step_field_by_field(name, kind, kw, qp):
    """_SsMpc._solve runs daqp_step (FastQp.step + fused_result) inline: every field of the step is the one
    daqp_step's result vector and QpResult give (solve times aside), of the same type."""
    logging.disable(logging.WARNING)
    try:
        design = build_design(kind)
        base = IncrementalMpcSettings if kind is INC else NonIncrementalMpcSettings
        fused = make_mpc(design, base(backend="daqp", qp=qp, **kw))
        other = make_mpc(design, base(backend="daqp", qp=qp, **kw))  # its own warm-start state, the same sequence
        shortcut = by_daqp = failed = 0
        for sample in _samples(16, constrained_every=2):
            x_error, u_r, x_ref, acc, u_prev = _args(kind, kw, sample)
            step = fused._solve(x_error, u_r, x_ref, acc, u_prev, None, 0.0)
            x_e, u_r2, x_ref2, acc2 = other._fast_inputs(x_error, u_r, x_ref, acc)
            hard, c, result = daqp_step(other.qp, x_e, u_prev, u_r2, x_ref2, acc2)
            for name_ in _QP_FIELDS:
                assert _same(getattr(step.hard, name_), getattr(hard, name_)), name_
            assert type(step.hard.solve_time_s) is float and type(step.solve_time_s) is float
            assert fused.qp.relaxed_rows == other.qp.relaxed_rows
            if not hard.success:
                assert step.level is not FallbackLevel.HARD_QP
                failed += 1
                continue
            shortcut += hard.iterations == 0
            by_daqp += hard.iterations > 0
            assert step.level is FallbackLevel.HARD_QP and step.soft is None
            assert _same(step.u, result[0:4]) and _same(step.u_error, result[4:8])
            assert _same(step.plan.moves, hard.z.reshape(fused.M, 4)) and _same(step.plan.age, 0)
            assert _same(step.predicted_states, result[8 + fused.nz:].reshape(fused.N, fused.n))
            assert _same(step.cost, hard.objective + c) and _same(step.predicted_violation, hard.max_violation)
            assert step.hard.z.base is step.u.base and step.plan.moves.base is step.u.base  # views of one vector
        if qp.iteration_limit > 1 and qp.feasibility_tol > 1e-300:
            assert by_daqp >= 2 and (shortcut >= 2) is qp.try_unconstrained
        else:
            assert failed >= 2  # the failure branch after the inlined step (DAQP's optimum fails the check)
    finally:
        logging.disable(logging.NOTSET)


def test_result_vectors_are_new_arrays_each_sample():
    mpc = make_mpc(build_design(ControllerKind.NI_SSMPC), NonIncrementalMpcSettings(backend="daqp"))
    s1, s2 = _samples(2)
    first = mpc.solve(*_args(ControllerKind.NI_SSMPC, {}, s1)[:4])
    kept = (first.u.copy(), first.hard.z.copy(), first.predicted_states.copy())
    mpc.solve(*_args(ControllerKind.NI_SSMPC, {}, s2)[:4])
    assert np.array_equal(first.u, kept[0]) and np.array_equal(first.hard.z, kept[1])
    assert np.array_equal(first.predicted_states, kept[2])


def test_unknown_daqp_release_falls_back_to_the_python_path(monkeypatch):
    design = build_design(ControllerKind.NI_SSMPC)
    samples = _samples(8)
    fast = make_mpc(design, NonIncrementalMpcSettings(backend="daqp"))
    monkeypatch.setattr(daqp_c, "installed_version", lambda: "0.0.1")
    daqp_c._library.cache_clear()
    try:
        assert not daqp_c.available() and daqp_c.quadprog_address() is None
        slow = make_mpc(design, NonIncrementalMpcSettings(backend="daqp"))
        assert slow._fused is None
        for sample in samples:
            args = _args(ControllerKind.NI_SSMPC, {}, sample)[:4]
            a, b = fast.solve(*args), slow.solve(*args)
            assert a.hard.status is b.hard.status and a.level is b.level
            np.testing.assert_allclose(a.u, b.u, rtol=0, atol=1e-12)
    finally:
        daqp_c._library.cache_clear()
    monkeypatch.undo()
    monkeypatch.setenv("TILTROTOR_DAQP_C", "0")
    daqp_c._library.cache_clear()
    try:
        assert not daqp_c.available()
    finally:
        monkeypatch.delenv("TILTROTOR_DAQP_C")
        daqp_c._library.cache_clear()
    assert daqp_c.available()


@pytest.mark.parametrize("kind", [ControllerKind.NI_SSMPC, ControllerKind.I_SSMPC], ids=["NI", "I"])
def test_fused_warm_start_resolves_the_same_qp_in_at_most_one_iteration(kind):
    """The working set left by a solve, with DAQP's sides (1 upper, 3 lower), is the next solve's start."""
    base = IncrementalMpcSettings if kind is INC else NonIncrementalMpcSettings
    mpc = make_mpc(build_design(kind), base(backend="daqp"))
    checked = 0
    for sample in _samples(16, constrained_every=2):
        args = _args(kind, {}, sample)
        first = mpc._solve(*args, None, 0.0)
        if first.hard.iterations < 2 or first.hard.n_active == 0:
            continue
        again = mpc._solve(*args, None, 0.0)
        assert np.array_equal(again.hard.z, first.hard.z) or np.allclose(again.hard.z, first.hard.z, atol=1e-12)
        assert again.hard.iterations <= 1
        checked += 1
    assert checked >= 2


@pytest.mark.parametrize("kind", [ControllerKind.NI_SSMPC, ControllerKind.I_SSMPC], ids=["NI", "I"])
def test_step_inputs_are_converted_and_checked_as_before(kind):
    """_fast_inputs: lists, float32, integer, strided and (N, ·) references give the step of their C-contiguous
    float64 copies; such arrays pass through uncopied; wrong shapes raise the shape errors."""
    base = IncrementalMpcSettings if kind is INC else NonIncrementalMpcSettings
    design = build_design(kind)
    mpc = make_mpc(design, base(backend="daqp", prediction="time_varying"))
    ref = make_mpc(design, base(backend="daqp", prediction="time_varying"))
    N, M = mpc.N, mpc.M
    x_error, u_prev, u_r, x_r, x_ref, a_r, acc_tv = _samples(2, constrained_every=2)[1]
    u_seq = np.tile(u_r, (M, 1)) + 1e-3
    wide = np.zeros((N, 40))
    wide[:, ::2] = x_ref  # a strided (N, 20) view
    variants = [
        (list(x_error), list(u_r), list(x_r), list(a_r)),
        (x_error.astype(np.float32), u_r.astype(np.float32), x_r, a_r.astype(np.float32)),
        (np.concatenate([x_error, x_error])[::2], u_seq, wide[:, ::2], acc_tv),
        (x_error, u_seq.T.copy().T, x_ref.tolist(), np.asfortranarray(acc_tv)),
        (np.round(100 * x_error).astype(int), np.array([1, 2, 3, 4]), x_r, a_r),
    ]
    for args in variants:
        contiguous = [np.array(a, dtype=np.float64, order="C") for a in args]  # C-contiguous float64 copies
        converted = mpc._fast_inputs(*args)
        for a, b in zip(converted, contiguous, strict=True):
            assert a.dtype == np.float64 and a.flags.c_contiguous and _same(a, b)
        again = mpc._fast_inputs(*contiguous)
        assert all(a is b for a, b in zip(again, contiguous, strict=True))  # no copy of ready arrays
        extra = (u_prev,) if kind is INC else ()
        x_e, rest = args[0], args[1:]
        step = mpc.solve(x_e, *extra, *rest)
        expected = ref.solve(contiguous[0], *extra, *contiguous[1:])
        for name_ in _QP_FIELDS:
            assert _same(getattr(step.hard, name_), getattr(expected.hard, name_)), name_
        assert _same(step.u, expected.u) and _same(step.predicted_states, expected.predicted_states)
    errors = [
        ((x_error[:23], u_r, x_r, a_r), f"x_error must have 24 entries, got shape {(23,)}"),
        ((x_error, u_r[:3], x_r, a_r), f"u_ref must have shape {(4,)} or {(M, 4)}, got {(3,)}"),
        ((x_error, u_seq.T, x_r, a_r), f"u_ref must have shape {(4,)} or {(M, 4)}, got {(4, M)}"),
        ((x_error, u_r, x_ref[:, :19], a_r), f"x_ref must have shape {(20,)} or {(N, 20)}, got {(N, 19)}"),
        ((x_error, u_r, x_r, a_r[:2]), f"acceleration must have shape {(3,)} or {(N, 3)}, got {(2,)}"),
    ]
    for args, message in errors:
        with pytest.raises(ValueError) as info:
            mpc._fast_inputs(*args)
        assert str(info.value) == message
    if kind is INC:  # ũ(k−1) of the wrong size was read past its end (or typed by numba) instead of refused
        for bad, shown in ((u_prev[:3], "shape (3,)"), (np.zeros(5), "shape (5,)"), (u_prev.reshape(2, 2), "shape (2, 2)"),
                           (None, "None")):
            with pytest.raises(ValueError) as info:
                mpc.solve(x_error, bad, u_r, x_r, a_r)
            assert str(info.value) == f"IncrementalMpc needs u_error_prev = ũ(k−1) with 4 entries, got {shown}"
