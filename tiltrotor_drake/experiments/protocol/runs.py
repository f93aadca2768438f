"""The runs of the Chapter 5 protocol: which scenarios, the diagnostic variants, running them on workers,
and the MSE and TV tables of their results."""

from __future__ import annotations

import concurrent.futures
import pathlib
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pandas as pd

from tiltrotor_drake.experiments import workers
from tiltrotor_drake.experiments.outputs import TIME_SERIES_PARQUET
from tiltrotor_drake.experiments.scenarios import chapter5_scenario, scenario_from_dict
from tiltrotor_drake.experiments.simulate import run_scenario
from tiltrotor_drake.model.kernel import float_kernel
from tiltrotor_drake.model.params import COORDINATE_NAMES, INPUT_NAMES

#: Every controller run by the protocol: the three, plus the dissertation's own LQR gain (Appendix A.2).
RUNS: tuple[str, ...] = ("lqr_a2", "lqr", "i_ssmpc", "ni_ssmpc")
#: The LQR baselines, the dissertation's first: claims are decided against it.
BASELINES: tuple[str, ...] = ("lqr_a2", "lqr")
CASES: dict[str, float] = {"nominal": 0.0, "plus30": 0.3, "minus30": -0.3}
#: Readable names of the protocol's runs: two LQRs, told apart.
RUN_LABELS = {"lqr_a2": "LQR (Appendix A.2)", "lqr": "LQR (Riccati)", "i_ssmpc": "I-SSMPC", "ni_ssmpc": "NI-SSMPC"}
CASE_LABELS = {"nominal": "nominal", "plus30": "+30 %", "minus30": "−30 %"}
#: run name → (controller kind, LQR gain) of :func:`~tiltrotor_drake.experiments.scenarios.chapter5_scenario`.
RUN_SETUP: dict[str, tuple[str, str]] = {"lqr_a2": ("lqr", "appendix_a2"), "lqr": ("lqr", "riccati"),
                                         "i_ssmpc": ("i_ssmpc", "riccati"), "ni_ssmpc": ("ni_ssmpc", "riccati")}


def diagnostic_runs() -> dict[str, tuple[str, list[str], str]]:
    """The nominal MPC variants that measure why a claim differs: label → (controller, overrides, what changes).

    The integral-bound variant is the *other* reading of the ±bound on the integral states
    (4.20–4.21) than the scenarios' default: no bound if the default has one, the
    anti-windup clamp if the default has none.
    """
    default = chapter5_scenario("i_ssmpc").controller.integral_limit
    if default == "none":
        other, name, words = "anti_windup", "integral_clamp", "the ±0.5 integral bound as an anti-windup clamp"
    else:
        other, name, words = "none", "no_integral_bound", "without the bound on the integral states"
    return {
        f"i_ssmpc_{name}": ("i_ssmpc", [f"controller.integral_limit={other}"], words),
        f"ni_ssmpc_{name}": ("ni_ssmpc", [f"controller.integral_limit={other}"], words),
        "ni_ssmpc_riccati_M5": ("ni_ssmpc", ["controller.terminal_cost=riccati", "controller.control_horizon=5"],
                                "terminal weight = the LQR cost-to-go and M = N = 5 (no move blocking)"),
        "ni_ssmpc_riccati_M5_unconstrained": ("ni_ssmpc", ["controller.terminal_cost=riccati", "controller.control_horizon=5",
                                                           "controller.state_constraints=false",
                                                           "controller.integral_limit=none"],
                                              "as above, without state constraints and integral bound "
                                              "(must equal the Riccati LQR, Section 5.5)"),
    }


# ----------------------------------------------------------------------------- one run
def _run_one(job: dict[str, Any]) -> dict[str, Any]:
    """Worker: run one scenario from plain values, save its time series, return metrics (never raises)."""
    t0 = time.perf_counter()
    try:
        results = run_scenario(_job_scenario(job))
        path = pathlib.Path(job["out"]) / "runs" / f"{job['controller']}_{job['case']}.parquet"
        path.parent.mkdir(parents=True, exist_ok=True)
        results.frame.to_parquet(path, **TIME_SERIES_PARQUET)
        return {**job, "status": results.status, "reason": results.reason, "metrics": results.metrics,
                "wall_time_s": results.wall_time, "simulated_s": results.simulated_time, "frame": str(path)}
    except Exception as err:
        return {**job, "status": "failed", "reason": f"{type(err).__name__}: {err}", "metrics": {},
                "wall_time_s": time.perf_counter() - t0}


