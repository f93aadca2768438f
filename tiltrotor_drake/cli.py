"""The tiltrotor command line: equilibrium, vehicle, bench, list, terminal-cost, run, reproduce, sweep, tune,
envelope.

One error path (:func:`main`): a user error anywhere — a bad scenario or sweep file, a
``--set``, a path, ``--out``, a worker count, an impossible design — is a
:class:`~tiltrotor_drake.errors.ConfigError`, printed as one line on stderr with exit
status 2, and every command checks its inputs before any simulation starts. Any other
exception is a bug: its traceback is printed, then a line asking to report it (status
70). A standard output closed by its reader (``tiltrotor list | head -1``) ends the command
quietly with status 141. Warnings are printed as one line each. Exit status 1 means the command ran but a
run failed or diverged. The console script (:func:`entry`) ends the process without the
interpreter's teardown (:func:`exit_now`).
"""

from __future__ import annotations

import argparse
import atexit
import importlib
import json
import os
import sys
import threading
import traceback
import warnings
from collections.abc import Callable
from typing import NoReturn

from tiltrotor_drake.errors import ArgumentParser, ConfigError, UsageError, finite_float, positive_float

#: Exit status of a user error and of an internal error (a bug).
EXIT_USAGE, EXIT_INTERNAL = 2, 70
#: Exit status when the reader of the standard output closed it early (``tiltrotor list | head -1``):
#: 128 + SIGPIPE, as the shell reports for a program ended by the closed pipe.
EXIT_BROKEN_PIPE = 141

DESCRIPTION = (
    "Tilt-rotor UAV with a cable-suspended load, on Drake: the hover equilibrium, closed-loop runs "
    "of the scenarios (LQR, I-SSMPC, NI-SSMPC), the Chapter 5 protocol, Monte-Carlo sweeps and benchmarks. "
    "Run 'tiltrotor COMMAND --help' for the options of a command."
)

#: The sections of tiltrotor bench (the names of bench.SECTIONS, repeated here so that
#: tiltrotor --help does not import pydrake; a test keeps the two lists equal).
BENCH_SECTIONS = ("plant", "multibody", "terminal_cost", "lqr", "mpc", "sweep", "reproduce", "yaml")


# Subcommands import their modules when they run: `tiltrotor --help` stays fast (no pydrake import).
def _cmd_equilibrium(args: argparse.Namespace) -> int:
    from tiltrotor_drake.model.equilibrium import TABLE_2, hover_equilibrium  # on use (see above)
    from tiltrotor_drake.model.params import TiltrotorParams

    params = TiltrotorParams()
    if args.scale != 1.0:
        params = params.scaled(args.scale)
    eq = hover_equilibrium(params, yaw=args.yaw)
    values = eq.as_dict()
    if args.json:
        print(json.dumps(values, indent=2))
        return 0
    units = {"f_r": "N", "f_l": "N", "tau_r": "N·m", "tau_l": "N·m"}
    print(f"Hover equilibrium (2.56) at yaw {args.yaw:g} rad, mass scale {args.scale:g}; residual {eq.residual:.1e}")
    print(f"{'':10s} {'this model':>14s} {'Table 2':>14s} {'ratio':>9s}")
    for key, value in values.items():
        ref = TABLE_2[key]
        ratio = f"{value / ref:9.5f}" if ref else f"{'-':>9s}"
        print(f"{key:10s} {value:14.7g} {ref:14.7g} {ratio} {units.get(key, 'rad')}")
    return 0


