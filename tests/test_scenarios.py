"""Scenario schema: strict loading, one-line errors naming the field, overrides, Table 3's boxes."""

import math
import pathlib

import numpy as np
import pytest

from tiltrotor_drake.control.constraints import Arena, StateBox
from tiltrotor_drake.control.qp import QpBackend
from tiltrotor_drake.errors import ConfigError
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
    assert s.controller.state_box.integral == 0.5


def test_arena_and_state_box_from_yaml_and_set(tmp_path):
    path = tmp_path / "boxes.yaml"
    path.write_text("arena:\n  x: [-2, 2]\n  z: [0.5, .inf]\ncontroller:\n  state_box: {angle: 0.3, integral: .inf}\n"
                    "trajectory:\n  hover: {position: [0.0, 0.0, 1.0]}\n")  # inside the narrowed arena
    s = load_scenario(path)
    assert s.arena_box() == Arena(x=(-2.0, 2.0), y=(-4.0, 4.0), z=(0.5, math.inf))
    assert s.state_box() == StateBox(angle=0.3, integral=math.inf)
    s = load_scenario(path, ["arena.y=[-.inf, 1]", "controller.state_box.velocity=2.5",
                             "controller.state_box.integral=0.01"])
    assert s.arena_box().y == (-math.inf, 1.0) and s.arena_box().x == (-2.0, 2.0)
    assert s.state_box() == StateBox(angle=0.3, velocity=2.5, integral=0.01) and s.controller.state_box.integral == 0.01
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


# ----------------------------------------------------------------------------- the reference against the arena
DIAGRAMS = pathlib.Path(__file__).resolve().parents[1] / "diagrams"


def test_a_reference_that_leaves_the_arena_is_refused_at_load():
    assert load_scenario(DIAGRAMS / "hover_high.yaml").arena.z == [0.0, 8.0]  # raised to 8 m: loads
    with pytest.raises(ConfigError) as info:
        load_scenario(DIAGRAMS / "hover_high.yaml", ["arena.z=[0,5.5]"])
    assert str(info.value) == ("hover_high.yaml: arena.z: the reference reaches z = 6.50 m at t = 0.00 s, above the "
                               "arena's 5.50 m (raise arena.z or move the trajectory)")


@pytest.mark.parametrize("data, message", [
    # the circle of (5.1) spans x in [-3, 3]: its leftmost point at t = T/2
    ({"arena": {"x": [-2.5, 4.0]}}, r"^arena\.x: the reference reaches x = -3\.00 m at t = 50\.00 s, below the "
                                    r"arena's -2\.50 m \(lower arena\.x or move the trajectory\)$"),
    # a helix climbing 5 cm/s from 1 m crosses 5.5 m at 90 s: the worst excursion is at the end of the run
    ({"duration": 100.0, "trajectory": {"helix": {}}}, r"^arena\.z: the reference reaches z = 6\.00 m at t = 100\.00 s"),
    # a waypoint outside, passed at its time (a segment end)
    ({"duration": 10.0, "trajectory": {"waypoints": {"points": [[0, 0, 1], [0, 4.2, 1], [0, 0, 1]],
                                                     "durations": [3.33, 3.33]}}},
     r"^arena\.y: the reference reaches y = 4\.20 m at t = 3\.33 s, above the arena's 4\.00 m"),
])
def test_the_arena_check_names_axis_time_and_bound(data, message):
    with pytest.raises(ConfigError, match=message) as info:
        scenario_from_dict(data)
    assert "\n" not in str(info.value)


def test_an_open_or_widened_arena_takes_the_reference():
    assert scenario_from_dict({"trajectory": {"helix": {}}, "arena": {"z": [0.0, math.inf]}})
    assert scenario_from_dict({"trajectory": {"helix": {}}}, ["arena.z=[0, .inf]"])
    assert scenario_from_dict({"duration": 60.0, "trajectory": {"helix": {}}})  # 4 m at the end: inside


def test_every_shipped_scenario_loads_inside_its_arena():
    for path in sorted(DIAGRAMS.glob("*.yaml")):
        load_scenario(path)


