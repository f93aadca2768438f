"""Every command and flag of the tiltrotor command line explains itself in plain words."""

from __future__ import annotations

import argparse

import pytest

from tiltrotor_drake import bench
from tiltrotor_drake.cli import BENCH_SECTIONS, DELEGATED, build_parser, main


class _Captured(BaseException):  # not an Exception: it must pass the CLI's error path (main) untouched
    pass


def _parsers() -> dict[str, argparse.ArgumentParser]:
    """The top-level parser, its subcommands and the delegated commands' own parsers."""
    top = build_parser()
    found = {"tiltrotor": top}
    sub = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
    found.update({f"tiltrotor {name}": p for name, p in sub.choices.items() if name not in DELEGATED})
    for name in DELEGATED:  # they build their parser inside cli_main: catch it at parse time
        original = argparse.ArgumentParser.parse_args

        def capture(self, *args, _name=name, **kwargs):
            found[f"tiltrotor {_name}"] = self
            raise _Captured

        argparse.ArgumentParser.parse_args = capture
        try:
            with pytest.raises(_Captured):
                main([name])
        finally:
            argparse.ArgumentParser.parse_args = original
    return found


def test_every_flag_has_plain_help():
    parsers = _parsers()
    assert set(parsers) >= {"tiltrotor", "tiltrotor run", "tiltrotor bench", "tiltrotor list", "tiltrotor sweep",
                            "tiltrotor reproduce", "tiltrotor terminal-cost", "tiltrotor equilibrium"}
    for name, parser in parsers.items():
        assert "`" not in (parser.description or ""), f"{name}: reStructuredText in the description"
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction | argparse._SubParsersAction):
                continue
            flag = "/".join(action.option_strings) or action.dest
            assert action.help and len(action.help) > 10, f"{name} {flag}: no help text"
            assert "`" not in action.help, f"{name} {flag}: reStructuredText in the help"
        for choice in getattr(next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None),
                              "_choices_actions", []):
            assert choice.help and "`" not in choice.help, f"{name} {choice.dest}: help of the subcommand"


def test_bench_sections_are_listed_and_validated(capsys):
    assert list(BENCH_SECTIONS) == bench.section_names()
    assert main(["bench", "--section", "nope"]) == 2
    err = capsys.readouterr().err
    assert "nope" in err and all(name in err for name in BENCH_SECTIONS)
    with pytest.raises(ValueError, match="unknown bench section"):
        bench.run_benchmarks(["plant", "nope"])
    help_text = build_parser()._subparsers._group_actions[0].choices["bench"].format_help()
    assert all(name in help_text for name in BENCH_SECTIONS)


def _fake_section(quick: bool = False) -> dict:
    return {"value": 1.0}


def test_bench_reports_progress_per_section(monkeypatch, capsys):
    monkeypatch.setattr(bench, "SECTIONS", (("one", f"{__name__}:_fake_section"), ("two", f"{__name__}:_fake_section")))
    assert bench.run_benchmarks(progress=True) == {"one": {"value": 1.0}, "two": {"value": 1.0}}
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "bench [1/2] one ..." and err[-1].startswith("bench [2/2] two done in ")


def test_run_rejects_a_negative_realtime_rate(capsys):
    assert main(["run", "hover_gust", "--realtime-rate", "-1"]) == 2
    err = capsys.readouterr().err
    assert "--realtime-rate" in err and "must be >= 0" in err and err.count("\n") == 1
