"""TiltrotorParams: Table 1 in SI, validation naming the field, scaling for uncertainty."""

import dataclasses
import math

import numpy as np
import pytest

from tiltrotor_drake.model.params import PARAMETER_VECTOR_NAMES, TiltrotorParams


def test_table_1_in_si(params):
    assert params.m1 == 1.54727 and params.m2 == params.m3 == 0.22637 and params.m4 == 0.088
    assert math.isclose(params.total_mass, 2.08801, rel_tol=1e-12)
    assert math.isclose(params.beta, 5.0 * math.pi / 180.0)
    assert params.cable_length == 0.5 and params.gravity == 9.8 and params.drag_ratio == 0.0
    assert params.d2 == (0.0, -0.24673, 0.0069) and params.d3 == (0.0, 0.24673, 0.0069)
    assert params.friction == (0, 0, 0, 0, 0, 0, 0.30485, 0.30485, 0.005, 0.005)
    assert params.I2[1][1] == 0.021978
    assert len(params.as_vector()) == len(PARAMETER_VECTOR_NAMES)


@pytest.mark.parametrize(
    "field, value",
    [
        ("m1", -1.0),
        ("m4", 0.0),
        ("cable_length", 0.0),
        ("gravity", float("nan")),
        ("d1", (0.0, 0.0)),
        ("d2", (0.0, float("inf"), 0.0)),
        ("I1", ((1.0, 0.1, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))),  # not symmetric
        ("I3", ((1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, 1.0))),  # not positive definite
        ("friction", (0.0,) * 9),
        ("friction", (-0.1,) + (0.0,) * 9),
        ("beta", 2.0),
        ("m2", "heavy"),
    ],
)
def test_invalid_parameters_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        TiltrotorParams(**{field: value})


def test_scaled_multiplies_masses_and_inertias_only(params):
    up = params.scaled(1.3)
    assert math.isclose(up.total_mass, 1.3 * params.total_mass)
    np.testing.assert_allclose(np.array(up.I1), 1.3 * np.array(params.I1))
    np.testing.assert_allclose(np.array(up.I4), 1.3 * np.array(params.I4))
    assert up.d1 == params.d1 and up.cable_length == params.cable_length and up.friction == params.friction
    with pytest.raises(ValueError, match="factor"):
        params.scaled(0.0)


def test_params_are_frozen_and_accept_lists(params):
    with pytest.raises(dataclasses.FrozenInstanceError):
        params.m1 = 2.0  # type: ignore[misc]
    p = TiltrotorParams(d1=[0.0, 0.0, -0.1], I4=[1e-5, 1e-5, 1e-5])
    assert p.d1 == (0.0, 0.0, -0.1) and p.I4[2][2] == 1e-5
    assert hash(p) == hash(TiltrotorParams(d1=[0.0, 0.0, -0.1], I4=[1e-5, 1e-5, 1e-5]))


def test_implausible_inertias_are_named_and_warned_in_one_line():
    from tiltrotor_drake.model.params import ImplausibleInertiaWarning, implausible_inertias, warn_implausible_inertias

    table_1 = TiltrotorParams()
    assert implausible_inertias(table_1) == ["I1 (body)", "I2 (rotor_r)", "I3 (rotor_l)"]  # Table 1's, as printed
    plausible = table_1.replace(I1=(0.02, 0.015, 0.03), I2=(1e-3, 1e-3, 1.5e-3), I3=(1e-3, 1e-3, 2e-3))
    assert implausible_inertias(plausible) == []
    assert implausible_inertias(plausible.replace(I4=(1e-5, 1e-5, 2e-5))) == []  # the boundary: a flat disc
    assert implausible_inertias(plausible.replace(I4=(1e-5, 1e-5, 2.01e-5))) == ["I4 (load)"]
    with pytest.warns(ImplausibleInertiaWarning) as record:
        assert warn_implausible_inertias(table_1, "here", only=("I2",)) == ["I2 (rotor_r)"]
    assert len(record) == 1 and str(record[0].message).startswith("here: I2 (rotor_r): ") and "\n" not in str(
        record[0].message)


def test_source_sdf_is_carried_but_not_compared():
    a = TiltrotorParams().replace(source_sdf="v.sdf")
    assert a == TiltrotorParams() and hash(a) == hash(TiltrotorParams())
    assert a.scaled(1.3).source_sdf == "v.sdf" and a.replace(m1=2.0).source_sdf == "v.sdf"
