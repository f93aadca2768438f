"""tiltrotor tune: the specification's errors, the scores, the study (resuming, infeasible trials) and best.yaml,
and the scenario's controller.weights block the study writes."""

import dataclasses
import math
import pathlib

import numpy as np
import optuna
import pandas as pd
import pytest
import yaml

from tiltrotor_drake.cli import main
from tiltrotor_drake.control.linearization import INPUT_WEIGHT_GROUPS, STATE_WEIGHT_GROUPS, default_weights
from tiltrotor_drake.errors import ConfigError
from tiltrotor_drake.experiments.diagram_config import closed_loop_config
from tiltrotor_drake.experiments.scenarios import chapter5_scenario, load_scenario, scenario_from_dict
from tiltrotor_drake.experiments.scenarios.controller import WeightFactors
from tiltrotor_drake.experiments.simulate import run_scenario
from tiltrotor_drake.experiments.tuning import load_tuning_spec, run_study, spec_from_dict
from tiltrotor_drake.experiments.tuning.objectives import score
from tiltrotor_drake.experiments.tuning.outputs import pareto_mask
from tiltrotor_drake.experiments.tuning.study import STORAGE, open_study, trial_runs
from tiltrotor_drake.systems.closed_loop import MakeNominalDesign

ROOT = pathlib.Path(__file__).resolve().parent.parent
#: One 2 s case (two for the designs that are not flown), the Riccati terminal weight (no LMI to solve for new weights), the fast QP; from the Chapter 5
#: start, 1 m from the circle, a 2 s run of the MPC can be behind its LQR (the transient dominates), so the LQR
#: constraint is loosened to leave feasible trials.
TINY = {
    "name": "tiny",
    "cases": [{"scenario": "ch5_ni_ssmpc_plus30", "label": "plus30"}],
    "overrides": ["controller.qp_solver=daqp", "controller.terminal_cost=riccati"],
    "duration": 2.0,
    "search": {"weights": {"position": [0.5, 2.0], "thrust": [0.5, 2.0]}, "horizon": [3, 6]},
    "population": 2,
    "lqr_tolerance": 5.0,
}


def _write(tmp_path: pathlib.Path, data: dict, name: str = "spec.yaml") -> pathlib.Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


# ----------------------------------------------------------------------------- controller.weights
def test_weight_factor_fields_are_the_weight_groups():
    assert [f.name for f in dataclasses.fields(WeightFactors)] == [*STATE_WEIGHT_GROUPS, *INPUT_WEIGHT_GROUPS]


@pytest.mark.parametrize("override, message", [
    ("controller.weights.postion=2", "controller.weights.postion: unknown field (did you mean 'position'?)"),
    ("controller.weights.load=0", "controller.weights.load: must be positive, got 0"),
    ("controller.weights.thrust=.inf", "controller.weights.thrust: must be finite, got inf"),
    ("controller.weights.torque=-1", "controller.weights.torque: must be positive, got -1"),
])
def test_controller_weights_are_checked(override, message):
    with pytest.raises(ConfigError) as err:
        scenario_from_dict(chapter5_scenario("lqr", 0.0, 2.0).to_dict(), [override])
    assert str(err.value).startswith(message)


def test_controller_weights_scale_the_design_weights():
    default = chapter5_scenario("ni_ssmpc", 0.0, 2.0)
    assert closed_loop_config(default).controller.weights == ()
    scaled = scenario_from_dict(default.to_dict(), ["controller.weights.position=2.5", "controller.weights.torque=0.2"])
    config = closed_loop_config(scaled)
    assert config.controller.weights == (("position", 2.5), ("torque", 0.2))
    w, w0 = MakeNominalDesign(config).weights, default_weights(config.nominal_params)
    rho = np.diag(w.sigma_rho) / np.diag(w0.sigma_rho)
    lam = np.diag(w.sigma_lambda) / np.diag(w0.sigma_lambda)
    np.testing.assert_allclose(rho, [2.5] * 3 + [1.0] * 21)
    np.testing.assert_allclose(lam, [1.0, 1.0, 0.2, 0.2])


def test_the_shipped_scenario_with_weights_loads():
    scenario = load_scenario(ROOT / "diagrams" / "ni_ssmpc_tuned.yaml")
    assert scenario.controller.weights.factors()


# ----------------------------------------------------------------------------- the specification
def test_the_example_spec_loads():
    spec, cases = load_tuning_spec(ROOT / "diagrams" / "tuning" / "circle_nominal_pm30.yaml")
    assert [c.label for c in cases] == ["nominal", "plus30", "minus30"]
    assert spec.controllers == ["ni_ssmpc"] and spec.search.dimensions() == 10


