"""Reference trajectories for x, y, z and ψ with analytic derivatives.

Every trajectory implements :class:`Trajectory`: ``evaluate(t)`` returns a
:class:`TrajectorySample` with position, velocity and acceleration [m, m/s, m/s²]
and yaw, yaw rate and yaw acceleration [rad, rad/s, rad/s²] at time t [s].

The trajectories of this module also have ``evaluate_many(times)``, the same numbers for
an array of times in one vectorized numpy pass (:class:`TrajectorySamples`); the
module-level :func:`evaluate_many` uses it when present and loops over ``evaluate``
otherwise, so a user object with ``evaluate`` alone still works everywhere. The two agree
to rounding: numpy's cos/sin/pow may differ from ``math``'s by an ulp (≤ 1e-15 relative here).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray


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
    """

    radius: float = 3.0
    period: float = 100.0
    center: tuple[float, float] = (0.0, 0.0)
    z0: float = 3.0
    z_amplitude: float = 2.0
    yaw: float = 0.0

    def __post_init__(self) -> None:
        _positive("Circle.radius", self.radius)
        _positive("Circle.period", self.period)
        for name in ("z0", "z_amplitude", "yaw"):
            _finite(f"Circle.{name}", getattr(self, name))
        if len(self.center) != 2:
            raise ValueError(f"Circle.center must have 2 entries, got {self.center!r}")

    def evaluate(self, t: float) -> TrajectorySample:
        w = 2.0 * math.pi / self.period
        c, s = math.cos(w * t), math.sin(w * t)
        r, a = self.radius, self.z_amplitude
        pos = np.array([self.center[0] + r * c, self.center[1] + r * s, self.z0 - a * c])
        vel = np.array([-r * w * s, r * w * c, a * w * s])
        acc = np.array([-r * w * w * c, -r * w * w * s, a * w * w * c])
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
        return _samples(pos, vel, acc, np.full(t.shape[0], float(self.yaw)))


@dataclass(frozen=True)
class Helix:
    """A helix: circle of ``radius`` in x, y about ``center``, climbing at ``climb_rate`` [m/s] from ``z0``.

    With ``face_velocity`` the yaw follows the direction of travel (ψ = ωt + π/2).
    """

    radius: float = 1.5
    period: float = 30.0
    center: tuple[float, float] = (0.0, 0.0)
    z0: float = 1.0
    climb_rate: float = 0.05
    face_velocity: bool = False

    def __post_init__(self) -> None:
        _positive("Helix.radius", self.radius)
        _positive("Helix.period", self.period)
        _finite("Helix.z0", self.z0)
        _finite("Helix.climb_rate", self.climb_rate)

    def evaluate(self, t: float) -> TrajectorySample:
        w = 2.0 * math.pi / self.period
        c, s = math.cos(w * t), math.sin(w * t)
        r = self.radius
        pos = np.array([self.center[0] + r * c, self.center[1] + r * s, self.z0 + self.climb_rate * t])
        vel = np.array([-r * w * s, r * w * c, self.climb_rate])
        acc = np.array([-r * w * w * c, -r * w * w * s, 0.0])
        if self.face_velocity:
            return TrajectorySample(pos, vel, acc, w * t + math.pi / 2, w, 0.0)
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
            return _samples(pos, vel, acc, w * t + math.pi / 2, np.full(n, w))
        return _samples(pos, vel, acc)


@dataclass(frozen=True)
class Lemniscate:
    """A figure eight (lemniscate of Gerono) at height ``z``.

    x = c_x + a sin(ωt), y = c_y + (b/2) sin(2ωt), ω = 2π/period.
    """

    a: float = 2.0
    b: float = 1.5
    period: float = 40.0
    center: tuple[float, float] = (0.0, 0.0)
    z: float = 2.0
    yaw: float = 0.0

    def __post_init__(self) -> None:
        _positive("Lemniscate.a", self.a)
        _positive("Lemniscate.b", self.b)
        _positive("Lemniscate.period", self.period)
        _finite("Lemniscate.z", self.z)

    def evaluate(self, t: float) -> TrajectorySample:
        w = 2.0 * math.pi / self.period
        a, hb = self.a, 0.5 * self.b
        pos = np.array([self.center[0] + a * math.sin(w * t), self.center[1] + hb * math.sin(2 * w * t), self.z])
        vel = np.array([a * w * math.cos(w * t), 2 * hb * w * math.cos(2 * w * t), 0.0])
        acc = np.array([-a * w * w * math.sin(w * t), -4 * hb * w * w * math.sin(2 * w * t), 0.0])
        return TrajectorySample(pos, vel, acc, self.yaw)

    def evaluate_many(self, times) -> TrajectorySamples:
        """:meth:`evaluate` at each of ``times`` [s] (1-D), the same expressions on arrays."""
        t = _times(times)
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


@dataclass(frozen=True)
class Waypoints:
    """Minimum-jerk segments through ``points`` (n×3 [m]) with the given ``durations`` (n−1 [s]).

    Each segment is the quintic rest-to-rest minimum-jerk polynomial, so velocity and
    acceleration are zero at every waypoint and continuous everywhere. ``yaws``
    (optional, n [rad]) are blended the same way. Before t = 0 and after the last
    segment the trajectory holds the end points.
    """

    points: tuple[tuple[float, float, float], ...] = ((0.0, 0.0, 1.0), (1.0, 0.0, 1.5), (1.0, 1.0, 1.0))
    durations: tuple[float, ...] = (5.0, 5.0)
    yaws: tuple[float, ...] | None = None
    _starts: tuple[float, ...] = field(init=False, repr=False, compare=False, default=())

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
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "durations", durs)
        object.__setattr__(self, "_starts", tuple(np.concatenate([[0.0], np.cumsum(durs)[:-1]])))

    @property
    def duration(self) -> float:
        """Total duration [s]."""
        return float(sum(self.durations))

    def evaluate(self, t: float) -> TrajectorySample:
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
