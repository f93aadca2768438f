"""The MPC section: the MPC step per controller and QP backend beside the raw DAQP solve of the same
QPs, the Chapter 5 closed loops, and where the NI-SSMPC loop spends its time."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import daqp
import numpy as np

from tiltrotor_drake.bench.timing import machine_reference_ms
from tiltrotor_drake.control.mpc import (
    MPC_KINDS,
    N_INPUT,
    N_PHYSICAL,
    ControllerKind,
    IncrementalMpcSettings,
    NonIncrementalMpcSettings,
    build_design,
    make_mpc,
)
from tiltrotor_drake.control.qp import DaqpQpSolver, QpBackend, QpSolverSettings, stacked_bounds
from tiltrotor_drake.experiments.scenarios import chapter5_scenario, scenario_from_dict
from tiltrotor_drake.experiments.simulate import run_scenario
from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.model.trajectories import Circle
from tiltrotor_drake.systems.plant import TiltrotorPlant
from tiltrotor_drake.systems.reference import reference_vector, split_reference

#: Targets printed beside the measurements: the MPC step's median as a multiple
#: of the raw DAQP solve of the same QPs, its p95 [µs], the 100 s NI-SSMPC loop [s].
MPC_STEP_RATIO_TARGET = 2.5
MPC_STEP_P95_TARGET_US = 45.0
CLOSED_LOOP_TARGET_S = 1.0


def _mpc_samples(n_samples: int, params: TiltrotorParams) -> list[tuple]:
    """(x̃, ũ(k−1), u_r, x_r, a_r) along the circle: two in three with closed-loop-sized errors
    (2 cm, 20 mrad), one in three with 0.3 m position errors (most of these hit a bound)."""
    eq = hover_equilibrium(params)
    trajectory = Circle()
    rng = np.random.default_rng(0)
    samples = []
    for k in range(n_samples):
        x_r, u_r, a_r = split_reference(reference_vector(trajectory, 0.012 * k, params, eq))
        x_error = np.concatenate([0.02 * rng.standard_normal(N_PHYSICAL), 0.01 * rng.standard_normal(4)])
        if k % 3 == 2:
            x_error[:3] = 0.3 * rng.standard_normal(3)
        samples.append((x_error, 0.05 * rng.standard_normal(N_INPUT), u_r, x_r, a_r))
    return samples


def _raw_daqp_us(data) -> float:
    """Wall time [µs] of ``daqp.solve`` alone on ``data`` (arrays prepared beforehand, cold start)."""
    lower, upper = stacked_bounds(data)
    H, g, C = np.ascontiguousarray(data.H), np.ascontiguousarray(data.g), np.ascontiguousarray(data.C)
    bu, bl = np.minimum(upper, 1e30), np.maximum(lower, -1e30)
    sense = np.zeros(bu.shape[0], dtype=np.int32)
    t0 = time.perf_counter()
    daqp.solve(H, g, C, bu, bl, sense)
    return (time.perf_counter() - t0) * 1e6


def bench_mpc(quick: bool = False) -> dict[str, float]:
    """MPC step (build + solve) per controller and backend, the raw DAQP solve of the same QPs,
    and Chapter 5 closed-loop wall times.

    Step timings solve a sequence of samples along the circle (:func:`_mpc_samples`; a
    third of them constrained) and report the median and 95th percentile [µs]. On the
    DAQP path the raw ``daqp.solve`` of the same hard QPs is timed in the same run
    (:func:`_daqp_step_figures`: alternating passes), so ``*_raw_daqp_median_us`` and the
    ratio ``*_ratio_to_raw_daqp`` compare like with like. The closed loops are the 100 s
    Chapter 5 scenario with the Table 4 disturbances on ``TiltrotorPlant`` (2 s when
    ``quick``), on the DAQP and Clarabel paths, through ``run_scenario``; their MSE of
    x, y, z [m²] is reported too, and :func:`closed_loop_shares` for NI-SSMPC on DAQP.
    """
    params = TiltrotorParams()
    n_samples = 300 if quick else 3000
    samples = _mpc_samples(n_samples, params)
    out: dict[str, float] = {"machine_python_loop_ms": machine_reference_ms()}
    reps = 1 if quick else 3
    for kind in MPC_KINDS:
        design = build_design(kind, params)
        base = IncrementalMpcSettings() if kind is ControllerKind.I_SSMPC else NonIncrementalMpcSettings()
        for backend in QpBackend:
            mpc = make_mpc(design, base.replace(backend=backend))
            key = f"mpc_step_{kind.model_kind.value}_{backend.value}"
            if backend is not QpBackend.DAQP:
                times = [_timed_step(mpc, kind, s) for s in samples[: n_samples // 3]][5:]
                out[f"{key}_median_us"] = statistics.median(times)
                out[f"{key}_p95_us"] = float(np.percentile(times, 95))
                continue
            out.update(_daqp_step_figures(key, design, base, kind, samples, reps))
    duration = 2.0 if quick else 100.0
    for kind in MPC_KINDS:
        for backend in (QpBackend.DAQP, QpBackend.CLARABEL):
            scenario = chapter5_scenario(kind.value, duration=duration)
            scenario.controller.qp_solver = backend.value
            # A short run first: the controller's sample kernels are loaded (or, after an edit or on a new
            # machine, compiled: ~12 s) on a loop's first sample, which the timed run must not include.
            run_scenario(scenario_from_dict(scenario.to_dict(), ["duration=0.1"]))
            result = run_scenario(scenario)
            key = f"closed_loop_{kind.model_kind.value}_{backend.value}"
            out[f"{key}_wall_s"] = result.wall_time
            frame = result.frame
            for axis in "xyz":
                out[f"{key}_mse_{axis}"] = float(np.mean((frame[axis] - frame[f"{axis}_ref"]) ** 2))
            out[f"{key}_step_median_us"] = float(np.median(frame["solve_time_s"]) * 1e6)
            out[f"{key}_fallback_fraction"] = float(np.mean(frame["fallback_level"] > 0))
    out["closed_loop_duration_s"] = duration
    out["closed_loop_nonincremental_daqp_target_s"] = CLOSED_LOOP_TARGET_S * duration / 100.0
    out["closed_loop_nonincremental_daqp_ratio_to_target"] = (out["closed_loop_nonincremental_daqp_wall_s"]
                                                              / out["closed_loop_nonincremental_daqp_target_s"])
    out.update({f"closed_loop_share_{k}": v for k, v in closed_loop_shares(duration).items()})
    return out


def _timed_step(mpc, kind, sample) -> float:
    """Wall time [µs] of one ``mpc.solve`` on ``sample`` (x̃, ũ(k−1), u_r, x_r, a_r)."""
    x_error, u_prev, u_r, x_r, a_r = sample
    t0 = time.perf_counter()
    if kind is ControllerKind.I_SSMPC:
        mpc.solve(x_error, u_prev, u_r, x_r, a_r)
    else:
        mpc.solve(x_error, u_r, x_r, a_r)
    return (time.perf_counter() - t0) * 1e6


def _daqp_step_figures(key: str, design, base, kind, samples, reps: int) -> dict[str, float]:
    """The DAQP step beside the raw ``daqp.solve`` of the same QPs.

    Passes over the sample sequence, alternated ``reps`` times: a pass of MPC steps (a fresh
    MPC each time, so each pass carries the warm start as a closed loop would), then a pass
    of ``daqp.solve`` alone on each sample's hard QP (built beforehand by ``qp_data``, the builder's copy).
    Each figure is the median over every pass; ``*_constrained_*`` restrict both to the
    samples whose hard QP had an active constraint. ``*_interleaved_*`` is another
    method for comparison: a ``qp_data`` build and the raw solve run between consecutive steps,
    so each step starts with the caches they left (slower, and it is not what a pass sees).
    """
    out: dict[str, float] = {}
    cold = DaqpQpSolver(QpSolverSettings(try_unconstrained=False, warm_start=False))
    inc = kind is ControllerKind.I_SSMPC
    qps, constrained = [], []
    probe = make_mpc(design, base.replace(backend=QpBackend.DAQP))
    for x_error, u_prev, u_r, x_r, a_r in samples:
        data = probe.qp_data(x_error, u_r, x_r, a_r, u_prev if inc else None)[0]
        result = cold.solve(data)
        qps.append(data)
        constrained.append(result.n_active > 0)
    steps, raw = [], []
    for _ in range(reps):
        mpc = make_mpc(design, base.replace(backend=QpBackend.DAQP))
        steps.append([_timed_step(mpc, kind, s) for s in samples])
        raw.append([_raw_daqp_us(d) for d in qps])
    steps_a, raw_a = np.array(steps)[:, 5:], np.array(raw)[:, 5:]  # warm-up
    mask = np.tile(np.array(constrained[5:]), (reps, 1))
    out[f"{key}_median_us"] = float(np.median(steps_a))
    out[f"{key}_p95_us"] = float(np.percentile(steps_a, 95))
    out[f"{key}_raw_daqp_median_us"] = float(np.median(raw_a))
    out[f"{key}_ratio_to_raw_daqp"] = out[f"{key}_median_us"] / out[f"{key}_raw_daqp_median_us"]
    out[f"{key}_constrained_fraction"] = float(np.mean(constrained[5:]))
    if mask.any():
        out[f"{key}_constrained_median_us"] = float(np.median(steps_a[mask]))
        out[f"{key}_constrained_raw_daqp_median_us"] = float(np.median(raw_a[mask]))
        out[f"{key}_constrained_ratio_to_raw_daqp"] = (out[f"{key}_constrained_median_us"]
                                                       / out[f"{key}_constrained_raw_daqp_median_us"])
    mpc = make_mpc(design, base.replace(backend=QpBackend.DAQP))
    inter, inter_raw = [], []
    for sample, data in zip(samples[: len(samples) // 3], qps, strict=False):
        inter.append(_timed_step(mpc, kind, sample))
        probe.qp_data(sample[0], sample[2], sample[3], sample[4], sample[1] if inc else None)
        cold.solve(data)
        inter_raw.append(_raw_daqp_us(data))
    out[f"{key}_interleaved_median_us"] = float(np.median(inter[5:]))
    out[f"{key}_interleaved_ratio_to_raw_daqp"] = out[f"{key}_interleaved_median_us"] / float(np.median(inter_raw[5:]))
    out[f"{key}_ratio_target"] = MPC_STEP_RATIO_TARGET
    out[f"{key}_p95_target_us"] = MPC_STEP_P95_TARGET_US
    return out


class _ExclusiveTimers:
    """Exclusive wall time per name of wrapped callables (a callee's time is not its caller's)."""

    def __init__(self) -> None:
        self.totals: dict[str, float] = {}
        self.calls: dict[str, int] = {}
        self._stack: list[float] = []  # time spent in callees, per open frame

    def wrap(self, name: str, fn: Callable) -> Callable:
        self.totals.setdefault(name, 0.0)
        self.calls.setdefault(name, 0)

        def timed(*args, **kwargs):
            self._stack.append(0.0)
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                elapsed = time.perf_counter() - t0
                inner = self._stack.pop()
                self.totals[name] += elapsed - inner
                self.calls[name] += 1
                if self._stack:
                    self._stack[-1] += elapsed

        return timed


def closed_loop_shares(duration: float = 100.0) -> dict[str, float]:
    """Where the NI-SSMPC Chapter 5 loop on DAQP spends its wall time (fractions, and ``wall_s``).

    Exclusive timers wrap, before the diagram is built: the raw ``daqp.solve`` calls (the
    Python path only), the rest of the MPC math (``NonIncrementalMpc.solve``, the Python path), the
    controller sample kernel (``control.fast_mpc``: heading frame, hard QP with DAQP's C
    entry, memory — the common sample), the rest of the controller's periodic update,
    the reference source, the disturbance source's Python output (none when its steps are
    events), the divergence monitor and the plant's ``DoCalcTimeDerivatives``; ``other``
    is the rest (Drake's integrator and framework, loggers). The timers themselves cost
    ≈ 0.5 µs per call, so this run is slower than the plain one.
    """
    import tiltrotor_drake.control.qp as qp_module
    import tiltrotor_drake.experiments.simulate as simulate_module
    from tiltrotor_drake.control.fast_mpc import SampleKernel
    from tiltrotor_drake.control.mpc import NonIncrementalMpc
    from tiltrotor_drake.systems.disturbances import DisturbanceSource
    from tiltrotor_drake.systems.mpc_controller import MpcController
    from tiltrotor_drake.systems.reference import ReferenceSource

    timers = _ExclusiveTimers()
    patches = [
        (qp_module.daqp, "solve", "qp_solve_raw_daqp"),
        (NonIncrementalMpc, "solve", "mpc_rest"),
        (SampleKernel, "__call__", "mpc_sample_kernel"),
        (SampleKernel, "on_grid", "mpc_sample_kernel"),
        (MpcController, "_update", "controller_update_rest"),
        (ReferenceSource, "_calc_reference", "reference_source"),
        (DisturbanceSource, "_calc", "disturbance_source"),
        (DisturbanceSource, "_calc_state_and_gusts", "disturbance_source"),
        (TiltrotorPlant, "DoCalcTimeDerivatives", "plant_derivative"),
        (simulate_module._Monitor, "__call__", "divergence_monitor"),
    ]
    saved = [(owner, attr, getattr(owner, attr)) for owner, attr, _ in patches]
    try:
        for owner, attr, name in patches:
            setattr(owner, attr, timers.wrap(name, getattr(owner, attr)))
        scenario = chapter5_scenario("ni_ssmpc", duration=duration)
        scenario.controller.qp_solver = "daqp"
        result = simulate_module.run_scenario(scenario)
    finally:
        for owner, attr, fn in saved:
            setattr(owner, attr, fn)
    wall = result.wall_time
    shares = {name: total / wall for name, total in timers.totals.items()}
    shares["other"] = max(0.0, 1.0 - sum(shares.values()))
    shares["wall_s"] = wall
    shares.update({f"calls_{name}": float(n) for name, n in timers.calls.items()})
    return shares
