"""The Chapter 5 protocol command on a short horizon: files, tables, claims, report."""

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
    assert set(mse.columns) == {f"{c}_{k}" for c in reproduce.CONTROLLERS for k in reproduce.CASES}
    report = (tmp_path / "report.md").read_text()
    assert "Table 5" in report and "Table 6" in report and "Qualitative claims" in report and "Diagnostics" in report
    assert (tmp_path / "figures" / "nominal_i_ssmpc_vs_lqr_positions.png").exists()
    out = capsys.readouterr().out
    # the printed verdicts are the report's (a 2 s run proves no claim either way: the numbers are checked in
    # test_chapter5_regression.py)
    passed, failed = out.count("[PASS]"), out.count("[FAIL]")
    assert passed + failed > 0 and f"{passed}/{passed + failed} claims reproduce" in out
    assert f"{passed} of {passed + failed} claims reproduce." in report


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
