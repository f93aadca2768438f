"""The MPC's hard QP built and checked in place by numba kernels (the fast path of :mod:`.mpc`).

:meth:`FastQp.build` computes, for one sample, exactly what
:meth:`~tiltrotor_drake.control.mpc._SsMpc.qp_data` computes — A_z(a) from the affine
basis, the prediction P, the free response f = Q·x̂(k), H = 2(PᵀW_yP + W_u),
g = 2PᵀW_y·f, the constant fᵀW_y f, the input bounds, the state rows (4.20) with the
constraint-horizon tail — into buffers allocated once, in one numba call (only vectors
and the a-dependent matrices change per sample; nothing is allocated). The same math
in another summation order: the two agree to rounding (≈1e-14 relative, checked by the
tests against the numpy reference path).

:meth:`FastQp.solve_unconstrained` is an exact shortcut for a strictly convex QP: the
unconstrained minimizer z* = −H⁻¹g (Cholesky) is the QP's solution whenever it meets
every bound and row (all multipliers zero satisfy the KKT conditions); then no solver
is called. :meth:`FastQp.check` is :func:`~tiltrotor_drake.control.qp.check_solution`
on the buffers, and also writes the predicted states P·z + f.

:meth:`FastQp.step` (with :meth:`FastQp.bind_daqp`) is the whole hard QP of a sample in
one numba call: build, relaxation, shortcut, DAQP's C entry ``daqp_quadprog``
(:mod:`.daqp_c`) warm-started from the last working set, check, and the sample's result
vector [u; ũ(k); z; P·z + f]; :func:`daqp_step` and :func:`fused_result` turn it into
the :class:`~tiltrotor_drake.control.qp.QpResult` that ``build`` + ``DaqpQpSolver.solve_fast``
would give (the tests check they are equal).

Layout: all constants in one float array ``cf``, all buffers (the DAQP result struct and
working-set flags included) in one float array ``wk``, sizes, offsets, flags and DAQP's
addresses in one integer array ``ci`` (few arguments per call keep numba's argument
unboxing cheap); :attr:`FastQp.views` are numpy views of the buffers.

With a fallback gain (``MpcSettings.box_relaxation = "fallback"``, the default), the build
then relaxes the state rows to the fallback LQR's plan (:func:`_relax_to_fallback`, the
numba twin of :func:`fallback_plan` + :func:`relax_rows_to_plan`, which the reference
path uses).
"""

from __future__ import annotations

import ctypes
import math
import time

import numba
import numpy as np
from numpy.typing import NDArray

from tiltrotor_drake.control import daqp_c
from tiltrotor_drake.control.kernel_call import KernelCall
from tiltrotor_drake.control.qp import _DAQP_STATUS, _UNCONSTRAINED, QpBackend, QpData, QpResult, QpStatus

#: Reassociation lets LLVM vectorize the short dot products; no NaN/inf assumptions
#: (infinite bounds must stay infinite).
_FM = {"reassoc", "contract", "nsz"}

# Integer header of ``ci``.
(_H_N, _H_HN, _H_M, _H_NZ, _H_NC, _H_T, _H_TV, _H_MODE, _H_WDIAG, _H_NNZ, _H_NI, _H_NROWS, _H_NA, _H_NB, _H_NX,
 _H_OPTS) = range(16)
_HEADER = 16
#: Buffers of ``wk`` in order (name, shape as a function of the sizes).
_BUFFERS = ("Av", "G", "S", "PT", "f", "H", "g", "C", "rlo", "rhi", "zlo", "zhi", "XT", "Phi", "LPT", "tmp", "x0",
            "We", "z", "pred", "chol", "bu", "bl", "r", "zd", "lam", "zf", "out", "dres", "sense")
(_B_Av, _B_G, _B_S, _B_PT, _B_f, _B_H, _B_g, _B_C, _B_rlo, _B_rhi, _B_zlo, _B_zhi, _B_XT, _B_Phi, _B_LPT, _B_tmp, _B_x0,
 _B_We, _B_z, _B_pred, _B_chol, _B_bu, _B_bl, _B_r, _B_zd, _B_lam, _B_zf, _B_out, _B_dres, _B_sense) = range(len(_BUFFERS))
#: Constants of ``cf`` in order.
_CONSTANTS = ("Abv", "B", "wt", "W", "L", "Wu", "BK", "x_lo", "x_hi", "u_lo", "u_hi", "Tm", "K", "clip_lo", "clip_hi", "tol")
(_K_Abv, _K_B, _K_wt, _K_W, _K_L, _K_Wu, _K_BK, _K_x_lo, _K_x_hi, _K_u_lo, _K_u_hi, _K_Tm, _K_K, _K_clip_lo,
 _K_clip_hi, _K_tol) = range(len(_BUFFERS), len(_BUFFERS) + len(_CONSTANTS))

# Fused step (:func:`_step`): flags and DAQP's four addresses at ``ci[ci[_H_OPTS]:]`` (int64), results in the
# ``out`` buffer (float64), DAQP's result struct in ``dres`` and its working-set flags (int32) in ``sense``.
_O_TRY_UNCONSTRAINED, _O_WARM, _O_RELAX, _O_INCREMENTAL, _O_HAS_DAQP, _O_WARM_VALID, _O_ADDR = range(7)
_N_OPTS = _O_ADDR + 4
#: ``out`` of :func:`_step`: c, solved by (0 shortcut, 1 DAQP, 2 neither: H not PD and no DAQP), exit flag,
#: iterations, active constraints, violation, objective, feasible (1/0), rows relaxed.
_R_C, _R_BY, _R_EXIT, _R_ITER, _R_ACTIVE, _R_VIOL, _R_OBJ, _R_FEAS, _R_RELAXED = range(9)
_N_OUT = 9


