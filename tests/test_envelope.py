"""Large initial errors, ±30 % plants and the envelope grid.

The governor is checked against its closed form; the closed loops against the
rule that an MPC is never worse than its own fallback LQR, and against convergence bounds.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from tiltrotor_drake.control.heading import GOVERNOR_SIZE, ReferenceGovernor
from tiltrotor_drake.experiments import envelope
from tiltrotor_drake.experiments.scenarios import chapter5_scenario, scenario_from_dict
from tiltrotor_drake.experiments.simulate import run_scenario
from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.model.params import INPUT_NAMES

CONTROLLERS = ("lqr", "i_ssmpc", "ni_ssmpc")


# ----------------------------------------------------------------------------- the governor alone
def test_governor_passes_errors_inside_its_bounds_unchanged():
    gov = ReferenceGovernor(position=0.3, velocity=0.5, heading=0.3)
    state = np.zeros(GOVERNOR_SIZE)
    rng = np.random.default_rng(1)
    for _ in range(50):
        e = rng.uniform(-0.1, 0.1, 20)
        out, state = gov.step(e, state)
        assert np.array_equal(out, e) and not state.any()


def test_governor_bounds_the_error_keeps_its_direction_and_accounts_for_the_rest():
    gov = ReferenceGovernor(position=0.3, velocity=0.5, heading=0.3)
    e = np.zeros(20)
    e[0:3] = [2.0, -1.0, 0.5]
    e[10:13] = [2.5, 0.0, 0.0]
    e[5] = -3.0
    out, d = gov.step(e, np.zeros(GOVERNOR_SIZE))
    assert np.linalg.norm(out[0:3]) == pytest.approx(0.3)
    np.testing.assert_allclose(np.cross(out[0:3], e[0:3]), 0.0, atol=1e-12)  # same direction
    assert np.linalg.norm(out[10:13]) == pytest.approx(0.5) and out[5] == pytest.approx(-0.3)
    np.testing.assert_allclose(out[0:3] + d[0:3], e[0:3])  # governed error + offset = true error
    np.testing.assert_allclose(out[10:13] + d[3:6], e[10:13])
    assert out[5] + d[6] == pytest.approx(-3.0)


def test_governor_offset_rejoins_as_a_critically_damped_second_order_system():
    """With the vehicle on the governed reference, d(t) = d0·(1 + ωt)·e^(−ωt) (d'(0) = 0)."""
    w, ts = 0.8, 0.012
    gov = ReferenceGovernor(position=0.3, rejoin_rate=w, sample_time=ts)
    e = np.zeros(20)
    e[0] = 1.3
    _, d = gov.step(e, np.zeros(GOVERNOR_SIZE))
    d0 = d[0]
    assert d0 == pytest.approx(1.0)
    for k in range(1, 400):  # the vehicle sits on the governed reference: the error is the offset itself
        t = k * ts
        expected = d0 * (1 + w * t) * math.exp(-w * t)
        on_reference = np.zeros(20)
        on_reference[0], on_reference[10] = expected, -d0 * w * w * t * math.exp(-w * t)
        out, d = gov.step(on_reference, d)
        assert d[0] == pytest.approx(expected, abs=1e-12)
        np.testing.assert_allclose(out[0], 0.0, atol=1e-12)


def test_governor_rejects_bad_bounds_naming_the_field():
    with pytest.raises(ValueError, match="velocity"):
        ReferenceGovernor(velocity=0.0)
    with pytest.raises(ValueError, match="controller.governor.position"):
        scenario_from_dict({"controller": {"governor": {"position": -1.0}}})


# ----------------------------------------------------------------------------- closed loops
def _start(offset=(0.0, 0.0), velocity=(0.0, 0.0, 0.0), load=(0.0, 0.0), kind="lqr", duration=10.0, extra=()):
    x0 = hover_equilibrium().state((offset[0], offset[1], 1.5))
    x0[10:13] = velocity
    x0[8:10] += np.asarray(load)
    return scenario_from_dict({
        "duration": duration, "controller": {"kind": kind, "qp_solver": "daqp"},
        "trajectory": {"hover": {"position": [0.0, 0.0, 1.5]}},
        "initial": {"state": [float(v) for v in x0]}}, list(extra))


@pytest.mark.slow
@pytest.mark.parametrize("kind", CONTROLLERS)
@pytest.mark.parametrize("start", ["2 m off, load 0.5 rad", "2.5 m/s"])
def test_large_initial_errors_converge_with_the_inputs_in_their_bounds(kind, start):
    if start == "2.5 m/s":
        scenario = _start(velocity=(2.5, 0.0, 0.0), kind=kind)
    else:
        scenario = _start(offset=(2.0 / math.sqrt(2), 2.0 / math.sqrt(2)), load=(0.5, 0.0), kind=kind)
    r = run_scenario(scenario)
    assert r.status == "ok", r.reason
    assert r.metrics["final_position_error_m"] < 0.05
    assert r.metrics["max_load_angle_rad"] < 0.9
    cmd = r.frame[[f"{u}_cmd" for u in INPUT_NAMES]].to_numpy()  # what the controller asked for
    assert cmd[:, :2].min() >= -1e-9 and cmd[:, :2].max() <= 17.0 + 1e-9
    assert np.abs(cmd[:, 2:]).max() <= 2.0 + 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["i_ssmpc", "ni_ssmpc"])
