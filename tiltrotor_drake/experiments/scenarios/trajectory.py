"""The ``trajectory`` block: exactly one reference kind (circle, hover, helix, figure eight, waypoints).

Heading: the circle, helix, figure eight and waypoints take ``face_velocity: true`` (ψ along the
horizontal velocity, unwrapped) with an optional constant ``yaw_offset`` [rad]; otherwise the
heading is the constant ``yaw`` (or the waypoints' ``yaws``). ``fly_through: true`` makes the
waypoints one spline through the points that stops only at the first and last.
"""

import dataclasses
import re
from dataclasses import dataclass, field
from typing import Any

from tiltrotor_drake.errors import ConfigError
from tiltrotor_drake.experiments.schema import POSITIVE, one_of, rules, vector
from tiltrotor_drake.model import trajectories as traj
from tiltrotor_drake.model.equilibrium import REFERENCE_KINDS


@rules(radius=POSITIVE, period=POSITIVE, center=vector(2))
@dataclass
class CircleConfig:
    """The circle of (5.1–5.2): radius [m], period [s], center [m], z0 and z_amplitude [m], yaw [rad];
    or ``face_velocity`` with ``yaw_offset`` [rad]."""

    radius: float = 3.0
    period: float = 100.0
    center: list[float] = field(default_factory=lambda: [0.0, 0.0])
    z0: float = 3.0
    z_amplitude: float = 2.0
    yaw: float = 0.0
    face_velocity: bool = False
    yaw_offset: float = 0.0

    def build(self) -> traj.Circle:
        return traj.Circle(self.radius, self.period, tuple(self.center), self.z0, self.z_amplitude, self.yaw,
                           self.face_velocity, self.yaw_offset)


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
    """Helix: radius [m], period [s], center [m], z0 [m], climb_rate [m/s], face_velocity with yaw_offset [rad]."""

    radius: float = 1.5
    period: float = 30.0
    center: list[float] = field(default_factory=lambda: [0.0, 0.0])
    z0: float = 1.0
    climb_rate: float = 0.05
    face_velocity: bool = False
    yaw_offset: float = 0.0

    def build(self) -> traj.Helix:
        return traj.Helix(self.radius, self.period, tuple(self.center), self.z0, self.climb_rate, self.face_velocity,
                          self.yaw_offset)


@rules(a=POSITIVE, b=POSITIVE, period=POSITIVE, center=vector(2))
@dataclass
class LemniscateConfig:
    """Figure eight: half-widths a, b [m], period [s], center [m], height z [m], yaw [rad]; or
    ``face_velocity`` with ``yaw_offset`` [rad]."""

    a: float = 2.0
    b: float = 1.5
    period: float = 40.0
    center: list[float] = field(default_factory=lambda: [0.0, 0.0])
    z: float = 2.0
    yaw: float = 0.0
    face_velocity: bool = False
    yaw_offset: float = 0.0

    def build(self) -> traj.Lemniscate:
        return traj.Lemniscate(self.a, self.b, self.period, tuple(self.center), self.z, self.yaw,
                               self.face_velocity, self.yaw_offset)


@rules(points=vector(item=vector(3), min_length=2), durations=vector(item=POSITIVE, min_length=1))
@dataclass
class WaypointsConfig:
    """Minimum-jerk segments through ``points`` [m] with ``durations`` [s] (and optional ``yaws`` [rad]);
    ``fly_through``: one spline through the points, at rest at the first and last only;
    ``face_velocity`` with ``yaw_offset`` [rad] instead of ``yaws``."""

    points: list[list[float]] = field(default_factory=lambda: [[0.0, 0.0, 1.0], [1.0, 0.0, 1.5]])
    durations: list[float] = field(default_factory=lambda: [5.0])
    yaws: list[float] | None = None
    fly_through: bool = False
    face_velocity: bool = False
    yaw_offset: float = 0.0

    def build(self) -> traj.Waypoints:
        return traj.Waypoints(
            tuple(tuple(p) for p in self.points), tuple(self.durations), None if self.yaws is None else tuple(self.yaws),
            self.fly_through, self.face_velocity, self.yaw_offset,
        )


@rules(reference=one_of(REFERENCE_KINDS))
@dataclass
class TrajectoryConfig:
    """Exactly one of the trajectory kinds (default: the circle of Chapter 5), and the reference along it.

    ``reference``: ``full_state`` (default; the attitude, rotor tilts, load angles and inputs that
    balance the trajectory's acceleration, with their rates) or ``dissertation`` ((2.60–2.61):
    those angles held at hover, as in Chapter 5).
    """

    circle: CircleConfig | None = None
    hover: HoverConfig | None = None
    helix: HelixConfig | None = None
    lemniscate: LemniscateConfig | None = None
    waypoints: WaypointsConfig | None = None
    reference: str = "full_state"

    def selected(self) -> tuple[str, Any]:
        chosen = [(f.name, getattr(self, f.name)) for f in dataclasses.fields(self)
                  if f.name != "reference" and getattr(self, f.name) is not None]
        if len(chosen) > 1:
            raise ConfigError(f"trajectory: give exactly one kind, got {[n for n, _ in chosen]}")
        return chosen[0] if chosen else ("circle", CircleConfig())

    def build(self) -> traj.Trajectory:
        name, config = self.selected()
        try:
            return config.build()
        except ValueError as err:
            message = str(err)
            named = _NAMED_FIELD.match(message)  # "Circle.yaw_offset: ..." names a field of this block
            if named:
                raise ConfigError(f"trajectory.{name}.{message[named.end():]}") from None
            raise ConfigError(f"trajectory.{name}: {message}") from None


#: A trajectory's error that names one of its fields: ``Waypoints.face_velocity: ...``.
_NAMED_FIELD = re.compile(r"^[A-Z][A-Za-z]*\.(?=\w+(\[\d+\])?: )")

