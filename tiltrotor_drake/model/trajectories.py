"""Reference trajectories for x, y, z and ψ with analytic derivatives.

Every trajectory implements :class:`Trajectory`: ``evaluate(t)`` returns a
:class:`TrajectorySample` with position, velocity and acceleration [m, m/s, m/s²]
and yaw, yaw rate and yaw acceleration [rad, rad/s, rad/s²] at time t [s].

The trajectories of this module also have ``evaluate_many(times)``, the same numbers for
an array of times in one vectorized numpy pass (:class:`TrajectorySamples`); the
module-level :func:`evaluate_many` uses it when present and loops over ``evaluate``
otherwise, so a user object with ``evaluate`` alone still works everywhere. The two agree
to rounding: numpy's cos/sin/pow may differ from ``math``'s by an ulp (≤ 1e-15 relative here).

Heading modes: the circle, helix, figure eight and waypoints take ``face_velocity`` (ψ
follows the direction of the horizontal velocity, unwrapped, plus a constant
``yaw_offset``; see :mod:`.trajectory_heading`); otherwise their yaw is constant (``yaw``)
or, for waypoints, blended between ``yaws``. Waypoints also give ``knot_times``, the times
at which they pass their points (the scenario's arena check samples those besides its grid).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import make_interp_spline

from tiltrotor_drake.model.trajectory_heading import (
    HeadingTable,
    evaluate_blend,
    nearest_branch,
    quintic_blend,
    velocity_heading,
)


@dataclass(frozen=True)
class TrajectorySample:
    """The reference at one instant (SI units)."""

    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    acceleration: NDArray[np.float64]
    yaw: float = 0.0
    yaw_rate: float = 0.0
    yaw_acceleration: float = 0.0


@dataclass(frozen=True)
class TrajectorySamples:
    """The reference at n instants (SI units): arrays of shape (n, 3) and (n,)."""

    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    acceleration: NDArray[np.float64]
    yaw: NDArray[np.float64]
    yaw_rate: NDArray[np.float64]
    yaw_acceleration: NDArray[np.float64]

    def __len__(self) -> int:
        return int(self.yaw.shape[0])


def _samples(position, velocity, acceleration, yaw=None, yaw_rate=None, yaw_acceleration=None) -> TrajectorySamples:
    """TrajectorySamples with the yaw terms defaulting to zero (the n of ``position``)."""
    n = position.shape[0]
    return TrajectorySamples(
        position, velocity, acceleration,
        np.zeros(n) if yaw is None else yaw,
        np.zeros(n) if yaw_rate is None else yaw_rate,
        np.zeros(n) if yaw_acceleration is None else yaw_acceleration,
    )


def _times(times) -> NDArray[np.float64]:
    t = np.asarray(times, dtype=float)
    if t.ndim != 1:
        raise ValueError(f"times must be a 1-D sequence, got shape {t.shape}")
    return t


@runtime_checkable
class Trajectory(Protocol):
    """Anything with ``evaluate(t) -> TrajectorySample``."""

    def evaluate(self, t: float) -> TrajectorySample: ...


def _finite(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    return value


def _positive(name: str, value: float) -> float:
    value = _finite(name, value)
    if value <= 0.0:
        raise ValueError(f"{name} must be positive, got {value}")
    return value


def _check_heading_mode(name: str, constant_yaw: bool, face_velocity: bool, yaw_offset: float) -> None:
    """``yaw_offset`` finite; a constant yaw (``yaw`` / ``yaws``) and ``face_velocity`` exclude each other."""
    _finite(f"{name}.yaw_offset", yaw_offset)
    if face_velocity and constant_yaw:
        raise ValueError(f"{name}.face_velocity: the heading faces the velocity, so a yaw cannot be given too "
                         "(turn the heading with yaw_offset)")
    if not face_velocity and yaw_offset != 0.0:
        raise ValueError(f"{name}.yaw_offset: applies with face_velocity: true only (a constant heading is yaw)")


def _one(samples: TrajectorySamples) -> TrajectorySample:
    """The first sample of ``samples`` as a :class:`TrajectorySample`."""
    return TrajectorySample(samples.position[0], samples.velocity[0], samples.acceleration[0],
                            float(samples.yaw[0]), float(samples.yaw_rate[0]), float(samples.yaw_acceleration[0]))


def _vec3(name: str, value: Sequence[float]) -> tuple[float, float, float]:
    try:  # plain floats, not numpy: a long waypoint list is built ~10x faster
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        out = ()
    if len(out) != 3 or not all(map(math.isfinite, out)):
        raise ValueError(f"{name} must be 3 finite numbers, got {value!r}")
    return out  # type: ignore[return-value]


@dataclass(frozen=True)
class Hover:
    """Hover at ``position`` [m] with constant ``yaw`` [rad]."""

    position: tuple[float, float, float] = (0.0, 0.0, 1.0)
    yaw: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _vec3("Hover.position", self.position))
        object.__setattr__(self, "yaw", _finite("Hover.yaw", self.yaw))

    def evaluate(self, t: float) -> TrajectorySample:
        z = np.zeros(3)
        return TrajectorySample(np.array(self.position), z, z.copy(), self.yaw)

    def evaluate_many(self, times) -> TrajectorySamples:
        """:meth:`evaluate` at each of ``times`` [s] (1-D)."""
        n = _times(times).shape[0]
        return _samples(np.tile(np.array(self.position), (n, 1)), np.zeros((n, 3)), np.zeros((n, 3)),
                        np.full(n, self.yaw))


@dataclass(frozen=True)
class Circle:
    """The circle of (5.1–5.2), generalized.

    x = c_x + r cos(ωt), y = c_y + r sin(ωt), z = z0 − a cos(ωt), ψ = yaw, with
    ω = 2π/period. Defaults: r = 3 m, z0 = 3 m, a = 2 m, period 100 s (ω = π/50).
    With ``face_velocity`` ψ = ωt + π/2 + yaw_offset (the direction of travel, unwrapped).
    """

    radius: float = 3.0
    period: float = 100.0
    center: tuple[float, float] = (0.0, 0.0)
    z0: float = 3.0
    z_amplitude: float = 2.0
    yaw: float = 0.0
    face_velocity: bool = False
    yaw_offset: float = 0.0

    def __post_init__(self) -> None:
        _positive("Circle.radius", self.radius)
        _positive("Circle.period", self.period)
        for name in ("z0", "z_amplitude", "yaw"):
            _finite(f"Circle.{name}", getattr(self, name))
        if len(self.center) != 2:
            raise ValueError(f"Circle.center must have 2 entries, got {self.center!r}")
        _check_heading_mode("Circle", self.yaw != 0.0, self.face_velocity, self.yaw_offset)

    def evaluate(self, t: float) -> TrajectorySample:
        w = 2.0 * math.pi / self.period
        c, s = math.cos(w * t), math.sin(w * t)
        r, a = self.radius, self.z_amplitude
        pos = np.array([self.center[0] + r * c, self.center[1] + r * s, self.z0 - a * c])
        vel = np.array([-r * w * s, r * w * c, a * w * s])
        acc = np.array([-r * w * w * c, -r * w * w * s, a * w * w * c])
        if self.face_velocity:
            return TrajectorySample(pos, vel, acc, w * t + math.pi / 2 + self.yaw_offset, w, 0.0)
        return TrajectorySample(pos, vel, acc, self.yaw)

    def evaluate_many(self, times) -> TrajectorySamples:
        """:meth:`evaluate` at each of ``times`` [s] (1-D), the same expressions on arrays."""
        t = _times(times)
        w = 2.0 * math.pi / self.period
        c, s = np.cos(w * t), np.sin(w * t)
        r, a = self.radius, self.z_amplitude
        pos = np.stack([self.center[0] + r * c, self.center[1] + r * s, self.z0 - a * c], axis=1)
        vel = np.stack([-r * w * s, r * w * c, a * w * s], axis=1)
        acc = np.stack([-r * w * w * c, -r * w * w * s, a * w * w * c], axis=1)
        if self.face_velocity:
            return _samples(pos, vel, acc, w * t + math.pi / 2 + self.yaw_offset, np.full(t.shape[0], w))
        return _samples(pos, vel, acc, np.full(t.shape[0], float(self.yaw)))


@dataclass(frozen=True)
class Helix:
    """A helix: circle of ``radius`` in x, y about ``center``, climbing at ``climb_rate`` [m/s] from ``z0``.

    With ``face_velocity`` the yaw follows the direction of travel (ψ = ωt + π/2 + yaw_offset, unwrapped).
    """

    radius: float = 1.5
    period: float = 30.0
    center: tuple[float, float] = (0.0, 0.0)
    z0: float = 1.0
    climb_rate: float = 0.05
    face_velocity: bool = False
    yaw_offset: float = 0.0

    def __post_init__(self) -> None:
        _positive("Helix.radius", self.radius)
        _positive("Helix.period", self.period)
        _finite("Helix.z0", self.z0)
        _finite("Helix.climb_rate", self.climb_rate)
        _check_heading_mode("Helix", False, self.face_velocity, self.yaw_offset)

    def evaluate(self, t: float) -> TrajectorySample:
        w = 2.0 * math.pi / self.period
        c, s = math.cos(w * t), math.sin(w * t)
        r = self.radius
        pos = np.array([self.center[0] + r * c, self.center[1] + r * s, self.z0 + self.climb_rate * t])
        vel = np.array([-r * w * s, r * w * c, self.climb_rate])
        acc = np.array([-r * w * w * c, -r * w * w * s, 0.0])
        if self.face_velocity:
            return TrajectorySample(pos, vel, acc, w * t + math.pi / 2 + self.yaw_offset, w, 0.0)
        return TrajectorySample(pos, vel, acc)

    def evaluate_many(self, times) -> TrajectorySamples:
        """:meth:`evaluate` at each of ``times`` [s] (1-D), the same expressions on arrays."""
        t = _times(times)
        n = t.shape[0]
        w = 2.0 * math.pi / self.period
        c, s = np.cos(w * t), np.sin(w * t)
        r = self.radius
        pos = np.stack([self.center[0] + r * c, self.center[1] + r * s, self.z0 + self.climb_rate * t], axis=1)
        vel = np.stack([-r * w * s, r * w * c, np.full(n, float(self.climb_rate))], axis=1)
        acc = np.stack([-r * w * w * c, -r * w * w * s, np.zeros(n)], axis=1)
        if self.face_velocity:
            return _samples(pos, vel, acc, w * t + math.pi / 2 + self.yaw_offset, np.full(n, w))
        return _samples(pos, vel, acc)


@dataclass(frozen=True)
class Lemniscate:
    """A figure eight (lemniscate of Gerono) at height ``z``.

    x = c_x + a sin(ωt), y = c_y + (b/2) sin(2ωt), ω = 2π/period. With ``face_velocity`` ψ is
    the direction of the velocity plus ``yaw_offset``, unwrapped (the speed never vanishes: the
    curve turns one way on one lobe and back on the other, so ψ repeats every period).
    """

    a: float = 2.0
    b: float = 1.5
    period: float = 40.0
    center: tuple[float, float] = (0.0, 0.0)
    z: float = 2.0
    yaw: float = 0.0
    face_velocity: bool = False
    yaw_offset: float = 0.0
    _table: HeadingTable | None = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        _positive("Lemniscate.a", self.a)
        _positive("Lemniscate.b", self.b)
        _positive("Lemniscate.period", self.period)
        _finite("Lemniscate.z", self.z)
        _finite("Lemniscate.yaw", self.yaw)
        _check_heading_mode("Lemniscate", self.yaw != 0.0, self.face_velocity, self.yaw_offset)
        if self.face_velocity:
            grid = np.linspace(0.0, self.period, 8193)
            _, vel, acc, jerk = self._motion(grid)
            object.__setattr__(self, "_table", HeadingTable(grid, velocity_heading(vel, acc, jerk)[0], self.period))

    def _motion(self, t: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        """Position, velocity, acceleration and jerk at the times ``t`` (arrays (n, 3))."""
        n = t.shape[0]
        w = 2.0 * math.pi / self.period
        a, hb = self.a, 0.5 * self.b
        s1, s2 = np.sin(w * t), np.sin(2 * w * t)
        c1, c2 = np.cos(w * t), np.cos(2 * w * t)
        zero = np.zeros(n)
        pos = np.stack([self.center[0] + a * s1, self.center[1] + hb * s2, np.full(n, float(self.z))], axis=1)
        vel = np.stack([a * w * c1, 2 * hb * w * c2, zero], axis=1)
        acc = np.stack([-a * w * w * s1, -4 * hb * w * w * s2, zero], axis=1)
        jerk = np.stack([-a * w**3 * c1, -8 * hb * w**3 * c2, zero], axis=1)
        return pos, vel, acc, jerk

    def _facing(self, t: NDArray[np.float64]) -> TrajectorySamples:
        pos, vel, acc, jerk = self._motion(t)
        raw, rate, accel = velocity_heading(vel, acc, jerk)
        assert self._table is not None
        return _samples(pos, vel, acc, self._table.unwrap(t, raw) + self.yaw_offset, rate, accel)

    def evaluate(self, t: float) -> TrajectorySample:
        if self.face_velocity:
            return _one(self._facing(np.array([float(t)])))
        w = 2.0 * math.pi / self.period
        a, hb = self.a, 0.5 * self.b
        pos = np.array([self.center[0] + a * math.sin(w * t), self.center[1] + hb * math.sin(2 * w * t), self.z])
        vel = np.array([a * w * math.cos(w * t), 2 * hb * w * math.cos(2 * w * t), 0.0])
        acc = np.array([-a * w * w * math.sin(w * t), -4 * hb * w * w * math.sin(2 * w * t), 0.0])
        return TrajectorySample(pos, vel, acc, self.yaw)

    def evaluate_many(self, times) -> TrajectorySamples:
        """:meth:`evaluate` at each of ``times`` [s] (1-D), the same expressions on arrays."""
        t = _times(times)
        if self.face_velocity:
            return self._facing(t)
        n = t.shape[0]
        w = 2.0 * math.pi / self.period
        a, hb = self.a, 0.5 * self.b
        s1, s2 = np.sin(w * t), np.sin(2 * w * t)
        pos = np.stack([self.center[0] + a * s1, self.center[1] + hb * s2, np.full(n, float(self.z))], axis=1)
        vel = np.stack([a * w * np.cos(w * t), 2 * hb * w * np.cos(2 * w * t), np.zeros(n)], axis=1)
        acc = np.stack([-a * w * w * s1, -4 * hb * w * w * s2, np.zeros(n)], axis=1)
        return _samples(pos, vel, acc, np.full(n, float(self.yaw)))


def _min_jerk(s: float) -> tuple[float, float, float]:
    """Quintic rest-to-rest blend h(s), h'(s), h''(s) on s ∈ [0, 1] (minimum jerk)."""
    s = min(max(s, 0.0), 1.0)
    h = s**3 * (10 - 15 * s + 6 * s * s)
    dh = 30 * s * s * (1 - s) ** 2
    ddh = 60 * s * (1 - s) * (1 - 2 * s)
    return h, dh, ddh


