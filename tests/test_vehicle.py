"""A user's vehicle: the ``vehicle`` block (inline, a YAML file, an SDF), its validation and warning, the
SDF reader, the nominal design that follows it, and ``tiltrotor vehicle``."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from tiltrotor_drake.cli import main
from tiltrotor_drake.control.terminal_cost.cache import design_key
from tiltrotor_drake.errors import ConfigError
from tiltrotor_drake.experiments.diagram_config import closed_loop_config
from tiltrotor_drake.experiments.scenarios import load_scenario, scenario_from_dict
from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.model.params import ImplausibleInertiaWarning, TiltrotorParams
from tiltrotor_drake.model.vehicle import TILTROTOR_SDF_PATH, MakeTiltrotorSdf
from tiltrotor_drake.systems.closed_loop import MakeNominalDesign
from tiltrotor_drake.systems.vehicle_sdf import ReadVehicleSdf

#: Physically plausible principal moments (triangle inequality holds) [kg·m²].
PLAUSIBLE = [0.02, 0.015, 0.03]
FIELDS = ("m1", "m2", "m3", "m4", "d1", "d2", "d3", "I1", "I2", "I3", "I4", "beta", "cable_length", "gravity",
          "drag_ratio", "friction")


def _equal(a: TiltrotorParams, b: TiltrotorParams, rtol: float = 1e-12) -> None:
    for name in FIELDS:
        np.testing.assert_allclose(np.asarray(getattr(a, name)), np.asarray(getattr(b, name)), rtol=rtol,
                                   atol=1e-15, err_msg=name)


def test_block_sets_every_table_1_parameter() -> None:
    block = {"m1": 2.0, "m2": 0.3, "m3": 0.31, "m4": 0.2, "d1": [0.0, 0.0, -0.1], "d2": [0.0, -0.3, 0.01],
             "d3": [0.0, 0.3, 0.01], "I1": PLAUSIBLE, "I2": [0.001, 0.001, 0.0015], "I3": [0.001, 0.001, 0.0015],
             "I4": [1e-4, 1e-4, 1e-4, 1e-6, 0.0, 0.0], "beta": 0.1, "cable_length": 0.7, "gravity": 9.81,
             "drag_ratio": 0.01, "friction": [0.0] * 6 + [0.3, 0.3, 0.01, 0.01]}
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # plausible inertias: no warning
        params = scenario_from_dict({"vehicle": block}).nominal_params()
    for name, value in block.items():
        if name.startswith("I"):
            continue
        np.testing.assert_allclose(np.asarray(getattr(params, name)), value, err_msg=name)
    assert params.I1 == ((0.02, 0.0, 0.0), (0.0, 0.015, 0.0), (0.0, 0.0, 0.03))
    assert params.I4[0][1] == params.I4[1][0] == 1e-6
    assert scenario_from_dict({}).nominal_params() == TiltrotorParams()


def test_uncertainty_scales_the_users_vehicle() -> None:
    s = scenario_from_dict({"vehicle": {"m1": 2.0, "m4": 0.2}, "uncertainty": {"mass_scale": 1.3, "load_mass_scale": 2}})
    assert s.nominal_params().m1 == 2.0 and s.plant_params().m1 == pytest.approx(2.6)
    assert s.plant_params().m4 == pytest.approx(0.4) and s.nominal_params().m4 == 0.2


@pytest.mark.parametrize("block, message", [
    ({"m1": -1.0}, "vehicle.m1: must be positive"),
    ({"m4": 0.0}, "vehicle.m4: must be positive"),
    ({"cable_length": 0.0}, "vehicle.cable_length: must be positive"),
    ({"gravity": float("nan")}, "vehicle.gravity: must be"),
    ({"d2": [0.0, 1.0]}, "vehicle.d2: must have 3 entries"),
    ({"I1": [1.0, 2.0]}, "vehicle.I1: must have at least 3"),
    ({"I1": [1.0, 2.0, 3.0, 0.0]}, "vehicle.I1: must have 3 entries .* or 6"),
    ({"I2": [1.0, 1.0, 1.0, 0.0, 0.0, 5.0]}, "vehicle.I2: must be positive definite"),
    ({"I3": [1.0, -1.0, 1.0]}, "vehicle.I3: must be positive definite"),
    ({"beta": 2.0}, "vehicle.beta: must be in"),
    ({"friction": [0.0] * 9}, "vehicle.friction: must have 10 entries"),
    ({"friction": [-1.0] + [0.0] * 9}, r"vehicle.friction\[0\]: must be >= 0"),
    ({"mass": 2.0}, "vehicle.mass"),
    ({"sdf": "no_such_file.sdf"}, "vehicle.sdf: no such file"),
    ({"sdf": str(TILTROTOR_SDF_PATH), "m1": 1.0}, "vehicle.m1: given by vehicle.sdf"),
])
def test_bad_vehicles_are_refused_naming_the_field(block, message) -> None:
    with pytest.raises(ConfigError, match=message):
        scenario_from_dict({"vehicle": block})


def test_an_impossible_inertia_warns_in_one_line() -> None:
    with pytest.warns(ImplausibleInertiaWarning) as record:
        scenario_from_dict({"vehicle": {"I1": [0.01, 0.01, 0.05]}})
    (warning,) = record
    assert "\n" not in str(warning.message) and "vehicle: I1 (body)" in str(warning.message)
    assert "I2" not in str(warning.message)  # Table 1's own rotors: not the user's doing


def test_vehicle_file_and_sdf_paths_are_relative_to_the_scenario(tmp_path) -> None:
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "heavy.yaml").write_text("m1: 2.5\nI1: [0.02, 0.015, 0.03]\n", encoding="utf-8")
    (tmp_path / "run.yaml").write_text("vehicle: sub/heavy.yaml\nduration: 1.0\n", encoding="utf-8")
    assert load_scenario(tmp_path / "run.yaml").nominal_params().m1 == 2.5
    (tmp_path / "sub" / "v.sdf").write_text(MakeTiltrotorSdf(TiltrotorParams(m4=0.3)), encoding="utf-8")
    (tmp_path / "sub" / "sdf.yaml").write_text("sdf: v.sdf\ngravity: 9.81\n", encoding="utf-8")
    (tmp_path / "run2.yaml").write_text("vehicle: sub/sdf.yaml\n", encoding="utf-8")
    with pytest.warns(ImplausibleInertiaWarning, match="vehicle.sdf"):
        params = load_scenario(tmp_path / "run2.yaml").nominal_params()
    assert params.m4 == pytest.approx(0.3) and params.gravity == 9.81
    assert params.source_sdf == str((tmp_path / "sub" / "v.sdf").resolve())
    (tmp_path / "run3.yaml").write_text("vehicle: missing.yaml\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="missing.yaml"):
        load_scenario(tmp_path / "run3.yaml")


def test_read_vehicle_sdf_gives_table_1_without_drakes_warnings(caplog) -> None:
    params = ReadVehicleSdf(TILTROTOR_SDF_PATH)
    _equal(params, TiltrotorParams())
    assert "invalid inertia" not in caplog.text  # silenced: the vehicle block warns in one line instead


def test_read_vehicle_sdf_round_trips_another_vehicle(tmp_path) -> None:
    other = TiltrotorParams(m1=2.3, m3=0.3, d1=(0.002, 0.001, -0.09), d2=(0.003, -0.3, 0.01),
                            d3=(0.001, 0.29, 0.012), beta=0.12, cable_length=0.65,
                            I1=((0.02, 0.001, 0.0), (0.001, 0.015, 0.0005), (0.0, 0.0005, 0.03)),
                            friction=(0.0,) * 6 + (0.3, 0.28, 0.004, 0.006))
    path = tmp_path / "other.sdf"
    path.write_text(MakeTiltrotorSdf(other), encoding="utf-8")
    _equal(ReadVehicleSdf(path), other)


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace('name="gamma_1"', 'name="gamma_x"'), "no joint 'gamma_1'"),
    (lambda t: t.replace('<link name="load">', '<link name="payload">').replace("<child>load</child>",
                                                                                 "<child>payload</child>"),
     "no link 'load'"),
    (lambda t: t.replace("<xyz>1.0 0.0 0.0</xyz>", "<xyz>0.0 0.0 1.0</xyz>"), "joint 'gamma_1' must turn about"),
    (lambda t: t.replace("<sdf", "<sdf").replace("</model>", "</model", 1), "not valid"),
])
def test_read_vehicle_sdf_refuses_another_layout(tmp_path, edit, message) -> None:
    path = tmp_path / "bad.sdf"
    path.write_text(edit(MakeTiltrotorSdf()), encoding="utf-8")
    with pytest.raises(ValueError, match=message):
        ReadVehicleSdf(path)


def test_the_nominal_design_follows_the_vehicle() -> None:
    heavy = {"m1": 2.320905, "m2": 0.339555, "m3": 0.339555, "m4": 0.176}
    config = closed_loop_config(scenario_from_dict({"vehicle": heavy, "uncertainty": {"mass_scale": 1.1}}))
    assert config.nominal_params.m1 == 2.320905 and config.plant.params.m1 == pytest.approx(1.1 * 2.320905)
    assert config.sensor_loop.estimator.params == config.nominal_params
    design = MakeNominalDesign(config)
    assert design.params == config.nominal_params
    eq = hover_equilibrium(config.nominal_params)
    assert design.equilibrium.f_r == pytest.approx(eq.f_r) and eq.f_r > 1.5 * hover_equilibrium().f_r
    default = MakeNominalDesign(closed_loop_config(scenario_from_dict({})))
    assert not np.allclose(design.weights.as_vector(), default.weights.as_vector())
    assert not np.allclose(design.error_model.affine.B, default.error_model.affine.B)  # 1/m on the thrusts


def test_terminal_cost_cache_key_hashes_the_vehicle() -> None:
    from tiltrotor_drake.control.linearization import Weights
    from tiltrotor_drake.control.terminal_cost import TerminalCostSettings

    settings = TerminalCostSettings()
    weights = Weights.dissertation(hover_equilibrium())
    keys = {design_key(p, weights, settings) for p in (
        TiltrotorParams(), TiltrotorParams(m1=2.0), TiltrotorParams(beta=0.1), TiltrotorParams(gravity=9.81),
        TiltrotorParams(friction=(0.0,) * 6 + (0.3, 0.3, 0.005, 0.005)), TiltrotorParams(drag_ratio=0.01))}
    assert len(keys) == 6
    assert design_key(TiltrotorParams(source_sdf="x.sdf"), weights, settings) == design_key(
        TiltrotorParams(), weights, settings)


def test_cli_vehicle_prints_the_equilibrium_and_writes_the_sdf(tmp_path, capsys) -> None:
    vehicle = tmp_path / "v.yaml"
    vehicle.write_text("m1: 2.0\nI1: [0.02, 0.015, 0.03]\n", encoding="utf-8")
    out = tmp_path / "v.sdf"
    assert main(["vehicle", str(vehicle), "--sdf", str(out)]) == 0
    text = capsys.readouterr().out
    assert "m1            2 [kg]" in text and "Hover equilibrium" in text and "f_r" in text
    expected = TiltrotorParams(m1=2.0, I1=PLAUSIBLE)
    _equal(ReadVehicleSdf(out), expected)
    assert f"{hover_equilibrium(expected).f_r:14.7g}" in text
    assert main(["vehicle", "heavy_vehicle"]) == 0  # a scenario by name
    assert "total mass 3.176" in capsys.readouterr().out
    assert main(["vehicle"]) == 0 and "total mass 2.08801" in capsys.readouterr().out
    vehicle.write_text("m1: -2.0\n", encoding="utf-8")
    assert main(["vehicle", str(vehicle)]) == 2
    assert "v.yaml: m1: must be positive" in capsys.readouterr().err
