"""The numba kernels that check, relax and solve the QP that :mod:`.qp_kernels` builds, and the fused step.

:func:`relax` widens the state rows that the fallback LQR's plan violates (of the blocks that allow
it) to that plan, :func:`check` is :func:`~tiltrotor_drake.control.qp.check_solution` on the buffers
(and writes P·z + f), :func:`unconstrained` the exact shortcut z* = −H⁻¹g when it meets every row,
and :func:`qp_step` the whole hard QP of a sample — build, relaxation, shortcut, DAQP's C entry
(:mod:`.daqp_c`) warm-started from the last working set, check, result vector — in one call.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from tiltrotor_drake.control import daqp_c
from tiltrotor_drake.control.qp_kernels import FASTMATH as _FM
from tiltrotor_drake.control.qp_kernels import build, dot, stack_bounds
from tiltrotor_drake.control.qp_layout import (
    B_C,
    B_H,
    B_PT,
    H_HN,
    H_M,
    H_N,
    H_NB,
    H_NI,
    H_NP,
    H_NROWS,
    H_NZ,
    H_OPTS,
    K_K,
    O_ADDR,
    O_HAS_DAQP,
    O_INCREMENTAL,
    O_RELAX,
    O_TRY_UNCONSTRAINED,
    O_WARM,
    O_WARM_VALID,
    R_ACTIVE,
    R_BY,
    R_C,
    R_EXIT,
    R_FEAS,
    R_ITER,
    R_OBJ,
    R_RELAXED,
    R_VIOL,
    B_chol,
    B_dres,
    B_f,
    B_g,
    B_lam,
    B_out,
    B_pred,
    B_r,
    B_rhi,
    B_rlo,
    B_rref,
    B_sense,
    B_z,
    B_zd,
    B_zf,
    B_zhi,
    B_zlo,
    K_clip_hi,
    K_clip_lo,
    K_s_flags,
    K_tol,
    seg,
)


@numba.njit(cache=True, fastmath=_FM)
def check(ci, wk, z, feas_tol, active_tol):
    """check_solution on the buffers for z; also pred = P·z + f. Returns (violation, n_active, feasible)."""
    n, N, nz, nrows, nb = ci[H_N], ci[H_HN], ci[H_NZ], ci[H_NROWS], ci[H_NB]
    Nn = N * n
    PT = seg(wk, ci, B_PT).reshape((nz, Nn))
    f = seg(wk, ci, B_f)
    C = seg(wk, ci, B_C).reshape((nrows, nz))
    zlo = seg(wk, ci, B_zlo)
    zhi = seg(wk, ci, B_zhi)
    rlo = seg(wk, ci, B_rlo)
    rhi = seg(wk, ci, B_rhi)
    pred = seg(wk, ci, B_pred)
    r_ = seg(wk, ci, B_r)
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
            v = dot(C[k - nb], z, nz)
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
def unconstrained(ci, wk, feas_tol, active_tol):
    """z* = −H⁻¹g by Cholesky; (ok, objective, n_active, violation): ok when z* meets every bound and row exactly."""
    nz = ci[H_NZ]
    H = seg(wk, ci, B_H).reshape((nz, nz))
    g = seg(wk, ci, B_g)
    z = seg(wk, ci, B_z)
    Lc = seg(wk, ci, B_chol).reshape((nz, nz))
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
    violation, n_active, _ = check(ci, wk, z, feas_tol, active_tol)
    if violation > 0.0:
        return False, math.nan, 0, violation
    obj = 0.0
    for a in range(nz):
        obj += g[a] * z[a]
    return True, 0.5 * obj, n_active, violation  # ½zᵀHz + gᵀz at z = −H⁻¹g


@numba.njit(cache=True)
def fallback_plan_into(K, x_error, u_prev, u_ref0, u_lo, u_hi, M, incremental, z):
    """The decision vector of the fallback LQR's plan in ``z``: ũ_L = clip(−K·x̃(k), u_lo − u_r(k), u_hi − u_r(k))
    held over the M moves (NI-SSMPC: z = [ũ_L; …; ũ_L]; I-SSMPC: z = [ũ_L − ũ(k−1); 0; …; 0])."""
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


@numba.njit(cache=True)
def relax(ci, cf, wk, x_error, u_prev, u_ref0, incremental) -> int:
    """Widen the state rows that the fallback LQR's plan violates (and whose block allows it) to that plan's
    value: the MPC may do no worse on them than its fallback, and is asked for no more. Such a row is also
    widened to the reference (x̃ = 0) when the reference itself lies outside the row's bounds: a box that
    excludes the reference would otherwise hold the MPC to the fallback's held plan, short of the reference,
    at every sample (a hover above the arena's ceiling). Returns the rows widened; restacks DAQP's bounds
    when any was."""
    nz, ni, nrows, M, p = ci[H_NZ], ci[H_NI], ci[H_NROWS], ci[H_M], ci[H_NP]
    K = seg(cf, ci, K_K).reshape((4, x_error.shape[0]))
    C = seg(wk, ci, B_C).reshape((nrows, nz))
    rlo, rhi, rref = seg(wk, ci, B_rlo), seg(wk, ci, B_rhi), seg(wk, ci, B_rref)
    flags = seg(cf, ci, K_s_flags).reshape((p, 4))
    z = seg(wk, ci, B_zf)
    fallback_plan_into(K, x_error, u_prev, u_ref0, seg(cf, ci, K_clip_lo), seg(cf, ci, K_clip_hi), M, incremental, z)
    widened = 0
    q = 0
    for r in range(ni, nrows):
        relaxable = flags[q, 2] != 0.0
        q = q + 1 if q + 1 < p else 0
        if not relaxable:
            continue
        y = 0.0
        for k in range(nz):
            y += C[r, k] * z[k]
        if y < rlo[r] or y > rhi[r]:
            widened += 1
            rlo[r] = min(rlo[r], y, rref[r])
            rhi[r] = max(rhi[r], y, rref[r])
    if widened:
        stack_bounds(ci, wk, 0)
    return widened


# ----------------------------------------------------------------------------- the fused step
@numba.njit(cache=True, inline="always")
def _write_result(ci, wk, z, u_prev, u_ref0, incremental, res):
    """res = [u = u_r(k) + ũ(k) (4); ũ(k) (4); z (nz); P·z + f (N·n)], ũ(k) = z[0:4] (+ ũ(k−1) for I-SSMPC)."""
    nz, Nn = ci[H_NZ], ci[H_HN] * ci[H_N]
    pred = seg(wk, ci, B_pred)
    for c in range(4):
        u_err = z[c] + u_prev[c] if incremental else z[c]
        res[4 + c] = u_err
        res[c] = u_ref0[c] + u_err
    for a in range(nz):
        res[8 + a] = z[a]
    for k in range(Nn):
        res[8 + nz + k] = pred[k]


@numba.njit(cache=True)
def _daqp_solve(ci, wk, opts):
    """DAQP's C entry on the buffers, warm-started from the last working set (again from the empty one if DAQP
    rejects it); returns (exit flag, iterations) and keeps the next warm start."""
    m = ci[H_NB] + ci[H_NROWS]
    sense = seg(wk, ci, B_sense).view(np.int32)
    flags = seg(wk, ci, B_dres).view(np.int32)
    a = O_ADDR
    warm = opts[O_WARM] != 0 and opts[O_WARM_VALID] != 0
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
    lam = seg(wk, ci, B_lam)
    if exitflag >= 1:  # the next warm start: DAQP's flags, 1 active (upper), 3 active at the lower bound
        for k in range(m):
            sense[k] = 1 if lam[k] > 0 else (3 if lam[k] < 0 else 0)
        opts[O_WARM_VALID] = 1
    else:
        opts[O_WARM_VALID] = 0
    return exitflag, iterations


@numba.njit(cache=True)
def qp_step(ci, cf, wk, x_error, u_prev, u_ref, x_ref, acc, heading, res):
    """One hard QP, built, relaxed, solved and checked in one call (see :meth:`~.fast_qp.FastQp.step`)."""
    opts = ci[ci[H_OPTS]:]
    out = seg(wk, ci, B_out)
    tol = seg(cf, ci, K_tol)
    feas_tol, active_tol = tol[0], tol[1]
    incremental = opts[O_INCREMENTAL] != 0
    out[R_C] = build(ci, cf, wk, x_error, u_prev, u_ref, x_ref, acc, heading)
    out[R_RELAXED] = relax(ci, cf, wk, x_error, u_prev, u_ref[0:4], incremental) if opts[O_RELAX] else 0
    if opts[O_TRY_UNCONSTRAINED]:
        ok, objective, n_active, violation = unconstrained(ci, wk, feas_tol, active_tol)
        if ok:
            opts[O_WARM_VALID] = 0
            out[R_BY], out[R_EXIT], out[R_ITER], out[R_ACTIVE] = 0.0, 1.0, 0.0, n_active
            out[R_VIOL], out[R_OBJ], out[R_FEAS] = violation, objective, 1.0
            _write_result(ci, wk, seg(wk, ci, B_z), u_prev, u_ref[0:4], incremental, res)
            return
    if not opts[O_HAS_DAQP]:
        out[R_BY] = 2.0
        return
    exitflag, iterations = _daqp_solve(ci, wk, opts)
    zd = seg(wk, ci, B_zd)
    violation, n_active, feasible = check(ci, wk, zd, feas_tol, active_tol)
    dres = seg(wk, ci, B_dres)
    out[R_BY], out[R_EXIT], out[R_ITER], out[R_ACTIVE] = 1.0, exitflag, iterations, n_active
    out[R_VIOL], out[R_OBJ], out[R_FEAS] = violation, dres[daqp_c.RESULT_FVAL], 1.0 if feasible else 0.0
    _write_result(ci, wk, zd, u_prev, u_ref[0:4], incremental, res)
