"""Strict configuration input: YAML text to plain data, plain data to typed dataclasses, field rules.

Everything a user writes (a scenario or sweep file, a ``--set key=value``) passes through
here before any work starts, and every mistake becomes one :class:`ConfigError` line that
names the file and line (YAML-level mistakes) or the field (schema-level mistakes):

* :func:`parse_yaml` reads YAML from libyaml's event stream (the C parser when PyYAML has
  it) straight into dicts and lists, without recursion: duplicate keys, YAML syntax errors,
  unknown tags, nesting deeper than :data:`MAX_DEPTH`, aliases standing for more than
  :data:`MAX_ALIAS_VALUES` values, a value longer than :data:`MAX_SCALAR_CHARS`, a key
  longer than :data:`MAX_KEY_CHARS` and a control character in a string are errors with
  the line; plain scalars resolve as in PyYAML's ``SafeLoader`` plus the YAML 1.2 floats
  (``1e3``, ``-2E-4``) that YAML 1.1 leaves as strings (:mod:`.yaml_scalars`). Measured on
  a 9 MB scenario: 1.0 s CPU, against 4.4 s for ``yaml.CSafeLoader`` and ≈ 25 s for the
  pure-Python loader.
* :func:`load_yaml_file` adds the file handling: missing, a directory, larger than
  :data:`MAX_FILE_BYTES`, not UTF-8, empty or comments only. Every YAML file the toolkit
  reads (scenarios, vehicle files, sweep specifications and their base scenarios) goes
  through it.
* :func:`check_types` walks raw data against a dataclass schema (unknown keys with "did you
  mean", a field that :func:`replaced` names with what replaces it, wrong types, a null where a
  block is expected); :func:`build` then constructs the
  dataclasses directly (Drake's ``yaml_load_typed`` re-parses a dump of the data and took
  27 s on the same file).
* :func:`rules` attaches :class:`Rule` objects (range, finiteness, vector length, choices)
  to a dataclass's fields; :func:`check_rules` applies them to every field of a config
  tree, enabled or not. A float field without a rule must be finite, so a field added
  later is checked for NaN and infinity without anyone remembering to.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import pathlib
import re
import types
import typing
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import yaml
from yaml import events as _ev

from tiltrotor_drake.errors import ConfigError
from tiltrotor_drake.experiments.yaml_scalars import TAG as _Y
from tiltrotor_drake.experiments.yaml_scalars import TAGGED as _TAGGED
from tiltrotor_drake.experiments.yaml_scalars import plain as _plain

#: Deepest nesting of lists and mappings a config file may have (the schemas need 5).
MAX_DEPTH = 32
#: Largest config file [bytes] (a 10 MB scenario of waypoints loads in about a second).
MAX_FILE_BYTES = 64 * 1024 * 1024
#: Most values the aliases of one document may stand for, counted as if each alias were
#: written out (anchors and aliases are shared, but every later walk over the data expands
#: them: nine nested aliases of ten entries stand for 10**9 values).
MAX_ALIAS_VALUES = 1_000_000
#: Longest value (a string, a number) [characters]; the longest a schema needs is a description.
MAX_SCALAR_CHARS = 10_000
#: Longest mapping key [characters] (field names have fewer than 30; an unknown key is echoed in the error).
MAX_KEY_CHARS = 100


# ============================================================================ YAML → data
_LOADER = getattr(yaml, "CBaseLoader", yaml.BaseLoader)  # the C parser when PyYAML was built with libyaml
#: Characters a string may not hold (a double-quoted YAML string can write any): control characters
#: other than tab and newline (an ANSI escape rewrites the terminal that prints it).
_CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f-\x9f]").search


def _scalar(event: Any, where: str) -> Any:
    text, tag = event.value, event.tag
    if len(text) > MAX_SCALAR_CHARS or event.style == '"' and _CONTROL(text):
        _refuse_scalar(event, where)
    if tag is None or tag == "!":
        if not (event.implicit[0] and tag is None):
            return text
        try:
            return _plain(text)
        except ValueError:  # an integer of more digits than Python converts
            raise ConfigError(f"{where}:{event.start_mark.line + 1}: {_clip(text)!r} is not a number Python can hold") from None
    if tag.startswith("!!"):
        tag = _Y + tag[2:]
    cast = _TAGGED.get(tag)
    if cast is None:
        raise ConfigError(f"{where}:{event.start_mark.line + 1}: unsupported tag {_clip(event.tag)!r}")
    try:
        return cast(text)
    except ValueError:
        raise ConfigError(f"{where}:{event.start_mark.line + 1}: {_clip(text)!r} is not a valid {tag.rsplit(':', 1)[-1]}") from None


def _refuse_scalar(event: Any, where: str) -> None:
    """Raise for a value longer than :data:`MAX_SCALAR_CHARS` or a string with a control character."""
    text, line = event.value, event.start_mark.line + 1
    if len(text) > MAX_SCALAR_CHARS:
        raise ConfigError(f"{where}:{line}: a value of {len(text):,} characters, more than the "
                          f"{MAX_SCALAR_CHARS:,} a value may have")
    raise ConfigError(f"{where}:{line}: the string holds the control character {_CONTROL(text).group()!r} "
                      "(only tab and newline may appear)")


def _clip(text: str, most: int = 60) -> str:
    """``text``, or its start and ``...`` when longer than ``most`` characters (for error messages)."""
    return text if len(text) <= most else text[:most - 3] + "..."


class _Mapping:
    __slots__ = ("value", "key", "has_key", "lines", "merge")

    def __init__(self) -> None:
        self.value: dict[Any, Any] = {}
        self.key: Any = None
        self.has_key = False
        self.lines: dict[Any, int] = {}
        self.merge: list[dict[Any, Any]] = []


def parse_yaml(text: str, where: str = "<string>", lines: bool = True) -> Any:
    """One YAML document as plain dicts, lists and scalars; :class:`ConfigError` (``where:line: …``) otherwise.

    Anchors and aliases are shared references (no expansion); ``<<`` merge keys work as
    in PyYAML; a second document in the text is an error. ``lines``: put the line number
    of a syntax error after ``where`` (off for one-line texts such as a ``--set`` value).
    """
    try:
        return _parse(text, where)
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        line = f":{mark.line + 1}:{mark.column + 1}" if mark is not None and lines else ""
        problem = err.problem or err.context or "syntax error"
        if "maximum nesting depth" in problem:  # libyaml's own bound (1000 flow levels), met before this one
            raise ConfigError(f"{where}{line.rsplit(':', 1)[0]}: nested deeper than {MAX_DEPTH} levels") from None
        context = ""
        if err.context and err.problem:
            at = err.context_mark
            context = f" ({err.context}{f' at line {at.line + 1}' if at is not None and lines else ''})"
        raise ConfigError(f"{where}{line}: not valid YAML: {problem}{context}") from None
    except yaml.reader.ReaderError as err:
        line = text.count("\n", 0, err.position) + 1
        raise ConfigError(f"{where}:{line}: not valid YAML: character {err.character!r} is not allowed") from None
    except yaml.YAMLError as err:
        raise ConfigError(f"{where}: not valid YAML: {' '.join(str(err).split())}") from None


def _parse(text: str, where: str) -> Any:
    parser = _LOADER(text)
    get = parser.get_event
    get()  # stream start
    first = get()
    if isinstance(first, _ev.StreamEndEvent):
        return None
    anchors: dict[str, Any] = {}
    stack: list[Any] = []
    result: Any = None
    budget = _AliasBudget()
    scalar_event, seq_start, map_start = _ev.ScalarEvent, _ev.SequenceStartEvent, _ev.MappingStartEvent
    seq_end, map_end, alias = _ev.SequenceEndEvent, _ev.MappingEndEvent, _ev.AliasEvent
    while True:
        event = get()
        kind = type(event)
        if kind is scalar_event:  # the common event first, inline
            value = _scalar(event, where)
            if event.anchor:
                anchors[event.anchor] = value
        elif kind is seq_start or kind is map_start:
            _open(event, kind is seq_start, stack, anchors, where)
            continue
        elif kind is seq_end:
            value = stack.pop()
        elif kind is map_end:
            value = _close_mapping(stack.pop())
        elif kind is alias:
            value = _alias(event, anchors, stack, where)
            budget.spend(value, where, event)
        else:  # document end
            _end_document(get, where)
            return result
        if not stack:
            result = value
            continue
        top = stack[-1]
        if type(top) is list:
            top.append(value)
        elif top.has_key:
            _set_value(top, value, where, event)
        else:
            _set_key(top, value, where, event)


def _open(event: Any, sequence: bool, stack: list[Any], anchors: dict[str, Any], where: str) -> None:
    """Push the container a sequence or mapping start event opens (after its tag and depth checks)."""
    if event.tag not in (None, "!", _Y + "seq", _Y + "map", _Y + "omap"):
        raise ConfigError(f"{where}:{event.start_mark.line + 1}: unsupported tag {_clip(event.tag)!r}")
    if len(stack) >= MAX_DEPTH:
        raise ConfigError(f"{where}:{event.start_mark.line + 1}: nested deeper than {MAX_DEPTH} levels")
    container: Any = [] if sequence else _Mapping()
    stack.append(container)
    if event.anchor:
        anchors[event.anchor] = container if sequence else container.value


def _close_mapping(mapping: _Mapping) -> dict[Any, Any]:
    """The dict of a finished mapping, with its merge keys applied."""
    value = mapping.value
    for merged in reversed(mapping.merge):  # explicit keys win over merged ones
        for k, v in merged.items():
            value.setdefault(k, v)
    return value


def _alias(event: Any, anchors: dict[str, Any], stack: list[Any], where: str) -> Any:
    """The value an alias event refers to (shared, not copied)."""
    value = anchors.get(event.anchor, anchors)
    if value is anchors:
        raise ConfigError(f"{where}:{event.start_mark.line + 1}: unknown alias *{_clip(event.anchor)}")
    if any(value is (c if type(c) is list else c.value) for c in stack):
        raise ConfigError(f"{where}:{event.start_mark.line + 1}: alias *{_clip(event.anchor)} refers to itself")
    return value


class _AliasBudget:
    """Counts the values that the aliases of a document stand for (at most :data:`MAX_ALIAS_VALUES`)."""

    __slots__ = ("sizes", "spent")

    def __init__(self) -> None:
        self.sizes: dict[int, int] = {}  # id of a container → its number of values, aliases written out
        self.spent = 0

    def spend(self, value: Any, where: str, event: Any) -> None:
        self.spent += self._size(value)
        if self.spent > MAX_ALIAS_VALUES:
            raise ConfigError(f"{where}:{event.start_mark.line + 1}: the aliases stand for more than "
                              f"{MAX_ALIAS_VALUES:,} values; write the data without them")

    def _size(self, value: Any) -> int:
        if not isinstance(value, (list, dict)):
            return 1
        size = self.sizes.get(id(value))
        if size is None:  # a finished container (an alias cannot refer to an open one), its size fixed
            items = value.values() if isinstance(value, dict) else value
            size = self.sizes[id(value)] = 1 + sum(self._size(v) for v in items)
        return size


def _end_document(get: Callable[[], Any], where: str) -> None:
    if not isinstance(get(), _ev.StreamEndEvent):
        raise ConfigError(f"{where}: more than one YAML document (---); give one")


def _set_key(top: _Mapping, value: Any, where: str, event: Any) -> None:
    line = event.start_mark.line + 1
    if isinstance(value, (dict, list)):
        raise ConfigError(f"{where}:{line}: a key must be a plain value, not a mapping or list")
    if isinstance(value, str) and len(value) > MAX_KEY_CHARS:
        raise ConfigError(f"{where}:{line}: a key of {len(value):,} characters, more than the {MAX_KEY_CHARS} "
                          "a key may have")
    if value in top.lines:
        raise ConfigError(f"{where}:{line}: duplicate key {value!r} (first at line {top.lines[value]})")
    top.lines[value] = line
    top.key, top.has_key = value, True


def _set_value(top: _Mapping, value: Any, where: str, event: Any) -> None:
    top.has_key = False
    if top.key == "<<":
        items = value if isinstance(value, list) else [value]
        if not all(isinstance(v, dict) for v in items):
            raise ConfigError(f"{where}:{top.lines['<<']}: a merge key (<<) takes a mapping or a list of mappings")
        top.merge.extend(items)
        del top.lines["<<"]
        return
    top.value[top.key] = value


def load_yaml_file(path: str | pathlib.Path, what: str = "scenario") -> Any:
    """Read and parse one YAML file; every problem is a one-line :class:`ConfigError` naming the file."""
    path = pathlib.Path(path)
    try:
        size = path.stat().st_size if path.is_file() else 0
        if size > MAX_FILE_BYTES:
            raise ConfigError(f"{path}: {size:,} bytes, more than the {MAX_FILE_BYTES:,} a {what} file may have")
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such {what} file") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a directory, not a {what} file") from None
    except OSError as err:
        raise ConfigError(f"{path}: cannot read ({err.strerror or err})") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        line = raw.count(b"\n", 0, err.start) + 1
        raise ConfigError(f"{path}:{line}: not UTF-8 text (byte 0x{raw[err.start]:02x}); save the file as UTF-8") from None
    data = parse_yaml(text, str(path))
    if data is None:
        raise ConfigError(f"{path}:1: the file is empty (or only comments); write {{}} for all the defaults")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}:1: a {what} must be a mapping of fields, got {type(data).__name__}")
    return data


# ============================================================================ field rules
@dataclass(frozen=True)
class Rule:
    """What a value of one field may be (beyond its type).

    low, high : bounds; ``low_open`` / ``high_open`` make them strict. allow_inf : ``.inf``
    is meaningful for this field (say what it means in ``note``); NaN never is.
    length : exact number of entries of a list; min_length : at least this many.
    item : rule for each entry of a list (and of nested lists). choices : an Enum (values
    compared after lower-casing and ``-`` → ``_``) or a tuple of strings. interval : the
    list is ``[lower, upper]`` with lower < upper (checked after its entries). check : a
    function ``check(value, where)`` that raises :class:`ConfigError` (names, free text; say
    what it checks in ``note``, which the scenario reference shows).
    """

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    allow_inf: bool = False
    length: int | None = None
    min_length: int = 0
    item: Rule | None = None
    choices: type[enum.Enum] | tuple[str, ...] | None = None
    interval: bool = False
    note: str = ""
    check: Callable[[Any, str], None] | None = None

    def describe(self) -> str:
        """The range as text, e.g. ``> 0``, ``in [0, 1)``."""
        if self.low is not None and self.high is not None:
            return f"in {'(' if self.low_open else '['}{self.low:g}, {self.high:g}{')' if self.high_open else ']'}"
        if self.low == 0.0 and self.low_open:
            return "positive"
        if self.low is not None:
            return f"{'>' if self.low_open else '>='} {self.low:g}"
        if self.high is not None:
            return f"{'<' if self.high_open else '<='} {self.high:g}"
        return "finite"

    def check_number(self, value: float, where: str) -> None:
        if isinstance(value, float) and not math.isfinite(value):
            self._check_infinite(value, where)
        elif self._below(value) or self._above(value):
            raise ConfigError(f"{where}: must be {self.describe()}{f' ({self.note})' if self.note else ''}, got {value}")

    def _check_infinite(self, value: float, where: str) -> None:
        """NaN never passes; ±inf only where ``allow_inf`` (and −inf only without a lower bound)."""
        if math.isnan(value) or not self.allow_inf or (value < 0 and self.low is not None):
            extra = f" ({self.note})" if self.note and self.allow_inf else ""
            raise ConfigError(f"{where}: must be finite{' or .inf' if self.allow_inf else ''}{extra}, got {value}")

    def _below(self, value: float) -> bool:
        if self.low is None:
            return False
        return value <= self.low if self.low_open else value < self.low

    def _above(self, value: float) -> bool:
        if self.high is None:
            return False
        return value >= self.high if self.high_open else value > self.high

    def check_choice(self, value: str, where: str) -> None:
        if self.choices is None:
            return
        allowed = [m.value for m in self.choices] if isinstance(self.choices, type) else list(self.choices)
        if _normal(value) not in allowed:
            raise ConfigError(f"{where}: unknown value {_show(value)} (choose one of: {', '.join(allowed)})")

    def check_length(self, value: list[Any], where: str) -> None:
        if self.length is not None and len(value) != self.length:
            raise ConfigError(f"{where}: must have {self.length} entries, got {len(value)}")
        if len(value) < self.min_length:
            raise ConfigError(f"{where}: must have at least {self.min_length} entries, got {len(value)}")

    def check_order(self, value: list[Any], where: str) -> None:
        if self.interval and not all(a < b for a, b in zip(value, value[1:])):
            raise ConfigError(f"{where}: must be [lower, upper] with lower < upper, got {value}")


def _normal(value: str) -> str:
    return str(value).strip().lower().replace("-", "_")


FINITE = Rule()
POSITIVE = Rule(low=0.0, low_open=True)
NONNEGATIVE = Rule(low=0.0)


def between(low: float, high: float, *, low_open: bool = False, high_open: bool = False, note: str = "") -> Rule:
    return Rule(low=low, high=high, low_open=low_open, high_open=high_open, note=note)


def vector(length: int | None = None, item: Rule = FINITE, min_length: int = 0) -> Rule:
    return Rule(length=length, item=item, min_length=min_length)


def one_of(choices: type[enum.Enum] | tuple[str, ...]) -> Rule:
    return Rule(choices=choices)


def interval(note: str = "") -> Rule:
    """``[lower, upper]`` with lower < upper; ``-.inf`` / ``.inf`` leave a side open (say so in ``note``)."""
    return Rule(length=2, item=Rule(allow_inf=True, note=note), interval=True)


_RULES_ATTR = "__field_rules__"


def rules(**field_rules: Rule) -> Callable[[type], type]:
    """Class decorator: attach a :class:`Rule` to fields of a config dataclass (``@rules(radius=POSITIVE)``).

    Fields without a rule still get the defaults: a float must be finite, and so must
    every float in a list.
    """

    def attach(cls: type) -> type:
        setattr(cls, _RULES_ATTR, {**getattr(cls, _RULES_ATTR, {}), **field_rules})
        return cls

    return attach


_REPLACED_ATTR = "__replaced_fields__"


def replaced(**old_to_new: str) -> Callable[[type], type]:
    """Class decorator: fields that are gone, each with the path (relative to the block) that replaces it.

    ``@replaced(integral_bound="state_box.integral")`` on the controller block makes a file
    that still sets ``controller.integral_bound`` fail with
    ``controller.integral_bound: no longer a field: set controller.state_box.integral instead``.
    """

    def attach(cls: type) -> type:
        setattr(cls, _REPLACED_ATTR, {**getattr(cls, _REPLACED_ATTR, {}), **old_to_new})
        return cls

    return attach


def replaced_fields(cls: type) -> dict[str, str]:
    """Old field name → the path that replaces it, for the block ``cls``."""
    return dict(cls.__dict__.get(_REPLACED_ATTR, {}))


def field_rules(cls: type) -> dict[str, Rule]:
    """The rules attached to ``cls`` (after checking that each names a field)."""
    attached = dict(cls.__dict__.get(_RULES_ATTR, {}))
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(attached) - names)
    if unknown:
        raise TypeError(f"{cls.__name__}: rules for unknown fields {unknown}")
    return attached


def check_rules(config: Any, where: str = "") -> None:
    """Apply the rules of every field of the dataclass instance ``config`` and of every nested block."""
    cls = type(config)
    attached = field_rules(cls)
    hints = _hints(cls)
    for f in dataclasses.fields(cls):
        value = getattr(config, f.name)
        path = f"{where}.{f.name}" if where else f.name
        _check_value(hints[f.name], value, attached.get(f.name), path)


def _check_value(schema: Any, value: Any, rule: Rule | None, where: str) -> None:
    if value is None:
        return
    if rule is not None and rule.check is not None:
        rule.check(value, where)
    schema = _strip_optional(schema)
    if dataclasses.is_dataclass(schema):
        check_rules(value, where)
    elif typing.get_origin(schema) is list:
        _check_list_value(schema, value, rule, where)
    elif schema is float or schema is int:
        if not isinstance(value, bool):
            (rule or FINITE).check_number(value, where)
    elif schema is str and rule is not None:
        rule.check_choice(value, where)


def _check_list_value(schema: Any, value: list[Any], rule: Rule | None, where: str) -> None:
    (item_schema,) = typing.get_args(schema)
    if rule is not None:
        rule.check_length(value, where)
    item_rule = rule.item if rule is not None and rule.item is not None else (FINITE if item_schema is float else None)
    if not _plainly_finite(item_schema, item_rule, value):
        for i, item in enumerate(value):
            _check_value(item_schema, item, item_rule, f"{where}[{i}]")
    if rule is not None:
        rule.check_order(value, where)


def _plainly_finite(item_schema: Any, item_rule: Rule | None, value: list[Any]) -> bool:
    """True when a long list of numbers (or of points) passes at once; False: check it entry by entry."""
    if item_schema is float and item_rule is FINITE:
        return all(map(math.isfinite, value))
    if (item_schema == list[float] and item_rule is not None and item_rule.item in (None, FINITE)
            and item_rule.min_length == 0):
        n = item_rule.length
        return all((n is None or len(v) == n) and all(map(math.isfinite, v)) for v in value)
    return False


_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    hints = _HINTS.get(cls)
    if hints is None:
        hints = _HINTS[cls] = typing.get_type_hints(cls)
    return hints


def _strip_optional(schema: Any) -> Any:
    if typing.get_origin(schema) in (typing.Union, types.UnionType):
        non_none = [a for a in typing.get_args(schema) if a is not type(None)]
        return non_none[0] if len(non_none) == 1 else schema
    return schema


def _optional(schema: Any) -> bool:
    return typing.get_origin(schema) in (typing.Union, types.UnionType) and type(None) in typing.get_args(schema)


# ============================================================================ data → dataclasses
def _closest(key: str, known: list[str]) -> str:
    import difflib

    close = difflib.get_close_matches(key, known, n=1, cutoff=0.6) or [k for k in known if k.startswith(key[:3])]
    return f" (did you mean {close[0]!r}?)" if close else ""


def _show(value: Any) -> str:
    text = "null" if value is None else repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def check_types(schema: Any, data: Any, where: str = "") -> None:
    """Walk raw ``data`` against ``schema`` (a dataclass or a type hint); raise a one-line ConfigError naming the field."""
    if data is None:
        _check_null(schema, where)
        return
    schema = _strip_optional(schema)
    if schema is Any:
        return
    if dataclasses.is_dataclass(schema):
        _check_block(schema, data, where)
        return
    origin = typing.get_origin(schema)
    if origin is list:
        _check_list(schema, data, where)
    elif origin is dict:
        if not isinstance(data, dict):
            raise ConfigError(f"{where}: expected a mapping, got {_show(data)}")
    elif not _SCALAR_TYPES.get(schema, _anything)(data):
        raise ConfigError(f"{where}: expected {_kind(schema)}, got {_show(data)}")


def _check_null(schema: Any, where: str) -> None:
    if _optional(schema) or schema is Any:
        return
    if dataclasses.is_dataclass(schema):
        raise ConfigError(f"{where or 'scenario'}: expected a mapping, got null (leave the key out for the defaults)")
    raise ConfigError(f"{where}: expected {_kind(schema)}, got null")


def _check_block(schema: type, data: Any, where: str) -> None:
    if not isinstance(data, dict):
        raise ConfigError(f"{where or 'scenario'}: expected a mapping, got {_show(data)}")
    hints = _hints(schema)
    for key, value in data.items():
        path = f"{where}.{key}" if where else str(key)
        if not isinstance(key, str) or key not in hints:
            raise ConfigError(f"{path}: {_unknown_field(schema, key, list(hints), where)}")
        check_types(hints[key], value, path)


def _unknown_field(schema: type, key: Any, known: list[str], where: str) -> str:
    """Why ``key`` is refused: a field that was replaced (say by which) or an unknown one (the closest name)."""
    new = replaced_fields(schema).get(key) if isinstance(key, str) else None
    if new is not None:
        target = f"{where}.{new}" if where else new
        return f"no longer a field: set {target} instead"
    return f"unknown field{_closest(str(key), known)}"


def _check_list(schema: Any, data: Any, where: str) -> None:
    if not isinstance(data, list):
        raise ConfigError(f"{where}: expected a list, got {_show(data)}")
    (item_schema,) = typing.get_args(schema)
    if item_schema is float and all(type(v) is float or type(v) is int for v in data):
        return  # fast path for long lists of numbers
    if item_schema == list[float] and all(type(p) is list and all(type(v) is float or type(v) is int for v in p)
                                         for p in data):
        return  # and of points
    for i, item in enumerate(data):
        check_types(item_schema, item, f"{where}[{i}]")


def _anything(data: Any) -> bool:
    return True


_SCALAR_TYPES: dict[Any, Callable[[Any], bool]] = {
    bool: lambda d: isinstance(d, bool),
    int: lambda d: isinstance(d, int) and not isinstance(d, bool),
    float: lambda d: isinstance(d, (int, float)) and not isinstance(d, bool),
    str: lambda d: isinstance(d, str),
}


def _kind(schema: Any) -> str:
    schema = _strip_optional(schema)
    names = {bool: "true/false", int: "an integer", float: "a number", str: "a string"}
    if schema in names:
        return names[schema]
    if typing.get_origin(schema) is list:
        return "a list"
    return "a mapping"


def build(schema: Any, data: Any) -> Any:
    """Dataclass instances from data that passed :func:`check_types` (ints become floats where the schema says float)."""
    if data is None:
        return None
    schema = _strip_optional(schema)
    if dataclasses.is_dataclass(schema):
        hints = _hints(schema)
        return schema(**{k: build(hints[k], v) for k, v in data.items()})
    origin = typing.get_origin(schema)
    if origin is list:
        (item_schema,) = typing.get_args(schema)
        if item_schema is float:
            return list(map(float, data))
        if item_schema == list[float]:
            return [list(map(float, v)) for v in data]
        return [build(item_schema, v) for v in data]
    if schema is float:
        return float(data)
    return data
