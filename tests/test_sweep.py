"""Monte-Carlo sweeps on Dask: same rows on 1 and 2 workers, failures recorded, resume."""

import json
import pathlib

import numpy as np
import pandas as pd
import pytest
import yaml

from tiltrotor_drake.errors import ConfigError
from tiltrotor_drake.experiments.sweep import (
    CASE_ID_DIGITS,
    finished_case_ids,
    load_sweep_spec,
    make_cases,
    prepare_sweep_dir,
    run_sweep,
    spec_fingerprint,
    spec_from_dict,
)

SPEC = {
    "name": "t",
    "controllers": ["lqr", "ni_ssmpc"],
    "samples": 6,
    "seed": 7,
    "duration": 1.0,
    "base_scenario": {"trajectory": {"hover": {"position": [0, 0, 1.5]}},
                      "initial": {"position": [0, 0, 1.5], "at_equilibrium": True}},
    "distributions": [
        {"path": "uncertainty.mass_scale", "low": 0.8, "high": 1.2},
        {"path": "initial.load_offset", "kind": "normal", "mean": 0.0, "std": 0.05, "size": 2},
    ],
}


def test_same_seed_same_cases():
    spec, base = spec_from_dict(SPEC)
    a, b = make_cases(spec, base), make_cases(spec, base)
    assert [c["values"] for c in a] == [c["values"] for c in b]
    assert len(a) == 12 and a[0]["values"] == a[1]["values"]  # paired: both controllers see the same sample
    assert a[0]["values"] != a[2]["values"]


@pytest.mark.slow
def test_two_workers_equal_one_worker(tmp_path):
    spec, base = spec_from_dict(SPEC)
    one = run_sweep(spec, base, tmp_path / "one", workers=1, progress=False)
    two = run_sweep(spec, base, tmp_path / "two", workers=2, progress=False)
    assert len(one) == len(two) == 12 and (one["status"] == "ok").all()
    metrics = [c for c in one.columns if c.startswith("m:") and "solve_time" not in c]
    np.testing.assert_allclose(one[metrics].to_numpy(float), two[metrics].to_numpy(float), rtol=1e-9, atol=1e-12)
    assert (tmp_path / "two" / "results.parquet").exists() and (tmp_path / "two" / "summary.md").exists()


def test_failed_case_is_recorded_and_others_complete(tmp_path):
    """One case that cannot hover among good ones, in one sweep: it is a 'diverged' row, the others run to the end.
    (It used to fail every case, so 'one failed case does not end the sweep' was untested.)"""
    spec, base = spec_from_dict(dict(SPEC, samples=3, seed=55, controllers=["lqr"], duration=4.0, distributions=[
        {"path": "actuators.thrust_max", "low": 1.0, "high": 17.0},  # seed 55: 14.3, 2.6 (falls), 13.0 N
    ]))
    frame = run_sweep(spec, base, tmp_path, workers=1, progress=False)
    assert list(frame["status"]) == ["ok", "diverged", "ok"], list(frame["reason"])
    assert frame.loc[1, "reason"].startswith("position") and frame.loc[1, "in:actuators.thrust_max"] < 3.0
    assert frame.loc[[0, 2], "simulated_s"].tolist() == pytest.approx([4.0, 4.0])


def test_resume_runs_only_missing_cases(tmp_path):
    spec, base = spec_from_dict(dict(SPEC, samples=2, controllers=["lqr"]))
    first = run_sweep(spec, base, tmp_path, workers=1, progress=False, max_cases=1)  # "killed" after one case
    assert len(first) == 1
    done = finished_case_ids(tmp_path)
    mtime = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "cases").glob("*.parquet")}
    full = run_sweep(spec, base, tmp_path, workers=1, progress=False)
    assert len(full) == 2 and done < finished_case_ids(tmp_path)
    for p in (tmp_path / "cases").glob("*.parquet"):
        if p.name in mtime:
            assert p.stat().st_mtime_ns == mtime[p.name]  # not recomputed
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "results.parquet"), full)


@pytest.mark.parametrize(
    "change, message",
    [
        ({"samples": 0}, "samples"),
        ({"controllers": ["pid"]}, r"controllers\[0\]"),
        ({"distributions": [{"path": "uncertainty.mas_scale"}]}, "mas_scale"),
        ({"distributions": [{"path": "x", "kind": "beta"}]}, r"distributions\[0\]\.kind"),
        ({"sampels": 3}, "sampels: unknown field"),
        ({"base_scenario": {"controller": {"horizon": "x"}}}, r"controller\.horizon"),
    ],
)
def test_malformed_spec_fails_before_any_case(change, message, tmp_path):
    with pytest.raises(ValueError, match=message):
        spec, base = spec_from_dict(dict(SPEC, **change))
        run_sweep(spec, base, tmp_path, progress=False)
    assert not (tmp_path / "cases").exists()


def test_spec_file_errors(tmp_path):
    with pytest.raises(ValueError, match="no such sweep"):
        load_sweep_spec(tmp_path / "missing.yaml")


