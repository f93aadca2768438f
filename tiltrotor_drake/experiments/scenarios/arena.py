"""The ``arena`` block: the box the vehicle's position must stay in (Table 3)."""

from dataclasses import dataclass, field

from tiltrotor_drake.control.constraints import Arena
from tiltrotor_drake.experiments.schema import interval, rules

_TABLE_3 = Arena()
_SIDE = interval(note="-.inf / .inf: that side open")


@rules(x=_SIDE, y=_SIDE, z=_SIDE)
@dataclass
class ArenaConfig:
    """The position box, world frame [m]: each axis ``[lower, upper]`` with lower < upper.

    ``-.inf`` / ``.inf`` leave a side open. The defaults are Table 3's: x, y ∈ [−4, 4], z ∈ [0, 5.5].
    """

    x: list[float] = field(default_factory=lambda: list(_TABLE_3.x))
    y: list[float] = field(default_factory=lambda: list(_TABLE_3.y))
    z: list[float] = field(default_factory=lambda: list(_TABLE_3.z))

    def box(self) -> Arena:
        """This box as the control layer's :class:`~tiltrotor_drake.control.constraints.Arena`."""
        return Arena(tuple(self.x), tuple(self.y), tuple(self.z))
