"""Scenario schema: strict loading, one-line errors naming the field, overrides, Table 3's boxes."""

import math

import pytest

from tiltrotor_drake.control.constraints import Arena, StateBox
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
        ({"controller": {"integral_bound": 0.5}},
         r"^controller\.integral_bound: no longer a field: set controller\.state_box\.integral instead$"),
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


# ----------------------------------------------------------------------------- Table 3: arena and state box
def test_arena_and_state_box_defaults_are_table_3():
    """Table 3 of the dissertation: x, y in [-4, 4] m, z in [0, 5.5] m; ±30° (0.5236 rad) on the angles and on
    the heading error, 3 m/s, 3 rad/s, ±0.5 on the integral states."""
    s = scenario_from_dict({})
    assert (s.arena.x, s.arena.y, s.arena.z) == ([-4.0, 4.0], [-4.0, 4.0], [0.0, 5.5])
    box = s.state_box()
    assert isinstance(box, StateBox)
    assert (box.angle, box.heading_error, box.velocity, box.angular_rate, box.integral) == (0.5236, 0.5236, 3.0, 3.0, 0.5)
    arena = s.arena_box()
    assert isinstance(arena, Arena)
    assert arena.lower == (-4.0, -4.0, 0.0) and arena.upper == (4.0, 4.0, 5.5)
    assert s.controller.integral_bound == 0.5  # read-only: the integral entry of the state box


def test_arena_and_state_box_from_yaml_and_set(tmp_path):
    path = tmp_path / "boxes.yaml"
    path.write_text("arena:\n  x: [-2, 2]\n  z: [0.5, .inf]\ncontroller:\n  state_box: {angle: 0.3, integral: .inf}\n")
    s = load_scenario(path)
    assert s.arena_box() == Arena(x=(-2.0, 2.0), y=(-4.0, 4.0), z=(0.5, math.inf))
    assert s.state_box() == StateBox(angle=0.3, integral=math.inf)
    s = load_scenario(path, ["arena.y=[-.inf, 1]", "controller.state_box.velocity=2.5",
                             "controller.state_box.integral=0.01"])
    assert s.arena_box().y == (-math.inf, 1.0) and s.arena_box().x == (-2.0, 2.0)
    assert s.state_box() == StateBox(angle=0.3, velocity=2.5, integral=0.01) and s.controller.integral_bound == 0.01
    assert load_scenario(path, ["arena.x=[-.inf, .inf]"]).arena_box().x == (-math.inf, math.inf)
    assert scenario_from_dict(s.to_dict()) == s  # round trip, .inf included
    assert load_scenario(_written(tmp_path / "again.yaml", s.to_yaml())) == s


def _written(path, text):
    path.write_text(text)
    return path


@pytest.mark.parametrize("data, message", [
    ({"arena": {"x": [4, -4]}}, r"^arena\.x: must be \[lower, upper\] with lower < upper, got \[4\.0, -4\.0\]$"),
    ({"arena": {"z": [1.0, 1.0]}}, r"^arena\.z: must be \[lower, upper\] with lower < upper, got \[1\.0, 1\.0\]$"),
    ({"arena": {"y": [".inf", 1]}}, r"^arena\.y\[0\]: expected a number, got '\.inf'$"),
    ({"arena": {"y": [math.inf, math.inf]}}, r"^arena\.y: must be \[lower, upper\] with lower < upper"),
    ({"arena": {"x": [math.nan, 1.0]}}, r"^arena\.x\[0\]: must be finite or \.inf .*got nan$"),
    ({"arena": {"x": [0.0]}}, r"^arena\.x: must have 2 entries, got 1$"),
    ({"arena": {"x": 4.0}}, r"^arena\.x: expected a list, got 4\.0$"),
    ({"arena": {"zz": [0, 1]}}, r"^arena\.zz: unknown field \(did you mean 'z'\?\)$"),
    ({"arena": None}, r"^arena: expected a mapping, got null"),
    ({"controller": {"state_box": {"angle": 0.0}}},
     r"^controller\.state_box\.angle: must be positive \(\.inf disables it\), got 0\.0$"),
    ({"controller": {"state_box": {"velocity": -3.0}}}, r"^controller\.state_box\.velocity: must be positive"),
    ({"controller": {"state_box": {"integral": math.nan}}},
     r"^controller\.state_box\.integral: must be finite or \.inf \(\.inf disables it\), got nan$"),
    ({"controller": {"state_box": {"angular_rate": -math.inf}}}, r"^controller\.state_box\.angular_rate: must be finite"),
    ({"controller": {"state_box": {"heading_error": "wide"}}},
     r"^controller\.state_box\.heading_error: expected a number, got 'wide'$"),
    ({"controller": {"state_box": {"angel": 0.3}}},
     r"^controller\.state_box\.angel: unknown field \(did you mean 'angle'\?\)$"),
])
def test_bad_arena_and_state_box_values(data, message):
    with pytest.raises(ValueError, match=message) as info:
        scenario_from_dict(data)
    assert "\n" not in str(info.value)


def test_integral_bound_is_refused_with_its_replacement(tmp_path):
    with pytest.raises(ValueError, match=r"^controller\.integral_bound: .*set controller\.state_box\.integral instead$"):
        scenario_from_dict({}, ["controller.integral_bound=0.5"])
    path = _written(tmp_path / "old.yaml", "name: old\ncontroller:\n  kind: lqr\n  integral_bound: 0.5\n")
    with pytest.raises(ValueError, match=r"^old\.yaml:4: controller\.integral_bound: no longer a field: "
                                         r"set controller\.state_box\.integral instead$"):
        load_scenario(path)
