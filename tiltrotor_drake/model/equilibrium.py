"""Hover equilibrium (2.56, Table 2) and the reference state and input along a trajectory (2.60–2.61)."""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass

import numpy as np
import scipy.optimize
from numpy.typing import NDArray

from tiltrotor_drake.model import dynamics
from tiltrotor_drake.model.params import TiltrotorParams

#: Keys of :meth:`Equilibrium.as_dict` (the rows of Table 2).
EQUILIBRIUM_KEYS: tuple[str, ...] = (
    "phi", "theta", "alpha_r", "alpha_l", "gamma_1", "gamma_2", "f_r", "f_l", "tau_r", "tau_l",
)

#: The references along a trajectory: ``full_state`` (the attitude, rotor tilts and load angles that
#: balance the trajectory's acceleration, :func:`tiltrotor_drake.model.reference_grid.full_state_reference`)
#: and ``dissertation`` ((2.60–2.61): those angles held at hover, :func:`reference_state`).
REFERENCE_KINDS: tuple[str, ...] = ("full_state", "dissertation")


def validate_reference_kind(kind: str) -> str:
    """``kind`` if it is one of :data:`REFERENCE_KINDS`, else ``ValueError``."""
    if kind not in REFERENCE_KINDS:
        raise ValueError(f"reference must be one of {list(REFERENCE_KINDS)}, got {kind!r}")
    return kind


#: Table 2 of the dissertation, thrusts converted from mN to N (the reading of the dissertation in the docs).
TABLE_2: dict[str, float] = {
    "phi": 0.0000847216,
    "theta": 0.0153948,
    "alpha_r": -0.0153214,
    "alpha_l": -0.015351,
    "gamma_1": -0.0000847015,
    "gamma_2": -0.0153948,
    "f_r": 10.2883,
    "f_l": 10.2684,
    "tau_r": 0.0,
    "tau_l": 0.0,
}


@dataclass(frozen=True)
class Equilibrium:
    """A hover equilibrium (q̇ = 0, q̈ = 0) at yaw ``psi``: angles [rad], thrusts [N], torques [N·m]."""

    phi: float
    theta: float
    alpha_r: float
    alpha_l: float
    gamma_1: float
    gamma_2: float
    f_r: float
    f_l: float
    tau_r: float
    tau_l: float
    psi: float = 0.0
    residual: float = 0.0

    def q(self, position=(0.0, 0.0, 0.0)) -> NDArray[np.float64]:
        """Generalized coordinates (10) of the equilibrium at ``position`` [m]."""
        x, y, z = position
        return np.array(
            [x, y, z, self.phi, self.theta, self.psi, self.alpha_r, self.alpha_l, self.gamma_1, self.gamma_2]
        )

    def state(self, position=(0.0, 0.0, 0.0)) -> NDArray[np.float64]:
        """State x_s (20) of the equilibrium at ``position``, at rest."""
        return np.concatenate([self.q(position), np.zeros(dynamics.NQ)])

    @property
    def u(self) -> NDArray[np.float64]:
        """u* = (f_r*, f_l*, τ_r*, τ_l*)."""
        return np.array([self.f_r, self.f_l, self.tau_r, self.tau_l])

    def as_dict(self) -> dict[str, float]:
        """The Table 2 values by name (``EQUILIBRIUM_KEYS``)."""
        d = asdict(self)
        return {k: d[k] for k in EQUILIBRIUM_KEYS}


def _residual(z: NDArray[np.float64], psi: float, params: TiltrotorParams,
              disturbance: NDArray[np.float64]) -> NDArray[np.float64]:
    q = [0.0, 0.0, 0.0, z[0], z[1], psi, z[2], z[3], z[4], z[5]]
    terms = dynamics.model_terms(q, [0.0] * dynamics.NQ, params)
    return terms.B @ z[6:10] + disturbance - terms.G


