"""One MPC controller sample in one numba call: heading frame, hard QP, integral, memory.

A sampled controller that makes a dozen Python and numpy calls per sample spends more time
between its QP solves than in them. :func:`sample` does the whole common case in one call —
:func:`.fast_heading.prepare` (error, governor, heading frame), the fused hard QP of
:mod:`.qp_step_kernels` (build, relaxation, shortcut, DAQP's C entry, check), ξ(k+1) from the
integral rows of the sampled model, :func:`.fast_heading.finish` and the controller's next
memory (:class:`~.memory.MemoryLayout`), log and predicted positions — and says whether the hard
QP gave the input. When it did not, the caller (:class:`~.sampled.SampledMpc`) takes the Python
path for that sample (soft QP, shifted plan, LQR), which starts from the same hard-QP result
(:meth:`SampleKernel.hard_result`).

:class:`SampleKernel` holds the constants (the integral rows, the log codes, the memory layout)
and the output vector. The Python path of :class:`~.sampled.SampledMpc` stays the reference; the
tests compare the two sample by sample.
"""

from __future__ import annotations

import sys

import numpy as np
from numba import njit

from tiltrotor_drake.control import fast_heading
from tiltrotor_drake.control.fast_qp import fused_result
from tiltrotor_drake.control.memory import MemoryLayout
from tiltrotor_drake.control.qp_layout import (
    H_HN,
    H_N,
    H_NZ,
    H_OPTS,
    O_HAS_DAQP,
    R_ACTIVE,
    R_BY,
    R_C,
    R_EXIT,
    R_FEAS,
    R_ITER,
    R_OBJ,
    R_RELAXED,
    R_VIOL,
    B_out,
    B_pred,
    seg,
)
from tiltrotor_drake.control.qp_step_kernels import qp_step
from tiltrotor_drake.model.reference_grid import REFERENCE_ACCELERATION, REFERENCE_STATE

# Constants vector ``k`` of :func:`sample`: the integral rows of A_z(0) (4 × 24) and B_z (4 × 4), the integral
# box and its clamp flag, the log codes, the columns of x_r and a_r in a reference grid row (given at run time:
# a compiled constant would not see a change of reference_grid.py, which is no kernel file), and the memory
# layout's offsets (MemoryLayout.offsets).
_K_A, _K_B, _K_LO, _K_HI, _K_CLAMP, _K_BACKEND, _K_OPTIMAL, _K_LEVEL = 0, 96, 112, 116, 120, 121, 122, 123
_K_COLUMNS = 124
_K_MEMORY = 128
_K_SIZE = 134
#: Entries of the log (``LOG_FIELDS`` of control.mpc) written by :func:`sample`.
LOG_SIZE = 10


@njit(cache=True)
def _next_integral(k, x_error, u_error):
    """ξ(k+1) = [A_z(0)·x̃(k) + B_z·ũ(k)]_{20:24} (2.63–2.65), clipped with the anti-windup limit."""
    xi = np.empty(4)
    for r in range(4):
        s = 0.0
        for j in range(24):
            s += k[_K_A + 24 * r + j] * x_error[j]
        t = 0.0
        for j in range(4):
            t += k[_K_B + 4 * r + j] * u_error[j]
        v = s + t
        if k[_K_CLAMP] != 0.0:
            v = min(max(v, k[_K_LO + r]), k[_K_HI + r])
        xi[r] = v
    return xi


@njit(cache=True)
def _write_log(k, qp, out, first):
    """The log (``LOG_FIELDS``) of an accepted hard QP at ``out[first:]`` (the solve time left 0)."""
    out[first] = 0.0
    out[first + 1] = k[_K_BACKEND]
    out[first + 2] = k[_K_OPTIMAL]
    out[first + 3] = qp[R_ITER]
    out[first + 4] = qp[R_ACTIVE]
    out[first + 5] = k[_K_LEVEL]
    out[first + 6] = qp[R_OBJ] + qp[R_C]
    out[first + 7] = -1.0
    out[first + 8] = qp[R_VIOL]
    out[first + 9] = qp[R_RELAXED]


@njit(cache=True)
def sample(ci, cf, wk, k, x, ref, memory, gov, states, accs, res, out) -> bool:
    """One controller sample; True when the hard QP gave the input (then ``out`` holds the update).

    ``ci, cf, wk`` the MPC's :class:`~.fast_qp.FastQp` arrays; ``k`` constants
    (:class:`SampleKernel`); ``x`` plant state (20); ``ref`` the 27-entry reference vector;
    ``memory`` the controller's memory vector (:class:`~.memory.MemoryLayout`); ``gov`` the governor
    vector; ``states`` (N, 20), ``accs`` (K, 3) the world-frame horizon reference; ``res`` receives
    [u; ũ(k); z; P·z + f] (:meth:`~.fast_qp.FastQp.step`); ``out`` = [new memory; log (10);
    predicted positions (3N)] (the log's solve time is left 0).
    """
    N, n, nz = ci[H_HN], ci[H_N], ci[H_NZ]
    opts = ci[ci[H_OPTS]:]
    if opts[O_HAS_DAQP] == 0:
        return False
    mem = memory.copy()
    i0, u0, p0 = int(k[_K_MEMORY]), int(k[_K_MEMORY + 1]), int(k[_K_MEMORY + 2])
    a0, v0, g0 = int(k[_K_MEMORY + 3]), int(k[_K_MEMORY + 4]), int(k[_K_MEMORY + 5])
    x_error, x_ref, acc, d, psi_r = fast_heading.prepare(x, ref[0:20], mem[i0:i0 + 4], mem[g0:g0 + 8], gov, states,
                                                         accs)
    u_prev = mem[u0:u0 + 4].copy()  # ũ(k−1): the I-SSMPC's state; for NI-SSMPC read by input-increment rows only
    u_ref = ref[20:24].copy()
    qp_step(ci, cf, wk, x_error, u_prev, u_ref, x_ref.ravel(), acc.ravel(), psi_r, res)
    qp = seg(wk, ci, B_out)  # the step's results (R_*)
    by = qp[R_BY]
    if not (by == 0.0 or (by == 1.0 and qp[R_EXIT] == 1.0 and qp[R_FEAS] == 1.0)):
        return False
    xi = _next_integral(k, x_error, res[4:8])
    pred = seg(wk, ci, B_pred).reshape((N, n))
    xi_world, positions, _ = fast_heading.finish(xi, x_ref, pred, psi_r)
    for i in range(4):
        out[i0 + i] = xi_world[i]
        out[u0 + i] = res[4 + i]
    for a in range(nz):
        out[p0 + a] = res[8 + a]
    out[a0] = 0.0  # plan age
    out[v0] = 1.0  # plan valid
    for i in range(8):
        out[g0 + i] = d[i]
    first = memory.shape[0]
    _write_log(k, qp, out, first)
    for i in range(3 * N):
        out[first + LOG_SIZE + i] = positions[i]
    return True


