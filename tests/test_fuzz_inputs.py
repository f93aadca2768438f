"""Hard edges: every bad input is one line on stderr with exit status 2, before any work; no traceback, no hang.

The scenario and sweep cases are generated from the schemas (every field of every block,
enabled or not, with the bad values its type and its rule admit: wrong types, null, NaN,
±inf, out-of-range, wrong vector lengths, unknown choices, unknown keys) and written as
YAML files that go through ``tiltrotor run`` / ``tiltrotor sweep`` in-process. Tables of
independent cases (cross-field rules, disabled blocks, values at the edges), file-level
mistakes and bad arguments, and a subset through the real command in a subprocess follow.
Each case asserts: status 2, exactly one line on stderr, the field (or file, or
argument) named, no traceback; the in-process cases also that no simulation and no sweep
cluster was started (the input is refused before any work).
"""

from __future__ import annotations

import dataclasses
import math
import os
import pathlib
import subprocess
import sys
import types
import typing
from dataclasses import dataclass
from typing import Any

import pytest
import yaml

from tiltrotor_drake.cli import main
from tiltrotor_drake.experiments.scenarios import Scenario, load_scenario
from tiltrotor_drake.experiments.schema import FINITE, Rule, field_rules
from tiltrotor_drake.experiments.sweep import SweepSpec, load_sweep_spec

DIAGRAMS = pathlib.Path(__file__).parent.parent / "diagrams"
HOVER = DIAGRAMS / "hover_gust.yaml"


# ============================================================================ generation from the schema
@dataclass(frozen=True)
class Case:
    """One input: ``data`` (a scenario or sweep dict), the field it targets, whether it must be refused."""

    label: str
    field: str
    data: dict[str, Any]
    bad: bool = True


def _optional(hint: Any) -> bool:
    return typing.get_origin(hint) in (typing.Union, types.UnionType) and type(None) in typing.get_args(hint)


def _strip(hint: Any) -> Any:
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return [a for a in typing.get_args(hint) if a is not type(None)][0]
    return hint


def _nest(path: list[Any], value: Any) -> Any:
    """{"a": {"b": [{"c": value}]}} for the path ["a", "b", 0, "c"]."""
    out: Any = value
    for key in reversed(path):
        out = [out] if isinstance(key, int) else {key: out}
    return out


def _dotted(path: list[Any]) -> str:
    text = ""
    for key in path:
        text += f"[{key}]" if isinstance(key, int) else (f".{key}" if text else key)
    return text


def _number_cases(rule: Rule, integer: bool) -> list[tuple[str, Any, bool]]:
    """(label, value, must be refused) for a number field with ``rule``."""
    out: list[tuple[str, Any, bool]] = [("string", "abc", True), ("bool", True, True), ("list", [1], True)]
    if integer:
        out.append(("fraction", 1.5, True))
    else:
        out += [("nan", math.nan, True), ("+inf", math.inf, not rule.allow_inf),
                ("-inf", -math.inf, not rule.allow_inf or rule.low is not None)]
    for bound, is_low in ((rule.low, True), (rule.high, False)):
        if bound is None:
            continue
        open_ = rule.low_open if is_low else rule.high_open
        step = 1 if integer else max(abs(bound), 1.0)
        outside = bound - step if is_low else bound + step
        out.append((f"{'below' if is_low else 'above'} {bound:g}", int(outside) if integer else float(outside), True))
        if open_:
            out.append((f"at the open bound {bound:g}", int(bound) if integer else float(bound), True))
        elif not integer and bound > 0:
            out.append((f"just {'below' if is_low else 'above'} {bound:g}", bound * (0.5 if is_low else 2.0), True))
    return out


