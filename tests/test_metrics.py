"""Metrics against closed forms on synthetic signals."""

import numpy as np
import pandas as pd
import pytest

from tiltrotor_drake.experiments.metrics import (
    commanded_input_violations,
    compute_metrics,
    input_violations,
    mse,
    state_violations,
    total_variation,
)
from tiltrotor_drake.model.params import COORDINATE_NAMES, INPUT_NAMES, STATE_NAMES


def synthetic_frame(n=10001, T=100.0):
    t = np.linspace(0.0, T, n)
    data = {"time": t}
    for name in STATE_NAMES:
        data[name] = np.zeros(n)
    for c in COORDINATE_NAMES:
        data[f"{c}_ref"] = np.zeros(n)
    data["x"] = 0.1 * np.sin(2 * np.pi * t / 10.0)  # MSE = A²/2 over whole periods
    data["z"] = np.full(n, 2.0)
    data["z_ref"] = np.full(n, 1.5)  # constant error 0.5 → MSE 0.25
    data["f_r"] = 10.0 + np.sign(np.sin(2 * np.pi * t / 20.0 + 0.3))  # square wave ±1, switching at t = 9.05 + 10k
    data["f_l"] = np.full(n, 10.0)
    data["tau_r"] = np.linspace(0.0, 1.0, n)  # monotone ramp → TV = 1
    data["tau_l"] = np.zeros(n)
    return pd.DataFrame(data)


def test_mse_closed_forms():
    m = mse(synthetic_frame())
    assert m["x"] == pytest.approx(0.1**2 / 2, rel=1e-3)
    assert m["z"] == pytest.approx(0.25)
    assert m["y"] == 0.0


def test_total_variation_closed_forms():
    tv = total_variation(synthetic_frame())
    assert tv["f_r"] == pytest.approx(2.0 * 10)  # 10 switches of 2 N in 100 s
    assert tv["tau_r"] == pytest.approx(1.0)
    assert tv["f_l"] == 0.0


def test_violations():
    f = synthetic_frame()
    assert input_violations(f)["input_violation_count"] == 0
    f.loc[5, "f_l"] = 17.5
    f.loc[6, "tau_l"] = -2.25
    v = input_violations(f)
    assert v["input_violation_count"] == 2 and v["input_violation_max"] == pytest.approx(0.5)
    assert state_violations(f)["state_violation_count"] == 0
    f.loc[7, "theta"] = 0.6
    assert state_violations(f)["state_violation_max"] == pytest.approx(0.6 - 0.5236)


def test_commanded_inputs_beyond_bounds_are_counted_apart_from_the_applied_ones():
    """A command the saturation clips: the applied input stays within its bound (no input violation), the
    commanded one is counted, with its most extreme value; a frame without commanded columns gives nothing."""
    f = synthetic_frame()
    assert commanded_input_violations(f) == {}
    for u in INPUT_NAMES:
        f[f"{u}_cmd"] = f[u]
    assert commanded_input_violations(f)["commanded_violation_count"] == 0
    f.loc[5:27, "tau_l_cmd"] = np.linspace(-2.1, -4.28, 23)  # 23 samples commanded below −2 N·m
    f.loc[5:27, "tau_l"] = -2.0  # applied: clipped at the bound
    f.loc[40, "f_l_cmd"] = 17.5
    v = commanded_input_violations(f)
    assert v["commanded_violation_count"] == 24 and v["commanded_violation_count_tau_l"] == 23
    assert v["commanded_violation_count_f_l"] == 1 and v["commanded_violation_count_f_r"] == 0
    assert v["commanded_extreme_tau_l"] == pytest.approx(-4.28) and v["commanded_extreme_f_l"] == 17.5
    assert v["commanded_extreme_tau_r"] == 0.0 and v["commanded_violation_max"] == pytest.approx(2.28)
    assert input_violations(f)["input_violation_count"] == 0
    m = compute_metrics(f)
    assert m["commanded_violation_count"] == 24 and m["input_violation_count"] == 0


def test_compute_metrics_flat_dict():
    m = compute_metrics(synthetic_frame())
    assert set(f"mse_{c}" for c in COORDINATE_NAMES) <= set(m)
    assert set(f"tv_{u}" for u in INPUT_NAMES) <= set(m)
    assert m["position_rmse_m"] == pytest.approx(np.sqrt(0.005 + 0.25), rel=1e-3)
