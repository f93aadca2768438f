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

Layout: all constants in one float array ``cf``, all buffers in one float array ``wk``,
sizes and offsets in one integer array ``ci`` (four arguments per call keep numba's
argument unboxing cheap); :attr:`FastQp.views` are numpy views of the buffers.

With a fallback gain (``MpcSettings.box_relaxation = "fallback"``, the default), the build
then relaxes the state rows to the fallback LQR's plan (:func:`fallback_plan`,
:func:`relax_rows_to_plan`), in numpy, exactly as the reference path does.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from tiltrotor_drake.control.qp import QpData

#: Reassociation lets LLVM vectorize the short dot products; no NaN/inf assumptions
#: (infinite bounds must stay infinite).
_FM = {"reassoc", "contract", "nsz"}

# Integer header of ``ci``.
_H_N, _H_HN, _H_M, _H_NZ, _H_NC, _H_T, _H_TV, _H_MODE, _H_WDIAG, _H_NNZ, _H_NI, _H_NROWS, _H_NA, _H_NB, _H_NX = range(15)
_HEADER = 15
#: Buffers of ``wk`` in order (name, shape as a function of the sizes).
_BUFFERS = ("Av", "GT", "PT", "f", "H", "g", "C", "rlo", "rhi", "zlo", "zhi", "XT", "Phi", "LPT", "tmp", "x0",
            "We", "z", "pred", "chol", "bu", "bl", "r")
