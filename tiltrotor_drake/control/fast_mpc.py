"""One MPC controller sample in one numba call: heading frame, hard QP, integral, memory (issue 14).

:class:`~tiltrotor_drake.systems.mpc_controller.MpcController` spends more time between
its steps than in them when each step is a dozen Python and numpy calls: every one of
them runs with caches that the integrator has just emptied. :func:`sample` does the whole
common case in one call — :func:`.fast_heading.prepare` (error, governor, heading frame),
the fused hard QP of :mod:`.fast_qp` (build, relaxation, shortcut, DAQP's C entry, check),
ξ(k+1) from the integral rows of the sampled model, :func:`.fast_heading.finish` and the
controller's next memory, log and predicted positions — and says whether the hard QP
gave the input. When it did not, the caller takes the Python path for that sample (soft QP,
shifted plan, LQR), which starts from the same hard-QP result (:func:`hard_result`).

:class:`SampleKernel` holds the constants (the integral rows, the log codes) and the
output vector. The numpy path of the controller stays the reference; the tests compare
the two sample by sample.
"""

from __future__ import annotations

import sys

import numpy as np
from numba import njit
from numpy.typing import NDArray

from tiltrotor_drake.control import fast_heading
from tiltrotor_drake.control.fast_qp import (
    _H_HN,
    _H_N,
    _H_NZ,
    _H_OPTS,
    _O_HAS_DAQP,
    _O_INCREMENTAL,
    _R_ACTIVE,
    _R_BY,
    _R_C,
    _R_EXIT,
    _R_FEAS,
    _R_ITER,
    _R_OBJ,
    _R_VIOL,
    _B_out,
    _B_pred,
    _seg,
    _step,
    fused_result,
)
from tiltrotor_drake.control.kernel_call import KernelCall
from tiltrotor_drake.model.reference_grid import REFERENCE_ACCELERATION, REFERENCE_STATE

# Constants vector ``k`` of :func:`sample`: the integral rows of A_z(0) (4 × 24) and B_z (4 × 4), the integral
# box and its clamp flag, the log codes, then the columns of x_r and a_r in a reference grid row (given at run
# time: a compiled constant would not see a change of reference_grid.py, which is no kernel file).
_K_A, _K_B, _K_LO, _K_HI, _K_CLAMP, _K_BACKEND, _K_OPTIMAL, _K_LEVEL = 0, 96, 112, 116, 120, 121, 122, 123
_K_COLUMNS = 124
_K_SIZE = 128
#: Entries of the log (``LOG_FIELDS`` of control.mpc) written by :func:`sample`.
_LOG_SIZE = 9


@njit(cache=True)
def sample(ci, cf, wk, k, x, ref, memory, gov, states, accs, res, out) -> bool:
    """One controller sample; True when the hard QP gave the input (then ``out`` holds the update).

    ``ci, cf, wk`` the MPC's :class:`~.fast_qp.FastQp` arrays; ``k`` constants
    (:class:`SampleKernel`); ``x`` plant state (20); ``ref`` the 27-entry reference vector;
    ``memory`` the controller's memory (ξ (4), ũ(k−1) (4), plan (4M), age, valid, governor (8));
    ``gov`` the governor vector; ``states`` (N, 20), ``accs`` (K, 3) the world-frame horizon
    reference; ``res`` receives [u; ũ(k); z; P·z + f] (:meth:`~.fast_qp.FastQp.step`);
    ``out`` = [new memory; log (9); predicted positions (3N)] (the log's solve time is left 0).
    """
    N, n, nz = ci[_H_HN], ci[_H_N], ci[_H_NZ]
    opts = ci[ci[_H_OPTS]:]
    if opts[_O_HAS_DAQP] == 0:
        return False
    mem = memory.copy()
    m0 = 8 + nz
    g0 = m0 + 2
    x_error, x_ref, acc, d, psi_r = fast_heading.prepare(x, ref[0:20], mem[0:4], mem[g0:], gov, states, accs)
    u_prev = np.zeros(4)
    if opts[_O_INCREMENTAL] != 0:
        u_prev[:] = mem[4:8]
    u_ref = ref[20:24].copy()
    _step(ci, cf, wk, x_error, u_prev, u_ref, x_ref.ravel(), acc.ravel(), res)
    qp = _seg(wk, ci, _B_out)  # the step's results (_R_*)
    by = qp[_R_BY]
    if not (by == 0.0 or (by == 1.0 and qp[_R_EXIT] == 1.0 and qp[_R_FEAS] == 1.0)):
        return False
    # ξ(k+1) = [A_z(0)·x̃(k) + B_z·ũ(k)]_{20:24} (2.63–2.65), clipped with the anti-windup limit
    xi = np.empty(4)
    for r in range(4):
        s = 0.0
        for j in range(24):
            s += k[_K_A + 24 * r + j] * x_error[j]
        t = 0.0
        for j in range(4):
            t += k[_K_B + 4 * r + j] * res[4 + j]
        v = s + t
        if k[_K_CLAMP] != 0.0:
            v = min(max(v, k[_K_LO + r]), k[_K_HI + r])
        xi[r] = v
    pred = _seg(wk, ci, _B_pred).reshape((N, n))
    xi_world, positions, _ = fast_heading.finish(xi, x_ref, pred, psi_r)
    for i in range(4):
        out[i] = xi_world[i]
        out[4 + i] = res[4 + i]
    for a in range(nz):
        out[8 + a] = res[8 + a]
    out[m0] = 0.0  # plan age
    out[m0 + 1] = 1.0  # plan valid
    for i in range(8):
        out[g0 + i] = d[i]
    L = g0 + 8
    out[L] = 0.0
    out[L + 1] = k[_K_BACKEND]
    out[L + 2] = k[_K_OPTIMAL]
    out[L + 3] = qp[_R_ITER]
    out[L + 4] = qp[_R_ACTIVE]
    out[L + 5] = k[_K_LEVEL]
    out[L + 6] = qp[_R_OBJ] + qp[_R_C]
    out[L + 7] = -1.0
    out[L + 8] = qp[_R_VIOL]
    for i in range(3 * N):
        out[L + _LOG_SIZE + i] = positions[i]
    return True