@njit(cache=True)
def sample_on_grid(ci, cf, wk, k, x, ref, memory, gov, rows, res, out) -> bool:
    """:func:`sample` with the horizon reference taken from ``rows``: the reference grid's rows k…k+N
    (N + 1, 27; :meth:`~tiltrotor_drake.model.reference_grid.ReferenceGrid.rows`), i.e. x_r(k+1…k+N) and
    a_r(k…k+N−1), copied here as :meth:`~tiltrotor_drake.model.reference_grid.ReferenceGrid.horizon` does."""
    x0, x1, a0, a1 = int(k[_K_COLUMNS]), int(k[_K_COLUMNS + 1]), int(k[_K_COLUMNS + 2]), int(k[_K_COLUMNS + 3])
    return sample(ci, cf, wk, k, x, ref, memory, gov, rows[1:, x0:x1].copy(), rows[:-1, a0:a1].copy(), res, out)


#: Said once on stderr when the MPC kernels have no on-disk cache yet (no silent wait on a fresh install).
COMPILE_MESSAGE = ("tiltrotor_drake: compiling the MPC kernels once (the first sample waits for it, 1–2 minutes); "
                   "cached afterwards")
_announced = False


def announce_compile() -> bool:
    """Print :data:`COMPILE_MESSAGE` once per process when a controller sample kernel (:func:`sample`,
    :func:`sample_on_grid`) is not cached; True if printed."""
    global _announced
    from tiltrotor_drake.model.kernel import has_cache_index

    if _announced or (has_cache_index(sample) and has_cache_index(sample_on_grid)):
        return False
    _announced = True
    print(COMPILE_MESSAGE, file=sys.stderr, flush=True)
    return True


class SampleKernel:
    """Constants and output of :func:`sample` for one MPC (``mpc``: an I- or NI-SSMPC whose hard QP is fused).

    :attr:`memory`, :attr:`log` and :attr:`positions` are views of :attr:`out`; :attr:`result` is the
    hard QP's [u; ũ(k); z; P·z + f] of the last call (``result[0:4]`` the input to hold).
    """

    def __init__(self, mpc, layout: MemoryLayout, backend_code: int, optimal_code: int, level_code: int) -> None:
        announce_compile()
        A, B, lo, hi = mpc.integral_rows()
        k = np.zeros(_K_SIZE)
        k[_K_A:_K_B] = A.reshape(-1)
        k[_K_B:_K_LO] = B.reshape(-1)
        k[_K_LO:_K_HI] = lo
        k[_K_HI:_K_CLAMP] = hi
        k[_K_CLAMP] = 1.0 if mpc.clamps_integral else 0.0
        k[_K_BACKEND], k[_K_OPTIMAL], k[_K_LEVEL] = backend_code, optimal_code, level_code
        k[_K_COLUMNS:_K_MEMORY] = (REFERENCE_STATE.start, REFERENCE_STATE.stop,
                                   REFERENCE_ACCELERATION.start, REFERENCE_ACCELERATION.stop)
        k[_K_MEMORY:_K_SIZE] = layout.offsets()
        self.k = k
        self.fast = mpc.qp
        n_memory = layout.size
        self.out = np.zeros(n_memory + LOG_SIZE + 3 * mpc.N)
        self.result = np.zeros(self.fast.result_size)
        self.memory = self.out[:n_memory]
        self.log = self.out[n_memory:n_memory + LOG_SIZE]
        self.positions = self.out[n_memory + LOG_SIZE:]

    def __call__(self, x, ref, memory, gov, states, accs) -> bool:
        f = self.fast
        return sample(f.ci, f.cf, f.wk, self.k, x, ref, memory, gov, states, accs, self.result, self.out)

    def on_grid(self, x, ref, memory, gov, rows) -> bool:
        """The same sample with the horizon reference from the grid's rows k…k+N (:func:`sample_on_grid`)."""
        f = self.fast
        return sample_on_grid(f.ci, f.cf, f.wk, self.k, x, ref, memory, gov, rows, self.result, self.out)

    def hard_result(self, elapsed: float):
        """(QpResult, c) of the hard QP that the last call left in the buffers (for its failure path)."""
        return fused_result(self.fast, self.fast.out.tolist(), self.result.copy(), elapsed)
