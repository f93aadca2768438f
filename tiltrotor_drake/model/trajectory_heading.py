"""The heading that faces the direction of travel, for the trajectories of :mod:`.trajectories`.

ψ_v = atan2(ẏ, ẋ) is the direction of the horizontal velocity. Its rates follow from the
velocity v, acceleration a and jerk j of the path (n = ẋ ÿ − ẏ ẍ, s² = ẋ² + ẏ²):

    ψ̇_v = n / s²,    ψ̈_v = (ẋ y⃛ − ẏ x⃛) / s² − 2 n (ẋ ẍ + ẏ ÿ) / s⁴.

atan2 wraps at ±π; :class:`HeadingTable` holds ψ_v unwrapped on a fine grid of times and
picks, at any time, the branch of atan2 nearest to the table's value there, so ψ_v is
continuous through ±π and its rates (which do not wrap) are consistent with it. Where the
velocity vanishes no heading is defined: the trajectories hold one there with piecewise
quintic blends (scipy's ``BPoly.from_derivatives``) that match ψ, ψ̇ and ψ̈ at their ends.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import BPoly

TWO_PI = 2.0 * math.pi


def velocity_heading(velocity: NDArray[np.float64], acceleration: NDArray[np.float64],
                     jerk: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """ψ_v (wrapped to (−π, π]), ψ̇_v and ψ̈_v of velocities, accelerations and jerks of shape (n, 3)."""
    vx, vy = velocity[:, 0], velocity[:, 1]
    ax, ay = acceleration[:, 0], acceleration[:, 1]
    jx, jy = jerk[:, 0], jerk[:, 1]
    s2 = vx * vx + vy * vy
    n = vx * ay - vy * ax
    rate = n / s2
    accel = (vx * jy - vy * jx) / s2 - 2.0 * n * (vx * ax + vy * ay) / (s2 * s2)
    return np.arctan2(vy, vx), rate, accel


def nearest_branch(raw: NDArray[np.float64], guess: NDArray[np.float64]) -> NDArray[np.float64]:
    """``raw`` + 2πk with the integer k that brings it nearest to ``guess``."""
    return raw + TWO_PI * np.round((guess - raw) / TWO_PI)


class HeadingTable:
    """ψ_v unwrapped on a grid of ``times`` [s], to choose atan2's branch at any time.

    With ``period`` [s] the table spans one period [0, period] and repeats with the drift
    ψ(period) − ψ(0) per period (2π for a circle, 0 for a figure eight). The grid must be
    fine enough that ψ_v changes by much less than π between two of its points.
    """

    def __init__(self, times: NDArray[np.float64], wrapped: NDArray[np.float64], period: float | None = None):
        self.times = np.asarray(times, dtype=float)
        self.unwrapped = np.unwrap(np.asarray(wrapped, dtype=float))
        self.period = period
        self.drift = float(self.unwrapped[-1] - self.unwrapped[0]) if period is not None else 0.0

    def guess(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """The table's ψ_v at ``t``, linearly interpolated."""
        if self.period is None:
            return np.interp(t, self.times, self.unwrapped)
        k = np.floor(t / self.period)
        return np.interp(t - k * self.period, self.times, self.unwrapped) + k * self.drift

    def unwrap(self, t: NDArray[np.float64], wrapped: NDArray[np.float64]) -> NDArray[np.float64]:
        """``wrapped`` (atan2 at ``t``) on the branch the table follows."""
        return nearest_branch(wrapped, self.guess(t))


def quintic_blend(times: list[float], states: list[tuple[float, float, float]]) -> BPoly:
    """The piecewise quintic through ``states`` (ψ, ψ̇, ψ̈) at the increasing ``times`` (C² at every joint)."""
    return BPoly.from_derivatives(np.asarray(times, dtype=float), [list(s) for s in states], orders=5)


def evaluate_blend(blend: BPoly, t: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    """ψ, ψ̇, ψ̈ of ``blend`` at ``t``, with the end values held (and the rates at zero) outside its span."""
    lo, hi = float(blend.x[0]), float(blend.x[-1])
    tc = np.clip(t, lo, hi)
    inside = (t >= lo) & (t <= hi)
    return blend(tc), np.where(inside, blend(tc, 1), 0.0), np.where(inside, blend(tc, 2), 0.0)
