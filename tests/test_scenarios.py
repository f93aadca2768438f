"""Scenario schema: strict loading, one-line errors naming the field, overrides."""

import pytest

from tiltrotor_drake.control.qp import QpBackend
from tiltrotor_drake.experiments.scenarios import (
    ControllerKind,
    Scenario,
    chapter5_scenario,
    load_scenario,
    scenario_from_dict,
    table_4_steps,
)
from tiltrotor_drake.model.trajectories import Circle, Hover


def test_defaults_are_chapter_5():
    s = scenario_from_dict({})
    assert s.controller_kind() is ControllerKind.LQR and s.qp_solver() is QpBackend.CLARABEL
    assert s.controller.sample_time == 0.012 and s.controller.horizon == 5
    assert isinstance(s.trajectory.build(), Circle)
    assert s.initial.position == [3.0, 0.0, 1.0]


def test_control_horizon_defaults_per_controller():
    assert scenario_from_dict({"controller": {"kind": "i_ssmpc"}}).control_horizon() == 1
    assert scenario_from_dict({"controller": {"kind": "NI-SSMPC"}}).control_horizon() == 2


def test_table_4():
    steps = {s.dof: (s.value, s.time) for s in table_4_steps()}
    assert steps["z"] == (2.0, 50.0) and steps["alpha_l"] == (0.2, 60.0) and len(steps) == 10


def test_uncertainty_scales_only_the_plant():
    s = chapter5_scenario("lqr", uncertainty=0.3)
    assert s.plant_params().m1 == pytest.approx(1.3 * s.nominal_params().m1)
    assert s.plant_params().m4 == pytest.approx(1.3 * s.nominal_params().m4)
    assert s.plant_params().I2[1][1] == pytest.approx(1.3 * s.nominal_params().I2[1][1])
    assert s.plant_params().cable_length == s.nominal_params().cable_length


@pytest.mark.parametrize(
    "data, message",
    [
        ({"controler": {}}, r"^controler: unknown field"),
        ({"controller": {"horizon": "five"}}, r"^controller\.horizon: expected an integer"),
        ({"controller": {"kind": "pid"}}, r"^controller\.kind: unknown value 'pid'"),
        ({"duration": -1.0}, r"^duration: must be positive"),
        ({"controller": {"kind": "ni_ssmpc", "control_horizon": 9}}, r"^controller\.control_horizon"),
        ({"trajectory": {"circle": {"radius": -2}}}, r"^trajectory\.circle\.radius"),
        ({"trajectory": {"circle": {}, "hover": {}}}, r"^trajectory: give exactly one kind"),
        ({"disturbances": {"steps": [{"dof": "w", "value": 1, "time": 0}]}}, r"^disturbances\.steps\[0\]\.dof"),
        ({"uncertainty": {"mass_scale": 0}}, r"^uncertainty\.mass_scale"),
        ({"plant": {"model": "urdf"}}, r"^plant\.model"),
        ({"initial": {"state": [0.0, 1.0]}}, r"^initial\.state"),
        ({"visualization": {"meshcat": "yes"}}, r"^visualization\.meshcat: expected true/false"),
        ({"controller": {"integral_limit": "clip"}}, r"^controller\.integral_limit"),
        ({"controller": {"integral_bound": 0.0}}, r"^controller\.integral_bound"),
        ({"controller": {"terminal_cost": "big"}}, r"^controller\.terminal_cost"),
        ({"controller": {"constraint_horizon": -1}}, r"^controller\.constraint_horizon"),
        ({"controller": {"gain": "dlqr"}}, r"^controller\.gain: unknown value 'dlqr' \(choose one of: riccati, appendix_a2\)"),
        ({"controller": {"kind": "ni_ssmpc", "gain": "appendix_a2"}}, r"^controller\.gain: appendix_a2 is an LQR gain"),
        ({"controller": {"gain": "appendix_a2", "lqr_scheduled": True}}, r"^controller\.gain: .*lqr_scheduled"),
        ({"controller": {"gain": "appendix_a2", "sample_time": 0.01}}, r"^controller\.gain: .*0\.012"),
    ],
)
def test_bad_scenarios_give_one_line_errors(data, message):
    with pytest.raises(ValueError, match=message) as info:
        scenario_from_dict(data)
    assert "\n" not in str(info.value)


def test_overrides():
    s = scenario_from_dict({}, ["controller.horizon=8", "trajectory.hover.position=[0, 0, 2]", "controller.kind=i_ssmpc"])
    assert s.controller.horizon == 8 and s.controller_kind() is ControllerKind.I_SSMPC
    assert isinstance(s.trajectory.build(), Hover)
    with pytest.raises(ValueError, match="key=value"):
        scenario_from_dict({}, ["controller.horizon"])


def test_yaml_file_round_trip(tmp_path):
    s = chapter5_scenario("ni_ssmpc", -0.3, duration=20.0)
    path = tmp_path / "s.yaml"
    path.write_text(s.to_yaml())
    loaded = load_scenario(path)
    assert loaded == s
    assert isinstance(loaded, Scenario)


def test_file_errors_name_the_file(tmp_path):
    with pytest.raises(ValueError, match="no such scenario file"):
        load_scenario(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("duration: [1, 2\n")
    with pytest.raises(ValueError, match=r"bad\.yaml:2:1: not valid YAML"):  # file, line and column
        load_scenario(bad)
    typo = tmp_path / "typo.yaml"
    typo.write_text("controller:\n  horizn: 3\n")
    with pytest.raises(ValueError, match=r"typo\.yaml:2: controller\.horizn: unknown field"):  # and the line
        load_scenario(typo)
