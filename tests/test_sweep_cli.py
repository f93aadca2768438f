"""The sweep end to end: a failing case among good ones, the ``tiltrotor sweep`` command and
its summary.md, per-case seeds and inputs, and the distributed path on a real Dask
scheduler with two worker processes."""

from __future__ import annotations

import contextlib
import json
import os
import pathlib
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest
import yaml

from tiltrotor_drake.experiments.scenarios import load_scenario
from tiltrotor_drake.experiments.sweep import (
    CASE_ID_DIGITS,
    load_sweep_spec,
    make_cases,
    run_case,
    sample_values,
    spec_fingerprint,
    spec_from_dict,
)

HOVER = {"trajectory": {"hover": {"position": [0, 0, 1.5]}}, "initial": {"position": [0, 0, 1.5], "at_equilibrium": True}}
#: Columns that measure the machine, not the run.
TIMING = ("wall_time_s", "m:solve_time_median_s", "m:solve_time_p95_s")


def _comparable(frame: pd.DataFrame) -> pd.DataFrame:
    return frame.drop(columns=[c for c in TIMING if c in frame]).sort_values("case_id", ignore_index=True)


def test_cases_get_their_own_seed_and_values():
    spec, base = spec_from_dict({"name": "s", "controllers": ["lqr", "ni_ssmpc"], "samples": 3, "seed": 4,
                                 "duration": 1.0, "base_scenario": HOVER,
                                 "distributions": [{"path": "initial.load_offset", "kind": "normal", "std": 0.05, "size": 2},
                                                   {"path": "disturbances.steps[0].value", "low": 1.0, "high": 2.0}],
                                 "overrides": ["disturbances.steps=[{dof: x, value: 0.0, time: 0.5}]"]})
    cases = make_cases(spec, base)
    seeds = [c["scenario"]["seed"] for c in cases]
    assert seeds[0] == seeds[1] and seeds[2] == seeds[3] and len(set(seeds)) == 3  # paired per sample, new per sample
    for c in cases:
        drawn = sample_values(spec, c["sample"])
        assert c["scenario"]["initial"]["load_offset"] == drawn["initial.load_offset"]
        assert c["scenario"]["disturbances"]["steps"][0]["value"] == drawn["disturbances.steps[0].value"]
        assert c["scenario"]["controller"]["kind"] == c["controller"]


def test_run_case_turns_any_error_into_a_row():
    """A case whose scenario is invalid on the worker is a ``failed`` row naming the field, with its inputs."""
    case = {"case_id": "00000_lqr", "sample": 0, "controller": "lqr",
            "values": {"uncertainty.mass_scale": -1.0, "initial.load_offset": [0.1, -0.2]},
            "scenario": {"uncertainty": {"mass_scale": -1.0}, "initial": {"load_offset": [0.1, -0.2]}}}
    row = run_case(case)
    assert row["status"] == "failed" and "uncertainty.mass_scale" in row["reason"]
    assert row["in:uncertainty.mass_scale"] == -1.0
    assert (row["in:initial.load_offset[0]"], row["in:initial.load_offset[1]"]) == (0.1, -0.2)


def _failing_spec(tmp_path: pathlib.Path) -> pathlib.Path:
    # seed 55 draws thrust_max = 14.32, 2.60, 13.01 N: sample 1 cannot carry the ~10.3 N per rotor of hover,
    # falls (at ~7 m/s²) and is stopped 25 m below the reference after ~2.7 s; the two others hover, from
    # different load offsets (drawn after the thrust, so they do not change it) to rank them.
    spec = {"name": "one_bad", "controllers": ["lqr"], "samples": 3, "seed": 55, "duration": 4.0,
            "base_scenario": HOVER, "distributions": [{"path": "actuators.thrust_max", "low": 1.0, "high": 17.0},
                                                      {"path": "initial.load_offset", "low": -0.3, "high": 0.3, "size": 2}]}
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


@pytest.mark.slow
def test_sweep_command_with_one_diverging_case_among_good_ones(tmp_path, capsys):
    from tiltrotor_drake.cli import main

    spec_path = _failing_spec(tmp_path)
    out = tmp_path / "out"
    assert main(["sweep", str(spec_path), "--out", str(out), "--workers", "1", "--no-progress"]) == 0
    assert "3 cases (2 ok)" in capsys.readouterr().out
    frame = pd.read_parquet(out / "results.parquet")
    fp = spec_fingerprint(*load_sweep_spec(spec_path))[:CASE_ID_DIGITS]  # case ids start with the spec's fingerprint
    assert list(frame["case_id"]) == [f"{fp}_00000_lqr", f"{fp}_00001_lqr", f"{fp}_00002_lqr"]
    thrust = frame["in:actuators.thrust_max"].to_numpy()
    assert thrust[1] < 3.0 < 13.0 < thrust[[0, 2]].min()  # the draw the comment above promises
    assert list(frame["status"]) == ["ok", "diverged", "ok"]
    assert frame.loc[1, "reason"].startswith("position") and frame.loc[1, "simulated_s"] < 4.0
    # the good cases are what their own re-run command gives
    for i in (0, 2):
        from tiltrotor_drake.experiments.simulate import run_scenario

        again = run_scenario(load_scenario(out / "cases" / f"{frame.loc[i, 'case_id']}.yaml"))
        for key, value in again.metrics.items():
            if "solve_time" not in key:
                assert frame.loc[i, f"m:{key}"] == pytest.approx(value, rel=1e-12, abs=1e-15), key
    # summary.md: counts, success rate and medians of the ok cases, the failed case with its re-run command
    summary = (out / "summary.md").read_text()
    ok = frame[frame["status"] == "ok"]
    pos = float(np.median(ok[["m:mse_x", "m:mse_y", "m:mse_z"]].sum(axis=1)))
    load = float(np.median(ok[["m:mse_gamma_1", "m:mse_gamma_2"]].sum(axis=1)))
    assert f"| lqr | 3 | 2 | 67% | {pos:.3g} | {load:.3g} |" in summary
    failed_section = summary.split("## Failed or diverged cases")[1].split("##")[0]
    assert f"| {fp}_00001_lqr | diverged | position" in failed_section and f"{fp}_00000_lqr" not in failed_section
    assert f"`tiltrotor run {out / 'cases' / f'{fp}_00001_lqr.yaml'}`" in failed_section
    worst = summary.split("## Worst cases (position MSE)")[1]
    ranked = ok.assign(p=ok[["m:mse_x", "m:mse_y", "m:mse_z"]].sum(axis=1)).sort_values("p", ascending=False)
    assert ranked["p"].iloc[0] > 1.01 * ranked["p"].iloc[1]  # distinct, so the order below means something
    order = ranked["case_id"]
    assert [line.split("|")[1].strip() for line in worst.strip().splitlines()[2:]] == list(order)


