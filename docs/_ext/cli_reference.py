"""Sphinx directive ``tiltrotor-cli``: the command-line reference, generated from the argument parsers.

``tiltrotor`` registers its subcommands in :func:`tiltrotor_drake.cli.build_parser`; the commands it
delegates (:data:`tiltrotor_drake.cli.DELEGATED`) build their own parser inside their module's
``cli_main``. For those, ``cli_main`` is called with ``parse_args`` replaced by a function that hands
back the parser before anything runs, so the page shows each command's real parser: usage,
description, every argument with its default, and the epilog.
"""

from __future__ import annotations

import argparse
import importlib
import textwrap
from typing import Any

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective


class _Caught(Exception):
    def __init__(self, parser: argparse.ArgumentParser) -> None:
        super().__init__(parser.prog)
        self.parser = parser


def delegated_parser(module: str) -> argparse.ArgumentParser:
    """The parser that ``module.cli_main`` builds, caught at its ``parse_args`` call."""
    cli_main = importlib.import_module(module).cli_main
    original = argparse.ArgumentParser.parse_args

    def catch(self: argparse.ArgumentParser, *args: Any, **kwargs: Any) -> Any:
        raise _Caught(self)

    argparse.ArgumentParser.parse_args = catch  # type: ignore[method-assign]
    try:
        cli_main([])
    except _Caught as caught:
        return caught.parser
    finally:
        argparse.ArgumentParser.parse_args = original  # type: ignore[method-assign]
    raise RuntimeError(f"{module}.cli_main returned without parsing its arguments")


def parsers() -> list[tuple[str, str, argparse.ArgumentParser]]:
    """(command, one-line help, parser) for ``tiltrotor`` and each of its subcommands, in the order of ``--help``."""
    from tiltrotor_drake import cli

    top = cli.build_parser()
    sub = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
    helps = {choice.dest: choice.help or "" for choice in sub._choices_actions}
    out = [("tiltrotor", "", top)]
    for name, parser in sub.choices.items():
        if name in cli.DELEGATED:
            parser = delegated_parser(cli.DELEGATED[name][0])
        out.append((name, helps.get(name, ""), parser))
    return out


def _metavar(parser: argparse.ArgumentParser, action: argparse.Action) -> str:
    formatter = parser._get_formatter()
    if not action.option_strings:
        return formatter._get_default_metavar_for_positional(action)
    if action.nargs == 0:
        return ""
    default = formatter._get_default_metavar_for_optional(action)
    return formatter._format_args(action, default)


def _default(action: argparse.Action) -> str:
    if action.nargs == 0 or action.default in (None, argparse.SUPPRESS) or action.required:
        return "—"
    if isinstance(action.default, list) and not action.default:
        return "—"
    return f"``{action.default}``"


def _escape(text: str) -> str:
    return " ".join(text.replace("\\", "\\\\").replace("*", "\\*").replace("`", "\\`").replace("|", "\\|").split())


def _argument_row(parser: argparse.ArgumentParser, action: argparse.Action) -> list[str]:
    names = ", ".join(action.option_strings) or str(action.metavar or action.dest)
    metavar = _metavar(parser, action)
    shown = f"``{names} {metavar}``" if metavar and action.option_strings else f"``{names}``"
    choices = f" (one of: {', '.join(map(str, action.choices))})" if action.choices else ""
    help_text = (action.help or "").replace("%%", "%") if action.help != argparse.SUPPRESS else ""
    if action.required and action.option_strings:
        help_text += " (required)"
    return [f"   * - {shown}", f"     - {_default(action)}", f"     - {_escape(help_text + choices) or '—'}"]


def _arguments_rst(parser: argparse.ArgumentParser) -> list[str]:
    actions = [a for a in parser._actions if not isinstance(a, (argparse._HelpAction, argparse._SubParsersAction))]
    if not actions:
        return []
    out = [".. list-table::", "   :header-rows: 1", "   :widths: 30 12 58", "",
           "   * - argument", "     - default", "     - what it does"]
    for action in actions:
        out += _argument_row(parser, action)
    return out + [""]


def _commands_rst(parser: argparse.ArgumentParser) -> list[str]:
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    items = [f"* :ref:`tiltrotor {c.dest} <cli-{c.dest}>` — {_escape(c.help or '')}" for c in sub._choices_actions]
    return ["Commands:", "", *items, ""]


def parser_rst(command: str, helptext: str, parser: argparse.ArgumentParser) -> list[str]:
    """One command's section: title, description, usage, the table of its arguments, its epilog."""
    title = "``tiltrotor``" if command == "tiltrotor" else f"``tiltrotor {command}``"
    out = [f".. _cli-{command}:", "", title, "-" * (len(title) + 4), ""]
    if parser.description or helptext:
        out += [_escape(parser.description or helptext), ""]
    usage = parser.format_usage().strip()
    out += [".. code-block:: text", "", *textwrap.indent(usage, "   ").splitlines(), ""]
    out += _arguments_rst(parser)
    if command == "tiltrotor":
        out += _commands_rst(parser)
    if parser.epilog:
        out += [_escape(parser.epilog), ""]
    return out


class TiltrotorCli(SphinxDirective):
    """``.. tiltrotor-cli::`` — one section per command."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        from tiltrotor_drake import cli

        self.env.note_dependency(cli.__file__)
        self.env.note_dependency(__file__)
        lines: list[str] = []
        for command, helptext, parser in parsers():
            lines += parser_rst(command, helptext, parser)
        container = nodes.section()
        container.document = self.state.document
        self.state.nested_parse(StringList(lines, "<tiltrotor-cli>"), self.content_offset, container, match_titles=True)
        return list(container.children)


def setup(app: Any) -> dict[str, Any]:
    app.add_directive("tiltrotor-cli", TiltrotorCli)
    return {"parallel_read_safe": True, "version": "1"}
