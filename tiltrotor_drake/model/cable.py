"""The force that the load's rod carries along the cable (Ch. 2's rigid massless rod).

The load (mass m₄) hangs at p = ξ + R_B^I·R_C4^B·[0, 0, −l] from the origin of B. Newton on the
load's centre of mass, m₄·p̈ = m₄·g⃗ + F_rod, gives the force F_rod that the rod exerts on it; its
component along the unit vector e = R_B^I·R_C4^B·[0, 0, 1] from the load to the hanging point is

    T = m₄·(p̈ − g⃗)·e     [N], positive when the rod pulls the load up towards B (tension).

A real cable carries only tension: T ≤ 0 is a manoeuvre in which it would go slack, which the rigid rod
of the model flies through. The load's other forces (the joint damping μ_γ and the torques that turn
its inertia I₄) are normal to the rod and do not enter T; the disturbance F_ext acts on the vehicle's
coordinates, not on the load.

p̈ follows from (q, q̇, q̈) by the kinematics of the rotation chain R_B^I·R_C4^B =
Rz(ψ)·Ry(θ)·Rx(φ)·Ry(γ₂)·Rx(γ₁) (2.11, 2.5): with ω and ω̇ the chain's angular velocity and
acceleration in the world and r = −l·e, p̈ = ξ̈ + ω̇ × r + ω × (ω × r).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tiltrotor_drake.model.dynamics import NQ, NX
from tiltrotor_drake.model.params import TiltrotorParams

#: The rotation chain from the world to the load frame C₄: (coordinate index, axis index), outermost first.
_CHAIN: tuple[tuple[int, int], ...] = ((5, 2), (4, 1), (3, 0), (9, 1), (8, 0))  # ψ z, θ y, φ x, γ₂ y, γ₁ x


def _rotation(axis: int, angle: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotations about ``axis`` (0 x, 1 y, 2 z) by each ``angle`` (n,): (n, 3, 3)."""
    s, c = np.sin(angle), np.cos(angle)
    i, j = [k for k in range(3) if k != axis]
    out = np.zeros(angle.shape + (3, 3))
    out[:, axis, axis] = 1.0
    sign = 1.0 if axis != 1 else -1.0  # R_y has the sine's signs swapped (right-handed cyclic order z → x)
    out[:, i, i], out[:, j, j] = c, c
    out[:, i, j], out[:, j, i] = -sign * s, sign * s
    return out


def _as_rows(name: str, value: ArrayLike) -> NDArray[np.float64]:
    rows = np.asarray(value, dtype=float)
    if rows.ndim not in (1, 2) or rows.shape[-1] != NX:
        raise ValueError(f"{name} must have {NX} entries per row, got shape {rows.shape}")
    return np.atleast_2d(rows)


def _load_kinematics(x: NDArray[np.float64], x_dot: NDArray[np.float64]):
    """e (n, 3), ω (n, 3) and ω̇ (n, 3) of the rotation chain R_B^I·R_C4^B, in the world frame."""
    q, qd, qdd = x[:, :NQ], x[:, NQ:], x_dot[:, NQ:]
    n = len(x)
    rotation = np.broadcast_to(np.eye(3), (n, 3, 3))
    omega, omega_dot = np.zeros((n, 3)), np.zeros((n, 3))
    for index, axis in _CHAIN:
        a = rotation[:, :, axis]  # the joint's axis in the world: R_{<i}·k_i
        # ω_i = ω_{<i} + a·θ̇;  ω̇_i = ω̇_{<i} + a·θ̈ + (ω_{<i} × a)·θ̇
        omega_dot = omega_dot + a * qdd[:, index, None] + np.cross(omega, a) * qd[:, index, None]
        omega = omega + a * qd[:, index, None]
        rotation = rotation @ _rotation(axis, q[:, index])
    return rotation[:, :, 2], omega, omega_dot