@pytest.mark.parametrize("change, message", [
    ({"serach": {}}, "serach: unknown field (did you mean 'search'?)"),
    ({"name": "../out"}, "name: the character '/' may not appear in a name"),
    ({"search": {"weights": {"postion": [0.5, 2]}}}, "search.weights.postion: unknown field (did you mean 'position'?)"),
    ({"search": {"weights": {"position": [2.0, 0.5]}}}, "search.weights.position: must be [lower, upper]"),
    ({"search": {"weights": {"position": [0.0, 2.0]}}}, "search.weights.position[0]: must be positive"),
    ({"search": {"horizon": [6, 3]}}, "search.horizon: must be [low, high] with low <= high"),
    ({"search": {}}, "search: give at least one range"),
    ({"controllers": ["lqr"]}, "controllers[0]: unknown value 'lqr'"),
    ({"objectives": ["position_rmse", "speed"]}, "objectives[1]: unknown value 'speed'"),
    ({"objectives": ["input_tv", "input_tv"]}, "objectives: each entry once"),
    ({"best": "load_swing"}, "best: 'knee' or one of the objectives"),
    ({"cases": []}, "cases: must have at least 1 entries"),
    ({"cases": [{"scenario": "ch5_ni_ssmpc_nomimal"}]}, "cases[0] (ch5_ni_ssmpc_nomimal):"),
    ({"cases": [{"scenario": "ch5_ni_ssmpc_nominal", "overrides": ["controller.horizon=0"]}]},
     "cases[0] (ch5_ni_ssmpc_nominal): controller.horizon: must be in [1, 100]"),
    ({"search": {"horizon": [3, 200]}}, "search.horizon[1]: must be in [1, 100]"),
    ({"cases": [{"scenario": "ch5_ni_ssmpc_nominal"}, {"scenario": "ch5_ni_ssmpc_nominal"}]},
     "cases: the labels must differ"),
])
def test_a_malformed_spec_is_one_line(tmp_path, change, message):
    with pytest.raises(ConfigError) as err:
        load_tuning_spec(_write(tmp_path, {**TINY, **change}))
    text = str(err.value)
    assert text.startswith(f"spec.yaml: {message}") and "\n" not in text