def with_overrides(scenario, overrides: list[str]):
    """``scenario`` with the command-line style ``overrides`` (``key.path=value``) applied."""
    if not overrides:
        return scenario
    return scenario_from_dict(scenario.to_dict(), overrides)


def _lqr_overrides(overrides: list[str]) -> list[str]:
    """The MPC-only overrides (the QP solver) do not apply to an LQR run."""
    return [o for o in overrides if not o.startswith("controller.qp_solver=")]


# ----------------------------------------------------------------------------- the protocol
def worker_pool(jobs: int) -> concurrent.futures.ProcessPoolExecutor | None:
    """``jobs`` worker processes forked from a server that has imported the toolkit (spawned where there is
    none; :mod:`tiltrotor_drake.experiments.workers`), or None for ``jobs`` ≤ 1. They get plain configs."""
    return workers.pool(jobs)


def protocol_jobs(out_dir: pathlib.Path, duration: float = 100.0, overrides: Sequence[str] | None = None,
                  controllers: Sequence[str] = RUNS, cases: Sequence[str] = tuple(CASES),
                  diagnostics: bool = False) -> list[dict[str, Any]]:
    """The plain job of each run of :func:`run_protocol`, in the order they are submitted."""
    unknown = [c for c in controllers if c not in RUN_SETUP]
    if unknown:
        raise ValueError(f"controllers: unknown {unknown} (choose from {', '.join(RUNS)})")
    overrides = list(overrides or [])
    todo = [{"controller": c, "case": k, "uncertainty": CASES[k], "duration": duration, "out": str(out_dir),
             "overrides": _lqr_overrides(overrides) if c.startswith("lqr") else overrides}
            for k in cases for c in controllers]
    if diagnostics:
        todo += [{"controller": c, "case": label, "uncertainty": 0.0, "duration": duration, "out": str(out_dir),
                  "overrides": overrides + extra} for label, (c, extra, _) in diagnostic_runs().items()]
    return todo


class _Progress:
    """The protocol's progress bar on stderr, or nothing."""

    def __init__(self, total: int, show: bool):
        self.bar = None
        if show:
            from tqdm import tqdm  # progress bar only

            self.bar = tqdm(total=total, desc="Chapter 5", unit="run", file=sys.stderr)

    def running(self, jobs: Sequence[dict[str, Any]]) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str("running " + ", ".join(f"{j['controller']} {j['case']}" for j in jobs))

    def finished(self, r: dict[str, Any]) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str(f"{r['controller']} {r['case']}: {r['status']}", refresh=False)
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _run_on_pool(pool: concurrent.futures.Executor, todo: list[dict[str, Any]], jobs: int, progress: _Progress,
                 finished: Callable[[dict[str, Any]], None]) -> None:
    """Submit every job to ``pool``; hand each result to ``finished`` as it arrives."""
    futures = [pool.submit(_run_one, job) for job in todo]
    progress.running(todo[:jobs])
    for future in concurrent.futures.as_completed(futures):
        finished(future.result())


#: Simulated seconds of the run that compiles the MPC kernels in the main process (a few samples).
WARM_UP_DURATION = 0.05
#: What :func:`compile_mpc_kernels_once` says before it compiles (measured: 100 s for the first NI-SSMPC run
#: with DAQP on a busy 2-core machine, the I-SSMPC's then 0.2 s; both share the sample kernels).
COMPILE_LINE = ("tiltrotor reproduce: compiling the DAQP MPC kernels once, before the runs start (1 to 2 minutes; "
                "the workers then load them from numba's cache)")


def _mpc_kernels_cached() -> bool:
    """Whether numba has cached the MPC's one-call sample kernels (what every DAQP MPC run compiles first)."""
    from tiltrotor_drake.control import fast_mpc  # numba: only when the protocol runs
    from tiltrotor_drake.model.kernel import has_cache_index

    return has_cache_index(fast_mpc.sample) and has_cache_index(fast_mpc.sample_on_grid)


