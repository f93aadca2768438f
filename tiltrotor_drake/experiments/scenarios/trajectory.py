"""The ``trajectory`` block: exactly one reference kind (circle, hover, helix, figure eight, waypoints)."""

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from tiltrotor_drake.errors import ConfigError
from tiltrotor_drake.experiments.schema import POSITIVE, rules, vector
from tiltrotor_drake.model import trajectories as traj


@rules(radius=POSITIVE, period=POSITIVE, center=vector(2))
@dataclass
class CircleConfig:
    """The circle of (5.1–5.2): radius [m], period [s], center [m], z0 and z_amplitude [m], yaw [rad]."""

    radius: float = 3.0
    period: float = 100.0
    center: list[float] = field(default_factory=lambda: [0.0, 0.0])
    z0: float = 3.0
    z_amplitude: float = 2.0
    yaw: float = 0.0

    def build(self) -> traj.Circle:
        return traj.Circle(self.radius, self.period, tuple(self.center), self.z0, self.z_amplitude, self.yaw)


@rules(position=vector(3))
@dataclass
class HoverConfig:
    """Hover at ``position`` [m] with ``yaw`` [rad]."""

    position: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])
    yaw: float = 0.0

    def build(self) -> traj.Hover:
        return traj.Hover(tuple(self.position), self.yaw)


@rules(radius=POSITIVE, period=POSITIVE, center=vector(2))
@dataclass
class HelixConfig:
    """Helix: radius [m], period [s], center [m], z0 [m], climb_rate [m/s], face_velocity."""

    radius: float = 1.5
    period: float = 30.0
    center: list[float] = field(default_factory=lambda: [0.0, 0.0])
    z0: float = 1.0
    climb_rate: float = 0.05
    face_velocity: bool = False

    def build(self) -> traj.Helix:
        return traj.Helix(self.radius, self.period, tuple(self.center), self.z0, self.climb_rate, self.face_velocity)


@rules(a=POSITIVE, b=POSITIVE, period=POSITIVE, center=vector(2))
@dataclass
class LemniscateConfig:
    """Figure eight: half-widths a, b [m], period [s], center [m], height z [m], yaw [rad]."""

    a: float = 2.0
    b: float = 1.5
    period: float = 40.0
    center: list[float] = field(default_factory=lambda: [0.0, 0.0])
    z: float = 2.0
    yaw: float = 0.0

    def build(self) -> traj.Lemniscate:
        return traj.Lemniscate(self.a, self.b, self.period, tuple(self.center), self.z, self.yaw)


@rules(points=vector(item=vector(3), min_length=2), durations=vector(item=POSITIVE, min_length=1))
@dataclass
class WaypointsConfig:
    """Minimum-jerk segments through ``points`` [m] with ``durations`` [s] (and optional ``yaws`` [rad])."""

    points: list[list[float]] = field(default_factory=lambda: [[0.0, 0.0, 1.0], [1.0, 0.0, 1.5]])
    durations: list[float] = field(default_factory=lambda: [5.0])
    yaws: list[float] | None = None

    def build(self) -> traj.Waypoints:
        return traj.Waypoints(
            tuple(tuple(p) for p in self.points), tuple(self.durations), None if self.yaws is None else tuple(self.yaws)
        )


@dataclass
class TrajectoryConfig:
    """Exactly one of the trajectory kinds (default: the circle of Chapter 5)."""

    circle: CircleConfig | None = None
    hover: HoverConfig | None = None
    helix: HelixConfig | None = None
    lemniscate: LemniscateConfig | None = None
    waypoints: WaypointsConfig | None = None

    def selected(self) -> tuple[str, Any]:
        chosen = [(f.name, getattr(self, f.name)) for f in dataclasses.fields(self) if getattr(self, f.name) is not None]
        if len(chosen) > 1:
            raise ConfigError(f"trajectory: give exactly one kind, got {[n for n, _ in chosen]}")
        return chosen[0] if chosen else ("circle", CircleConfig())

    def build(self) -> traj.Trajectory:
        name, config = self.selected()
        try:
            return config.build()
        except ValueError as err:
            raise ConfigError(f"trajectory.{name}: {err}") from None