@numba.njit(cache=True, inline="always", fastmath=_FM)
def _spmv(indptr, indices, vals, x, out, n):
    for r in range(n):
        s = 0.0
        for k in range(indptr[r], indptr[r + 1]):
            s += vals[k] * x[indices[k]]
        out[r] = s


@numba.njit(cache=True, inline="always", fastmath=_FM)
def _dot(a, b, n):
    s = 0.0
    for i in range(n):
        s += a[i] * b[i]
    return s


@numba.njit(cache=True, inline="always")
def _seg(arr, ci, k):
    o = _HEADER + 2 * k
    return arr[ci[o]:ci[o + 1]]


@numba.njit(cache=True, fastmath=_FM)
def _build(ci, cf, wk, x_error, u_prev, u_ref_flat, x_ref_flat, acc_flat):  # noqa: C901 — one kernel on purpose
    # the references arrive flat (a held value is one row): rows of 4, 20 and 3
    u_ref = u_ref_flat.reshape((u_ref_flat.size // 4, 4))
    x_ref = x_ref_flat.reshape((x_ref_flat.size // 20, 20))
    acc = acc_flat.reshape((acc_flat.size // 3, 3))
    n, m, N, M, nz = ci[_H_N], 4, ci[_H_HN], ci[_H_M], ci[_H_NZ]
    nc, T, tv, mode = ci[_H_NC], ci[_H_T], ci[_H_TV], ci[_H_MODE]
    wdiag, nnz, ni, nrows, nA, nx = ci[_H_WDIAG], ci[_H_NNZ], ci[_H_NI], ci[_H_NROWS], ci[_H_NA], ci[_H_NX]
    o = _HEADER + 2 * (len(_BUFFERS) + len(_CONSTANTS))
    indptr = ci[o:o + n + 1]
    indices = ci[o + n + 1:o + n + 1 + nnz]
    Nn = N * n
    k0 = (N - 1) * n
    # constants
    Abv = _seg(cf, ci, _K_Abv).reshape((4, nnz))
    B = _seg(cf, ci, _K_B).reshape((n, m))
    wt = _seg(cf, ci, _K_wt)
    W = _seg(cf, ci, _K_W).reshape((n, n))
    L = _seg(cf, ci, _K_L).reshape((n, n))
    Wu = _seg(cf, ci, _K_Wu).reshape((nz, nz))
    BK = _seg(cf, ci, _K_BK).reshape((n, n))
    x_lo = _seg(cf, ci, _K_x_lo)
    x_hi = _seg(cf, ci, _K_x_hi)
    u_lo = _seg(cf, ci, _K_u_lo)
    u_hi = _seg(cf, ci, _K_u_hi)
    # buffers
    Av = _seg(wk, ci, _B_Av).reshape((nA, nnz))
    G = _seg(wk, ci, _B_G).reshape((N, n, m))
    S = _seg(wk, ci, _B_S).reshape((N, n, m))
    PT = _seg(wk, ci, _B_PT).reshape((nz, Nn))
    f = _seg(wk, ci, _B_f)
    H = _seg(wk, ci, _B_H).reshape((nz, nz))
    g = _seg(wk, ci, _B_g)
    C = _seg(wk, ci, _B_C).reshape((nrows, nz))
    rlo = _seg(wk, ci, _B_rlo)
    rhi = _seg(wk, ci, _B_rhi)
    zlo = _seg(wk, ci, _B_zlo)
    zhi = _seg(wk, ci, _B_zhi)
    XT = _seg(wk, ci, _B_XT).reshape((2, nz + 1, n))
    Phi = _seg(wk, ci, _B_Phi).reshape((n, n))
    LPT = _seg(wk, ci, _B_LPT).reshape((nz + 1, n))
    tmp = _seg(wk, ci, _B_tmp).reshape((n, m))
    x0 = _seg(wk, ci, _B_x0)
    We = _seg(wk, ci, _B_We)
    # x̂(k) = [x̃(k); ũ(k−1)] (the second part for I-SSMPC only)
    for r in range(nx):
        x0[r] = x_error[r]
    for r in range(nx, n):
        x0[r] = u_prev[r - nx]
    # A_z(a_j) on the sparsity pattern of the basis
    for j in range(nA):
        jj = min(j, acc.shape[0] - 1)
        a0, a1, a2 = acc[jj, 0], acc[jj, 1], acc[jj, 2]
        for k in range(nnz):
            Av[j, k] = Abv[0, k] + a0 * Abv[1, k] + a1 * Abv[2, k] + a2 * Abv[3, k]
    # P (rows: sample i, state r; columns: move j, input c) and f
    if tv == 0:
        # Toeplitz: block (i, j) = A^(i−j)·B (G[i−j]); the held last move sums the blocks it replaces
        # (ε of (4.9)): block (i, M−1) = Σ_{l ≤ i−M+1} G[l] = S[i−M+1]
        A = Av[0]
        for r in range(n):
            for c in range(m):
                G[0, r, c] = B[r, c]
                S[0, r, c] = B[r, c]
        for k in range(1, N):
            # G[k] = A·G[k−1] and, sharing the index loads, the free response f(k−1) = A·f(k−2) (f(−1) = x̂(k))
            src = x0 if k == 1 else f[(k - 2) * n:(k - 1) * n]
            for r in range(n):
                s0 = s1 = s2 = s3 = s4 = 0.0
                for q in range(indptr[r], indptr[r + 1]):
                    v, col = A[q], indices[q]
                    s0 += v * G[k - 1, col, 0]
                    s1 += v * G[k - 1, col, 1]
                    s2 += v * G[k - 1, col, 2]
                    s3 += v * G[k - 1, col, 3]
                    s4 += v * src[col]
                G[k, r, 0], G[k, r, 1], G[k, r, 2], G[k, r, 3] = s0, s1, s2, s3
                f[(k - 1) * n + r] = s4
                S[k, r, 0] = S[k - 1, r, 0] + s0
                S[k, r, 1] = S[k - 1, r, 1] + s1
                S[k, r, 2] = S[k - 1, r, 2] + s2
                S[k, r, 3] = S[k - 1, r, 3] + s3
        for i in range(N):
            for r in range(n):
                col = i * n + r
                for j in range(M - 1):
                    for c in range(m):
                        PT[j * m + c, col] = G[i - j, r, c] if j <= i else 0.0
                for c in range(m):
                    PT[(M - 1) * m + c, col] = S[i - M + 1, r, c] if i >= M - 1 else 0.0
    else:
        # row recursion: row i = [A(k+i)·row i−1, B] (4.4–4.6, 4.25–4.27); G[j] = A(k+i)…A(k+j+1)·B
        PT[:, :] = 0.0
        for i in range(N):
            A = Av[i]
            for j in range(i):
                for r in range(n):
                    s0 = s1 = s2 = s3 = 0.0
                    for q in range(indptr[r], indptr[r + 1]):
                        v, col = A[q], indices[q]
                        s0 += v * G[j, col, 0]
                        s1 += v * G[j, col, 1]
                        s2 += v * G[j, col, 2]
                        s3 += v * G[j, col, 3]
                    tmp[r, 0], tmp[r, 1], tmp[r, 2], tmp[r, 3] = s0, s1, s2, s3
                G[j, :, :] = tmp
            G[i, :, :] = B
            for j in range(i + 1):
                jj = j if j < M - 1 else M - 1
                for r in range(n):
                    for c in range(m):
                        PT[jj * m + c, i * n + r] += G[j, r, c]
    first = 0 if tv else N - 1  # frozen model: f(0…N−2) came with G above
    for i in range(first, N):
        A = Av[i] if tv else Av[0]
        for r in range(n):
            s = 0.0
            for q in range(indptr[r], indptr[r + 1]):
                s += A[q] * (x0[indices[q]] if i == 0 else f[(i - 1) * n + indices[q]])
            f[i * n + r] = s
    # cost: W_y = blkdiag(Σ_ρ, …, Σ_ρ, L) (4.12)
    if wdiag:
        for row in range(k0):
            We[row] = wt[row] * f[row]
    else:
        for i in range(N - 1):
            for r in range(n):
                We[i * n + r] = _dot(W[r], f[i * n:(i + 1) * n], n)
    for r in range(n):
        We[k0 + r] = _dot(L[r], f[k0:Nn], n)
    c_const = _dot(f, We, Nn)
    for a in range(nz):
        g[a] = 2.0 * _dot(PT[a], We, Nn)
    if wdiag:
        for a in range(nz):
            pa = PT[a]
            for b in range(a, nz):
                pb = PT[b]
                s = 0.0
                for r in range(k0):
                    s += pa[r] * wt[r] * pb[r]
                H[a, b] = s
    else:
        for a in range(nz):
            for b in range(a, nz):
                H[a, b] = 0.0
        for i in range(N - 1):
            for b in range(nz):
                for r in range(n):
                    LPT[b, r] = _dot(W[r], PT[b, i * n:(i + 1) * n], n)
            for a in range(nz):
                for b in range(a, nz):
                    H[a, b] += _dot(PT[a, i * n:(i + 1) * n], LPT[b], n)
    for b in range(nz):
        pb = PT[b, k0:Nn]
        for r in range(n):
            LPT[b, r] = _dot(L[r], pb, n)
    for a in range(nz):
        pa = PT[a, k0:Nn]
        for b in range(a, nz):
            H[a, b] += _dot(pa, LPT[b], n)
    for a in range(nz):
        H[a, a] = 2.0 * (H[a, a] + Wu[a, a])
        for b in range(a + 1, nz):
            v = 2.0 * H[a, b] + Wu[a, b] + Wu[b, a]
            H[a, b] = v
            H[b, a] = v
    # input constraints (4.18)/(4.19)
    if mode == 1:  # simple bounds on z
        for j in range(M):
            jj = min(j, u_ref.shape[0] - 1)
            for c in range(m):
                up = u_prev[c] if n > nx else 0.0
                zlo[j * m + c] = (u_lo[c] - u_ref[jj, c]) - up
                zhi[j * m + c] = (u_hi[c] - u_ref[jj, c]) - up
    elif mode == 2:  # rows T_m·z (constant, set up once)
        for j in range(M):
            jj = min(j, u_ref.shape[0] - 1)
            for c in range(m):
                rlo[j * m + c] = (u_lo[c] - u_ref[jj, c]) - u_prev[c]
                rhi[j * m + c] = (u_hi[c] - u_ref[jj, c]) - u_prev[c]
    # state rows (4.20) and the constraint-horizon tail x̂(k+N+j) = Φʲ·x̂(k+N), Φ = A + B·K_t
    if nc > 0:
        for i in range(N):
            ii = min(i, x_ref.shape[0] - 1)
            for r in range(nc):
                row = ni + i * nc + r
                col = i * n + r
                if tv == 0:  # the P row from G, S (contiguous), as PT was filled
                    for j in range(M - 1):
                        for c in range(m):
                            C[row, j * m + c] = G[i - j, r, c] if j <= i else 0.0
                    for c in range(m):
                        C[row, (M - 1) * m + c] = S[i - M + 1, r, c] if i >= M - 1 else 0.0
                else:
                    for b in range(nz):
                        C[row, b] = PT[b, col]
                fr = f[col]
                if r < 20:
                    rlo[row] = (x_lo[r] - x_ref[ii, r]) - fr
                    rhi[row] = (x_hi[r] - x_ref[ii, r]) - fr
                else:
                    rlo[row] = x_lo[r] - fr
                    rhi[row] = x_hi[r] - fr
        if T > 0:
            il = x_ref.shape[0] - 1
            al = Av[nA - 1]
            Phi[:, :] = BK
            for r in range(n):
                for k in range(indptr[r], indptr[r + 1]):
                    Phi[r, indices[k]] += al[k]
            for b in range(nz):
                XT[0, b, :] = PT[b, k0:Nn]
            XT[0, nz, :] = f[k0:Nn]
            cur = 0
            for t in range(T):
                nxt = 1 - cur
                for b in range(nz + 1):
                    for r in range(n):
                        XT[nxt, b, r] = _dot(Phi[r], XT[cur, b], n)
                cur = nxt
                for r in range(nc):
                    row = ni + (N + t) * nc + r
                    for b in range(nz):
                        C[row, b] = XT[cur, b, r]
                    fr = XT[cur, nz, r]
                    if r < 20:
                        rlo[row] = (x_lo[r] - x_ref[il, r]) - fr
                        rhi[row] = (x_hi[r] - x_ref[il, r]) - fr
                    else:
                        rlo[row] = x_lo[r] - fr
                        rhi[row] = x_hi[r] - fr
    # DAQP's stacked, finite bounds: [z bounds (if any); rows], ±1e30 for "none"
    _stack_bounds(ci, wk, 0)
    return c_const


@numba.njit(cache=True, inline="always")
def _stack_bounds(ci, wk, first_row):
    """bu, bl (DAQP's stacked bounds, ±1e30 for none) from the z bounds and rows ``first_row``… ."""
    nb, nrows = ci[_H_NB], ci[_H_NROWS]
    zlo, zhi = _seg(wk, ci, _B_zlo), _seg(wk, ci, _B_zhi)
    rlo, rhi = _seg(wk, ci, _B_rlo), _seg(wk, ci, _B_rhi)
    bu, bl = _seg(wk, ci, _B_bu), _seg(wk, ci, _B_bl)
    if first_row == 0:
        for k in range(nb):
            bu[k] = min(zhi[k], 1e30)
            bl[k] = max(zlo[k], -1e30)
    for k in range(first_row, nrows):
        bu[nb + k] = min(rhi[k], 1e30)
        bl[nb + k] = max(rlo[k], -1e30)


@numba.njit(cache=True, fastmath=_FM)
def _check(ci, wk, z, feas_tol, active_tol):
    """check_solution on the buffers for z; also pred = P·z + f. Returns (violation, n_active, feasible)."""
    n, N, nz, nrows, nb = ci[_H_N], ci[_H_HN], ci[_H_NZ], ci[_H_NROWS], ci[_H_NB]
    Nn = N * n
    PT = _seg(wk, ci, _B_PT).reshape((nz, Nn))
    f = _seg(wk, ci, _B_f)
    C = _seg(wk, ci, _B_C).reshape((nrows, nz))
    zlo = _seg(wk, ci, _B_zlo)
    zhi = _seg(wk, ci, _B_zhi)
    rlo = _seg(wk, ci, _B_rlo)
    rhi = _seg(wk, ci, _B_rhi)
    pred = _seg(wk, ci, _B_pred)
    r_ = _seg(wk, ci, _B_r)
    finite = True
    for a in range(nz):
        if not math.isfinite(z[a]):
            finite = False
    pred[:] = f
    for a in range(nz):
        za = z[a]
        pa = PT[a]
        for k in range(Nn):
            pred[k] += pa[k] * za
    if not finite:
        return math.inf, 0, False
    worst = -math.inf
    min_scaled = math.inf
    n_active = 0
    for k in range(nb + nrows):
        if k < nb:
            v = z[k]
            lo, up = zlo[k], zhi[k]
        else:
            v = _dot(C[k - nb], z, nz)
            lo, up = rlo[k - nb], rhi[k - nb]
        r_[k] = v
        margin = min(v - lo, up - v)
        if -margin > worst:
            worst = -margin
        scaled = margin / (abs(v) + 1.0)
        if scaled < min_scaled:
            min_scaled = scaled
        if scaled <= active_tol:
            n_active += 1
    if nb + nrows == 0:
        return 0.0, 0, True
    if not math.isfinite(worst):
        return math.inf, 0, False
    return max(worst, 0.0), n_active, min_scaled >= -feas_tol


@numba.njit(cache=True, fastmath=_FM)
def _unconstrained(ci, wk, feas_tol, active_tol):
    """z* = −H⁻¹g by Cholesky; (ok, objective, n_active, violation): ok when z* meets every bound and row exactly."""
    nz = ci[_H_NZ]
    H = _seg(wk, ci, _B_H).reshape((nz, nz))
    g = _seg(wk, ci, _B_g)
    z = _seg(wk, ci, _B_z)
    Lc = _seg(wk, ci, _B_chol).reshape((nz, nz))
    for j in range(nz):
        s = H[j, j]
        for k in range(j):
            s -= Lc[j, k] * Lc[j, k]
        if not s > 0.0:
            return False, math.nan, 0, math.inf
        d = math.sqrt(s)
        Lc[j, j] = d
        for i in range(j + 1, nz):
            s = H[i, j]
            for k in range(j):
                s -= Lc[i, k] * Lc[j, k]
            Lc[i, j] = s / d
    for i in range(nz):  # L·y = −g
        s = -g[i]
        for k in range(i):
            s -= Lc[i, k] * z[k]
        z[i] = s / Lc[i, i]
    for i in range(nz - 1, -1, -1):  # Lᵀ·z = y
        s = z[i]
        for k in range(i + 1, nz):
            s -= Lc[k, i] * z[k]
        z[i] = s / Lc[i, i]
    violation, n_active, _ = _check(ci, wk, z, feas_tol, active_tol)
    if violation > 0.0:
        return False, math.nan, 0, violation
    obj = 0.0
    for a in range(nz):
        obj += g[a] * z[a]
    return True, 0.5 * obj, n_active, violation  # ½zᵀHz + gᵀz at z = −H⁻¹g


def fallback_plan(K, x_error, u_prev, u_ref0, u_lo, u_hi, M: int, incremental: bool) -> NDArray[np.float64]:
    """The decision vector of the fallback LQR's plan: ũ_L = clip(−K·x̃(k)) held over the M moves.

    ``K`` (4, 24) is the LQR gain, clipped to u_lo − u_r(k) … u_hi − u_r(k) (±inf: no clip) as the
    MPC's LQR level applies it. NI-SSMPC: z = [ũ_L; …; ũ_L]; I-SSMPC: z = [ũ_L − ũ(k−1); 0; …; 0].
    """
    u = np.clip(-(K @ x_error), u_lo - u_ref0, u_hi - u_ref0)
    if not incremental:
        return np.tile(u, M)
    z = np.zeros(4 * M)
    z[:4] = u - u_prev
    return z


def relax_rows_to_plan(C, lo, hi, z) -> int:
    """Widen the rows lo ≤ C·z ≤ hi in place so that the plan ``z`` meets them; returns the rows widened.

    A state row that the fallback's plan violates is one the horizon cannot bring into the
    box without doing worse than the fallback (a load swing, an attitude already outside,
    or about to leave, the ±30° box): the QP may then not exceed the fallback's predicted
    value on it, but is not asked for more. Rows the plan meets are unchanged.
    """
    y = C @ z
    widened = int(np.count_nonzero((y < lo) | (y > hi)))
    if widened:
        np.minimum(lo, y, out=lo)
        np.maximum(hi, y, out=hi)
    return widened


@numba.njit(cache=True)
def _relax_to_fallback(K, x_error, u_prev, u_ref0, u_lo, u_hi, M, incremental, C, lo, hi, z) -> int:
    """:func:`fallback_plan` into ``z`` then :func:`relax_rows_to_plan` on (C, lo, hi), in one call.

    The same arithmetic as the two numpy functions (clip, hold or first move, widen the rows the
    plan violates; a NaN compares false in both), without their per-sample allocations.
    """
    for i in range(4):
        s = 0.0
        for j in range(K.shape[1]):
            s -= K[i, j] * x_error[j]
        a = u_lo[i] - u_ref0[i]
        b = u_hi[i] - u_ref0[i]
        if s < a:
            s = a
        if s > b:
            s = b
        if incremental:
            z[i] = s - u_prev[i]
        else:
            for m in range(M):
                z[4 * m + i] = s
    if incremental:
        for k in range(4, 4 * M):
            z[k] = 0.0
    widened = 0
    for r in range(C.shape[0]):
        y = 0.0
        for k in range(C.shape[1]):
            y += C[r, k] * z[k]
        if y < lo[r] or y > hi[r]:
            widened += 1
            if y < lo[r]:
                lo[r] = y
            if y > hi[r]:
                hi[r] = y
    return widened


@numba.njit(cache=True)
def _relax(ci, cf, wk, x_error, u_prev, u_ref0, incremental) -> int:
    """:func:`_relax_to_fallback` on the buffers' state rows; restacks DAQP's bounds when rows widened."""
    nz, ni, nrows, M = ci[_H_NZ], ci[_H_NI], ci[_H_NROWS], ci[_H_M]
    K = _seg(cf, ci, _K_K).reshape((4, x_error.shape[0]))
    C = _seg(wk, ci, _B_C).reshape((nrows, nz))
    widened = _relax_to_fallback(K, x_error, u_prev, u_ref0, _seg(cf, ci, _K_clip_lo), _seg(cf, ci, _K_clip_hi), M,
                                 incremental, C[ni:], _seg(wk, ci, _B_rlo)[ni:], _seg(wk, ci, _B_rhi)[ni:],
                                 _seg(wk, ci, _B_zf))
    if widened:
        _stack_bounds(ci, wk, 0)
    return widened


@numba.njit(cache=True, inline="always")
def _write_result(ci, wk, z, u_prev, u_ref0, incremental, res):
    """res = [u = u_r(k) + ũ(k) (4); ũ(k) (4); z (nz); P·z + f (N·n)], ũ(k) = z[0:4] (+ ũ(k−1) for I-SSMPC)."""
    nz, Nn = ci[_H_NZ], ci[_H_HN] * ci[_H_N]
    pred = _seg(wk, ci, _B_pred)
    for c in range(4):
        u_err = z[c] + u_prev[c] if incremental else z[c]
        res[4 + c] = u_err
        res[c] = u_ref0[c] + u_err
    for a in range(nz):
        res[8 + a] = z[a]
    for k in range(Nn):
        res[8 + nz + k] = pred[k]


@numba.njit(cache=True)
def _step(ci, cf, wk, x_error, u_prev, u_ref, x_ref, acc, res):
    """One hard QP, built, relaxed, solved and checked in one call (see :meth:`FastQp.step`)."""
    opts = ci[ci[_H_OPTS]:]
    out = _seg(wk, ci, _B_out)
    tol = _seg(cf, ci, _K_tol)
    feas_tol, active_tol = tol[0], tol[1]
    incremental = opts[_O_INCREMENTAL] != 0
    out[_R_C] = _build(ci, cf, wk, x_error, u_prev, u_ref, x_ref, acc)
    out[_R_RELAXED] = _relax(ci, cf, wk, x_error, u_prev, u_ref[0:4], incremental) if opts[_O_RELAX] else 0
    if opts[_O_TRY_UNCONSTRAINED]:
        ok, objective, n_active, violation = _unconstrained(ci, wk, feas_tol, active_tol)
        if ok:
            opts[_O_WARM_VALID] = 0
            out[_R_BY], out[_R_EXIT], out[_R_ITER], out[_R_ACTIVE] = 0.0, 1.0, 0.0, n_active
            out[_R_VIOL], out[_R_OBJ], out[_R_FEAS] = violation, objective, 1.0
            _write_result(ci, wk, _seg(wk, ci, _B_z), u_prev, u_ref[0:4], incremental, res)
            return
    if not opts[_O_HAS_DAQP]:
        out[_R_BY] = 2.0
        return
    m = ci[_H_NB] + ci[_H_NROWS]
    sense = _seg(wk, ci, _B_sense).view(np.int32)
    dres = _seg(wk, ci, _B_dres)
    flags = dres.view(np.int32)
    a = _O_ADDR
    warm = opts[_O_WARM] != 0 and opts[_O_WARM_VALID] != 0
    if not warm:
        sense[:] = 0
    daqp_c.call3(opts[a], opts[a + 1], opts[a + 2], opts[a + 3])
    exitflag, iterations = flags[daqp_c.RESULT_EXITFLAG], flags[daqp_c.RESULT_ITER]
    if warm and exitflag < 0:
        flagged = False
        for k in range(m):
            if sense[k] != 0:
                flagged = True
        if flagged:  # DAQP rejected the working set: again from the empty one
            sense[:] = 0
            daqp_c.call3(opts[a], opts[a + 1], opts[a + 2], opts[a + 3])
            exitflag = flags[daqp_c.RESULT_EXITFLAG]
            iterations += flags[daqp_c.RESULT_ITER]
    lam = _seg(wk, ci, _B_lam)
    if exitflag >= 1:  # the next warm start: DAQP's flags, 1 active (upper), 3 active at the lower bound
        for k in range(m):
            sense[k] = 1 if lam[k] > 0 else (3 if lam[k] < 0 else 0)
        opts[_O_WARM_VALID] = 1
    else:
        opts[_O_WARM_VALID] = 0
    zd = _seg(wk, ci, _B_zd)
    violation, n_active, feasible = _check(ci, wk, zd, feas_tol, active_tol)
    out[_R_BY], out[_R_EXIT], out[_R_ITER], out[_R_ACTIVE] = 1.0, exitflag, iterations, n_active
    out[_R_VIOL], out[_R_OBJ], out[_R_FEAS] = violation, dres[daqp_c.RESULT_FVAL], 1.0 if feasible else 0.0
    _write_result(ci, wk, zd, u_prev, u_ref[0:4], incremental, res)


class FastQp:
    """Buffers, constants and kernels of one MPC's hard QP (see the module docstring).

    Parameters
    ----------
    design : the MpcDesign (A_basis, B, weights, K_t).
    N, M, nx : horizons and the size of x̃ (24).
    nc, T : constrained state components per sample, constraint-horizon samples.
    time_varying : A_z(k+j) per step instead of A_z(k).
    input_mode : 0 no input constraints, 1 simple bounds on z, 2 rows T_m·z.
    Tm : (M·4, M·4) rows of mode 2.
    Wu : (M·4, M·4) blkdiag(Σ_λ, …).
    x_lo, x_hi, u_lo, u_hi : the boxes (24, 4).
    fallback_gain : (4, 24) LQR gain K, or None: relax the state rows to the fallback's plan
        (:func:`relax_rows_to_plan`) after each build.
    """

    def __init__(self, design, N: int, M: int, nx: int, nc: int, T: int, time_varying: bool, input_mode: int,
                 Tm: NDArray[np.float64] | None, Wu: NDArray[np.float64], x_lo, x_hi, u_lo, u_hi,
                 fallback_gain: NDArray[np.float64] | None = None) -> None:
        n, m = design.num_states, 4
        nz = M * m
        W = np.array(design.state_weight, dtype=float)
        wdiag = bool(np.count_nonzero(W - np.diag(np.diag(W))) == 0)
        Kt = np.zeros((m, n)) if design.terminal_gain is None else np.array(design.terminal_gain, dtype=float)
        ni = nz if input_mode == 2 else 0
        nrows = ni + (N + T) * nc
        nb = nz if input_mode == 1 else 0
        nA = N if time_varying else 1
        pattern = np.any(design.A_basis != 0, axis=0)
        rows, cols = np.nonzero(pattern)
        indptr = np.concatenate([[0], np.cumsum(pattern.sum(axis=1))])
        nnz = len(cols)
        Nn = N * n
        shapes = {
            "Av": (nA, nnz), "G": (N, n, m), "S": (N, n, m), "PT": (nz, Nn), "f": (Nn,), "H": (nz, nz), "g": (nz,),
            "C": (nrows, nz), "rlo": (nrows,), "rhi": (nrows,), "zlo": (nz,), "zhi": (nz,), "XT": (2, nz + 1, n),
            "Phi": (n, n), "LPT": (nz + 1, n), "tmp": (n, m), "x0": (n,), "We": (Nn,), "z": (nz,), "pred": (Nn,),
            "chol": (nz, nz), "bu": (nb + nrows,), "bl": (nb + nrows,), "r": (nb + nrows,), "zd": (nz,),
            "lam": (max(nb + nrows, 1),), "zf": (nz,), "out": (_N_OUT,),
            "dres": (ctypes.sizeof(daqp_c.DaqpResult) // 8 + 1,), "sense": ((nb + nrows + 1) // 2 + 1,),
        }
        xl, xh = np.full(24, -np.inf), np.full(24, np.inf)
        xl[:len(x_lo)], xh[:len(x_hi)] = x_lo, x_hi
        relax = fallback_gain is not None and nc > 0
        clip_lo = np.asarray(u_lo, dtype=float) if input_mode else np.full(m, -np.inf)
        clip_hi = np.asarray(u_hi, dtype=float) if input_mode else np.full(m, np.inf)
        consts = {
            "Abv": design.A_basis[:, rows, cols], "B": np.asarray(design.B, dtype=float),
            "wt": np.tile(np.diag(W), N - 1), "W": W, "L": np.asarray(design.terminal_weight, dtype=float),
            "Wu": np.asarray(Wu, dtype=float), "BK": np.asarray(design.B, dtype=float) @ Kt, "x_lo": xl, "x_hi": xh,
            "u_lo": np.asarray(u_lo, dtype=float), "u_hi": np.asarray(u_hi, dtype=float),
            "Tm": np.zeros(0) if Tm is None else np.asarray(Tm, dtype=float),
            "K": np.array(fallback_gain, dtype=float) if relax else np.zeros((m, nx)),
            "clip_lo": clip_lo, "clip_hi": clip_hi, "tol": np.zeros(2),
        }
        offsets = []
        q = 0
        for name in _BUFFERS:
            size = int(np.prod(shapes[name]))
            offsets += [q, q + size]
            q += size
        self.wk = np.zeros(q)
        p = 0
        for name in _CONSTANTS:
            size = int(np.asarray(consts[name]).size)
            offsets += [p, p + size]
            p += size
        self.cf = np.concatenate([np.ravel(np.asarray(consts[name], dtype=float)) for name in _CONSTANTS])
        header = [n, N, M, nz, nc, T, int(time_varying), input_mode, int(wdiag), nnz, ni, nrows, nA, nb, nx]
        header.append(len(header) + 1 + len(offsets) + len(indptr) + len(cols))  # _H_OPTS
        self.ci = np.array(header + offsets + list(indptr) + list(cols) + [0] * _N_OPTS, dtype=np.int64)
        self._cf_offsets = offsets[2 * len(_BUFFERS):]
        self.views: dict[str, NDArray[np.float64]] = {}
        for k, name in enumerate(_BUFFERS):
            a, b = offsets[2 * k], offsets[2 * k + 1]
            self.views[name] = self.wk[a:b].reshape(shapes[name])
        v = self.views
        v["zlo"][:] = -np.inf
        v["zhi"][:] = np.inf
        if ni:
            v["C"][:ni] = Tm
        self.n, self.N, self.M, self.nz, self.nb, self.nrows = n, N, M, nz, nb, nrows
        self.H, self.g, self.C, self.f = v["H"], v["g"], v["C"], v["f"]
        self.P = v["PT"].T  # (N·n, nz) view
        self.bu, self.bl, self.z, self.pred = v["bu"], v["bl"], v["z"], v["pred"]
        self.data = QpData(self.H, self.g, self.C, v["rlo"], v["rhi"], v["zlo"] if nb else None, v["zhi"] if nb else None)
        self._zero = np.zeros(4)
        self._incremental = n > nx
        #: Flags of the fused step (:meth:`step`), its warm-start state and DAQP's addresses (a view of ``ci``).
        self.opts = self.ci[self.ci[_H_OPTS]:]
        self.opts[_O_RELAX] = int(relax)
        self.opts[_O_INCREMENTAL] = int(self._incremental)
        self.out = v["out"]
        #: DAQP's working-set flags of the last solve (int32, a view of the buffers).
        self.sense = v["sense"].view(np.int32)[:nb + nrows]
        self._tol = self.cf[self._cf_offsets[2 * _CONSTANTS.index("tol")]:][:2]
        self._c: daqp_c.CDaqp | None = None
        #: State rows widened to the fallback's plan by the last build.
        self.relaxed_rows = 0
        #: Length of the ``result`` vector of :meth:`step`.
        self.result_size = 8 + nz + Nn
        #: :func:`_step`, called through its compiled entry point from the second step on.
        self.step_kernel = KernelCall(_step)

    def build(self, x_error, u_prev, u_ref, x_ref, acceleration) -> float:
        """Fill the buffers for one sample; returns the constant c of J = ½zᵀHz + gᵀz + c.

        float arrays: x̃(k) (24), ũ(k−1) (4) or None, u_r (4) or (M, 4), x_r (20) or (N, 20),
        a_r (3) or (N, 3); a held (1-D) value applies to every sample of the horizon.
        """
        # The references flat (ravel of C-contiguous arrays is a view): one compiled signature for every caller.
        u_prev = self._zero if u_prev is None else u_prev
        u_ref = u_ref if u_ref.ndim == 1 else u_ref.ravel()
        c = _build(self.ci, self.cf, self.wk, x_error, u_prev, u_ref, x_ref if x_ref.ndim == 1 else x_ref.ravel(),
                   acceleration if acceleration.ndim == 1 else acceleration.ravel())
        self.relaxed_rows = _relax(self.ci, self.cf, self.wk, x_error, u_prev, u_ref[0:4], self._incremental) \
            if self.opts[_O_RELAX] else 0
        return c

    def bind_daqp(self, iteration_limit: int, try_unconstrained: bool, warm_start: bool, feasibility_tol: float,
                  active_tol: float) -> bool:
        """Let :meth:`step` call DAQP's C entry point on these buffers (:mod:`.daqp_c`); False if it cannot.

        The tolerances are the result check's (:class:`~tiltrotor_drake.control.qp.QpSolverSettings`).
        """
        self._tol[0], self._tol[1] = feasibility_tol, active_tol
        self.opts[_O_TRY_UNCONSTRAINED] = int(try_unconstrained)
        self.opts[_O_WARM] = int(warm_start)
        self.opts[_O_WARM_VALID] = 0
        if not daqp_c.available():
            self.opts[_O_HAS_DAQP] = 0
            return False
        v = self.views
        self._c = daqp_c.CDaqp(self.H, self.g, self.C, self.bu, self.bl, v["zd"], v["lam"][:self.nb + self.nrows],
                               self.sense, iteration_limit, result=v["dres"])
        self.opts[_O_ADDR:_O_ADDR + 4] = self._c.addresses
        self.opts[_O_HAS_DAQP] = 1
        return True

    def step(self, x_error, u_prev, u_ref, x_ref, acceleration, result: NDArray[np.float64]) -> list[float]:
        """Build, relax and solve the hard QP in one numba call; returns ``out`` (the ``_R_*`` entries) as floats.

        The shortcut (:meth:`solve_unconstrained`, when enabled) leaves z in :attr:`z`; DAQP
        (when bound, :meth:`bind_daqp`) leaves it in ``views["zd"]``; ``out[_R_BY]`` says which
        (0, 1; 2: neither ran, the caller solves the QP in :attr:`data` itself). The predicted
        states P·z + f are in :attr:`pred`. When a solver ran, ``result`` (length
        :attr:`result_size`) receives [u_r(k) + ũ(k); ũ(k); z; P·z + f]. The iteration limit,
        warm start, shortcut and check tolerances are those given to :meth:`bind_daqp`.
        """
        u_prev = self._zero if u_prev is None else u_prev
        self.step_kernel(self.ci, self.cf, self.wk, x_error, u_prev, u_ref if u_ref.ndim == 1 else u_ref.ravel(),
                         x_ref if x_ref.ndim == 1 else x_ref.ravel(),
                         acceleration if acceleration.ndim == 1 else acceleration.ravel(), result)
        values = self.out.tolist()
        self.relaxed_rows = int(values[_R_RELAXED])
        return values

    def solve_unconstrained(self, feasibility_tol: float, active_tol: float) -> tuple[bool, float, int, float]:
        """(ok, objective, n_active, violation) of z* = −H⁻¹g (in :attr:`z`, predictions in :attr:`pred`)."""
        return _unconstrained(self.ci, self.wk, feasibility_tol, active_tol)

    def check(self, z, feasibility_tol: float, active_tol: float) -> tuple[float, int, bool]:
        """:func:`~tiltrotor_drake.control.qp.check_solution` of ``z`` (and :attr:`pred` = P·z + f)."""
        return _check(self.ci, self.wk, z, feasibility_tol, active_tol)


def daqp_step(fast: FastQp, x_error, u_prev, u_ref, x_ref, acceleration) -> tuple[QpResult, float, NDArray[np.float64]]:
    """(checked hard-QP result, constant c, result vector) of one sample by :meth:`FastQp.step`, DAQP's C entry bound.

    The same result as :meth:`FastQp.build` followed by
    :meth:`~tiltrotor_drake.control.qp.DaqpQpSolver.solve_fast` (the tests check it), from one
    numba call with the iteration limit, warm start, shortcut and check tolerances given to
    :meth:`FastQp.bind_daqp`; ``solve_time_s`` is that call's wall time (build, relaxation and
    solve). The result vector is a new array [u_r(k) + ũ(k) (4); ũ(k) (4); z (nz); P·z + f (N·n)]
    (``QpResult.z`` is a view of it).
    """
    result = np.empty(fast.result_size)
    t0 = time.perf_counter()
    values = fast.step(x_error, u_prev, u_ref, x_ref, acceleration, result)
    hard, c = fused_result(fast, values, result, time.perf_counter() - t0)
    return hard, c, result


def fused_result(fast: FastQp, values: list[float], result: NDArray[np.float64], elapsed: float
                 ) -> tuple[QpResult, float]:
    """(QpResult, c) from the fused step's ``out`` entries ``values`` (``QpResult.z`` is a view of ``result``)."""
    c, by, exitflag, iterations, n_active, violation, objective, feasible, _ = values
    z = result[8:8 + fast.nz]
    if by == 0.0:
        return QpResult.new(z, QpStatus.OPTIMAL, QpBackend.DAQP, 0, elapsed, objective, int(n_active), violation,
                            _UNCONSTRAINED), c
    if by != 1.0:
        raise RuntimeError("the fused step needs FastQp.bind_daqp to have succeeded")
    status, detail = _DAQP_STATUS.get(int(exitflag), (QpStatus.NUMERICAL_ERROR, f"exitflag {int(exitflag)}"))
    detail = "daqp: " + detail
    if status is QpStatus.OPTIMAL and feasible == 0.0:
        status = QpStatus.CHECK_FAILED
        detail = f"{detail}; primal violation {violation:.3g} above tolerance"
    if not math.isfinite(violation):
        objective = math.nan
    return QpResult.new(z, status, QpBackend.DAQP, int(iterations), elapsed, objective, int(n_active), violation,
                        detail), c