#: Fraction of each segment next to a stop over which a face-velocity heading turns (waypoints at rest).
TURN_FRACTION = 0.25
#: Fraction of the first and last segment over which a fly-through path's face-velocity heading
#: blends from the held start heading into the direction of travel (and out of it at the end).
END_FRACTION = 0.1
#: Slowest horizontal speed [m/s] a fly-through path may have between its end blends when it faces its velocity.
MIN_FACING_SPEED = 1e-3


def _rest_spline(times: NDArray[np.float64], values: NDArray[np.float64]):
    """scipy's quintic interpolating spline through ``values`` at ``times`` with zero 1st and 2nd derivative at both ends."""
    zero = np.zeros(values.shape[1:])
    ends = [(1, zero), (2, zero)]
    return make_interp_spline(times, values, k=5, bc_type=(ends, ends))


def _segment_headings(points: tuple[tuple[float, float, float], ...]) -> list[float]:
    """The direction of each straight segment [rad], the shortest turn from the previous; a segment without
    horizontal motion keeps the previous one (the first ones the first defined)."""
    deltas = np.diff(np.asarray(points), axis=0)[:, :2]
    moving = np.hypot(deltas[:, 0], deltas[:, 1]) > 1e-9
    if not moving.any():
        raise ValueError("Waypoints.face_velocity: no segment moves horizontally, so there is no direction to face")
    headings: list[float] = []
    previous = float(np.arctan2(*deltas[int(np.argmax(moving))][::-1]))
    for delta, moves in zip(deltas, moving):
        if moves:
            previous = float(nearest_branch(np.arctan2(delta[1], delta[0]), previous))
        headings.append(previous)
    return headings