def test_sweep_command_passes_the_scheduler_and_workers_on(tmp_path, monkeypatch):
    """The command hands --scheduler / --workers to run_sweep (the real cluster: the test below)."""
    from tiltrotor_drake.experiments import sweep

    seen = {}

    def fake_run_sweep(spec, base, out, workers=1, scheduler=None, progress=True, **kwargs):
        seen.update(workers=workers, scheduler=scheduler, out=str(out))
        return pd.DataFrame({"status": ["ok"]})

    monkeypatch.setattr(sweep, "run_sweep", fake_run_sweep)
    spec_path = tmp_path / "spec.yaml"
    spec_path.write_text(yaml.safe_dump(DISTRIBUTED_SPEC))
    assert sweep.cli_main([str(spec_path), "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:1",
                           "--workers", "3", "--no-progress"]) == 0
    assert seen == {"workers": 3, "scheduler": "tcp://127.0.0.1:1", "out": str(tmp_path / "o")}


# ----------------------------------------------------------------------------- distributed
@contextlib.contextmanager
def dask_cluster(tmp_path: pathlib.Path, workers: int = 2, timeout: float = 90.0):
    """``dask scheduler`` and ``workers`` ``dask worker`` processes on 127.0.0.1; yields the address; always stopped."""
    dask = pathlib.Path(sys.executable).with_name("dask")
    if not dask.exists():
        pytest.skip("the dask command is not installed next to this interpreter")
    sched_file = tmp_path / "scheduler.json"
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    procs: list[subprocess.Popen] = []
    logs = []

    def start(args, name):
        log = open(tmp_path / f"{name}.log", "w")  # noqa: SIM115 (closed below)
        logs.append(log)
        procs.append(subprocess.Popen([str(dask), *args], env=env, stdout=log, stderr=subprocess.STDOUT))

    try:
        start(["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file", str(sched_file)],
              "scheduler")
        deadline = time.monotonic() + timeout
        address = None
        while address is None:  # the scheduler creates the file, then writes it: read it once it parses
            try:
                address = json.loads(sched_file.read_text())["address"]
            except (FileNotFoundError, json.JSONDecodeError, KeyError):
                if time.monotonic() > deadline or procs[0].poll() is not None:
                    raise RuntimeError("dask scheduler did not start: "
                                       + (tmp_path / "scheduler.log").read_text()[-2000:]) from None
                time.sleep(0.2)
        for i in range(workers):
            start(["worker", address, "--host", "127.0.0.1", "--nthreads", "1", "--no-dashboard",
                   "--name", f"w{i}"], f"worker{i}")
        from dask.distributed import Client

        with Client(address, timeout=timeout) as client:
            client.wait_for_workers(workers, timeout=timeout)
        yield address
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=10)
        for log in logs:
            log.close()


DISTRIBUTED_SPEC = {"name": "dist", "controllers": ["lqr", "ni_ssmpc"], "samples": 2, "seed": 5, "duration": 1.0,
                    "overrides": ["controller.qp_solver=daqp"], "base_scenario": HOVER,
                    "distributions": [{"path": "uncertainty.mass_scale", "low": 0.8, "high": 1.2},
                                      {"path": "initial.load_offset", "kind": "normal", "std": 0.05, "size": 2}]}


@pytest.mark.slow
def test_sweep_on_an_external_scheduler_equals_the_local_cluster(tmp_path):
    from dask.distributed import Client

    from tiltrotor_drake.cli import main

    spec_path = tmp_path / "spec.yaml"
    spec_path.write_text(yaml.safe_dump(DISTRIBUTED_SPEC))
    assert main(["sweep", str(spec_path), "--out", str(tmp_path / "local"), "--workers", "2", "--no-progress"]) == 0
    with dask_cluster(tmp_path) as address, Client(address) as client:
        client.get_task_stream()  # starts the scheduler's task-stream record
        assert main(["sweep", str(spec_path), "--out", str(tmp_path / "remote"), "--scheduler", address,
                     "--no-progress"]) == 0
        tasks = [t for t in client.get_task_stream() if str(t["key"]).startswith("run_case")]
        workers = set(client.scheduler_info()["workers"])
    assert len(tasks) == 4 and {t["worker"] for t in tasks} <= workers  # the cases ran on these two workers
    local = _comparable(pd.read_parquet(tmp_path / "local" / "results.parquet"))
    remote = _comparable(pd.read_parquet(tmp_path / "remote" / "results.parquet"))
    assert len(local) == 4 and (local["status"] == "ok").all()
    # Same code, same inputs, one BLAS thread per worker on both clusters: the rows are identical, bit for bit.
    pd.testing.assert_frame_equal(remote, local, check_exact=True)