#: Constants of ``cf`` in order.
_CONSTANTS = ("Abv", "BT", "wt", "W", "L", "Wu", "BK", "x_lo", "x_hi", "u_lo", "u_hi", "Tm")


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
def _build(ci, cf, wk, x_error, u_prev, u_ref, x_ref, acc):  # noqa: C901 — one kernel on purpose
    n, m, N, M, nz = ci[_H_N], 4, ci[_H_HN], ci[_H_M], ci[_H_NZ]
    nc, T, tv, mode = ci[_H_NC], ci[_H_T], ci[_H_TV], ci[_H_MODE]
    wdiag, nnz, ni, nrows, nA, nb, nx = ci[_H_WDIAG], ci[_H_NNZ], ci[_H_NI], ci[_H_NROWS], ci[_H_NA], ci[_H_NB], ci[_H_NX]
    nbuf = len(_BUFFERS)
    o = _HEADER + 2 * (nbuf + len(_CONSTANTS))
    indptr = ci[o:o + n + 1]
    indices = ci[o + n + 1:o + n + 1 + nnz]
    Nn = N * n
    k0 = (N - 1) * n
    # constants
    base = nbuf
    Abv = _seg(cf, ci, base + 0).reshape((4, nnz))
    BT = _seg(cf, ci, base + 1).reshape((m, n))
    wt = _seg(cf, ci, base + 2)
    W = _seg(cf, ci, base + 3).reshape((n, n))
    L = _seg(cf, ci, base + 4).reshape((n, n))
    Wu = _seg(cf, ci, base + 5).reshape((nz, nz))
    BK = _seg(cf, ci, base + 6).reshape((n, n))
    x_lo = _seg(cf, ci, base + 7)
    x_hi = _seg(cf, ci, base + 8)
    u_lo = _seg(cf, ci, base + 9)
    u_hi = _seg(cf, ci, base + 10)
    # buffers
    Av = _seg(wk, ci, 0).reshape((nA, nnz))
    GT = _seg(wk, ci, 1).reshape((N, m, n))
    PT = _seg(wk, ci, 2).reshape((nz, Nn))
    f = _seg(wk, ci, 3)
    H = _seg(wk, ci, 4).reshape((nz, nz))
    g = _seg(wk, ci, 5)
    C = _seg(wk, ci, 6).reshape((nrows, nz))
    rlo = _seg(wk, ci, 7)
    rhi = _seg(wk, ci, 8)
    zlo = _seg(wk, ci, 9)
    zhi = _seg(wk, ci, 10)
    XT = _seg(wk, ci, 11).reshape((2, nz + 1, n))
    Phi = _seg(wk, ci, 12).reshape((n, n))
    LPT = _seg(wk, ci, 13).reshape((nz + 1, n))
    tmp = _seg(wk, ci, 14)
    x0 = _seg(wk, ci, 15)
    We = _seg(wk, ci, 16)
    bu = _seg(wk, ci, 20)
    bl = _seg(wk, ci, 21)
    # x̂(k) = [x̃(k); ũ(k−1)] (the second part for I-SSMPC only)
    for r in range(nx):
        x0[r] = x_error[r]
    for r in range(nx, n):
        x0[r] = u_prev[r - nx]
    # A_z(a_j) on the sparsity pattern of the basis
    a2 = acc
    for j in range(nA):
        jj = min(j, a2.shape[0] - 1)
        a0, a1, aa2 = a2[jj, 0], a2[jj, 1], a2[jj, 2]
        for k in range(nnz):
            Av[j, k] = Abv[0, k] + a0 * Abv[1, k] + a1 * Abv[2, k] + aa2 * Abv[3, k]
    # P (stored transposed, PT = Pᵀ) and f
    PT[:, :] = 0.0
    if tv == 0:
        # Toeplitz: block (i, j) = A^(i−j)·B; the held last move sums the blocks it replaces (ε of (4.9))
        GT[0, :, :] = BT
        for k in range(1, N):
            for c in range(m):
                _spmv(indptr, indices, Av[0], GT[k - 1, c], GT[k, c], n)
        for i in range(N):
            for j in range(min(i + 1, M - 1)):
                for c in range(m):
                    PT[j * m + c, i * n:(i + 1) * n] = GT[i - j, c]
            if i >= M - 1:
                for c in range(m):
                    dst = PT[(M - 1) * m + c, i * n:(i + 1) * n]
                    for ll in range(i - M + 2):
                        src = GT[ll, c]
                        for r in range(n):
                            dst[r] += src[r]
    else:
        # row recursion: row i = [A(k+i)·row i−1, B] (4.4–4.6, 4.25–4.27)
        for i in range(N):
            for j in range(i):
                for c in range(m):
                    _spmv(indptr, indices, Av[i], GT[j, c], tmp, n)
                    GT[j, c, :] = tmp
            GT[i, :, :] = BT
            for j in range(i + 1):
                jj = j if j < M - 1 else M - 1
                for c in range(m):
                    dst = PT[jj * m + c, i * n:(i + 1) * n]
                    src = GT[j, c]
                    for r in range(n):
                        dst[r] += src[r]
    _spmv(indptr, indices, Av[0], x0, f[0:n], n)
    for i in range(1, N):
        _spmv(indptr, indices, Av[i] if tv else Av[0], f[(i - 1) * n:i * n], f[i * n:(i + 1) * n], n)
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
    u2 = u_ref
    if mode == 1:  # simple bounds on z
        for j in range(M):
            jj = min(j, u2.shape[0] - 1)
            for c in range(m):
                up = u_prev[c] if n > nx else 0.0
                zlo[j * m + c] = (u_lo[c] - u2[jj, c]) - up
                zhi[j * m + c] = (u_hi[c] - u2[jj, c]) - up
    elif mode == 2:  # rows T_m·z (constant, set up once)
        for j in range(M):
            jj = min(j, u2.shape[0] - 1)
            for c in range(m):
                rlo[j * m + c] = (u_lo[c] - u2[jj, c]) - u_prev[c]
                rhi[j * m + c] = (u_hi[c] - u2[jj, c]) - u_prev[c]
    # state rows (4.20) and the constraint-horizon tail x̂(k+N+j) = Φʲ·x̂(k+N), Φ = A + B·K_t
    if nc > 0:
        xr = x_ref
        for i in range(N):
            ii = min(i, xr.shape[0] - 1)
            for r in range(nc):
                row = ni + i * nc + r
                col = i * n + r
                for b in range(nz):
                    C[row, b] = PT[b, col]
                fr = f[col]
                if r < 20:
                    rlo[row] = (x_lo[r] - xr[ii, r]) - fr
                    rhi[row] = (x_hi[r] - xr[ii, r]) - fr
                else:
                    rlo[row] = x_lo[r] - fr
                    rhi[row] = x_hi[r] - fr
        if T > 0:
            il = xr.shape[0] - 1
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
                        rlo[row] = (x_lo[r] - xr[il, r]) - fr
                        rhi[row] = (x_hi[r] - xr[il, r]) - fr
                    else:
                        rlo[row] = x_lo[r] - fr
                        rhi[row] = x_hi[r] - fr
    # DAQP's stacked, finite bounds: [z bounds (if any); rows], ±1e30 for "none"
    for k in range(nb):
        bu[k] = min(zhi[k], 1e30)
        bl[k] = max(zlo[k], -1e30)
    for k in range(nrows):
        bu[nb + k] = min(rhi[k], 1e30)
        bl[nb + k] = max(rlo[k], -1e30)
    return c_const