@njit(cache=True)
def sample_on_grid(ci, cf, wk, k, x, ref, memory, gov, rows, res, out) -> bool:
    """:func:`sample` with the horizon reference taken from ``rows``: the reference grid's rows k…k+N
    (N + 1, 27; :meth:`~tiltrotor_drake.model.reference_grid.ReferenceGrid.rows`), i.e. x_r(k+1…k+N) and
    a_r(k…k+N−1), copied here as :meth:`~tiltrotor_drake.model.reference_grid.ReferenceGrid.horizon` does."""
    x0, x1, a0, a1 = int(k[_K_COLUMNS]), int(k[_K_COLUMNS + 1]), int(k[_K_COLUMNS + 2]), int(k[_K_COLUMNS + 3])
    return sample(ci, cf, wk, k, x, ref, memory, gov, rows[1:, x0:x1].copy(), rows[:-1, a0:a1].copy(), res, out)


#: Said once on stderr when the MPC kernels have no on-disk cache yet (no silent wait on a fresh install).
COMPILE_MESSAGE = "tiltrotor_drake: compiling the MPC kernels once (the first sample waits for it, ~20 s); cached afterwards"
_announced = False


def announce_compile() -> bool:
    """Print :data:`COMPILE_MESSAGE` once per process when a controller sample kernel (:func:`sample`,
    :func:`sample_on_grid`) is not cached; True if printed."""
    global _announced
    from tiltrotor_drake.model.kernel import _is_cached

    if _announced or (_is_cached(sample) and _is_cached(sample_on_grid)):
        return False
    _announced = True
    print(COMPILE_MESSAGE, file=sys.stderr, flush=True)
    return True


class SampleKernel:
    """Constants and output of :func:`sample` for one MPC (``mpc``: an I- or NI-SSMPC whose hard QP is fused).

    :attr:`memory`, :attr:`log` and :attr:`positions` are views of :attr:`out`; :attr:`result` is the
    hard QP's [u; ũ(k); z; P·z + f] of the last call (``result[0:4]`` the input to hold).
    """

    def __init__(self, mpc, n_memory: int, backend_code: int, optimal_code: int, level_code: int) -> None:
        announce_compile()
        A, B, lo, hi = mpc.integral_rows()
        k = np.zeros(_K_SIZE)
        k[_K_A:_K_B] = A.reshape(-1)
        k[_K_B:_K_LO] = B.reshape(-1)
        k[_K_LO:_K_HI] = lo
        k[_K_HI:_K_CLAMP] = hi
        k[_K_CLAMP] = 1.0 if mpc._clamp_integral else 0.0
        k[_K_BACKEND], k[_K_OPTIMAL], k[_K_LEVEL] = backend_code, optimal_code, level_code
        k[_K_COLUMNS:_K_SIZE] = (REFERENCE_STATE.start, REFERENCE_STATE.stop,
                                 REFERENCE_ACCELERATION.start, REFERENCE_ACCELERATION.stop)
        self.k = k
        self.fast = mpc._fast
        self.n_memory = n_memory
        self.out = np.zeros(n_memory + _LOG_SIZE + 3 * mpc.N)
        self.result = np.zeros(self.fast.result_size)
        self.memory = self.out[:n_memory]
        self.log = self.out[n_memory:n_memory + _LOG_SIZE]
        self.positions = self.out[n_memory + _LOG_SIZE:]
        # The controller passes the same kinds of arrays every sample (its ports, its discrete state, the grid's
        # rows): from the second sample on the kernels are called without numba's dispatch.
        self._sample, self._on_grid = KernelCall(sample), KernelCall(sample_on_grid)

    def __call__(self, x, ref, memory, gov, states, accs) -> bool:
        f = self.fast
        return self._sample(f.ci, f.cf, f.wk, self.k, x, ref, memory, gov, states, accs, self.result, self.out)

    def on_grid(self, x, ref, memory, gov, rows) -> bool:
        """The same sample with the horizon reference from the grid's rows k…k+N (:func:`sample_on_grid`)."""
        f = self.fast
        return self._on_grid(f.ci, f.cf, f.wk, self.k, x, ref, memory, gov, rows, self.result, self.out)


def hard_result(fast, result: NDArray[np.float64], elapsed: float):
    """(QpResult, c) of the hard QP that :func:`sample` left in ``fast``'s buffers (for its failure path)."""
    hard, c = fused_result(fast, fast.out.tolist(), result, elapsed)
    return hard, c