def test_an_mpc_is_not_worse_than_its_lqr_from_1_m_per_s(kind):
    """The MPCs used to flip from a 1 m/s start that the LQR survives (the θ box, see
    control.heading); with the governor they land within the LQR's error."""
    lqr = run_scenario(_start(velocity=(1.0, 0.0, 0.0), duration=6.0))
    mpc = run_scenario(_start(velocity=(1.0, 0.0, 0.0), kind=kind, duration=6.0))
    assert lqr.status == "ok" and mpc.status == "ok", mpc.reason
    assert mpc.metrics["position_rmse_m"] <= 1.1 * lqr.metrics["position_rmse_m"]
    assert mpc.metrics["final_position_error_m"] < 0.05


def _all_steps_at_once(kind, extra=()):
    """Hover on the −30 % plant with all ten Table 4 steps switched on at t = 0 (4 s)."""
    base = chapter5_scenario("lqr", -0.3, 4.0).to_dict()
    x0 = hover_equilibrium().state((0.0, 0.0, 1.5))
    return scenario_from_dict({
        "duration": 4.0, "controller": {"kind": kind, "qp_solver": "daqp"},
        "trajectory": {"hover": {"position": [0.0, 0.0, 1.5]}}, "initial": {"state": [float(v) for v in x0]},
        "uncertainty": base["uncertainty"],
        "disturbances": {"steps": [dict(st, time=0.0) for st in base["disturbances"]["steps"]]}}, list(extra))


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["i_ssmpc", "ni_ssmpc"])
def test_an_mpc_is_not_worse_than_its_lqr_with_every_step_at_once_on_the_minus_30_plant(kind):
    """The load swings to ~0.8 rad, outside the ±30° box, which the 60 ms horizon cannot steer
    back: with the literal box the hard QP is infeasible, the soft QP's exact penalty tilts the
    vehicle until it flips (both MPCs, while the LQR survives). With the rows widened to the
    fallback LQR's plan each MPC survives with a position RMSE and final error at most the LQR's."""
    lqr = run_scenario(_all_steps_at_once("lqr"))
    mpc = run_scenario(_all_steps_at_once(kind))
    assert lqr.status == "ok", lqr.reason
    assert lqr.metrics["max_load_angle_rad"] > 0.5236  # the case does leave the box
    assert mpc.status == "ok", mpc.reason
    assert mpc.metrics["position_rmse_m"] <= lqr.metrics["position_rmse_m"]
    assert mpc.metrics["final_position_error_m"] <= lqr.metrics["final_position_error_m"]


@pytest.mark.slow
@pytest.mark.parametrize("uncertainty", [-0.3, 0.3])
def test_mpcs_are_no_worse_than_the_lqr_on_the_uncertain_circle(uncertainty):
    """The Chapter 5 circle and Table 4 steps with the schedule compressed to 30 % (steps at
    4.5 … 22.5 s, 30 s of flight) on the ±30 % plants: each MPC's position RMSE is at most the
    LQR's. With the integrator clamped at ±0.5 (the old default) the −30 % MPCs are ~2× worse."""
    rmse = {}
    for kind in CONTROLLERS:
        d = chapter5_scenario(kind, uncertainty, 30.0).to_dict()
        d["controller"]["qp_solver"] = "daqp"
        for step in d["disturbances"]["steps"]:
            step["time"] *= 0.3
        r = run_scenario(scenario_from_dict(d))
        assert r.status == "ok", r.reason
        rmse[kind] = r.metrics["position_rmse_m"]
    assert rmse["i_ssmpc"] <= rmse["lqr"] and rmse["ni_ssmpc"] <= rmse["lqr"], rmse


