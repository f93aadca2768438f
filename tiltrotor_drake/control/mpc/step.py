"""What one MPC sample returns: the applied input, the plan to keep, the QP results and the log."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tiltrotor_drake.control.mpc.settings import FallbackLevel
from tiltrotor_drake.control.qp import QpResult

__all__ = ["Plan", "LOG_FIELDS", "MpcStep"]

_new_object = object.__new__
_set_attribute = object.__setattr__


@dataclass(frozen=True)
class Plan:
    """The moves of the last accepted QP and how many samples ago they were computed.

    Attributes
    ----------
    moves : (M, 4) Δũ (I-SSMPC) or ũ (NI-SSMPC) [N, N·m].
    age : samples since the plan was computed (0 = this sample).
    """

    moves: NDArray[np.float64]
    age: int = 0

    @classmethod
    def new(cls, moves: NDArray[np.float64], age: int) -> Plan:
        """``Plan(moves, age)`` without the frozen dataclass's per-field ``__setattr__`` (unchecked)."""
        obj = object.__new__(cls)
        object.__setattr__(obj, "__dict__", {"moves": moves, "age": age})
        return obj


#: Names of the entries of :meth:`MpcStep.log_vector` (the controller's ``mpc_log`` output).
LOG_FIELDS: tuple[str, ...] = (
    "solve_time_s", "qp_backend", "qp_status", "qp_iterations", "qp_active_constraints",
    "fallback_level", "cost", "soft_qp_status", "predicted_violation", "relaxed_rows",
)


@dataclass(frozen=True)
class MpcStep:
    """Result of one MPC sample.

    Attributes
    ----------
    u : (4,) input to apply, u = u_r(k) + ũ(k) [N, N, N·m, N·m].
    u_error : (4,) ũ(k) (the I-SSMPC keeps it as ũ(k−1) of the next sample).
    level : FallbackLevel that produced it.
    plan : Plan to keep for the next sample (``None`` when no plan is valid).
    hard : checked result of the hard QP.
    soft : checked result of the soft QP, if it ran.
    predicted_states : (N, n) x̂(k+1…k+N) of the applied QP solution (NaN on levels 2–3).
    cost : J of the applied solution including its constant term, slacks excluded
        (NaN on levels 2–3).
    solve_time_s : wall time of the whole sample (build + every solve) [s].
    predicted_violation : largest violation of the hard constraints (input box and the
        moving state box over the horizon) by the applied plan, in the rows' units
        (≈ 0 on level 0, the relaxation actually used on level 1, NaN on levels 2–3).
    relaxed_rows : state-constraint rows not held as declared in this sample's QP: rows of the
        horizon widened to the fallback LQR's plan (:class:`~.settings.BoxRelaxation`), plus, on the
        soft-QP level, the rows whose slack is positive (0 when every declared bound held).
    """

    u: NDArray[np.float64]
    u_error: NDArray[np.float64]
    level: FallbackLevel
    plan: Plan | None
    hard: QpResult
    soft: QpResult | None
    predicted_states: NDArray[np.float64]
    cost: float
    solve_time_s: float
    predicted_violation: float = math.nan
    relaxed_rows: int = 0

    @classmethod
    def new(cls, u, u_error, level, plan, hard, soft, predicted_states, cost, solve_time_s,
            predicted_violation=math.nan, relaxed_rows=0) -> MpcStep:
        """``MpcStep(...)`` without the frozen dataclass's per-field ``__setattr__`` (unchecked; one per sample)."""
        obj = object.__new__(cls)
        object.__setattr__(obj, "__dict__", {
            "u": u, "u_error": u_error, "level": level, "plan": plan, "hard": hard, "soft": soft,
            "predicted_states": predicted_states, "cost": cost, "solve_time_s": solve_time_s,
            "predicted_violation": predicted_violation, "relaxed_rows": relaxed_rows})
        return obj

    @property
    def applied(self) -> QpResult | None:
        """The QP result that produced the input (``None`` on levels 2–3)."""
        if self.level is FallbackLevel.HARD_QP:
            return self.hard
        if self.level is FallbackLevel.SOFT_QP:
            return self.soft
        return None

    def log_vector(self) -> NDArray[np.float64]:
        """The per-step log in the order of :data:`LOG_FIELDS` (enums as their integer codes).

        Status, iterations and active constraints are those of the applied QP, or of the
        hard QP on levels 2–3; ``soft_qp_status`` is −1 when the soft QP did not run.
        """
        r = self.applied or self.hard
        return np.array([
            self.solve_time_s, r.backend.code, int(r.status), r.iterations, r.n_active,
            int(self.level), self.cost, int(self.soft.status) if self.soft is not None else -1,
            self.predicted_violation, self.relaxed_rows,
        ], dtype=float)


class KernelStep(MpcStep):
    """An :class:`MpcStep` of the fused hard QP whose ``u``, ``u_error``, ``plan``, ``hard`` and
    ``predicted_states`` are made on first access, all at once, from the kernel's result vector (views of
    it, the values the eager construction gives). A caller of ``mpc.solve`` that reads only ``u`` does not
    pay ~2 µs per sample for a QpResult, a Plan and four array views it never looks at."""

    def __getattr__(self, name: str):
        d = object.__getattribute__(self, "__dict__")
        if name in _LAZY:
            lazy = d.get("_lazy")
            if lazy is not None:
                result, nz, M, N, n, hard = lazy
                z = result[8:8 + nz]
                qp = _new_object(QpResult)
                _set_attribute(qp, "__dict__", {**hard, "z": z})  # z first, as QpResult's fields
                plan = _new_object(Plan)
                _set_attribute(plan, "__dict__", {"moves": z.reshape(M, 4), "age": 0})
                d.update(u=result[0:4], u_error=result[4:8], plan=plan, hard=qp,
                         predicted_states=result[8 + nz:].reshape(N, n))
                d.pop("_lazy", None)  # only once the fields are in (another thread may be reading them)
            if name in d:  # made here, or by another thread since this lookup failed
                return d[name]
        raise AttributeError(f"'MpcStep' object has no attribute {name!r}")

    def __repr__(self) -> str:
        return "MpcStep" + super().__repr__()[len(type(self).__name__):]


_LAZY = frozenset(("u", "u_error", "plan", "hard", "predicted_states"))
