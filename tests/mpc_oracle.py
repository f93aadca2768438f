"""A second implementation of the MPC's QP, in plain numpy, to check the one builder of the package.

:func:`oracle_qp` builds the hard QP of one sample from an MPC's design and its settings'
constraint blocks (``MpcSettings.constraint_blocks``) the way the dissertation writes it: P and
f from :mod:`tiltrotor_drake.control.prediction`, H = 2(PᵀW_yP + W_u), g = 2PᵀW_y(f − x̂_r) −
2W_u·û_r (3.16, 4.17, 4.36), every input block written out from its definition (ũ(k+j) or
Δũ(k+j) as a linear function of z and ũ(k−1)), every state block as S(ψ)·(P_i·z + f_i) against
its bounds less S·x_r(k+i) (4.20), the tail through Φ = A + B·K_t, and the fallback relaxation
by the LQR's clipped, held plan. Nothing here imports the builder or the compiled rows.
"""

from __future__ import annotations

import math

import numpy as np

from tiltrotor_drake.control.formulation import InputConstraint, StateConstraint
from tiltrotor_drake.control.kinds import ControllerKind
from tiltrotor_drake.control.mpc import BoxRelaxation, PredictionModel
from tiltrotor_drake.control.prediction import free_response, input_response
from tiltrotor_drake.control.qp import QpData

N_X = 24


