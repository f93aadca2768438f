"""Bounded loading: alias bombs, deep nesting, long lines and values, unsafe names are refused in one line.

Every YAML file the toolkit reads goes through ``experiments.schema.load_yaml_file``; the
limits are :data:`MAX_ALIAS_VALUES`, :data:`MAX_DEPTH`, :data:`MAX_SCALAR_CHARS` and
:data:`MAX_KEY_CHARS` there, and the name rules of ``experiments.scenarios.names``. The
expected lines are derived here from the documents (which line passes which limit), not
copied from the loader's output.
"""

import pathlib
import re
import resource
import string
import subprocess
import sys

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from tiltrotor_drake.cli import main
from tiltrotor_drake.errors import ConfigError
from tiltrotor_drake.experiments import schema
from tiltrotor_drake.experiments.scenarios import ControllerKind, Scenario, list_scenarios, names
from tiltrotor_drake.experiments.scenarios.names import (
    LISTED_DESCRIPTION_CHARS,
    MAX_NAME_CHARS,
    MAX_SPEC_NAME_CHARS,
    check_name,
)
from tiltrotor_drake.experiments.schema import MAX_DEPTH, MAX_KEY_CHARS, MAX_SCALAR_CHARS, parse_yaml
from tiltrotor_drake.experiments.sweep import CASE_ID_DIGITS, SweepSpec, spec_from_dict

LEVELS = 100_000


def _alias_bomb(levels: int) -> str:
    """``name``, then ``a0: &a0 [1 × 10]`` and ``a{i}: &a{i} [*a{i-1} × 10]``: a few hundred bytes for 10**levels values."""
    lines = ["name: bomb", "a0: &a0 [" + ", ".join(["1"] * 10) + "]"]
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]" for i in range(1, levels)]
    return "\n".join(lines) + "\n"


def _first_line_over_budget(levels: int) -> int:
    """The line of :func:`_alias_bomb` at which the written-out values of its aliases pass MAX_ALIAS_VALUES.

    a0 stands for 11 values (the list and its entries), a{i} for 1 + 10 × a{i-1}; each alias on
    line i + 2 spends a{i-1}'s count.
    """
    size, spent = 11, 0
    for i in range(1, levels):
        for _ in range(10):
            spent += size
            if spent > schema.MAX_ALIAS_VALUES:
                return i + 2
        size = 1 + 10 * size
    raise AssertionError("the bomb stays inside the budget")


