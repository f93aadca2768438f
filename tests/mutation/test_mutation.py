"""The mutation check in CI: every curated mutation of the wiring layers is killed by its tests.

Each mutation is its own test (``test_mutation_is_killed[<id>]``), so pytest-xdist spreads them over its
workers; each worker applies them in its own copy of the tree (a session fixture) with its own fork server.
The outcomes are written to ``mutation-table.md`` in the worker's pytest base temporary directory; a
survivor fails its test with the reason. ``python -m tests.mutation.harness`` runs the same check by hand
and prints the table.
"""

from __future__ import annotations

import dataclasses
import pathlib
import textwrap

import pytest

from tests.mutation import harness, locate

MUTATIONS = harness.load_mutations()
#: The layers the mutations must cover, by the package or module they live in.
LAYERS = ("tiltrotor_drake.experiments.metrics", "tiltrotor_drake.experiments.scenarios",
          "tiltrotor_drake.systems.closed_loop", "tiltrotor_drake.experiments.simulate",
          "tiltrotor_drake.experiments.sweep", "tiltrotor_drake.sensing", "tiltrotor_drake.systems.mpc_controller")


def test_every_mutation_still_applies_to_the_code():
    """A function rewritten by a refactor fails here, at once, instead of silently testing nothing."""
    assert len(MUTATIONS) >= 25
    problems, modules = harness.test_files_missing(harness.ROOT, MUTATIONS), set()
    for m in MUTATIONS:
        try:
            modules.update(r.module for r in m.resolve(harness.ROOT))
        except locate.LocateError as err:
            problems[m.id] = str(err)
    assert not problems, "re-target these entries of tests/mutation/mutations.yaml: " + repr(problems)
    for layer in LAYERS:
        assert any(m == layer or m.startswith(layer + ".") for m in modules), f"no mutation in {layer}"


def test_malformed_entries_are_rejected(tmp_path):
    path = tmp_path / "m.yaml"
    cases = {"{id: a, module: m, original: x, replacement: x, tests: [t.py]}": "replacement equals original",
             "{id: a, module: m, original: x, replacement: y, tests: t.py}": "tests",
             "{id: a, file: f.py, original: x, replacement: y, tests: [t.py]}": "missing module",
             "{id: a, module: m, original: x, tests: [t.py]}": "missing replacement",
             "{id: a, module: m, function: f, edits: [], tests: [t.py]}": "either edits",
             "{id: a, module: m, edits: [{original: x, replacement: y, line: 3}], tests: [t.py]}": r"edits\[0\]"}
    for entry, message in cases.items():
        path.write_text(f"- {entry}\n")
        with pytest.raises(ValueError, match=message):
            harness.load_mutations(path)


# ------------------------------------------------------------------ the locator, on a synthetic package

SHAPES = '''\
"""Shapes."""

SCALE = 2.0


def area(w, h):
    return w * h * SCALE


class Box:
    def volume(self, d):
        total = self.w * self.h * d
        return total

    def grown(self):
        def inner(k):
            return k + 1
        return inner(self.w)
'''

#: The same functions, moved to another module, reformatted and commented, below other code.
SHAPES_MOVED = '''\
import math


def unrelated():
    return math.pi


class Box:

    def grown(self):
        def inner(k):
            return (k +
                    1)  # one more
        return inner(self.w)

    def volume(self, d):
        # the product of the three sides
        total = (self.w
                 * self.h * d)
        return total


def area(w,
         h):
    return (
        w * h * SCALE
    )
'''


def _package(root: pathlib.Path, files: dict[str, str]) -> pathlib.Path:
    for name, text in files.items():
        path = root / "pkg" / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root


def _mutated(root: pathlib.Path, edit: locate.Edit) -> tuple[locate.Resolution, str, str]:
    resolution = locate.resolve(root, "e", edit)
    ((_, (text, mutated)),) = locate.mutated_texts(root, [resolution]).items()
    return resolution, text, mutated


EDITS = {"expression": locate.Edit("pkg.shapes", "Box.volume", "self.w * self.h * d", "self.w * d"),
         "statements": locate.Edit("pkg.shapes", "Box.volume", "total = self.w * self.h * d\nreturn total",
                                   "return 0.0"),
         "nested": locate.Edit("pkg.shapes", "Box.grown.<locals>.inner", "k + 1", "k"),
         "function": locate.Edit("pkg.shapes", "area", "w * h * SCALE", "w * h")}


