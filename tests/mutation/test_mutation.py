"""The mutation check in CI: every curated mutation of the wiring layers is killed by its tests.

The full run (`test_every_mutation_is_killed`) takes a few minutes; `python -m tests.mutation.harness`
runs it by hand and prints the table.
"""

from __future__ import annotations

import dataclasses
import pathlib

import pytest

from tests.mutation import harness

MUTATIONS = harness.load_mutations()
#: The layers the mutations must cover, by the package folder or module they live in.
LAYERS = ("experiments/metrics.py", "experiments/scenarios/", "systems/closed_loop.py", "experiments/simulate.py",
          "experiments/sweep.py", "sensing/", "systems/mpc_controller.py")


def test_every_mutation_still_applies_to_the_code():
    """A snippet moved or rewritten by a refactor fails here, at once, instead of silently testing nothing."""
    assert len(MUTATIONS) >= 25
    problems = harness.snippet_problems(harness.ROOT, MUTATIONS) | harness.test_files_missing(harness.ROOT, MUTATIONS)
    assert not problems, "re-target these entries of tests/mutation/mutations.yaml: " + repr(problems)
    for layer in LAYERS:
        assert any(layer in m.file for m in MUTATIONS), f"no mutation in {layer}"


def test_malformed_entries_are_rejected(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text("- {id: a, file: f.py, original: x, replacement: x, tests: [t.py]}\n")
    with pytest.raises(ValueError, match="replacement equals original"):
        harness.load_mutations(path)
    path.write_text("- {id: a, file: f.py, original: x, replacement: y, tests: t.py}\n")
    with pytest.raises(ValueError, match="tests"):
        harness.load_mutations(path)


@pytest.mark.slow
def test_harness_reports_survivors_and_stale_snippets():
    """The harness itself: a harmless edit survives, a stale snippet is 'missing', a real bug is killed."""
    base = next(m for m in MUTATIONS if m.id == "metrics-mse-without-reference")
    harmless = dataclasses.replace(base, id="harmless", replacement=base.original + " + 0.0")  # same values
    stale = dataclasses.replace(base, id="stale", original=base.original + " + 1.0")
    outcomes = {o.mutation.id: o for o in harness.run_all([base, harmless, stale], baseline=False, log=lambda _: None)}
    assert outcomes[base.id].status == "killed" and "test_mse_closed_forms" in outcomes[base.id].killer
    assert outcomes["harmless"].status == "survived"
    assert outcomes["stale"].status == "missing"
    assert (harness.ROOT / base.file).read_text().count(base.original) == 1  # the working tree is untouched


@pytest.mark.slow
def test_every_mutation_is_killed(capsys):
    outcomes = harness.run_all(MUTATIONS, jobs=2, log=lambda _: None)  # two copies: the 2 cores of CI
    table = harness.markdown(outcomes)
    with capsys.disabled():
        print("\n" + table)
    survivors = [f"{o.mutation.id}: {o.status} {o.detail}" for o in outcomes if o.status != "killed"]
    assert not survivors, "\n".join(survivors)
    assert pathlib.Path(harness.ROOT / "tiltrotor_drake").is_dir()


@pytest.mark.slow
def test_a_run_that_hangs_in_the_fork_server_is_run_again_and_a_real_hang_is_a_timeout():
    """A forked child that hangs (it inherits what its parent held at the fork) is no verdict on the mutation:
    the run is repeated in a new interpreter, which decides it; tests that hang there too are a timeout. Both
    outcomes carry the stacks of the hung run (pytest's faulthandler), so a CI log says where it hung."""
    probe = harness.Mutation("probe", "tests/mutation/hang_probe.py", 'PROBE = "unmutated"', 'PROBE = "mutated"',
                             ("tests/mutation/hang_probe.py::test_hangs_only_in_a_fork_server_child",))
    hang = dataclasses.replace(probe, id="hang", tests=("tests/mutation/hang_probe.py::test_hangs_everywhere",))
    outcomes = {o.mutation.id: o for o in harness.run_all([probe, hang], baseline=False, timeout=12.0,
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
    probe = harness.Mutation("diff", "tests/mutation/hang_probe.py", 'PROBE = "unmutated"', 'PROBE = "mutated"',
                             ("tests/mutation/hang_probe.py::test_two_long_byte_strings_are_equal",))
    (outcome,) = harness.run_all([probe], baseline=False, timeout=20.0, log=lambda _: None)
    assert outcome.status == "killed" and "test_two_long_byte_strings_are_equal" in outcome.killer, outcome
    assert "no result" not in outcome.detail