#: (file text, the line named, what the message says of the limit)
CASES = {
    "alias bomb, 8 levels": (_alias_bomb(8), _first_line_over_budget(8),
                             f"the aliases stand for more than {schema.MAX_ALIAS_VALUES:,} values"),
    "flow sequences 1e5 deep": ("name: x\ndescription: " + "[" * LEVELS + "]" * LEVELS + "\n", 2,
                                f"nested deeper than {MAX_DEPTH} levels"),
    "flow mappings 1e5 deep": ("name: x\ndescription: " + "{a: " * LEVELS + "1" + "}" * LEVELS + "\n", 2,
                               f"nested deeper than {MAX_DEPTH} levels"),
    "block sequences 1e5 deep": ("name: x\ndescription:\n  " + "- " * LEVELS + "1\n", 3,
                                 f"nested deeper than {MAX_DEPTH} levels"),
    "a mapping a line, 1000 deep": ("name: x\ndescription:\n" + "".join(" " * i + "a:\n" for i in range(1, 1001))
                                    + " " * 1001 + "1\n", 2 + MAX_DEPTH, f"nested deeper than {MAX_DEPTH} levels"),
    "a 10 MB line": ("name: x\ndescription: " + "w" * 10_000_000 + "\n", 2,
                     f"a value of 10,000,000 characters, more than the {MAX_SCALAR_CHARS:,}"),
    "a 20 MB name": ("duration: 1.0\nname: " + "n" * 20_000_000 + "\n", 2,
                     f"a value of 20,000,000 characters, more than the {MAX_SCALAR_CHARS:,}"),
    "a 10 MB key": ("name: x\n? " + "k" * 10_000_000 + "\n: 1\n", 2,
                    f"a value of 10,000,000 characters, more than the {MAX_SCALAR_CHARS:,}"),
    "a key of 5000 characters": ("name: x\n? " + "k" * 5000 + "\n: 1\n", 2,
                                 f"a key of 5,000 characters, more than the {MAX_KEY_CHARS}"),
    "a 10 MB quoted string": ("name: x\ndescription: '" + "q" * 10_000_000 + "'\n", 2,
                              f"more than the {MAX_SCALAR_CHARS:,} a value may have"),
    "an integer of 5000 digits": ("name: x\nseed: " + "7" * 5000 + "\n", 2, "is not a number Python can hold"),
    "name of 101 characters": ("name: " + "n" * (MAX_NAME_CHARS + 1) + "\n", 1,
                               f"name: at most {MAX_NAME_CHARS} characters, got {MAX_NAME_CHARS + 1}"),
    "name with a slash": ("duration: 1.0\nname: runs/x\n", 2, "name: the character '/' may not appear"),
    "name with a backslash": ('duration: 1.0\nname: "a\\\\b"\n', 2, "name: the character '\\\\' may not appear"),
    "name ..": ("name: ..\n", 1, "name: must start with a letter, a digit or _"),
    "name with ..": ("name: a..b\n", 1, "name: may not hold '..'"),
    "name with NUL": ('name: "a\\0b"\n', 1, "the control character '\\x00'"),
    "name with a newline": ('name: "a\\nb"\n', 1, "name: the character '\\n' may not appear"),
    "name with an ANSI escape": ('name: "\\e[31mred"\n', 1, "the control character '\\x1b'"),
    "name with a space": ("name: my run\n", 1, "name: the character ' ' may not appear"),
    "empty name": ("name: ''\n", 1, "name: must be a non-empty string"),
    "a choice of 10 000 characters": ("controller:\n  kind: " + "k" * MAX_SCALAR_CHARS + "\n", 2,
                                      "controller.kind: unknown value 'kkk"),
    "description with an ANSI escape": ('description: "\\e[2J"\n', 1, "the control character '\\x1b'"),
    "description of 2001 characters": ("description: " + "d" * (names.MAX_DESCRIPTION_CHARS + 1) + "\n", 1,
                                       f"description: at most {names.MAX_DESCRIPTION_CHARS:,} characters"),
}


@pytest.fixture(scope="module")
def case_files(tmp_path_factory) -> dict[str, pathlib.Path]:
    folder = tmp_path_factory.mktemp("bounds")
    paths = {}
    for i, (label, (text, _, _)) in enumerate(CASES.items()):
        paths[label] = folder / f"case{i:02d}.yaml"
        paths[label].write_text(text)
    return paths


@pytest.mark.parametrize("label", list(CASES))
def test_tiltrotor_run_refuses_in_one_line_naming_file_line_and_limit(label, case_files, capsys):
    _, line, limit = CASES[label]
    path = case_files[label]
    code = main(["run", str(path), "--no-progress"])
    captured = capsys.readouterr()
    assert code == 2, captured.err[:300]
    assert captured.out == ""
    err = captured.err
    assert err.count("\n") == 1 and err.endswith("\n") and len(err) < 300, err[:300]
    assert "Traceback" not in err
    assert f"{path.name}:{line}: " in err and limit in err, err


