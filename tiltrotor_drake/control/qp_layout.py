"""Where the QP builder's kernels find their data: the layout of the three arrays they share.

The kernels of :mod:`.qp_kernels` take few arguments (numba unboxes each one on every call):

- ``ci`` (int64): a header of sizes and flags (``H_*``), then a (start, stop) pair per float
  segment and per integer segment, the integer segments themselves (sparsity patterns, column
  lists) and the fused step's options (``O_*``) at ``ci[ci[H_OPTS]:]``;
- ``cf`` (float64): the constants (``K_*``): the model, the weights, the compiled constraint blocks;
- ``wk`` (float64): the buffers (``B_*``): prediction, QP data, solver workspace, results.

:func:`seg` is a float segment of ``cf`` or ``wk``, :func:`iseg` an integer segment of ``ci``
(both inlined into the kernels that use them).
"""

from __future__ import annotations

import numba

HEADER: tuple[str, ...] = (
    "N",  # n, states of the prediction model (28 or 24)
    "HN",  # N, prediction horizon
    "M",  # control horizon
    "NZ",  # decision variables, 4·M
    "NP",  # state-constraint rows per predicted sample
    "T",  # constraint-horizon samples after N
    "TV",  # time-varying prediction (1) or frozen A_z(k) (0)
    "WDIAG",  # Σ_ρ is diagonal
    "NNZ",  # entries of the A_z sparsity pattern
    "NI",  # general input rows (D·z)
    "NROWS",  # all general rows: NI + (N + T)·NP
    "NA",  # A_z matrices evaluated per sample (N or 1)
    "NB",  # simple bounds on z (NZ or 0)
    "NX",  # size of x̃ (24)
    "NBE",  # simple-bound entries (several may act on one z entry)
    "OPTS",  # offset of the options in ci
)
(H_N, H_HN, H_M, H_NZ, H_NP, H_T, H_TV, H_WDIAG, H_NNZ, H_NI, H_NROWS, H_NA, H_NB, H_NX, H_NBE,
 H_OPTS) = range(len(HEADER))
HEADER_SIZE = len(HEADER)

#: Buffers of ``wk`` in order.
BUFFERS: tuple[str, ...] = (
    "Av", "G", "S", "PT", "f", "H", "g", "C", "rlo", "rhi", "zlo", "zhi", "XT", "Phi", "LPT", "tmp", "x0", "We",
    "z", "pred", "chol", "bu", "bl", "r", "zd", "lam", "zf", "out", "dres", "sense", "sv", "rref")
(B_Av, B_G, B_S, B_PT, B_f, B_H, B_g, B_C, B_rlo, B_rhi, B_zlo, B_zhi, B_XT, B_Phi, B_LPT, B_tmp, B_x0, B_We, B_z,
 B_pred, B_chol, B_bu, B_bl, B_r, B_zd, B_lam, B_zf, B_out, B_dres, B_sense, B_sv, B_rref) = range(len(BUFFERS))
#: ``rref`` holds, per state row, the row's value C·z at which the predicted state is the reference (x̃ = 0).

#: Constants of ``cf`` in order (their segment numbers follow the buffers').
CONSTANTS: tuple[str, ...] = (
    "Abv",  # A_basis on its sparsity pattern (4, nnz)
    "B", "wt", "W", "L", "Wu",
    "BK",  # B·K_t of the terminal policy
    "K",  # fallback LQR gain (4, 24)
    "clip_lo", "clip_hi",  # the input box the fallback plan is clipped to
    "tol",  # [feasibility, active] tolerances of the result check
    "bound_data",  # (NBE, 6) simple-bound entries
    "row_data",  # (NI, 6) input-row entries
    "s_template",  # (NP, 24) stacked state selectors as declared
    "s_lower", "s_upper",  # (NP,) state-row bounds
    "s_flags",  # (NP, 4) [absolute, world_frame, relax_to_fallback, soft]
)
_KB = len(BUFFERS)
(K_Abv, K_B, K_wt, K_W, K_L, K_Wu, K_BK, K_K, K_clip_lo, K_clip_hi, K_tol, K_bound_data, K_row_data, K_s_template,
 K_s_lower, K_s_upper, K_s_flags) = range(_KB, _KB + len(CONSTANTS))

#: Integer segments of ``ci`` in order (their segment numbers follow the constants').
INTS: tuple[str, ...] = ("a_indptr", "a_indices", "bound_columns", "s_indptr", "s_columns")
_KI = _KB + len(CONSTANTS)
I_a_indptr, I_a_indices, I_bound_columns, I_s_indptr, I_s_columns = range(_KI, _KI + len(INTS))
NUM_SEGMENTS = _KI + len(INTS)

#: Options of the fused step at ``ci[ci[H_OPTS]:]``: flags, then DAQP's four addresses.
O_TRY_UNCONSTRAINED, O_WARM, O_RELAX, O_INCREMENTAL, O_HAS_DAQP, O_WARM_VALID, O_ADDR = range(7)
N_OPTS = O_ADDR + 4

#: ``out`` buffer of the fused step: c, solved by (0 shortcut, 1 DAQP, 2 neither: H not PD and no DAQP),
#: exit flag, iterations, active constraints, violation, objective, feasible (1/0), rows relaxed.
R_C, R_BY, R_EXIT, R_ITER, R_ACTIVE, R_VIOL, R_OBJ, R_FEAS, R_RELAXED = range(9)
N_OUT = 9


@numba.njit(cache=True, inline="always")
def seg(arr, ci, k):
    """Float segment ``k`` (a ``B_*`` or ``K_*`` number) of ``wk`` or ``cf``."""
    o = HEADER_SIZE + 2 * k
    return arr[ci[o]:ci[o + 1]]


@numba.njit(cache=True, inline="always")
def iseg(ci, k):
    """Integer segment ``k`` (an ``I_*`` number) of ``ci``."""
    o = HEADER_SIZE + 2 * k
    return ci[ci[o]:ci[o + 1]]