@dataclass(frozen=True)
class Waypoints:
    """A path through ``points`` (n×3 [m]) with the given segment ``durations`` (n−1 [s]).

    By default each segment is the quintic rest-to-rest minimum-jerk polynomial: velocity
    and acceleration are zero at every waypoint and continuous everywhere. With
    ``fly_through`` the path is scipy's quintic interpolating spline through the points at
    their times (``make_interp_spline``, k = 5, C⁴), with zero velocity and acceleration at
    the first and last point only: it does not stop in between. Before t = 0 and after
    the last segment the trajectory holds the end points.

    Heading: ``yaws`` (optional, n [rad]) are blended like the points (minimum jerk per
    segment, or the same kind of spline). With ``face_velocity`` ψ is the direction of the
    horizontal velocity plus ``yaw_offset``, unwrapped, and where the velocity vanishes a
    held heading is blended in with C² quintics: at rest-to-rest waypoints each segment
    faces its own direction and the heading turns (the shortest way) between the last
    ``TURN_FRACTION`` of a segment and the first of the next, through the stop; on a
    fly-through path ψ faces the velocity except in the first and last ``END_FRACTION``
    of the path, where it blends from and to a held heading (rates zero at both ends).
    """

    points: tuple[tuple[float, float, float], ...] = ((0.0, 0.0, 1.0), (1.0, 0.0, 1.5), (1.0, 1.0, 1.0))
    durations: tuple[float, ...] = (5.0, 5.0)
    yaws: tuple[float, ...] | None = None
    fly_through: bool = False
    face_velocity: bool = False
    yaw_offset: float = 0.0
    _starts: tuple[float, ...] = field(init=False, repr=False, compare=False, default=())
    _spline: Any = field(init=False, repr=False, compare=False, default=None)
    _yaw_spline: Any = field(init=False, repr=False, compare=False, default=None)
    _heading: Any = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        pts = tuple(_vec3(f"Waypoints.points[{i}]", p) for i, p in enumerate(self.points))
        if len(pts) < 2:
            raise ValueError("Waypoints.points needs at least 2 points")
        durs = tuple(_positive(f"Waypoints.durations[{i}]", d) for i, d in enumerate(self.durations))
        if len(durs) != len(pts) - 1:
            raise ValueError(f"Waypoints.durations must have {len(pts) - 1} entries (one per segment), got {len(durs)}")
        if self.yaws is not None:
            yaws = tuple(_finite(f"Waypoints.yaws[{i}]", y) for i, y in enumerate(self.yaws))
            if len(yaws) != len(pts):
                raise ValueError(f"Waypoints.yaws must have {len(pts)} entries, got {len(yaws)}")
            object.__setattr__(self, "yaws", yaws)
        _check_heading_mode("Waypoints", self.yaws is not None, self.face_velocity, self.yaw_offset)
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "durations", durs)
        object.__setattr__(self, "_starts", tuple(np.concatenate([[0.0], np.cumsum(durs)[:-1]])))
        knots = np.asarray(self.knot_times)
        if self.fly_through:
            object.__setattr__(self, "_spline", _rest_spline(knots, np.asarray(pts)))
            if self.yaws is not None:
                object.__setattr__(self, "_yaw_spline", _rest_spline(knots, np.asarray(self.yaws)))
        if self.face_velocity:
            object.__setattr__(self, "_heading", self._fly_through_heading() if self.fly_through
                               else self._stop_heading())

    @property
    def duration(self) -> float:
        """Total duration [s]."""
        return float(sum(self.durations))

    @property
    def knot_times(self) -> tuple[float, ...]:
        """The times [s] at which the path passes its points: 0, the segment ends, the duration."""
        return (*self._starts, self._starts[-1] + self.durations[-1])

    def _stop_heading(self):
        """The face-velocity heading of rest-to-rest segments: one piecewise quintic (see the class docstring)."""
        headings = _segment_headings(self.points)
        knots = self.knot_times
        times, states = [0.0], [(headings[0], 0.0, 0.0)]
        for k in range(1, len(headings)):
            times += [knots[k] - TURN_FRACTION * self.durations[k - 1], knots[k] + TURN_FRACTION * self.durations[k]]
            states += [(headings[k - 1], 0.0, 0.0), (headings[k], 0.0, 0.0)]
        times.append(knots[-1])
        states.append((headings[-1], 0.0, 0.0))
        return quintic_blend(times, states)

    def _fly_through_heading(self) -> tuple[HeadingTable, Any, Any]:
        """The face-velocity heading of the spline: a table of the velocity's direction between the end blends,
        and the two blends (see the class docstring)."""
        t_a = END_FRACTION * self.durations[0]
        t_b = self.duration - END_FRACTION * self.durations[-1]
        grid = np.linspace(t_a, t_b, max(2001, int(math.ceil((t_b - t_a) / 0.01)) + 1))
        _, vel, acc, jerk = self._spline_motion(grid)
        speed = np.hypot(vel[:, 0], vel[:, 1])
        slow = int(np.argmin(speed))
        if speed[slow] < MIN_FACING_SPEED:
            raise ValueError(f"Waypoints.face_velocity: the path's horizontal speed is {speed[slow]:.2g} m/s at "
                             f"t = {grid[slow]:.2f} s, too slow for a direction to face")
        raw, rate, accel = velocity_heading(vel, acc, jerk)
        table = HeadingTable(grid, raw)
        psi = table.unwrapped
        start = quintic_blend([0.0, t_a], [(psi[0] - 0.5 * rate[0] * t_a, 0.0, 0.0), (psi[0], rate[0], accel[0])])
        tail = self.duration - t_b
        end = quintic_blend([t_b, self.duration],
                            [(psi[-1], rate[-1], accel[-1]), (psi[-1] + 0.5 * rate[-1] * tail, 0.0, 0.0)])
        return table, start, end

    def _spline_motion(self, t: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        """Position, velocity, acceleration and jerk of the fly-through spline at ``t``, the ends held outside."""
        tc = np.clip(t, 0.0, self.duration)
        inside = ((t >= 0.0) & (t <= self.duration))[:, None]
        spline = self._spline
        return (spline(tc), np.where(inside, spline(tc, 1), 0.0), np.where(inside, spline(tc, 2), 0.0),
                np.where(inside, spline(tc, 3), 0.0))

    def _facing_yaw(self, t, vel, acc, jerk) -> tuple[NDArray[np.float64], ...]:
        """ψ, ψ̇, ψ̈ of the face-velocity heading at ``t`` (the path's velocity, acceleration and jerk there)."""
        if not self.fly_through:
            yaw, rate, accel = evaluate_blend(self._heading, t)
            return yaw + self.yaw_offset, rate, accel
        table, start, end = self._heading
        with np.errstate(invalid="ignore", divide="ignore"):  # the end blends replace the 0/0 at rest
            raw, rate, accel = velocity_heading(vel, acc, jerk)
        yaw = table.unwrap(t, raw)
        for blend, where in ((start, t <= table.times[0]), (end, t >= table.times[-1])):
            if where.any():
                b = evaluate_blend(blend, t[where])
                yaw[where], rate[where], accel[where] = b
        return yaw + self.yaw_offset, rate, accel

    def evaluate(self, t: float) -> TrajectorySample:
        if self.fly_through or self.face_velocity:
            return _one(self.evaluate_many(np.array([float(t)])))
        i = int(np.searchsorted(self._starts, t, side="right")) - 1
        i = min(max(i, 0), len(self.durations) - 1)
        T = self.durations[i]
        h, dh, ddh = _min_jerk((t - self._starts[i]) / T)
        p0, p1 = np.array(self.points[i]), np.array(self.points[i + 1])
        delta = p1 - p0
        pos, vel, acc = p0 + h * delta, dh / T * delta, ddh / (T * T) * delta
        if self.yaws is None:
            return TrajectorySample(pos, vel, acc)
        y0, y1 = self.yaws[i], self.yaws[i + 1]
        return TrajectorySample(pos, vel, acc, y0 + h * (y1 - y0), dh / T * (y1 - y0), ddh / (T * T) * (y1 - y0))

    def evaluate_many(self, times) -> TrajectorySamples:
        """:meth:`evaluate` at each of ``times`` [s] (1-D): the segment of each time, then the same blend on arrays."""
        t = _times(times)
        if self.fly_through:
            pos, vel, acc, jerk = self._spline_motion(t)
            if self.face_velocity:
                return _samples(pos, vel, acc, *self._facing_yaw(t, vel, acc, jerk))
            if self.yaws is None:
                return _samples(pos, vel, acc)
            tc, inside = np.clip(t, 0.0, self.duration), (t >= 0.0) & (t <= self.duration)
            y = self._yaw_spline
            return _samples(pos, vel, acc, y(tc), np.where(inside, y(tc, 1), 0.0), np.where(inside, y(tc, 2), 0.0))
        i = np.clip(np.searchsorted(np.asarray(self._starts), t, side="right") - 1, 0, len(self.durations) - 1)
        T = np.asarray(self.durations)[i]
        s = np.clip((t - np.asarray(self._starts)[i]) / T, 0.0, 1.0)
        h = s**3 * (10 - 15 * s + 6 * s * s)  # _min_jerk on arrays
        dh = 30 * s * s * (1 - s) ** 2
        ddh = 60 * s * (1 - s) * (1 - 2 * s)
        points = np.asarray(self.points)
        p0 = points[i]
        delta = points[i + 1] - p0
        pos, vel, acc = p0 + h[:, None] * delta, (dh / T)[:, None] * delta, (ddh / (T * T))[:, None] * delta
        if self.face_velocity:
            return _samples(pos, vel, acc, *self._facing_yaw(t, vel, acc, None))
        if self.yaws is None:
            return _samples(pos, vel, acc)
        yaws = np.asarray(self.yaws)
        y0, dy = yaws[i], yaws[i + 1] - yaws[i]
        return _samples(pos, vel, acc, y0 + h * dy, dh / T * dy, ddh / (T * T) * dy)


def evaluate_many(trajectory: Trajectory, times: Sequence[float] | NDArray[np.float64]) -> TrajectorySamples:
    """``trajectory`` at each of ``times`` [s] (1-D): its ``evaluate_many`` when it has one, else ``evaluate`` in a loop.

    The :class:`Trajectory` protocol asks for ``evaluate`` only; ``evaluate_many`` is an
    optional, vectorized form of it (the trajectories of this module have one).
    """
    t = _times(times)
    many = getattr(trajectory, "evaluate_many", None)
    if many is not None:
        out = many(t)
        n = t.shape[0]
        if out.position.shape != (n, 3) or out.yaw.shape != (n,):
            raise ValueError(f"{type(trajectory).__name__}.evaluate_many returned position {out.position.shape}, "
                             f"yaw {out.yaw.shape} for {n} times")
        return out
    samples = [trajectory.evaluate(float(v)) for v in t]
    if not samples:
        return _samples(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)))
    return TrajectorySamples(
        np.array([s.position for s in samples], dtype=float).reshape(-1, 3),
        np.array([s.velocity for s in samples], dtype=float).reshape(-1, 3),
        np.array([s.acceleration for s in samples], dtype=float).reshape(-1, 3),
        np.array([s.yaw for s in samples], dtype=float),
        np.array([s.yaw_rate for s in samples], dtype=float),
        np.array([s.yaw_acceleration for s in samples], dtype=float),
    )


def sample_trajectory(trajectory: Trajectory, times: Sequence[float]) -> dict[str, NDArray[np.float64]]:
    """Evaluate at many times: arrays ``position`` (n×3), ``velocity``, ``acceleration``, ``yaw``… (:func:`evaluate_many`)."""
    samples = evaluate_many(trajectory, times)
    return {f.name: getattr(samples, f.name) for f in fields(TrajectorySamples)}
