"""Scenarios by name from any directory, tiltrotor list, YAML errors with lines, the sweep example file."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import pytest
import yaml

from tiltrotor_drake.experiments.scenarios import find_scenario, list_scenarios, load_scenario, names

REPO = pathlib.Path(__file__).resolve().parent.parent
DIAGRAMS = REPO / "diagrams"


def test_every_diagram_is_listed_with_its_description():
    listed = {name: (description, path) for name, description, path in list_scenarios()}
    files = sorted(DIAGRAMS.glob("*.yaml"))
    assert sorted(listed) == [p.stem for p in files]  # sweeps/ holds sweep specifications, not scenarios
    for path in files:
        data = yaml.safe_load(path.read_text())
        assert listed[path.stem][0] == data["description"].splitlines()[0]


@pytest.mark.parametrize("given, suggested", [("helx", "helix"), ("helix.yml", "helix"),
                                              ("ch5_lqr_nominl", "ch5_lqr_nominal"), ("zzzz", None)])
def test_a_misspelt_name_gets_the_closest_embedded_one(tmp_path, monkeypatch, given, suggested):
    from tiltrotor_drake.errors import ConfigError

    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError) as info:
        find_scenario(given)
    message = str(info.value)
    assert message.startswith(f"{given}: no such scenario file") and "(embedded: " in message
    assert ("did you mean" in message) == (suggested is not None)
    if suggested:
        assert f"(did you mean {suggested!r}?)" in message


def test_load_by_name_from_another_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert load_scenario("helix").name == "helix"
    assert load_scenario("helix.yaml").name == "helix"
    assert load_scenario(DIAGRAMS / "hover_gust.yaml").name == "hover_gust"  # a path still works
    local = tmp_path / "helix.yaml"  # a file in the working directory wins over the embedded one
    local.write_text("name: my_helix\nduration: 30.0\ntrajectory: {helix: {}}\n")  # climbs 1.5 m: inside the arena
    assert load_scenario("helix.yaml").name == "my_helix"
    with pytest.raises(ValueError, match="embedded: ch5_i_ssmpc_minus30"):
        load_scenario("no_such_scenario")


def test_packaged_copy_is_used_without_a_checkout(tmp_path, monkeypatch):
    """An installed wheel has no diagrams/ next to it, only tiltrotor_drake/scenario_files/."""
    packaged = tmp_path / "scenario_files"
    packaged.mkdir()
    (packaged / "only_here.yaml").write_text("name: only_here\ndescription: from the wheel\n")
    monkeypatch.setattr(names, "SOURCE_SCENARIO_DIR", tmp_path / "absent")
    monkeypatch.setattr(names, "PACKAGED_SCENARIO_DIR", packaged)
    assert find_scenario("only_here") == packaged / "only_here.yaml"
    assert [(n, d) for n, d, _ in list_scenarios()] == [("only_here", "from the wheel")]


@pytest.mark.slow
def test_cli_list_and_run_by_name_from_another_directory(tmp_path):
    out = subprocess.run([sys.executable, "-m", "tiltrotor_drake.cli", "list", "--json"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "ch5_ni_ssmpc_nominal" in [row["name"] for row in json.loads(out.stdout)]
    out = subprocess.run([sys.executable, "-m", "tiltrotor_drake.cli", "run", "hover_gust", "--set", "duration=0.2",
                          "--no-progress"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("hover_gust: ok")


def test_yaml_errors_name_file_and_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\ncontroller:\n  kind: lqr\n  horizon: five\n")
    with pytest.raises(ValueError, match=r"^bad\.yaml:4: controller\.horizon: expected an integer"):
        load_scenario(bad)
    bad.write_text("name: x\ndisturbances:\n  steps:\n    - {dof: x, value: 1.0, time: 1.0}\n    - {dof: q, value: 1.0}\n")
    with pytest.raises(ValueError, match=r"^bad\.yaml:5: disturbances\.steps\[1\]\.dof"):
        load_scenario(bad)
    # An error in a --set override is not blamed on a line of the file.
    bad.write_text("name: x\ncontroller:\n  kind: lqr\n")
    with pytest.raises(ValueError, match=r"^bad\.yaml: controller\.horizon: expected an integer"):
        load_scenario(bad, ["controller.horizon=five"])
    # The README's old sweep example: [ ] inside a flow mapping is not valid YAML.
    bad.write_text("name: x\nlist:\n  - {path: disturbances.steps[2].value, kind: uniform}\n")
    with pytest.raises(ValueError, match=rf"^{bad}:3:\d+: not valid YAML"):
        load_scenario(bad)


@pytest.mark.slow
def test_robustness_sweep_example_loads_and_runs(tmp_path):
    """diagrams/sweeps/robustness.yaml (the README's example) is valid and runs a few samples."""
    from tiltrotor_drake.experiments.sweep import load_sweep_spec, run_sweep

    spec, base = load_sweep_spec(DIAGRAMS / "sweeps" / "robustness.yaml")
    assert spec.controllers == ["lqr", "i_ssmpc", "ni_ssmpc"] and len(spec.distributions) == 4
    assert spec.distributions[3].path == "disturbances.steps[2].value"
    spec.samples, spec.controllers, base["duration"] = 2, ["lqr"], 0.5
    frame = run_sweep(spec, base, tmp_path / "sweep", workers=1, progress=False)
    assert len(frame) == 2 and set(frame["status"]) == {"ok"}
