"""Sphinx directive ``scenario-schema``: the scenario reference, generated from the schema at build time.

It walks the :class:`~tiltrotor_drake.experiments.scenarios.Scenario` dataclass tree and writes one
table per block: every field with its type, unit, default and rule. Types come from the type hints,
defaults from the dataclass fields, rules from the ``@rules(...)`` declared on each class (a float
without a rule is checked finite, as the schema does), units from the ``[unit]`` that follows the
field's name in the class docstring. Nothing here is copied by hand: a new field appears on the next
build.
"""

from __future__ import annotations

import dataclasses
import enum
import re
import types
import typing
from typing import Any

from docstring_text import docstring_rst
from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective

_UNIT = re.compile(r"\[([^\[\]]{1,44})\]")
_UNIT_TEXT = re.compile(r"^[A-Za-zµ°%·/²³\s,;.\-]+$")
_ATTRIBUTE = re.compile(r"^\s*([\w]+(?:\s*,\s*[\w]+)*)\s+:\s+(.*)$")
_JOINER = re.compile(r"^[\s`,]*(and|or|,)?[\s`,]*$")


def _strip_optional(hint: Any) -> tuple[Any, bool]:
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(args) == 1:
            return args[0], True
    return hint, False


def _type_name(hint: Any) -> str:
    inner, optional = _strip_optional(hint)
    origin = typing.get_origin(inner)
    if origin is list:
        (item,) = typing.get_args(inner) or (Any,)
        text = f"list[{_type_name(item)}]"
    elif origin is dict:
        key, value = typing.get_args(inner)
        text = f"dict[{_type_name(key)}, {_type_name(value)}]"
    elif inner is Any:
        text = "any"
    elif isinstance(inner, type):
        text = inner.__name__
    else:
        text = str(inner).replace("typing.", "")
    return f"{text} or null" if optional else text


def _block_of(hint: Any) -> tuple[type | None, bool]:
    """The dataclass a field holds (itself, or as the items of a list), and whether it is a list."""
    inner, _ = _strip_optional(hint)
    if dataclasses.is_dataclass(inner):
        return inner, False
    if typing.get_origin(inner) is list:
        (item,) = typing.get_args(inner) or (Any,)
        item, _ = _strip_optional(item)
        if dataclasses.is_dataclass(item):
            return item, True
    return None, False


def _default(field: dataclasses.Field) -> Any:
    if field.default is not dataclasses.MISSING:
        return field.default
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    return dataclasses.MISSING


def _yaml(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return ".inf" if value == float("inf") else ("-.inf" if value == float("-inf") else f"{value:g}")
    if isinstance(value, enum.Enum):
        return _yaml(value.value)
    if isinstance(value, str):
        return f'"{value}"' if value == "" else value
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_yaml(v) for v in value) + "]"
    if dataclasses.is_dataclass(value):
        return "(block)"
    return str(value)


def _choices(rule: Any) -> list[str]:
    if isinstance(rule.choices, type):
        return [str(m.value) for m in rule.choices]
    return [str(c) for c in rule.choices]


def _describe_default(inner: Any) -> str:
    """What the schema checks on a field without a declared rule."""
    if inner is float:
        return "finite"
    if typing.get_origin(inner) is list and float in _leaves(inner):
        return "entries finite"
    return "—"


def _length_parts(rule: Any) -> list[str]:
    parts = []
    if rule.length is not None:
        parts.append(f"{rule.length} entries")
    elif rule.min_length:
        parts.append(f"at least {rule.min_length} entries")
    if rule.interval:
        parts.append("[lower, upper] with lower < upper")
    if rule.item is not None:
        item = _describe(rule.item, float)
        if item not in ("finite", "—") or rule.item.allow_inf or rule.item.item is not None:
            parts.append(f"each entry: {item}")
    return parts


def _describe(rule: Any, hint: Any) -> str:
    """A rule in words: choices, range, length, list items, ``.inf`` and its note."""
    inner, optional = _strip_optional(hint)
    if rule is None:
        return _describe_default(inner)
    parts = []
    if rule.choices is not None:
        parts.append("one of " + ", ".join(f"``{c}``" for c in _choices(rule)))
    if rule.low is not None or rule.high is not None:
        parts.append(_range(rule))
    parts += _length_parts(rule)
    if rule.allow_inf:
        parts.append("``.inf`` allowed")
    if rule.note:
        parts.append(f"({rule.note})")
    text = "; ".join(parts) or "finite"
    return f"{text}; null allowed" if optional and "null" not in text else text


