"""Property-based test of resuming a sweep: interrupted after any number of cases and resumed, a sweep
gives the rows of an uninterrupted one, rewrites none of the finished ones, and resuming a finished
sweep runs nothing.

Each case flies a simulation, so the cases are the cheapest the sweep allows (a 0.1 s hover) and the
examples few. The cases run through :func:`run_cases`, the execution half of :func:`run_sweep` that
holds the resume logic (without the summary's figure), on one in-process Dask worker (``scheduler``),
which avoids starting a worker process per call."""

from __future__ import annotations

import hashlib

import pandas as pd
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from tiltrotor_drake.experiments.sweep import finished_case_ids, make_cases, run_cases, spec_from_dict

SPEC = {
    "name": "resume",
    "seed": 3,
    "duration": 0.1,
    "base_scenario": {"trajectory": {"hover": {"position": [0, 0, 1.5]}},
                      "initial": {"position": [0, 0, 1.5], "at_equilibrium": True}},
    "distributions": [{"path": "uncertainty.mass_scale", "low": 0.8, "high": 1.2},
                      {"path": "initial.load_offset", "kind": "normal", "mean": 0.0, "std": 0.05, "size": 2}],
}


@pytest.fixture(scope="module")
def scheduler():
    from dask.distributed import LocalCluster
    from threadpoolctl import threadpool_limits

    from tiltrotor_drake.experiments.scenarios import scenario_from_dict
    from tiltrotor_drake.experiments.simulate import run_scenario

    # The controllers' numba kernels are compiled or loaded here, in the main thread, not first inside the
    # in-process worker's thread.
    for kind in ("lqr", "ni_ssmpc"):
        run_scenario(scenario_from_dict({**SPEC["base_scenario"], "duration": 0.05, "controller": {"kind": kind}}))
    # The worker's warm-up pins BLAS to one thread in the process it runs in (here: this one); the context
    # restores the test process's limits afterwards.
    with threadpool_limits(limits=None):
        cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0",
                               worker_dashboard_address=None)
        yield cluster.scheduler_address
        cluster.close()


def _rows(frame: pd.DataFrame) -> pd.DataFrame:
    """The rows without what depends on the machine's speed (wall and solve times)."""
    timed = [c for c in frame.columns if c == "wall_time_s" or "solve_time" in c]
    return frame.drop(columns=timed).reset_index(drop=True)


def _digests(folder) -> dict[str, tuple[str, int]]:
    return {p.name: (hashlib.sha256(p.read_bytes()).hexdigest(), p.stat().st_mtime_ns)
            for p in (folder / "cases").glob("*.parquet")}


@pytest.mark.slow
@settings(max_examples=1, deadline=None, derandomize=True, database=None)
@given(st.integers(1, 3), st.sampled_from([["lqr"], ["lqr", "ni_ssmpc"]]), st.integers(0, 5))
@example(samples=2, controllers=["lqr", "ni_ssmpc"], interrupt=1)  # both controllers, stopped mid-sample
def test_resuming_a_sweep_gives_the_uninterrupted_rows_and_recomputes_nothing(
        scheduler, tmp_path_factory, samples, controllers, interrupt):
    """Stopped after ``interrupt`` (modulo the number of cases) cases, then resumed, then resumed again."""
    spec, base = spec_from_dict(dict(SPEC, samples=samples, controllers=controllers))
    total = samples * len(controllers)
    stop_after = interrupt % total
    cases = make_cases(spec, base)
    run = lambda out, **kw: run_cases(cases, out, scheduler=scheduler, progress=False, **kw)  # noqa: E731

    whole = run(tmp_path_factory.mktemp("whole"))
    out = tmp_path_factory.mktemp("resumed")
    first = run(out, max_cases=stop_after) if stop_after else None
    assert len(finished_case_ids(out)) == stop_after and (first is None or len(first) == stop_after)
    before = _digests(out)

    resumed = run(out)
    after = _digests(out)
    assert len(after) == total
    assert all(after[name] == before[name] for name in before)  # the finished rows were not rewritten
    pd.testing.assert_frame_equal(_rows(resumed), _rows(whole))
    pd.testing.assert_frame_equal(pd.read_parquet(out / "results.parquet"), resumed)

    again = run(out)  # a finished sweep: nothing to run
    assert again.attrs["timing"] == {}
    assert _digests(out) == after
    pd.testing.assert_frame_equal(again, resumed)
