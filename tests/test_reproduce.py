"""The Chapter 5 protocol command on a short horizon: files, tables, claims, report."""

import dataclasses

import pandas as pd
import pytest

from tiltrotor_drake.cli import main
from tiltrotor_drake.experiments import reproduce
from tiltrotor_drake.model.params import COORDINATE_NAMES, INPUT_NAMES


def test_dissertation_tables_transcribed():
    # spot checks against the text of Tables 5 and 6
    assert reproduce.TABLE_5["f_r"]["lqr"] == 24.681662 and reproduce.TABLE_5["tau_l"]["ni_ssmpc"] == 6.226658
    assert reproduce.TABLE_6["gamma_2"]["i_ssmpc"] == 0.015684 and reproduce.TABLE_6["z"]["i_ssmpc"] == 0.000005
    assert set(reproduce.TABLE_6) == set(COORDINATE_NAMES) and set(reproduce.TABLE_5) == set(INPUT_NAMES)


@pytest.mark.slow
def test_reproduce_short_horizon_writes_everything(tmp_path, capsys):
    code = reproduce.cli_main(["--out", str(tmp_path), "--duration", "2", "--jobs", "2", "--qp-solver", "daqp",
                               "--no-progress", "--diagnostics"])
    assert code == 0
    mse = pd.read_csv(tmp_path / "mse.csv", index_col=0)
    tv = pd.read_csv(tmp_path / "tv.csv", index_col=0)
    assert list(mse.index) == list(COORDINATE_NAMES) and list(tv.index) == list(INPUT_NAMES)
    expected = {f"{c}_{k}" for c in ("lqr", "lqr_a2", "i_ssmpc", "ni_ssmpc") for k in ("nominal", "plus30", "minus30")}
    assert set(mse.columns) == expected and set(tv.columns) == expected
    report = (tmp_path / "report.md").read_text()
    assert "Table 5" in report and "Table 6" in report and "qualitative claims" in report and "Diagnostics" in report
    assert (tmp_path / "figures" / "nominal_tracking_errors.png").exists()
    # every figure, drawn on the runs' worker pool: 7 nominal (6 groups, the 3-D path) + 4 per controller
    drawn = sorted(p.name for p in (tmp_path / "figures").glob("*.png"))
    assert len(drawn) == 7 + 4 * 4 and len(set(drawn)) == len(drawn)
    assert all((tmp_path / "figures" / f).stat().st_size > 10_000 for f in drawn)
    assert "integral-bound reading" in report and "QP solver | daqp" in report and "LQR (Appendix A.2), +30 % plant" in report
    out = capsys.readouterr().out.strip().splitlines()
    assert out[-1].startswith("Summary of ") and "not reproducible on this model" in out[-1]
    assert any(line.strip().startswith(("reproduced", "differs", "not reproducible")) for line in out[1:-1])


def test_claims_are_computed_from_the_numbers():
    """A synthetic result set where every claim holds, then one where the TV claim fails."""
    def result(c, k, tv, mse_pos, mse_load):
        m = {f"tv_{u}": tv for u in INPUT_NAMES}
        m.update({f"mse_{s}": mse_pos for s in ("x", "y", "z")})
        m.update({f"mse_{s}": mse_load for s in ("gamma_1", "gamma_2")})
        m.update({f"mse_{s}": 0.0 for s in ("phi", "theta", "psi", "alpha_r", "alpha_l")})
        m.update({"input_violation_max": 0.0, "position_rmse_m": mse_pos ** 0.5 * 3**0.5})
        return {"controller": c, "case": k, "status": "ok", "metrics": m}

    good = [result("lqr", "nominal", 10, 1e-3, 1e-3), result("i_ssmpc", "nominal", 5, 5e-4, 2e-3),
            result("ni_ssmpc", "nominal", 7, 4e-4, 2e-3)]
    mse, tv = reproduce.tables(good)
    claims = reproduce.check_claims(good, mse, tv)
    assert all(c["pass"] for c in claims), [c for c in claims if not c["pass"]]
    bad = [result("lqr", "nominal", 4, 1e-3, 1e-3)] + good[1:]
    mse, tv = reproduce.tables(bad)
    failed = {c["claim"] for c in reproduce.check_claims(bad, mse, tv) if not c["pass"]}
    assert "both MPCs have lower TV than LQR on f_r" in failed


