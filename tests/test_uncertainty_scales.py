"""Each uncertainty scale alone changes exactly the parameters it names, by its factor, in the simulated
plant only (the controller keeps the nominal model)."""

import dataclasses

import numpy as np
import pytest

from tiltrotor_drake.experiments.diagram_config import closed_loop_config
from tiltrotor_drake.experiments.scenarios import scenario_from_dict
from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.systems.closed_loop import MakePlant

#: scale → the TiltrotorParams fields it multiplies (UncertaintyConfig's docstring, Section 5.4).
SCALED_FIELDS = {
    "mass_scale": {"m1", "m2", "m3"},
    "inertia_scale": {"I1", "I2", "I3"},
    "load_mass_scale": {"m4", "I4"},
    "cable_length_scale": {"cable_length"},
}


@pytest.mark.parametrize("scale", sorted(SCALED_FIELDS))
def test_one_scale_changes_only_its_parameters(scale):
    k = 1.3
    s = scenario_from_dict({"uncertainty": {scale: k}})
    nominal, plant = TiltrotorParams(), s.plant_params()
    assert s.nominal_params() == nominal
    for f in dataclasses.fields(TiltrotorParams):
        a, b = np.asarray(getattr(nominal, f.name), dtype=float), np.asarray(getattr(plant, f.name), dtype=float)
        if f.name in SCALED_FIELDS[scale]:
            np.testing.assert_allclose(b, k * a, rtol=1e-15, atol=0, err_msg=f"{scale} must scale {f.name}")
            assert np.any(a != 0)  # a zero field would make the check vacuous
        else:
            np.testing.assert_array_equal(b, a, err_msg=f"{scale} must not change {f.name}")


@pytest.mark.parametrize("model", ["euler_lagrange", "multibody"])
def test_the_simulated_plant_gets_the_scaled_parameters(model):
    s = scenario_from_dict({"plant": {"model": model}, "uncertainty": {"cable_length_scale": 1.2, "mass_scale": 0.8}})
    plant = MakePlant(closed_loop_config(s).plant)
    assert plant.params == s.plant_params() != s.nominal_params()
    assert plant.params.cable_length == pytest.approx(1.2 * 0.5, rel=1e-15)
