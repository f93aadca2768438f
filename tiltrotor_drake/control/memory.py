"""The sampled MPC's memory between samples, defined once for the math, the kernel and the Drake system.

:class:`ControllerMemory` is the record — the integral states ξ (world frame), ũ(k−1), the last
plan and its age, the reference governor's offset — and :class:`MemoryLayout` the flat vector it
is kept in (a Drake discrete-state group; the sample kernel of :mod:`.fast_mpc` reads and writes
the same vector through :meth:`MemoryLayout.offsets`)::

    [ξ (4) | ũ(k−1) (4) | plan moves (4·M) | plan age | plan valid | governor offset (8)]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tiltrotor_drake.control.heading import GOVERNOR_SIZE
from tiltrotor_drake.control.mpc import Plan


@dataclass(frozen=True)
class ControllerMemory:
    """What the sampled MPC keeps from one sample to the next.

    Attributes
    ----------
    integral : (4,) ξ, the integrals of the x, y, z, ψ errors, world frame [m·s, rad·s].
    u_error : (4,) ũ(k−1), the last applied error input [N, N·m].
    plan : the last accepted plan (moves (M, 4) and age), or None.
    governor : (8,) the reference governor's offset (:class:`~tiltrotor_drake.control.heading.ReferenceGovernor`).
    """

    integral: NDArray[np.float64]
    u_error: NDArray[np.float64]
    plan: Plan | None
    governor: NDArray[np.float64]


@dataclass(frozen=True)
class MemoryLayout:
    """Where each part of a :class:`ControllerMemory` sits in the flat memory vector (control horizon M)."""

    control_horizon: int

    @property
    def plan_size(self) -> int:
        """4·M, the entries of the plan's moves."""
        return 4 * self.control_horizon

    @property
    def integral(self) -> slice:
        """ξ (4)."""
        return slice(0, 4)

    @property
    def u_error(self) -> slice:
        """ũ(k−1) (4)."""
        return slice(4, 8)

    @property
    def plan(self) -> slice:
        """The plan's moves (4·M)."""
        return slice(8, 8 + self.plan_size)

    @property
    def age(self) -> int:
        """The plan's age [samples]."""
        return 8 + self.plan_size

    @property
    def valid(self) -> int:
        """1 when a plan is kept, else 0."""
        return self.age + 1

    @property
    def governor(self) -> slice:
        """The governor's offset (8)."""
        return slice(self.age + 2, self.age + 2 + GOVERNOR_SIZE)

    @property
    def size(self) -> int:
        """The length of the memory vector."""
        return self.governor.stop

    def offsets(self) -> NDArray[np.float64]:
        """[ξ, ũ(k−1), plan, age, valid, governor] start indices, for the sample kernel."""
        return np.array([self.integral.start, self.u_error.start, self.plan.start, self.age, self.valid,
                         self.governor.start], dtype=float)

    def pack(self, memory: ControllerMemory) -> NDArray[np.float64]:
        """The memory vector of ``memory``."""
        out = np.zeros(self.size)
        out[self.integral] = memory.integral
        out[self.u_error] = memory.u_error
        if memory.plan is not None:
            out[self.plan] = np.asarray(memory.plan.moves).reshape(-1)
            out[self.age], out[self.valid] = memory.plan.age, 1.0
        out[self.governor] = memory.governor
        return out

    def unpack(self, vector: NDArray[np.float64]) -> ControllerMemory:
        """The record held in ``vector`` (copies)."""
        v = np.asarray(vector, dtype=float)
        if v.shape != (self.size,):
            raise ValueError(f"a memory vector of M = {self.control_horizon} has {self.size} entries, got {v.shape}")
        plan = Plan(v[self.plan].reshape(self.control_horizon, 4).copy(), int(v[self.age])) \
            if v[self.valid] > 0.5 else None
        return ControllerMemory(v[self.integral].copy(), v[self.u_error].copy(), plan, v[self.governor].copy())
