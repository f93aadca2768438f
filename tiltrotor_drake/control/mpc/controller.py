"""I-SSMPC and NI-SSMPC: one sample's QP from the one builder, solved, and the fallback ladder.

:class:`IncrementalMpc` and :class:`NonIncrementalMpc` turn the error state of one sample into
the error input. The QP is built by :class:`~tiltrotor_drake.control.fast_qp.FastQp` from the
design (:class:`~.design.MpcDesign`) and the constraint blocks of the settings
(:meth:`~.settings.MpcSettings.constraint_blocks`, compiled by :mod:`~tiltrotor_drake.control.formulation`);
with DAQP the whole hard QP is one numba call. Failure handling (:class:`~.settings.FallbackLevel`),
in order, each logged by name: the hard QP; a soft QP with one slack per soft state row (shared
over the horizon, scaled by half its box, exact ℓ₁ penalty plus a small quadratic term); the
previous plan shifted by one sample; the LQR input. Inputs are clipped to their bounds on the last
two levels. The next sample starts again at the hard QP.
"""

from __future__ import annotations

import logging
import math
import time
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tiltrotor_drake.control.fast_qp import FastQp, fused_result
from tiltrotor_drake.control.formulation import N_ERROR, N_INPUT, N_PHYSICAL, compile_input_rows, compile_state_rows
from tiltrotor_drake.control.kinds import ControllerKind
from tiltrotor_drake.control.mpc.design import MpcDesign
from tiltrotor_drake.control.mpc.settings import (
    BoxRelaxation,
    FallbackLevel,
    IncrementalMpcSettings,
    IntegralLimit,
    MpcSettings,
    NonIncrementalMpcSettings,
    PredictionModel,
)
from tiltrotor_drake.control.mpc.step import KernelStep, MpcStep, Plan
from tiltrotor_drake.control.qp import (
    DAQP_STATUS,
    UNCONSTRAINED,
    DaqpQpSolver,
    QpBackend,
    QpData,
    QpResult,
    QpStatus,
    check_solution,
    make_qp_solver,
)

_log = logging.getLogger("tiltrotor_drake.control.mpc")

#: Bound once for the per-sample fast path of :meth:`_SsMpc._solve`.
_new_object = object.__new__
_set_attribute = object.__setattr__
_OPTIMAL = QpStatus.OPTIMAL
_DAQP = QpBackend.DAQP
_HARD_QP = FallbackLevel.HARD_QP
_contiguous = np.ascontiguousarray
_FLOAT64 = np.dtype(np.float64)
_X_ERROR_SHAPE = (N_ERROR,)
_U_SHAPE = (N_INPUT,)
#: fused_result's detail of a checked DAQP optimum (exit flag 1).
_DAQP_OPTIMAL = "daqp: " + DAQP_STATUS[1][1]
#: A slack above this (normalized) relaxes its row.
_SLACK_TOL = 1e-9


def _stack(value: ArrayLike, rows: int, cols: int, name: str) -> NDArray[np.float64]:
    """A held (cols,) or a full (rows, cols) reference, checked (held values broadcast in use)."""
    arr = np.asarray(value, dtype=float)
    if arr.shape == (cols,) or arr.shape == (rows, cols):
        return arr
    raise ValueError(f"{name} must have shape ({cols},) or ({rows}, {cols}), got {arr.shape}")