def _leaf_cases(hint: Any, rule: Rule | None) -> list[tuple[str, Any, bool]]:
    optional = _optional(hint)
    hint = _strip(hint)
    out: list[tuple[str, Any, bool]] = [("null", None, not optional)]
    if hint is float or hint is int:
        out += _number_cases(rule or FINITE, hint is int)
    elif hint is bool:
        out += [("string", "maybe", True), ("number", 2, True)]
    elif hint is str:
        out += [("number", 5, True), ("bool", True, True), ("list", ["a"], True)]
        if rule is not None and rule.choices is not None:
            out.append(("unknown choice", "no_such_choice", True))
    elif typing.get_origin(hint) is dict:
        out += [("scalar", 5, True), ("string", "abc", True), ("list", [1], True)]
    elif typing.get_origin(hint) is list:
        (item,) = typing.get_args(hint)
        item = _strip(item)
        item_rule = rule.item if rule is not None and rule.item is not None else (FINITE if item is float else None)
        out += [("scalar", 1.0, True), ("string", "abc", True)]
        n = rule.length if rule is not None and rule.length is not None else max(getattr(rule, "min_length", 0), 1)
        if rule is not None and rule.length is not None:
            out += [("too short", [0.0] * (rule.length - 1), True), ("too long", [0.0] * (rule.length + 1), True)]
        if item is float:
            if rule is not None and rule.min_length > 0:
                out.append(("too few entries", [1.0] * (rule.min_length - 1), True))
            interval = rule is not None and rule.interval
            for label, value, bad in _number_cases(item_rule or FINITE, False):
                if label != "list":  # an interval [value, 1.0] is also refused when value >= 1.0
                    ordered = not interval or (isinstance(value, float) and value < 1.0)
                    out.append((f"entry {label}", [value] + [1.0] * (n - 1), bad or not ordered))
            if interval:
                out += [("reversed", [1.0, 0.0], True), ("empty", [1.0, 1.0], True), ("both +inf", [math.inf] * 2, True),
                        ("both -inf", [-math.inf] * 2, True), ("open above", [0.0, math.inf], False),
                        ("open both sides", [-math.inf, math.inf], False)]
        elif item is str:
            if rule is not None and rule.min_length > 0:
                out.append(("too few entries", [], True))
            out += [("entry number", [5], True)]
            if item_rule is not None and item_rule.choices is not None:
                out.append(("entry unknown choice", ["no_such_choice"], True))
        elif typing.get_origin(item) is list:
            inner = (item_rule.length if item_rule is not None else None) or 3
            m = max(n, 2)
            if rule is not None and rule.min_length > 0:
                out.append(("too few entries", [[0.0] * inner] * (rule.min_length - 1), True))
            out += [("entry nan", [[math.nan] * inner] * m, True), ("entry +inf", [[math.inf] * inner] * m, True),
                    ("entry wrong length", [[0.0] * (inner + 1)] * m, True), ("entry scalar", [1.0] * m, True)]
    return out


def generate(schema: type, prefix: list[Any] | None = None) -> list[Case]:
    """Bad (and a few legal) inputs for every field of ``schema`` and of its nested blocks."""
    prefix = prefix or []
    cases: list[Case] = []
    attached = field_rules(schema)
    hints = typing.get_type_hints(schema)
    for f in dataclasses.fields(schema):
        hint, path = hints[f.name], prefix + [f.name]
        inner, where = _strip(hint), _dotted(path)
        if dataclasses.is_dataclass(inner):
            cases += [Case(f"{where}: block is a number", where, _nest(path, 5)),
                      Case(f"{where}: block is a list", where, _nest(path, [1])),
                      Case(f"{where}: unknown field", f"{where}.no_such_field", _nest(path, {"no_such_field": 1}))]
            if not _optional(hint):
                cases.append(Case(f"{where}: block is null", where, _nest(path, None)))
            cases += generate(inner, path)
        elif typing.get_origin(inner) is list and dataclasses.is_dataclass(typing.get_args(inner)[0]):
            cases += [Case(f"{where}: not a list", where, _nest(path, 5)),
                      Case(f"{where}: entry not a mapping", f"{where}[0]", _nest(path, [5])),
                      Case(f"{where}: entry unknown field", f"{where}[0].no_such_field", _nest(path, [{"no_such_field": 1}]))]
            cases += generate(typing.get_args(inner)[0], path + [0])
        else:
            cases += [Case(f"{where}: {label}", where, _nest(path, value), bad)
                      for label, value, bad in _leaf_cases(hint, attached.get(f.name))]
    return cases


