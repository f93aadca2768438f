"""Closed-loop diagrams from scenarios: every YAML runs, Results round-trip, failures are explicit."""

import json
import pathlib
import time

import numpy as np
import pandas as pd
import pytest

from tiltrotor_drake.cli import main
from tiltrotor_drake.experiments.diagram_config import closed_loop_config
from tiltrotor_drake.experiments.scenarios import chapter5_scenario, load_scenario, scenario_from_dict
from tiltrotor_drake.experiments.simulate import cli_main, run_scenario
from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.model.params import COORDINATE_NAMES, INPUT_NAMES, STATE_NAMES
from tiltrotor_drake.systems.closed_loop import InitialState, MakeClosedLoopDiagram

DIAGRAMS = sorted((pathlib.Path(__file__).parent.parent / "diagrams").glob("*.yaml"))


def test_diagram_has_named_systems_and_ports():
    loop = MakeClosedLoopDiagram(closed_loop_config(chapter5_scenario("ni_ssmpc", duration=1.0)))
    names = {s.get_name() for s in loop.diagram.GetSystems()}
    assert {"plant", "reference", "controller", "saturation", "disturbances"} <= names
    assert loop.controller.GetInputPort("state").size() == 20
    assert loop.log_period == 0.012


@pytest.mark.parametrize("path", DIAGRAMS, ids=lambda p: p.stem)
def test_every_yaml_loads_and_runs_short(path):
    scenario = load_scenario(path, ["duration=0.6"])
    results = run_scenario(scenario)
    assert results.status == "ok", results.reason
    f = results.frame
    assert {"time", *STATE_NAMES, *INPUT_NAMES, *(f"{c}_ref" for c in COORDINATE_NAMES)} <= set(f.columns)
    assert f["time"].iloc[-1] == pytest.approx(0.6, abs=0.013)
    assert np.all(np.isfinite(f[list(STATE_NAMES)].to_numpy()))


def test_chapter5_yaml_equals_embedded_default():
    for name, controller, gain in (("lqr", "lqr", "riccati"), ("lqr_a2", "lqr", "appendix_a2"),
                                   ("i_ssmpc", "i_ssmpc", "riccati"), ("ni_ssmpc", "ni_ssmpc", "riccati")):
        for case, k in (("nominal", 0.0), ("plus30", 0.3), ("minus30", -0.3)):
            from_file = load_scenario(pathlib.Path(__file__).parent.parent / "diagrams" / f"ch5_{name}_{case}.yaml")
            embedded = chapter5_scenario(controller, k, gain=gain)
            assert from_file.name == embedded.name.replace("+30%", "plus30").replace("-30%", "minus30")
            for field in ("duration", "controller", "trajectory", "initial", "disturbances", "uncertainty", "actuators"):
                assert getattr(from_file, field) == getattr(embedded, field), (controller, case, field)


def test_initial_state_chapter5_and_equilibrium():
    eq = hover_equilibrium()
    s = chapter5_scenario()
    np.testing.assert_array_equal(InitialState(closed_loop_config(s).initial, eq), np.r_[3.0, 0.0, 1.0, np.zeros(17)])
    s2 = scenario_from_dict({"initial": {"position": [0, 0, 2], "at_equilibrium": True, "load_offset": [0.1, 0.0]}})
    x0 = InitialState(closed_loop_config(s2).initial, eq)
    assert x0[4] == pytest.approx(eq.theta) and x0[8] == pytest.approx(eq.gamma_1 + 0.1)


