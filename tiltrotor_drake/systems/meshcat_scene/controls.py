"""Live controls of a flying run: Meshcat sliders that push the vehicle and turn the reference heading
(:class:`HeadingOffset`), and the names of the run's buttons."""


from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.geometry import (
    Meshcat,
)
from pydrake.systems.framework import Context, DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.primitives import Adder

from tiltrotor_drake.model.trajectories import Trajectory, TrajectorySamples, evaluate_many


class HeadingOffset:
    """A reference trajectory with an adjustable heading: yaw = base yaw + offset(t).

    :meth:`Retarget` (called by :class:`LiveControls` when the heading slider moves)
    schedules a ramp from the current offset to a new one at ``rate`` [rad/s]: the
    reference yaw and yaw rate stay consistent for the controllers (the MPCs evaluate the
    trajectory over their horizon too); the ramp's corners are not smoothed (the yaw
    acceleration is the base's). Positions are the base's. The ramps are kept in this
    object, outside any Context (they come from a person at the sliders): simulating the
    same diagram again replays them.
    """

    def __init__(self, base: Trajectory, rate: float = 0.5) -> None:
        if not hasattr(base, "evaluate"):
            raise ValueError(f"base must have evaluate(t), got {type(base).__name__}")
        if not (math.isfinite(rate) and rate > 0.0):
            raise ValueError(f"HeadingOffset.rate must be positive, got {rate}")
        self.base = base
        self.rate = float(rate)
        self._ramps: list[tuple[float, float, float]] = []  # (start time, start offset, end offset)

    def offset(self, t: float) -> tuple[float, float]:
        """The heading offset [rad] and its rate [rad/s] at time ``t`` [s]."""
        value, rate = 0.0, 0.0
        for t0, a, b in self._ramps:
            if t < t0:
                break
            span = abs(b - a) / self.rate
            if t >= t0 + span:
                value, rate = b, 0.0
            else:
                value, rate = a + math.copysign(self.rate, b - a) * (t - t0), math.copysign(self.rate, b - a)
        return value, rate

    def Retarget(self, t: float, target: float) -> None:
        """From time ``t`` [s] on, move the offset towards ``target`` [rad]."""
        if not math.isfinite(target):
            raise ValueError(f"heading offset must be finite, got {target}")
        self._ramps = [r for r in self._ramps if r[0] <= t]
        self._ramps.append((float(t), self.offset(t)[0], float(target)))

    def evaluate(self, t: float):
        sample = self.base.evaluate(t)
        value, rate = self.offset(t)
        return dataclasses.replace(sample, yaw=sample.yaw + value, yaw_rate=sample.yaw_rate + rate)

    def evaluate_many(self, times) -> TrajectorySamples:
        """:meth:`evaluate` at each of ``times`` [s] (defined here: ``__getattr__`` would hand out the base's, without the offset)."""
        base = evaluate_many(self.base, times)
        offsets = np.array([self.offset(float(t)) for t in np.asarray(times, dtype=float)]).reshape(-1, 2)
        return dataclasses.replace(base, yaw=base.yaw + offsets[:, 0], yaw_rate=base.yaw_rate + offsets[:, 1])

    def __getattr__(self, name):  # period, duration, … of the base trajectory
        if name == "base":  # not set yet (a copy being made): no recursion
            raise AttributeError(name)
        return getattr(self.base, name)


#: Slider name → (coordinate index in q, range [N or N·m], step).
PUSH_SLIDERS: dict[str, tuple[int, float, float]] = {
    "push x [N]": (0, 3.0, 0.1),
    "push y [N]": (1, 3.0, 0.1),
    "push z [N]": (2, 5.0, 0.1),
    "push load γ1 [N·m]": (8, 0.3, 0.01),
    "push load γ2 [N·m]": (9, 0.3, 0.01),
}
HEADING_SLIDER = "reference heading offset [rad]"
#: Range of the heading slider [rad]: ±π (every controller flies any heading in the reference's
#: heading frame; a 1 rad and a π rad ramp on the Chapter 5 circle are tracked like ψ_r = 0).
HEADING_LIMIT: float = math.pi
PAUSE_BUTTON = "pause / resume (space)"
RECORD_BUTTON = "record: stop and save / restart (R)"
REPLAY_BUTTON = "replay the recording"


