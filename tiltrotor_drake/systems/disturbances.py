"""Disturbance sources: step generalized forces on the plant's ``disturbance`` input (Table 4)."""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pydrake.systems.framework import BasicVector, LeafSystem

from tiltrotor_drake.model import dynamics
from tiltrotor_drake.model.params import COORDINATE_NAMES


@dataclass(frozen=True)
class DisturbanceStep:
    """A step of ``value`` on generalized coordinate ``coordinate`` switching on at ``time`` and staying on.

    Attributes
    ----------
    coordinate : one of :data:`~tiltrotor_drake.model.params.COORDINATE_NAMES` (x, y, z, phi, …, gamma_2).
    time : switch-on time [s].
    value : generalized force [N on x, y, z; N·m on the angles].
    """

    coordinate: str
    time: float
    value: float

    def __post_init__(self) -> None:
        if self.coordinate not in COORDINATE_NAMES:
            raise ValueError(f"DisturbanceStep.coordinate must be one of {COORDINATE_NAMES}, got {self.coordinate!r}")
        if not math.isfinite(self.time):
            raise ValueError(f"DisturbanceStep.time must be finite, got {self.time}")
        if not math.isfinite(self.value):
            raise ValueError(f"DisturbanceStep.value must be finite, got {self.value}")

    @property
    def index(self) -> int:
        return COORDINATE_NAMES.index(self.coordinate)


#: Table 4 of the dissertation (steps accumulate).
TABLE_4: tuple[DisturbanceStep, ...] = (
    DisturbanceStep("x", 15.0, 1.0),
    DisturbanceStep("y", 25.0, 1.0),
    DisturbanceStep("z", 50.0, 2.0),
    DisturbanceStep("phi", 30.0, 0.2),
    DisturbanceStep("theta", 35.0, 0.2),
    DisturbanceStep("psi", 40.0, 0.2),
    DisturbanceStep("alpha_r", 45.0, 0.1),
    DisturbanceStep("alpha_l", 60.0, 0.2),
    DisturbanceStep("gamma_1", 65.0, 0.1),
    DisturbanceStep("gamma_2", 75.0, 0.1),
)


def step_disturbance(steps: Sequence[DisturbanceStep], t: float) -> NDArray[np.float64]:
    """F_ext(t) (10): the sum of the steps that have switched on at or before ``t`` [s]."""
    out = np.zeros(dynamics.NQ)
    for s in steps:
        if t >= s.time:
            out[s.index] += s.value
    return out


@dataclass(frozen=True)
class WindGust:
    """A (1 − cos) gust on ``coordinate``: F(t) = ½·peak·(1 − cos(2π(t − start)/duration)) on [start, start + duration].

    Attributes
    ----------
    coordinate : one of :data:`~tiltrotor_drake.model.params.COORDINATE_NAMES`.
    start : onset [s]. duration : length [s] (> 0). peak : largest value [N or N·m].
    """

    coordinate: str
    start: float
    duration: float
    peak: float

    def __post_init__(self) -> None:
        if self.coordinate not in COORDINATE_NAMES:
            raise ValueError(f"WindGust.coordinate must be one of {COORDINATE_NAMES}, got {self.coordinate!r}")
        for name in ("start", "peak"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"WindGust.{name} must be finite, got {getattr(self, name)}")
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"WindGust.duration must be positive, got {self.duration}")

    @property
    def index(self) -> int:
        return COORDINATE_NAMES.index(self.coordinate)

    def value(self, t: float) -> float:
        """The gust's generalized force at time ``t`` [s]."""
        s = (t - self.start) / self.duration
        if s <= 0.0 or s >= 1.0:
            return 0.0
        return 0.5 * self.peak * (1.0 - math.cos(2.0 * math.pi * s))


#: Period of the once-only switch events (their offset is the switch time) [s]: never again.
_ONCE = 1e12


