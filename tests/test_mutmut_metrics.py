"""Behaviour of the run metrics that mutmut's survivors showed untested: a value exactly on a bound is
no violation, empty frames and runs without violations report zeros, the fallback levels 1-3 only, the
cable counts as slack at the threshold, and the caller's bounds reach the commanded-input count."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest

from tiltrotor_drake.experiments.metrics import (
    CABLE_SLACK_TENSION_N,
    STATE_BOX,
    InputBounds,
    cable_metrics,
    cable_slack_warning,
    commanded_input_violations,
    compute_metrics,
    input_violations,
    load_swing,
    solver_stats,
    state_violations,
)
from tiltrotor_drake.model.params import COORDINATE_NAMES, INPUT_NAMES


def _frame(n: int = 3, **columns) -> pd.DataFrame:
    data = {"time": np.arange(n) * 0.1}
    for c in COORDINATE_NAMES:
        data[c] = data[f"{c}_ref"] = np.full(n, 1.0 if c == "z" else 0.0)
        data[f"{c}_dot"] = np.zeros(n)
    for u in INPUT_NAMES:
        data[u] = data[f"{u}_cmd"] = np.full(n, 5.0 if u.startswith("f") else 0.0)
    data.update({k: np.asarray(v, dtype=float) for k, v in columns.items()})
    return pd.DataFrame(data)


def test_inputs_and_states_exactly_on_their_bounds_are_no_violation():
    b = InputBounds()
    on = {"f_r": [b.thrust_max] * 3, "f_l": [b.thrust_min] * 3, "tau_r": [b.torque_max] * 3,
          "tau_l": [-b.torque_max] * 3}
    frame = _frame(**on, **{f"{k}_cmd": v for k, v in on.items()}, x=[STATE_BOX["x"][1]] * 3,
                   z=[STATE_BOX["z"][0]] * 3, psi=[STATE_BOX["psi"][1]] * 3)
    assert input_violations(frame) == {"input_violation_max": 0.0, "input_violation_count": 0}
    out = commanded_input_violations(frame)
    assert out["commanded_violation_max"] == 0.0 and out["commanded_violation_count"] == 0
    assert all(out[f"commanded_extreme_{u}"] == 0.0 for u in INPUT_NAMES)  # none beyond its bound
    assert state_violations(frame) == {"state_violation_count": 0, "state_violation_max": 0.0}


def test_an_empty_frame_reports_no_violation_and_no_swing():
    frame = _frame(0)
    assert input_violations(frame)["input_violation_max"] == 0.0
    assert commanded_input_violations(frame)["commanded_violation_max"] == 0.0
    assert state_violations(frame)["state_violation_max"] == 0.0
    assert load_swing(frame) == {"max_load_swing_rad": 0.0, "max_load_angle_rad": 0.0}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the MSE of no samples is NaN
        assert compute_metrics(frame)["duration_s"] == 0.0


def test_the_solver_stats_count_fallback_levels_one_to_three_and_relaxed_rows():
    frame = pd.DataFrame({"fallback_level": [0, 1, 2, 3, 0], "relaxed_rows": [0, 0, 0, 0, 0],
                          "qp_status": [0, 1, 0, 0, 0]})
    out = solver_stats(frame)
    assert out == {"fallback_steps": 3, "fallback_level_1_steps": 1, "fallback_level_2_steps": 1,
                   "fallback_level_3_steps": 1, "relaxed_constraint_samples": 0, "relaxed_constraint_rows_max": 0,
                   "qp_failures": 0}
    assert solver_stats(pd.DataFrame({"relaxed_rows": [np.nan]}))["relaxed_constraint_rows_max"] == 0


@pytest.mark.parametrize("tension", [CABLE_SLACK_TENSION_N, 0.0, -1.0])
def test_a_cable_at_or_below_the_slack_threshold_is_slack(tension):
    frame = pd.DataFrame({"time": [0.0, 0.1, 0.2], "cable_tension": [5.0, tension, 4.0]})
    assert cable_metrics(frame) == {"min_cable_tension_n": tension, "cable_slack": True}
    assert cable_slack_warning(frame).startswith("the cable would go slack at t = 0.100 s")


def test_the_callers_bounds_decide_the_commanded_violations():
    frame = _frame(f_r_cmd=[12.0, 12.0, 5.0])
    assert compute_metrics(frame)["commanded_violation_count"] == 0  # within the default 17 N
    assert compute_metrics(frame, InputBounds(thrust_max=10.0))["commanded_violation_count"] == 2