def test_bad_arguments(tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("")
    for args, named in ((["--jobs", "0"], "--jobs"), (["--qp-solver", "gurobi"], "--qp-solver"),
                        (["--duration", "-1"], "--duration"), (["--out", str(afile)], "--out")):
        assert main(["reproduce", *args]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and named in err


# ----------------------------------------------------------------------------- verdicts on synthetic tables
def _result(controller, case, tv=10.0, pos=1e-3, gamma=0.02, rmse=0.05):
    m = {f"tv_{u}": tv for u in INPUT_NAMES}
    m.update({f"mse_{s}": pos for s in ("x", "y", "z")})
    m.update({f"mse_{s}": gamma for s in ("gamma_1", "gamma_2")})
    m.update({f"mse_{s}": 0.0 for s in ("phi", "theta", "psi", "alpha_r", "alpha_l")})
    m.update({"input_violation_max": 0.0, "position_rmse_m": rmse})
    return {"controller": controller, "case": case, "status": "ok", "metrics": m}


def _verdicts(results, floor=None):
    mse, tv = reproduce.tables(results)
    return {c["claim"]: c for c in reproduce.check_claims(results, mse, tv, floor)}


def test_verdicts_on_synthetic_tables():
    # A.2 rough and slow, Riccati smooth and accurate, the MPCs in between: the TV claims hold only with A.2.
    runs = [_result("lqr_a2", "nominal", tv=30, pos=2e-3, gamma=0.010), _result("lqr", "nominal", tv=5, pos=1e-4, gamma=0.010),
            _result("i_ssmpc", "nominal", tv=12, pos=5e-4, gamma=0.020), _result("ni_ssmpc", "nominal", tv=14, pos=4e-4, gamma=0.020)]
    v = _verdicts(runs)
    assert v["both MPCs have lower TV than LQR on f_r"]["verdict"] == "reproduced with the dissertation's LQR"
    assert "Riccati" in v["both MPCs have lower TV than LQR on f_r"]["reason"]
    assert v["I-SSMPC has the lowest TV on tau_l"]["verdict"] == "reproduced with the dissertation's LQR"
    assert v["NI-SSMPC has the lowest position MSE (x + y + z)"]["verdict"] == "reproduced with the dissertation's LQR"
    assert v["LQR has lower MSE than both MPCs on gamma_1"]["verdict"] == "reproduced"  # both LQRs lower
    assert v["I-SSMPC tracks the circle (position RMSE below 0.1 m)"]["verdict"] == "reproduced"
    # Both LQRs rough: reproduced outright.
    runs[1] = _result("lqr", "nominal", tv=20, pos=2e-3, gamma=0.010)
    assert _verdicts(runs)["both MPCs have lower TV than LQR on f_l"]["verdict"] == "reproduced"


def test_ties_within_one_percent_are_not_lower():
    runs = [_result("lqr_a2", "nominal", tv=10.0), _result("lqr", "nominal", tv=10.0),
            _result("i_ssmpc", "nominal", tv=9.95), _result("ni_ssmpc", "nominal", tv=9.0)]
    c = _verdicts(runs)["both MPCs have lower TV than LQR on f_r"]
    assert c["verdict"] == "differs" and "tie" in c["reason"], c
    runs[2] = _result("i_ssmpc", "nominal", tv=9.85)  # 1.5 % lower: no longer a tie
    assert _verdicts(runs)["both MPCs have lower TV than LQR on f_r"]["verdict"] == "reproduced"
    assert reproduce.is_tie(1.0, 1.0099) and not reproduce.is_tie(1.0, 1.011)


def test_load_angle_claim_against_the_static_floor():
    # Every run settles on the floor (within 2 %) and Table 6's LQR (0.0080 / 0.0127) is below it.
    floor = {"gamma_1": 0.0128, "gamma_2": 0.0156}
    runs = [_result(c, "nominal", gamma=0.0131) for c in reproduce.RUNS]
    c = _verdicts(runs, floor)["LQR has lower MSE than both MPCs on gamma_1"]
    assert c["verdict"] == "not reproducible on this model"
    assert "B(q)u + F_ext = G(q)" in c["reason"]
    assert "0.0128" in c["reason"].split(". ")[0] and "0.0080" in c["reason"].split(". ")[0]  # the printed "why"
    # Without the floor (or if our runs were below it) it is only "differs".
    assert _verdicts(runs, {})["LQR has lower MSE than both MPCs on gamma_1"]["verdict"] == "differs"
    assert _verdicts(runs)["LQR has lower MSE than both MPCs on gamma_1"]["verdict"] == "not reproducible on this model"
    low = [_result(c, "nominal", gamma=0.0131 if c.endswith("ssmpc") else 0.010) for c in reproduce.RUNS]
    assert _verdicts(low, floor)["LQR has lower MSE than both MPCs on gamma_1"]["verdict"] == "reproduced"


def test_differs_names_the_diagnostic_that_flips_the_claim():
    runs = [_result("lqr_a2", "nominal", pos=1e-3), _result("lqr", "nominal", pos=1e-3),
            _result("i_ssmpc", "nominal", pos=2e-3), _result("ni_ssmpc", "nominal", pos=3e-3),
            _result("i_ssmpc", "i_ssmpc_no_integral_bound", pos=5e-4),
            _result("ni_ssmpc", "ni_ssmpc_no_integral_bound", pos=6e-4)]
    c = _verdicts(runs)["both MPCs have lower MSE than LQR on x"]
    assert c["verdict"] == "differs" and c["reason"].startswith("measured cause: the integral-bound reading"), c
    runs[4] = _result("i_ssmpc", "i_ssmpc_no_integral_bound", pos=1.5e-3)  # this variant no longer flips it
    c = _verdicts(runs)["both MPCs have lower MSE than LQR on x"]
    assert c["reason"].startswith("no diagnostic run flips it") and "still does not hold" in c["reason"]


def test_summary_line_counts_the_four_verdicts():
    claims = [{"verdict": v} for v in ("reproduced", "reproduced", "differs", "not reproducible on this model",
                                       "reproduced with the dissertation's LQR")]
    assert reproduce.summary_line(claims) == ("Summary of 5 claims: 2 reproduced, 1 reproduced with the dissertation's "
                                              "LQR, 1 not reproducible on this model, 1 differ.")


def test_static_floor_is_where_the_dissertation_mpcs_sit():
    # Independent of this model's runs: Table 6's MPC γ MSEs sit on the floor (within 2 %), its LQR is below.
    from tiltrotor_drake.experiments.scenarios import table_4_steps

    floor = reproduce.static_mse_floor(table_4_steps(), 100.0)
    for s in ("gamma_1", "gamma_2"):
        for c in ("i_ssmpc", "ni_ssmpc"):
            assert floor[s] <= reproduce.TABLE_6[s][c] <= 1.02 * floor[s], (s, c, floor[s])
        assert reproduce.TABLE_6[s]["lqr"] < floor[s]


@pytest.mark.parametrize("gain", ["riccati", "appendix_a2"])
def test_static_settled_angles_equal_a_long_hover_under_the_same_forces(gain):
    # The floor's settled angles come from the statics B(q)u + F_ext = G(q); here the closed loop flies a
    # hover with all of Table 4's forces switched on at t = 0 and we read where γ (and the rest) settle.
    from tiltrotor_drake.experiments.scenarios import (
        ControllerConfig,
        DisturbanceConfig,
        HoverConfig,
        InitialConfig,
        Scenario,
        StepDisturbance,
        TrajectoryConfig,
        table_4_steps,
    )
    from tiltrotor_drake.experiments.simulate import run_scenario

    steps = [StepDisturbance(s.dof, s.value, 0.0) for s in table_4_steps()]
    scenario = Scenario(name="hover_under_table_4", duration=30.0, controller=ControllerConfig(kind="lqr", gain=gain),
                        trajectory=TrajectoryConfig(hover=HoverConfig(position=[0.0, 0.0, 1.0])),
                        initial=InitialConfig(position=[0.0, 0.0, 1.0], at_equilibrium=True),
                        disturbances=DisturbanceConfig(steps=steps)).validate()
    results = run_scenario(scenario)
    assert results.status == "ok", results.reason
    end = results.frame.iloc[-1]
    settled = reproduce.static_settled(steps, 30.0).iloc[-1]
    for name in ("gamma_1", "gamma_2", "phi", "theta", "alpha_r", "alpha_l"):
        assert end[name] == pytest.approx(settled[name], abs=1e-5), name
    assert abs(end["gamma_1"] - settled["gamma_1_ref"]) > 0.1  # far from the force-free equilibrium


def test_help_says_what_the_exit_status_means(capsys):
    with pytest.raises(SystemExit) as info:
        reproduce.cli_main(["--help"])
    assert info.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "Exit status 0 means the protocol ran" in text and "not that every claim held" in text


def test_figures_become_ready_when_all_their_runs_have_finished(tmp_path):
    """ready_figure_tasks: the nominal figures once the four nominal runs are in, a controller's ±30 % figures
    once its three cases are, each task once; together they are figure_tasks of the whole protocol."""
    expected = {(c, k) for k in reproduce.CASES for c in reproduce.RUNS}
    results = [{"controller": c, "case": k, "frame": str(tmp_path / f"{c}_{k}.parquet")}
               for k in reproduce.CASES for c in reproduce.RUNS]
    submitted, arrived, seen = set(), [], []
    for r in results:
        arrived.append(r)
        ready = reproduce.ready_figure_tasks(tmp_path, arrived, expected, submitted)
        finished = {(x["controller"], x["case"]) for x in arrived}
        for task in ready:
            needed = ({(c, "nominal") for c in reproduce.RUNS} if task["prefix"] == "nominal"
                      else {(task["prefix"].removeprefix("uncertainty_"), k) for k in reproduce.CASES})
            assert needed <= finished, task["prefix"]
            assert len(task["runs"]) == len(needed)  # drawn with all of its runs
        seen += [(t["prefix"], t["group"]) for t in ready]
        if len(arrived) == len(reproduce.RUNS):  # the nominal case is complete
            assert {p for p, _ in seen} == {"nominal"}
    whole = [(t["prefix"], t["group"]) for t in reproduce.figure_tasks(tmp_path, results)]
    assert sorted(seen) == sorted(whole) and len(seen) == len(set(seen))
    assert reproduce.ready_figure_tasks(tmp_path, results, set(), submitted) == []  # nothing twice


@pytest.mark.slow
def test_worker_pool_forks_preloaded_workers():
    """The protocol's workers are forks of a server that has imported the toolkit (not fresh interpreters)."""
    import multiprocessing

    from tiltrotor_drake.experiments import workers

    if "forkserver" not in multiprocessing.get_all_start_methods():
        pytest.skip("no fork server on this platform")
    import gc

    pool = reproduce.worker_pool(2)
    try:
        assert pool.submit(workers.preloaded).result(timeout=120) is True
        # what the server imported is frozen: a worker's garbage collections do not scan it (or copy its pages)
        assert pool.submit(gc.get_freeze_count).result(timeout=120) > 50_000
    finally:
        pool.shutdown()
    assert reproduce.worker_pool(1) is None


@pytest.mark.parametrize("argv, starts", [(["--jobs", "1"], False), (["--jobs=3"], True), ([], True),
                                          (["-h"], False), (["--jobs", "x"], False)])
def test_cli_starts_the_fork_server_early_only_for_parallel_runs(monkeypatch, argv, starts):
    from tiltrotor_drake import cli
    from tiltrotor_drake.experiments import workers

    calls = []
    monkeypatch.setattr(workers, "start_fork_server", lambda: calls.append(1))
    cli._early_workers("reproduce", argv)
    cli._early_workers("run", argv)  # other commands never
    assert calls == ([1] if starts else [])


def test_worker_pool_falls_back_to_spawn_when_the_fork_server_cannot_start(monkeypatch):
    from multiprocessing import forkserver

    from tiltrotor_drake.experiments import workers

    def refuse():
        raise OSError("no socket here")

    monkeypatch.setattr(forkserver, "ensure_running", refuse)
    assert workers.context().get_start_method() == "spawn"
    workers.start_fork_server()  # says nothing, raises nothing


def test_the_claims_are_a_table_of_records():
    """Sixteen claims on a complete protocol, each judged from its record: ids unique, the rankings over the
    dissertation's controllers, each record's own tie tolerance."""
    ids = [c.id for c in reproduce.CLAIMS]
    assert len(ids) == len(set(ids))
    assert len(reproduce.RANKINGS) == 12
    for claim in reproduce.RANKINGS:
        assert set(claim.runs()) <= set(reproduce.CONTROLLERS) and claim.pairs
        assert all(claim.table_value(c) > 0 for c in reproduce.CONTROLLERS)
    runs = [_result(c, k) for k in reproduce.CASES for c in reproduce.RUNS]
    assert len(_verdicts(runs, {})) == 16
    # 3 % apart: lower with the default 1 % tie, a tie within a 5 % one
    runs = [_result("lqr_a2", "nominal", tv=10.0), _result("lqr", "nominal", tv=10.0),
            _result("i_ssmpc", "nominal", tv=9.7), _result("ni_ssmpc", "nominal", tv=9.0)]
    evidence = reproduce.Evidence.of(runs, {})
    claim = reproduce.RANKINGS[0]
    assert claim.text == "both MPCs have lower TV than LQR on f_r"
    assert reproduce.judge_ranking(claim, evidence)["verdict"] == "reproduced"
    loose = dataclasses.replace(claim, tie=0.05)
    judged = reproduce.judge_ranking(loose, evidence)
    assert judged["verdict"] == "differs" and "within 5 %" in judged["reason"], judged


def test_the_output_folder_is_named_before_any_run_and_said_to_stay(monkeypatch, capsys):
    """Without --out: one line on stderr names the new temporary folder, and says it is kept, before the first
    run starts (here the runs are replaced by an exception); --help says the same."""
    import pathlib
    import shutil

    from tiltrotor_drake.experiments.protocol import cli as protocol_cli

    def no_runs(args, out_dir, overrides):
        raise RuntimeError("no runs in this test")

    monkeypatch.setattr(protocol_cli, "_protocol", no_runs)
    with pytest.raises(RuntimeError, match="no runs"):
        protocol_cli.cli_main(["--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tiltrotor reproduce: writing to ") and "kept" in err[0]
    folder = pathlib.Path(err[0].removeprefix("tiltrotor reproduce: writing to ").split(" (")[0])
    assert folder.is_dir()
    shutil.rmtree(folder)
    with pytest.raises(SystemExit):
        protocol_cli.cli_main(["--help"])
    assert "kept after the run" in " ".join(capsys.readouterr().out.split())


def test_the_bounds_verdict_and_the_runs_table_count_commanded_inputs_beyond_bounds(tmp_path):
    """The applied inputs stay within their bounds because the saturation clips: the verdict's numbers and the
    report's runs table say which runs commanded beyond a bound, how often and how far."""
    from tiltrotor_drake.experiments.protocol.claims import commanded_beyond_bounds
    from tiltrotor_drake.experiments.protocol.report import _runs

    runs = [_result(c, "nominal", tv=10.0) for c in reproduce.RUNS] + [_result("lqr_a2", "minus30", tv=10.0)]
    text = "no applied input leaves its bounds (all runs)"
    assert "commanded" not in _verdicts(runs)[text]["numbers"]  # no commanded metrics: nothing said
    for r in runs:
        r["metrics"]["commanded_violation_count"] = 0
        r["metrics"].update({f"commanded_violation_count_{u}": 0 for u in INPUT_NAMES})
        r["metrics"].update({f"commanded_extreme_{u}": 0.0 for u in INPUT_NAMES})
        r["wall_time_s"] = 1.0
    assert _verdicts(runs)[text]["numbers"].endswith("; no commanded input beyond its bounds either")
    runs[-1]["metrics"].update({"commanded_violation_count": 23, "commanded_violation_count_tau_l": 23,
                                "commanded_extreme_tau_l": -4.2813})
    verdict = _verdicts(runs)[text]
    assert verdict["verdict"] == "reproduced"
    assert verdict["numbers"].endswith("commanded beyond bounds in 1 of 5 runs "
                                       "(LQR (Appendix A.2) −30 %, τ_l: 23 samples, to −4.28 N·m)")
    assert commanded_beyond_bounds(runs[-1]["metrics"]) == "τ_l: 23 samples, to −4.28 N·m"
    two = {**runs[-1]["metrics"], "commanded_violation_count": 24, "commanded_violation_count_f_l": 1,
           "commanded_extreme_f_l": 17.5}
    assert commanded_beyond_bounds(two) == "f_l: 1 sample, to 17.5 N; τ_l: 23 samples, to −4.28 N·m"
    assert commanded_beyond_bounds({}) == "–"
    table = _runs(runs)
    assert "| commanded beyond bounds |" in table[5] and table[-1].endswith("| τ_l: 23 samples, to −4.28 N·m |")
    assert table[-2].endswith("| 0 |")


def test_the_mpc_kernels_are_compiled_once_in_the_main_process_before_the_progress_bar(monkeypatch, capsys, tmp_path):
    """A DAQP protocol on a fresh install: one line says the MPC kernels compile (and how long that takes), a
    short run of the first DAQP MPC job compiles them here, then the bar starts and the workers load them
    from the cache; nothing when they are cached or no job runs a DAQP MPC."""
    from tiltrotor_drake.experiments.protocol import runs

    warmed, order = [], []
    monkeypatch.setattr(runs, "run_scenario", lambda scenario: warmed.append(scenario))
    monkeypatch.setattr(runs, "_mpc_kernels_cached", lambda: False)
    daqp = runs.protocol_jobs(tmp_path, 100.0, ["controller.qp_solver=daqp"])
    assert runs.compile_mpc_kernels_once(daqp) is True
    (scenario,) = warmed
    assert scenario.controller.qp_solver == "daqp" and scenario.duration == runs.WARM_UP_DURATION
    assert scenario.controller.kind != "lqr"
    err = capsys.readouterr().err.splitlines()
    assert err[0] == runs.COMPILE_LINE and "minutes" in err[0] and err[1].startswith("tiltrotor reproduce: MPC kernels compiled in")
    assert runs.compile_mpc_kernels_once(runs.protocol_jobs(tmp_path, 100.0)) is False  # clarabel: nothing to compile
    monkeypatch.setattr(runs, "_mpc_kernels_cached", lambda: True)
    assert runs.compile_mpc_kernels_once(daqp) is False and len(warmed) == 1

    class Bar:
        def __init__(self, total, show):
            order.append("bar")

        def running(self, jobs):
            pass

        def finished(self, r):
            pass

        def close(self):
            pass

    monkeypatch.setattr(runs, "compile_mpc_kernels_once", lambda todo: order.append("compile"))
    monkeypatch.setattr(runs, "_Progress", Bar)
    monkeypatch.setattr(runs, "_run_one", lambda job: order.append("run") or {**job, "status": "ok", "metrics": {}})
    runs.run_protocol(tmp_path, jobs=1, controllers=("i_ssmpc",), cases=("nominal",), progress=False)
    assert order == ["compile", "bar", "run"]
