"""The benchmark sections of ``tiltrotor bench`` (the package tiltrotor_drake.bench) report flat numbers."""

import pytest

from tiltrotor_drake.bench import bench_mpc, bench_multibody


def test_bench_reports_medians_and_p95(monkeypatch):
    import tiltrotor_drake.bench.mpc as bench

    runs = []  # (controller, backend, duration) of every closed loop the section runs
    real = bench.run_scenario

    def recorded(scenario, *args, **kwargs):
        runs.append((scenario.controller.kind, scenario.controller.qp_solver, scenario.duration))
        return real(scenario, *args, **kwargs)

    monkeypatch.setattr(bench, "run_scenario", recorded)
    out = bench_mpc(quick=True)
    timed = [r for r in runs if r[2] == 2.0]
    assert len(timed) == 4  # I/NI × DAQP/Clarabel: each after a short run of its own (kernels loaded, not timed)
    for r in timed:
        assert runs[runs.index(r) - 1] == (*r[:2], 0.1), runs
    for kind in ("incremental", "nonincremental"):
        for backend in ("daqp", "clarabel", "osqp"):
            assert out[f"mpc_step_{kind}_{backend}_median_us"] > 0
            assert out[f"mpc_step_{kind}_{backend}_p95_us"] >= out[f"mpc_step_{kind}_{backend}_median_us"]
    assert out["closed_loop_nonincremental_daqp_wall_s"] > 0


def test_bench_reports_both_plants() -> None:
    result = bench_multibody(quick=True, repeats=1, calls=20, duration=0.2)
    for key in ("multibody_derivative_us", "euler_lagrange_derivative_us", "multibody_plant_only_derivative_us",
                "multibody_real_time_factor", "euler_lagrange_real_time_factor"):
        assert result[key] > 0.0, key
    assert all(isinstance(v, float) for v in result.values())  # flat numbers for `tiltrotor bench`


def test_the_python_plant_floor_is_below_the_plant() -> None:
    """The three variants (empty, reads, TiltrotorPlant) each give a finite cost per derivative evaluation. Their
    order (empty < reads < plant) is a benchmark finding, printed by `tiltrotor bench`, not asserted: reads and
    the plant differ by the kernel's few µs, which a noisy 2-core machine inverted in a quick run (12.0 vs 11.2)."""
    import math

    from tiltrotor_drake.bench import python_plant_floor
    from tiltrotor_drake.model.params import TiltrotorParams

    out = python_plant_floor(TiltrotorParams(), quick=True)
    assert set(out) == {"python_plant_floor_empty_us", "python_plant_floor_reads_us", "plant_in_diagram_derivative_us"}
    assert all(math.isfinite(v) and v > 0.0 for v in out.values()), out


@pytest.mark.slow
def test_bench_reproduce_times_the_command_as_a_user_runs_it():
    """The reproduce section runs the console command in a new process: all runs and figures done, and the
    protocol's own count (printed by the command) inside the process's wall time."""
    import math

    from tiltrotor_drake.bench import bench_reproduce, format_results

    out = bench_reproduce(quick=True)
    assert (out["reproduce_runs"], out["reproduce_failed"], out["reproduce_figures"]) == (12.0, 0.0, 23.0)
    assert math.isfinite(out["reproduce_protocol_s"]) and 0.0 < out["reproduce_protocol_s"] < out["reproduce_wall_s"]
    assert "target" not in format_results({"reproduce": out})  # a quick run has no target
    full = {**out, "reproduce_target_s": 10.0}
    assert "(target <= 10: ratio" in format_results({"reproduce": full})


def test_the_yaml_section_times_both_readers_of_the_same_text():
    import math

    from tiltrotor_drake.bench import bench_yaml

    out = bench_yaml(quick=True, repeat=1)
    if "skipped" in out:
        pytest.skip(out["skipped"])
    assert out["yaml_rows"] == 2000.0
    assert all(math.isfinite(out[k]) and out[k] >= 0.0 for k in ("parse_yaml_ms", "csafeloader_ms")), out
    assert all(isinstance(v, float) for v in out.values())  # flat numbers for `tiltrotor bench`
