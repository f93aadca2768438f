"""What several scenario blocks share: the shortest sampling period, its rule, choices by name."""

import enum

from tiltrotor_drake.errors import ConfigError
from tiltrotor_drake.experiments.schema import Rule

#: Shortest period [s] of anything sampled in a scenario (logging, link; sensors and the
#: estimator run at most at 1 / MIN_PERIOD Hz).
MIN_PERIOD = 1e-4

#: Rule of a period [s] (logging, link).
PERIOD_RULE = Rule(low=MIN_PERIOD, note=f"the shortest period is MIN_PERIOD = {MIN_PERIOD:g} s")


def parse_enum(enum_type: type[enum.Enum], value: str, where: str) -> enum.Enum:
    """The member of ``enum_type`` whose value ``value`` names (case and ``-``/``_`` free); else a ConfigError."""
    key = str(value).strip().lower().replace("-", "_")
    for member in enum_type:
        if member.value == key:
            return member
    choices = ", ".join(m.value for m in enum_type)
    raise ConfigError(f"{where}: unknown value {value!r} (choose one of: {choices})")


def check(ok: bool, where: str, message: str) -> None:
    """Raise ``ConfigError("where: message")`` unless ``ok``."""
    if not ok:
        raise ConfigError(f"{where}: {message}")