class _SsMpc:
    """The machinery common to both MPCs (see the module docstring)."""

    kind: ClassVar[ControllerKind]
    settings_type: ClassVar[type[MpcSettings]] = MpcSettings

    def __init__(self, design: MpcDesign, settings: MpcSettings | None = None) -> None:
        if not isinstance(design, MpcDesign) or design.kind is not self.kind:
            raise ValueError(f"{type(self).__name__} needs an MpcDesign of kind {self.kind}")
        settings = settings if settings is not None else self.settings_type()
        if not isinstance(settings, MpcSettings):
            raise ValueError(f"settings must be an MpcSettings, got {settings!r}")
        self.design, self.settings = design, settings
        N, M, m = settings.prediction_horizon, settings.control_horizon, N_INPUT
        self.N, self.M, self.n, self.m, self.nz = N, M, design.num_states, m, M * m
        #: The accepted shapes of u_r, x_r and a_r (held or per sample), checked by :meth:`_fast_inputs`.
        self._input_shapes = ((m,), (M, m)), ((N_PHYSICAL,), (N, N_PHYSICAL)), ((3,), (N, 3))
        self._time_varying = settings.prediction is PredictionModel.TIME_VARYING
        blocks = settings.constraint_blocks()
        incremental = self.kind is ControllerKind.I_SSMPC
        inputs = compile_input_rows(blocks, M, incremental)
        states = compile_state_rows(blocks, settings.soft_penalty)
        self._u_lo, self._u_hi = inputs.clip_lower, inputs.clip_upper
        self._integral_lo, self._integral_hi = settings.integral_bounds()
        T = settings.constraint_horizon if states.num_rows else 0
        if T and design.terminal_gain is None:
            raise ValueError("constraint_horizon > 0 needs MpcDesign.terminal_gain (the terminal policy K_t)")
        relax = settings.box_relaxation is BoxRelaxation.FALLBACK and states.num_rows
        Wu = np.zeros((self.nz, self.nz))  # W_u = blkdiag(Σ_λ, …) (3.13)
        for j in range(M):
            Wu[j * m:(j + 1) * m, j * m:(j + 1) * m] = design.input_weight
        #: The one builder of this controller's QP (buffers sized once).
        self.qp = FastQp(design, N, M, self._time_varying, inputs, states, T, Wu,
                         np.array(design.lqr_gain) if relax else None)
        q = self.qp
        self._hard = make_qp_solver(settings.backend, self.nz, q.nrows, inputs.has_bounds, settings.qp)
        self._soft, self._E, self._slack_penalty = self._soft_qp(states, q.nrows - inputs.rows.shape[0])
        # DAQP's C entry on the builder's buffers: build, relaxation and solve in one numba call (control.daqp_c);
        # used while the hard solver is this one (a test may swap it).
        self._fused = None
        if isinstance(self._hard, DaqpQpSolver):
            s = self._hard.settings
            if q.bind_daqp(s.iteration_limit, s.try_unconstrained, s.warm_start, s.feasibility_tol, s.active_tol):
                self._fused = self._hard

    def _soft_qp(self, states, n_state_rows: int):
        """The soft QP's solver, slack matrix E ((N+T)·p × soft rows) and slack penalties (None without soft rows)."""
        soft = np.flatnonzero(states.flags[:, 3] > 0) if states.num_rows else np.zeros(0, dtype=int)
        if soft.size == 0:
            return None, None, None
        p = states.num_rows
        E1 = np.zeros((p, soft.size))
        E1[soft, np.arange(soft.size)] = states.width[soft]
        E = np.tile(E1, (n_state_rows // p, 1))
        ni = self.qp.nrows - n_state_rows
        solver = make_qp_solver(self.settings.backend, self.nz + soft.size, ni + 2 * n_state_rows, True,
                                self.settings.qp)
        return solver, E, states.penalty[soft]

    # ------------------------------------------------------------------ the sample's QP
    @property
    def fused_active(self) -> bool:
        """Whether the hard QP is solved by the fused DAQP step (one numba call per sample)."""
        return self._fused is not None and self._hard is self._fused

    @property
    def clamps_integral(self) -> bool:
        """Whether the integral states are clamped to their bounds (``IntegralLimit.ANTI_WINDUP``)."""
        return self.settings.integral_limit is IntegralLimit.ANTI_WINDUP

    def model_matrices(self, acceleration: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(A, B) of the prediction: A is (n, n) frozen or (N, n, n) time-varying.

        ``acceleration`` is (3,) (held) or (N, 3): a_r(k), …, a_r(k+N−1) [m/s²]; the
        frozen model uses a_r(k).
        """
        a = np.asarray(acceleration, dtype=float)
        if self._time_varying:
            a = _stack(a, self.N, 3, "acceleration")
            return self.design.A(np.broadcast_to(a, (self.N, 3))), self.design.B
        if a.ndim == 2:
            a = a[0]
        if a.shape != (3,):
            raise ValueError(f"acceleration must have shape (3,) or ({self.N}, 3), got {a.shape}")
        return self.design.A(a), self.design.B

    def qp_data(self, x_error: ArrayLike, u_ref: ArrayLike, x_ref: ArrayLike, acceleration: ArrayLike = (0.0, 0.0, 0.0),
                u_error_prev: ArrayLike | None = None, heading: float = 0.0
                ) -> tuple[QpData, NDArray[np.float64], NDArray[np.float64], float]:
        """The hard QP of one sample (after the fallback relaxation), with P, f = Q·x̂(k) and the constant c.

        A copy of what the builder leaves in its buffers. Shapes: x_error (24,) x̃(k); u_ref (4,) held
        or (M, 4): u_r(k…k+M−1) [N, N·m]; x_ref (20,) held or (N, 20): x_r(k+1…k+N); acceleration (3,)
        or (N, 3): a_r(k…k+N−1) [m/s²]; u_error_prev (4,) ũ(k−1) (I-SSMPC; for NI-SSMPC only its input-increment
        blocks read it, zero when omitted); heading ψ_r of the
        frame the errors are given in [rad].
        """
        u_prev = None
        if self.kind is ControllerKind.I_SSMPC or u_error_prev is not None:
            u_prev = _contiguous(u_error_prev if u_error_prev is not None else np.zeros(N_INPUT), _FLOAT64)
            if u_prev.shape != _U_SHAPE:
                raise ValueError(f"u_error_prev = ũ(k−1) must have {N_INPUT} entries, got shape {u_prev.shape}")
        x_error, u_ref, x_ref, acc = self._fast_inputs(x_error, u_ref, x_ref, acceleration)
        c = self.qp.build(x_error, u_prev, u_ref, x_ref, acc, heading)
        d = self.qp.data
        data = QpData(d.H.copy(), d.g.copy(), d.C.copy(), d.c_lower.copy(), d.c_upper.copy(),
                      None if d.z_lower is None else d.z_lower.copy(), None if d.z_upper is None else d.z_upper.copy())
        return data, np.array(self.qp.P), self.qp.f.copy(), c

    def unconstrained_gain(self, acceleration: ArrayLike = (0.0, 0.0, 0.0)) -> NDArray[np.float64]:
        """K_mpc (4 × n): the unconstrained first move v(k) = K_mpc·x̂(k) (3.25, 3.34).

        From the builder: v̂ = −H⁻¹·g(x̂) with g linear in x̂ = [x̃; ũ(k−1)] (I-SSMPC) or x̃ (NI-SSMPC).
        """
        zero_u, zero_x = np.zeros(N_INPUT), np.zeros(N_PHYSICAL)
        columns = []
        for e in np.eye(self.n):
            x_e, u_prev = e[:N_ERROR], (e[N_ERROR:] if self.n > N_ERROR else None)
            columns.append(self.qp_data(x_e, zero_u, zero_x, acceleration, u_prev)[0].g)
        H = self.qp_data(np.zeros(N_ERROR), zero_u, zero_x, acceleration,
                         np.zeros(N_INPUT) if self.n > N_ERROR else None)[0].H
        return -np.linalg.solve(H, np.column_stack(columns))[: self.m]

    def integral_rows(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(A (4, 24), B (4, 4), lower, upper): the integral rows of A_z(0) and B_z and the integral box, sliced once
        (used by :meth:`next_integral` and the controller sample kernel, :mod:`~tiltrotor_drake.control.fast_mpc`)."""
        rows = getattr(self, "_integral_rows", None)
        if rows is None:
            A0 = self.design.A_basis[0]
            B24 = self.design.B[:N_ERROR] if self.n == N_ERROR else A0[:N_ERROR, N_ERROR:]
            r = slice(N_PHYSICAL, N_ERROR)
            rows = self._integral_rows = (np.ascontiguousarray(A0[r, :N_ERROR]), np.ascontiguousarray(B24[r]),
                                          np.full(4, self._integral_lo), np.full(4, self._integral_hi))
        return rows

    def next_integral(self, x_error: ArrayLike, u_error: ArrayLike) -> NDArray[np.float64]:
        """ξ(k+1) (4) from the integral rows of the sampled model: ξ(k+1) = [A_z x̃(k) + B_z ũ(k)]_{20:24}.

        With forward Euler this is ξ(k) + t_s·C·(x_s(k) − x_r(k)) (2.63–2.65); ``x_error``
        is x̃(k) (24) including ξ(k), ``u_error`` the applied ũ(k) (4). With
        ``IntegralLimit.ANTI_WINDUP`` the result is clipped to the integral-state bounds.
        """
        A, B, lo, hi = self.integral_rows()
        xi = A @ np.asarray(x_error, dtype=float) + B @ np.asarray(u_error, dtype=float)
        if self.clamps_integral:
            np.minimum(np.maximum(xi, lo, out=xi), hi, out=xi)
        return xi

    # ------------------------------------------------------------------ one sample
    def _fast_inputs(self, x_error, u_ref, x_ref, acceleration):
        """The sample's vectors as C-contiguous float arrays (copies only when they are not), shapes checked
        (the kernels then see one array layout: one compiled signature)."""
        x_error = _contiguous(x_error, _FLOAT64)
        if x_error.shape != _X_ERROR_SHAPE:
            raise ValueError(f"x_error must have {N_ERROR} entries, got shape {x_error.shape}")
        u_shapes, x_shapes, a_shapes = self._input_shapes
        u_ref = _contiguous(u_ref, _FLOAT64)
        if u_ref.shape not in u_shapes:
            u_ref = _stack(u_ref, self.M, self.m, "u_ref")
        x_ref = _contiguous(x_ref, _FLOAT64)
        if x_ref.shape not in x_shapes:
            x_ref = _stack(x_ref, self.N, N_PHYSICAL, "x_ref")
        acc = _contiguous(acceleration, _FLOAT64)
        if acc.shape not in a_shapes:
            if self._time_varying:
                _stack(acc, self.N, 3, "acceleration")
            raise ValueError(f"acceleration must have shape (3,) or ({self.N}, 3), got {acc.shape}")
        return x_error, u_ref, x_ref, acc

    def _solve(self, x_error, u_ref, x_ref, acceleration, u_error_prev, plan: Plan | None, heading: float) -> MpcStep:
        t0 = time.perf_counter()
        x_error, u_ref, x_ref, acc = self._fast_inputs(x_error, u_ref, x_ref, acceleration)
        u_ref0 = u_ref if u_ref.ndim == 1 else u_ref[0]
        fused = self._fused
        if fused is not None and self._hard is fused:  # fused_active, without the property's call
            step, hard, c = self._fused_hard(x_error, u_error_prev, u_ref, x_ref, acc, heading, t0)
            if step is not None:
                return step
        else:
            hard, c = self._hard_qp(x_error, u_error_prev, u_ref, x_ref, acc, heading)
        if hard.success:
            moves = hard.z.reshape(self.M, self.m)
            u_err = self._u_error_from_move(moves[0], u_error_prev)
            return MpcStep.new(u_ref0 + u_err, u_err, FallbackLevel.HARD_QP, Plan.new(moves, 0), hard, None,
                               self.qp.pred.reshape(self.N, self.n).copy(), hard.objective + c,
                               time.perf_counter() - t0, hard.max_violation, self.qp.relaxed_rows)
        return self.fallback(hard, c, x_error, u_ref0, u_error_prev, plan, t0)

    def _fused_hard(self, x_error, u_error_prev, u_ref, x_ref, acc, heading, t0):
        """The fused DAQP step: (the MpcStep when DAQP or the shortcut gave an optimum, else None, QpResult, c).

        fused_result's OPTIMAL cases inlined: the step's arrays and objects are made on first use (a
        KernelStep, views of ``result``, a new array each sample).
        """
        fast = self.qp
        result = np.empty(fast.result_size)
        t1 = time.perf_counter()
        values = fast.step(x_error, u_error_prev, u_ref, x_ref, acc, result, heading)  # inputs checked above
        elapsed = time.perf_counter() - t1
        c, by, exitflag, iterations, n_active, violation, objective, feasible, relaxed = values
        if by == 0.0:  # the shortcut
            iterations, detail = 0, UNCONSTRAINED
        elif by == 1.0 and exitflag == 1.0 and feasible != 0.0:  # DAQP's optimum, checked
            iterations, detail = int(iterations), _DAQP_OPTIMAL
            if not math.isfinite(violation):
                objective = math.nan
        else:
            hard, c = fused_result(fast, values, result, elapsed)  # not OPTIMAL (those are the cases above)
            return None, hard, c
        step = _new_object(KernelStep)
        _set_attribute(step, "__dict__", {
            "level": _HARD_QP, "soft": None, "cost": objective + c, "solve_time_s": time.perf_counter() - t0,
            "predicted_violation": violation, "relaxed_rows": int(relaxed),
            "_lazy": (result, self.nz, self.M, self.N, self.n, {
                "z": None, "status": _OPTIMAL, "backend": _DAQP, "iterations": iterations, "solve_time_s": elapsed,
                "objective": objective, "n_active": int(n_active), "max_violation": violation, "detail": detail})})
        return step, None, c

    def _hard_qp(self, x_error, u_error_prev, u_ref, x_ref, acc, heading) -> tuple[QpResult, float]:
        """The hard QP built in the buffers and solved by the settings' backend (or a swapped solver)."""
        fast = self.qp
        c = fast.build(x_error, u_error_prev, u_ref, x_ref, acc, heading)
        solve_fast = getattr(self._hard, "solve_fast", None)  # DAQP (a test may swap the solver)
        if solve_fast is not None:
            return solve_fast(fast), c
        hard = self._hard.solve(fast.data)
        if hard.success:
            fast.check(hard.z, 0.0, 0.0)  # the predicted states P·z + f
        return hard, c

    def fallback(self, hard: QpResult, c: float, x_error, u_ref0, u_error_prev, plan: Plan | None,
                 t0: float) -> MpcStep:
        """Levels 1–3 of the sample whose hard QP (still in the builder's buffers) failed with ``hard``.

        ``c`` the hard QP's constant, ``x_error`` x̃(k), ``u_ref0`` u_r(k), ``u_error_prev`` ũ(k−1)
        (I-SSMPC; None for NI-SSMPC), ``plan`` the last plan, ``t0`` the sample's start (perf_counter).
        """
        fast = self.qp
        name = type(self).__name__
        _log.info("%s: %s failed (%s: %s); trying %s", name, FallbackLevel.HARD_QP.name, hard.status.name,
                  hard.detail, FallbackLevel.SOFT_QP.name)
        soft = None
        if self._soft is not None:
            soft = self._soft.solve(self._soften(fast.data))
            if soft.success:
                return self._accept_soft(hard, soft, c, u_ref0, u_error_prev, t0)
            _log.warning("%s: %s failed (%s: %s); trying %s", name, FallbackLevel.SOFT_QP.name, soft.status.name,
                         soft.detail, FallbackLevel.SHIFTED_PLAN.name)
        nan_states = np.full((self.N, self.n), np.nan)
        if plan is not None and plan.age + 1 <= self.settings.max_plan_shifts:
            move = plan.moves[min(plan.age + 1, self.M - 1)]
            u_err = self._clip(self._u_error_from_move(move, u_error_prev), u_ref0)
            _log.warning("%s: applying %s (age %d)", name, FallbackLevel.SHIFTED_PLAN.name, plan.age + 1)
            return MpcStep(u_ref0 + u_err, u_err, FallbackLevel.SHIFTED_PLAN, Plan(plan.moves, plan.age + 1), hard,
                           soft, nan_states, math.nan, time.perf_counter() - t0)
        _log.warning("%s: no plan to shift; applying %s", name, FallbackLevel.LQR.name)
        u_err = self._clip(-self.design.lqr_gain @ x_error, u_ref0)
        return MpcStep(u_ref0 + u_err, u_err, FallbackLevel.LQR, None, hard, soft, nan_states, math.nan,
                       time.perf_counter() - t0)

    def _clip(self, u_err: NDArray[np.float64], u_ref0: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.clip(u_err, self._u_lo - u_ref0, self._u_hi - u_ref0)

    def _soften(self, data: QpData) -> QpData:
        """The soft QP: [z; s], s ≥ 0, soft state rows relaxed by E·s, cost + Σ ρ_q·s_q + ½·ε·sᵀs."""
        nz, ns = self.nz, self._E.shape[1]
        ni = data.C.shape[0] - self._E.shape[0]
        H = np.zeros((nz + ns, nz + ns))
        H[:nz, :nz] = data.H
        H[nz:, nz:] = self.settings.soft_quadratic * np.eye(ns)
        g = np.concatenate([data.g, self._slack_penalty])
        Ci, Cs = data.C[:ni], data.C[ni:]
        C = np.block([[Ci, np.zeros((ni, ns))], [Cs, self._E], [Cs, -self._E]])
        inf = np.full(Cs.shape[0], np.inf)
        lo = np.concatenate([data.c_lower[:ni], data.c_lower[ni:], -inf])
        hi = np.concatenate([data.c_upper[:ni], inf, data.c_upper[ni:]])
        z_lo = np.concatenate([data.z_lower if data.z_lower is not None else np.full(nz, -np.inf), np.zeros(ns)])
        z_hi = np.concatenate([data.z_upper if data.z_upper is not None else np.full(nz, np.inf),
                               np.full(ns, np.inf)])
        return QpData(H, g, C, lo, hi, z_lo, z_hi)

    def _accept_soft(self, hard, soft, c, u_ref0, u_error_prev, t0) -> MpcStep:
        fast = self.qp
        z = soft.z[: self.nz]
        moves = z.reshape(self.M, self.m)
        u_err = self._u_error_from_move(moves[0], u_error_prev)
        predicted = (fast.P @ z + fast.f).reshape(self.N, self.n)
        cost = fast.data.objective(z) + c  # J of (3.15)/(4.32) with its constant, slacks excluded
        violation = check_solution(fast.data, z, self.settings.qp)[0]
        relaxed = fast.relaxed_rows + int(np.count_nonzero(soft.z[self.nz:] > _SLACK_TOL))
        _log.info("%s: applied %s", type(self).__name__, FallbackLevel.SOFT_QP.name)
        return MpcStep(u_ref0 + u_err, u_err, FallbackLevel.SOFT_QP, Plan(moves.copy(), 0), hard, soft, predicted, cost,
                       time.perf_counter() - t0, violation, relaxed)

    def _u_error_from_move(self, move0: NDArray[np.float64], u_error_prev: NDArray[np.float64] | None
                           ) -> NDArray[np.float64]:
        return move0


class NonIncrementalMpc(_SsMpc):
    """NI-SSMPC (Sections 3.2, 4.2): decision variables ũ(k…k+M−1), 24-state error model.

    Parameters
    ----------
    design : MpcDesign of kind ``NI_SSMPC``.
    settings : NonIncrementalMpcSettings (default N = 5, M = 2).
    """

    kind = ControllerKind.NI_SSMPC
    settings_type = NonIncrementalMpcSettings

    def solve(self, x_error: ArrayLike, u_ref: ArrayLike, x_ref: ArrayLike, acceleration: ArrayLike = (0.0, 0.0, 0.0),
              plan: Plan | None = None, heading: float = 0.0, u_error_prev: ArrayLike | None = None) -> MpcStep:
        """One sample: ũ(k) (4.35) from x̃(k) (24), the reference and the previous plan.

        Shapes as in :meth:`qp_data` (``heading``: ψ_r of the frame the errors are given in, which
        the world-frame constraint blocks rotate by [rad]; ``u_error_prev``: the last applied ũ(k−1),
        read only by input-increment blocks, zero when omitted); the returned ``u`` = u_r(k) + ũ(k)
        [N, N·m] is the input to apply, ``plan`` the plan to pass next time.
        """
        u_prev = None
        if u_error_prev is not None:
            u_prev = _contiguous(u_error_prev, _FLOAT64)
            if u_prev.shape != _U_SHAPE:
                raise ValueError(f"u_error_prev = ũ(k−1) must have {N_INPUT} entries, got shape {u_prev.shape}")
        return self._solve(x_error, u_ref, x_ref, acceleration, u_prev, plan, heading)


class IncrementalMpc(_SsMpc):
    """I-SSMPC (Sections 3.1, 4.1): decision variables Δũ(k…k+M−1), 28-state model [x̃; ũ(k−1)].

    Parameters
    ----------
    design : MpcDesign of kind ``I_SSMPC``.
    settings : IncrementalMpcSettings (default N = 5, M = 1).
    """

    kind = ControllerKind.I_SSMPC
    settings_type = IncrementalMpcSettings

    def _u_error_from_move(self, move0, u_error_prev):
        return u_error_prev + move0  # (4.15)

    def solve(self, x_error: ArrayLike, u_error_prev: ArrayLike, u_ref: ArrayLike, x_ref: ArrayLike,
              acceleration: ArrayLike = (0.0, 0.0, 0.0), plan: Plan | None = None, heading: float = 0.0) -> MpcStep:
        """One sample: ũ(k) = ũ(k−1) + Δũ(k) (4.15) from x̃(k) (24) and ũ(k−1) (4).

        Shapes as in :meth:`qp_data`; the returned ``u`` = u_r(k) + ũ(k) (4.16) [N, N·m]
        is the input to apply, ``u_error`` the ũ(k) to pass as ``u_error_prev`` next time.
        """
        u_prev = _contiguous(u_error_prev, _FLOAT64)
        if u_prev.shape != _U_SHAPE:
            raise ValueError(f"IncrementalMpc needs u_error_prev = ũ(k−1) with {N_INPUT} entries, got "
                             + ("None" if u_error_prev is None else f"shape {u_prev.shape}"))
        return self._solve(x_error, u_ref, x_ref, acceleration, u_prev, plan, heading)


Mpc = IncrementalMpc | NonIncrementalMpc


def make_mpc(design: MpcDesign, settings: MpcSettings | None = None) -> IncrementalMpc | NonIncrementalMpc:
    """The MPC class matching ``design.kind``."""
    cls = IncrementalMpc if design.kind is ControllerKind.I_SSMPC else NonIncrementalMpc
    return cls(design, settings)
