"""The ``tiltrotor`` console script."""

import json
import pathlib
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


def _python(code: str) -> subprocess.CompletedProcess:
    import os

    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}  # a pipe's output stays buffered
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)


def test_exit_now_runs_the_exit_handlers_flushes_and_keeps_the_status():
    """The console script ends without the interpreter's teardown, but as a normal exit would otherwise: the
    atexit handlers run, buffered output reaches the pipe, the status is the command's."""
    out = _python("import atexit, sys\n"
                  "from tiltrotor_drake.cli import exit_now\n"
                  "atexit.register(lambda: print('handler ran', file=sys.stderr))\n"
                  "print('buffered', end='')\n"
                  "exit_now(3)")
    assert (out.returncode, out.stdout, out.stderr) == (3, "buffered", "handler ran\n")


def test_exit_now_waits_for_a_running_thread():
    out = _python("import threading, time\n"
                  "from tiltrotor_drake.cli import exit_now\n"
                  "threading.Thread(target=lambda: (time.sleep(0.3), print('thread done'))).start()\n"
                  "exit_now(0)")
    assert (out.returncode, out.stdout) == (0, "thread done\n")


def test_the_console_script_is_entry():
    import tomllib

    from tiltrotor_drake import cli

    scripts = tomllib.loads((pathlib.Path(cli.__file__).parents[1] / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts["tiltrotor"] == "tiltrotor_drake.cli:entry"
    out = subprocess.run([sys.executable, "-m", "tiltrotor_drake.cli", "no-such-command"], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 2 and "no-such-command" in out.stderr


def test_bench_plant_quick(capsys):
    assert main(["bench", "--quick", "--json", "--section", "plant"]) == 0
    values = json.loads(capsys.readouterr().out)["plant"]
    assert values["plant_derivative_us"] > 0 and values["plant_open_loop_rtf"] > 0


def test_bad_command_is_one_line_with_status_2(capsys):
    assert main(["no-such-command"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "invalid choice: 'no-such-command'" in err
