"""Monte-Carlo sweeps on Dask: same rows on 1 and 2 workers, failures recorded, resume."""

import numpy as np
import pandas as pd
import pytest

from tiltrotor_drake.experiments.sweep import finished_case_ids, load_sweep_spec, make_cases, run_sweep, spec_from_dict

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
