"""The numba kernel of :class:`~tiltrotor_drake.model.reference_grid.ReferenceGrid`: u_r (2.61) for many rows.

A leaf module (numpy, numba and the generated model terms only) so that
:func:`tiltrotor_drake.model.kernel.float_kernel` can compile it with the model kernel.
"""

import numpy as np
from numba import njit

from tiltrotor_drake.model._generated_model_float import model_terms


@njit(cache=True)
def reference_inputs(rows, qdd, p, mu):
    """u_r (2.61) into ``rows[:, 20:24]`` from the x_r of ``rows[:, 0:20]`` and q̈_r ``qdd`` (n, 10).

    u_r = B(q_r)⁺·(M(q_r)·q̈_r + C(q_r, q̇_r)·q̇_r + μ·q̇_r + G(q_r)); B⁺ is computed again only
    when the reference angles change from one row to the next (B depends on them alone).
    """
    n = rows.shape[0]
    pinv = np.zeros((4, 10))
    angles = np.zeros(7)
    have = False
    for i in range(n):
        q = rows[i, 0:10].copy()
        qd = rows[i, 10:20].copy()
        M, Cqd, G, B = model_terms(q, qd, p)
        rhs = M @ qdd[i] + Cqd + mu * qd + G
        same = have
        if have:
            for j in range(7):
                if q[3 + j] != angles[j]:
                    same = False
                    break
        if not same:
            pinv = np.ascontiguousarray(np.linalg.pinv(B))
            angles[:] = q[3:10]
            have = True
        rows[i, 20:24] = pinv @ rhs


#: Indices in q of the angles that the full-state reference solves for: φ, θ, α_r, α_l, γ₁, γ₂.
BALANCE_ANGLES = (3, 4, 6, 7, 8, 9)
_FD_STEP = 1e-7  # forward-difference step of the balance's Jacobian in the angles [rad]
_ITERATIONS = 60  # most chord steps per row
_REFRESH = 16  # chord steps between two evaluations of the Jacobian


@njit(cache=True)
def _set_sample(sample, q, qd, qdd):
    """q, q̇, q̈ on x, y, z, ψ from a packed trajectory sample (position, velocity, acceleration, ψ, ψ̇, ψ̈)."""
    q[0:3] = sample[0:3]
    q[5] = sample[9]
    qd[0:3] = sample[3:6]
    qd[5] = sample[10]
    qdd[0:3] = sample[6:9]
    qdd[5] = sample[11]


@njit(cache=True)
def _balance(z, q, qd, qdd, p, mu):
    """(B(q)·u − M(q)·q̈ − C(q, q̇)·q̇ − μ·q̇ − G(q), B(q)) with the angles and u = z[6:10] of ``z``."""
    for j in range(6):
        q[BALANCE_ANGLES[j]] = z[j]
    M, Cqd, G, B = model_terms(q, qd, p)
    return B @ z[6:10] - (M @ qdd + Cqd + mu * qd + G), B


@njit(cache=True)
def _jacobian(z, q, qd, qdd, p, mu):
    """∂balance/∂z (10, 10): the angles by forward differences, u exactly (the balance is B·u in u)."""
    J = np.empty((10, 10))
    base, B = _balance(z, q, qd, qdd, p, mu)
    e = z.copy()
    for j in range(6):
        e[j] = z[j] + _FD_STEP
        up, _ = _balance(e, q, qd, qdd, p, mu)
        e[j] = z[j]
        J[:, j] = (up - base) / _FD_STEP
    J[:, 6:10] = B
    return J


@njit(cache=True)
def full_state_rows(rows, now, plus, minus, span, z0, p, mu):
    """The full-state reference into ``rows[:, 0:24]`` (x_r (20), u_r (4)) from packed trajectory samples.

    ``now``, ``plus``, ``minus`` (n, 12): the trajectory at t, t₊ and t₋ (position, velocity,
    acceleration, ψ, ψ̇, ψ̈); ``span`` (n): t₊ − t₋; ``z0`` (10): the start of Newton's iteration
    (the hover equilibrium's angles and inputs). For each row, z = (φ, θ, α_r, α_l, γ₁, γ₂, f_r,
    f_l, τ_r, τ_l) solves the square balance

        B(q)·u = M(q)·q̈ + C(q, q̇)·q̇ + μ·q̇ + G(q)

    with x, y, z, ψ and their first and second derivatives from the trajectory and the solved
    angles held (their rates and accelerations zero in the balance). Each row starts from
    ``z0``, so a row is a function of its samples alone; the iteration is Newton's with the
    Jacobian kept for :data:`_REFRESH` steps (a chord method: the balance changes little over
    the small tilts of a flyable reference). The angle rates follow from the implicit
    function theorem, ż = −J⁻¹·∂F/∂t, with J the balance's Jacobian at the solution and ∂F/∂t
    the change of the balance between the samples at t₋ and t₊ over ``span`` (z held).
    Returns the largest balance residual over the rows [N, N·m].
    """
    n = rows.shape[0]
    q = np.zeros(10)
    qd = np.zeros(10)
    qdd = np.zeros(10)
    worst = 0.0
    for i in range(n):
        z = z0.copy()
        _set_sample(now[i], q, qd, qdd)
        for it in range(_ITERATIONS):  # chord steps: the Jacobian at the start, again every _REFRESH steps
            if it % _REFRESH == 0:
                J = _jacobian(z, q, qd, qdd, p, mu)
            r, _ = _balance(z, q, qd, qdd, p, mu)
            step = np.linalg.solve(J, r)
            z = z - step
            if np.max(np.abs(step)) <= 1e-13:
                break
        r, _ = _balance(z, q, qd, qdd, p, mu)
        worst = max(worst, np.max(np.abs(r)))
        J = _jacobian(z, q, qd, qdd, p, mu)
        _set_sample(plus[i], q, qd, qdd)
        f_plus, _ = _balance(z, q, qd, qdd, p, mu)
        _set_sample(minus[i], q, qd, qdd)
        f_minus, _ = _balance(z, q, qd, qdd, p, mu)
        rate = -np.linalg.solve(J, (f_plus - f_minus) / span[i])
        _set_sample(now[i], q, qd, qdd)
        for j in range(6):
            q[BALANCE_ANGLES[j]] = z[j]
            qd[BALANCE_ANGLES[j]] = rate[j]
        rows[i, 0:10] = q
        rows[i, 10:20] = qd
        rows[i, 20:24] = z[6:10]
        qd[:] = 0.0
    return worst
