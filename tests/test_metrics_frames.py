"""Metrics on small synthetic frames against values computed by hand (load swing, solver
statistics, fallback counts, the bounds used for violations, the run's duration, the cable's tension)."""

import math

import numpy as np
import pandas as pd
import pytest

from tiltrotor_drake.experiments.metrics import (
    InputBounds,
    cable_metrics,
    cable_slack_warning,
    compute_metrics,
    load_swing,
    solver_stats,
    state_violations,
)
from tiltrotor_drake.model.params import COORDINATE_NAMES, INPUT_NAMES, STATE_NAMES


def small_frame(n: int = 5, t0: float = 2.0) -> pd.DataFrame:
    """n samples at 0.5 s from t0, everything zero except what a test sets."""
    data = {"time": t0 + 0.5 * np.arange(n)}
    for name in STATE_NAMES:
        data[name] = np.zeros(n)
    for c in COORDINATE_NAMES:
        data[f"{c}_ref"] = np.zeros(n)
    for u in INPUT_NAMES:
        data[u] = np.full(n, 5.0 if u.startswith("f") else 0.0)
    return pd.DataFrame(data)


def test_load_swing_uses_both_angles_and_their_references():
    f = small_frame()
    f["gamma_1"] = [0.0, 0.3, 0.0, 0.1, 0.0]
    f["gamma_2"] = [0.0, 0.4, 0.0, -0.2, 0.6]
    f["gamma_2_ref"] = [0.0, 0.0, 0.0, 0.0, 0.6]  # the last sample is on its reference
    m = load_swing(f)
    # by hand: sample 1 is the largest swing, |(0.3, 0.4)| = 0.5 (a 3-4-5 triangle)
    assert m["max_load_swing_rad"] == pytest.approx(0.5, abs=1e-15)
    # angle from the vertical: cos β = cos γ1 cos γ2 (rod direction (2.9)); the largest is sample 4 (γ2 = 0.6)
    assert m["max_load_angle_rad"] == pytest.approx(0.6, abs=1e-12)
    assert math.cos(0.3) * math.cos(0.4) > math.cos(0.6)  # sample 1 (0.5 rad tilt) is indeed below sample 4


def test_load_angle_combines_the_two_angles():
    f = small_frame(1)
    f["gamma_1"], f["gamma_2"] = 0.5, 0.5
    expected = math.acos(math.cos(0.5) ** 2)  # 0.6957 rad, more than either angle
    assert load_swing(f)["max_load_angle_rad"] == pytest.approx(expected, abs=1e-12)


def test_solver_stats_by_hand():
    f = small_frame(6)
    f["solve_time_s"] = [1e-3, 2e-3, 3e-3, 4e-3, 5e-3, np.nan]  # the NaN (no sample yet) is ignored
    f["fallback_level"] = [0, 1, 1, 2, 3, 0]
    f["qp_status"] = [0, 1, 2, 6, 0, 4]  # QpStatus: optimal, inaccurate (a success), infeasible, not solved, …
    s = solver_stats(f)
    assert s["solve_time_median_s"] == pytest.approx(3e-3, abs=1e-15)
    # p95 of 5 values with linear interpolation: 4e-3 + 0.8·(5e-3 − 4e-3)
    assert s["solve_time_p95_s"] == pytest.approx(4.8e-3, abs=1e-15)
    assert s["fallback_steps"] == 4
    assert (s["fallback_level_1_steps"], s["fallback_level_2_steps"], s["fallback_level_3_steps"]) == (2, 1, 1)
    assert s["qp_failures"] == 3
    assert "relaxed_constraint_samples" not in s  # no such column logged


def test_relaxed_constraint_samples_count_the_samples_whose_qp_relaxed_a_row():
    f = small_frame(6)
    f["relaxed_rows"] = [0, 5, 0, 2, np.nan, 1]  # the NaN (no sample yet) is ignored
    s = solver_stats(f)
    assert s["relaxed_constraint_samples"] == 3 and s["relaxed_constraint_rows_max"] == 5


def test_solver_stats_absent_without_a_controller_log():
    assert solver_stats(small_frame()) == {}


