"""The numba kernels of the one QP builder: prediction, cost, constraint rows, check and fused step.

:func:`build` turns one sample into the hard QP ½zᵀHz + gᵀz + c, z bounds and rows, in the
buffers of a :class:`~tiltrotor_drake.control.fast_qp.FastQp` (layout: :mod:`.qp_layout`), in
named steps:

- :func:`predict` — A_z(a) on its sparsity pattern, the input response P (Toeplitz for the
  frozen model, the row recursion (4.4–4.6, 4.25–4.27) for the time-varying one) and the free
  response f = Q·x̂(k);
- :func:`cost` — H = 2(PᵀW_yP + W_u), g = 2PᵀW_y·f and the constant fᵀW_y f (W_y =
  blkdiag(Σ_ρ, …, Σ_ρ, L), (4.12));
- :func:`input_rows` — the compiled input blocks (:class:`~.formulation.InputRows`): simple
  bounds on z (intersected) and rows D·z, offset by u_r and ũ(k−1);
- :func:`state_rows` and :func:`tail_rows` — the compiled state blocks
  (:class:`~.formulation.StateRows`): S·(P_i·z + f_i) against the bounds less S·x_r(k+i), with
  the world-frame selectors rotated by the heading, on the N predicted samples and the
  constraint-horizon tail x̂(k+N+j) = Φʲ·x̂(k+N), Φ = A + B·K_t.

The check, the relaxation to the fallback's plan, the shortcut and the fused step that solves the
QP built here are in :mod:`.qp_step_kernels`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from tiltrotor_drake.control.qp_layout import (
    B_C,
    B_G,
    B_H,
    B_LPT,
    B_PT,
    B_S,
    B_XT,
    H_HN,
    H_M,
    H_N,
    H_NA,
    H_NB,
    H_NBE,
    H_NI,
    H_NNZ,
    H_NP,
    H_NROWS,
    H_NX,
    H_NZ,
    H_T,
    H_TV,
    H_WDIAG,
    K_B,
    K_BK,
    K_L,
    K_W,
    B_Av,
    B_bl,
    B_bu,
    B_f,
    B_g,
    B_Phi,
    B_rhi,
    B_rlo,
    B_rref,
    B_sv,
    B_tmp,
    B_We,
    B_x0,
    B_zhi,
    B_zlo,
    I_a_indices,
    I_a_indptr,
    I_bound_columns,
    I_s_columns,
    I_s_indptr,
    K_Abv,
    K_bound_data,
    K_row_data,
    K_s_flags,
    K_s_lower,
    K_s_template,
    K_s_upper,
    K_wt,
    K_Wu,
    iseg,
    seg,
)

#: Reassociation lets LLVM vectorize the short dot products; no NaN/inf assumptions
#: (infinite bounds must stay infinite).
FASTMATH = {"reassoc", "contract", "nsz"}
_FM = FASTMATH


@numba.njit(cache=True, inline="always", fastmath=_FM)
def dot(a, b, n):
    """Σ_{i<n} a_i·b_i."""
    s = 0.0
    for i in range(n):
        s += a[i] * b[i]
    return s


# ----------------------------------------------------------------------------- prediction
@numba.njit(cache=True, fastmath=_FM)
def _model_values(ci, cf, wk, acc):
    """A_z(a_j) = A_0 + Σ a_j,c·A_c on the sparsity pattern of the basis, for the NA accelerations."""
    nnz, nA = ci[H_NNZ], ci[H_NA]
    Abv = seg(cf, ci, K_Abv).reshape((4, nnz))
    Av = seg(wk, ci, B_Av).reshape((nA, nnz))
    for j in range(nA):
        jj = min(j, acc.shape[0] - 1)
        a0, a1, a2 = acc[jj, 0], acc[jj, 1], acc[jj, 2]
        for k in range(nnz):
            Av[j, k] = Abv[0, k] + a0 * Abv[1, k] + a1 * Abv[2, k] + a2 * Abv[3, k]


@numba.njit(cache=True, fastmath=_FM)
def _frozen_response(ci, cf, wk, x0):
    """P for the frozen A_z(k): block (i, j) = A^(i−j)·B (G[i−j]); the held last move sums the blocks it
    replaces (ε of (4.9)): block (i, M−1) = Σ_{l ≤ i−M+1} G[l] = S[i−M+1]. Also f(0…N−2) = A·f(k−1)."""
    n, m, N, M, nz = ci[H_N], 4, ci[H_HN], ci[H_M], ci[H_NZ]
    indptr, indices = iseg(ci, I_a_indptr), iseg(ci, I_a_indices)
    Nn = N * n
    B = seg(cf, ci, K_B).reshape((n, m))
    A = seg(wk, ci, B_Av).reshape((ci[H_NA], ci[H_NNZ]))[0]
    G = seg(wk, ci, B_G).reshape((N, n, m))
    S = seg(wk, ci, B_S).reshape((N, n, m))
    PT = seg(wk, ci, B_PT).reshape((nz, Nn))
    f = seg(wk, ci, B_f)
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


@numba.njit(cache=True, fastmath=_FM)
def _varying_response(ci, cf, wk):
    """P for A_z(k+j) per sample, by the row recursion: row i = [A(k+i)·row i−1, B] (4.4–4.6, 4.25–4.27);
    G[j] = A(k+i)…A(k+j+1)·B."""
    n, m, N, M, nz = ci[H_N], 4, ci[H_HN], ci[H_M], ci[H_NZ]
    indptr, indices = iseg(ci, I_a_indptr), iseg(ci, I_a_indices)
    B = seg(cf, ci, K_B).reshape((n, m))
    Av = seg(wk, ci, B_Av).reshape((ci[H_NA], ci[H_NNZ]))
    G = seg(wk, ci, B_G).reshape((N, n, m))
    PT = seg(wk, ci, B_PT).reshape((nz, N * n))
    tmp = seg(wk, ci, B_tmp).reshape((n, m))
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


@numba.njit(cache=True, fastmath=_FM)
def predict(ci, cf, wk, x0, acc):
    """A_z of the sample, P (in ``PT``, transposed) and the free response f = Q·x̂(k) (``x0``)."""
    n, N, tv = ci[H_N], ci[H_HN], ci[H_TV]
    indptr, indices = iseg(ci, I_a_indptr), iseg(ci, I_a_indices)
    _model_values(ci, cf, wk, acc)
    Av = seg(wk, ci, B_Av).reshape((ci[H_NA], ci[H_NNZ]))
    f = seg(wk, ci, B_f)
    if tv == 0:
        _frozen_response(ci, cf, wk, x0)
    else:
        _varying_response(ci, cf, wk)
    first = 0 if tv else N - 1  # frozen model: f(0…N−2) came with G above
    for i in range(first, N):
        A = Av[i] if tv else Av[0]
        for r in range(n):
            s = 0.0
            for q in range(indptr[r], indptr[r + 1]):
                s += A[q] * (x0[indices[q]] if i == 0 else f[(i - 1) * n + indices[q]])
            f[i * n + r] = s


# ----------------------------------------------------------------------------- cost
@numba.njit(cache=True, fastmath=_FM)
def _hessian(ci, cf, wk):
    """H = 2(PᵀW_yP + W_u), symmetric."""
    n, N, nz = ci[H_N], ci[H_HN], ci[H_NZ]
    Nn, k0 = N * n, (N - 1) * n
    wt = seg(cf, ci, K_wt)
    W = seg(cf, ci, K_W).reshape((n, n))
    L = seg(cf, ci, K_L).reshape((n, n))
    Wu = seg(cf, ci, K_Wu).reshape((nz, nz))
    PT = seg(wk, ci, B_PT).reshape((nz, Nn))
    H = seg(wk, ci, B_H).reshape((nz, nz))
    LPT = seg(wk, ci, B_LPT).reshape((nz + 1, n))
    if ci[H_WDIAG]:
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
                    LPT[b, r] = dot(W[r], PT[b, i * n:(i + 1) * n], n)
            for a in range(nz):
                for b in range(a, nz):
                    H[a, b] += dot(PT[a, i * n:(i + 1) * n], LPT[b], n)
    for b in range(nz):
        pb = PT[b, k0:Nn]
        for r in range(n):
            LPT[b, r] = dot(L[r], pb, n)
    for a in range(nz):
        pa = PT[a, k0:Nn]
        for b in range(a, nz):
            H[a, b] += dot(pa, LPT[b], n)
    for a in range(nz):
        H[a, a] = 2.0 * (H[a, a] + Wu[a, a])
        for b in range(a + 1, nz):
            v = 2.0 * H[a, b] + Wu[a, b] + Wu[b, a]
            H[a, b] = v
            H[b, a] = v


@numba.njit(cache=True, fastmath=_FM)
def cost(ci, cf, wk):
    """H, g of J = ½zᵀHz + gᵀz + c with W_y = blkdiag(Σ_ρ, …, Σ_ρ, L) (4.12); returns c = fᵀW_y f."""
    n, N, nz = ci[H_N], ci[H_HN], ci[H_NZ]
    Nn, k0 = N * n, (N - 1) * n
    wt = seg(cf, ci, K_wt)
    W = seg(cf, ci, K_W).reshape((n, n))
    L = seg(cf, ci, K_L).reshape((n, n))
    PT = seg(wk, ci, B_PT).reshape((nz, Nn))
    f = seg(wk, ci, B_f)
    g = seg(wk, ci, B_g)
    We = seg(wk, ci, B_We)
    if ci[H_WDIAG]:
        for row in range(k0):
            We[row] = wt[row] * f[row]
    else:
        for i in range(N - 1):
            for r in range(n):
                We[i * n + r] = dot(W[r], f[i * n:(i + 1) * n], n)
    for r in range(n):
        We[k0 + r] = dot(L[r], f[k0:Nn], n)
    c_const = dot(f, We, Nn)
    for a in range(nz):
        g[a] = 2.0 * dot(PT[a], We, Nn)
    _hessian(ci, cf, wk)
    return c_const


# ----------------------------------------------------------------------------- constraint rows
@numba.njit(cache=True, inline="always")
def _entry_bounds(d, u_prev, u_ref):
    """(lower, upper) of one compiled input entry d = [lower, upper, j, c, s, 0] (see InputRows)."""
    lo, hi = d[0], d[1]
    j, c, s = int(d[2]), int(d[3]), d[4]
    if j >= 0:
        jj = min(j, u_ref.shape[0] - 1)
        lo = lo - u_ref[jj, c]
        hi = hi - u_ref[jj, c]
    if s != 0.0:
        lo = lo - s * u_prev[c]
        hi = hi - s * u_prev[c]
    return lo, hi


@numba.njit(cache=True)
def input_rows(ci, cf, wk, u_prev, u_ref):
    """The input blocks (4.18, 4.19): simple bounds on z (entries on one z intersected) and rows D·z."""
    nb, nbe, ni = ci[H_NB], ci[H_NBE], ci[H_NI]
    zlo, zhi = seg(wk, ci, B_zlo), seg(wk, ci, B_zhi)
    rlo, rhi = seg(wk, ci, B_rlo), seg(wk, ci, B_rhi)
    if nb:
        zlo[:] = -np.inf
        zhi[:] = np.inf
        columns = iseg(ci, I_bound_columns)
        data = seg(cf, ci, K_bound_data).reshape((nbe, 6))
        for e in range(nbe):
            lo, hi = _entry_bounds(data[e], u_prev, u_ref)
            a = columns[e]
            zlo[a] = max(zlo[a], lo)
            zhi[a] = min(zhi[a], hi)
    rows = seg(cf, ci, K_row_data).reshape((ni, 6))
    for r in range(ni):
        rlo[r], rhi[r] = _entry_bounds(rows[r], u_prev, u_ref)


@numba.njit(cache=True, fastmath=_FM)
def _rotate_selectors(ci, cf, wk, heading):
    """The CSR values of the state selectors in the heading frame: world-frame rows s_h = s_w·R_z(ψ)
    on the (x, y), (ẋ, ẏ), (ξ_x, ξ_y) pairs; heading-frame rows as declared."""
    p = ci[H_NP]
    indptr, columns = iseg(ci, I_s_indptr), iseg(ci, I_s_columns)
    template = seg(cf, ci, K_s_template).reshape((p, 24))
    flags = seg(cf, ci, K_s_flags).reshape((p, 4))
    sv = seg(wk, ci, B_sv)
    c, s = math.cos(heading), math.sin(heading)
    for q in range(p):
        world = flags[q, 1] != 0.0
        for k in range(indptr[q], indptr[q + 1]):
            col = columns[k]
            v = template[q, col]
            if world and (col == 0 or col == 10 or col == 20):
                v = template[q, col] * c + template[q, col + 1] * s
            elif world and (col == 1 or col == 11 or col == 21):
                v = -template[q, col - 1] * s + template[q, col] * c
            sv[k] = v


@numba.njit(cache=True, fastmath=_FM)
def _sample_rows(ci, cf, wk, first_row, X, x_free, offset, x_ref_i):
    """Rows ``first_row``… of one predicted sample x̂ = X[:, offset:offset + n]ᵀ·z + x_free[offset:offset + n]
    against the state bounds less S·x_r (``x_ref_i``, 20) on the absolute rows (the constraint-horizon tail)."""
    p, nz = ci[H_NP], ci[H_NZ]
    indptr, columns = iseg(ci, I_s_indptr), iseg(ci, I_s_columns)
    sv = seg(wk, ci, B_sv)
    s_lo, s_hi = seg(cf, ci, K_s_lower), seg(cf, ci, K_s_upper)
    flags = seg(cf, ci, K_s_flags).reshape((p, 4))
    C = seg(wk, ci, B_C).reshape((ci[H_NROWS], nz))
    rlo, rhi, rref = seg(wk, ci, B_rlo), seg(wk, ci, B_rhi), seg(wk, ci, B_rref)
    for q in range(p):
        row = first_row + q
        k0, k1 = indptr[q], indptr[q + 1]
        for b in range(nz):
            s = 0.0
            for k in range(k0, k1):
                s += sv[k] * X[b, offset + columns[k]]
            C[row, b] = s
        fr = 0.0
        ref = 0.0
        absolute = flags[q, 0] != 0.0
        for k in range(k0, k1):
            col = columns[k]
            fr += sv[k] * x_free[offset + col]
            if absolute and col < 20:
                ref += sv[k] * x_ref_i[col]
        rlo[row] = (s_lo[q] - ref) - fr
        rhi[row] = (s_hi[q] - ref) - fr
        rref[row] = -fr


@numba.njit(cache=True, fastmath=_FM)
def state_rows(ci, cf, wk, x_ref, heading):
    """The state blocks on x̂(k+1…k+N) (4.20), x_r(k+i) = ``x_ref[min(i, rows−1)]``.

    Row q of sample i is S_q·(P_i·z + f_i): for the frozen model P_i's blocks are read from G and S
    (A^(i−j)·B and their sums, contiguous per state), for the time-varying one from P itself.
    """
    n, m, N, M, nz, p, ni = ci[H_N], 4, ci[H_HN], ci[H_M], ci[H_NZ], ci[H_NP], ci[H_NI]
    tv = ci[H_TV]
    _rotate_selectors(ci, cf, wk, heading)
    indptr, columns = iseg(ci, I_s_indptr), iseg(ci, I_s_columns)
    sv = seg(wk, ci, B_sv)
    s_lo, s_hi = seg(cf, ci, K_s_lower), seg(cf, ci, K_s_upper)
    flags = seg(cf, ci, K_s_flags).reshape((p, 4))
    C = seg(wk, ci, B_C).reshape((ci[H_NROWS], nz))
    rlo, rhi, rref = seg(wk, ci, B_rlo), seg(wk, ci, B_rhi), seg(wk, ci, B_rref)
    G = seg(wk, ci, B_G).reshape((N, n, m))
    S = seg(wk, ci, B_S).reshape((N, n, m))
    PT = seg(wk, ci, B_PT).reshape((nz, N * n))
    f = seg(wk, ci, B_f)
    last = x_ref.shape[0] - 1
    for i in range(N):
        xr = x_ref[min(i, last)]
        base = i * n
        for q in range(p):
            row = ni + i * p + q
            for b in range(nz):
                C[row, b] = 0.0
            fr = 0.0
            ref = 0.0
            absolute = flags[q, 0] != 0.0
            for k in range(indptr[q], indptr[q + 1]):
                v, col = sv[k], columns[k]
                if tv == 0:
                    for j in range(min(i + 1, M - 1)):
                        for c in range(m):
                            C[row, j * m + c] += v * G[i - j, col, c]
                    if i >= M - 1:
                        for c in range(m):
                            C[row, (M - 1) * m + c] += v * S[i - M + 1, col, c]
                else:
                    for b in range(nz):
                        C[row, b] += v * PT[b, base + col]
                fr += v * f[base + col]
                if absolute and col < 20:
                    ref += v * xr[col]
            rlo[row] = (s_lo[q] - ref) - fr
            rhi[row] = (s_hi[q] - ref) - fr
            rref[row] = -fr


@numba.njit(cache=True, fastmath=_FM)
def tail_rows(ci, cf, wk, x_ref):
    """The state blocks on the constraint-horizon tail x̂(k+N+j) = Φʲ·x̂(k+N), Φ = A + B·K_t, j = 1…T,
    the reference held at x_r(k+N) (after :func:`state_rows`, which rotated the selectors)."""
    n, N, nz, p, ni, T = ci[H_N], ci[H_HN], ci[H_NZ], ci[H_NP], ci[H_NI], ci[H_T]
    nA = ci[H_NA]
    Nn, k0 = N * n, (N - 1) * n
    indptr, indices = iseg(ci, I_a_indptr), iseg(ci, I_a_indices)
    BK = seg(cf, ci, K_BK).reshape((n, n))
    al = seg(wk, ci, B_Av).reshape((nA, ci[H_NNZ]))[nA - 1]
    Phi = seg(wk, ci, B_Phi).reshape((n, n))
    XT = seg(wk, ci, B_XT).reshape((2, nz + 1, n))
    PT = seg(wk, ci, B_PT).reshape((nz, Nn))
    f = seg(wk, ci, B_f)
    Phi[:, :] = BK
    for r in range(n):
        for k in range(indptr[r], indptr[r + 1]):
            Phi[r, indices[k]] += al[k]
    for b in range(nz):
        XT[0, b, :] = PT[b, k0:Nn]
    XT[0, nz, :] = f[k0:Nn]
    x_last = x_ref[x_ref.shape[0] - 1]
    cur = 0
    for t in range(T):
        nxt = 1 - cur
        for b in range(nz + 1):
            for r in range(n):
                XT[nxt, b, r] = dot(Phi[r], XT[cur, b], n)
        cur = nxt
        X = XT[cur]
        _sample_rows(ci, cf, wk, ni + (N + t) * p, X, X[nz], 0, x_last)


@numba.njit(cache=True, inline="always")
def stack_bounds(ci, wk, first_row):
    """bu, bl (DAQP's stacked bounds, ±1e30 for none) from the z bounds and rows ``first_row``… ."""
    nb, nrows = ci[H_NB], ci[H_NROWS]
    zlo, zhi = seg(wk, ci, B_zlo), seg(wk, ci, B_zhi)
    rlo, rhi = seg(wk, ci, B_rlo), seg(wk, ci, B_rhi)
    bu, bl = seg(wk, ci, B_bu), seg(wk, ci, B_bl)
    if first_row == 0:
        for k in range(nb):
            bu[k] = min(zhi[k], 1e30)
            bl[k] = max(zlo[k], -1e30)
    for k in range(first_row, nrows):
        bu[nb + k] = min(rhi[k], 1e30)
        bl[nb + k] = max(rlo[k], -1e30)


@numba.njit(cache=True, fastmath=_FM)
def build(ci, cf, wk, x_error, u_prev, u_ref_flat, x_ref_flat, acc_flat, heading):
    """The hard QP of one sample in the buffers; returns the constant c of J = ½zᵀHz + gᵀz + c.

    The references arrive flat (a held value is one row): rows of 4 (u_r), 20 (x_r) and 3 (a_r);
    ``heading`` is ψ_r of the frame the errors are given in [rad] (world-frame selectors rotate by it).
    """
    u_ref = u_ref_flat.reshape((u_ref_flat.size // 4, 4))
    x_ref = x_ref_flat.reshape((x_ref_flat.size // 20, 20))
    acc = acc_flat.reshape((acc_flat.size // 3, 3))
    n, nx = ci[H_N], ci[H_NX]
    x0 = seg(wk, ci, B_x0)
    for r in range(nx):  # x̂(k) = [x̃(k); ũ(k−1)] (the second part for I-SSMPC only)
        x0[r] = x_error[r]
    for r in range(nx, n):
        x0[r] = u_prev[r - nx]
    predict(ci, cf, wk, x0, acc)
    c_const = cost(ci, cf, wk)
    input_rows(ci, cf, wk, u_prev, u_ref)
    if ci[H_NP] > 0:
        state_rows(ci, cf, wk, x_ref, heading)
        if ci[H_T] > 0:
            tail_rows(ci, cf, wk, x_ref)
    stack_bounds(ci, wk, 0)
    return c_const