#: What the mutated function returns for w = 3, h = 5, d = 7, SCALE = 2.
MUTATED = {"expression": {"volume": 21.0}, "statements": {"volume": 0.0}, "nested": {"grown": 3.0},
           "function": {"area": 15.0}}


@pytest.mark.parametrize("name", list(EDITS))
def test_an_entry_survives_its_function_moved_to_another_module_and_reformatted(tmp_path, name):
    edit = EDITS[name]
    before = _package(tmp_path / "before", {"__init__.py": "", "shapes.py": SHAPES})
    after = _package(tmp_path / "after", {"__init__.py": "", "shapes.py": '"""Moved."""\n',
                                          "geometry/__init__.py": "", "geometry/solids.py": SHAPES_MOVED})
    r0, text0, mutated0 = _mutated(before, edit)
    r1, text1, mutated1 = _mutated(after, edit)
    assert (r0.file, r0.moved) == ("pkg/shapes.py", False)
    assert (r1.file, r1.module, r1.moved) == ("pkg/geometry/solids.py", "pkg.geometry.solids", True)
    # only the matched segment changed, the rest of the file is byte-identical
    for r, text, mutated in ((r0, text0, mutated0), (r1, text1, mutated1)):
        assert mutated[:r.start] == text[:r.start] and mutated[r.start + len(r.text):] == text[r.end:]
    assert "(found outside the named module)" in r1.describe()
    # both mutated files compute what the edit says (by hand: w = 3, h = 5, d = 7, SCALE = 2), the rest as before
    values = []
    for mutated in (mutated0, mutated1):
        ns = {"SCALE": 2.0}
        exec(compile(mutated, "<mutated>", "exec"), ns)
        box = type("B", (ns["Box"],), {"w": 3.0, "h": 5.0})()
        values.append({"volume": box.volume(7.0), "grown": box.grown(), "area": ns["area"](3.0, 5.0)})
    expected = {"volume": 105.0, "grown": 4.0, "area": 30.0} | MUTATED[name]
    assert values == [expected, expected]


def test_a_multi_line_statement_replacement_is_indented_where_it_lands(tmp_path):
    root = _package(tmp_path, {"__init__.py": "", "shapes.py": SHAPES})
    edit = locate.Edit("pkg.shapes", "Box.volume", "return total", "total = -total\nreturn total")
    _, _, mutated = _mutated(root, edit)
    assert "        total = -total\n        return total\n" in mutated


def test_module_level_code_is_matched_outside_the_functions(tmp_path):
    root = _package(tmp_path, {"__init__.py": "", "shapes.py": SHAPES})
    r, _, mutated = _mutated(root, locate.Edit("pkg.shapes", None, "SCALE = 2.0", "SCALE = 3.0"))
    assert (r.function, r.lines) == ("<module>", (3, 3)) and "SCALE = 3.0" in mutated
    with pytest.raises(locate.LocateError, match="matches 0 nodes in <module>"):
        locate.resolve(root, "e", locate.Edit("pkg.shapes", None, "k + 1", "k"))  # only inside a function


def test_an_ambiguous_snippet_is_refused(tmp_path):
    root = _package(tmp_path, {"__init__.py": "", "shapes.py": SHAPES.replace("return total", "return self.w * self.h")})
    with pytest.raises(locate.LocateError, match=r"ambiguous-entry: the snippet 'self\.w \* self\.h' matches 2 nodes "
                                                 r"in Box\.volume of pkg\.shapes \(lines 12, 13\)"):
        locate.resolve(root, "ambiguous-entry", locate.Edit("pkg.shapes", "Box.volume", "self.w * self.h", "self.w"))


def test_a_function_defined_in_two_other_modules_is_refused(tmp_path):
    root = _package(tmp_path, {"__init__.py": "", "shapes.py": '"""Moved."""\n', "a.py": SHAPES, "b.py": SHAPES})
    with pytest.raises(locate.LocateError, match="area is not in pkg.shapes and is ambiguous: defined in pkg.a, pkg.b"):
        locate.resolve(root, "e", EDITS["function"])