def leaf_fields(schema: type, prefix: str = "") -> list[str]:
    """Dotted paths of every leaf field of ``schema`` (list entries as ``[0]``)."""
    out = []
    hints = typing.get_type_hints(schema)
    for f in dataclasses.fields(schema):
        inner, where = _strip(hints[f.name]), f"{prefix}.{f.name}" if prefix else f.name
        if dataclasses.is_dataclass(inner):
            out += leaf_fields(inner, where)
        elif typing.get_origin(inner) is list and dataclasses.is_dataclass(typing.get_args(inner)[0]):
            out += leaf_fields(typing.get_args(inner)[0], f"{where}[0]")
        else:
            out.append(where)
    return out


SCENARIO_CASES = generate(Scenario)
# A sweep's own fields; its base scenario is covered above. A valid distribution path keeps the probe case legal.
SWEEP_CASES = generate(SweepSpec)


def _ids(cases: list[Case]) -> list[str]:
    return [c.label for c in cases]


def _cli(argv: list[str], capsys, monkeypatch) -> tuple[int, str]:
    """``tiltrotor ARGV`` in-process, with the simulator and the sweep's cluster replaced by a refusal:
    an input refused only after the work started surfaces as an internal error (status 70), not status 2."""
    from tiltrotor_drake.experiments import simulate, sweep

    def work_started(*args, **kwargs):
        raise RuntimeError("the work started before the input was refused")

    monkeypatch.setattr(simulate, "_make_simulator", work_started)
    monkeypatch.setattr(sweep, "_run_on_dask", work_started)
    code = main(argv)
    return code, capsys.readouterr().err


def assert_one_line_error(code: int, err: str, named: str) -> None:
    assert "Traceback" not in err and "internal error" not in err, err
    assert code == 2, f"status {code}: {err}"
    assert err.count("\n") == 1 and err.endswith("\n"), f"not one line: {err!r}"
    assert named in err, f"{named!r} not named in {err!r}"


def _write(path: pathlib.Path, data: dict[str, Any]) -> pathlib.Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


# ============================================================================ generated scenario and sweep cases
def test_every_field_has_generated_bad_inputs():
    """Every leaf field of both schemas gets at least three refused inputs (also for fields added later)."""
    for schema, cases in ((Scenario, SCENARIO_CASES), (SweepSpec, SWEEP_CASES)):
        targeted: dict[str, int] = {}
        for c in cases:
            if c.bad:
                targeted[c.field] = targeted.get(c.field, 0) + 1
        thin = {f: targeted.get(f, 0) for f in leaf_fields(schema) if targeted.get(f, 0) < 3}
        assert not thin, f"{schema.__name__}: fields with fewer than 3 generated bad inputs: {thin}"
    assert len(SCENARIO_CASES) + len(SWEEP_CASES) >= 100


def _scenario_data(case: Case) -> dict[str, Any]:
    """``case.data``; a legal arena that the default circle leaves (the reference is checked against the arena at
    load) gets a reference inside it."""
    if not case.bad and case.field.startswith("arena."):
        return {**case.data, "trajectory": {"hover": {"position": [0.5, 0.5, 0.5]}}}
    return case.data


@pytest.mark.parametrize("case", SCENARIO_CASES, ids=_ids(SCENARIO_CASES))
def test_generated_scenario_input(case: Case, tmp_path, capsys, monkeypatch):
    path = _write(tmp_path / "case.yaml", _scenario_data(case))
    if not case.bad:  # a legal value (null where optional, .inf where documented): it loads
        load_scenario(path)
        return
    code, err = _cli(["run", str(path), "--no-progress"], capsys, monkeypatch)
    assert_one_line_error(code, err, case.field)


@pytest.mark.parametrize("case", SWEEP_CASES, ids=_ids(SWEEP_CASES))
def test_generated_sweep_input(case: Case, tmp_path, capsys, monkeypatch):
    data = {"samples": 1, "duration": 0.5, "base_scenario": {"trajectory": {"hover": {}}}, **case.data}
    if "distributions" in case.data and isinstance(case.data["distributions"], list) \
            and case.data["distributions"] and isinstance(case.data["distributions"][0], dict) \
            and "path" not in case.data["distributions"][0]:
        data["distributions"] = [{"path": "uncertainty.mass_scale", "low": 0.9, "high": 1.1,
                                  **case.data["distributions"][0]}]
    path = _write(tmp_path / "sweep.yaml", data)
    if not case.bad:
        load_sweep_spec(path)
        return
    code, err = _cli(["sweep", str(path), "--out", str(tmp_path / "out"), "--no-progress"], capsys, monkeypatch)
    assert_one_line_error(code, err, case.field)
    assert not (tmp_path / "out").exists()  # refused before the sweep folder is made


