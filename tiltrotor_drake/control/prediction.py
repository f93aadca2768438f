"""Prediction matrices of the MPCs (3.4–3.8, 4.3–4.9, 4.24–4.30).

For a discrete linear (error) model x(k+1) = A(k)·x(k) + B·v(k), the states predicted
over a horizon of ``N`` steps from the moves v̂ = [v(k|k); …; v(k+M−1|k)] are

    x̂ = [x(k+1|k); …; x(k+N|k)] = P·v̂ + Q·x(k),

with the last move held to the end of the horizon when M < N: v(k+j|k) = v(k+M−1|k)
for j ≥ M − 1. This is the dissertation's ε(k, i) term (4.9, 4.30): the last block
column of P is the sum of the blocks it replaces. The same functions serve the
non-incremental model (v = ũ, 24 states) and the incremental model (v = Δũ, the
28-state model of (4.1)).

Two variants of A over the horizon:

- *frozen*: A(k+j) = A(k), as in (4.7–4.8) and (4.28–4.29): ``A`` has shape (n, n);
- *time-varying*: A(k+j) from the future reference accelerations, (4.4–4.6) and
  (4.25–4.27): ``A`` has shape (N, n, n), ``A[j]`` = A(k+j).

The matrices are built from N matrix products (one per horizon step, each a batched
``numpy.matmul``), without Kronecker products and without Python loops over entries.
The MPC's per-sample build runs the same recursions in one numba kernel
(:mod:`.fast_qp`); these functions are the reference it is tested against.

Units follow the model: P maps the moves' units (N, N·m or their increments) to the
state units; Q is dimensionless (state to state).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "Prediction",
    "validate_horizons",
    "input_response",
    "prediction_matrices",
    "free_response",
    "transition_matrix",
]


@dataclass(frozen=True)
class Prediction:
    """The prediction x̂ = P·v̂ + Q·x(k) over N steps with M moves.

    Attributes
    ----------
    P : ndarray, shape (N·n, M·m)
        Forced response to the moves (state units per move unit).
    Q : ndarray, shape (N·n, n)
        Free response (state transition from x(k) to x(k+1) … x(k+N)).
    """

    P: NDArray[np.float64]
    Q: NDArray[np.float64]


def validate_horizons(N: int, M: int) -> None:
    """Raise ``ValueError`` unless 1 ≤ M ≤ N are integers."""
    if not isinstance(N, int | np.integer) or N < 1:
        raise ValueError(f"N (prediction horizon) must be an integer >= 1, got {N!r}")
    if not isinstance(M, int | np.integer) or not 1 <= M <= N:
        raise ValueError(f"M (control horizon) must be an integer with 1 <= M <= N = {N}, got {M!r}")


def _check_model(A: NDArray[np.float64], B: NDArray[np.float64], N: int) -> tuple[int, int, bool]:
    A = np.asarray(A)
    B = np.asarray(B)
    if B.ndim != 2:
        raise ValueError(f"B must be 2-D (n, m), got shape {B.shape}")
    n, m = B.shape
    if A.shape == (n, n):
        return n, m, False
    if A.shape == (N, n, n):
        return n, m, True
    raise ValueError(f"A must have shape ({n}, {n}) (frozen) or ({N}, {n}, {n}) (time-varying), got {A.shape}")


def _impulse_blocks(A: NDArray[np.float64], B: NDArray[np.float64], N: int, time_varying: bool) -> NDArray[np.float64]:
    """Blocks T[i, j] = Φ(k+i+1, k+j+1)·B (shape (N, N, n, m), zero for j > i).

    Φ(k+i+1, k+j+1) = A(k+i)·…·A(k+j+1) is the transition from step j+1 to i+1; the
    block is the effect of v(k+j) on x(k+i+1).
    """
    n, m = B.shape
    T = np.zeros((N, N, n, m))
    if not time_varying:
        # Toeplitz: T[i, j] = A^(i−j)·B. N−1 products.
        G = np.empty((N, n, m))
        G[0] = B
        for k in range(1, N):
            G[k] = A @ G[k - 1]
        for j in range(N):
            T[j:, j] = G[: N - j]
        return T
    # Row recursion: row i+1 = [A(k+i+1)·row i, B]; one batched product per step.
    T[0, 0] = B
    for i in range(1, N):
        T[i, :i] = np.matmul(A[i], T[i - 1, :i])
        T[i, i] = B
    return T


def input_response(A: NDArray[np.float64], B: NDArray[np.float64], N: int, M: int) -> NDArray[np.float64]:
    """The matrix P of x̂ = P·v̂ + Q·x(k), shape (N·n, M·m).

    Parameters
    ----------
    A : ndarray, shape (n, n) or (N, n, n)
        Frozen A(k), or the sequence A(k), …, A(k+N−1).
    B : ndarray, shape (n, m)
        Input matrix (constant over the horizon, as in (2.65)).
    N, M : int
        Prediction and control horizons, 1 ≤ M ≤ N. For M < N the last move is
        held to the end of the horizon.
    """
    validate_horizons(N, M)
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    _, _, tv = _check_model(A, B, N)
    return _input_response(A, B, N, M, tv)


def _input_response(A: NDArray[np.float64], B: NDArray[np.float64], N: int, M: int, tv: bool) -> NDArray[np.float64]:
    """:func:`input_response` without the checks (for callers that validated once)."""
    n, m = B.shape
    P = np.zeros((N, n, M, m))
    if not tv:
        # Toeplitz: block (i, j) = A^(i−j)·B; N−1 products, then block copies per column.
        G = np.empty((N, n, m))
        G[0] = B
        for k in range(1, N):
            np.matmul(A, G[k - 1], out=G[k])
        for j in range(M - 1):
            P[j:, :, j, :] = G[: N - j]
        np.cumsum(G[: N - M + 1], axis=0, out=P[M - 1:, :, M - 1, :])  # held last move: ε of (4.9)
        return P.reshape(N * n, M * m)
    T = _impulse_blocks(A, B, N, tv)
    P[:, :, : M - 1, :] = T[:, : M - 1].transpose(0, 2, 1, 3)
    P[:, :, M - 1, :] = T[:, M - 1:].sum(axis=1)  # held last move: ε of (4.27)
    return P.reshape(N * n, M * m)


def transition_matrix(A: NDArray[np.float64], N: int) -> NDArray[np.float64]:
    """The matrix Q = [Φ(k+1, k); …; Φ(k+N, k)], shape (N·n, n).

    ``A`` is the frozen A(k) (n, n) or the sequence A(k+j), j = 0…N−1 (N, n, n).
    """
    A = np.asarray(A, dtype=float)
    seq = A if A.ndim == 3 else None
    n = A.shape[-1]
    if seq is not None and seq.shape[0] != N:
        raise ValueError(f"time-varying A must have {N} matrices, got {seq.shape[0]}")
    Q = np.empty((N, n, n))
    Q[0] = A[0] if seq is not None else A
    for i in range(1, N):
        Q[i] = (seq[i] if seq is not None else A) @ Q[i - 1]
    return Q.reshape(N * n, n)


def prediction_matrices(A: NDArray[np.float64], B: NDArray[np.float64], N: int, M: int) -> Prediction:
    """Both prediction matrices, see :func:`input_response` and :func:`transition_matrix`."""
    return Prediction(P=input_response(A, B, N, M), Q=transition_matrix(A, N))


def free_response(A: NDArray[np.float64], x0: NDArray[np.float64], N: int) -> NDArray[np.float64]:
    """Q·x(k) without forming Q: N matrix–vector products, shape (N·n,).

    ``A`` is frozen (n, n) or time-varying (N, n, n); ``x0`` is x(k) (n).
    """
    A = np.asarray(A, dtype=float)
    x = np.asarray(x0, dtype=float)
    n = x.shape[0]
    out = np.empty((N, n))
    if A.ndim == 2:
        for i in range(N):
            x = A @ x
            out[i] = x
    else:
        for i in range(N):
            x = A[i] @ x
            out[i] = x
    return out.reshape(N * n)