def _cmd_vehicle(args: argparse.Namespace) -> int:
    from tiltrotor_drake.experiments.vehicle_report import load_vehicle, vehicle_report  # on use (see above)
    from tiltrotor_drake.model.vehicle import WriteTiltrotorSdf

    params = load_vehicle(args.file)
    print(vehicle_report(params))
    if args.sdf:
        print(f"wrote {WriteTiltrotorSdf(args.sdf, params)}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from tiltrotor_drake.bench import format_results, run_benchmarks  # on use: imports every layer

    unknown = [s for s in args.section or [] if s not in BENCH_SECTIONS]
    if unknown:
        raise UsageError(f"--section {', '.join(unknown)}: unknown (choose from: {', '.join(BENCH_SECTIONS)})")
    results = run_benchmarks(args.section or None, quick=args.quick, progress=not args.json)
    if args.json:
        print(json.dumps(results, indent=2, default=float))
        return 0
    print(format_results(results))
    return 0


def _cmd_list(args: argparse.Namespace) -> int:
    from tiltrotor_drake.experiments.scenarios import list_scenarios  # on use (see above)

    scenarios = list_scenarios()
    if args.json:
        print(json.dumps([{"name": n, "description": d, "path": str(p)} for n, d, p in scenarios], indent=2))
        return 0
    width = max((len(n) for n, _, _ in scenarios), default=0)
    for name, description, _ in scenarios:
        print(f"{name:{width}s}  {description}")
    print(f"\n{len(scenarios)} scenarios; run one with: tiltrotor run NAME (or give the path of a YAML file)")
    return 0


#: Subcommands whose own module parses the rest of the command line.
DELEGATED: dict[str, tuple[str, str]] = {
    "terminal-cost": ("tiltrotor_drake.control.terminal_cost", "solve / show the terminal-cost LMI (3.47)"),
    "run": ("tiltrotor_drake.experiments.simulate", "run one scenario, by name or YAML path, optionally live in Meshcat"),
    "reproduce": ("tiltrotor_drake.experiments.reproduce",
                  "run the Chapter 5 protocol (12 runs and 4 diagnostic runs) and compare with Tables 5 and 6"),
    "sweep": ("tiltrotor_drake.experiments.sweep", "run a Monte-Carlo sweep on Dask"),
    "tune": ("tiltrotor_drake.experiments.tuning.cli",
             "tune the MPC's weights, horizons and governor bounds: a multi-objective Optuna study on Dask"),
    "envelope": ("tiltrotor_drake.experiments.envelope",
                 "fly the flight-envelope grid (headings, initial errors, plants) for the three controllers on Dask"),
}


def _early_workers(command: str, argv: list[str]) -> None:
    """``reproduce`` with more than one job: start its workers' fork server before the protocol is imported
    here, so that the server's imports and this process's overlap (:mod:`tiltrotor_drake.experiments.workers`)."""
    if command != "reproduce" or {"-h", "--help"} & set(argv):
        return
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--jobs", default="2")
    try:
        jobs = int(pre.parse_known_args(argv)[0].jobs)
    except (ValueError, SystemExit):
        return  # the protocol's own parser reports it
    if jobs > 1:
        from tiltrotor_drake.experiments import workers  # light: multiprocessing only

        workers.start_fork_server()


#: The YAML files a command reads, by command: their bounded reading runs before the command imports Drake.
EARLY_YAML: dict[str, str] = {"run": "scenario", "sweep": "sweep specification", "tune": "tuning specification"}


def _early_yaml_check(command: str, argv: list[str]) -> None:
    """Read every existing ``.yaml`` / ``.yml`` file named on ``command``'s line through the bounded reader
    (:func:`~tiltrotor_drake.experiments.schema.load_yaml_file`) before the command's module (and Drake) is
    imported: a file past a limit, or not YAML, is refused in one line at once."""
    what = EARLY_YAML.get(command)
    if what is None or {"-h", "--help"} & set(argv):
        return
    paths = [a for a in argv if a.lower().endswith((".yaml", ".yml")) and os.path.isfile(a)]
    if not paths:
        return
    from tiltrotor_drake.experiments.schema import load_yaml_file  # no Drake import

    for path in paths:
        load_yaml_file(path, what)


def _delegate(command: str, argv: list[str]) -> int:
    module = DELEGATED[command][0]
    _early_yaml_check(command, argv)
    _early_workers(command, argv)
    try:
        target = importlib.import_module(module).cli_main
    except (ImportError, AttributeError) as err:
        raise UsageError(f"{command}: this command is not available in this installation ({err})") from None
    return int(target(argv) or 0)


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(prog="tiltrotor", description=DESCRIPTION)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("equilibrium", help="print the hover equilibrium next to the dissertation's Table 2",
                       description="Print the hover equilibrium (2.56) next to the dissertation's Table 2.")
    p.add_argument("--json", action="store_true", help="print the values as JSON (keys phi, theta, ..., tau_l)")
    p.add_argument("--yaw", type=finite_float, default=0.0, help="yaw angle psi in rad (default 0)")
    p.add_argument("--scale", type=positive_float, default=1.0,
                   help="multiply masses and inertias by this factor, e.g. 1.3 for the +30%% plant (default 1)")
    p.set_defaults(func=_cmd_equilibrium)

    p = sub.add_parser("vehicle", help="print a vehicle's parameters and hover equilibrium; write its SDF",
                       description="Print the parameters and the hover equilibrium (Table 2's quantities) of the "
                       "vehicle of a scenario or of a vehicle file (default: Table 1's), and write its SDF.")
    p.add_argument("file", nargs="?", metavar="SCENARIO_OR_VEHICLE_YAML",
                   help="a scenario (path or name) or a YAML file of vehicle fields (default: Table 1)")
    p.add_argument("--sdf", metavar="OUT", help="write the vehicle's SDF to OUT")
    p.set_defaults(func=_cmd_vehicle)

    names = ", ".join(BENCH_SECTIONS)
    p = sub.add_parser("bench", help="time the model, controllers and sweeps (medians)",
                       description=f"Benchmarks: medians over repeats, section by section. Sections: {names}.")
    p.add_argument("--json", action="store_true", help="print the results as JSON (and no progress lines)")
    p.add_argument("--quick", action="store_true", help="fewer repeats and shorter runs: rough numbers, sooner")
    p.add_argument("--section", action="append", metavar="NAME",
                   help=f"run only this section; repeat the option to run several. One of: {names}")
    p.set_defaults(func=_cmd_bench)

    p = sub.add_parser("list", help="list the embedded scenarios with their descriptions",
                       description="List the scenarios shipped with the package; tiltrotor run NAME runs one.")
    p.add_argument("--json", action="store_true", help="print name, description and file path as JSON")
    p.set_defaults(func=_cmd_list)

    for name, (_, helptext) in DELEGATED.items():
        sub.add_parser(name, help=f"{helptext} (see tiltrotor {name} --help)", add_help=False)
    return parser


def main(argv: list[str] | None = None) -> int:
    """``tiltrotor COMMAND ...``: run one subcommand through the one error path (see the module docstring)."""
    # A command line writes figures to files: a non-interactive matplotlib backend unless the
    # user chose one. (Library modules never choose a backend.)
    os.environ.setdefault("MPLBACKEND", "Agg")
    argv = list(sys.argv[1:] if argv is None else argv)
    prog = f"tiltrotor {argv[0]}" if argv and not argv[0].startswith("-") else "tiltrotor"

    def dispatch() -> int:
        if argv and argv[0] in DELEGATED:
            return _delegate(argv[0], argv[1:])
        args = build_parser().parse_args(argv)
        return int(args.func(args) or 0)

    return run_command(prog, dispatch)


def _silence_stdout() -> None:
    """Point the standard output's file descriptor at the null device, so that the output still buffered and
    the interpreter's last flush go nowhere instead of raising ``BrokenPipeError`` again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # stdout without a descriptor (a test's StringIO)
        pass


def run_command(prog: str, body: Callable[[], int | None]) -> int:
    """Run ``body``: a ConfigError → one line and status 2; a bug → traceback, a report line, status 70; a
    standard output closed by its reader (``| head -1``) → no message, status 141 (128 + SIGPIPE, what the
    shell reports for a program the closed pipe ended)."""

    def one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
        print(f"{prog}: warning: {' '.join(str(message).split())}", file=sys.stderr)

    with warnings.catch_warnings():
        warnings.showwarning = one_line_warning
        try:
            return int(body() or 0)
        except ConfigError as err:
            print(f"{prog}: {' '.join(str(err).split())}", file=sys.stderr)
            return EXIT_USAGE
        except KeyboardInterrupt:
            print(f"{prog}: interrupted", file=sys.stderr)
            return 130
        except SystemExit:  # --help, --version
            raise
        except BrokenPipeError:  # stdout closed by its reader (`tiltrotor list | head -1`): not a bug
            _silence_stdout()
            return EXIT_BROKEN_PIPE
        except Exception:  # a bug: show everything and ask for a report
            traceback.print_exc()
            print(f"{prog}: internal error (a bug in tiltrotor_drake): please report it with the command line "
                  "and the traceback above", file=sys.stderr)
            return EXIT_INTERNAL


#: The status :func:`_end_without_teardown` ends the process with, once :func:`exit_now` has set it.
_exit_status: list[int] = []


def _end_without_teardown() -> None:
    """The last exit handler (atexit calls the handlers in the reverse order of their registration, and this one
    is registered when this module is imported): after :func:`exit_now`, flush the standard streams and end
    the process (``os._exit``) before the interpreter's teardown."""
    if not _exit_status:
        return
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream: what a normal exit would also lose
            pass
    os._exit(_exit_status[0])


atexit.register(_end_without_teardown)


def exit_now(code: int) -> NoReturn:
    """End the process with status ``code`` as a normal exit would, less the interpreter's teardown.

    After a command has done its work, Python frees every module before the process ends: after a
    ``reproduce`` that is about a second (numba's LLVM, pydrake, pandas; 1.0 s of a 12 s run, measured), and
    its only result is an address space the system frees anyway. Here the exit is the normal one
    (``sys.exit``): the exit handlers registered since this module was imported run (multiprocessing's,
    logging's, temporary files…), then :func:`_end_without_teardown` flushes the standard streams and ends the
    process. While a thread that is not a daemon still runs, the whole normal exit, which waits for it. Call it
    only to end the process: the status is kept even if the ``SystemExit`` is caught.
    """
    if not [t for t in threading.enumerate() if t is not threading.main_thread() and not t.daemon]:
        _exit_status[:] = [code]
    sys.exit(code)


def entry() -> NoReturn:
    """The ``tiltrotor`` console script: :func:`main`, then :func:`exit_now`."""
    exit_now(main())


if __name__ == "__main__":
    entry()