def hover_equilibrium(params: TiltrotorParams | None = None, yaw: float = 0.0, tol: float = 1e-12,
                      disturbance=None) -> Equilibrium:
    """Solve (2.56) for (φ*, θ*, α_r*, α_l*, γ₁*, γ₂*, f_r*, f_l*, τ_r*, τ_l*) at yaw ``yaw`` [rad].

    With q̇ = 0 the equilibrium is B(q*)·u* + F_ext = G(q*): ten equations in ten unknowns
    (x, y, z are free and do not enter; ψ is held at ``yaw``). ``disturbance`` is a constant
    generalized force F_ext (10) [N on x, y, z; N·m on the angles], default 0 (Table 2).
    With F_ext ≠ 0 it is where every controller that holds x, y, z and ψ must settle: the
    angles and inputs are fixed by the statics, not by the controller (the "static floor"
    of the Chapter 5 angle MSEs, :func:`tiltrotor_drake.experiments.reproduce.static_mse_floor`).
    Raises ``RuntimeError`` if no solution is found.
    The solution is computed once per (parameter set, yaw, tol, disturbance) and memoized:
    the parameters and the returned :class:`Equilibrium` are frozen.
    """
    params = params if params is not None else TiltrotorParams()
    if not math.isfinite(yaw):
        raise ValueError(f"yaw must be finite, got {yaw}")
    if disturbance is None:
        F: tuple[float, ...] = (0.0,) * dynamics.NQ
    else:
        arr = np.asarray(disturbance, dtype=float)
        if arr.shape != (dynamics.NQ,) or not np.all(np.isfinite(arr)):
            raise ValueError(f"disturbance must be {dynamics.NQ} finite generalized forces, got {disturbance!r}")
        F = tuple(float(v) for v in arr)
    return _solve_hover_equilibrium(params, float(yaw), float(tol), F)


@functools.lru_cache(maxsize=64)
def _solve_hover_equilibrium(params: TiltrotorParams, yaw: float, tol: float,
                             disturbance: tuple[float, ...]) -> Equilibrium:
    F = np.array(disturbance)
    hover_thrust = 0.5 * params.total_mass * params.gravity / math.cos(params.beta)
    z0 = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, hover_thrust, hover_thrust, 0.0, 0.0])
    sol = scipy.optimize.root(_residual, z0, args=(yaw, params, F), method="hybr", options={"xtol": 1e-14})
    z = sol.x
    # Newton polish with a finite-difference Jacobian (the problem is tiny and smooth; large
    # disturbances can leave hybr short of the root, hence the extra steps then).
    for _ in range(3 if not np.any(F) else 6):
        r = _residual(z, yaw, params, F)
        J = np.empty((10, 10))
        for k in range(10):
            e = np.zeros(10)
            e[k] = 1e-7
            J[:, k] = (_residual(z + e, yaw, params, F) - _residual(z - e, yaw, params, F)) / 2e-7
        z = z - np.linalg.solve(J, r)
    res = float(np.max(np.abs(_residual(z, yaw, params, F))))
    if not np.all(np.isfinite(z)) or res > max(tol, 1e-9):
        raise RuntimeError(f"hover equilibrium not found (residual {res:.3g} N): {sol.message}")
    return Equilibrium(*[float(v) for v in z], psi=float(yaw), residual=res)


def reference_state(sample, equilibrium: Equilibrium) -> NDArray[np.float64]:
    """x_sr(t) of (2.60): position, yaw and their rates from ``sample``; the other angles at equilibrium."""
    x = equilibrium.state(sample.position)
    x[5] = sample.yaw
    x[10:13] = sample.velocity
    x[15] = sample.yaw_rate
    return x


def reference_acceleration(sample) -> NDArray[np.float64]:
    """q̈_r (10): the trajectory's accelerations on x, y, z and ψ, zero elsewhere."""
    qdd = np.zeros(dynamics.NQ)
    qdd[0:3] = sample.acceleration
    qdd[5] = sample.yaw_acceleration
    return qdd


def reference_input(sample, equilibrium: Equilibrium, params: TiltrotorParams) -> NDArray[np.float64]:
    """u_r(t) of (2.61): B(q_r)⁺·(M(q_r)·q̈_r + (C(q_r, q̇_r) + μ)·q̇_r + G(q_r)), F_ext = 0."""
    x_r = reference_state(sample, equilibrium)
    q_r, qd_r = x_r[: dynamics.NQ], x_r[dynamics.NQ :]
    terms = dynamics.model_terms(q_r, qd_r, params)
    rhs = terms.M @ reference_acceleration(sample) + terms.Cqd + np.asarray(params.friction) * qd_r + terms.G
    return np.linalg.lstsq(terms.B, rhs, rcond=None)[0]
