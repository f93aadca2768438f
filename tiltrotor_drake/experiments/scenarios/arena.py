"""The ``arena`` block: the box the vehicle's position must stay in (Table 3), and the reference's check against it."""

import math
from dataclasses import dataclass, field

import numpy as np

from tiltrotor_drake.control.constraints import Arena
from tiltrotor_drake.errors import ConfigError
from tiltrotor_drake.experiments.schema import interval, rules
from tiltrotor_drake.model.trajectories import Trajectory, evaluate_many

_TABLE_3 = Arena()
_SIDE = interval(note="-.inf / .inf: that side open")

#: Spacing [s] of the reference samples :meth:`ArenaConfig.check_reference` takes (with the segment ends).
ARENA_CHECK_STEP = 0.01
#: Most samples the check takes over a run (a longer run is sampled more sparsely, evenly).
MAX_ARENA_SAMPLES = 200_001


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

    def check_reference(self, trajectory: Trajectory, duration: float) -> None:
        """Refuse a reference position that leaves this box during ``[0, duration]`` [s].

        The reference is sampled every :data:`ARENA_CHECK_STEP` (at most :data:`MAX_ARENA_SAMPLES`
        samples) and at its segment ends (``knot_times``, waypoints). Raises one
        :class:`~tiltrotor_drake.errors.ConfigError` naming the axis with the largest excursion,
        the time of it and the bound it crosses.
        """
        n = min(MAX_ARENA_SAMPLES, int(math.ceil(duration / ARENA_CHECK_STEP)) + 1)
        knots = [k for k in getattr(trajectory, "knot_times", ()) if 0.0 <= k <= duration]
        times = np.union1d(np.linspace(0.0, duration, max(n, 2)), knots)
        position = evaluate_many(trajectory, times).position
        worst = None
        for i, axis in enumerate("xyz"):
            lower, upper = getattr(self, axis)
            for excess, side, bound in ((position[:, i] - upper, "above", upper), (lower - position[:, i], "below", lower)):
                k = int(np.argmax(excess))
                if excess[k] > 1e-9 and (worst is None or excess[k] > worst[0]):
                    worst = (excess[k], axis, side, bound, position[k, i], times[k])
        if worst is not None:
            _, axis, side, bound, value, t = worst
            move = "raise" if side == "above" else "lower"
            raise ConfigError(f"arena.{axis}: the reference reaches {axis} = {value:.2f} m at t = {t:.2f} s, {side} "
                              f"the arena's {bound:.2f} m ({move} arena.{axis} or move the trajectory)")
