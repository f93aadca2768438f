"""The ``disturbances`` block: steps (Table 4) and gusts on the generalized coordinates."""

from dataclasses import dataclass, field

from tiltrotor_drake.experiments.schema import POSITIVE, one_of, rules
from tiltrotor_drake.model.params import COORDINATE_NAMES


@rules(dof=one_of(COORDINATE_NAMES))
@dataclass
class StepDisturbance:
    """A generalized force ``value`` [N or N·m] on coordinate ``dof`` switched on at ``time`` [s] (and kept)."""

    dof: str = "x"
    value: float = 0.0
    time: float = 0.0


@rules(dof=one_of(COORDINATE_NAMES), duration=POSITIVE)
@dataclass
class Gust:
    """A (1 − cos) gust on ``dof``: peak ``value`` [N or N·m] from ``start`` [s] for ``duration`` [s]."""

    dof: str = "x"
    value: float = 0.0
    start: float = 0.0
    duration: float = 1.0


@dataclass
class DisturbanceConfig:
    """Steps (Table 4) and gusts on the generalized coordinates [N or N·m]."""

    steps: list[StepDisturbance] = field(default_factory=list)
    gusts: list[Gust] = field(default_factory=list)


def table_4_steps() -> list[StepDisturbance]:
    """Table 4 of the dissertation (steps that switch on and stay on)."""
    rows = [("x", 1.0, 15.0), ("y", 1.0, 25.0), ("z", 2.0, 50.0), ("phi", 0.2, 30.0), ("theta", 0.2, 35.0),
            ("psi", 0.2, 40.0), ("alpha_r", 0.1, 45.0), ("alpha_l", 0.2, 60.0), ("gamma_1", 0.1, 65.0),
            ("gamma_2", 0.1, 75.0)]
    return [StepDisturbance(d, v, t) for d, v, t in rows]

