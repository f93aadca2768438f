"""The sweep section: Monte-Carlo sweep throughput on one and two LocalCluster workers."""

from __future__ import annotations

import tempfile
import time

from tiltrotor_drake.experiments.sweep import run_sweep, spec_from_dict

#: Sweep throughput target: 3 × the 121 NI-SSMPC 20 s cases per minute on 2 workers.
SWEEP_TARGET_CASES_PER_MIN = 3 * 121.0


def bench_sweep(quick: bool = False, cases: int = 20, duration: float = 20.0, controller: str = "ni_ssmpc") -> dict[str, float]:
    """Sweep throughput [cases/min] on 1 and 2 LocalCluster workers and the parallel efficiency.

    ``cases`` Chapter 5 cases of ``duration`` s (DAQP backend, uncertain mass scale);
    ``quick``: 6 cases of 5 s. Throughput counts the computing phase, after the cluster
    has started and each worker has imported the toolkit (reported separately as
    ``startup_s``: it is paid once per sweep, not per case).
    """
    if quick:
        cases, duration = 6, 5.0
    spec, base = spec_from_dict({
        "name": "bench", "controllers": [controller], "samples": cases, "seed": 3, "duration": duration,
        "overrides": ["controller.qp_solver=daqp"],
        "distributions": [{"path": "uncertainty.mass_scale", "low": 0.8, "high": 1.2}],
    })
    out: dict[str, float] = {"sweep_cases": float(cases), "sweep_case_duration_s": duration}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            frame = run_sweep(spec, base, tmp, workers=workers, progress=False)
            wall = time.perf_counter() - t0
        timing = frame.attrs.get("timing", {})
        out[f"sweep_{workers}_workers_wall_s"] = wall
        out[f"sweep_{workers}_workers_startup_s"] = timing.get("startup_s", float("nan"))
        out[f"sweep_{workers}_workers_cases_per_min"] = 60.0 * len(frame) / timing.get("compute_s", wall)
        out[f"sweep_{workers}_workers_ok"] = float((frame["status"] == "ok").sum())
    out["sweep_parallel_efficiency"] = out["sweep_2_workers_cases_per_min"] / (2.0 * out["sweep_1_workers_cases_per_min"])
    return out