def test_a_missing_function_is_refused(tmp_path):
    root = _package(tmp_path, {"__init__.py": "", "shapes.py": SHAPES})
    with pytest.raises(locate.LocateError, match="gone: no function Box.surface in pkg.shapes nor in any module of pkg"):
        locate.resolve(root, "gone", locate.Edit("pkg.shapes", "Box.surface", "self.w", "self.h"))
    with pytest.raises(locate.LocateError, match="gone: no module pkg.nowhere"):
        locate.resolve(root, "gone", locate.Edit("pkg.nowhere", None, "x", "y"))


def test_a_snippet_gone_from_its_function_or_a_broken_replacement_is_refused(tmp_path):
    root = _package(tmp_path, {"__init__.py": "", "shapes.py": SHAPES})
    with pytest.raises(locate.LocateError, match="matches 0 nodes in area of pkg.shapes"):
        locate.resolve(root, "e", locate.Edit("pkg.shapes", "area", "w + h", "w"))
    with pytest.raises(locate.LocateError, match="does not parse"):
        locate.resolve(root, "e", locate.Edit("pkg.shapes", "area", "w * h * SCALE", "w *"))
    with pytest.raises(locate.LocateError, match="does not change"):
        locate.resolve(root, "e", locate.Edit("pkg.shapes", "area", "w * h * SCALE", "(w * h) * SCALE"))
    with pytest.raises(locate.LocateError, match="neither an expression nor statements"):
        locate.resolve(root, "e", locate.Edit("pkg.shapes", "area", "for k in", "w"))


def test_the_list_names_where_each_entry_applies(tmp_path):
    root = _package(tmp_path, {"__init__.py": "", "shapes.py": SHAPES})
    ok = harness.Mutation.single("ok", "pkg.shapes", "area", "w * h * SCALE", "w * h", ("pkg/shapes.py",))
    bad = dataclasses.replace(ok, id="bad", edits=(locate.Edit("pkg.shapes", "area", "w + h", "w"),))
    lines = []
    assert harness.list_resolutions([ok, bad], root, out=lines.append) == 1
    assert lines[0].split() == ["ok", "pkg.shapes:area", "pkg/shapes.py:7:11-7:24"]
    assert lines[1].startswith("bad") and "ERROR bad: the snippet 'w + h' matches 0 nodes" in lines[1]
    assert lines[2] == "1/2 entries resolve"


