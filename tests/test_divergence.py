"""The divergence monitor: each of its limits stops the run with status ``diverged`` and says which; just
inside the limits the run goes on. The limits (simulate.py): 25 m from the reference, 2.5 rad on φ, θ, α, γ."""

import numpy as np
import pytest

from tiltrotor_drake.experiments.scenarios import scenario_from_dict
from tiltrotor_drake.experiments.simulate import run_scenario
from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.model.params import STATE_NAMES

REFERENCE = [0.0, 0.0, 1.0]


def _run(offset=(0.0, 0.0, 0.0), angle: str | None = None, value: float = 0.0, duration: float = 0.06):
    """LQR hovering at REFERENCE, started at REFERENCE + offset (and one angle set), for ``duration`` s."""
    x = hover_equilibrium().state([r + o for r, o in zip(REFERENCE, offset)])
    if angle is not None:
        x[STATE_NAMES.index(angle)] = value
    return run_scenario(scenario_from_dict({"duration": duration, "trajectory": {"hover": {"position": REFERENCE}},
                                            "initial": {"state": [float(v) for v in x]}}))


@pytest.mark.parametrize("axis", [0, 1, 2], ids=["x", "y", "z"])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_position_limit(axis, sign):
    offset = np.zeros(3)
    offset[axis] = sign * 25.5
    far = _run(offset)
    assert far.status == "diverged" and far.reason.startswith("position 25.5 m from the reference"), far.reason
    assert far.simulated_time == 0.0  # stopped at the first check
    offset[axis] = sign * 24.5
    near = _run(offset)
    assert near.status == "ok" and near.simulated_time == pytest.approx(0.06), near.reason


@pytest.mark.parametrize("angle", ["phi", "theta", "alpha_r", "alpha_l", "gamma_1", "gamma_2"])
def test_angle_limit(angle):
    over = _run(angle=angle, value=-2.55)
    assert over.status == "diverged" and over.reason.startswith("angle 2.55 rad"), over.reason
    under = _run(angle=angle, value=2.45, duration=0.012)  # one controller sample: not yet past 2.5 rad
    assert under.status == "ok", under.reason


def test_yaw_is_not_limited():
    """ψ is a free heading (a reference may turn many times): 3 rad of yaw is not a divergence."""
    run = _run(angle="psi", value=3.0)
    assert run.status == "ok", run.reason


def test_non_finite_state(monkeypatch):
    x = [float(v) for v in hover_equilibrium().state(REFERENCE)]
    scenario = scenario_from_dict({"duration": 0.06, "trajectory": {"hover": {"position": REFERENCE}},
                                   "initial": {"state": x}})
    with pytest.raises(ValueError, match=r"initial\.state\[13\]: must be finite"):  # a scenario cannot say NaN ...
        scenario_from_dict({"initial": {"state": x[:13] + [float("nan")] + x[14:]}})
    # ... so the monitor's non-finite branch is reached past the load-time validation
    scenario.initial.state[STATE_NAMES.index("phi_dot")] = float("nan")
    monkeypatch.setattr(type(scenario), "validate", lambda self: self)
    run = run_scenario(scenario)
    assert run.status == "diverged" and run.reason == "non-finite state at t = 0.000 s", (run.status, run.reason)
