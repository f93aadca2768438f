"""The ``logging`` and ``visualization`` blocks: what a run records and shows."""

from dataclasses import dataclass

from tiltrotor_drake.experiments.scenarios.common import PERIOD_RULE
from tiltrotor_drake.experiments.schema import between, one_of, rules

#: Most samples one logger may hold (duration / logging period): with ≈ 150 logged
#: columns this bounds the loggers' memory to ≈ 1.2 GB.
MAX_LOG_SAMPLES = 1_000_000


@rules(period=PERIOD_RULE)
@dataclass
class LoggingConfig:
    """Logging: ``period`` [s] of the time series (default: the controller's sample time)."""

    period: float | None = None


@rules(trail_length=between(1, 100_000), camera=one_of(("fixed", "chase")))
@dataclass
class VisualizationConfig:
    """Meshcat options: show the vehicle, the reference path, the load trail, the MPC prediction.

    camera: ``fixed`` (looks at the bounding box of the reference and the start) or
    ``chase`` (follows the vehicle in a live view; recordings keep the framing camera).
    """

    meshcat: bool = False
    record: bool = False
    show_prediction: bool = True
    trail_length: int = 400
    camera: str = "fixed"

