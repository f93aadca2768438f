"""Errors in the reference's heading frame, and a bound on the error handed to a controller.

Plain numpy, no Drake system. Both are used by every controller wrapper (LQR, I-SSMPC,
NI-SSMPC) before the error reaches the control law.

**Heading frame.** The equations of motion (2.55) are invariant to a translation and to a
rotation about the world z axis: with R = R_z(ψ₀), the state (R·p, ψ + ψ₀, the body angles,
R·ṗ, the rates) moves exactly like (p, ψ, …, ṗ, …) under the same input, when the
generalized forces on x, y are rotated too (the load angles γ and rotor tilts α are
relative to the body). So the error model and terminal cost linearized at ψ = 0 hold at
any heading once the world-frame translational errors — positions, velocities, their
integrals and the reference accelerations — are expressed in the frame of the reference
heading ψ_r, i.e. rotated by R_z(−ψ_r), and the angle errors are wrapped to (−π, π].
For ψ_r = 0 the transformation is the identity (up to the wrap), so a ψ_r = 0 run is the
one the dissertation flies.

**Error bound (a reference governor).** From a large initial error the linear control
laws ask for attitudes far outside the ±30° box (the LQR reaches θ = 0.55 rad and
4.7 rad/s from a 1 m/s start) and the MPCs, whose 60 ms horizon cannot keep θ inside its
box, then fail (see :mod:`tiltrotor_drake.control.mpc`). :class:`ErrorBound` hands the
controller a governed reference at most ``position`` [m] (and ``velocity`` [m/s],
``heading`` [rad]) away from the vehicle, on the segment towards the true reference, so the
governed reference re-joins the trajectory as the error shrinks; inside the bound it is the
reference itself (the Chapter 5 errors stay far below the defaults).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Indices in the 20-state vector (2.53).
POSITION = slice(0, 3)
VELOCITY = slice(10, 13)
ANGLES = slice(3, 10)
PSI = 5
#: Indices of the x, y integrals and of the ψ integral in the 4 integral states (C of (2.62)).
INTEGRAL_XY = slice(0, 2)


def wrap_angle(angle: ArrayLike) -> NDArray[np.float64] | float:
    """The angle(s) wrapped to (−π, π] [rad]."""
    a = np.asarray(angle, dtype=float)
    # Exact (untouched) inside (−π, π]: a run at ψ_r = 0 sees the very errors it did before.
    out = np.where((a > -math.pi) & (a <= math.pi), a, math.pi - np.mod(math.pi - a, 2.0 * math.pi))
    # Just above π (or at an odd multiple of it) the mod rounds to 2π and gives −π: the same angle as π.
    out = np.where(out <= -math.pi, out + 2.0 * math.pi, out)
    return float(out) if out.ndim == 0 else out


def rotate_xy(vectors: ArrayLike, angle: float) -> NDArray[np.float64]:
    """R_z(angle) applied to the first two components of each row of ``vectors`` (…, ≥2); a copy."""
    v = np.array(vectors, dtype=float)
    c, s = math.cos(angle), math.sin(angle)
    x, y = v[..., 0].copy(), v[..., 1].copy()
    v[..., 0] = c * x - s * y
    v[..., 1] = s * x + c * y
    return v


def _rotate_state(x: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    """R_z(angle) on the position and velocity of 20-state rows (…, 20), in place."""
    x[..., POSITION] = rotate_xy(x[..., POSITION], angle)
    x[..., VELOCITY] = rotate_xy(x[..., VELOCITY], angle)
    return x


def world_error(x: ArrayLike, x_ref: ArrayLike) -> NDArray[np.float64]:
    """x_s − x_sr (20) in the world frame, angle errors wrapped to (−π, π]."""
    x, x_ref = np.asarray(x, dtype=float), np.asarray(x_ref, dtype=float)
    if x.shape != (20,) or x_ref.shape != (20,):
        raise ValueError(f"state and reference state must have 20 entries, got {x.shape} and {x_ref.shape}")
    e = x - x_ref
    e[ANGLES] = wrap_angle(e[ANGLES])
    return e


def to_heading_frame(error: ArrayLike, heading: float) -> NDArray[np.float64]:
    """A world-frame state error (…, 20) with its position and velocity rotated by R_z(−heading)."""
    return _rotate_state(np.array(error, dtype=float), -heading)


def state_error(x: ArrayLike, x_ref: ArrayLike) -> NDArray[np.float64]:
    """x_s − x_sr (20) in the heading frame of x_sr: translational errors rotated by
    R_z(−ψ_r), angle errors wrapped to (−π, π]."""
    return to_heading_frame(world_error(x, x_ref), float(np.asarray(x_ref)[PSI]))


def reference_horizon(x_ref: ArrayLike, heading: float) -> NDArray[np.float64]:
    """Reference states (…, 20) in the heading frame of ``heading`` [rad]: positions and
    velocities rotated by R_z(−heading), ψ − heading wrapped."""
    r = np.array(x_ref, dtype=float)
    r[..., PSI] = wrap_angle(r[..., PSI] - heading)
    return _rotate_state(r, -heading)


def integral_to_heading(xi_world: ArrayLike, heading: float) -> NDArray[np.float64]:
    """The integral states (∫x̃, ∫ỹ, ∫z̃, ∫ψ̃), kept in the world frame, in the heading frame."""
    xi = np.array(xi_world, dtype=float)
    xi[INTEGRAL_XY] = rotate_xy(xi[INTEGRAL_XY], -heading)
    return xi


def integral_to_world(xi_heading: ArrayLike, heading: float) -> NDArray[np.float64]:
    """Inverse of :func:`integral_to_heading`."""
    xi = np.array(xi_heading, dtype=float)
    xi[INTEGRAL_XY] = rotate_xy(xi[INTEGRAL_XY], heading)
    return xi


#: Entries of a :class:`ReferenceGovernor` state: the offset d of the governed reference
#: from the true one (position 3 [m], velocity 3 [m/s], ψ [rad], ψ̇ [rad/s]), world frame.
GOVERNOR_SIZE: int = 8


@dataclass(frozen=True)
class ReferenceGovernor:
    """Bounds the error handed to a controller by moving the reference it is given.

    The governed reference is the true reference plus an offset d (world frame: position,
    velocity, heading). At every sample the offset first relaxes towards zero as a
    critically damped second-order system of natural frequency ``rejoin_rate`` (so the
    governed reference re-joins the trajectory smoothly, with bounded acceleration); then,
    where the error to the governed reference exceeds a bound, the offset absorbs the
    excess (the position and velocity errors keep their direction, ψ̃ is clipped). While
    every error stays inside its bound the offset stays exactly zero and the controller
    sees the true error: runs that never reach a bound are not changed at all.

    Attributes
    ----------
    position : largest norm of the position error handed on [m] (inf: no bound).
    velocity : largest norm of the velocity error [m/s] (inf: no bound).
    heading : largest |ψ̃| [rad] (inf: no bound).
    rejoin_rate : ω [rad/s] of the relaxation of the offset.
    sample_time : t_s [s] between two calls of :meth:`step`.
    """

    position: float = math.inf
    velocity: float = math.inf
    heading: float = math.inf
    rejoin_rate: float = 1.0
    sample_time: float = 0.012

    def __post_init__(self) -> None:
        for name in ("position", "velocity", "heading", "rejoin_rate", "sample_time"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or math.isnan(v) or v <= 0:
                raise ValueError(f"ReferenceGovernor.{name} must be a positive number, got {v!r}")
            object.__setattr__(self, name, float(v))
        if not math.isfinite(self.rejoin_rate) or not math.isfinite(self.sample_time):
            raise ValueError("ReferenceGovernor.rejoin_rate and sample_time must be finite")
        w, t = self.rejoin_rate, self.sample_time
        e = math.exp(-w * t)  # expm([[0, 1], [−ω², −2ω]]·t_s), closed form
        phi = np.array([[(1 + w * t) * e, t * e], [-w * w * t * e, (1 - w * t) * e]])
        object.__setattr__(self, "_phi", phi)

    @property
    def transition(self) -> NDArray[np.float64]:
        """Φ (2 × 2): the rejoin dynamics of the offset over one sample, expm([[0, 1], [−ω², −2ω]]·t_s)."""
        return self._phi

    @property
    def active(self) -> bool:
        """Whether any bound is finite."""
        return bool(np.isfinite([self.position, self.velocity, self.heading]).any())

    def step(self, error: ArrayLike, state: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """One sample: (error to the governed reference (20), new governor state (8)).

        ``error`` is x_s − x_sr (20, world frame, angles wrapped); ``state`` the governor
        state of the previous sample (zeros at the start).
        """
        e = np.array(error, dtype=float)
        g = np.asarray(state, dtype=float)
        if e.shape != (20,) or g.shape != (GOVERNOR_SIZE,):
            raise ValueError(f"error must have 20 entries and state {GOVERNOR_SIZE}, got {e.shape}, {g.shape}")
        if not self.active:
            return e, np.zeros(GOVERNOR_SIZE)
        phi = self._phi
        d = np.empty(GOVERNOR_SIZE)
        d[0:3] = phi[0, 0] * g[0:3] + phi[0, 1] * g[3:6]
        d[3:6] = phi[1, 0] * g[0:3] + phi[1, 1] * g[3:6]
        d[6] = phi[0, 0] * g[6] + phi[0, 1] * g[7]
        d[7] = phi[1, 0] * g[6] + phi[1, 1] * g[7]
        e[POSITION] -= d[0:3]
        e[VELOCITY] -= d[3:6]
        e[PSI] = wrap_angle(e[PSI] - d[6])
        e[15] -= d[7]
        for sl, dsl, bound in ((POSITION, slice(0, 3), self.position), (VELOCITY, slice(3, 6), self.velocity)):
            norm = float(np.linalg.norm(e[sl]))
            if norm > bound:
                excess = e[sl] * (1.0 - bound / norm)
                e[sl] -= excess
                d[dsl] += excess
        if abs(e[PSI]) > self.heading:
            excess = e[PSI] - math.copysign(self.heading, e[PSI])
            e[PSI] -= excess
            d[6] += excess
        return e, d
