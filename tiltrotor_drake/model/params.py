"""Physical parameters of the tilt-rotor UAV with suspended load (Table 1, SI units).

The values are those of Table 1 of the dissertation, read as the docs explain: β in
radians (5°), the drag-torque ratio k_τ/b as a single parameter defaulting to 0
(Table 1 repeats m₁ and m₂ for k_τ and b), the friction matrix μ of (2.59) with μ_γ₂
where (2.52) repeats μ_γ₁, g = 9.8 m/s² and l = 0.5 m.

:class:`TiltrotorParams` refuses what no model can use (a non-positive mass or length, a
non-finite number, an inertia that is not symmetric positive definite);
:func:`implausible_inertias` names the inertias that no rigid body can have (principal
moments that fail the triangle inequality: Table 1's body and rotors do), which the
model accepts and a user is warned about (:func:`warn_implausible_inertias`).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

Vector3 = tuple[float, float, float]
Matrix3 = tuple[Vector3, Vector3, Vector3]

#: Names of the ten generalized coordinates, in the order of (2.1)/(2.53).
COORDINATE_NAMES: tuple[str, ...] = (
    "x", "y", "z", "phi", "theta", "psi", "alpha_r", "alpha_l", "gamma_1", "gamma_2",
)
#: Names of the twenty states: q, then q̇ (suffix ``_dot``), order of (2.53).
STATE_NAMES: tuple[str, ...] = COORDINATE_NAMES + tuple(f"{n}_dot" for n in COORDINATE_NAMES)
#: Names of the four inputs u = (f_r, f_l, τ_r, τ_l) [N, N, N·m, N·m].
INPUT_NAMES: tuple[str, ...] = ("f_r", "f_l", "tau_r", "tau_l")


def _diag(a: float, b: float, c: float) -> Matrix3:
    return ((a, 0.0, 0.0), (0.0, b, 0.0), (0.0, 0.0, c))


@dataclass(frozen=True)
class TiltrotorParams:
    """Parameters of the tilt-rotor with suspended load, SI units (Table 1).

    Bodies: 1 = main body, 2 = right rotor (with its servo arm), 3 = left rotor,
    4 = suspended load (a point-like body at the end of a massless rod).

    Attributes
    ----------
    m1, m2, m3, m4 : float
        Masses of the main body, right rotor, left rotor and load [kg].
    d1, d2, d3 : tuple of 3 float
        Positions of the centres of mass of bodies 1–3 in frame B [m]
        (d_C1^B, d_C2^B, d_C3^B of (2.6–2.8)). The rotors tilt about their own
        y axis through these points.
    I1, I2, I3, I4 : 3×3 tuple
        Inertia tensors about each body's centre of mass, in its own frame C_i
        [kg·m²]. Must be symmetric positive definite.
    beta : float
        Fixed lateral inclination of the rotors [rad] (β = 5° in Table 1).
    cable_length : float
        Length l of the massless rod from the origin of B to the load [m].
    gravity : float
        Gravitational acceleration g [m/s²], acting along −z of the inertial frame.
    drag_ratio : float
        k_τ/b [m]: propeller drag torque per unit thrust (2.48). Default 0.
    friction : tuple of 10 float
        Diagonal of the viscous friction matrix μ (2.59), in coordinate order
        (x, y, z, φ, θ, ψ, α_r, α_l, γ₁, γ₂) [N·s/m or N·m·s/rad]. Non-negative.
        μ_γ = 0.005 N·m·s as printed in (2.59); Appendix A.1's load-damping entries
        correspond to 0.005 *milli*-N·m·s (1000× less), see
        :mod:`tiltrotor_drake.control.linearization`.
    thrust_max : float
        Largest thrust of one rotor [N] (17 N, the 17000 mN of (4.43)). The input weights of
        (4.43) are scaled by it (:meth:`~tiltrotor_drake.control.linearization.Weights.dissertation`);
        the saturation of a run is the scenario's ``actuators`` block.
    torque_max : float
        Largest torque of one tilt servo [N·m] (2 N·m, the 2000 mN·m of (4.43)).
    source_sdf : str or None
        The SDF file these parameters were read from, or None. The multibody twin then
        parses that file (:mod:`tiltrotor_drake.systems.vehicle_sdf`). Not part of the
        parameters' equality or hash: two equal sets of numbers give the same designs.
    """

    m1: float = 1.54727
    m2: float = 0.22637
    m3: float = 0.22637
    m4: float = 0.088
    d1: Vector3 = (0.00139, -0.00033, -0.083)
    d2: Vector3 = (0.0, -0.24673, 0.0069)
    d3: Vector3 = (0.0, 0.24673, 0.0069)
    I1: Matrix3 = _diag(0.01739447464, 0.00572626786, 0.02734745713)
    I2: Matrix3 = _diag(0.00011099565, 0.021978, 0.00084170622)
    I3: Matrix3 = _diag(0.00011099565, 0.021978, 0.00084170622)
    I4: Matrix3 = _diag(0.00003666441, 0.00003666441, 0.00003667706)
    beta: float = math.radians(5.0)
    cable_length: float = 0.5
    gravity: float = 9.8
    drag_ratio: float = 0.0
    friction: tuple[float, ...] = field(
        default=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.30485, 0.30485, 0.005, 0.005)
    )
    thrust_max: float = 17.0
    torque_max: float = 2.0
    source_sdf: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        # Normalise sequences (lists from YAML, numpy arrays) into tuples of float.
        for name in ("d1", "d2", "d3"):
            object.__setattr__(self, name, _as_vector(name, getattr(self, name), 3))
        for name in ("I1", "I2", "I3", "I4"):
            object.__setattr__(self, name, _as_inertia(name, getattr(self, name)))
        object.__setattr__(self, "friction", _as_vector("friction", self.friction, 10))
        for name in ("m1", "m2", "m3", "m4", "cable_length", "gravity", "thrust_max", "torque_max"):
            value = _as_scalar(name, getattr(self, name))
            if value <= 0.0:
                raise ValueError(f"TiltrotorParams.{name} must be positive, got {value}")
            object.__setattr__(self, name, value)
        for name in ("beta", "drag_ratio"):
            object.__setattr__(self, name, _as_scalar(name, getattr(self, name)))
        if abs(self.beta) >= math.pi / 2:
            raise ValueError(f"TiltrotorParams.beta must be in (-pi/2, pi/2) rad, got {self.beta}")
        if min(self.friction) < 0.0:
            raise ValueError(f"TiltrotorParams.friction must be non-negative, got {self.friction}")
        if self.source_sdf is not None:
            object.__setattr__(self, "source_sdf", str(self.source_sdf))

    # ------------------------------------------------------------------ derived
    @property
    def total_mass(self) -> float:
        """m = m₁ + m₂ + m₃ + m₄ [kg]."""
        return self.m1 + self.m2 + self.m3 + self.m4

    @property
    def masses(self) -> tuple[float, float, float, float]:
        """(m₁, m₂, m₃, m₄) [kg]."""
        return (self.m1, self.m2, self.m3, self.m4)

    @property
    def inertias(self) -> tuple[Matrix3, Matrix3, Matrix3, Matrix3]:
        """(I₁, I₂, I₃, I₄) [kg·m²], each about its body's centre of mass."""
        return (self.I1, self.I2, self.I3, self.I4)

    def friction_matrix(self) -> NDArray[np.float64]:
        """μ as a 10×10 diagonal matrix."""
        return np.diag(self.friction)

    def as_vector(self) -> NDArray[np.float64]:
        """Flat parameter vector in the order the generated model code expects.

        See :data:`PARAMETER_VECTOR_NAMES`.
        """
        v: list[float] = [self.m1, self.m2, self.m3, self.m4]
        v += list(self.d1) + list(self.d2) + list(self.d3)
        for inertia in self.inertias:
            v += [inertia[0][0], inertia[1][1], inertia[2][2], inertia[0][1], inertia[0][2], inertia[1][2]]
        v += [math.sin(self.beta), math.cos(self.beta), self.cable_length, self.gravity, self.drag_ratio]
        return np.array(v, dtype=float)

    # ------------------------------------------------------------------ variants
    def scaled(self, factor: float) -> "TiltrotorParams":
        """A copy with every mass and inertia tensor (body, rotors, load) times ``factor``.

        This is the parametric uncertainty of Section 5.4 (factor 1.3 or 0.7).
        Geometry, friction and the drag ratio are unchanged.
        """
        factor = _as_scalar("factor", factor)
        if factor <= 0.0:
            raise ValueError(f"scale factor must be positive, got {factor}")

        def s(inertia: Matrix3) -> Matrix3:
            return tuple(tuple(factor * x for x in row) for row in inertia)  # type: ignore[return-value]

        return dataclasses.replace(
            self,
            m1=self.m1 * factor, m2=self.m2 * factor, m3=self.m3 * factor, m4=self.m4 * factor,
            I1=s(self.I1), I2=s(self.I2), I3=s(self.I3), I4=s(self.I4),
        )

    def replace(self, **changes: object) -> "TiltrotorParams":
        """A validated copy with some fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)


#: Names of the four bodies, in the order of m₁…m₄ and I₁…I₄.
BODY_LABELS: tuple[str, ...] = ("body", "rotor_r", "rotor_l", "load")


def implausible_inertias(params: TiltrotorParams, tolerance: float = 1e-12) -> list[str]:
    """The bodies of ``params`` whose inertia no rigid body can have, each as ``"I1 (body)"``.

    A rigid body's principal moments satisfy the triangle inequality λ_i ≤ λ_j + λ_k
    (up to ``tolerance`` relative to the largest moment). Table 1's main body and rotors fail it.
    """
    bad = []
    for i, (label, inertia) in enumerate(zip(BODY_LABELS, params.inertias), start=1):
        moments = np.linalg.eigvalsh(np.asarray(inertia, dtype=float))
        if moments[2] > moments[0] + moments[1] + tolerance * moments[2]:
            bad.append(f"I{i} ({label})")
    return bad


class ImplausibleInertiaWarning(UserWarning):
    """An inertia tensor that no rigid body can have (principal moments fail the triangle inequality)."""


def warn_implausible_inertias(params: TiltrotorParams, where: str = "vehicle",
                              only: tuple[str, ...] | None = None) -> list[str]:
    """Warn (one line, :class:`ImplausibleInertiaWarning`) when :func:`implausible_inertias` names a body.

    ``only``: the inertias to look at (``("I1", "I3")``; None: all four). Returns the names
    warned about. The models accept such inertias (the equations of motion only need them
    positive definite), but a physical vehicle cannot have them.
    """
    bad = [name for name in implausible_inertias(params) if only is None or name.split()[0] in only]
    if bad:
        warnings.warn(ImplausibleInertiaWarning(
            f"{where}: {', '.join(bad)}: principal moments fail the triangle inequality "
            "(no rigid body has this inertia; the models use it as given)"), stacklevel=2)
    return bad


#: Names of the entries of :meth:`TiltrotorParams.as_vector`.
PARAMETER_VECTOR_NAMES: tuple[str, ...] = (
    ("m1", "m2", "m3", "m4")
    + tuple(f"d{i}{a}" for i in (1, 2, 3) for a in "xyz")
    + tuple(f"I{i}{c}" for i in (1, 2, 3, 4) for c in ("xx", "yy", "zz", "xy", "xz", "yz"))
    + ("sin_beta", "cos_beta", "l", "g", "drag_ratio")
)


def _as_scalar(name: str, value: object) -> float:
    try:
        out = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"TiltrotorParams.{name} must be a number, got {value!r}") from None
    if not math.isfinite(out):
        raise ValueError(f"TiltrotorParams.{name} must be finite, got {out}")
    return out


def _as_vector(name: str, value: object, n: int) -> tuple[float, ...]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"TiltrotorParams.{name} must be {n} numbers, got {value!r}") from None
    if arr.shape != (n,):
        raise ValueError(f"TiltrotorParams.{name} must have {n} entries, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"TiltrotorParams.{name} must be finite, got {arr.tolist()}")
    return tuple(float(x) for x in arr)


def _as_inertia(name: str, value: object) -> Matrix3:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"TiltrotorParams.{name} must be a 3×3 matrix, got {value!r}") from None
    if arr.shape == (3,):
        arr = np.diag(arr)
    if arr.shape != (3, 3):
        raise ValueError(f"TiltrotorParams.{name} must be 3×3 (or 3 principal moments), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"TiltrotorParams.{name} must be finite")
    if not np.allclose(arr, arr.T, rtol=1e-12, atol=1e-15):
        raise ValueError(f"TiltrotorParams.{name} must be symmetric, got {arr.tolist()}")
    if np.linalg.eigvalsh(arr).min() <= 0.0:
        raise ValueError(f"TiltrotorParams.{name} must be positive definite, got {arr.tolist()}")
    return tuple(tuple(float(x) for x in row) for row in arr)  # type: ignore[return-value]
