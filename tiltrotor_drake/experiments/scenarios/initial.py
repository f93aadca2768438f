"""The ``initial`` block: the initial state of the simulated vehicle."""

from dataclasses import dataclass, field

from tiltrotor_drake.experiments.scenarios.common import check
from tiltrotor_drake.experiments.schema import rules, vector


@rules(position=vector(3), load_offset=vector(2), velocity=vector(3), state=vector(20))
@dataclass
class InitialConfig:
    """Initial state.

    Either ``state`` (20 values, order of (2.53)) or ``position`` [m] with the angles at
    zero (Chapter 5) or, with ``at_equilibrium``, at the hover equilibrium; plus
    ``load_offset`` [γ₁, γ₂] added to the load angles [rad], ``velocity`` [m/s], the heading
    ``yaw`` ψ(0) [rad] and its rate ``yaw_rate`` ψ̇(0) [rad/s].
    """

    position: list[float] = field(default_factory=lambda: [3.0, 0.0, 1.0])
    at_equilibrium: bool = False
    load_offset: list[float] = field(default_factory=lambda: [0.0, 0.0])
    velocity: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    yaw: float = 0.0
    yaw_rate: float = 0.0
    state: list[float] | None = None

    def validate(self) -> None:
        """``state`` is the whole state: the heading fields cannot be given beside it."""
        if self.state is not None:
            for name, index in (("yaw", 5), ("yaw_rate", 15)):
                check(getattr(self, name) == 0.0, f"initial.{name}",
                      f"initial.state gives the whole state (its {name} is state[{index}]); set one or the other")
