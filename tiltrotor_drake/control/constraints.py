"""The MPC's constraints as data: Table 3's boxes, and the blocks one QP builder turns into rows.

:class:`Arena` is the position box (world frame, metres) and :class:`StateBox` the other
bounds of Table 3 (Section 4.3.4). Both are plain frozen dataclasses validated at
construction, so a scenario, a test or a notebook can set them and get an error naming the
field when a bound is wrong.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

#: ±30° [rad], Section 4.3.4.
TABLE3_ANGLE: float = 0.5236


def _interval(name: str, value) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be [lower, upper] in metres, got {value!r}") from None
    if math.isnan(lo) or math.isnan(hi) or lo >= hi:
        raise ValueError(f"{name} must be [lower, upper] with lower < upper, got {value!r}")
    return lo, hi


@dataclass(frozen=True)
class Arena:
    """The box the vehicle's position must stay in, world frame [m] (Table 3: x, y ∈ [−4, 4], z ∈ [0, 5.5]).

    Each axis is ``(lower, upper)``; ``±inf`` leaves that side open.
    """

    x: tuple[float, float] = (-4.0, 4.0)
    y: tuple[float, float] = (-4.0, 4.0)
    z: tuple[float, float] = (0.0, 5.5)

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, _interval(f"arena.{f.name}", getattr(self, f.name)))

    @property
    def lower(self) -> tuple[float, float, float]:
        """(x, y, z) lower bounds [m]."""
        return self.x[0], self.y[0], self.z[0]

    @property
    def upper(self) -> tuple[float, float, float]:
        """(x, y, z) upper bounds [m]."""
        return self.x[1], self.y[1], self.z[1]


@dataclass(frozen=True)
class StateBox:
    """The symmetric bounds of Table 3 other than the position; ``inf`` disables one.

    Attributes
    ----------
    angle : |φ|, |θ|, |α_r|, |α_l|, |γ₁|, |γ₂| ≤ angle [rad] (±30°).
    heading_error : |ψ − ψ_r| ≤ heading_error [rad] (Table 3's ±30° on ψ, read as the error:
        the controllers fly in the frame of the reference heading).
    velocity : |ẋ|, |ẏ|, |ż| ≤ velocity [m/s], in the frame of the reference heading.
    angular_rate : |φ̇|, |θ̇|, |ψ̇|, |α̇_r|, |α̇_l|, |γ̇₁|, |γ̇₂| ≤ angular_rate [rad/s].
    integral : |ξ| ≤ integral for the four integral states [m·s, rad·s]; how it is enforced is
        :class:`~tiltrotor_drake.control.mpc.IntegralLimit`.
    """

    angle: float = TABLE3_ANGLE
    heading_error: float = TABLE3_ANGLE
    velocity: float = 3.0
    angular_rate: float = 3.0
    integral: float = 0.5

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, int | float) or math.isnan(v) or v <= 0:
                raise ValueError(f"state_box.{f.name} must be a positive number (.inf disables it), got {v!r}")
            object.__setattr__(self, f.name, float(v))

    def half_widths(self) -> tuple[float, ...]:
        """The 21 half-widths on x̃ after the position, order of (2.53) then ξ: φ, θ, ψ, α_r, α_l, γ₁, γ₂,
        ẋ, ẏ, ż, the 7 angular rates, the 4 integral states."""
        a = self.angle
        return ((a, a, self.heading_error, a, a, a, a) + (self.velocity,) * 3 + (self.angular_rate,) * 7
                + (self.integral,) * 4)