def _job_scenario(job: dict[str, Any]):
    kind, gain = RUN_SETUP[job["controller"]]
    return with_overrides(chapter5_scenario(kind, job["uncertainty"], job["duration"], gain=gain),
                          job.get("overrides", []))


def compile_mpc_kernels_once(todo: Sequence[dict[str, Any]]) -> bool:
    """Compile the MPC kernels in this process, before any worker needs them, when a job runs a DAQP MPC and
    numba has not cached them: one line on stderr, a run of :data:`WARM_UP_DURATION` s of that job, the time it
    took. Without it every worker compiles them at the same time on its first MPC sample (the message printed
    once per worker, the progress bar still for minutes). Returns whether it compiled."""
    job = next((j for j in todo if not j["controller"].startswith("lqr")
                and _job_scenario(j).controller.qp_solver == "daqp"), None)
    if job is None or _mpc_kernels_cached():
        return False
    print(COMPILE_LINE, file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    run_scenario(_job_scenario({**job, "duration": WARM_UP_DURATION}))
    print(f"tiltrotor reproduce: MPC kernels compiled in {time.perf_counter() - t0:.0f} s", file=sys.stderr,
          flush=True)
    return True


def run_protocol(out_dir: pathlib.Path, jobs: int = 1, duration: float = 100.0, overrides: list[str] | None = None,
                 progress: bool = True, controllers: Sequence[str] = RUNS, cases: Sequence[str] = tuple(CASES),
                 diagnostics: bool = False, pool: concurrent.futures.Executor | None = None,
                 on_result: Callable[[dict[str, Any]], None] | None = None) -> list[dict[str, Any]]:
    """Run the twelve (or the selected) Chapter 5 runs, ``jobs`` at a time, in separate processes.

    ``controllers``: names of :data:`RUNS`. With ``diagnostics`` the nominal runs of
    :func:`diagnostic_runs` are added (``case`` = their label). ``pool``: the worker pool to
    run them on (:func:`worker_pool`; kept open for the figures), else one made for ``jobs``.
    ``on_result``: called with each result as it arrives (e.g. to start the figures whose runs are done).
    Results come back in the order of :func:`protocol_jobs`.
    """
    todo = protocol_jobs(out_dir, duration, overrides, controllers, cases, diagnostics)
    float_kernel()  # compile (or load) the model kernel once here, not in every worker at the same time
    compile_mpc_kernels_once(todo)  # likewise the MPC's, before the progress bar
    results = []
    bar = _Progress(len(todo), progress)

    def finished(r: dict[str, Any]) -> None:
        results.append(r)
        if on_result is not None:
            on_result(r)
        bar.finished(r)

    own = pool is None and jobs > 1
    if own:
        pool = worker_pool(jobs)
    if pool is None:
        for job in todo:
            bar.running([job])
            finished(_run_one(job))
    else:
        try:
            _run_on_pool(pool, todo, jobs, bar, finished)
        finally:
            if own:
                pool.shutdown()
        order = {(j["controller"], j["case"]): i for i, j in enumerate(todo)}
        results.sort(key=lambda r: order[(r["controller"], r["case"])])
    bar.close()
    return results


def tables(results: list[dict[str, Any]]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """mse (rows: the 10 coordinates) [m², rad²] and tv (rows: the 4 inputs) [N, N·m]; columns ``<run>_<case>``."""
    mse, tv = {}, {}
    for r in sorted((r for r in results if r["case"] in CASES),
                    key=lambda r: (list(CASES).index(r["case"]), RUNS.index(r["controller"]) if r["controller"] in RUNS else 9)):
        col = f"{r['controller']}_{r['case']}"
        m = r["metrics"]
        mse[col] = [m.get(f"mse_{c}", np.nan) for c in COORDINATE_NAMES]
        tv[col] = [m.get(f"tv_{u}", np.nan) for u in INPUT_NAMES]
    return (pd.DataFrame(mse, index=list(COORDINATE_NAMES)), pd.DataFrame(tv, index=list(INPUT_NAMES)))
