"""Kinematics and Euler–Lagrange dynamics of the tilt-rotor with suspended load (Ch. 2).

The physics is written once here, as scalar-generic functions: every function takes
the trigonometric functions it needs through a :class:`Trig` (``sin``/``cos``), so the
same code runs on floats, on Drake's ``AutoDiffXd`` and ``symbolic.Expression``, and on
SymPy symbols. :mod:`tiltrotor_drake.model.codegen` feeds SymPy symbols through these
functions, forms the Lagrangian terms and writes the flat, fast
``_generated_model.py``; :func:`model_terms` evaluates that code for any scalar type.

Conventions (the reading of the dissertation in the docs, ``docs/dissertation.md``):

* q = (x, y, z, φ, θ, ψ, α_r, α_l, γ₁, γ₂), x_s = (q, q̇) as in (2.53).
* R_B^I = Rz(ψ)·Ry(θ)·Rx(φ) (2.11); ω_B^B = W_η·η̇ (2.30).
* R_C2^B = Rx(−β)·Ry(α_r), R_C3^B = Rx(β)·Ry(α_l) (2.3–2.4); R_C4^B = Ry(γ₂)·Rx(γ₁) (2.5).
* The load's centre of mass is at d_C4^B = R_C4^B·[0, 0, −l] (2.9, corrected).
* Canonical form (2.16): M(q)·q̈ + C(q, q̇)·q̇ + μ·q̇ + G(q) = B(q)·u + F_ext.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tiltrotor_drake.model.params import TiltrotorParams

NQ = 10  #: number of generalized coordinates
NX = 20  #: number of states
NU = 4  #: number of inputs


@dataclass(frozen=True)
class Trig:
    """The sin and cos used by the scalar-generic functions of this module."""

    sin: Callable[[Any], Any]
    cos: Callable[[Any], Any]


#: float trigonometry
FLOAT_TRIG = Trig(math.sin, math.cos)


def trig_for(value: Any) -> Trig:
    """The :class:`Trig` that suits the scalar type of ``value``."""
    if isinstance(value, (float, int, np.floating, np.integer)):
        return FLOAT_TRIG
    module = type(value).__module__
    if module.startswith("pydrake"):
        import pydrake.math as drake_math  # only for AutoDiffXd/Expression scalars

        return Trig(drake_math.sin, drake_math.cos)
    if module.startswith("sympy"):
        import sympy  # only for SymPy scalars (codegen)

        return Trig(sympy.sin, sympy.cos)
    return Trig(np.sin, np.cos)


# ----------------------------------------------------------------------------- helpers
def _mat(rows: Sequence[Sequence[Any]]) -> NDArray[Any]:
    return np.array(rows, dtype=object)


def skew(v: Sequence[Any]) -> NDArray[Any]:
    """S(v) with S(v)·w = v × w."""
    return _mat([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def rot_x(s: Any, c: Any) -> NDArray[Any]:
    """Rotation about x by the angle with sine ``s`` and cosine ``c``."""
    return _mat([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(s: Any, c: Any) -> NDArray[Any]:
    """Rotation about y by the angle with sine ``s`` and cosine ``c``."""
    return _mat([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(s: Any, c: Any) -> NDArray[Any]:
    """Rotation about z by the angle with sine ``s`` and cosine ``c``."""
    return _mat([[c, -s, 0], [s, c, 0], [0, 0, 1]])


# ----------------------------------------------------------------------------- kinematics
def rotation_body_to_world(phi: Any, theta: Any, psi: Any, trig: Trig) -> NDArray[Any]:
    """R_B^I of (2.11): Z-Y-X roll-pitch-yaw, Rz(ψ)·Ry(θ)·Rx(φ)."""
    return rot_z(trig.sin(psi), trig.cos(psi)) @ rot_y(trig.sin(theta), trig.cos(theta)) @ rot_x(
        trig.sin(phi), trig.cos(phi)
    )


def euler_rate_matrix(phi: Any, theta: Any, trig: Trig) -> NDArray[Any]:
    """W_η of (2.30): ω_B^B = W_η·[φ̇, θ̇, ψ̇]."""
    sp, cp, st, ct = trig.sin(phi), trig.cos(phi), trig.sin(theta), trig.cos(theta)
    return _mat([[1, 0, -st], [0, cp, sp * ct], [0, -sp, cp * ct]])


def rotor_rotation(alpha: Any, sin_beta: Any, cos_beta: Any, side: int, trig: Trig) -> NDArray[Any]:
    """R_C2^B (side = +1, right: Rx(−β)·Ry(α_r)) or R_C3^B (side = −1, left: Rx(β)·Ry(α_l))."""
    return rot_x(-side * sin_beta, cos_beta) @ rot_y(trig.sin(alpha), trig.cos(alpha))


def load_rotation(gamma_1: Any, gamma_2: Any, trig: Trig) -> NDArray[Any]:
    """R_C4^B of (2.5): Ry(γ₂)·Rx(γ₁)."""
    return rot_y(trig.sin(gamma_2), trig.cos(gamma_2)) @ rot_x(trig.sin(gamma_1), trig.cos(gamma_1))


def load_offset(gamma_1: Any, gamma_2: Any, length: Any, trig: Trig) -> NDArray[Any]:
    """d_C4^B = R_C4^B·[0, 0, −l] = [−l cγ₁ sγ₂, l sγ₁, −l cγ₁ cγ₂] (2.9, corrected)."""
    s1, c1, s2, c2 = trig.sin(gamma_1), trig.cos(gamma_1), trig.sin(gamma_2), trig.cos(gamma_2)
    return np.array([-length * c1 * s2, length * s1, -length * c1 * c2], dtype=object)


def load_offset_jacobian(gamma_1: Any, gamma_2: Any, length: Any, trig: Trig) -> NDArray[Any]:
    """L of (2.34): ḋ_C4^B = L·[γ̇₁, γ̇₂]."""
    s1, c1, s2, c2 = trig.sin(gamma_1), trig.cos(gamma_1), trig.sin(gamma_2), trig.cos(gamma_2)
    return _mat(
        [
            [length * s1 * s2, -length * c1 * c2],
            [length * c1, 0],
            [length * s1 * c2, length * c1 * s2],
        ]
    )


def load_rate_matrix(gamma_1: Any, trig: Trig) -> NDArray[Any]:
    """P of (2.33): ω_C4B^C4 = P·[γ̇₁, γ̇₂]."""
    s1, c1 = trig.sin(gamma_1), trig.cos(gamma_1)
    return _mat([[1, 0], [0, c1], [0, -s1]])


@dataclass
class BodyJacobians:
    """Velocity Jacobians of the four bodies (q̇ → velocities).

    ``linear[i]`` (3×10) maps q̇ to the velocity of body i's centre of mass in the
    inertial frame; ``angular[i]`` (3×10) maps q̇ to body i's angular velocity in its
    own frame C_i; ``rotation[i]`` is R_Ci^I and ``position[i]`` the centre of mass in I.
    """

    linear: list[NDArray[Any]]
    angular: list[NDArray[Any]]
    rotation: list[NDArray[Any]]
    position: list[NDArray[Any]]


def body_jacobians(q: Sequence[Any], p: Sequence[Any], trig: Trig) -> BodyJacobians:
    """Jacobians of (2.19–2.34) for the parameter vector ``p`` (:meth:`TiltrotorParams.as_vector`)."""
    x, y, z, phi, theta, psi, alpha_r, alpha_l, gamma_1, gamma_2 = q
    d1, d2, d3 = np.array(p[4:7], dtype=object), np.array(p[7:10], dtype=object), np.array(p[10:13], dtype=object)
    sin_beta, cos_beta, length = p[37], p[38], p[39]
    xi = np.array([x, y, z], dtype=object)
    R = rotation_body_to_world(phi, theta, psi, trig)
    W = euler_rate_matrix(phi, theta, trig)
    R_C = [
        np.eye(3, dtype=object),
        rotor_rotation(alpha_r, sin_beta, cos_beta, +1, trig),
        rotor_rotation(alpha_l, sin_beta, cos_beta, -1, trig),
        load_rotation(gamma_1, gamma_2, trig),
    ]
    d4 = load_offset(gamma_1, gamma_2, length, trig)
    offsets = [d1, d2, d3, d4]
    eye = np.eye(3, dtype=object)
    linear, angular, rotation, position = [], [], [], []
    for i in range(4):
        Jv = np.zeros((3, NQ), dtype=object)
        Jw = np.zeros((3, NQ), dtype=object)
        Jv[:, 0:3] = eye
        # v = ξ̇ + R·S(ω_B)·d (+ R·ḋ for the load) = ξ̇ − R·S(d)·W·η̇ (+ R·L·γ̇)
        Jv[:, 3:6] = -(R @ skew(offsets[i]) @ W)
        Jw[:, 3:6] = R_C[i].T @ W
        if i == 1:
            Jw[1, 6] = 1
        elif i == 2:
            Jw[1, 7] = 1
        elif i == 3:
            Jv[:, 8:10] = R @ load_offset_jacobian(gamma_1, gamma_2, length, trig)
            Jw[:, 8:10] = load_rate_matrix(gamma_1, trig)
        linear.append(Jv)
        angular.append(Jw)
        rotation.append(R @ R_C[i])
        position.append(xi + R @ offsets[i])
    return BodyJacobians(linear, angular, rotation, position)


def _masses_inertias(p: Sequence[Any]) -> tuple[list[Any], list[NDArray[Any]]]:
    masses = list(p[0:4])
    inertias = []
    for i in range(4):
        xx, yy, zz, xy, xz, yz = p[13 + 6 * i : 19 + 6 * i]
        inertias.append(_mat([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]))
    return masses, inertias


def mass_matrix_from_jacobians(jac: BodyJacobians, p: Sequence[Any]) -> NDArray[Any]:
    """M(q) = Σᵢ mᵢ·J_vᵢᵀ·J_vᵢ + J_ωᵢᵀ·Iᵢ·J_ωᵢ (the kinetic energy ½ q̇ᵀ M q̇ of (2.17))."""
    masses, inertias = _masses_inertias(p)
    M = np.zeros((NQ, NQ), dtype=object)
    for i in range(4):
        M = M + masses[i] * (jac.linear[i].T @ jac.linear[i]) + jac.angular[i].T @ inertias[i] @ jac.angular[i]
    return M


def potential_energy(q: Sequence[Any], p: Sequence[Any], trig: Trig) -> Any:
    """P of (2.41): g·Σᵢ mᵢ·(height of body i's centre of mass)."""
    jac = body_jacobians(q, p, trig)
    masses, _ = _masses_inertias(p)
    gravity = p[40]
    return gravity * sum(masses[i] * jac.position[i][2] for i in range(4))


def input_matrix(q: Sequence[Any], p: Sequence[Any], trig: Trig) -> NDArray[Any]:
    """B(q) of (2.51): generalized forces of u = (f_r, f_l, τ_r, τ_l).

    Thrusts act along z of C₂/C₃ at the rotor centres of mass; their moments about
    the origin of B (2.47) and the drag torques (k_τ/b)(r_R f_r − r_L f_l) (2.49)
    enter the η equations through W_ηᵀ; servo torques act on α_r, α_l only.
    """
    x, y, z, phi, theta, psi, alpha_r, alpha_l, gamma_1, gamma_2 = q
    d2, d3 = np.array(p[7:10], dtype=object), np.array(p[10:13], dtype=object)
    sin_beta, cos_beta, drag_ratio = p[37], p[38], p[41]
    R = rotation_body_to_world(phi, theta, psi, trig)
    W = euler_rate_matrix(phi, theta, trig)
    r_R = rotor_rotation(alpha_r, sin_beta, cos_beta, +1, trig)[:, 2]
    r_L = rotor_rotation(alpha_l, sin_beta, cos_beta, -1, trig)[:, 2]
    tau_R = skew(d2) @ r_R + drag_ratio * r_R
    tau_L = skew(d3) @ r_L - drag_ratio * r_L
    B = np.zeros((NQ, NU), dtype=object)
    B[0:3, 0] = R @ r_R
    B[0:3, 1] = R @ r_L
    B[3:6, 0] = W.T @ tau_R
    B[3:6, 1] = W.T @ tau_L
    B[6, 2] = 1
    B[7, 3] = 1
    return B


# ----------------------------------------------------------------------------- evaluation
@dataclass
class ModelTerms:
    """The terms of (2.16) at one (q, q̇): M (10×10), C(q,q̇)·q̇ (10), G (10), B (10×4)."""

    M: NDArray[Any]
    Cqd: NDArray[Any]
    G: NDArray[Any]
    B: NDArray[Any]


def _generated():
    from tiltrotor_drake.model import _generated_model  # generated from this module: loaded on first use

    return _generated_model


def model_terms(q: Sequence[Any], qd: Sequence[Any], params: TiltrotorParams | Sequence[Any]) -> ModelTerms:
    """M(q), C(q, q̇)·q̇, G(q) and B(q), for float, AutoDiffXd, Expression or SymPy scalars.

    Evaluates the code generated by :mod:`tiltrotor_drake.model.codegen` from the functions
    above (C by the Christoffel/Lagrange formula, G = ∂P/∂q): the numba-compiled copy
    for floats, the generic copy for every other scalar type.
    """
    p = params.as_vector() if isinstance(params, TiltrotorParams) else params
    trig = trig_for(q[3])
    if trig is FLOAT_TRIG and trig_for(qd[0]) is FLOAT_TRIG:
        from tiltrotor_drake.model.kernel import float_kernel  # numba kernel: compiled on first use, with a message

        M, Cqd, G, B = float_kernel().model_terms(
            np.asarray(q, dtype=float), np.asarray(qd, dtype=float), np.asarray(p, dtype=float)
        )
        return ModelTerms(M, Cqd, G, B)
    M, Cqd, G, B = _generated().model_terms(list(q), list(qd), list(p), trig.sin, trig.cos)
    dtype = float if trig is FLOAT_TRIG else object
    return ModelTerms(
        np.array(M, dtype=dtype).reshape(NQ, NQ),
        np.array(Cqd, dtype=dtype),
        np.array(G, dtype=dtype),
        np.array(B, dtype=dtype).reshape(NQ, NU),
    )


def mass_matrix(q: Sequence[Any], params: TiltrotorParams) -> NDArray[Any]:
    """M(q) (10×10, symmetric positive definite)."""
    return model_terms(q, [0.0 * q[0]] * NQ, params).M


def generalized_accelerations(
    q: Sequence[Any],
    qd: Sequence[Any],
    u: Sequence[Any],
    params: TiltrotorParams,
    disturbance: Sequence[Any] | None = None,
) -> NDArray[Any]:
    """q̈ of (2.54): M⁻¹·(B·u + F_ext − (C + μ)·q̇ − G), any scalar type."""
    terms = model_terms(q, qd, params)
    mu = np.asarray(params.friction)
    rhs = terms.B @ np.asarray(u) - terms.Cqd - mu * np.asarray(qd) - terms.G
    if disturbance is not None:
        rhs = rhs + np.asarray(disturbance)
    if terms.M.dtype == object:
        import pydrake.math as drake_math  # only for AutoDiffXd/Expression scalars

        return drake_math.inv(terms.M) @ rhs
    return np.linalg.solve(terms.M, rhs)


def state_derivative(
    x: Sequence[Any], u: Sequence[Any], params: TiltrotorParams, disturbance: Sequence[Any] | None = None
) -> NDArray[Any]:
    """ẋ_s = f(x_s, u) of (2.55)."""
    x = np.asarray(x)
    qdd = generalized_accelerations(x[:NQ], x[NQ:], u, params, disturbance)
    return np.concatenate([x[NQ:], qdd])


def kinetic_energy(q: Sequence[Any], qd: Sequence[Any], params: TiltrotorParams) -> Any:
    """K = ½·q̇ᵀ·M(q)·q̇ (2.17), from the body Jacobians directly (not the generated code)."""
    p = params.as_vector()
    trig = trig_for(q[3])
    M = mass_matrix_from_jacobians(body_jacobians(q, p, trig), p)
    qd = np.asarray(qd)
    return 0.5 * qd @ M @ qd


def total_energy(x: Sequence[Any], params: TiltrotorParams) -> Any:
    """K + P for the state x_s = (q, q̇)."""
    x = np.asarray(x)
    trig = trig_for(x[3])
    return kinetic_energy(x[:NQ], x[NQ:], params) + potential_energy(x[:NQ], params.as_vector(), trig)


def body_poses(q: Sequence[Any], params: TiltrotorParams) -> list[tuple[NDArray[Any], NDArray[Any]]]:
    """(R_Ci^I, p_Ci^I) for the main body, right rotor, left rotor and load."""
    trig = trig_for(q[3])
    jac = body_jacobians(q, params.as_vector(), trig)
    return list(zip(jac.rotation, jac.position))