def _checked_rows(x: ArrayLike, x_dot: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    x, x_dot = _as_rows("x", x), _as_rows("x_dot", x_dot)
    if x.shape != x_dot.shape:
        raise ValueError(f"x and x_dot must have the same shape, got {x.shape} and {x_dot.shape}")
    return x, x_dot


def _acceleration_and_direction(params: TiltrotorParams, x: NDArray[np.float64], x_dot: NDArray[np.float64]):
    """p̈ (n, 3) of the load and e (n, 3), the unit vector from the load to the hanging point."""
    e, omega, omega_dot = _load_kinematics(x, x_dot)
    r = -params.cable_length * e  # from the origin of B to the load
    p_ddot = x_dot[:, NQ:NQ + 3] + np.cross(omega_dot, r) + np.cross(omega, np.cross(omega, r))
    return p_ddot, e


def load_acceleration(params: TiltrotorParams, x: ArrayLike, x_dot: ArrayLike) -> NDArray[np.float64]:
    """p̈ of the load's centre of mass in the world [m/s²], (n, 3) for states x (n, 20) and their
    derivatives ẋ = (q̇, q̈) (n, 20); a single state (20,) gives (3,)."""
    p_ddot, _ = _acceleration_and_direction(params, *_checked_rows(x, x_dot))
    return p_ddot[0] if np.ndim(x) == 1 else p_ddot


def cable_tension(params: TiltrotorParams, x: ArrayLike, x_dot: ArrayLike) -> NDArray[np.float64] | float:
    """T = m₄·(p̈ − g⃗)·e [N], the rod's force on the load along the cable (positive: tension), for states
    x (n, 20) and their derivatives ẋ (n, 20) of the Euler–Lagrange model; a float for a single state.

    In hover at the equilibrium T = m₄·g; T ≤ 0 means that a cable would go slack.
    """
    p_ddot, e = _acceleration_and_direction(params, *_checked_rows(x, x_dot))
    specific = p_ddot + np.array([0.0, 0.0, params.gravity])  # p̈ − g⃗
    tension = params.m4 * np.einsum("ij,ij->i", specific, e)
    return float(tension[0]) if np.ndim(x) == 1 else tension


def run_cable_tension(params: TiltrotorParams, x: ArrayLike, u: ArrayLike,
                      f_ext: ArrayLike | None = None) -> NDArray[np.float64]:
    """T [N] along a run: states x (n, 20), applied inputs u (n, 4) and disturbances F_ext (n, 10, or None:
    zero), with ẋ from the plant's compiled derivative. Rows that are not finite (or whose mass matrix is
    not positive definite) give NaN."""
    from tiltrotor_drake.model.kernel import float_kernel  # numba: loaded (or compiled) on first use

    # C order: each row is a contiguous 1-d array, the layout the cached kernel was compiled for
    x = np.ascontiguousarray(np.atleast_2d(np.asarray(x, dtype=float)))
    u = np.ascontiguousarray(np.atleast_2d(np.asarray(u, dtype=float)))
    f = np.zeros((len(x), NQ)) if f_ext is None else np.ascontiguousarray(np.atleast_2d(np.asarray(f_ext, dtype=float)))
    if x.shape[1] != NX or u.shape != (len(x), 4) or f.shape != (len(x), NQ):
        raise ValueError(f"x (n, {NX}), u (n, 4) and f_ext (n, {NQ}) must have as many rows, got "
                         f"{x.shape}, {u.shape} and {f.shape}")
    kernel = float_kernel()
    p, mu = np.asarray(params.as_vector(), dtype=float), np.asarray(params.friction, dtype=float)
    x_dot = np.empty((len(x), NX))
    for k in range(len(x)):  # ~12 µs a row
        if kernel.checked_state_derivative(x[k], u[k], f[k], p, mu, x_dot[k]) != 0:
            x_dot[k] = np.nan
    tension = np.full(len(x), np.nan)
    good = np.isfinite(x_dot).all(axis=1)
    if good.any():
        tension[good] = cable_tension(params, x[good], x_dot[good])
    return tension
