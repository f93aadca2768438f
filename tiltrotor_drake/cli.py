"""The ``tiltrotor`` command line: equilibrium, bench, terminal-cost, run, reproduce, sweep."""

from __future__ import annotations

import argparse
import importlib
import json
import sys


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


def _cmd_bench(args: argparse.Namespace) -> int:
    from tiltrotor_drake.bench import format_results, run_benchmarks  # on use: imports every layer

    results = run_benchmarks(args.section or None, quick=args.quick)
    if args.json:
        print(json.dumps(results, indent=2, default=float))
        return 0
    print(format_results(results))
    return 0


#: Subcommands whose own module parses the rest of the command line.
DELEGATED: dict[str, tuple[str, str]] = {
    "terminal-cost": ("tiltrotor_drake.control.terminal_cost", "solve / show the terminal-cost LMI (3.47)"),
    "run": ("tiltrotor_drake.experiments.simulate", "run one scenario YAML"),
    "reproduce": ("tiltrotor_drake.experiments.reproduce", "the Chapter 5 protocol on the embedded scenarios"),
    "sweep": ("tiltrotor_drake.experiments.sweep", "Monte-Carlo sweep on Dask"),
}


def _delegate(command: str, argv: list[str]) -> int:
    module = DELEGATED[command][0]
    try:
        target = importlib.import_module(module).cli_main
    except (ImportError, AttributeError) as err:
        print(f"tiltrotor: this command is not available in this installation ({err})", file=sys.stderr)
        return 2
    return int(target(argv) or 0)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tiltrotor", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("equilibrium", help="print the hover equilibrium (Table 2 analogue)")
    p.add_argument("--json", action="store_true", help="print JSON with keys phi, theta, …, tau_l")
    p.add_argument("--yaw", type=float, default=0.0, help="yaw angle ψ [rad] (default 0)")
    p.add_argument("--scale", type=float, default=1.0, help="scale masses and inertias (e.g. 1.3)")
    p.set_defaults(func=_cmd_equilibrium)

    p = sub.add_parser("bench", help="benchmarks (medians); see README")
    p.add_argument("--json", action="store_true")
    p.add_argument("--quick", action="store_true", help="fewer repeats")
    p.add_argument("--section", action="append", help="run only this section (repeatable)")
    p.set_defaults(func=_cmd_bench)

    for name, (_, helptext) in DELEGATED.items():
        sub.add_parser(name, help=f"{helptext} (tiltrotor {name} --help)", add_help=False)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in DELEGATED:
        return _delegate(argv[0], argv[1:])
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