def test_the_limits_hold_under_a_memory_and_cpu_cap(case_files):
    """Each file is refused by a process whose address space is capped at 1 GiB and CPU time at 60 s:
    nothing expands, nothing recurses (a billion laughs would need far more)."""
    code = ("import sys\nfrom tiltrotor_drake.errors import ConfigError\n"
            "from tiltrotor_drake.experiments.schema import load_yaml_file\n"
            "for path in sys.argv[1:]:\n"
            "    try:\n        load_yaml_file(path)\n        print('loaded')\n"
            "    except ConfigError as err:\n        print(' '.join(str(err).split())[:300])\n")
    parse_level = [label for label in CASES if not re.match(r"[a-z_.]+: ", CASES[label][2])]  # not a field's rule

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))
        resource.setrlimit(resource.RLIMIT_CPU, (60, 60))

    out = subprocess.run([sys.executable, "-c", code, *(str(case_files[label]) for label in parse_level)],
                         capture_output=True, text=True, preexec_fn=cap, timeout=600)
    assert out.returncode == 0, out.stderr[-500:]
    lines = out.stdout.splitlines()
    assert len(lines) == len(parse_level)
    for label, printed in zip(parse_level, lines):
        _, line, limit = CASES[label]
        assert printed.startswith(f"{case_files[label]}:{line}: ") and limit in printed, (label, printed)


