"""The ``link`` block: the onboard radio link (loss, latency, timeout)."""

from dataclasses import dataclass

from tiltrotor_drake.experiments.scenarios.common import PERIOD_RULE
from tiltrotor_drake.experiments.schema import NONNEGATIVE, Rule, between, one_of, rules
from tiltrotor_drake.sensing.link import LinkDirection, LinkLossModel


@rules(directions=one_of(LinkDirection), period=PERIOD_RULE, loss_probability=between(0.0, 1.0, high_open=True),
       loss_model=one_of(LinkLossModel), burst_length=Rule(low=1.0, note="packets"), latency=NONNEGATIVE,
       jitter=NONNEGATIVE, timeout=NONNEGATIVE)
@dataclass
class LinkConfig:
    """The onboard link (MultiWii, Section 6.3; off by default).

    directions: ``both``, ``control`` (controller → plant) or ``sensors`` (estimate →
    controller). period [s] (default: the controller's sample time). loss_probability
    in [0, 1); loss_model ``bernoulli`` or ``gilbert_elliott`` with burst_length
    [packets]; latency and jitter [s] (delay = latency + jitter·U(0, 1)); timeout [s]
    (3 ms): a packet not received within it is a timeout and the last value is held.
    """

    enabled: bool = False
    directions: str = "both"
    period: float | None = None
    loss_probability: float = 0.0
    loss_model: str = "bernoulli"
    burst_length: float = 1.0
    latency: float = 0.0
    jitter: float = 0.0
    timeout: float = 0.003