def test_the_cli_refuses_a_reference_outside_the_arena_with_exit_2(capsys):
    from tiltrotor_drake.cli import main

    assert main(["run", str(DIAGRAMS / "hover_high.yaml"), "--set", "arena.z=[0,5.5]", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "arena.z: the reference reaches z = 6.50 m at t = 0.00 s" in err[0]


# ----------------------------------------------------------------------------- the new trajectory and initial fields
def test_heading_and_fly_through_fields_from_yaml_and_set(tmp_path):
    path = _written(tmp_path / "fly.yaml", "duration: 12\ntrajectory:\n  waypoints:\n"
                    "    points: [[0, 0, 1], [1, 0, 1], [1, 1, 1]]\n    durations: [6, 6]\n    fly_through: true\n")
    s = load_scenario(path)
    wp = s.trajectory.build()
    assert wp.fly_through and not wp.face_velocity
    wp = load_scenario(path, ["trajectory.waypoints.face_velocity=true",
                              "trajectory.waypoints.yaw_offset=0.5"]).trajectory.build()
    assert wp.face_velocity and wp.yaw_offset == 0.5
    for kind in ("circle", "lemniscate", "helix"):
        built = scenario_from_dict({"duration": 10.0}, [f"trajectory.{kind}.face_velocity=true",
                                                        f"trajectory.{kind}.yaw_offset=-0.25"]).trajectory.build()
        assert built.face_velocity and built.yaw_offset == -0.25
    s = scenario_from_dict({}, ["initial.yaw=3.0", "initial.yaw_rate=0.1"])
    assert (s.initial.yaw, s.initial.yaw_rate) == (3.0, 0.1)
    assert scenario_from_dict(s.to_dict()) == s


@pytest.mark.parametrize("data, message", [
    ({"trajectory": {"circle": {"face_velocity": "yes please"}}}, r"^trajectory\.circle\.face_velocity: expected true"),
    ({"trajectory": {"circle": {"yaw": 1.0, "face_velocity": True}}},
     r"^trajectory\.circle\.face_velocity: the heading faces the velocity, so a yaw cannot be given too"),
    ({"trajectory": {"lemniscate": {"yaw_offset": 0.5}}},
     r"^trajectory\.lemniscate\.yaw_offset: applies with face_velocity: true only"),
    ({"trajectory": {"helix": {"face_velocity": True, "yaw_offset": math.inf}}},
     r"^trajectory\.helix\.yaw_offset: must be finite"),
    ({"trajectory": {"waypoints": {"fly_through": 1}}}, r"^trajectory\.waypoints\.fly_through: expected true/false"),
    ({"trajectory": {"waypoints": {"yaws": [0, 1], "face_velocity": True}}},
     r"^trajectory\.waypoints\.face_velocity: the heading faces the velocity"),
    ({"trajectory": {"waypoints": {"points": [[0, 0, 1], [0, 0, 2]], "fly_through": True, "face_velocity": True}}},
     r"^trajectory\.waypoints\.face_velocity: the path's horizontal speed is"),
    ({"initial": {"yaw": "north"}}, r"^initial\.yaw: expected a number, got 'north'$"),
    ({"initial": {"yaw_rate": math.nan}}, r"^initial\.yaw_rate: must be finite"),
    ({"initial": {"state": [0.0] * 20, "yaw": 1.0}}, r"^initial\.yaw: initial\.state gives the whole state"),
    ({"initial": {"state": [0.0] * 20, "yaw_rate": 1.0}}, r"^initial\.yaw_rate: initial\.state gives the whole state"),
])
def test_bad_heading_and_initial_fields(data, message):
    with pytest.raises(ValueError, match=message) as info:
        scenario_from_dict(data)
    assert "\n" not in str(info.value)


def test_initial_yaw_and_rate_set_the_initial_state():
    from tiltrotor_drake.experiments.diagram_config import closed_loop_config
    from tiltrotor_drake.model.equilibrium import hover_equilibrium
    from tiltrotor_drake.systems.closed_loop import InitialState

    base = {"trajectory": {"hover": {"position": [0.0, 0.0, 1.5], "yaw": 3.0}},
            "initial": {"position": [0.0, 0.0, 1.5], "at_equilibrium": True, "load_offset": [0.1, 0.0],
                        "velocity": [0.2, 0.0, 0.0]}}
    eq = hover_equilibrium()
    plain = InitialState(closed_loop_config(scenario_from_dict(base)).initial, eq)
    yawed = InitialState(closed_loop_config(scenario_from_dict(base, ["initial.yaw=3.0", "initial.yaw_rate=0.2"])).initial, eq)
    assert yawed[5] == 3.0 and yawed[15] == 0.2 and plain[5] == 0.0 and plain[15] == 0.0
    others = [i for i in range(20) if i not in (5, 15)]
    np.testing.assert_array_equal(yawed[others], plain[others])  # position, equilibrium angles, load offset, velocity
    assert closed_loop_config(scenario_from_dict(base)).initial.state is None  # without a heading: as before


@pytest.mark.slow
def test_a_hover_at_3_rad_started_with_initial_yaw_has_no_heading_error():
    from tiltrotor_drake.experiments.simulate import run_scenario

    s = load_scenario(DIAGRAMS / "hover_yawed.yaml", ["duration=1.0"])
    frame = run_scenario(s).frame
    error = np.angle(np.exp(1j * (frame["psi"] - frame["psi_ref"])))
    assert abs(error[0]) < 1e-12 and np.max(np.abs(error)) < 1e-3
    assert np.max(np.abs(frame[["x", "y"]].to_numpy())) < 1e-3