def _number(value: float) -> str:
    if float(value).is_integer() and abs(value) >= 2**53 and (int(value) + 1).bit_count() == 1:
        return f"2^{(int(value) + 1).bit_length() - 1} − 1"
    return f"{value:g}"


def _range(rule: Any) -> str:
    """The range of a rule in words (as :meth:`Rule.describe`, with large integers written exactly)."""
    low, high = rule.low, rule.high
    if low is not None and high is not None:
        return f"in {'(' if rule.low_open else '['}{_number(low)}, {_number(high)}{')' if rule.high_open else ']'}"
    return rule.describe()


def _leaves(hint: Any) -> set[Any]:
    inner, _ = _strip_optional(hint)
    if typing.get_origin(inner) is list:
        out: set[Any] = set()
        for arg in typing.get_args(inner):
            out |= _leaves(arg)
        return out
    return {inner}


def _first_unit(text: str) -> str:
    for match in _UNIT.finditer(text):
        if _UNIT_TEXT.match(match.group(1)) and "lower" not in match.group(1):
            return match.group(1).strip()
    return ""


def _attribute_units(doc: str, names: list[str]) -> dict[str, str]:
    """Units from a numpydoc ``Attributes`` list: ``m1, m2 : masses ... [kg]`` (continuation lines included)."""
    units: dict[str, str] = {}
    entries: list[tuple[list[str], str]] = []
    for line in doc.splitlines():
        match = _ATTRIBUTE.match(line)
        if match and all(n.strip() in names for n in match.group(1).split(",")):
            entries.append(([n.strip() for n in match.group(1).split(",")], match.group(2)))
        elif entries and line.startswith((" ", "\t")) and line.strip():
            entries[-1] = (entries[-1][0], entries[-1][1] + " " + line.strip())
    for fields, text in entries:
        unit = _first_unit(text)
        if unit:
            units.update(dict.fromkeys(fields, unit))
    return units


def _inline_units(doc: str, names: list[str]) -> dict[str, str]:
    """Units from running text: the first ``[unit]`` after a field's name, before the next name or sentence."""
    found: list[tuple[int, int, str]] = []
    for name in names:
        match = re.search(rf"(?<![\w.])``{re.escape(name)}``|(?<![\w.`]){re.escape(name)}(?![\w`])", doc)
        if match:
            found.append((match.start(), match.end(), name))
    found.sort()
    units: dict[str, str] = {}
    for i in range(len(found) - 1, -1, -1):
        _, end, name = found[i]
        stop = found[i + 1][0] if i + 1 < len(found) else len(doc)
        segment = re.split(r"(?<=[a-z)\]])\.\s|;\s", doc[end:stop], maxsplit=1)[0]
        unit = _first_unit(segment)
        if unit:
            units[name] = unit
        elif i + 1 < len(found) and _JOINER.match(segment) and found[i + 1][2] in units:
            units[name] = units[found[i + 1][2]]
    return units


def _block_unit(first_line: str) -> str:
    """The one unit a block's first docstring line gives (``world frame [m]``), or ``""``."""
    found = {m.group(1) for m in _UNIT.finditer(first_line) if _UNIT_TEXT.match(m.group(1)) and "lower" not in m.group(1)}
    return next(iter(found)) if len(found) == 1 else ""


def _units(cls: type, names: list[str]) -> dict[str, str]:
    """Field → unit, read from the ``[unit]`` that follows the field's name in the class docstring.

    A numpydoc ``Attributes`` entry gives its unit to each of its names. Elsewhere the text after a name
    runs to the next field name or the end of the sentence; a name followed only by ``and`` / ``or`` / a
    comma before the next name takes that name's unit (``z0 and z_amplitude [m]``). A block whose first
    line gives one unit (``world frame [m]``) gives it to its numeric fields that have none.
    """
    import inspect

    from tiltrotor_drake.experiments.schema import _hints

    raw = inspect.cleandoc(cls.__doc__ or "")
    units = _attribute_units(raw, names) or _inline_units(" ".join(raw.split()), names)
    block = _block_unit(raw.splitlines()[0] if raw else "")
    if block:
        hints = _hints(cls)
        units.update({n: block for n in names if n not in units and float in _leaves(hints[n])})
    return units