@numba.njit(cache=True, fastmath=_FM)
def _check(ci, wk, z, feas_tol, active_tol):
    """check_solution on the buffers for z; also pred = P·z + f. Returns (violation, n_active, feasible)."""
    n, N, nz, nrows, nb = ci[_H_N], ci[_H_HN], ci[_H_NZ], ci[_H_NROWS], ci[_H_NB]
    Nn = N * n
    PT = _seg(wk, ci, 2).reshape((nz, Nn))
    f = _seg(wk, ci, 3)
    C = _seg(wk, ci, 6).reshape((nrows, nz))
    zlo = _seg(wk, ci, 9)
    zhi = _seg(wk, ci, 10)
    rlo = _seg(wk, ci, 7)
    rhi = _seg(wk, ci, 8)
    pred = _seg(wk, ci, 18)
    r_ = _seg(wk, ci, 22)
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
    H = _seg(wk, ci, 4).reshape((nz, nz))
    g = _seg(wk, ci, 5)
    z = _seg(wk, ci, 17)
    Lc = _seg(wk, ci, 19).reshape((nz, nz))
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
    return True, 0.5 * obj, n_active, violation  # ½zᵀHz + gᵀz = ½gᵀz at z = −H⁻¹g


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
            "Av": (nA, nnz), "GT": (N, m, n), "PT": (nz, Nn), "f": (Nn,), "H": (nz, nz), "g": (nz,),
            "C": (nrows, nz), "rlo": (nrows,), "rhi": (nrows,), "zlo": (nz,), "zhi": (nz,), "XT": (2, nz + 1, n),
            "Phi": (n, n), "LPT": (nz + 1, n), "tmp": (n,), "x0": (n,), "We": (Nn,), "z": (nz,), "pred": (Nn,),
            "chol": (nz, nz), "bu": (nb + nrows,), "bl": (nb + nrows,), "r": (nb + nrows,),
        }
        xl, xh = np.full(24, -np.inf), np.full(24, np.inf)
        xl[:len(x_lo)], xh[:len(x_hi)] = x_lo, x_hi
        consts = {
            "Abv": design.A_basis[:, rows, cols], "BT": np.asarray(design.B, dtype=float).T,
            "wt": np.tile(np.diag(W), N - 1), "W": W, "L": np.asarray(design.terminal_weight, dtype=float),
            "Wu": np.asarray(Wu, dtype=float), "BK": np.asarray(design.B, dtype=float) @ Kt, "x_lo": xl, "x_hi": xh,
            "u_lo": np.asarray(u_lo, dtype=float), "u_hi": np.asarray(u_hi, dtype=float),
            "Tm": np.zeros(0) if Tm is None else np.asarray(Tm, dtype=float),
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
        self.ci = np.array(header + offsets + list(indptr) + list(cols), dtype=np.int64)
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
        self._K = None if fallback_gain is None or nc == 0 else np.array(fallback_gain, dtype=float)
        self._z_fallback = np.zeros(4 * M)  # the fallback's plan (decision vector), filled by each build
        self._incremental = n > nx
        self._ni = ni
        self._u_lo = np.asarray(u_lo, dtype=float) if input_mode else np.full(m, -np.inf)
        self._u_hi = np.asarray(u_hi, dtype=float) if input_mode else np.full(m, np.inf)
        #: State rows widened to the fallback's plan by the last build.
        self.relaxed_rows = 0

    def build(self, x_error, u_prev, u_ref, x_ref, acceleration) -> float:
        """Fill the buffers for one sample; returns the constant c of J = ½zᵀHz + gᵀz + c.

        float arrays: x̃(k) (24), ũ(k−1) (4) or None, u_r (4) or (M, 4), x_r (20) or (N, 20),
        a_r (3) or (N, 3); a held (1-D) value applies to every sample of the horizon.
        """
        # Held (1-D) references as one-row 2-D views: one compiled signature for every caller.
        u_prev = self._zero if u_prev is None else u_prev
        u_ref = u_ref.reshape(-1, 4)
        c = _build(self.ci, self.cf, self.wk, x_error, u_prev, u_ref, x_ref.reshape(-1, 20), acceleration.reshape(-1, 3))
        if self._K is not None:
            v, ni, nb = self.views, self._ni, self.nb
            self.relaxed_rows = _relax_to_fallback(self._K, x_error, u_prev, u_ref[0], self._u_lo, self._u_hi, self.M,
                                                   self._incremental, self.C[ni:], v["rlo"][ni:], v["rhi"][ni:],
                                                   self._z_fallback)
            if self.relaxed_rows:
                np.minimum(v["rhi"], 1e30, out=self.bu[nb:])
                np.maximum(v["rlo"], -1e30, out=self.bl[nb:])
        return c

    def solve_unconstrained(self, feasibility_tol: float, active_tol: float) -> tuple[bool, float, int, float]:
        """(ok, objective, n_active, violation) of z* = −H⁻¹g (in :attr:`z`, predictions in :attr:`pred`)."""
        return _unconstrained(self.ci, self.wk, feasibility_tol, active_tol)

    def check(self, z, feasibility_tol: float, active_tol: float) -> tuple[float, int, bool]:
        """:func:`~tiltrotor_drake.control.qp.check_solution` of ``z`` (and :attr:`pred` = P·z + f)."""
        return _check(self.ci, self.wk, z, feasibility_tol, active_tol)
