"""``tiltrotor tune SPEC.yaml --trials N --out DIR [--workers N | --scheduler ADDRESS]``."""

from __future__ import annotations

import pathlib
import time

from tiltrotor_drake.errors import ArgumentParser, UsageError, positive_int


def _workers(text: str) -> int:
    """``--workers``: a whole number >= 0 (0: fly in this process, no Dask)."""
    if text.strip() == "0":
        return 0
    return positive_int(text)


def cli_main(argv: list[str] | None = None) -> int:
    """Load and check the specification, ``--trials``, ``--out`` and the workers before any trial; run the study.

    Every user error is a one-line :class:`~tiltrotor_drake.errors.ConfigError`.
    """
    parser = ArgumentParser(
        prog="tiltrotor tune",
        description="Tune the MPC's weights, horizons and governor bounds: a multi-objective Optuna study whose "
        "trials each design their controller and fly the specification's cases on Dask.",
        epilog="DIR holds study.db (Optuna's SQLite storage: a rerun continues the study), trials.parquet, "
        "pareto.png and best.yaml (tiltrotor run DIR/best.yaml).")
    parser.add_argument("spec", metavar="SPEC.yaml", help="tuning specification YAML (docs/tuning.md; an example in diagrams/tuning/)")
    parser.add_argument("--trials", type=positive_int, required=True, metavar="N",
                        help="finished trials the study should hold (a rerun continues up to this many)")
    parser.add_argument("--out", required=True, metavar="DIR", help="the study's folder (resumed if it holds this specification's study)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_workers, default=None, metavar="N",
                       help="LocalCluster worker processes (default 2; 0: fly in this process)")
    where.add_argument("--scheduler", default=None, metavar="ADDRESS", help="address of an existing Dask scheduler (tcp://host:8786)")
    parser.add_argument("--overwrite", action="store_true",
                        help="delete --out first if it holds another specification's study (start clean)")
    parser.add_argument("--no-progress", action="store_true", help="do not print a line per trial on stderr")
    args = parser.parse_args(argv)
    from tiltrotor_drake.experiments.tuning.spec import load_tuning_spec  # on use: imports the scenarios
    from tiltrotor_drake.experiments.tuning.study import run_study

    spec, cases = load_tuning_spec(args.spec)
    if args.scheduler is not None and not args.scheduler.strip():
        raise UsageError("--scheduler: empty address")
    t0 = time.perf_counter()
    workers = 2 if args.workers is None else args.workers
    frame = run_study(spec, cases, args.out, args.trials, workers=workers, scheduler=args.scheduler,
                      overwrite=args.overwrite, progress=not args.no_progress)
    feasible = int(frame["feasible"].sum()) if len(frame) else 0
    print(f"{len(frame)} trials ({feasible} feasible) in {time.perf_counter() - t0:.1f} s; "
          f"results in {pathlib.Path(args.out)}")
    return 0
