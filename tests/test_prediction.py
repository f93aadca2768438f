"""Prediction matrices P, Q against a direct simulation of the model (an independent computation)."""

from __future__ import annotations

import numpy as np
import pytest

from tiltrotor_drake.control.prediction import (
    free_response,
    input_response,
    prediction_matrices,
    transition_matrix,
)


def _random_model(rng: np.random.Generator, n: int, m: int, N: int | None = None):
    """A random (slightly unstable) A, or a sequence of N of them, and B."""
    shape = (n, n) if N is None else (N, n, n)
    A = np.eye(n) + 0.1 * rng.standard_normal(shape)
    B = rng.standard_normal((n, m))
    return A, B


def _simulate(A, B, x0, moves, N):
    """x(k+1…k+N) by stepping the model, the last of the M moves held to the end of the horizon."""
    M = moves.shape[0]
    x = x0.copy()
    out = []
    for j in range(N):
        Aj = A if A.ndim == 2 else A[j]
        x = Aj @ x + B @ moves[min(j, M - 1)]
        out.append(x)
    return np.concatenate(out)


@pytest.mark.parametrize("time_varying", [False, True])
@pytest.mark.parametrize("N, M", [(1, 1), (5, 1), (5, 2), (5, 5), (7, 3), (12, 4)])
def test_prediction_equals_simulation(rng, N, M, time_varying):
    n, m = 6, 3
    A, B = _random_model(rng, n, m, N if time_varying else None)
    pred = prediction_matrices(A, B, N, M)
    assert pred.P.shape == (N * n, M * m) and pred.Q.shape == (N * n, n)
    for _ in range(3):
        x0 = rng.standard_normal(n)
        moves = rng.standard_normal((M, m))
        expected = _simulate(A, B, x0, moves, N)
        np.testing.assert_allclose(pred.P @ moves.reshape(-1) + pred.Q @ x0, expected, rtol=1e-11, atol=1e-11)
        np.testing.assert_allclose(free_response(A, x0, N), pred.Q @ x0, rtol=1e-12, atol=1e-12)


def test_held_last_move_is_the_dissertation_epsilon(rng):
    """Frozen A, M < N: block (i, M) of P is A^(i−M)·B + ε with ε = Σ_{l<i−M} A^l·B (4.7–4.9)."""
    n, m, N, M = 5, 2, 6, 2
    A, B = _random_model(rng, n, m)
    P = input_response(A, B, N, M).reshape(N, n, M, m)
    power = np.linalg.matrix_power
    for i in range(1, N + 1):  # row i predicts x(k+i)
        for j in range(1, M + 1):  # column j multiplies v(k+j−1)
            if j < M:
                expected = power(A, i - j) @ B if i >= j else np.zeros((n, m))
            else:
                expected = sum((power(A, l) @ B for l in range(0, i - M + 1)), np.zeros((n, m)))
            np.testing.assert_allclose(P[i - 1, :, j - 1, :], expected, rtol=1e-12, atol=1e-12)


def test_frozen_equals_constant_time_varying_sequence(rng):
    n, m, N, M = 4, 2, 5, 2
    A, B = _random_model(rng, n, m)
    seq = np.repeat(A[None], N, axis=0)
    np.testing.assert_allclose(input_response(seq, B, N, M), input_response(A, B, N, M), atol=1e-13)
    np.testing.assert_allclose(transition_matrix(seq, N), transition_matrix(A, N), atol=1e-13)


def test_time_varying_uses_each_matrix_in_order(rng):
    """Swapping two matrices of the sequence changes the prediction (A(k+j) is not reordered)."""
    n, m, N = 4, 2, 4
    A, B = _random_model(rng, n, m, N)
    swapped = A[[1, 0, 2, 3]]
    assert not np.allclose(transition_matrix(A, N), transition_matrix(swapped, N))
    Q = transition_matrix(A, N).reshape(N, n, n)
    np.testing.assert_allclose(Q[1], A[1] @ A[0], atol=1e-13)


@pytest.mark.parametrize(
    "N, M, match",
    [(0, 1, "N"), (3, 0, "M"), (3, 4, "M"), (2.5, 1, "N")],
)
def test_bad_horizons_raise(N, M, match):
    with pytest.raises(ValueError, match=match):
        input_response(np.eye(2), np.ones((2, 1)), N, M)


def test_bad_shapes_raise():
    with pytest.raises(ValueError, match="A must have shape"):
        input_response(np.eye(3), np.ones((2, 1)), 3, 1)
    with pytest.raises(ValueError, match="B must be 2-D"):
        input_response(np.eye(2), np.ones(2), 3, 1)
    with pytest.raises(ValueError, match="time-varying A"):
        transition_matrix(np.ones((2, 3, 3)), 3)