def test_results_round_trip_and_saved_metrics_match_the_saved_frame(tmp_path):
    results = run_scenario(chapter5_scenario("i_ssmpc", duration=1.5))
    paths = results.save(tmp_path, figures=True)
    loaded = pd.read_parquet(paths["parquet"])
    pd.testing.assert_frame_equal(loaded, results.frame)
    import pyarrow.parquet as pq

    meta = pq.ParquetFile(paths["parquet"]).metadata  # float time series: no dictionary pages (40 % of the write)
    encodings = {e for g in range(meta.num_row_groups) for c in range(meta.num_columns)
                 for e in meta.row_group(g).column(c).encodings}
    assert encodings and not any("DICTIONARY" in e for e in encodings), encodings
    saved = json.loads(paths["metrics"].read_text())["metrics"]
    # metrics.json against the saved time series, computed here without the metrics module (not compared with
    # compute_metrics itself); equal up to the order of the floating-point sums
    by_hand = {
        "mse_x": np.mean((loaded["x"] - loaded["x_ref"]) ** 2),
        "mse_gamma_2": np.mean((loaded["gamma_2"] - loaded["gamma_2_ref"]) ** 2),
        "tv_tau_l": np.abs(np.diff(loaded["tau_l"])).sum(),
        "max_load_swing_rad": np.hypot(loaded["gamma_1"] - loaded["gamma_1_ref"],
                                       loaded["gamma_2"] - loaded["gamma_2_ref"]).max(),
        "solve_time_median_s": np.median(loaded["solve_time_s"]),
        "fallback_steps": int((loaded["fallback_level"] > 0).sum()),
        "qp_failures": int((loaded["qp_status"] >= 2).sum()),  # QpStatus INFEASIBLE and worse
        "duration_s": loaded["time"].iloc[-1] - loaded["time"].iloc[0],
    }
    for key, value in by_hand.items():
        assert saved[key] == pytest.approx(value, rel=1e-12, abs=1e-15), key
    assert saved["mse_x"] > 0 and saved["tv_tau_l"] > 0  # a run that moved
    assert (tmp_path / "positions.png").exists()
    csv = pd.read_csv(paths["csv"])
    np.testing.assert_allclose(csv["x"].to_numpy(), results.frame["x"].to_numpy(), rtol=1e-12)


def test_inputs_are_logged_at_ts():
    """(Saturation on every input is tested in test_closed_loop_wiring.py: this Chapter 5 run never saturates.)"""
    results = run_scenario(chapter5_scenario("lqr", duration=2.0))
    np.testing.assert_allclose(np.diff(results.frame["time"].to_numpy()), 0.012, rtol=0, atol=1e-12)


def test_divergence_stops_with_reason():
    """Thrust limits too low to hover: the vehicle falls and the run stops, saying why."""
    scenario = scenario_from_dict({"duration": 30.0, "actuators": {"thrust_max": 3.0},
                                   "trajectory": {"hover": {"position": [0, 0, 1]}},
                                   "initial": {"position": [0, 0, 1], "at_equilibrium": True}})
    results = run_scenario(scenario)
    # it falls and is stopped by the 25 m position limit, not by an error (each limit: test_divergence.py)
    assert results.status == "diverged" and results.reason.startswith("position"), (results.status, results.reason)
    assert 1.0 < results.simulated_time < 30.0


def test_wall_time_limit():
    results = run_scenario(chapter5_scenario("lqr", duration=50.0), wall_time_limit=0.2)
    assert results.status == "timeout" and "wall-clock" in results.reason


def test_multibody_plant_in_the_loop_matches_euler_lagrange():
    a = run_scenario(chapter5_scenario("lqr", duration=1.0))
    s = chapter5_scenario("lqr", duration=1.0)
    s.plant.model = "multibody"
    b = run_scenario(s.validate())
    assert b.status == "ok"
    np.testing.assert_allclose(b.frame[list(STATE_NAMES)].to_numpy(), a.frame[list(STATE_NAMES)].to_numpy(), atol=1e-5)


def test_cli_run_writes_outputs(tmp_path, capsys):
    out = tmp_path / "run"
    code = cli_main([str(DIAGRAMS[0]), "--out", str(out), "--set", "duration=0.5", "--no-progress"])
    assert code == 0
    assert (out / "timeseries.csv").exists() and (out / "timeseries.parquet").exists() and (out / "metrics.json").exists()
    assert "RTF" in capsys.readouterr().out