@pytest.mark.slow
def test_governor_does_not_touch_the_chapter_5_run():
    """The defaults lie above every Chapter 5 error: with the governor off the run is identical."""
    base = chapter5_scenario("ni_ssmpc", 0.0, 20.0).to_dict()
    base["controller"]["qp_solver"] = "daqp"
    on = run_scenario(scenario_from_dict(base))
    off = run_scenario(scenario_from_dict(base, ["controller.governor.position=.inf",
                                                 "controller.governor.velocity=.inf",
                                                 "controller.governor.heading=.inf"]))
    cols = ["x", "y", "z", "psi", "f_r", "f_l", "tau_r", "tau_l"]
    pd.testing.assert_frame_equal(on.frame[cols], off.frame[cols], check_exact=True)


def test_the_envelope_lqr_is_the_mpcs_fallback_law():
    """The LQR column of the envelope flies the MPC designs' fallback gain (ũ = −K·x̃), bit for bit."""
    from tiltrotor_drake.control.design import NominalDesign
    from tiltrotor_drake.control.lqr import LqrController
    from tiltrotor_drake.control.mpc import MPC_KINDS
    from tiltrotor_drake.experiments.diagram_config import closed_loop_config
    from tiltrotor_drake.systems.closed_loop import MakeController, MakeNominalDesign

    scenario = scenario_from_dict(dict(envelope.envelope_cases(0.1)[0]["scenario"], controller={"kind": "lqr"}))
    design = MakeNominalDesign(closed_loop_config(scenario))
    assert isinstance(design, NominalDesign)
    flown = MakeController(closed_loop_config(scenario), scenario.trajectory.build(), design).controller
    assert isinstance(flown, LqrController)
    for kind in MPC_KINDS:
        np.testing.assert_array_equal(flown.K_hover, design.mpc_design(kind).lqr_gain)


@pytest.mark.slow
def test_an_ni_ssmpc_whose_law_is_the_lqr_flies_the_lqr_case_identically():
    """NI-SSMPC with L = the Riccati solution, M = N and no state box is the LQR while no input bound
    binds: on an envelope case (1 N x step at ψ_r = 3 rad) its run equals the LQR's, so the MPC wrapper
    (heading frame, integral, governor, memory) adds nothing of its own to the envelope's MPC-vs-LQR gaps."""
    case = envelope.envelope_cases(0.3)[3]
    runs = {}
    for label, controller in (("lqr", {"kind": "lqr"}),
                              ("ni", {"kind": "ni_ssmpc", "qp_solver": "daqp", "terminal_cost": "riccati",
                                      "control_horizon": 5, "state_constraints": False})):
        r = run_scenario(scenario_from_dict(dict(case["scenario"], controller=controller)))
        assert r.status == "ok", r.reason
        runs[label] = r
    cols = ["x", "y", "z", "psi"] + list(INPUT_NAMES)
    a, b = runs["lqr"].frame[cols].to_numpy(), runs["ni"].frame[cols].to_numpy()
    assert np.abs(a[:, 4:] - runs["lqr"].frame[[f"{u}_ref" for u in INPUT_NAMES]].to_numpy()).max() > 0.05  # it moves
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-6)
    assert runs["ni"].metrics["position_rmse_m"] == pytest.approx(runs["lqr"].metrics["position_rmse_m"], rel=1e-6)


# ----------------------------------------------------------------------------- the envelope grid
def test_envelope_grid_has_every_dimension_and_validates():
    cases = envelope.envelope_cases()
    names = [c["name"] for c in cases]
    assert len(cases) == 21
    assert sum("heading" in n for n in names) == 6 and any("helix" in n for n in names)
    assert {"start 0.5 m off", "start 1 m off", "start 2 m off", "start at 1 m/s", "start at 2.5 m/s",
            "load swing 0.5 rad"} <= set(names)
    assert sum(n.startswith("circle") for n in names) == 6 and any("all Table 4 steps" in n for n in names)
    runs = envelope.make_envelope_cases(duration_scale=0.1)
    assert len(runs) == 63 and len({r["case_id"] for r in runs}) == 63