# ============================================================================ independent cases (cross-field, disabled blocks)
ISSUE_CASES: list[tuple[str, dict[str, Any], str]] = [
    ("gust peak NaN", {"disturbances": {"gusts": [{"dof": "x", "value": math.nan}]}}, "disturbances.gusts[0].value"),
    ("gust start inf", {"disturbances": {"gusts": [{"dof": "x", "start": math.inf}]}}, "disturbances.gusts[0].start"),
    ("lemniscate center of one entry", {"trajectory": {"lemniscate": {"center": [0]}}}, "trajectory.lemniscate.center"),
    ("lemniscate yaw NaN", {"trajectory": {"lemniscate": {"yaw": math.nan}}}, "trajectory.lemniscate.yaw"),
    ("controller block null", {"controller": None}, "controller"),
    ("sample time 5 s", {"controller": {"sample_time": 5.0}}, "controller.sample_time"),
    ("sample time 1e-7 s", {"controller": {"sample_time": 1e-7}}, "controller.sample_time"),
    ("logging period 1e-7 s", {"logging": {"period": 1e-7}}, "logging.period"),
    ("logging 1e6 s at the sample time", {"duration": 1e6}, "logging.period"),
    ("thrust_min -50", {"actuators": {"thrust_min": -50.0}}, "actuators.thrust_min"),
    ("helix centre of three entries", {"trajectory": {"helix": {"center": [0, 0, 0]}}}, "trajectory.helix.center"),
    ("loss probability 1.5, link disabled", {"link": {"loss_probability": 1.5}}, "link.loss_probability"),
    ("seed -1 with sensors", {"seed": -1, "sensors": {"enabled": True}}, "seed"),
    ("NaN in initial.position", {"initial": {"position": [math.nan, 0, 1]}}, "initial.position"),
    ("NaN in initial.velocity", {"initial": {"velocity": [0, math.nan, 0]}}, "initial.velocity"),
    ("NaN in initial.load_offset", {"initial": {"load_offset": [0, math.nan]}}, "initial.load_offset"),
    ("NaN in initial.state", {"initial": {"state": [math.nan] + [0.0] * 19}}, "initial.state"),
    ("NaN in a circle's centre", {"trajectory": {"circle": {"center": [math.nan, 0]}}}, "trajectory.circle.center"),
    ("sensor rate 0, sensors disabled", {"sensors": {"camera": {"rate_hz": 0.0}}}, "sensors.camera.rate_hz"),
    ("estimator ratio, sensors on", {"sensors": {"enabled": True}, "estimation": {"rate_hz": 333.0}}, "estimation.rate_hz"),
    ("link timeout over its period", {"link": {"enabled": True, "timeout": 0.02}}, "link.timeout"),
    ("control horizon over horizon", {"controller": {"kind": "ni_ssmpc", "horizon": 3, "control_horizon": 4}},
     "controller.control_horizon"),
    ("thrust_max under thrust_min", {"actuators": {"thrust_min": 5.0, "thrust_max": 4.0}}, "actuators.thrust_max"),
    ("two trajectory kinds", {"trajectory": {"circle": {}, "hover": {}}}, "trajectory"),
    ("waypoint durations count", {"trajectory": {"waypoints": {"points": [[0, 0, 1], [1, 0, 1]], "durations": [1, 2]}}},
     "trajectory.waypoints"),
    ("horizon 10**9", {"controller": {"horizon": 10**9}}, "controller.horizon"),
]