def test_the_yaml_entries_load_as_edits(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text(textwrap.dedent("""\
        - id: one
          module: pkg.shapes
          function: Box.volume
          original: |-
            total = self.w * self.h * d
            return total
          replacement: return 0.0
          tests: [pkg/t.py]
        - id: two
          module: pkg.shapes
          edits:
            - {original: SCALE = 2.0, replacement: SCALE = 3.0}
            - {function: area, original: w * h * SCALE, replacement: w * h}
          tests: [pkg/t.py]
        """))
    one, two = harness.load_mutations(path)
    assert one.edits == (EDITS["statements"],) and one.where == "pkg.shapes:Box.volume"
    assert [e.scope for e in two.edits] == ["<module>", "area"] and two.where == "pkg.shapes:<module>, pkg.shapes:area"
    root = _package(tmp_path, {"__init__.py": "", "shapes.py": SHAPES})
    ((_, (_, mutated)),) = locate.mutated_texts(root, two.resolve(root)).items()
    assert "SCALE = 3.0" in mutated and "return w * h\n" in mutated


# ------------------------------------------------------------------ the runs (slow)

@pytest.mark.slow
@pytest.mark.mutation
def test_harness_reports_survivors_and_stale_snippets():
    """The harness itself: a harmless edit survives, a stale snippet is 'missing', a real bug is killed."""
    base = next(m for m in MUTATIONS if m.id == "metrics-mse-without-reference")
    (edit,) = base.edits
    harmless = dataclasses.replace(base, id="harmless",
                                   edits=(dataclasses.replace(edit, replacement=f"({edit.original}) + 0.0"),))
    stale = dataclasses.replace(base, id="stale", edits=(dataclasses.replace(edit, original=edit.original + " + 1.0"),))
    outcomes = {o.mutation.id: o for o in harness.run_all([base, harmless, stale], baseline=False, log=lambda _: None)}
    assert outcomes[base.id].status == "killed" and "test_mse_closed_forms" in outcomes[base.id].killer
    assert outcomes["harmless"].status == "survived"
    assert outcomes["stale"].status == "missing" and "matches 0 nodes" in outcomes["stale"].detail
    assert not harness.resolution_problems(harness.ROOT, [base])  # the working tree is untouched


@pytest.fixture(scope="session")
def mutation_copy(tmp_path_factory):
    """This worker's copy of the tree (with its fork server); writes the worker's table when the session ends."""
    outcomes: list[harness.Outcome] = []
    with harness.copy_of_tree(harness.ROOT, tmp_path_factory.mktemp("mutation-copy")) as copy_root:
        yield copy_root, outcomes
    if outcomes:
        (tmp_path_factory.getbasetemp() / "mutation-table.md").write_text(harness.markdown(outcomes))


@pytest.mark.slow
@pytest.mark.mutation
def test_the_killing_tests_pass_on_the_unmutated_copy(mutation_copy):
    """Without it a mutation 'killed' by a test that fails anyway would mean nothing."""
    harness.run_baseline(mutation_copy[0], MUTATIONS, log=lambda _: None)


@pytest.mark.slow
@pytest.mark.mutation
@pytest.mark.parametrize("mutation", MUTATIONS, ids=[m.id for m in MUTATIONS])
def test_mutation_is_killed(mutation, mutation_copy):
    copy_root, outcomes = mutation_copy
    outcome = harness.run_mutation(copy_root, mutation)
    outcomes.append(outcome)
    assert outcome.status == "killed", f"{mutation.id} ({mutation.where}, {mutation.why}): {outcome.status} {outcome.detail}"


PROBE = harness.Mutation.single("probe", "tests.mutation.hang_probe", None, 'PROBE = "unmutated"',
                                'PROBE = "mutated"', ("tests/mutation/hang_probe.py::test_hangs_only_in_a_fork_server_child",))


@pytest.mark.slow
@pytest.mark.mutation
def test_a_run_that_hangs_in_the_fork_server_is_run_again_and_a_real_hang_is_a_timeout():
    """A forked child that hangs (it inherits what its parent held at the fork) is no verdict on the mutation:
    the run is repeated in a new interpreter, which decides it; tests that hang there too are a timeout. Both
    outcomes carry the stacks of the hung run (pytest's faulthandler), so a CI log says where it hung."""
    hang = dataclasses.replace(PROBE, id="hang", tests=("tests/mutation/hang_probe.py::test_hangs_everywhere",))
    outcomes = {o.mutation.id: o for o in harness.run_all([PROBE, hang], baseline=False, timeout=12.0,
                                                          log=lambda _: None)}
    assert outcomes["probe"].status == "killed" and "test_hangs_only_in_a_fork_server_child" in outcomes["probe"].killer
    assert "fork server's run gave no result within 12 s" in outcomes["probe"].detail
    assert "hang_probe.py" in outcomes["probe"].detail and "test_hangs_only_in_a_fork_server_child" in outcomes["probe"].detail
    assert outcomes["hang"].status == "timeout"
    assert outcomes["hang"].detail.count("test_hangs_everywhere") >= 2  # the stacks of both runs
    table = harness.markdown(list(outcomes.values()))
    assert all(line.count("|") == 6 for line in table.splitlines() if line.startswith("| `"))  # one row each
    assert "Notes:" in table and "- `hang`: no result within 12 s" in table


def test_a_run_on_a_ci_machine_is_not_held_up_by_pytests_full_diff(monkeypatch):
    """With CI set (the project's CI machine sets it), pytest explains a failed comparison of two long sequences
    by an unbounded difflib diff: minutes for two 30 kB byte strings, as it was for two PNGs. The harness's runs
    drop CI from their environment, so such a mutation is killed at once (the fork server and a new interpreter
    get the same environment)."""
    monkeypatch.setenv("CI", "true")
    monkeypatch.setenv("BUILD_NUMBER", "7")
    probe = dataclasses.replace(PROBE, id="diff", tests=("tests/mutation/hang_probe.py::test_two_long_byte_strings_are_equal",))
    (outcome,) = harness.run_all([probe], baseline=False, timeout=60.0, log=lambda _: None)
    assert outcome.status == "killed" and "test_two_long_byte_strings_are_equal" in outcome.killer, outcome
    assert "no result" not in outcome.detail