def _cell(text: str) -> str:
    return " ".join(text.split()) or "—"


_TABLE_HEAD = [".. list-table::", "   :header-rows: 1", "   :widths: 18 16 9 17 40", "",
               "   * - field", "     - type", "     - unit", "     - default", "     - rule"]


def _block_row(f: dataclasses.Field, hint: Any, block: type, is_list: bool, child: str) -> list[str]:
    """The row of a field that holds a block (or a list of blocks): a link to the block's table."""
    kind = f"list of :ref:`{block.__name__} <schema-{block.__name__}>`" if is_list else \
        f"block, see :ref:`{child} <schema-{block.__name__}>`"
    default = _default(f)
    shown = "[]" if is_list and default == [] else ("null" if default is None else "")
    shown_cell = f"     - ``{shown}``" if shown else "     - its fields' defaults"
    rule = "null allowed" if _strip_optional(hint)[1] else "every field checked"
    return [f"   * - ``{f.name}``", f"     - {kind}", "     - —", shown_cell, f"     - {rule}"]


def _value_row(f: dataclasses.Field, hint: Any, unit: str, rule: Any) -> list[str]:
    default = _default(f)
    shown = "(required)" if default is dataclasses.MISSING else _yaml(default)
    return [f"   * - ``{f.name}``", f"     - ``{_type_name(hint)}``", f"     - {_cell(unit)}",
            f"     - ``{shown}``", f"     - {_cell(_describe(rule, hint))}"]


def _block_lines(cls: type, path: str, seen: set[type], out: list[str]) -> list[tuple[type, str, bool]]:
    """Append the section of block ``cls`` (at ``path``) to ``out``; return the blocks it holds, not yet seen."""
    from tiltrotor_drake.experiments.schema import _hints, field_rules, replaced_fields

    hints, fields, rules = _hints(cls), dataclasses.fields(cls), field_rules(cls)
    units = _units(cls, [f.name for f in fields])
    title = f"``{path}``" if path else "The scenario root"
    out += [title, "~" * (len(title) + 4), "", f"*{cls.__name__}* (:class:`{cls.__module__}.{cls.__name__}`)", ""]
    out += docstring_rst(cls) + [""] + _TABLE_HEAD
    children: list[tuple[type, str, bool]] = []
    for f in fields:
        block, is_list = _block_of(hints[f.name])
        child = f"{path}.{f.name}" if path else f.name
        if block is None:
            out += _value_row(f, hints[f.name], units.get(f.name, ""), rules.get(f.name))
            continue
        out += _block_row(f, hints[f.name], block, is_list, child)
        if block not in seen:
            seen.add(block)
            children.append((block, child + ("[i]" if is_list else ""), is_list))
    out.append("")
    moved = replaced_fields(cls)
    if moved:
        out += ["Fields that moved (a file that sets one is told where it went): "
                + ", ".join(f"``{old}`` → ``{new}``" for old, new in sorted(moved.items())), ""]
    return children


def schema_rst() -> list[str]:
    """The reference as reStructuredText lines, block after block (breadth first from the root)."""
    from tiltrotor_drake.experiments.scenarios import Scenario

    out: list[str] = []
    queue: list[tuple[type, str]] = [(Scenario, "")]
    seen: set[type] = {Scenario}
    while queue:
        cls, path = queue.pop(0)
        out += [f".. _schema-{cls.__name__}:", ""]
        for block, child, _ in _block_lines(cls, path, seen, out):
            queue.append((block, child))
    return out


class ScenarioSchema(SphinxDirective):
    """``.. scenario-schema::`` — the tables of every block of the scenario schema."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        from tiltrotor_drake.experiments import schema

        self.env.note_dependency(schema.__file__)
        self.env.note_dependency(__file__)
        container = nodes.section()
        container.document = self.state.document
        self.state.nested_parse(StringList(schema_rst(), "<scenario-schema>"), self.content_offset, container,
                                match_titles=True)
        return list(container.children)


def setup(app: Any) -> dict[str, Any]:
    app.add_directive("scenario-schema", ScenarioSchema)
    return {"parallel_read_safe": True, "version": "1"}
