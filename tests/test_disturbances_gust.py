"""Wind gusts and the scenario disturbance source."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from tiltrotor_drake.systems.disturbances import DisturbanceSource, DisturbanceStep, WindGust


def test_gust_shape_closed_form():
    g = WindGust("y", start=2.0, duration=4.0, peak=1.5)
    assert g.value(1.9) == 0.0 and g.value(6.1) == 0.0
    assert g.value(4.0) == pytest.approx(1.5)  # peak at mid-gust
    assert quad(g.value, 2.0, 6.0)[0] == pytest.approx(0.5 * 1.5 * 4.0)  # impulse = peak·duration/2


def test_source_sums_steps_and_gusts():
    src = DisturbanceSource([DisturbanceStep("y", 1.0, 0.5)], [WindGust("y", 2.0, 4.0, 1.5), WindGust("psi", 0.0, 1.0, 0.2)])
    ctx = src.CreateDefaultContext()
    ctx.SetTime(4.0)
    out = src.get_output_port().Eval(ctx)
    assert out[1] == pytest.approx(0.5 + 1.5) and out[5] == 0.0 and np.count_nonzero(out) == 1
    ctx.SetTime(0.5)
    assert src.get_output_port().Eval(ctx)[5] == pytest.approx(0.1 * (1 - math.cos(math.pi)))


@pytest.mark.parametrize("kwargs, field", [({"duration": 0.0}, "duration"), ({"coordinate": "w"}, "coordinate"), ({"peak": math.nan}, "peak")])
def test_bad_gusts(kwargs, field):
    args = {"coordinate": "x", "start": 0.0, "duration": 1.0, "peak": 1.0, **kwargs}
    with pytest.raises(ValueError, match=field):
        WindGust(**args)