# ----------------------------------------------------------------------------- one folder, one specification
def test_fingerprint_covers_every_field_and_the_base_by_content(tmp_path):
    """Changing any field or the base scenario's content changes the fingerprint; the base file's name does not."""
    spec, base = spec_from_dict(SPEC)
    fp = spec_fingerprint(spec, base)
    for change in ({"duration": 3.0}, {"samples": 7}, {"seed": 8}, {"controllers": ["lqr"]}, {"name": "u"},
                   {"overrides": ["controller.horizon=6"]}, {"wall_time_limit": 60.0},
                   {"distributions": [{"path": "uncertainty.mass_scale", "low": 0.8, "high": 1.3}]}):
        assert spec_fingerprint(*spec_from_dict(dict(SPEC, **change))) != fp, change
    a, b = tmp_path / "a.yaml", tmp_path / "b.yaml"
    for p in (a, b):
        p.write_text(yaml.safe_dump(SPEC["base_scenario"]))
    with_a = spec_fingerprint(*spec_from_dict({k: v for k, v in SPEC.items() if k != "base_scenario"} | {"base": str(a)}))
    with_b = spec_fingerprint(*spec_from_dict({k: v for k, v in SPEC.items() if k != "base_scenario"} | {"base": str(b)}))
    assert with_a == with_b == fp
    assert all(c["case_id"].startswith(fp[:CASE_ID_DIGITS] + "_") for c in make_cases(spec, base))


def test_rerun_with_another_specification_is_refused_before_anything_runs(tmp_path):
    spec, base = spec_from_dict(dict(SPEC, samples=1))
    prepare_sweep_dir(tmp_path, spec, base)
    (tmp_path / "cases" / "old_row.parquet").write_bytes(b"row")
    prepare_sweep_dir(tmp_path, spec, base)  # same specification: resumes, keeps the rows
    assert (tmp_path / "cases" / "old_row.parquet").exists()
    changed, changed_base = spec_from_dict(dict(SPEC, samples=1, duration=3.0))
    with pytest.raises(ConfigError, match=r"holds sweep 't' of another specification.*--overwrite") as info:
        run_sweep(changed, changed_base, tmp_path, workers=1, progress=False)
    assert "\n" not in str(info.value) and (tmp_path / "cases" / "old_row.parquet").exists()
    manifest = json.loads((tmp_path / "sweep.json").read_text())
    manifest["version"] = "0.0.1"
    (tmp_path / "sweep.json").write_text(json.dumps(manifest))
    with pytest.raises(ConfigError, match=r"made by tiltrotor_drake 0\.0\.1"):
        prepare_sweep_dir(tmp_path, spec, base)
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(ConfigError, match="holds no sweep"):
        prepare_sweep_dir(other, spec, base)
    with pytest.raises(ConfigError, match="--workers: must be >= 1"):
        run_sweep(spec, base, tmp_path / "w", workers=0, progress=False)


@pytest.mark.slow
def test_stale_sweep_refused_then_overwrite_starts_clean(tmp_path, capsys):
    """A sweep rerun with a changed specification (duration 1 -> 0.5 s) into the same --out."""
    from tiltrotor_drake.cli import main

    first, second = tmp_path / "first.yaml", tmp_path / "second.yaml"
    first.write_text(yaml.safe_dump(dict(SPEC, samples=2, controllers=["lqr"])))
    second.write_text(yaml.safe_dump(dict(SPEC, samples=2, controllers=["lqr"], duration=0.5)))
    out = tmp_path / "out"
    assert main(["sweep", str(first), "--out", str(out), "--workers", "1", "--no-progress"]) == 0
    old_ids = finished_case_ids(out)
    capsys.readouterr()
    assert main(["sweep", str(second), "--out", str(out), "--workers", "1", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "another specification" in err and finished_case_ids(out) == old_ids
    assert main(["sweep", str(second), "--out", str(out), "--workers", "1", "--no-progress", "--overwrite"]) == 0
    new_ids = finished_case_ids(out)
    assert len(new_ids) == 2 and not new_ids & old_ids
    results = pd.read_parquet(out / "results.parquet")
    assert set(results["case_id"]) == new_ids and (results["simulated_s"] <= 0.5 + 1e-9).all()
    assert {p.stem for p in (out / "cases").glob("*.yaml")} == new_ids  # no stale case files either


@pytest.mark.slow
def test_kill_9_then_resume_keeps_finished_rows_byte_identical(tmp_path):
    """``kill -9`` of a running ``tiltrotor sweep`` (and its workers), then the same command: all rows, old ones untouched."""
    import hashlib
    import os
    import signal
    import subprocess
    import sys
    import time

    spec_path = tmp_path / "spec.yaml"
    n = 24  # enough cases that the kill lands mid-way, however fast the cases are (6 once all finished first)
    spec_path.write_text(yaml.safe_dump(dict(SPEC, samples=n, controllers=["lqr"])))
    out = tmp_path / "out"
    command = [sys.executable, "-m", "tiltrotor_drake.cli", "sweep", str(spec_path), "--out", str(out),
               "--workers", "1", "--no-progress"]
    env = {**os.environ, "PYTHONPATH": str(pathlib.Path(__file__).parent.parent)}
    proc = subprocess.Popen(command, env=env, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while len(finished_case_ids(out)) < 2 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    killed = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in (out / "cases").glob("*.parquet")}
    assert 2 <= len(killed) < n, "the sweep was not interrupted mid-way"
    assert subprocess.run(command, env=env, capture_output=True, timeout=300).returncode == 0
    after = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in (out / "cases").glob("*.parquet")}
    assert len(after) == n and all(after[name] == digest for name, digest in killed.items())
    results = pd.read_parquet(out / "results.parquet")
    assert len(results) == n and results["case_id"].is_unique and (results["status"] == "ok").all()


def test_worker_warm_up_runs_each_controller_briefly():
    """The warm-up loads the controllers' kernels with one short run per controller (and skips a broken one)."""
    from tiltrotor_drake.experiments.scenarios import chapter5_scenario
    from tiltrotor_drake.experiments.sweep import _warm_worker

    good = [chapter5_scenario(name, duration=20.0).to_dict() for name in ("ni_ssmpc", "lqr")]
    broken = {**good[0], "controller": {"kind": "nope"}}
    assert _warm_worker(good) == 2
    assert _warm_worker([*good, broken]) == 2
    assert _warm_worker() == 0
