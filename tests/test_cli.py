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


def test_exit_now_skips_the_interpreter_teardown():
    """A module-level object's finalizer runs in the teardown of a normal exit, not after exit_now."""
    code = ("import sys\n"
            "from tiltrotor_drake.cli import exit_now\n"
            "class Finalized:\n"
            "    def __del__(self): print('teardown', file=sys.stderr)\n"
            "kept = Finalized()\n")
    normal, fast = _python(code + "sys.exit(4)"), _python(code + "exit_now(4)")
    assert (normal.returncode, normal.stderr) == (4, "teardown\n")
    assert (fast.returncode, fast.stderr) == (4, "")


def test_exit_now_into_a_closed_pipe_is_a_quiet_exit():
    """Output still buffered for a reader that has gone (``tiltrotor list | head -1``): no traceback, the status
    is the command's."""
    import os

    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    code = ("import sys, time\n"
            "from tiltrotor_drake.cli import exit_now\n"
            "print('line\\n' * 100, end='')\n"
            "sys.stdin.read()\n"  # until the parent has closed its end of the output pipe
            "exit_now(0)")
    child = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, env=env)
    child.stdout.close()
    child.stdin.close()
    assert child.wait(timeout=120) == 0
    assert child.stderr.read() == b""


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


@pytest.mark.parametrize("attempt", range(3))
def test_a_closed_pipe_with_unbuffered_output_is_a_quiet_exit(attempt):
    """``PYTHONUNBUFFERED=1 tiltrotor list | head -1``: each ``print`` writes at once, so the command itself
    meets the closed pipe (``BrokenPipeError``); that is the reader's choice, not a bug: no traceback, no
    "internal error", status 141, and the interpreter's last flush does not raise again."""
    import os

    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    code = ("import sys\n"
            "sys.stdin.read()\n"  # until the parent has closed its end of the output pipe
            "sys.argv = ['tiltrotor', 'list']\n"
            "from tiltrotor_drake.cli import entry\n"
            "entry()")
    child = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, env=env)
    child.stdout.close()
    child.stdin.close()
    assert child.wait(timeout=120) == 141
    assert child.stderr.read() == b""
