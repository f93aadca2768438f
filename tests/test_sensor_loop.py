"""Sensors → estimator → link → controller → link → plant, in the closed loop.

The reduction check: with noise-free sensors read continuously (infinite rates) and a
link with no loss and no delay, the loop on estimated states is the full-state loop.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest

from tiltrotor_drake.experiments.scenarios import chapter5_scenario, load_scenario, scenario_from_dict
from tiltrotor_drake.experiments.simulate import run_scenario
from tiltrotor_drake.model.params import STATE_NAMES

DIAGRAMS = pathlib.Path(__file__).parent.parent / "diagrams"


def ideal_sensors() -> dict:
    inf = math.inf
    return {
        "enabled": True,
        "imu": {"rate_hz": inf, "attitude_std": 0.0, "gyro_std": 0.0, "gyro_bias_std": 0.0},
        "sonar": {"rate_hz": inf, "noise_std": 0.0},
        "position": {"rate_hz": inf, "noise_std": 0.0},
        "encoders": {"rate_hz": inf, "resolution": 0.0, "velocity_std": 0.0, "lowpass_hz": inf},
        "camera": {"rate_hz": inf, "noise_px": 0.0, "quantize": False},
    }


def _base(controller: str, duration: float) -> dict:
    data = chapter5_scenario(controller, duration=duration).to_dict()
    data["controller"]["qp_solver"] = "daqp"
    return data


@pytest.mark.parametrize("controller", ["lqr", "ni_ssmpc", "i_ssmpc"])
def test_ideal_sensors_estimator_and_link_reduce_to_the_full_state_loop(controller):
    full = run_scenario(scenario_from_dict(_base(controller, 2.0)))
    data = _base(controller, 2.0)
    data["sensors"] = ideal_sensors()
    data["estimation"] = {"rate_hz": 1.0 / 0.012}  # updates at the controller's instants
    data["link"] = {"enabled": True}
    est = run_scenario(scenario_from_dict(data))
    assert full.status == est.status == "ok"
    names = list(STATE_NAMES) + ["f_r", "f_l", "tau_r", "tau_l"]
    diff = np.abs(full.frame[names].to_numpy() - est.frame[names].to_numpy()).max()
    assert diff <= 1e-13, diff  # measured ≤ 1.3e-14 (round-off of the estimator's exact-measurement update)
    # The estimate equals the truth at every logged sample, and every packet got through.
    err = np.abs(est.frame[[f"{n}_est" for n in STATE_NAMES]].to_numpy() - est.frame[list(STATE_NAMES)].to_numpy())
    assert err.max() <= 1e-15  # measured ≤ 1.4e-17: the exact measurements are imposed
    assert est.frame["link_sensors_timeouts"].iloc[-1] == 0 and est.frame["link_control_timeouts"].iloc[-1] == 0
    assert est.frame["link_sensors_sent"].iloc[-1] == est.frame["link_sensors_received"].iloc[-1] > 100


def test_noisy_sensors_change_the_run_and_are_reproducible():
    data = _base("ni_ssmpc", 1.0)
    data["sensors"] = {"enabled": True}
    a = run_scenario(scenario_from_dict(data)).frame
    b = run_scenario(scenario_from_dict(data)).frame
    np.testing.assert_array_equal(a[list(STATE_NAMES)].to_numpy(), b[list(STATE_NAMES)].to_numpy())
    data["seed"] = 1
    c = run_scenario(scenario_from_dict(data)).frame
    assert np.abs(a["x"].to_numpy() - c["x"].to_numpy()).max() > 1e-7
    assert np.abs(a["x_est"] - a["x"]).max() > 0  # the controller sees an estimate, not the truth


def test_defaults_leave_the_loop_unchanged():
    results = run_scenario(chapter5_scenario("lqr", duration=0.5))
    assert not any(c.endswith("_est") or c.startswith("link_") for c in results.frame.columns)
    systems = results.closed_loop.systems
    assert "estimator" not in systems and "sensor_link" not in systems


def test_new_scenarios_load_and_expose_estimate_and_link_columns():
    s = load_scenario(DIAGRAMS / "hover_camera_10hz_loss20.yaml", ["duration=1.2"])
    assert s.sensors.enabled and s.link.enabled and s.link_loss_model().value == "gilbert_elliott"
    frame = run_scenario(s).frame
    assert {"gamma_1_est", "gamma_1_cam", "link_sensors_timeouts", "link_control_timeouts"} <= set(frame.columns)
    sent, lost = frame["link_control_sent"].iloc[-1], frame["link_control_lost"].iloc[-1]
    assert sent == 100 and 0 < lost < 60
    assert load_scenario(DIAGRAMS / "ch5_ni_ssmpc_sensors.yaml").sensors.camera.rate_hz == 10.0


@pytest.mark.parametrize("override, match", [
    ("sensors.camera.rate_hz=0", "sensors.camera.rate_hz"),
    ("sensors.imu.gyro_std=-1", "sensors.imu.gyro_std"),
    ("estimation.rate_hz=100", "estimation.rate_hz"),
    ("link.directions=sideways", "link.directions"),
    ("link.loss_model=markov", "link.loss_model"),
    ("sensors.camera.fps=30", "sensors.camera.fps: unknown field"),
])
def test_bad_sensor_loop_settings_name_the_field(override, match):
    data = _base("lqr", 1.0)
    data["sensors"] = {"enabled": True}
    data["link"] = {"enabled": True}
    with pytest.raises(ValueError, match=match):
        scenario_from_dict(data, [override])


def test_loss_rate_and_camera_rate_are_sweep_dimensions():
    from tiltrotor_drake.experiments.sweep import make_cases, spec_from_dict

    base = _base("lqr", 1.0)
    base["sensors"] = {"enabled": True}
    base["link"] = {"enabled": True}
    spec, base = spec_from_dict({"name": "s", "samples": 3, "base_scenario": base, "distributions": [
        {"path": "link.loss_probability", "kind": "uniform", "low": 0.0, "high": 0.3},
        {"path": "sensors.camera.rate_hz", "kind": "uniform", "low": 5.0, "high": 30.0}]})
    cases = make_cases(spec, base)
    losses = [c["scenario"]["link"]["loss_probability"] for c in cases]
    rates = [c["scenario"]["sensors"]["camera"]["rate_hz"] for c in cases]
    assert len(set(losses)) == 3 and all(0 <= v <= 0.3 for v in losses) and all(5 <= v <= 30 for v in rates)
    scenario_from_dict(cases[0]["scenario"])  # every case is a valid scenario