@pytest.mark.parametrize("command", ["run", "sweep", "tune"])
def test_a_refused_file_is_refused_before_the_command_imports_drake(command, case_files):
    """``tiltrotor run|sweep|tune FILE`` reads FILE through the bounded reader before importing its module: the
    alias bomb is refused in one line (exit 2) by a process that never imported pydrake."""
    path = case_files["alias bomb, 8 levels"]
    code = ("import sys\nfrom tiltrotor_drake.cli import main\n"
            f"rc = main([{command!r}, {str(path)!r}])\n"
            "print(rc, 'pydrake' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert out.stdout.split() == ["2", "False"], (out.stdout, out.stderr[-300:])
    assert out.stderr.count("\n") == 1 and f"{path.name}:" in out.stderr and "aliases" in out.stderr


def test_a_long_line_of_numbers_still_loads():
    """Long lines are not refused as such (a JSON scenario is one line): 30 000 points on one line load."""
    points = [[0.001 * i, -0.002 * i, 1.5] for i in range(30_000)]
    text = "waypoints: [" + ", ".join(f"[{x!r}, {y!r}, {z!r}]" for x, y, z in points) + "]\n"
    assert text.count("\n") == 1 and len(text) > 500_000
    assert parse_yaml(text) == {"waypoints": points}


def test_the_reader_does_not_recurse(monkeypatch):
    """Nesting far past the recursion limit builds nested mappings without recursing (the pure-Python
    parser, which has no nesting bound of its own); the depth limit is then the only bound."""
    monkeypatch.setattr(schema, "MAX_DEPTH", 10**6)
    monkeypatch.setattr(schema, "_LOADER", yaml.BaseLoader)
    depth = 3 * sys.getrecursionlimit()
    node = parse_yaml("{a: " * depth + "7" + "}" * depth)
    for _ in range(depth):
        assert isinstance(node, dict) and list(node) == ["a"]
        node = node["a"]
    assert node == 7


@pytest.mark.parametrize("loader", [yaml.BaseLoader, getattr(yaml, "CBaseLoader", yaml.BaseLoader)])
def test_the_depth_limit_is_exact(loader, monkeypatch):
    monkeypatch.setattr(schema, "_LOADER", loader)
    assert parse_yaml("[" * MAX_DEPTH + "]" * MAX_DEPTH) is not None
    with pytest.raises(ConfigError, match=rf"^d\.yaml:1: nested deeper than {MAX_DEPTH} levels$"):
        parse_yaml("[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1), "d.yaml")
    with pytest.raises(ConfigError, match=rf"^d\.yaml:1: nested deeper than {MAX_DEPTH} levels$"):
        parse_yaml("[" * LEVELS + "]" * LEVELS, "d.yaml")


def test_values_and_keys_at_the_limits_load():
    text = f"{'k' * MAX_KEY_CHARS}: {'v' * MAX_SCALAR_CHARS}\nt: \"tab\\tand\\nnewline\"\n"
    assert parse_yaml(text) == {"k" * MAX_KEY_CHARS: "v" * MAX_SCALAR_CHARS, "t": "tab\tand\nnewline"}


def test_an_unsafe_name_from_set_or_python_is_refused(capsys):
    assert main(["run", "helix", "--set", "name=../../etc/x", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "name: the character '/' may not appear" in err
    with pytest.raises(ConfigError, match=r"^name: may not hold '\.\.'$"):
        Scenario(name="a..b").validate()
    with pytest.raises(ConfigError, match=rf"^name: at most {MAX_NAME_CHARS} characters, got 20,000,000$"):
        Scenario(name="n" * 20_000_000).validate()


_NAME_CHARS = string.ascii_letters + string.digits + "_.+%-"


def _is_name(text: str, most: int) -> bool:
    """The name rule written independently: length, character set, first character, no ``..``."""
    return (0 < len(text) <= most and all(c in _NAME_CHARS for c in text) and text[0] not in ".+%-"
            and ".." not in text)


@settings(max_examples=200, deadline=None)
@given(st.text(alphabet=st.sampled_from(_NAME_CHARS + "/\\ \x00\n\x1b\t:é\u202e"), max_size=12)
       | st.text(max_size=12), st.integers(1, 12))
def test_check_name_accepts_exactly_the_safe_names(text, most):
    try:
        check_name(text, "name", most)
        accepted = True
    except ConfigError as err:
        accepted = False
        assert str(err).startswith("name: ") and "\n" not in str(err)
    assert accepted == _is_name(text, most)


def test_the_names_the_toolkit_makes_are_names():
    """Every embedded scenario's name, the Chapter 5 names (``ch5_lqr_+30%``) and the longest name a sweep gives
    its cases (``<spec name>_<fingerprint digits>_<sample>_<controller>``) pass the rule."""
    for name, _, path in list_scenarios():
        check_name(schema.load_yaml_file(path)["name"], name)
    for label in ("nominal", "+30%", "-30%"):
        check_name(f"ch5_lqr_a2_{label}", label)
    most_samples = schema.field_rules(SweepSpec)["samples"].high
    longest_case = ("s" * MAX_SPEC_NAME_CHARS + "_" + "f" * CASE_ID_DIGITS + "_" + str(int(most_samples) - 1)
                    + "_" + max((kind.value for kind in ControllerKind), key=len))
    assert len(longest_case) <= MAX_NAME_CHARS
    check_name(longest_case, "case")


def test_a_sweep_name_is_a_bounded_name():
    base = {"trajectory": {"hover": {}}, "duration": 0.5}
    spec, _ = spec_from_dict({"name": "s" * MAX_SPEC_NAME_CHARS, "samples": 1, "controllers": ["ni_ssmpc"],
                              "base_scenario": base})
    assert spec.name == "s" * MAX_SPEC_NAME_CHARS
    with pytest.raises(ConfigError, match=rf"^name: at most {MAX_SPEC_NAME_CHARS} characters"):
        spec_from_dict({"name": "s" * (MAX_SPEC_NAME_CHARS + 1), "samples": 1, "base_scenario": base})
    with pytest.raises(ConfigError, match=r"^name: the character '/' may not appear"):
        spec_from_dict({"name": "../out", "samples": 1, "base_scenario": base})


def test_tiltrotor_list_shows_a_bounded_first_line(tmp_path, monkeypatch):
    (tmp_path / "long.yaml").write_text("name: long\ndescription: " + "d" * 1500 + "\n")
    (tmp_path / "bomb.yaml").write_text(_alias_bomb(8))
    (tmp_path / "plain.yaml").write_text("name: plain\ndescription: |\n  first line\n  second line\n")
    monkeypatch.setattr(names, "scenario_directories", lambda: [tmp_path])
    listed = {name: description for name, description, _ in list_scenarios()}
    assert listed["plain"] == "first line"
    assert listed["bomb"] == ""  # not a scenario the reader accepts: listed without a description
    assert len(listed["long"]) == LISTED_DESCRIPTION_CHARS and re.fullmatch(r"d+…", listed["long"])