class DisturbanceSource(LeafSystem):
    """Accumulating steps (Table 4) plus (1 − cos) wind gusts on the generalized coordinates.

    Inputs
    ------
    None.

    Outputs
    -------
    disturbance : 10
        F_ext in the coordinate order of (2.1) [N on x, y, z; N·m on the angles].

    State
    -----
    None (a function of time), or with ``event_driven`` a discrete state (10) holding
    the steps' sum, set by an event at each switch time.

    Parameters
    ----------
    steps : sequence of :class:`DisturbanceStep`.
    gusts : sequence of :class:`WindGust`.
    event_driven : bool
        Switch the steps by discrete events at their known times instead of evaluating a
        function of time. The integrator then ends a step exactly at each switch and never
        samples the new value inside the step before it (a function of time is seen by the
        last stage of that step, an error of order ΔF·h that a fixed-step integrator does
        not control). The steps-only output is then the state itself (no Python per
        evaluation). A context whose time is set by hand holds the value of its last
        event (the initialization event sets it from the time).
    """

    def __init__(self, steps: Sequence[DisturbanceStep] = (), gusts: Sequence[WindGust] = (),
                 event_driven: bool = False) -> None:
        super().__init__()
        self.steps, self.gusts = tuple(steps), tuple(gusts)
        for s in self.steps:
            if not isinstance(s, DisturbanceStep):
                raise ValueError(f"steps must be DisturbanceStep objects, got {type(s).__name__}")
        for g in self.gusts:
            if not isinstance(g, WindGust):
                raise ValueError(f"gusts must be WindGust objects, got {type(g).__name__}")
        if not isinstance(event_driven, bool):
            raise ValueError(f"event_driven must be a bool, got {event_driven!r}")
        self.event_driven = event_driven
        # The steps' sum is piecewise constant: one row per switch time (same sums as step_disturbance).
        self._switch_times = sorted({s.time for s in self.steps})
        self._table = np.array([np.zeros(dynamics.NQ)] + [step_disturbance(self.steps, t) for t in self._switch_times])
        self._table.setflags(write=False)
        if not event_driven:
            self._output = self.DeclareVectorOutputPort(
                name="disturbance", size=dynamics.NQ, calc=self._calc, prerequisites_of_calc={self.time_ticket()}
            )
            return
        self._state = self.DeclareDiscreteState(self._table[bisect.bisect_right(self._switch_times, 0.0)].copy())
        self.DeclareInitializationDiscreteUpdateEvent(self._switch)
        for t in self._switch_times:
            if t > 0.0:
                self.DeclarePeriodicDiscreteUpdateEvent(period_sec=_ONCE, offset_sec=t, update=self._switch)
        if not self.gusts:
            self._output = self.DeclareStateOutputPort("disturbance", self._state)
        else:
            self._output = self.DeclareVectorOutputPort(
                name="disturbance", size=dynamics.NQ, calc=self._calc_state_and_gusts,
                prerequisites_of_calc={self.time_ticket(), self.discrete_state_ticket(self._state)},
            )

    def get_disturbance_output_port(self):
        return self._output

    def steps_at(self, t: float) -> NDArray[np.float64]:
        """The steps' sum at time ``t`` [s] (= :func:`step_disturbance`, by table look-up)."""
        return self._table[bisect.bisect_right(self._switch_times, t)].copy()

    def disturbance(self, t: float) -> NDArray[np.float64]:
        """F_ext(t) (10)."""
        out = self.steps_at(t)
        for g in self.gusts:
            out[g.index] += g.value(t)
        return out

    def _calc(self, context, output: BasicVector) -> None:
        output.SetFromVector(self.disturbance(context.get_time()))

    def _switch(self, context, discrete_state) -> None:
        discrete_state.get_mutable_vector(self._state).SetFromVector(
            self._table[bisect.bisect_right(self._switch_times, context.get_time())])

    def _calc_state_and_gusts(self, context, output: BasicVector) -> None:
        out = np.array(context.get_discrete_state(self._state).get_value())
        t = context.get_time()
        for g in self.gusts:
            out[g.index] += g.value(t)
        output.SetFromVector(out)


class StepDisturbanceSource(DisturbanceSource):
    """A :class:`DisturbanceSource` of accumulating steps only (default: :data:`TABLE_4`); same ports."""

    def __init__(self, steps: Sequence[DisturbanceStep] = TABLE_4) -> None:
        super().__init__(steps, ())
