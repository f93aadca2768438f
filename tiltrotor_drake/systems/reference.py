"""The reference source: x_sr (2.60), u_r (2.61) and the reference acceleration along a trajectory.

The concatenated ``reference`` output (what every controller's ``reference`` input
expects) has :data:`REFERENCE_SIZE` = 27 entries, x_sr (20), u_r (4), a_r (3); the table of
its layout is in :mod:`tiltrotor_drake.model.reference_grid`, which defines the slices.

Use :data:`REFERENCE_STATE`, :data:`REFERENCE_INPUT`, :data:`REFERENCE_ACCELERATION` (slices,
defined in :mod:`tiltrotor_drake.model.reference_grid`) or :func:`split_reference` rather than
literal indices.

``reference`` chooses the reference (:data:`~tiltrotor_drake.model.equilibrium.REFERENCE_KINDS`):
``dissertation`` ((2.60–2.61), the angles held at hover) or ``full_state`` (the angles and
inputs that balance the trajectory's acceleration, with their rates,
:func:`~tiltrotor_drake.model.reference_grid.full_state_reference`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydrake.systems.framework import BasicVector, LeafSystem

from tiltrotor_drake.model import dynamics
from tiltrotor_drake.model.equilibrium import (
    Equilibrium,
    hover_equilibrium,
    reference_input,
    reference_state,
    validate_reference_kind,
)
from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.model.reference_grid import (  # the layout lives with the plain math
    REFERENCE_ACCELERATION,
    REFERENCE_INPUT,
    REFERENCE_SIZE,
    REFERENCE_STATE,
    ReferenceGrid,
    full_state_reference,
)
from tiltrotor_drake.model.trajectories import Trajectory

__all__ = [
    "REFERENCE_ACCELERATION", "REFERENCE_INPUT", "REFERENCE_SIZE", "REFERENCE_STATE", "ReferenceSource",
    "reference_vector", "split_reference",
]


def reference_vector(
    trajectory: Trajectory, t: float, params: TiltrotorParams, equilibrium: Equilibrium,
    reference: str = "dissertation",
) -> NDArray[np.float64]:
    """The 27-entry ``reference`` vector at time ``t`` [s] (layout in the module docstring)."""
    if validate_reference_kind(reference) == "full_state":
        return _full_state_vector(trajectory, t, params, equilibrium)
    sample = trajectory.evaluate(t)
    out = np.empty(REFERENCE_SIZE)
    out[REFERENCE_STATE] = reference_state(sample, equilibrium)
    out[REFERENCE_INPUT] = reference_input(sample, equilibrium, params)
    out[REFERENCE_ACCELERATION] = sample.acceleration
    return out


def _full_state_vector(trajectory: Trajectory, t: float, params: TiltrotorParams,
                       equilibrium: Equilibrium) -> NDArray[np.float64]:
    """The full-state ``reference`` vector at ``t``: the row that a grid holds at that time."""
    out = np.empty((1, REFERENCE_SIZE))
    full_state_reference(trajectory, [t], params, equilibrium, out=out)
    out[0, REFERENCE_ACCELERATION] = trajectory.evaluate(t).acceleration
    return out[0]


class _FastReference:
    """:func:`reference_vector` with the constant work done once (same numbers to rounding).

    u_r = B(q_r)⁺·(M(q_r)·q̈_r + (C(q_r, q̇_r) + μ)·q̇_r + G(q_r)) (2.61) needs the model
    terms at every time (C·q̇ changes with the velocity) but B(q_r) only changes with the
    reference angles (ψ_r; the others are the equilibrium's): its pseudo-inverse is
    cached per angle set. The numba kernel is called directly with the parameter vector
    computed once.
    """

    _CACHE_SIZE = 64

    def __init__(self, trajectory: Trajectory, params: TiltrotorParams, equilibrium: Equilibrium) -> None:
        from tiltrotor_drake.model import _generated_model_float

        self._kernel = _generated_model_float.model_terms
        self.trajectory, self.equilibrium = trajectory, equilibrium
        self._p = np.asarray(params.as_vector(), dtype=float)
        self._mu = np.asarray(params.friction, dtype=float)
        self._pinv: dict[bytes, NDArray[np.float64]] = {}
        self._qdd = np.zeros(dynamics.NQ)
        self._rest = equilibrium.state((0.0, 0.0, 0.0))  # the equilibrium angles, at rest

    def vector(self, t: float) -> NDArray[np.float64]:
        sample = self.trajectory.evaluate(t)
        out = np.empty(REFERENCE_SIZE)
        x_r = out[REFERENCE_STATE]  # reference_state (2.60), written in place
        x_r[:] = self._rest
        x_r[0:3] = sample.position
        x_r[5] = sample.yaw
        x_r[10:13] = sample.velocity
        x_r[15] = sample.yaw_rate
        q_r, qd_r = x_r[: dynamics.NQ].copy(), x_r[dynamics.NQ:].copy()
        M, Cqd, G, B = self._kernel(q_r, qd_r, self._p)
        qdd = self._qdd
        qdd[0:3] = sample.acceleration
        qdd[5] = sample.yaw_acceleration
        rhs = M @ qdd + Cqd + self._mu * qd_r + G
        key = q_r[3:].tobytes()
        pinv = self._pinv.get(key)
        if pinv is None:
            if len(self._pinv) >= self._CACHE_SIZE:
                self._pinv.clear()
            pinv = self._pinv[key] = np.linalg.pinv(B)
        out[REFERENCE_INPUT] = pinv @ rhs
        out[REFERENCE_ACCELERATION] = sample.acceleration
        return out


def split_reference(reference: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(x_sr, u_r, acceleration) from a ``reference`` vector; ``ValueError`` on a wrong size."""
    r = np.asarray(reference, dtype=float)
    if r.shape != (REFERENCE_SIZE,):
        raise ValueError(f"reference must have {REFERENCE_SIZE} entries, got shape {r.shape}")
    return r[REFERENCE_STATE], r[REFERENCE_INPUT], r[REFERENCE_ACCELERATION]


class ReferenceSource(LeafSystem):
    """Evaluates a trajectory at the context time and publishes the error model's reference.

    Inputs
    ------
    None.

    Outputs
    -------
    reference : 27
        [x_sr (20); u_r (4); (ẍ_r, ÿ_r, z̈_r) (3)], layout in the module docstring.
    reference_state : 20
        x_sr (2.60) [m, rad, m/s, rad/s].
    reference_input : 4
        u_r (2.61) [N, N, N·m, N·m].
    reference_acceleration : 3
        (ẍ_r, ÿ_r, z̈_r) [m/s²].

    State
    -----
    None (a pure function of time).

    Parameters
    ----------
    trajectory : anything with ``evaluate(t) -> TrajectorySample``.
    params : plant parameters used for the equilibrium and u_r (default Table 1).
    equilibrium : hover equilibrium (default: solved from ``params``).
    sample_time : the sample time t_s [s] of the controllers that read ``reference`` (offset 0),
        or None (default). With it, ``reference`` at t = k·t_s (exactly) is a row of a
        :class:`~tiltrotor_drake.model.reference_grid.ReferenceGrid` (:attr:`grid`, computed
        ``chunk`` samples at a time; an MPC can share it for its horizon); at any other time it
        is computed per call, as without it. The grid assumes a trajectory that does not change
        during the run (not one turned live from a slider).
    chunk : grid rows computed at a time (with ``sample_time``).
    reference : ``dissertation`` ((2.60–2.61), default) or ``full_state``.
    """

    def __init__(
        self,
        trajectory: Trajectory,
        params: TiltrotorParams | None = None,
        equilibrium: Equilibrium | None = None,
        sample_time: float | None = None,
        chunk: int = 256,
        reference: str = "dissertation",
    ) -> None:
        super().__init__()
        if not hasattr(trajectory, "evaluate"):
            raise ValueError(f"trajectory must have evaluate(t), got {type(trajectory).__name__}")
        #: The reference kind, ``dissertation`` or ``full_state``.
        self.reference = validate_reference_kind(reference)
        self.trajectory = trajectory
        self.params = params if params is not None else TiltrotorParams()
        self.equilibrium = equilibrium if equilibrium is not None else hover_equilibrium(self.params)
        self._fast = _FastReference(trajectory, self.params, self.equilibrium)
        #: The grid of ``reference`` at t = k·t_s (None without ``sample_time``).
        self.grid: ReferenceGrid | None = None
        if sample_time is not None:
            self.grid = ReferenceGrid(trajectory, self.params, self.equilibrium, sample_time, chunk, self.reference)
        self._reference = self.DeclareVectorOutputPort(
            name="reference", size=REFERENCE_SIZE, calc=self._calc_reference, prerequisites_of_calc={self.time_ticket()}
        )
        self._state = self.DeclareVectorOutputPort(
            name="reference_state", size=dynamics.NX, calc=self._calc_state, prerequisites_of_calc={self.time_ticket()}
        )
        self._input = self.DeclareVectorOutputPort(
            name="reference_input", size=dynamics.NU, calc=self._calc_input, prerequisites_of_calc={self.time_ticket()}
        )
        self._acceleration = self.DeclareVectorOutputPort(
            name="reference_acceleration", size=3, calc=self._calc_acceleration,
            prerequisites_of_calc={self.time_ticket()},
        )

    def get_reference_output_port(self):
        return self._reference

    def _vector(self, context) -> NDArray[np.float64]:
        t = context.get_time()
        if self.grid is not None:
            k = self.grid.index(t)
            if k is not None:
                return self.grid.row(k)
        if self.reference == "full_state":
            return _full_state_vector(self.trajectory, t, self.params, self.equilibrium)
        return self._fast.vector(t)

    def _calc_reference(self, context, output: BasicVector) -> None:
        output.SetFromVector(self._vector(context))

    def _calc_state(self, context, output: BasicVector) -> None:
        if self.reference == "full_state":
            output.SetFromVector(self._vector(context)[REFERENCE_STATE])
            return
        output.SetFromVector(reference_state(self.trajectory.evaluate(context.get_time()), self.equilibrium))

    def _calc_input(self, context, output: BasicVector) -> None:
        if self.reference == "full_state":
            output.SetFromVector(self._vector(context)[REFERENCE_INPUT])
            return
        sample = self.trajectory.evaluate(context.get_time())
        output.SetFromVector(reference_input(sample, self.equilibrium, self.params))

    def _calc_acceleration(self, context, output: BasicVector) -> None:
        output.SetFromVector(np.asarray(self.trajectory.evaluate(context.get_time()).acceleration, dtype=float))