@pytest.mark.parametrize("label, data, named", ISSUE_CASES, ids=[c[0] for c in ISSUE_CASES])
def test_issue_cases_are_refused(label, data, named, tmp_path, capsys, monkeypatch):
    path = _write(tmp_path / "case.yaml", data)
    code, err = _cli(["run", str(path), "--no-progress"], capsys, monkeypatch)
    assert_one_line_error(code, err, named)


@pytest.mark.parametrize("text", ["duration: 1e0\n", "duration: 1e3\nlogging: {period: 1E-1}\n", "duration: +2.5E+1\n"])
def test_yaml_1_2_floats_are_accepted(text, tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    scenario = load_scenario(path)
    assert scenario.duration == float(text.split()[1])


# ============================================================================ file-level mistakes
FILE_CASES: list[tuple[str, bytes, str]] = [
    ("empty file", b"", "s.yaml:1: the file is empty"),
    ("comments only", b"# nothing\n# here\n", "s.yaml:1: the file is empty"),
    ("duplicate key", b"duration: 1\ncontroller:\n  horizon: 3\n  horizon: 4\n", "s.yaml:4: duplicate key 'horizon'"),
    ("latin-1 bytes", b"name: caf\xe9\n", "s.yaml:1: not UTF-8"),
    ("UTF-16", "duration: 1\n".encode("utf-16"), "s.yaml:1: not UTF-8"),
    ("unclosed flow list", b"duration: 1\ninitial:\n  position: [1, 2\n", "s.yaml:4:1: not valid YAML"),
    ("tab indentation", b"controller:\n\thorizon: 3\n", "s.yaml:2:1: not valid YAML"),
    ("two documents", b"duration: 1\n---\nduration: 2\n", "more than one YAML document"),
    ("python tag", b"name: !!python/object/apply:os.system [ls]\n", "s.yaml:1: unsupported tag"),
    ("unknown alias", b"duration: *d\n", "s.yaml:1: unknown alias"),
    ("self-referencing alias", b"initial: &a {position: *a}\n", "refers to itself"),
    ("nesting 100 deep", b"name: " + b"[" * 100 + b"]" * 100 + b"\n", "nested deeper than"),
    ("alias bomb", b"a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n" + b"".join(
        b"a%d: &a%d [%s]\n" % (i, i, b", ".join([b"*a" + (b"%d" % (i - 1) if i > 1 else b"")] * 10)) for i in range(1, 9)),
     "the aliases stand for more than"),
    ("a list at the top", b"- 1\n- 2\n", "s.yaml:1: a scenario must be a mapping"),
    ("a mapping as a key", b"? {a: 1}\n: 2\n", "s.yaml:1: a key must be a plain value"),
    ("NUL byte", b"duration: 1\x00\n", "s.yaml:1: not valid YAML"),
]


@pytest.mark.parametrize("label, content, named", FILE_CASES, ids=[c[0] for c in FILE_CASES])
def test_file_level_mistakes(label, content, named, tmp_path, capsys, monkeypatch):
    path = tmp_path / "s.yaml"
    path.write_bytes(content)
    code, err = _cli(["run", str(path), "--no-progress"], capsys, monkeypatch)
    assert_one_line_error(code, err, named)


# ============================================================================ arguments and paths
def _argument_cases(tmp: pathlib.Path) -> list[tuple[str, list[str], str]]:
    afile = tmp / "afile"
    afile.write_text("x")
    notrun = tmp / "notrun"
    notrun.mkdir()
    (notrun / "thesis.tex").write_text("mine")
    spec = _write(tmp / "spec.yaml", {"samples": 1, "duration": 0.5, "base_scenario": {"trajectory": {"hover": {}}}})
    run = ["run", str(HOVER), "--no-progress"]
    return [
        ("no command", [], "required: COMMAND"),
        ("unknown command", ["fly"], "invalid choice: 'fly'"),
        ("run without a scenario", ["run"], "required: scenario"),
        ("run: unknown option", [*run, "--bogus"], "unrecognized arguments: --bogus"),
        ("run: missing file", ["run", str(tmp / "missing.yaml")], "no such scenario file"),
        ("run: a directory as the scenario", ["run", str(tmp)], "is a directory"),
        ("run: --set without =", [*run, "--set", "controller.horizon"], "expected key=value"),
        ("run: --set bad YAML", [*run, "--set", "initial.position=[1,2"], "--set initial.position=[1,2: not valid YAML"),
        ("run: --set empty key", [*run, "--set", "=3"], "empty key"),
        ("run: --set into a number", [*run, "--set", "duration.x=3"], "duration is not a mapping"),
        ("run: --set unknown field", [*run, "--set", "controller.horizn=3"], "controller.horizn: unknown field"),
        ("run: --set a bad value", [*run, "--set", "link.loss_probability=1.5"], "link.loss_probability"),
        ("run: --out is a file", [*run, "--out", str(afile)], "exists and is not a directory"),
        ("run: --out under a file", [*run, "--out", str(afile / "x")], "is a file, not a directory"),
        ("run: --out not writable", [*run, "--out", "/proc/tiltrotor_out"], "--out /proc/tiltrotor_out"),
        ("run: --out holds other files", [*run, "--out", str(notrun)], "not empty and not the output of a run"),
        ("run: --record without --out", [*run, "--record"], "--record needs --out"),
        ("run: --wall-time-limit 0", [*run, "--wall-time-limit", "0"], "--wall-time-limit"),
        ("run: --wall-time-limit nan", [*run, "--wall-time-limit", "nan"], "--wall-time-limit"),
        ("run: --wall-time-limit text", [*run, "--wall-time-limit", "soon"], "--wall-time-limit"),
        ("sweep: --workers 0", ["sweep", str(spec), "--out", str(tmp / "s0"), "--workers", "0"], "--workers"),
        ("sweep: --workers -1", ["sweep", str(spec), "--out", str(tmp / "s1"), "--workers", "-1"], "--workers"),
        ("sweep: --workers text", ["sweep", str(spec), "--out", str(tmp / "s2"), "--workers", "two"], "--workers"),
        ("sweep: no --out", ["sweep", str(spec)], "--out"),
        ("sweep: missing spec", ["sweep", str(tmp / "nope.yaml"), "--out", str(tmp / "s3")], "no such sweep"),
        ("sweep: --out is a file", ["sweep", str(spec), "--out", str(afile)], "exists and is not a directory"),
        ("sweep: --out holds other files", ["sweep", str(spec), "--out", str(notrun)], "holds no sweep"),
        ("sweep: bad distribution path", ["sweep", str(_write(tmp / "sp2.yaml", {
            "samples": 1, "distributions": [{"path": "uncertainty.mass[x]"}]})), "--out", str(tmp / "s4")],
         "uncertainty.mass[x]"),
        ("reproduce: --jobs 0", ["reproduce", "--jobs", "0"], "--jobs"),
        ("reproduce: --duration -1", ["reproduce", "--duration", "-1"], "--duration"),
        ("reproduce: --duration inf", ["reproduce", "--duration", "inf"], "--duration"),
        ("reproduce: --qp-solver gurobi", ["reproduce", "--qp-solver", "gurobi"], "--qp-solver"),
        ("reproduce: --out is a file", ["reproduce", "--out", str(afile)], "--out"),
        ("terminal-cost: --model bogus", ["terminal-cost", "--model", "bogus"], "--model"),
        ("envelope: --jobs 0", ["envelope", "--jobs", "0"], "--jobs"),
        ("envelope: --duration-scale -1", ["envelope", "--duration-scale", "-1"], "--duration-scale"),
        ("envelope: --out is a file", ["envelope", "--out", str(afile)], "exists and is not a directory"),
        ("equilibrium: --scale -1", ["equilibrium", "--scale", "-1"], "--scale"),
        ("equilibrium: --yaw nan", ["equilibrium", "--yaw", "nan"], "--yaw"),
        ("bench: --section nope", ["bench", "--section", "nope"], "--section nope: unknown"),
    ]


def test_bad_arguments_and_paths(tmp_path, capsys, monkeypatch):
    cases = _argument_cases(tmp_path)
    failures = []
    for label, argv, named in cases:
        try:
            code, err = _cli(argv, capsys, monkeypatch)
            assert_one_line_error(code, err, named)
        except AssertionError as exc:
            failures.append(f"{label}: {exc}")
    assert not failures, "\n".join(failures)
    assert (tmp_path / "notrun" / "thesis.tex").read_text() == "mine"  # never touched
    assert not list(tmp_path.glob(".*partial*"))  # nothing half-written left behind


# ============================================================================ the real command (subprocess)
SUBPROCESS_CASES: list[tuple[str, list[str], str]] = [
    ("bad field", ["run", "{tmp}/bad.yaml"], "controller.horizon"),
    ("--set bad YAML", ["run", str(HOVER), "--set", "initial.position=[1,2"], "--set initial.position"),
    ("directory as scenario", ["run", "{tmp}"], "is a directory"),
    ("sweep --workers 0", ["sweep", "{tmp}/bad.yaml", "--out", "{tmp}/o", "--workers", "0"], "--workers"),
    ("sample time 5 s", ["run", str(HOVER), "--set", "controller.sample_time=5.0"], "controller.sample_time"),
]


@pytest.mark.parametrize("label, argv, named", SUBPROCESS_CASES, ids=[c[0] for c in SUBPROCESS_CASES])
def test_real_command(label, argv, named, tmp_path):
    (tmp_path / "bad.yaml").write_text("controller:\n  horizon: five\n")
    (tmp_path / "dup.yaml").write_text("duration: 1\nduration: 2\n")
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    proc = subprocess.run([sys.executable, "-m", "tiltrotor_drake.cli", *argv], capture_output=True, text=True,
                          timeout=60, env={**os.environ, "PYTHONPATH": str(pathlib.Path(__file__).parent.parent)})
    assert_one_line_error(proc.returncode, proc.stderr, named)
    assert proc.stdout == ""


def test_internal_error_is_a_traceback_and_a_report_line(capsys, monkeypatch):
    """A genuine bug (not a user error) shows its traceback and asks for a report (status 70)."""
    from tiltrotor_drake.experiments import simulate

    def broken(*args, **kwargs):
        raise ZeroDivisionError("deliberate")

    monkeypatch.setattr(simulate, "load_scenario", broken)
    code = main(["run", str(HOVER)])
    err = capsys.readouterr().err
    assert code == 70 and "Traceback" in err and "ZeroDivisionError: deliberate" in err
    assert err.strip().splitlines()[-1].startswith("tiltrotor run: internal error") and "report" in err


def test_design_failure_is_one_line_naming_the_setting(capsys, monkeypatch):
    """A design that does not exist at legal settings (the LMI infeasible) is a user error naming the setting."""
    from tiltrotor_drake.control import design, terminal_cost

    def infeasible(*args, **kwargs):
        raise terminal_cost.TerminalCostError("terminal-cost SDP not solved: status 'primal infeasible'")

    monkeypatch.setattr(design, "solve_terminal_cost", infeasible)  # where the nominal design solves (or loads) it
    monkeypatch.setattr(design, "_CACHE", {})  # a design built earlier in this process would hide the failure
    from tiltrotor_drake.model import reference_grid
    from tiltrotor_drake.model.trajectories import Hover

    reference_grid.full_state_reference(Hover(), [0.0])  # a fresh clone's one compile message, said here
    capsys.readouterr()
    code, err = _cli(["run", str(HOVER), "--set", "controller.kind=ni_ssmpc", "--no-progress"], capsys, monkeypatch)
    assert_one_line_error(code, err, "controller.terminal_cost")
    assert "controller.sample_time = 0.012 s" in err and "primal infeasible" in err


# ============================================================================ the counts
def test_fuzz_counts():
    """Tried / one-line errors / clean, over the generated and the independent scenario cases (in-process)."""
    from tiltrotor_drake.errors import ConfigError
    from tiltrotor_drake.experiments.scenarios import scenario_from_dict

    tried = errors = clean = 0
    for case in SCENARIO_CASES + [Case(label, named, data) for label, data, named in ISSUE_CASES]:
        tried += 1
        try:
            scenario_from_dict(_scenario_data(case))
            clean += 1
            assert not case.bad, f"accepted: {case.label}"
        except ConfigError as err:
            errors += 1
            assert case.bad and "\n" not in str(err) and case.field in str(err), case.label
    assert tried == errors + clean and tried >= 100, (tried, errors, clean)
