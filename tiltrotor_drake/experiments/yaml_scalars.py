"""YAML scalars to Python values, as PyYAML's ``SafeLoader`` resolves them, plus the YAML 1.2 floats.

:func:`plain` gives the value of a plain (unquoted, untagged) scalar: null, booleans, integers
(decimal, ``0b``, ``0x``, octal, sexagesimal) and floats as in ``SafeLoader``, and also the
YAML 1.2 floats (``1e3``, ``-2E-4``) that YAML 1.1 leaves as strings. :data:`TAGGED` maps the
tags a config file may use (``!!str``, ``!!int``, ``!!float``, ``!!bool``, ``!!null``) to their
conversions. A conversion that fails raises ``ValueError`` (an integer of more decimal digits
than ``sys.get_int_max_str_digits()`` too).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from typing import Any

import yaml

#: The prefix of YAML's standard tags (``!!int`` is ``tag:yaml.org,2002:int``).
TAG = "tag:yaml.org,2002:"
_FLOAT_12 = re.compile(r"[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?$")


def _resolver_table() -> dict[str, tuple[tuple[str, re.Pattern[str]], ...]]:
    """First character → (tag, regexp) of PyYAML's SafeLoader, plus the YAML 1.2 float form."""
    table: dict[str, list[tuple[str, re.Pattern[str]]]] = {}
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items():
        for tag, regexp in resolvers:
            if tag in (TAG + "null", TAG + "bool", TAG + "int", TAG + "float"):
                table.setdefault(first, []).append((tag, regexp))
    for first in "0123456789+-.":
        table.setdefault(first, []).append((TAG + "float", _FLOAT_12))
    return {k: tuple(v) for k, v in table.items()}


_RESOLVERS = _resolver_table()
_TRUE = frozenset(("yes", "true", "on"))


def _sexagesimal(text: str, cast: Callable[[str], Any]) -> Any:
    value, base = cast("0"), 1
    for part in reversed(text.split(":")):
        value += cast(part) * base
        base *= 60
    return value


def _to_int(text: str) -> int:
    v = text.replace("_", "")
    sign = -1 if v[0] == "-" else 1
    v = v[1:] if v[0] in "+-" else v
    if v == "0":
        return 0
    if v.startswith("0b"):
        return sign * int(v[2:], 2)
    if v.startswith("0x"):
        return sign * int(v[2:], 16)
    if v[0] == "0":
        return sign * int(v, 8)
    if ":" in v:
        return sign * _sexagesimal(v, int)
    return sign * int(v)


def _to_float(text: str) -> float:
    v = text.replace("_", "").lower()
    sign = -1.0 if v[0] == "-" else 1.0
    v = v[1:] if v[0] in "+-" else v
    if v == ".inf":
        return sign * math.inf
    if v == ".nan":
        return math.nan
    if ":" in v:
        return sign * _sexagesimal(v, float)
    return sign * float(v)


_DECIMAL = re.compile(r"[-+]?(?:[0-9]+\.[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?$").match
_INTEGER = re.compile(r"[-+]?(?:0|[1-9][0-9]*)$").match


def plain(text: str) -> Any:
    """The value of a plain (unquoted, untagged) scalar."""
    if _DECIMAL(text):  # the common cases first (same values as the resolvers below)
        return float(text)
    if _INTEGER(text):
        return int(text)
    for tag, regexp in _RESOLVERS.get(text[:1], ()):
        if regexp.match(text):
            if tag == TAG + "float":
                return _to_float(text)
            if tag == TAG + "int":
                return _to_int(text)
            if tag == TAG + "bool":
                return text.lower() in _TRUE
            return None
    return text


#: Tag → conversion of the tagged scalars a config file may hold (``!!str 5``, ``!!float 1``).
TAGGED: dict[str, Callable[[str], Any]] = {
    TAG + "str": str, TAG + "int": _to_int, TAG + "float": _to_float,
    TAG + "bool": lambda t: t.lower() in _TRUE, TAG + "null": lambda t: None,
}
