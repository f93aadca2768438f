"""The documentation: CI builds the Sphinx site with warnings as errors, the README stays a user guide with
its two set-up commands, nothing points to a file outside the repository, and the generated scenario
reference lists every field of the schema."""

import dataclasses
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_ci_builds_the_docs_with_warnings_as_errors_after_the_tests():
    script = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    lines = script.splitlines()
    pytest_line = next(i for i, line in enumerate(lines) if line.strip() == "pytest")
    sphinx_line = next(i for i, line in enumerate(lines) if "python -m sphinx" in line)
    assert pytest_line < sphinx_line
    assert re.search(r'pip install --quiet -e "\.\[docs\]" && python -m sphinx -W --keep-going .*-b html docs ',
                     lines[sphinx_line])
    # a failed docs build fails the script, and so does a failed test run (its status first)
    assert "docs_status=1" in script and 'exit "$docs_status"' in script
    assert script.index('exit "$status"') < script.index('exit "$docs_status"')
    pyproject = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    docs_extra = next(line for line in pyproject.splitlines() if line.startswith("docs = ["))
    for package in ("sphinx", "myst-parser", "pydata-sphinx-theme"):
        assert f'"{package}>=' in docs_extra


def test_readme_is_a_user_guide_with_the_two_set_up_commands():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(readme.splitlines()) <= 250
    blocks = re.findall(r"```bash\n(.*?)```", readme, re.S)
    assert blocks[:2] == [
        'python3.11 -m venv .venv && . .venv/bin/activate && pip install -e ".[test]" && tiltrotor reproduce\n',
        "pytest\n",
    ]
    for page in re.findall(r"\]\((docs/[^)#]+)", readme):
        assert (ROOT / page).exists(), page


def test_nothing_points_to_a_file_outside_the_repository():
    try:
        files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    outside = re.compile("SEED" + "_NOTES|\\.\\./" + "seed/|/work/" + "shared")
    hits = []
    for name in files.splitlines():
        path = ROOT / name
        if path.suffix not in {".py", ".md", ".rst", ".yaml", ".toml", ".txt", ".ipynb"} or not path.is_file():
            continue
        text = path.read_text(encoding="utf-8", errors="replace")
        hits += [f"{name}:{n}" for n, line in enumerate(text.splitlines(), 1) if outside.search(line)]
    assert not hits


def _leaf_fields(cls, seen):
    from tiltrotor_drake.experiments.schema import _hints

    sys.path.insert(0, str(ROOT / "docs" / "_ext"))
    try:
        from scenario_schema import _block_of
    finally:
        sys.path.remove(str(ROOT / "docs" / "_ext"))
    for f in dataclasses.fields(cls):
        block, _ = _block_of(_hints(cls)[f.name])
        yield cls, f.name
        if block is not None and block not in seen:
            seen.add(block)
            yield from _leaf_fields(block, seen)


def test_the_scenario_reference_lists_every_field_of_every_block():
    pytest.importorskip("sphinx")
    sys.path.insert(0, str(ROOT / "docs" / "_ext"))
    try:
        from scenario_schema import schema_rst
    finally:
        sys.path.remove(str(ROOT / "docs" / "_ext"))
    from tiltrotor_drake.experiments.scenarios import Scenario

    text = "\n".join(schema_rst())
    sections = dict(re.findall(r"\.\. _schema-(\w+):\n(.*?)(?=\n\.\. _schema-|\Z)", text, re.S))
    fields = list(_leaf_fields(Scenario, {Scenario}))
    assert len(fields) > 100
    for cls, name in fields:
        assert f"   * - ``{name}``" in sections[cls.__name__], (cls.__name__, name)
