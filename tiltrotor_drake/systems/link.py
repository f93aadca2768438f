"""A lossy, late packet link as a Drake system (the MultiWii link of Section 6.3).

The packet model is in :mod:`tiltrotor_drake.sensing.link`. One packet is sent per period
(offset 0). A received packet's payload is output from its arrival time on; otherwise
the output holds the last valid value. The output is direct feedthrough: at a send
instant the packet of that instant is already accounted for (its fate is a
deterministic function of the seed and the packet index), so a link with no loss and
no latency is transparent — its output equals its input at every sample instant.

Two payload captures:

* ``Capture.AT_SEND`` (sensors → controller): the payload is the input at the send
  instant (the measurement or estimate then);
* ``Capture.HELD`` (controller → plant): the input is a zero-order hold updated at the
  same instants (the controller's command), and the payload is the value it holds from
  that instant on — what the controller sends right after computing it.
"""

from __future__ import annotations

import enum

import numpy as np
from numpy.typing import NDArray
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from tiltrotor_drake.sensing.link import LinkSettings, packet_fate

#: Names of the ``counters`` output.
COUNTER_NAMES: tuple[str, ...] = ("sent", "received", "lost", "timeouts")


class Capture(enum.Enum):
    """When a packet's payload is read (see the module docstring)."""

    AT_SEND = "at_send"
    HELD = "held"


class LinkSystem(LeafSystem):
    """A packet link of ``size`` values with loss, latency, jitter, timeout and last-value hold.

    Inputs
    ------
    input : size
        What the sender sends (any units).

    Outputs
    -------
    output : size
        The payload of the last packet received by now, or ``initial`` before any.
    counters : 4
        Packets sent, received in time, lost, and timeouts (lost or later than the
        timeout), counted at the send instants (:data:`COUNTER_NAMES`).

    State
    -----
    Discrete, updated every ``settings.period`` s: [held value (size), payload in
    flight (size), next packet index, in-flight received flag, in-flight delay [s],
    in-flight send time [s], Gilbert–Elliott bad flag, the 4 counters].

    Parameters
    ----------
    size : int. settings : :class:`~tiltrotor_drake.sensing.link.LinkSettings`.
    initial : the held value before the first packet (size). capture : :class:`Capture`.
    seed, stream : noise seed and stream id (two links of one run use different streams).
    """

    def __init__(
        self, size: int, settings: LinkSettings, initial: NDArray[np.float64] | None = None,
        capture: Capture = Capture.AT_SEND, seed: int = 0, stream: int = 0,
    ) -> None:
        super().__init__()
        if size < 1:
            raise ValueError(f"size: must be >= 1, got {size}")
        if not isinstance(capture, Capture):
            raise ValueError(f"capture: must be a Capture, got {capture!r}")
        self.settings, self.capture, self.seed, self.stream = settings, capture, int(seed), int(stream)
        self._n = size
        init = np.zeros(size) if initial is None else np.asarray(initial, dtype=float)
        if init.shape != (size,):
            raise ValueError(f"initial: must have {size} entries, got shape {init.shape}")
        n = size
        self._held, self._flight = slice(0, n), slice(n, 2 * n)
        self._k, self._ok, self._delay, self._sent_at, self._bad = 2 * n, 2 * n + 1, 2 * n + 2, 2 * n + 3, 2 * n + 4
        self._counters = slice(2 * n + 5, 2 * n + 9)
        state = np.zeros(2 * n + 9)
        state[self._held] = init
        state[self._flight] = init
        self._index = self.DeclareDiscreteState(BasicVector(state))
        self._input = self.DeclareVectorInputPort(name="input", size=size)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=settings.period, offset_sec=0.0, update=self._update)
        self._output = self.DeclareVectorOutputPort(name="output", size=size, calc=self._calc_output)
        self._counter_port = self.DeclareVectorOutputPort(
            name="counters", size=len(COUNTER_NAMES), calc=self._calc_counters,
            prerequisites_of_calc={self.xd_ticket()})

    def get_link_input_port(self):
        return self._input

    def _advance(self, s: NDArray[np.float64], u: NDArray[np.float64], time: float) -> NDArray[np.float64]:
        """The state after the send instant ``time`` (packet index s[k])."""
        s = s.copy()
        if s[self._ok] > 0.5:
            s[self._held] = s[self._flight] if self.capture is Capture.AT_SEND else u
        k = int(s[self._k])
        fate = packet_fate(self.settings, self.seed, self.stream, k, bool(s[self._bad] > 0.5))
        s[self._ok] = 1.0 if fate.received else 0.0
        s[self._delay] = fate.delay
        s[self._sent_at] = time
        s[self._bad] = 1.0 if fate.bad else 0.0
        s[self._flight] = u
        s[self._k] = k + 1
        c = s[self._counters]
        c += [1.0, float(fate.received), float(fate.lost), float(not fate.received)]
        s[self._counters] = c
        return s

    def _due(self, s: NDArray[np.float64], time: float) -> bool:
        return s[self._k] * self.settings.period <= time + 1e-9

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        s = context.get_discrete_state(self._index).get_value()
        t = context.get_time()
        if self._due(s, t):
            discrete_state.get_mutable_vector(self._index).SetFromVector(self._advance(s, self._input.Eval(context), t))

    def _calc_output(self, context: Context, output: BasicVector) -> None:
        s = context.get_discrete_state(self._index).get_value()
        t = context.get_time()
        u = self._input.Eval(context)
        if self._due(s, t):
            s = self._advance(s, u, t)
        if s[self._ok] > 0.5 and t >= s[self._sent_at] + s[self._delay] - 1e-12:
            output.SetFromVector(s[self._flight] if self.capture is Capture.AT_SEND else u)
        else:
            output.SetFromVector(s[self._held])

    def _calc_counters(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(context.get_discrete_state(self._index).get_value()[self._counters])