def _held(value, rows: int, cols: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    return np.broadcast_to(arr, (rows, cols)) if arr.shape == (cols,) else arr


def _model(mpc, acceleration):
    a = np.asarray(acceleration, dtype=float)
    if mpc.settings.prediction is PredictionModel.TIME_VARYING:
        return mpc.design.A(_held(a, mpc.N, 3)), mpc.design.B
    return mpc.design.A(a if a.ndim == 1 else a[0]), mpc.design.B


def _input_map(incremental: bool, increment: bool, M: int):
    """(Γ (4M, 4M), γ (4M, 4)) with ũ(k+j) (or Δũ(k+j)) stacked = Γ·z + γ·ũ(k−1)."""
    I4 = np.eye(4)
    T = np.kron(np.tril(np.ones((M, M))), I4)  # cumulative sums of the moves
    D = np.kron(np.eye(M) - np.eye(M, k=-1), I4)  # differences of consecutive moves
    first = np.zeros((4 * M, 4))
    first[:4] = I4
    if incremental:
        return (np.eye(4 * M), np.zeros((4 * M, 4))) if increment else (T, np.tile(I4, (M, 1)))
    return (D, -first) if increment else (np.eye(4 * M), np.zeros((4 * M, 4)))


def _rotate(S: np.ndarray, heading: float) -> np.ndarray:
    """s_h = s_w·R_z(ψ) on the (x, y), (ẋ, ẏ), (ξ_x, ξ_y) column pairs."""
    c, s = math.cos(heading), math.sin(heading)
    out = S.copy()
    for a, b in ((0, 1), (10, 11), (20, 21)):
        out[:, a] = S[:, a] * c + S[:, b] * s
        out[:, b] = -S[:, a] * s + S[:, b] * c
    return out


def fallback_plan(mpc, x_error, u_prev, u_ref0) -> np.ndarray:
    """The decision vector of the fallback LQR's plan: ũ_L = clip(−K·x̃(k)) in the input box, held over the moves."""
    lo, hi = np.full(4, -np.inf), np.full(4, np.inf)
    for b in mpc.settings.constraint_blocks():
        if isinstance(b, InputConstraint) and not b.increment:
            lo, hi = np.maximum(lo, b.lower), np.minimum(hi, b.upper)
    u = np.clip(-(mpc.design.lqr_gain @ x_error), lo - u_ref0, hi - u_ref0)
    if mpc.kind is ControllerKind.NI_SSMPC:
        return np.tile(u, mpc.M)
    z = np.zeros(4 * mpc.M)
    z[:4] = u - u_prev
    return z


def oracle_qp(mpc, x_error, u_ref, x_ref, acceleration=(0.0, 0.0, 0.0), u_prev=None, heading=0.0,
              x_target=None, v_target=None):
    """(QpData, P, f, c) of one sample's hard QP; rows ordered as the builder orders them (input rows that are
    not simple bounds, then the state rows of samples 1…N and the tail), simple bounds intersected."""
    N, M, n = mpc.N, mpc.M, mpc.n
    nz = 4 * M
    incremental = mpc.kind is ControllerKind.I_SSMPC
    x_error = np.asarray(x_error, dtype=float)
    u_prev = np.zeros(4) if u_prev is None else np.asarray(u_prev, dtype=float)
    x0 = np.concatenate([x_error, u_prev]) if incremental else x_error
    A, B = _model(mpc, acceleration)
    P = input_response(A, B, N, M)
    f = free_response(A, x0, N)
    # cost (3.16): W_y = blkdiag(Σ_ρ, …, Σ_ρ, L), W_u = blkdiag(Σ_λ, …)
    Wy = np.kron(np.eye(N), mpc.design.state_weight)
    Wy[(N - 1) * n:, (N - 1) * n:] = mpc.design.terminal_weight
    Wu = np.kron(np.eye(M), mpc.design.input_weight)
    e = f if x_target is None else f - _held(x_target, N, n).reshape(-1)
    H = 2.0 * (P.T @ Wy @ P + Wu)
    g = 2.0 * P.T @ Wy @ e
    c = float(e @ Wy @ e)
    if v_target is not None:
        vt = _held(v_target, M, 4).reshape(-1)
        g = g - 2.0 * Wu @ vt
        c += float(vt @ Wu @ vt)
    blocks = mpc.settings.constraint_blocks()
    u_r = _held(u_ref, M, 4)
    z_lo, z_hi = np.full(nz, -np.inf), np.full(nz, np.inf)
    has_bounds = False
    rows, lo, hi = [], [], []
    for b in blocks:
        if not isinstance(b, InputConstraint):
            continue
        Gam, gam = _input_map(incremental, b.increment, M)
        ref = np.zeros(nz) if b.increment else u_r.reshape(-1)
        offset = gam @ u_prev + ref
        blo, bhi = np.tile(b.lower, M) - offset, np.tile(b.upper, M) - offset
        for r in range(nz):
            nonzero = np.flatnonzero(Gam[r])
            if nonzero.size == 1 and Gam[r, nonzero[0]] == 1.0:
                a = nonzero[0]
                has_bounds = True
                z_lo[a], z_hi[a] = max(z_lo[a], blo[r]), min(z_hi[a], bhi[r])
            else:
                rows.append(Gam[r])
                lo.append(blo[r])
                hi.append(bhi[r])
    ni = len(rows)
    states = [b for b in blocks if isinstance(b, StateConstraint)]
    if states:
        T = mpc.settings.constraint_horizon
        X = [np.column_stack([P[i * n:(i + 1) * n], f[i * n:(i + 1) * n]]) for i in range(N)]
        if T:
            A_last = A if A.ndim == 2 else A[-1]
            Phi = A_last + mpc.design.B @ mpc.design.terminal_gain
            for _ in range(T):
                X.append(Phi @ X[-1])
        x_r = _held(x_ref, N, 20)
        reference = []  # C·z at x̃ = 0 per state row: −S·f_i
        for i, Xi in enumerate(X):
            xr_i = np.concatenate([x_r[min(i, N - 1)], np.zeros(4)])
            for b in states:
                S = _rotate(b.selector, heading) if b.world_frame else b.selector
                S = np.column_stack([S, np.zeros((S.shape[0], n - N_X))])  # ũ(k−1) is never bounded
                ref = S[:, :N_X] @ xr_i if b.absolute else np.zeros(S.shape[0])
                free = S @ Xi[:, nz]
                reference += list(-free)
                rows += list(S @ Xi[:, :nz])
                lo += list(b.lower - ref - free)
                hi += list(b.upper - ref - free)
    C = np.array(rows, dtype=float).reshape(-1, nz)
    lo, hi = np.array(lo, dtype=float), np.array(hi, dtype=float)
    if states and mpc.settings.box_relaxation is BoxRelaxation.FALLBACK:
        relax = np.concatenate([np.full(b.num_rows, b.relax_to_fallback) for b in states])
        relax = np.tile(relax, (C.shape[0] - ni) // relax.size)
        y = C[ni:] @ fallback_plan(mpc, x_error, u_prev, u_r[0])
        out = relax & ((y < lo[ni:]) | (y > hi[ni:]))
        ref = np.array(reference)  # a widened row also takes in the reference when the box excludes it
        lo[ni:][out] = np.minimum(np.minimum(lo[ni:], y), ref)[out]
        hi[ni:][out] = np.maximum(np.maximum(hi[ni:], y), ref)[out]
    data = QpData(H, g, C, lo, hi, z_lo if has_bounds else None, z_hi if has_bounds else None)
    return data, P, f, c