def test_the_command_refuses_a_malformed_spec_before_any_trial(tmp_path, capsys):
    path = _write(tmp_path, {**TINY, "sampler": "grid"})
    out = tmp_path / "study"
    assert main(["tune", str(path), "--trials", "2", "--out", str(out), "--workers", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "tiltrotor tune: spec.yaml: sampler: unknown value 'grid' (choose one of: nsga2, tpe)"
    assert not out.exists()


def test_a_design_sets_the_controller_and_the_lqr_reference_shares_the_weights():
    spec, cases = spec_from_dict({**TINY, "cases": [{"scenario": "ch5_ni_ssmpc_nominal", "label": "nominal"},
                                                    *TINY["cases"]]})
    design = {"weights.position": 1.5, "weights.thrust": 0.7, "horizon": 4}
    runs = trial_runs(spec, cases, design)
    assert [(r["label"], r["controller"]) for r in runs] == [
        ("nominal", "ni_ssmpc"), ("nominal", "lqr"), ("plus30", "ni_ssmpc"), ("plus30", "lqr")]
    mpc, lqr = (scenario_from_dict(r["scenario"]).controller for r in runs[:2])
    assert mpc.horizon == 4 and mpc.weights.factors() == (("position", 1.5), ("thrust", 0.7))
    assert lqr.weights.factors() == mpc.weights.factors()
    other = trial_runs(spec, cases, {**design, "horizon": 6})  # the LQR does not depend on N: the same run
    assert other[1]["case_id"] == runs[1]["case_id"] and other[0]["case_id"] != runs[0]["case_id"]


# ----------------------------------------------------------------------------- scores
def _row(status="ok", rmse=0.1, tv=(1.0, 1.0, 0.1, 0.1), swing=0.2, duration=2.0):
    return {"status": status, "reason": "", "simulated_s": duration, "m:position_rmse_m": rmse,
            "m:tv_f_r": tv[0], "m:tv_f_l": tv[1], "m:tv_tau_r": tv[2], "m:tv_tau_l": tv[3],
            "m:max_load_swing_rad": swing}


def test_score_means_the_flown_runs_and_measures_the_lqr_excess():
    ranges = {"a": {"thrust": 17.0, "torque": 4.0}, "b": {"thrust": 17.0, "torque": 4.0}}
    runs = [{"label": "a", "controller": "ni_ssmpc", "row": _row(rmse=0.10)},
            {"label": "b", "controller": "ni_ssmpc", "row": _row(rmse=0.30, swing=0.4)}]
    lqr = {"a": _row(rmse=0.12), "b": _row(rmse=0.25)}
    s = score(["position_rmse", "input_tv", "load_swing"], runs, lqr, ranges)
    tv = (2.0 / 17.0 + 0.2 / 4.0) / 2.0
    np.testing.assert_allclose(s.values, [0.2, tv, 0.3])
    np.testing.assert_allclose(s.constraints, [0.0, 0.05])
    assert not s.feasible
    assert score(["position_rmse"], runs, lqr, ranges, lqr_tolerance=0.25).feasible  # 0.30 <= 1.25 * 0.25


def test_a_lost_run_is_infeasible_and_a_case_the_lqr_loses_is_not_compared():
    ranges = {"a": {"thrust": 17.0, "torque": 4.0}, "b": {"thrust": 17.0, "torque": 4.0}}
    runs = [{"label": "a", "controller": "ni_ssmpc", "row": _row(status="diverged")},
            {"label": "b", "controller": "ni_ssmpc", "row": _row(rmse=0.5)}]
    s = score(["position_rmse"], runs, {"a": _row(rmse=0.01), "b": _row(status="diverged")}, ranges)
    assert s.values == [0.5] and s.constraints == [1.0, 0.0] and not s.feasible
    assert score(["position_rmse"], runs[:1], {}, ranges).values == [math.inf]


def test_pareto_mask_keeps_the_feasible_nondominated_trials():
    frame = pd.DataFrame({"f": [1.0, 2.0, 3.0, 0.5, 2.5], "g": [3.0, 2.0, 1.0, 0.1, 2.5],
                          "feasible": [True, True, True, False, True]})
    assert pareto_mask(frame, ["f", "g"]).tolist() == [True, True, True, False, False]


# ----------------------------------------------------------------------------- the study
def test_a_study_resumes_recovers_an_interrupted_trial_and_writes_a_best_yaml_that_flies(tmp_path):
    """One test (its study is the costly part; the test workers would each fly it): a 2-trial study; a
    process that dies inside its third trial (left RUNNING); the folder continued to 3 finished trials."""
    out = tmp_path / "study"
    spec, cases = spec_from_dict(TINY)
    first = run_study(spec, cases, out, trials=2, workers=0, progress=False)
    runs_after_first = sorted(p.name for p in (out / "cases").glob("*.parquet"))
    trial = open_study(spec, out).ask()
    stale = {"weights.position": trial.suggest_float("weights.position", 0.5, 2.0, log=True),
             "weights.thrust": trial.suggest_float("weights.thrust", 0.5, 2.0, log=True),
             "horizon": trial.suggest_int("horizon", 3, 6)}
    second = run_study(spec, cases, out, trials=3, workers=0, progress=False)

    # resumed: the first trials kept, at most one new trial's runs flown
    assert len(first) == 2 and (second["state"] == "COMPLETE").sum() == 3
    assert first["baseline"].tolist() == [True, False]  # trial 0: the dissertation's design
    pd.testing.assert_frame_equal(first[["number", "position_rmse", "input_tv"]],
                                  second[["number", "position_rmse", "input_tv"]].head(2))
    now = sorted(p.name for p in (out / "cases").glob("*.parquet"))
    assert set(runs_after_first) <= set(now) and len(now) - len(runs_after_first) <= 2 * len(cases)
    for name in ("study.db", "trials.parquet", "pareto.png"):
        assert (out / name).is_file()
    again = run_study(spec, cases, out, trials=3, workers=0, progress=False)  # nothing left to do
    assert len(again) == len(second) and sorted(p.name for p in (out / "cases").glob("*.parquet")) == now

    # the interrupted trial: marked, and its design flown again next
    dead = second[second["number"] == trial.number].iloc[0]
    assert dead["state"] == "FAIL" and dead["interrupted"]
    rerun = second[second["number"] == trial.number + 1].iloc[0]
    assert rerun["state"] == "COMPLETE" and not rerun["interrupted"]
    assert {k: rerun[k] for k in stale} == pytest.approx(stale)

    # the folder belongs to its specification
    other, other_cases = spec_from_dict({**TINY, "seed": 1})
    with pytest.raises(ConfigError, match="holds study 'tiny' of another specification"):
        run_study(other, other_cases, out, trials=1, workers=0, progress=False)

    # best.yaml: the best feasible Pareto trial's design, and it flies
    frame = pd.read_parquet(out / "trials.parquet")
    best = frame[frame["best"]]
    assert len(best) == 1 and best.iloc[0]["feasible"] and best.iloc[0]["pareto"]
    scenario = load_scenario(out / "best.yaml")
    row = best.iloc[0]
    assert scenario.controller.horizon == row["horizon"] and scenario.controller.kind == "ni_ssmpc"
    factors = dict(scenario.controller.weights.factors())
    assert factors.get("position", 1.0) == pytest.approx(row["weights.position"])
    assert run_scenario(scenario).status == "ok"


def test_a_trial_with_a_lost_case_is_infeasible(tmp_path):
    spec, cases = spec_from_dict({**TINY, "name": "lost", "wall_time_limit": 1e-4})
    frame = run_study(spec, cases, tmp_path / "lost", trials=1, workers=0, progress=False)
    row = frame.iloc[0]
    assert row["state"] == "COMPLETE" and row["failed_cases"] == 1 and not row["feasible"]
    assert not row["pareto"] and not (tmp_path / "lost" / "best.yaml").exists()
    study = optuna.load_study(study_name="lost", storage=f"sqlite:///{tmp_path / 'lost' / STORAGE}")
    assert study.trials[0].constraints["failed_cases"] == 1.0
