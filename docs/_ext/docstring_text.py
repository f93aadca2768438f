"""Docstrings as reStructuredText: the package's docstrings are written for a terminal as much as for the site.

``|x|`` in a docstring is an absolute value, not a substitution; a paragraph may follow a numpydoc
field list at once. :func:`plain_lines` makes such lines valid reStructuredText (outside ````literal````
spans the bars are escaped, and a blank line ends a field list); :func:`process_docstring` is the
``autodoc-process-docstring`` hook, :func:`docstring_rst` reads a config class's docstring for the
generated pages.
"""

from __future__ import annotations

import inspect
import re
from typing import Any

_LITERAL = re.compile(r"(``.*?``)")


def _escape_bars(line: str) -> str:
    parts = _LITERAL.split(line)
    return "".join(p if p.startswith("``") else p.replace("|", r"\|") for p in parts)


def plain_lines(lines: list[str]) -> list[str]:
    out: list[str] = []
    in_fields = False
    for line in lines:
        if in_fields and line.strip() and not line[:1].isspace() and not line.startswith(":"):
            out.append("")
        if line.startswith(":"):
            in_fields = True
        elif not line.strip():
            in_fields = False
        out.append(_escape_bars(line))
    return out


def process_docstring(app: Any, what: str, name: str, obj: Any, options: Any, lines: list[str]) -> None:
    lines[:] = plain_lines(lines)


_SECTION = re.compile(r"^(Attributes|Parameters|Notes|Fields)$")
_ENTRY = re.compile(r"^(\w+(?:\s*,\s*\w+)*)\s+:\s+(.*)$")


def docstring_rst(obj: Any) -> list[str]:
    """A config class's docstring as reStructuredText lines for the generated pages.

    Those docstrings list their fields as ``name : what it is [unit]`` under an ``Attributes``
    heading; here each entry becomes one bullet and the heading a rubric (the field table beside it
    gives the types).
    """
    lines = inspect.cleandoc(obj.__doc__ or "").splitlines()
    out: list[str] = []
    i = 0
    while i < len(lines):
        line = lines[i]
        if _SECTION.match(line.strip()) and i + 1 < len(lines) and set(lines[i + 1].strip()) == {"-"}:
            out += ["", f".. rubric:: {line.strip()}", ""]
            i += 2
            continue
        entry = _ENTRY.match(line)
        if entry:
            text = entry.group(2)
            while i + 1 < len(lines) and lines[i + 1][:1].isspace() and lines[i + 1].strip():
                i += 1
                text += " " + lines[i].strip()
            out.append(f"* ``{entry.group(1)}``: {text}")
        else:
            out.append(line)
        i += 1
    return plain_lines(out)
