"""The benchmark sections of ``tiltrotor bench`` (bench.py) report flat numbers."""

from tiltrotor_drake.bench import bench_mpc, bench_multibody


def test_bench_reports_medians_and_p95():
    out = bench_mpc(quick=True)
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
    """The floor variants do less than the plant: empty < reads < TiltrotorPlant (same diagram and steps)."""
    from tiltrotor_drake.bench import python_plant_floor
    from tiltrotor_drake.model.params import TiltrotorParams

    out = python_plant_floor(TiltrotorParams(), quick=True)
    assert 0.0 < out["python_plant_floor_empty_us"] < out["python_plant_floor_reads_us"] < out["plant_in_diagram_derivative_us"]
