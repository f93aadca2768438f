"""Packet-link model (plain math; the Drake system is ``systems/link.py``).

The MultiWii serial link of Section 6.3 exchanges one packet per period; a packet that
does not arrive within the timeout (3 ms) is a timeout, and the receiver keeps the last
valid value. Here each packet k independently draws, from a generator seeded with
(seed, stream, k), whether it is lost and how late it is:

* loss: ``BERNOULLI`` (each packet lost with probability p) or ``GILBERT_ELLIOTT``
  (a two-state Markov chain, good → no loss, bad → loss, with stationary loss rate p
  and mean burst length L packets: P(bad→good) = 1/L, P(good→bad) = p / (L (1 − p)));
* delay: latency + jitter·U(0, 1) [s]; a packet later than the timeout is a timeout.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from tiltrotor_drake.sensing.sensors import with_high_seed_bits


class LossModel(enum.Enum):
    """How packets are lost."""

    BERNOULLI = "bernoulli"
    GILBERT_ELLIOTT = "gilbert_elliott"


@dataclass(frozen=True)
class LinkSettings:
    """One direction of the link.

    period [s]: one packet per period (offset 0). loss_probability: stationary loss
    rate p in [0, 1). loss_model: Bernoulli or Gilbert–Elliott; burst_length [packets]
    (≥ 1, Gilbert–Elliott only). latency [s], jitter [s]: delay = latency + jitter·U(0, 1).
    timeout [s]: a packet not received within it counts as a timeout (< period).
    """

    period: float = 0.012
    loss_probability: float = 0.0
    loss_model: LossModel = LossModel.BERNOULLI
    burst_length: float = 1.0
    latency: float = 0.0
    jitter: float = 0.0
    timeout: float = 0.003

    def __post_init__(self) -> None:
        if not (self.period > 0 and math.isfinite(self.period)):
            raise ValueError(f"period: must be positive, got {self.period}")
        if not 0.0 <= self.loss_probability < 1.0:
            raise ValueError(f"loss_probability: must be in [0, 1), got {self.loss_probability}")
        if not isinstance(self.loss_model, LossModel):
            raise ValueError(f"loss_model: must be a LossModel, got {self.loss_model!r}")
        if not self.burst_length >= 1.0:
            raise ValueError(f"burst_length: must be >= 1 packet, got {self.burst_length}")
        if not (self.latency >= 0 and self.jitter >= 0):
            raise ValueError(f"latency, jitter: must be >= 0, got {self.latency}, {self.jitter}")
        if not 0.0 <= self.timeout < self.period:
            raise ValueError(f"timeout: must be in [0, period={self.period}), got {self.timeout}")

    def transition_probabilities(self) -> tuple[float, float]:
        """(P(good→bad), P(bad→good)) of the Gilbert–Elliott chain."""
        p, L = self.loss_probability, self.burst_length
        return p / (L * (1.0 - p)), 1.0 / L


@dataclass(frozen=True)
class PacketFate:
    """What happens to one packet: lost, delay [s], received in time, chain state after it."""

    lost: bool
    delay: float
    received: bool
    bad: bool


def packet_fate(settings: LinkSettings, seed: int, stream: int, k: int, bad: bool) -> PacketFate:
    """The fate of packet k given the chain state after packet k − 1 (``bad``)."""
    draw = np.random.default_rng(with_high_seed_bits([int(seed) & 0xFFFFFFFF, 100 + int(stream), int(k)], seed)).random(3)
    if settings.loss_model is LossModel.GILBERT_ELLIOTT:
        to_bad, to_good = settings.transition_probabilities()
        bad = bool(draw[0] < to_bad) if not bad else not bool(draw[0] < to_good)
        lost = bad
    else:
        lost = bool(draw[0] < settings.loss_probability)
    delay = settings.latency + settings.jitter * float(draw[1])
    received = (not lost) and delay <= settings.timeout
    return PacketFate(lost, delay, received, bad)


# ----------------------------------------------------------------------------- scenario choices
class LinkDirection(enum.Enum):
    """Which directions of the onboard link are lossy."""

    BOTH = "both"
    CONTROL = "control"
    SENSORS = "sensors"


class LinkLossModel(enum.Enum):
    """Packet loss model of the link (the scenario's ``link.loss_model``; see :class:`LossModel`)."""

    BERNOULLI = "bernoulli"
    GILBERT_ELLIOTT = "gilbert_elliott"
