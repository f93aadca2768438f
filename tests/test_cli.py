"""The ``tiltrotor`` console script."""

import json
import subprocess
import sys

import pytest

from tiltrotor_drake.cli import main
from tiltrotor_drake.model.equilibrium import TABLE_2


def test_equilibrium_json_keys_and_values(capsys):
    assert main(["equilibrium", "--json"]) == 0
    values = json.loads(capsys.readouterr().out)
    assert list(values) == ["phi", "theta", "alpha_r", "alpha_l", "gamma_1", "gamma_2", "f_r", "f_l", "tau_r", "tau_l"]
    assert values["f_r"] == pytest.approx(TABLE_2["f_r"], rel=2e-3)


def test_equilibrium_table(capsys):
    assert main(["equilibrium"]) == 0
    out = capsys.readouterr().out
    assert "Table 2" in out and "gamma_2" in out


def test_console_script_installed():
    out = subprocess.run([sys.executable, "-m", "tiltrotor_drake.cli", "equilibrium", "--json"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "theta" in json.loads(out.stdout)


def test_bench_plant_quick(capsys):
    assert main(["bench", "--quick", "--json", "--section", "plant"]) == 0
    values = json.loads(capsys.readouterr().out)["plant"]
    assert values["plant_derivative_us"] > 0 and values["plant_open_loop_rtf"] > 0


def test_bad_command_is_one_line_with_status_2(capsys):
    assert main(["no-such-command"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "invalid choice: 'no-such-command'" in err
