"""The MPC as a sampled controller runs it: one public call per sample, memory in, memory out.

:class:`SampledMpc` is the per-sample interface that the Drake system
(:class:`~tiltrotor_drake.systems.mpc_controller.MpcController`) calls. From the plant state, the
reference (the reference source's 27-entry layout), the horizon reference and the memory vector
(:class:`~.memory.MemoryLayout`) it makes

1. the error to the governed reference (the true reference while the error is inside the
   governor's bounds) in the frame of that reference's heading ψ_r, so that the ψ = 0 model and
   terminal cost hold at any heading (:mod:`.heading`, fused in :mod:`.fast_heading`);
2. the MPC sample (:meth:`~.mpc.IncrementalMpc.solve` / :meth:`~.mpc.NonIncrementalMpc.solve`, its
   fallback ladder included), the world-frame constraint blocks rotated by ψ_r;
3. ξ(k+1), the next memory, the log (:data:`~.mpc.LOG_FIELDS`) and the predicted world-frame
   positions.

When the MPC's hard QP is fused with DAQP, the common sample (hard QP accepted) is one numba call
(:mod:`.fast_mpc`); any other sample takes the Python path from the same hard-QP result. The two
paths give the same numbers (the tests compare them sample by sample).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tiltrotor_drake.control import fast_heading, fast_mpc
from tiltrotor_drake.control.heading import ReferenceGovernor
from tiltrotor_drake.control.kinds import ControllerKind
from tiltrotor_drake.control.memory import MemoryLayout
from tiltrotor_drake.control.mpc import LOG_FIELDS, FallbackLevel, IncrementalMpc, NonIncrementalMpc, Plan
from tiltrotor_drake.control.qp import QpStatus
from tiltrotor_drake.model.reference_grid import REFERENCE_ACCELERATION as _A_R
from tiltrotor_drake.model.reference_grid import REFERENCE_INPUT as _U_R
from tiltrotor_drake.model.reference_grid import REFERENCE_STATE as _X_R


@dataclass(frozen=True)
class SampleOutput:
    """One sample's result: ``u`` (4) the input to hold [N, N·m], ``memory`` the next memory vector,
    ``log`` (len(LOG_FIELDS)) and ``positions`` (3·N) the predicted world-frame positions [m]. On the kernel
    path the arrays are views of the kernel's buffers, valid until the next sample."""

    u: NDArray[np.float64]
    memory: NDArray[np.float64]
    log: NDArray[np.float64]
    positions: NDArray[np.float64]


