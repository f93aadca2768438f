"""The error a user's input raises, and argparse that reports it in one line.

:class:`ConfigError` (a ``ValueError``) is what every check of user input raises — a
scenario or sweep file, a ``--set``, a path, ``--out``, a worker count, a design that
does not exist at the chosen settings — with a one-line message naming the file and
line or the field. The ``tiltrotor`` command (:func:`tiltrotor_drake.cli.main`) prints
that line and exits with status 2; any other exception is a bug and is reported as one.

This module is the bottom layer: every layer may raise these errors.
"""

from __future__ import annotations

import argparse
import math
from typing import NoReturn


class ConfigError(ValueError):
    """A user's input is wrong: one line naming the file and line, or the field, or the argument."""


class UsageError(ConfigError):
    """A command-line argument is wrong."""


class DesignError(ConfigError):
    """A controller design does not exist at legal but extreme settings (the message names the setting)."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse that raises a one-line :class:`UsageError` instead of printing the usage and exiting."""

    def error(self, message: str) -> NoReturn:  # type: ignore[override]
        raise UsageError(f"{message} (see {self.prog} --help)")


# ----------------------------------------------------------------------------- argument types
def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def finite_float(text: str) -> float:
    """argparse type: a finite number."""
    value = _number(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    value = finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text!r}")
    return value


def nonnegative_float(text: str) -> float:
    """argparse type: a finite number >= 0."""
    value = finite_float(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return value


def positive_or_inf(text: str) -> float:
    """argparse type: a number > 0, or ``inf`` (no limit)."""
    value = _number(text)
    if math.isnan(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"must be positive (or inf: no limit), got {text!r}")
    return value
