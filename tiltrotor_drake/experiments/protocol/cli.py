"""``tiltrotor reproduce``: the Chapter 5 protocol end to end, beside the dissertation's Tables 5 and 6.

The command line of :mod:`tiltrotor_drake.experiments.reproduce`: the runs on a worker pool that also draws
the figures, then mse.csv, tv.csv, the verdicts, report.md and runs.json, and the verdicts printed.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import tempfile
import time
from collections.abc import Mapping, Sequence
from typing import Any

from tiltrotor_drake.control.qp import QpBackend
from tiltrotor_drake.errors import ArgumentParser, positive_float, positive_int
from tiltrotor_drake.experiments.outputs import check_output_dir
from tiltrotor_drake.experiments.protocol.claims import VERDICTS, check_claims, summary_line
from tiltrotor_drake.experiments.protocol.figures import FigureQueue
from tiltrotor_drake.experiments.protocol.floor import protocol_floor
from tiltrotor_drake.experiments.protocol.report import protocol_context, write_report
from tiltrotor_drake.experiments.protocol.runs import run_protocol, tables, worker_pool
from tiltrotor_drake.experiments.scenarios import parse_enum
from tiltrotor_drake.model.kernel import float_kernel


def _parser() -> ArgumentParser:
    parser = ArgumentParser(
        prog="tiltrotor reproduce", description=__doc__.splitlines()[0].replace("``", ""),
        epilog="Exit status 0 means the protocol ran (every run completed and the report was written), not that "
               "every claim held: read the verdicts (the last line counts them). Exit status 1: a run failed; "
               "2: bad arguments.")
    parser.add_argument("--out", default=None,
                        help="output directory (default: a new temporary directory, named on stderr when the "
                             "command starts; it is kept after the run, about 46 MB with the figures: remove it "
                             "when done)")
    parser.add_argument("--jobs", type=positive_int, default=2, help="runs in parallel (default 2)")
    parser.add_argument("--qp-solver", default=None, help="MPC QP backend: clarabel (default), osqp, daqp")
    parser.add_argument("--duration", type=positive_float, default=100.0, help="simulated seconds per run (default 100)")
    parser.add_argument("--diagnostics", action=argparse.BooleanOptionalAction, default=True,
                        help="also run the nominal MPC variants that measure why a claim differs "
                             "(integral bound, terminal weight, move blocking; default on)")
    parser.add_argument("--no-figures", action="store_true", help="do not write the PNG figures")
    parser.add_argument("--no-progress", action="store_true", help="do not show the progress bar")
    return parser


def _overrides(args: argparse.Namespace) -> list[str]:
    """The scenario overrides the options ask for (the QP solver, checked)."""
    if not args.qp_solver:
        return []
    parse_enum(QpBackend, args.qp_solver, "--qp-solver")
    return [f"controller.qp_solver={args.qp_solver}"]


def _out_dir(args: argparse.Namespace) -> pathlib.Path:
    """The output directory, checked and made (a new temporary directory without ``--out``), named in one line
    on stderr before any run starts."""
    if args.out:
        check_output_dir(args.out)
    out_dir = pathlib.Path(args.out) if args.out else pathlib.Path(tempfile.mkdtemp(prefix="tiltrotor_reproduce_"))
    out_dir.mkdir(parents=True, exist_ok=True)
    kept = "" if args.out else " (a new temporary directory, kept after the run: remove it when done)"
    print(f"tiltrotor reproduce: writing to {out_dir}{kept}", file=sys.stderr, flush=True)
    return out_dir


def _protocol(args: argparse.Namespace, out_dir: pathlib.Path, overrides: list[str]):
    """Run the protocol and draw its figures on one worker pool; write mse.csv and tv.csv.

    Returns the results, the mse and tv tables, the claims and the static floor.
    """
    pool = worker_pool(args.jobs)  # the runs' workers also draw the figures
    try:
        figures = FigureQueue(out_dir, pool, enabled=not args.no_figures)
        float_kernel()  # compiled (or loaded) here first: the floor's worker then loads it, not compiles it too
        floor_task = pool.submit(protocol_floor, args.duration) if pool is not None else None
        results = run_protocol(out_dir, jobs=args.jobs, duration=args.duration, overrides=overrides,
                               progress=not args.no_progress, diagnostics=args.diagnostics, pool=pool,
                               on_result=figures.on_result)
        figures.finish(results)
        floor = floor_task.result() if floor_task is not None else protocol_floor(args.duration)
        mse, tv = tables(results)
        mse.to_csv(out_dir / "mse.csv")
        tv.to_csv(out_dir / "tv.csv")
        claims = check_claims(results, mse, tv, floor)
        figures.wait()
    finally:
        if pool is not None:
            pool.shutdown()
    return results, mse, tv, claims, floor


def _write_runs_json(out_dir: pathlib.Path, results: Sequence[Mapping[str, Any]]) -> None:
    (out_dir / "runs.json").write_text(json.dumps([{k: v for k, v in r.items() if k != "metrics"} | {"metrics": r["metrics"]}
                                                   for r in results], indent=2, default=float))


def _print_summary(results: Sequence[Mapping[str, Any]], failed: int, wall: float, report: pathlib.Path,
                   claims: Sequence[Mapping[str, Any]]) -> None:
    print(f"Chapter 5 protocol: {len(results)} runs in {wall:.1f} s ({failed} failed); report: {report}")
    width = max(len(v) for v in VERDICTS)
    for c in claims:
        print(f"  {c['verdict']:<{width}}  {c['claim']}: {c['numbers']}")
        if c["verdict"] in VERDICTS[2:] and c["reason"]:
            print(f"  {'':<{width}}    why: {c['reason'].split('. ')[0]}.")
    print(summary_line(claims))


def cli_main(argv: list[str] | None = None) -> int:
    """``tiltrotor reproduce [--out DIR] [--jobs N] [--qp-solver NAME] [--duration S] [--no-diagnostics]``."""
    args = _parser().parse_args(argv)
    overrides = _overrides(args)
    out_dir = _out_dir(args)
    t0 = time.perf_counter()
    results, mse, tv, claims, floor = _protocol(args, out_dir, overrides)
    wall = time.perf_counter() - t0
    report = write_report(out_dir, results, mse, tv, claims, wall, args.jobs,
                          protocol_context(overrides, args.duration), floor)
    _write_runs_json(out_dir, results)
    failed = [r for r in results if r["status"] == "failed"]
    _print_summary(results, len(failed), wall, report, claims)
    return 0 if not failed else 1
