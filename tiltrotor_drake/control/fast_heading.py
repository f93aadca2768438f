"""The controller wrappers' per-sample heading-frame arithmetic, fused into numba kernels.

:func:`prepare` does in one call what :mod:`tiltrotor_drake.control.heading` does in a
dozen small numpy calls per sample: the world-frame error and its
wrap, one :meth:`~tiltrotor_drake.control.heading.ReferenceGovernor.step`, the error and
integral states in the governed reference's heading frame, the governed horizon reference
in that frame and the rotated reference accelerations. :func:`finish` maps the integral
states back to the world frame and rotates the predicted positions. The numpy functions of
:mod:`~tiltrotor_drake.control.heading` stay the reference; ``tests/test_speed_paths.py``
checks these kernels against them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_TWO_PI = 2.0 * math.pi


@njit(cache=True)
def _wrap(a):
    if a > -math.pi and a <= math.pi:
        return a
    r = math.pi - np.mod(math.pi - a, _TWO_PI)
    return r + _TWO_PI if r <= -math.pi else r  # −π (the mod rounded to 2π) is π


@njit(cache=True)
def prepare(x, x_r, xi, g, gov, states, accs):
    """One sample's inputs to the MPC.

    ``x`` plant state (20), ``x_r`` reference state (20), ``xi`` world-frame integral
    states (4), ``g`` governor state (8), ``gov`` = [active, position, velocity, heading,
    φ00, φ01, φ10, φ11] of the :class:`~tiltrotor_drake.control.heading.ReferenceGovernor`,
    ``states`` the world-frame horizon reference (N, 20), ``accs`` its accelerations (K, 3).

    Returns (x_error (24), x_ref (N, 20), acc (K, 3), new governor state (8), ψ_r of the
    governed reference); the governed world-frame horizon positions are
    ``x_ref[:, 0:3]`` rotated back by ψ_r (see :func:`finish`).
    """
    e = np.empty(20)
    for i in range(20):
        e[i] = x[i] - x_r[i]
    for i in range(3, 10):
        e[i] = _wrap(e[i])
    d = np.zeros(8)
    if gov[0] > 0.5:
        p00, p01, p10, p11 = gov[4], gov[5], gov[6], gov[7]
        for i in range(3):
            d[i] = p00 * g[i] + p01 * g[3 + i]
            d[3 + i] = p10 * g[i] + p11 * g[3 + i]
        d[6] = p00 * g[6] + p01 * g[7]
        d[7] = p10 * g[6] + p11 * g[7]
        for i in range(3):
            e[i] -= d[i]
            e[10 + i] -= d[3 + i]
        e[5] = _wrap(e[5] - d[6])
        e[15] -= d[7]
        for first, dfirst, bound in ((0, 0, gov[1]), (10, 3, gov[2])):
            v = e[first:first + 3].copy()
            norm = math.sqrt(np.dot(v, v))  # as np.linalg.norm (BLAS ddot), to the last bit
            if norm > bound:
                scale = 1.0 - bound / norm
                for i in range(3):
                    excess = e[first + i] * scale
                    e[first + i] -= excess
                    d[dfirst + i] += excess
        if abs(e[5]) > gov[3]:
            excess = e[5] - math.copysign(gov[3], e[5])
            e[5] -= excess
            d[6] += excess
    psi_r = x_r[5] + d[6]
    c, s = math.cos(-psi_r), math.sin(-psi_r)
    x_error = np.empty(24)
    for i in range(20):
        x_error[i] = e[i]
    for i in (0, 10):
        x_error[i] = c * e[i] - s * e[i + 1]
        x_error[i + 1] = s * e[i] + c * e[i + 1]
    x_error[20] = c * xi[0] - s * xi[1]
    x_error[21] = s * xi[0] + c * xi[1]
    x_error[22] = xi[2]
    x_error[23] = xi[3]
    n = states.shape[0]
    x_ref = np.empty((n, 20))
    for k in range(n):
        for i in range(20):
            x_ref[k, i] = states[k, i]
        for i in range(3):
            x_ref[k, i] += d[i]
            x_ref[k, 10 + i] += d[3 + i]
        x_ref[k, 5] = _wrap((x_ref[k, 5] + d[6]) - psi_r)
        x_ref[k, 15] += d[7]
        for i in (0, 10):
            a, b = x_ref[k, i], x_ref[k, i + 1]
            x_ref[k, i] = c * a - s * b
            x_ref[k, i + 1] = s * a + c * b
    m = accs.shape[0]
    acc = np.empty((m, 3))
    for k in range(m):
        acc[k, 0] = c * accs[k, 0] - s * accs[k, 1]
        acc[k, 1] = s * accs[k, 0] + c * accs[k, 1]
        acc[k, 2] = accs[k, 2]
    return x_error, x_ref, acc, d, psi_r


@njit(cache=True)
def finish(xi_heading, x_ref, predicted, psi_r):
    """(ξ in the world frame (4), predicted world positions R_z(ψ_r)(x_ref + x̃)[:, 0:3] as (3·N),
    whether they are all finite)."""
    c, s = math.cos(psi_r), math.sin(psi_r)
    xi = np.empty(4)
    xi[0] = c * xi_heading[0] - s * xi_heading[1]
    xi[1] = s * xi_heading[0] + c * xi_heading[1]
    xi[2] = xi_heading[2]
    xi[3] = xi_heading[3]
    n = x_ref.shape[0]
    out = np.empty(3 * n)
    finite = True
    for k in range(n):
        a = x_ref[k, 0] + predicted[k, 0]
        b = x_ref[k, 1] + predicted[k, 1]
        out[3 * k] = c * a - s * b
        out[3 * k + 1] = s * a + c * b
        out[3 * k + 2] = x_ref[k, 2] + predicted[k, 2]
        for j in range(3):
            if not math.isfinite(out[3 * k + j]):
                finite = False
    return xi, out, finite


@njit(cache=True)
def lqr_sample(x, ref, xi, g, gov, K, integrated, sample_time, out) -> bool:
    """One LQR sample with a constant gain K (4 × 24): ``out`` = [u (4), ξ(k+1) (4), governor state (8)].

    The same steps as the Python path of
    :class:`~tiltrotor_drake.systems.controllers.LqrControllerSystem`: :func:`prepare` (the
    governed error and ξ in the heading frame), u = u_r − K·x̃_a, ξ(k+1) = ξ(k) + t_s·R_z(ψ_r)·x̃
    on ``integrated`` (the world-frame integrands); False when u is not finite (nothing written).
    """
    x_aug, _, _, d, psi_r = prepare(x, ref[0:20], xi, g, gov, np.empty((0, 20)), np.zeros((1, 3)))
    u = np.empty(4)
    for i in range(4):
        s = 0.0
        for j in range(24):
            s += K[i, j] * x_aug[j]
        u[i] = ref[20 + i] + (-s)
        if not math.isfinite(u[i]):
            return False
    step = np.empty(4)
    for i in range(4):
        step[i] = x_aug[integrated[i]]
    world = finish(step, np.empty((0, 20)), np.empty((0, 20)), psi_r)[0]
    for i in range(4):
        out[i] = u[i]
        out[4 + i] = xi[i] + sample_time * world[i]
    for i in range(8):
        out[8 + i] = d[i]
    return True


def governor_vector(governor) -> np.ndarray:
    """The ``gov`` argument of :func:`prepare` for a :class:`~tiltrotor_drake.control.heading.ReferenceGovernor`."""
    phi = governor.transition
    return np.array([1.0 if governor.active else 0.0, governor.position, governor.velocity, governor.heading,
                     phi[0, 0], phi[0, 1], phi[1, 0], phi[1, 1]])