def test_cli_run_bad_scenario_is_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("controller:\n  kind: pid\n")
    assert main(["run", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "controller.kind" in err


def test_cli_record_writes_meshcat_html_or_skips_viewer(tmp_path, capsys):
    """With Meshcat: a self-contained HTML animation of the run; without (DRAKE_ALLOW_NETWORK=none): the run still completes."""
    from tiltrotor_drake.systems.meshcat_scene import StartMeshcatIfAvailable

    out = tmp_path / "rec"
    code = cli_main([str(DIAGRAMS[0].parent / "hover_gust.yaml"), "--out", str(out), "--record", "--set", "duration=1.0", "--no-progress"])
    assert code == 0 and (out / "timeseries.parquet").exists()
    if StartMeshcatIfAvailable() is None:
        assert not (out / "meshcat.html").exists()
        pytest.skip("Meshcat unavailable here: the viewer part is skipped, the run was checked")
    html = (out / "meshcat.html").read_text()
    assert len(html) > 10_000 and "animation" in html.lower()


def test_integral_limit_setting_reaches_the_controller():
    """The anti-windup clamp holds ξ within ±state_box.integral; with ``none`` it does not."""
    base = {"duration": 3.0, "controller": {"kind": "ni_ssmpc", "qp_solver": "daqp", "state_box": {"integral": 0.01},
                                             "integral_limit": "anti_windup"},
            "trajectory": {"hover": {"position": [0, 0, 1]}},
            "initial": {"position": [0, 0, 1], "at_equilibrium": True},
            "disturbances": {"steps": [{"dof": "x", "value": 1.0, "time": 0.0}]}}
    clamped = run_scenario(scenario_from_dict(base))
    free = run_scenario(scenario_from_dict(base, ["controller.integral_limit=none"]))
    ctrl_c, ctrl_f = clamped.closed_loop.controller, free.closed_loop.controller
    xi_c = ctrl_c.integral_state(ctrl_c.GetMyContextFromRoot(clamped.extras["simulator"].get_context()))
    xi_f = ctrl_f.integral_state(ctrl_f.GetMyContextFromRoot(free.extras["simulator"].get_context()))
    assert abs(xi_c[0]) <= 0.01 + 1e-12 and abs(xi_f[0]) > 0.01


def test_unconstrained_ni_ssmpc_with_riccati_terminal_and_m_equal_n_flies_like_the_lqr():
    """End to end through the whole diagram: NI-SSMPC with L = P (Riccati of the hover model),
    M = N and no constraints is the infinite-horizon LQR (Section 5.5), so on a hover
    reference (a = 0, where both use the same model) the two closed loops coincide."""
    base = {"duration": 6.0, "trajectory": {"hover": {"position": [0, 0, 1.5]}},
            "initial": {"position": [0.3, -0.2, 1.2], "load_offset": [0.1, 0.0]},
            "disturbances": {"steps": [{"dof": "x", "value": 1.0, "time": 1.0}, {"dof": "gamma_1", "value": 0.05, "time": 2.0}]}}
    lqr = run_scenario(scenario_from_dict(base))
    mpc = run_scenario(scenario_from_dict(base, [
        "controller.kind=ni_ssmpc", "controller.qp_solver=daqp", "controller.terminal_cost=riccati",
        "controller.control_horizon=5", "controller.state_constraints=false", "controller.integral_limit=none",
    ]))
    cols = list(STATE_NAMES) + list(INPUT_NAMES)
    np.testing.assert_allclose(mpc.frame[cols].to_numpy(), lqr.frame[cols].to_numpy(), atol=1e-6)
    assert lqr.metrics["tv_f_r"] > 0.5  # the run did something


def test_run_twice_into_one_out_leaves_exactly_the_second_runs_files(tmp_path, capsys):
    """``run --out D`` twice: D holds the second run only (no file of the first one beside it)."""
    out = tmp_path / "run"
    hover = str(DIAGRAMS[0].parent / "hover_gust.yaml")
    assert main(["run", hover, "--out", str(out), "--set", "duration=0.6", "--no-progress"]) == 0
    first = {p.name for p in out.iterdir()}
    (out / "extra_from_an_older_version.png").write_bytes(b"stale")  # a file only the first run had
    assert main(["run", hover, "--out", str(out), "--set", "duration=0.3", "--set", "name=second", "--no-progress"]) == 0
    assert {p.name for p in out.iterdir()} == first  # same kind of run, same files, and nothing else
    assert json.loads((out / ".tiltrotor-run.json").read_text())["scenario"] == "second"
    frame = pd.read_parquet(out / "timeseries.parquet")
    assert frame["time"].max() == pytest.approx(0.3, abs=0.013)
    assert pd.read_csv(out / "timeseries.csv")["time"].max() == pytest.approx(frame["time"].max())
    assert load_scenario(out / "scenario.yaml").name == "second"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no staging or old folder left
    capsys.readouterr()


def test_run_out_refuses_a_foreign_folder_unless_overwrite(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("keep")
    hover = str(DIAGRAMS[0].parent / "hover_gust.yaml")
    assert main(["run", hover, "--out", str(out), "--set", "duration=0.2", "--no-progress"]) == 2
    assert "not empty and not the output of a run" in capsys.readouterr().err
    assert (out / "thesis.tex").read_text() == "keep"
    assert main(["run", hover, "--out", str(out), "--set", "duration=0.2", "--no-progress", "--overwrite"]) == 0
    assert not (out / "thesis.tex").exists() and (out / "metrics.json").exists()


def test_wall_time_limit_warns_early_when_the_run_will_not_fit():
    from tiltrotor_drake.experiments.simulate import WallTimeLimitWarning

    # 10 000 s of flight: at any real-time factor this machine reaches (the LQR loop runs at ~100-300x)
    # it needs more than 30 s of wall time, so the warning comes early and the run stops on the 6 s limit;
    # the limit leaves room for a slow first chunk on a loaded machine (the rate is measured after it).
    scenario = chapter5_scenario("lqr", duration=10000.0)
    scenario.wall_time_limit = 6.0
    with pytest.warns(WallTimeLimitWarning, match="more than wall_time_limit = 6 s"):
        results = run_scenario(scenario)
    assert results.status == "timeout" and results.simulated_time < 10000.0


def test_a_slow_first_chunk_is_not_extrapolated_into_a_false_wall_time_warning(monkeypatch):
    """The first chunk carries one-time costs (kernels loaded or compiled on the first sample): the early
    warning measures the real-time factor after it. Here the first AdvanceTo takes 0.6 s more; the 10 s run
    then needs well under a second more, far below its 5 s limit, and must not warn."""
    import warnings

    from pydrake.systems.analysis import Simulator

    from tiltrotor_drake.experiments.simulate import WallTimeLimitWarning

    original, calls = Simulator.AdvanceTo, []

    def slow_first(self, t):
        calls.append(t)
        if len(calls) == 1:
            time.sleep(0.6)
        return original(self, t)

    monkeypatch.setattr(Simulator, "AdvanceTo", slow_first)
    scenario = chapter5_scenario("lqr", duration=10.0)
    scenario.wall_time_limit = 5.0
    with warnings.catch_warnings():
        warnings.simplefilter("error", WallTimeLimitWarning)
        results = run_scenario(scenario)
    assert results.status == "ok" and len(calls) > 2


def test_the_last_chunk_ends_on_the_duration():
    """Chunks end on k·t_s; when that product is an ulp short of the duration (15 · 0.03 = 0.44999…), the run
    still ends on the duration and logs its last sample."""
    scenario = chapter5_scenario("lqr", duration=0.45)
    scenario.controller.sample_time = 0.03
    scenario.logging.period = 0.05
    results = run_scenario(scenario)
    assert results.status == "ok"
    assert results.simulated_time == 0.45
    assert results.frame["time"].iloc[-1] == pytest.approx(0.45, abs=1e-12)