class LiveControls(LeafSystem):
    """Meshcat sliders that push the vehicle and turn the reference heading while a run flies.

    Adds the sliders of :data:`PUSH_SLIDERS` (a generalized force on x, y, z and the load
    angles) and :data:`HEADING_SLIDER` to the Meshcat controls panel, reads them every
    ``period`` and holds the values in its state.

    Inputs
    ------
    None.

    Outputs
    -------
    generalized_force : 10
        The pushes on the generalized coordinates [N, N·m] (order of (2.53)); add it to
        the plant's ``disturbance`` input.

    State
    -----
    Discrete: the 10 generalized forces and the heading offset [rad] last read.

    Parameters
    ----------
    meshcat : Meshcat
        The viewer (sliders are added at construction; :meth:`Remove` deletes them).
    heading : HeadingOffset or None
        The reference whose heading the slider moves (None: no heading slider).
    period : float
        How often the sliders are read [s].
    """

    def __init__(self, meshcat: Meshcat, heading: HeadingOffset | None = None, period: float = 0.05) -> None:
        super().__init__()
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f"LiveControls.period must be positive, got {period}")
        self._meshcat = meshcat
        self.heading = heading
        names = set(meshcat.GetSliderNames())
        for name, (_, limit, step) in PUSH_SLIDERS.items():
            if name in names:
                meshcat.DeleteSlider(name)
            meshcat.AddSlider(name, -limit, limit, step, 0.0)
        if heading is not None:
            if HEADING_SLIDER in names:
                meshcat.DeleteSlider(HEADING_SLIDER)
            meshcat.AddSlider(HEADING_SLIDER, -HEADING_LIMIT, HEADING_LIMIT, 0.05, 0.0)
        self._state = self.DeclareDiscreteState(11)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=period, offset_sec=0.0, update=self._Read)
        self.DeclareVectorOutputPort("generalized_force", 10, self._Output, prerequisites_of_calc={self.xd_ticket()})

    def _Read(self, context: Context, discrete_state) -> None:
        x = np.array(context.get_discrete_state(self._state).get_value())
        for name, (i, _, _) in PUSH_SLIDERS.items():
            x[i] = self._meshcat.GetSliderValue(name)
        if self.heading is not None:
            target = self._meshcat.GetSliderValue(HEADING_SLIDER)
            if target != x[10]:
                self.heading.Retarget(context.get_time(), target)
                x[10] = target
        discrete_state.get_mutable_vector(self._state).SetFromVector(x)

    def _Output(self, context: Context, output) -> None:
        output.SetFromVector(context.get_discrete_state(self._state).get_value()[:10])

    def Remove(self) -> None:
        """Delete the sliders from the controls panel."""
        names = set(self._meshcat.GetSliderNames())
        for name in [*PUSH_SLIDERS, HEADING_SLIDER]:
            if name in names:
                self._meshcat.DeleteSlider(name)


def AddLiveControls(builder: DiagramBuilder, meshcat: Meshcat, heading: HeadingOffset | None,
                    disturbance: OutputPort | None) -> tuple[LiveControls, OutputPort]:
    """Add :class:`LiveControls`; return it and the port of ``disturbance`` + the pushes (or the pushes alone).

    Connect the returned port to the plant's ``disturbance`` input instead of ``disturbance``.
    """
    controls = builder.AddNamedSystem("live_controls", LiveControls(meshcat, heading))
    if disturbance is None:
        return controls, controls.get_output_port()
    adder = builder.AddNamedSystem("disturbance_plus_pushes", Adder(2, 10))
    builder.Connect(disturbance, adder.get_input_port(0))
    builder.Connect(controls.get_output_port(), adder.get_input_port(1))
    return controls, adder.get_output_port()
