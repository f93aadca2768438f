"""Targeted regression tests for slips a developer could make in the experiments layer: the final heading
error of the metrics, a sweep case's wall-time limit, scenario overrides and the caller's data, the Chapter 5
verdicts when a run failed without metrics, and the envelope's per-case limits.

Each expectation is computed here independently (atan2 for the wrapped angle, the initial state against the
reference at t = 0, hand-made protocol results), never copied from the code's output.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pandas as pd
import pytest

from tiltrotor_drake.experiments import envelope
from tiltrotor_drake.experiments.metrics import compute_metrics, final_error
from tiltrotor_drake.experiments.protocol import claims as protocol_claims
from tiltrotor_drake.experiments.protocol.runs import CASES, RUNS, tables
from tiltrotor_drake.model.params import COORDINATE_NAMES, INPUT_NAMES, STATE_NAMES


# ----------------------------------------------------------------------------- final heading error
def _last_sample_frame(psi: float, psi_ref: float, n: int = 3) -> pd.DataFrame:
    """A frame whose last sample has heading ``psi`` against ``psi_ref``; the earlier samples are far off."""
    data = {"time": np.arange(n) * 0.01}
    for name in STATE_NAMES:
        data[name] = np.zeros(n)
    for c in COORDINATE_NAMES:
        data[f"{c}_ref"] = np.zeros(n)
    for u in INPUT_NAMES:
        data[u] = np.full(n, 1.0)
    data["psi"] = np.full(n, 1.5)  # the earlier samples: 1.5 rad off, not the final error
    data["psi"][-1] = psi
    data["psi_ref"][-1] = psi_ref
    return pd.DataFrame(data)


def _wrapped(d: float) -> float:
    """|d| wrapped to [0, π], by atan2 (independent of the code's wrapping)."""
    return abs(math.atan2(math.sin(d), math.cos(d)))


@pytest.mark.parametrize("psi, psi_ref", [
    (3.1, -3.1),                      # across ±π: 0.083 rad apart, not 6.2
    (-3.1, 3.1),
    (math.pi - 0.05, -math.pi + 0.05),
    (7.0, 0.0),                       # beyond 2π
    (-7.0, 0.0),
    (0.0, 4 * math.pi + 0.3),         # the reference wound twice
    (math.pi + 0.2, 0.0),             # just past π: the short way round is π − 0.2
    (2.0, -2.5),                      # 4.5 rad: 2π − 4.5
    (0.4, 0.1),                       # no wrapping needed
    (-0.4, 0.1),
])
def test_final_heading_error_is_the_short_way_round_at_the_last_sample(psi, psi_ref):
    expected = _wrapped(psi - psi_ref)
    got = final_error(_last_sample_frame(psi, psi_ref))["final_heading_error_rad"]
    assert 0.0 <= got <= math.pi
    assert got == pytest.approx(expected, abs=1e-12)
    assert compute_metrics(_last_sample_frame(psi, psi_ref))["final_heading_error_rad"] == pytest.approx(expected,
                                                                                                       abs=1e-12)


def test_final_errors_are_those_of_the_last_sample_only():
    frame = _last_sample_frame(0.25, 0.0)
    frame.loc[frame.index[-1], ["x", "y", "z"]] = [0.3, -0.4, 1.2]
    frame.loc[frame.index[-1], ["x_ref", "y_ref", "z_ref"]] = [0.0, 0.0, 1.2]
    out = final_error(frame)
    assert out["final_position_error_m"] == pytest.approx(0.5, abs=1e-12)  # the 3-4-5 triangle
    assert out["final_heading_error_rad"] == pytest.approx(0.25, abs=1e-12)


# ----------------------------------------------------------------------------- a sweep case's wall-time limit
def _sweep(limit: float, base_limit: float | None = None):
    from tiltrotor_drake.experiments.sweep import make_cases, spec_from_dict

    base = {"duration": 0.6, "trajectory": {"hover": {"position": [0, 0, 1]}}}
    if base_limit is not None:
        base["wall_time_limit"] = base_limit
    spec, base = spec_from_dict({"name": "wall", "samples": 2, "controllers": ["lqr"], "base_scenario": base,
                                 "wall_time_limit": limit})
    return make_cases(spec, base)


def test_every_sweep_case_carries_the_specifications_wall_time_limit():
    for limit in (0.25, 17.0, math.inf):
        cases = _sweep(limit)
        assert len(cases) == 2 and all(c["wall_time_limit"] == limit for c in cases)


def test_a_sweep_case_stops_at_the_specifications_wall_time_limit():
    """A limit far below what the run needs stops it with status timeout; an infinite one lets it finish,
    even when the base scenario has its own tiny limit (the sweep's limit is the case's)."""
    from tiltrotor_drake.experiments.sweep import run_case

    short = run_case(_sweep(1e-4)[0])
    assert short["status"] == "timeout", short
    assert "wall-clock" in short["reason"] and short["simulated_s"] < 0.6
    done = run_case(_sweep(math.inf, base_limit=1e-4)[0])
    assert done["status"] == "ok", done
    assert done["simulated_s"] == pytest.approx(0.6)


# ----------------------------------------------------------------------------- overrides and the caller's data
def test_overrides_leave_the_callers_nested_data_unchanged():
    from tiltrotor_drake.experiments.scenarios import apply_overrides, scenario_from_dict

    data = {"duration": 1.0, "controller": {"kind": "ni_ssmpc", "horizon": 5},
            "sensors": {"enabled": True, "camera": {"rate_hz": 10.0}},
            "initial": {"position": [0.0, 0.0, 1.0]}, "trajectory": {"hover": {"position": [0, 0, 1]}}}
    before = copy.deepcopy(data)
    overrides = ["controller.horizon=8", "sensors.camera.rate_hz=25", "initial.position=[1, 2, 3]",
                 "link.enabled=true", "trajectory.hover.yaw=0.5"]
    out = apply_overrides(data, overrides)
    assert data == before  # nothing of the caller's changed, nor was anything added (link)
    assert out["controller"]["horizon"] == 8 and out["sensors"]["camera"]["rate_hz"] == 25
    assert out["initial"]["position"] == [1, 2, 3] and out["link"] == {"enabled": True}
    assert out["trajectory"]["hover"]["yaw"] == 0.5
    s = scenario_from_dict(data, overrides)
    assert data == before
    assert s.controller.horizon == 8 and s.sensors.camera.rate_hz == 25.0 and s.trajectory.hover.yaw == 0.5
    # the caller changing its data afterwards does not change the result either
    data["controller"]["horizon"] = 3
    assert out["controller"]["horizon"] == 8


def test_resolving_a_vehicle_leaves_the_callers_data_unchanged(tmp_path):
    from tiltrotor_drake.experiments.scenarios.vehicle import resolve_vehicle

    data = {"vehicle": {"sdf": "twin.sdf", "mass": 1.0}}
    before = copy.deepcopy(data)
    out = resolve_vehicle(data, tmp_path)
    assert data == before
    assert out["vehicle"]["sdf"] == str((tmp_path / "twin.sdf").resolve())
    (tmp_path / "v.yaml").write_text("sdf: twin.sdf\n")
    data = {"vehicle": "v.yaml", "duration": 2.0}
    out = resolve_vehicle(data, tmp_path)
    assert data == {"vehicle": "v.yaml", "duration": 2.0}
    assert out["vehicle"] == {"sdf": str((tmp_path / "twin.sdf").resolve())}


def test_sweep_cases_leave_the_base_scenario_unchanged_and_share_no_mapping():
    from tiltrotor_drake.experiments.sweep import make_cases, spec_from_dict

    spec, base = spec_from_dict({"name": "o", "samples": 2, "controllers": ["lqr", "ni_ssmpc"], "base_scenario": {
        "duration": 1.0, "uncertainty": {"mass_scale": 1.0}, "initial": {"position": [0, 0, 1]}},
        "distributions": [{"path": "uncertainty.mass_scale", "low": 0.8, "high": 1.2},
                          {"path": "initial.load_offset", "low": -0.1, "high": 0.1, "size": 2}]})
    before = copy.deepcopy(base)
    cases = make_cases(spec, base)
    assert base == before
    scales = [c["scenario"]["uncertainty"]["mass_scale"] for c in cases]
    assert scales[0] == scales[1] != scales[2] == scales[3]  # one draw per sample, for every controller
    cases[0]["scenario"]["uncertainty"]["mass_scale"] = 99.0
    cases[0]["scenario"]["initial"]["position"][0] = 99.0
    assert cases[1]["scenario"]["uncertainty"]["mass_scale"] == scales[1]
    assert cases[1]["scenario"]["initial"]["position"][0] == 0 and base == before


# ----------------------------------------------------------------------------- Chapter 5 verdicts of failed runs
def _metrics(tv=10.0, pos=1e-3, gamma=0.02, rmse=0.02) -> dict[str, float]:
    m = {f"tv_{u}": tv for u in INPUT_NAMES}
    m.update({f"mse_{c}": 0.0 for c in COORDINATE_NAMES})
    m.update({f"mse_{s}": pos for s in ("x", "y", "z")})
    m.update({f"mse_{s}": gamma for s in ("gamma_1", "gamma_2")})
    m.update({"input_violation_max": 0.0, "position_rmse_m": rmse})
    return m


def _ok(controller: str, case: str, **kw) -> dict:
    return {"controller": controller, "case": case, "status": "ok", "reason": "", "metrics": _metrics(**kw),
            "wall_time_s": 1.0, "duration": 100.0}


def _failed(controller: str, case: str) -> dict:
    """What the protocol records for a run that raised: status failed and no metrics at all."""
    return {"controller": controller, "case": case, "status": "failed", "reason": "RuntimeError: boom",
            "metrics": {}, "wall_time_s": 0.1, "duration": 100.0}


def _claims(results) -> dict[str, dict]:
    mse, tv = tables(results)
    return {c["claim"]: c for c in protocol_claims.check_claims(results, mse, tv, floor={})}


def _all_ok() -> list[dict]:
    return [_ok(c, k) for k in CASES for c in RUNS]


def test_an_uncertain_run_that_failed_without_metrics_is_not_within_bounds_nor_bounded():
    results = _all_ok()
    good = _claims(results)
    assert good["no applied input leaves its bounds (all runs)"]["verdict"] == "reproduced"
    assert good["all ±30 % runs stay bounded"]["verdict"] == "reproduced"
    i = next(i for i, r in enumerate(results) if (r["controller"], r["case"]) == ("ni_ssmpc", "plus30"))
    results[i] = _failed("ni_ssmpc", "plus30")
    v = _claims(results)
    bounds = v["no applied input leaves its bounds (all runs)"]
    assert bounds["verdict"] == "differs" and not bounds["pass"]
    assert "NI-SSMPC +30 %" in bounds["reason"]  # the run without evidence is named
    bounded = v["all ±30 % runs stay bounded"]
    assert bounded["verdict"] == "differs" and "NI-SSMPC +30 %: failed" in bounded["reason"]
    assert bounded["numbers"].startswith(f"{len(RUNS) * 2 - 1} of {len(RUNS) * 2}")
    # the nominal claims are untouched by an uncertain run
    assert v["I-SSMPC tracks the circle (position RMSE below 0.1 m)"]["verdict"] == "reproduced"


@pytest.mark.parametrize("where", [0, -1])
def test_the_largest_excursion_is_that_of_the_runs_with_metrics_wherever_the_failed_run_is(where):
    """The bounds claim's numbers: the largest excursion over the runs that left one (0.02 here), whether the
    failed run without metrics comes first or last."""
    results = _all_ok()
    results[1]["metrics"]["input_violation_max"] = 0.02
    failed = results.pop(where)
    results.insert(0 if where == 0 else len(results), _failed(failed["controller"], failed["case"]))
    c = _claims(results)["no applied input leaves its bounds (all runs)"]
    assert c["verdict"] == "differs"
    assert c["numbers"].startswith(f"largest excursion 0.02 N or N·m over {len(results)} runs"), c["numbers"]


@pytest.mark.parametrize("missing", ["i_ssmpc", "ni_ssmpc"])
def test_a_nominal_mpc_run_that_failed_without_metrics_leaves_the_nominal_claims_unjudged(missing):
    results = [_failed(c, "nominal") if c == missing else _ok(c, "nominal") for c in RUNS]
    v = _claims(results)
    complete = v["nominal runs completed"]
    assert complete["verdict"] == "differs" and not complete["pass"]
    assert "failed RuntimeError: boom" in complete["numbers"]
    # No ranking or tracking claim is judged on a run that left no numbers (nor on the others without it).
    judged = set(v) - {"nominal runs completed", "no applied input leaves its bounds (all runs)"}
    assert not judged, judged
    assert v["no applied input leaves its bounds (all runs)"]["verdict"] == "differs"


def test_the_dissertation_lqr_failing_falls_back_to_the_riccati_lqr():
    """Without Appendix A.2's run the claims are decided against the Riccati LQR; its absence is no verdict."""
    results = [_failed("lqr_a2", "nominal"), _ok("lqr", "nominal", tv=20.0), _ok("i_ssmpc", "nominal", tv=5.0),
               _ok("ni_ssmpc", "nominal", tv=8.0)]
    v = _claims(results)
    assert "nominal runs completed" not in v  # both MPCs and one LQR completed
    assert v["both MPCs have lower TV than LQR on f_r"]["verdict"] == "reproduced"
    assert v["no applied input leaves its bounds (all runs)"]["verdict"] == "differs"


def test_a_failed_diagnostic_run_is_no_measured_cause():
    results = [_ok("lqr_a2", "nominal", pos=1e-3), _ok("lqr", "nominal", pos=1e-3), _ok("i_ssmpc", "nominal", pos=2e-3),
               _ok("ni_ssmpc", "nominal", pos=3e-3), _failed("i_ssmpc", "i_ssmpc_no_integral_bound"),
               _failed("ni_ssmpc", "ni_ssmpc_no_integral_bound")]
    c = _claims(results)["both MPCs have lower MSE than LQR on x"]
    assert c["verdict"] == "differs"
    assert "integral-bound" not in c["reason"] and c["reason"].startswith("no diagnostic run flips it")


def test_a_run_that_raises_is_recorded_as_failed_with_no_metrics_and_judged(tmp_path):
    from tiltrotor_drake.experiments.protocol.runs import _run_one

    job = {"controller": "i_ssmpc", "case": "nominal", "uncertainty": 0.0, "duration": 1.0, "out": str(tmp_path),
           "overrides": ["controller.horizon=0"]}  # an invalid scenario: the run raises before simulating
    r = _run_one(job)
    assert r["status"] == "failed" and r["metrics"] == {} and "horizon" in r["reason"]
    results = [r if c == "i_ssmpc" else _ok(c, "nominal") for c in RUNS]
    v = _claims(results)
    assert v["nominal runs completed"]["verdict"] == "differs"
    assert "I-SSMPC: failed" in v["nominal runs completed"]["numbers"]


def test_a_failed_run_is_a_column_of_nans_in_the_tables():
    results = _all_ok()
    results[0] = _failed(results[0]["controller"], results[0]["case"])
    mse, tv = tables(results)
    col = f"{results[0]['controller']}_{results[0]['case']}"
    assert mse[col].isna().all() and tv[col].isna().all()
    assert mse.drop(columns=col).notna().all().all()


# ----------------------------------------------------------------------------- the envelope's per-case limits
def _starts_on_reference(case: dict) -> bool:
    """Whether the case's x_s(0) is on the reference x_r(0) (2.60): the same position and heading, and at most
    the Chapter 5 start's departure in velocity and load angle (at rest on the circle's first point, where the
    reference already moves at 2π·3 m / 100 s = 0.19 m/s and its load leans 0.015 rad)."""
    from tiltrotor_drake.experiments.diagram_config import closed_loop_config
    from tiltrotor_drake.experiments.scenarios import scenario_from_dict
    from tiltrotor_drake.model.equilibrium import hover_equilibrium, reference_state
    from tiltrotor_drake.systems.closed_loop import InitialState

    config = closed_loop_config(scenario_from_dict(case["scenario"]))
    eq = hover_equilibrium()
    x0 = InitialState(config.initial, eq)
    x_r = reference_state(config.trajectory.evaluate(0.0), eq)
    d = x0 - x_r
    d[5] = math.atan2(math.sin(d[5]), math.cos(d[5]))
    circle_speed = 2.0 * math.pi * 3.0 / 100.0
    return bool(np.abs(d[[0, 1, 2, 5, 15]]).max() < 1e-6 and np.linalg.norm(d[10:13]) <= circle_speed + 1e-3
                and np.abs(d[8:10]).max() < 0.02)


def test_the_envelope_limits_the_rmse_exactly_of_the_cases_that_start_on_the_reference():
    cases = envelope.envelope_cases(duration_scale=0.01)
    seen_off = seen_step = 0
    for case in cases:
        limit, on = case["rmse_limit"], _starts_on_reference(case)
        steps = case["scenario"].get("disturbances", {}).get("steps", [])
        if case["name"].startswith("hover, all Table 4 steps"):  # documented: no limit, the transient is the plant's
            assert on and math.isnan(limit)
            continue
        if not on:
            seen_off += 1
            assert math.isnan(limit), case["name"]
        elif case["group"] == "heading" and steps:  # the hovers that take the 1 N step
            seen_step += 1
            assert limit == envelope.STEP_RMSE_M, case["name"]
        else:
            assert limit == envelope.RMSE_M, case["name"]
    assert seen_off == 7 and seen_step == 5  # 3 offsets, 2 speeds, the swing, 2 m + swing; 5 headings
    assert len(cases) - seen_off - 1 == 13  # on the reference: 5 step hovers, the turn, the helix, 6 circles


def test_the_envelope_summary_applies_each_cases_limit():
    """A row succeeds when it completed, ends within FINAL_ERROR_M and (when it has a limit) its RMSE is within it."""
    lim, fin = envelope.STEP_RMSE_M, envelope.FINAL_ERROR_M

    def row(i, limit, rmse, final, status="ok"):
        return {"case_id": f"{i:02d}_lqr", "sample": i, "controller": "lqr", "status": status, "reason": "",
                "in:case": f"c{i}", "in:group": "g", "in:rmse_limit": limit, "m:position_rmse_m": rmse,
                "m:final_position_error_m": final, "m:max_load_swing_rad": 0.1}

    frame = pd.DataFrame([
        row(0, lim, 0.9 * lim, 0.5 * fin),            # inside both
        row(1, lim, 1.1 * lim, 0.5 * fin),            # RMSE above the step limit
        row(2, envelope.RMSE_M, 0.07, 0.5 * fin),     # above 0.05, below the step limit 0.1: fails
        row(3, math.nan, 10.0, 0.5 * fin),            # off the reference: any RMSE
        row(4, math.nan, 10.0, 1.5 * fin),            # ...but it must end near the reference
        row(5, math.nan, 0.01, fin),                  # exactly at the final-error limit: within
        row(6, lim, 0.01, 0.001, status="timeout"),   # did not complete
    ])
    success = list(envelope.summarize(frame).success)
    assert success == [True, False, False, True, False, True, False]