def test_success_matrix_marks_divergence_tracking_and_final_error():
    frame = pd.DataFrame([
        {"case_id": "00_lqr", "sample": 0, "controller": "lqr", "status": "ok", "reason": "", "in:case": "a",
         "in:group": "g", "in:rmse_limit": 0.05, "m:position_rmse_m": 0.01, "m:final_position_error_m": 0.001,
         "m:max_load_swing_rad": 0.1},
        {"case_id": "00_i_ssmpc", "sample": 0, "controller": "i_ssmpc", "status": "ok", "reason": "",
         "in:case": "a", "in:group": "g", "in:rmse_limit": 0.05, "m:position_rmse_m": 0.09,
         "m:final_position_error_m": 0.001, "m:max_load_swing_rad": 0.1},
        {"case_id": "00_ni_ssmpc", "sample": 0, "controller": "ni_ssmpc", "status": "diverged", "reason": "angle",
         "in:case": "a", "in:group": "g", "in:rmse_limit": 0.05},
        {"case_id": "01_lqr", "sample": 1, "controller": "lqr", "status": "ok", "reason": "", "in:case": "b",
         "in:group": "g", "in:rmse_limit": math.nan, "m:position_rmse_m": 0.9, "m:final_position_error_m": 0.2,
         "m:max_load_swing_rad": 0.5},
    ])
    table = envelope.summarize(frame)
    success = dict(zip(table.case + " " + table.controller, table.success))
    assert success == {"a lqr": True, "a i_ssmpc": False, "a ni_ssmpc": False, "b lqr": False}
    # tracked; RMSE above its limit; diverged; started off the reference and did not converge
    text = envelope.success_matrix(table)
    assert "| a | ✓ 0.010 / 0.001 | ✗ 0.090 / 0.001 | ✗ diverged |" in text
    assert "| b | ✗ 0.900 / 0.200 | – | – |" in text


def _row(case_id, sample, controller, status, rmse):
    return {"case_id": f"{case_id}_{controller}", "sample": sample, "controller": controller, "status": status,
            "reason": "", "in:case": case_id, "in:group": "g", "in:rmse_limit": math.nan,
            "m:position_rmse_m": rmse, "m:final_position_error_m": 0.001, "m:max_load_swing_rad": 0.1}


def test_the_report_lists_the_cases_where_an_mpc_is_above_the_lqr():
    """An MPC above the LQR (its fallback law) is listed with the ratio; equal, below, or a case the LQR
    did not complete is not; the counts are over the MPC's completed cases."""
    frame = pd.DataFrame([
        _row("a", 0, "lqr", "ok", 0.05), _row("a", 0, "i_ssmpc", "ok", 0.06), _row("a", 0, "ni_ssmpc", "ok", 0.04),
        _row("b", 1, "lqr", "diverged", 9.0), _row("b", 1, "i_ssmpc", "ok", 0.9), _row("b", 1, "ni_ssmpc", "ok", 0.8),
        _row("c", 2, "lqr", "ok", 0.1), _row("c", 2, "i_ssmpc", "ok", 0.1), _row("c", 2, "ni_ssmpc", "diverged", 5.0),
    ])
    table = envelope.summarize(frame)
    above = envelope.above_lqr(table)
    assert list(zip(above.case, above.controller)) == [("a", "i_ssmpc")]
    assert above.ratio.iloc[0] == pytest.approx(0.06 / 0.05, rel=1e-12)
    text = envelope.above_lqr_text(table)
    assert "I-SSMPC: 1 of 3 completed cases; largest excess 10.00 mm (a), largest ratio 1.200." in text
    assert "NI-SSMPC: 0 of 2 completed cases." in text
    assert "| a | I-SSMPC | 0.06000 | 0.05000 | 1.200 |" in text


@pytest.mark.slow
def test_envelope_command_runs_the_grid_on_dask(tmp_path):
    from tiltrotor_drake.cli import main

    assert main(["envelope", "--out", str(tmp_path), "--jobs", "1", "--duration-scale", "0.01",
                 "--no-progress"]) == 0
    table = pd.read_csv(tmp_path / "envelope.csv")
    assert len(table) == 63 and set(table.controller) == set(CONTROLLERS)
    assert {"status", "reason", "position_rmse_m", "final_error_m", "max_load_swing_rad"} <= set(table.columns)
    report = (tmp_path / "envelope.md").read_text()
    assert "| case | LQR | I-SSMPC | NI-SSMPC |" in report and "above the LQR's (its own fallback law)" in report
    assert len(list((tmp_path / "cases").glob("*.parquet"))) == 63  # the sweep's resumable rows