class SampledMpc:
    """An I-SSMPC or NI-SSMPC with its heading frame, governor and memory (see the module docstring).

    Parameters
    ----------
    mpc : IncrementalMpc or NonIncrementalMpc.
    governor : the bound on the error handed to the MPC (default: none).
    use_kernel : run the common sample as one numba call when the hard QP is fused (False: always
        the Python path, the kernel's reference).
    """

    def __init__(self, mpc: IncrementalMpc | NonIncrementalMpc, governor: ReferenceGovernor | None = None,
                 use_kernel: bool = True) -> None:
        if not isinstance(mpc, IncrementalMpc | NonIncrementalMpc):
            raise ValueError(f"mpc must be an IncrementalMpc or NonIncrementalMpc, got {type(mpc).__name__}")
        self.mpc = mpc
        self.governor = governor if governor is not None else ReferenceGovernor()
        self._governor_vector = fast_heading.governor_vector(self.governor)
        self._incremental = mpc.design.kind is ControllerKind.I_SSMPC
        #: Where the memory vector keeps each part.
        self.layout = MemoryLayout(mpc.M)
        self._kernel = None
        if use_kernel and mpc.fused_active:
            self._kernel = fast_mpc.SampleKernel(mpc, self.layout, mpc.settings.backend.code, int(QpStatus.OPTIMAL),
                                                 int(FallbackLevel.HARD_QP))

    @property
    def kernel(self) -> fast_mpc.SampleKernel | None:
        """The one-call sample kernel (None when the hard QP is not fused or ``use_kernel`` was False)."""
        return self._kernel

    @property
    def log_size(self) -> int:
        """Entries of the log (:data:`~.mpc.LOG_FIELDS`)."""
        return len(LOG_FIELDS)

    def sample(self, x: NDArray[np.float64], ref: NDArray[np.float64], memory: NDArray[np.float64],
               states: NDArray[np.float64], accs: NDArray[np.float64]) -> SampleOutput:
        """One sample from the plant state ``x`` (20), the reference ``ref`` (27), the ``memory`` vector and the
        world-frame horizon reference: ``states`` (N, 20) x_r(k+1…k+N), ``accs`` (3,) or (K, 3) a_r(k…)."""
        kernel = self._kernel
        failed = None
        if kernel is not None and self.mpc.fused_active:
            t0 = time.perf_counter()
            if kernel(x, ref, memory, self._governor_vector, states, accs.reshape(-1, 3)):
                return self._accepted(kernel, t0)
            failed = kernel.hard_result(time.perf_counter() - t0)
        return self._python_sample(x, ref, memory, states, accs, failed)

    def sample_on_grid(self, x: NDArray[np.float64], ref: NDArray[np.float64], memory: NDArray[np.float64],
                       rows: NDArray[np.float64]) -> SampleOutput:
        """:meth:`sample` with the horizon reference from a reference grid's rows k…k+N (N + 1, 27)."""
        kernel = self._kernel
        if kernel is not None and self.mpc.fused_active:
            t0 = time.perf_counter()
            if kernel.on_grid(x, ref, memory, self._governor_vector, rows):
                return self._accepted(kernel, t0)
            failed = kernel.hard_result(time.perf_counter() - t0)
        else:
            failed = None
        return self._python_sample(x, ref, memory, rows[1:, _X_R].copy(), rows[:-1, _A_R].copy(), failed)

    @staticmethod
    def _accepted(kernel, t0: float) -> SampleOutput:
        kernel.log[0] = time.perf_counter() - t0
        return SampleOutput(kernel.result[0:4], kernel.memory, kernel.log, kernel.positions)

    def _python_sample(self, x, ref, memory, states, accs, failed) -> SampleOutput:
        """The sample in Python (the kernel's reference), from the kernel's failed hard QP when ``failed``."""
        mpc, lay = self.mpc, self.layout
        u_r = ref[_U_R]
        plan = Plan(memory[lay.plan].reshape(mpc.M, 4).copy(), int(memory[lay.age])) \
            if memory[lay.valid] > 0.5 else None
        u_prev = memory[lay.u_error].copy()
        acc_shape = np.shape(accs)
        x_error, x_ref, acc, governor, psi_r = fast_heading.prepare(
            x, ref[_X_R], memory[lay.integral], memory[lay.governor], self._governor_vector, states,
            np.reshape(accs, (-1, 3)))
        acc = acc.reshape(acc_shape)
        if failed is not None:
            hard, c = failed
            step = mpc.fallback(hard, c, x_error, u_r, u_prev if self._incremental else None, plan,
                                time.perf_counter() - hard.solve_time_s)
        elif self._incremental:
            step = mpc.solve(x_error, u_prev, u_r, x_ref, acc, plan, psi_r)
        else:
            step = mpc.solve(x_error, u_r, x_ref, acc, plan, psi_r, u_prev)
        xi_world, positions, finite = fast_heading.finish(mpc.next_integral(x_error, step.u_error), x_ref,
                                                          step.predicted_states, psi_r)
        if not finite:  # levels 2–3: the governed reference positions
            positions = (states[:, 0:3] + governor[0:3]).reshape(-1)
        new_memory = np.zeros(lay.size)
        new_memory[lay.integral] = xi_world
        new_memory[lay.u_error] = step.u_error
        if step.plan is not None:
            new_memory[lay.plan] = step.plan.moves.reshape(-1)
            new_memory[lay.age], new_memory[lay.valid] = step.plan.age, 1.0
        new_memory[lay.governor] = governor
        return SampleOutput(np.asarray(step.u, dtype=float), new_memory, step.log_vector(), positions)

    def next_integral(self, x_error: NDArray[np.float64], u_error: NDArray[np.float64]) -> NDArray[np.float64]:
        """ξ(k+1) in the heading frame (see :meth:`~.mpc.IncrementalMpc.next_integral`)."""
        return self.mpc.next_integral(x_error, u_error)