def test_compute_metrics_counts_violations_against_the_given_bounds():
    f = small_frame()  # thrusts 5 N, torques 0
    f.loc[1, "tau_l"] = 0.7
    f.loc[2, "f_r"] = 3.0
    tight = compute_metrics(f, InputBounds(thrust_min=4.0, thrust_max=6.0, torque_max=0.5))
    assert tight["input_violation_count"] == 2 and tight["input_violation_max"] == pytest.approx(1.0, abs=1e-8)
    assert compute_metrics(f)["input_violation_count"] == 0  # inside the default 0–17 N, ±2 N·m


def test_compute_metrics_duration_and_solver_fields():
    f = small_frame(5, t0=2.0)
    f["fallback_level"] = [0, 0, 1, 0, 0]
    m = compute_metrics(f)
    assert m["duration_s"] == pytest.approx(2.0, abs=1e-15)  # 2.0 → 4.0 s, not the end time
    assert m["fallback_steps"] == 1 and m["fallback_level_1_steps"] == 1


def test_state_violations_count_every_state():
    f = small_frame()
    f.loc[0, "x"] = 4.5  # one sample 0.5 m outside ±4 m
    f.loc[1, "gamma_2_dot"] = -3.2  # one sample 0.2 rad/s outside ±3 rad/s
    f.loc[2, "z"] = -0.1  # below the floor of the box
    v = state_violations(f)
    assert v["state_violation_count"] == 3 and v["state_violation_max"] == pytest.approx(0.5, abs=1e-8)


def test_qp_failure_codes_are_the_failed_statuses():
    """qp_failures counts the samples whose logged QpStatus is a failure; INACCURATE is a success (as in Drake)."""
    from tiltrotor_drake.control.qp import QpStatus

    f = small_frame(len(QpStatus))
    f["qp_status"] = [int(s) for s in QpStatus]
    failed = {QpStatus.INFEASIBLE, QpStatus.ITERATION_LIMIT, QpStatus.NUMERICAL_ERROR, QpStatus.CHECK_FAILED,
              QpStatus.NOT_SOLVED}
    assert solver_stats(f)["qp_failures"] == len(failed)


def test_cable_metrics_report_the_smallest_tension_and_no_slack():
    f = small_frame(4)  # t = 2.0, 2.5, 3.0, 3.5 s
    f["cable_tension"] = [0.86, np.nan, 0.31, 1.2]  # the NaN (a sample without a derivative) is ignored
    m = compute_metrics(f)
    assert m["min_cable_tension_n"] == 0.31 and m["cable_slack"] is False
    assert cable_slack_warning(f) is None


def test_cable_slack_at_zero_or_below_and_the_warning_names_when():
    f = small_frame(5)  # t = 2.0 … 4.0 s
    f["cable_tension"] = [0.86, 0.0, -0.25, -0.5, 0.4]  # zero already counts: the cable carries nothing
    m = cable_metrics(f)
    assert m == {"min_cable_tension_n": -0.5, "cable_slack": True}
    assert cable_slack_warning(f) == "the cable would go slack at t = 2.500 s: tension 0 N (smallest -0.5 N at t = 3.500 s)"
    f["cable_tension"] = [0.86, 0.5, 1e-5, 0.3, 0.4]  # small but positive: still taut
    assert cable_metrics(f)["cable_slack"] is False and cable_slack_warning(f) is None
    f["cable_tension"] = [0.86, 0.5, 0.3, 2e-10, 0.4]  # zero up to roundoff (a free fall): slack
    assert cable_metrics(f)["cable_slack"] is True
    assert cable_slack_warning(f).startswith("the cable would go slack at t = 3.500 s: tension 2e-10 N")


def test_cable_metrics_absent_without_the_column_or_a_finite_sample():
    f = small_frame()
    assert cable_metrics(f) == {} and cable_slack_warning(f) is None
    assert "min_cable_tension_n" not in compute_metrics(f)
    f["cable_tension"] = np.nan
    assert cable_metrics(f) == {} and cable_slack_warning(f) is None
