"""Benchmarks behind ``tiltrotor bench``: medians over repeats, reported, never asserted.

Each section is a function returning a flat dict of numbers. They live here, on top of
every layer, so the math and wiring modules carry no benchmark code (and no upward
imports for it).
"""

from __future__ import annotations

import importlib
import math
import os
import pathlib
import re
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable

import daqp
import numpy as np
from numpy.typing import NDArray
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from tiltrotor_drake.control.linearization import NX_AUGMENTED, ModelKind, default_weights
from tiltrotor_drake.control.lqr import GainSchedule, LqrController, LqrSettings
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
from tiltrotor_drake.control.terminal_cost import (
    CACHE_ENV,
    SdpBackend,
    TerminalCostSettings,
    _save,
    cache_dir,
    cache_filename,
    design_key,
    solve_terminal_cost,
)
from tiltrotor_drake.experiments.scenarios import chapter5_scenario, scenario_from_dict
from tiltrotor_drake.experiments.simulate import run_scenario
from tiltrotor_drake.experiments.sweep import run_sweep, spec_from_dict
from tiltrotor_drake.model import _generated_model
from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.model.trajectories import Circle
from tiltrotor_drake.systems.controllers import LqrControllerSystem
from tiltrotor_drake.systems.multibody import DissertationToMultibodyState, TiltrotorMultibodyPlant
from tiltrotor_drake.systems.plant import TiltrotorPlant
from tiltrotor_drake.systems.reference import reference_vector, split_reference


def time_call(fn: Callable[[], object], number: int, repeat: int = 7) -> dict[str, float]:
    """Median and spread (µs per call) of ``fn`` over ``repeat`` batches of ``number`` calls."""
    fn()  # warm up (numba compilation, caches)
    per_call = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        per_call.append((time.perf_counter() - t0) / number * 1e6)
    return {"median_us": statistics.median(per_call), "min_us": min(per_call), "max_us": max(per_call)}


def machine_reference_ms(repeat: int = 5) -> float:
    """Median wall time [ms] of a fixed pure-Python loop (10⁶ integer additions): the speed of this
    machine's Python, printed beside the targets so figures from different machines can be compared."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        total = 0
        for i in range(1_000_000):
            total += i
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times)


def bench_plant(quick: bool = False) -> dict[str, float]:
    """TiltrotorPlant: CalcTimeDerivatives cost and the real-time factor of a 10 s open-loop hover."""
    params = TiltrotorParams()
    eq = hover_equilibrium(params)
    dut = TiltrotorPlant(params)
    ctx = dut.CreateDefaultContext()
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(-0.3, 0.3, 10), rng.uniform(-1, 1, 10)])
    ctx.SetContinuousState(x)
    dut.get_input_port(0).FixValue(ctx, eq.u)
    derivatives = dut.AllocateTimeDerivatives()
    n = 2000 if quick else 20000
    out: dict[str, float] = {}
    r = time_call(lambda: dut.CalcTimeDerivatives(ctx, derivatives), n)
    out["plant_derivative_us"] = r["median_us"]
    out["plant_derivative_min_us"] = r["min_us"]
    p, q, qd = list(params.as_vector()), list(x[:10]), list(x[10:])
    r = time_call(lambda: _generated_model.model_terms(q, qd, p, math.sin, math.cos), max(n // 20, 100))
    out["pure_python_model_terms_us"] = r["median_us"]
    ad = dut.ToAutoDiffXd()
    ad_ctx = ad.CreateDefaultContext()
    ad_ctx.SetTimeStateAndParametersFrom(ctx)
    ad.get_input_port(0).FixValue(ad_ctx, eq.u)
    ad_der = ad.AllocateTimeDerivatives()
    out["autodiff_plant_derivative_us"] = time_call(lambda: ad.CalcTimeDerivatives(ad_ctx, ad_der), 20, 3)["median_us"]
    # Open-loop real-time factor: hover at u* for 10 s (RK3, default accuracy).
    sim = Simulator(dut)
    sctx = sim.get_mutable_context()
    dut.get_input_port(0).FixValue(sctx, eq.u)
    sctx.SetContinuousState(eq.state((0.0, 0.0, 2.0)))
    duration = 2.0 if quick else 10.0
    t0 = time.perf_counter()
    sim.AdvanceTo(duration)
    wall = time.perf_counter() - t0
    out["plant_open_loop_rtf"] = duration / wall
    out["plant_open_loop_steps"] = float(sim.get_integrator().get_num_steps_taken())
    out.update(python_plant_floor(params, quick))
    return out


class _FloorPlant(LeafSystem):
    """The plant's ports and state (control 4, disturbance 10, 20 continuous states) with a derivative that
    does no math: only the write (``reads=False``), or the plant's four reads and the write."""

    def __init__(self, reads: bool) -> None:
        super().__init__()
        self._control = self.DeclareVectorInputPort("control", 4)
        self._disturbance = self.DeclareVectorInputPort("disturbance", 10)
        self.DeclareContinuousState(10, 10, 0)
        self._reads, self._zero = reads, np.zeros(20)

    def DoCalcTimeDerivatives(self, context, derivatives):
        if self._reads:
            context.get_continuous_state_vector().CopyToVector()
            self._control.Eval(context)
            if self._disturbance.HasValue(context):
                self._disturbance.Eval(context)
        derivatives.SetFromVector(self._zero)


def python_plant_floor(params: TiltrotorParams, quick: bool = False) -> dict[str, float]:
    """Cost per derivative evaluation [µs] of a Python plant inside a Drake diagram, integrated as the closed
    loop integrates (RK3; fixed 12 ms steps here so that every variant takes the same steps): a derivative
    that does nothing (Drake's integrator and the call into Python), one that also reads the state and both
    inputs as ``TiltrotorPlant`` does, and ``TiltrotorPlant`` itself, each fed by constant sources (u*, no
    disturbance). The first two are the floor under the plant's share of a closed loop."""
    eq = hover_equilibrium(params)
    out: dict[str, float] = {}
    duration = 3.0 if quick else 30.0
    for key, system in (("python_plant_floor_empty_us", _FloorPlant(False)),
                        ("python_plant_floor_reads_us", _FloorPlant(True)),
                        ("plant_in_diagram_derivative_us", TiltrotorPlant(params))):
        builder = DiagramBuilder()
        plant = builder.AddSystem(system)
        builder.Connect(builder.AddSystem(ConstantVectorSource(np.asarray(eq.u))).get_output_port(),
                        plant.get_input_port(0))
        builder.Connect(builder.AddSystem(ConstantVectorSource(np.zeros(10))).get_output_port(), plant.get_input_port(1))
        diagram = builder.Build()
        sim = Simulator(diagram)
        ResetIntegratorFromFlags(sim, "runge_kutta3", 0.012)
        sim.get_mutable_integrator().set_fixed_step_mode(True)
        plant.GetMyMutableContextFromRoot(sim.get_mutable_context()).SetContinuousState(eq.state((0.0, 0.0, 2.0)))
        sim.Initialize()
        best = math.inf
        for _ in range(3 if quick else 5):
            integrator = sim.get_integrator()
            n0, t0 = integrator.get_num_derivative_evaluations(), time.perf_counter()
            sim.AdvanceTo(sim.get_context().get_time() + duration)
            best = min(best, (time.perf_counter() - t0) / (integrator.get_num_derivative_evaluations() - n0))
        out[key] = best * 1e6
    return out


#: Targets of issue 14 printed beside the measurements: the MPC step's median as a multiple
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
    of ``daqp.solve`` alone on each sample's hard QP (built beforehand by the numpy path).
    Each figure is the median over every pass; ``*_constrained_*`` restrict both to the
    samples whose hard QP had an active constraint. ``*_interleaved_*`` is the previous
    method for comparison: the numpy path and the raw solve run between consecutive steps,
    so each step starts with the caches they left (slower, and it is not what a pass sees).
    """
    out: dict[str, float] = {}
    cold = DaqpQpSolver(QpSolverSettings(try_unconstrained=False, warm_start=False))
    inc = kind is ControllerKind.I_SSMPC
    qps, numpy_path, constrained = [], [], []
    probe = make_mpc(design, base.replace(backend=QpBackend.DAQP))
    for x_error, u_prev, u_r, x_r, a_r in samples:
        t0 = time.perf_counter()  # the step as it was: numpy build, cold DAQP, generic checks
        data = probe.qp_data(x_error, u_r, x_r, a_r, u_prev if inc else None)[0]
        result = cold.solve(data)
        numpy_path.append((time.perf_counter() - t0) * 1e6)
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
    out[f"{key}_numpy_path_median_us"] = float(np.median(numpy_path[5:]))
    out[f"{key}_speedup_over_numpy_path"] = out[f"{key}_numpy_path_median_us"] / out[f"{key}_median_us"]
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
    Python path only), the rest of the MPC math (``_SsMpc._solve``, the Python path), the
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
    from tiltrotor_drake.control.mpc import _SsMpc
    from tiltrotor_drake.systems.disturbances import DisturbanceSource
    from tiltrotor_drake.systems.mpc_controller import MpcController
    from tiltrotor_drake.systems.reference import ReferenceSource

    timers = _ExclusiveTimers()
    patches = [
        (qp_module.daqp, "solve", "qp_solve_raw_daqp"),
        (_SsMpc, "_solve", "mpc_rest"),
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


def bench_lqr(quick: bool = False, steps: int = 2000) -> dict[str, float]:
    """Per-step cost [µs] of the LQR math (``compute``, hover and scheduled gain) and of the
    Drake controller's periodic update (``quick``: fewer steps)."""
    steps = min(steps, 300) if quick else steps
    ctrl = LqrController()
    rng = np.random.default_rng(0)
    xs = rng.standard_normal((steps, NX_AUGMENTED)) * 1e-2
    t0 = time.perf_counter()
    for x in xs:
        ctrl.compute(x)
    math_us = (time.perf_counter() - t0) / steps * 1e6
    sched = LqrController(settings=LqrSettings(schedule=GainSchedule.REFERENCE_ACCELERATION))
    t0 = time.perf_counter()
    for k in range(200):
        sched.compute(xs[k], np.array([0.3 * math.cos(k / 50), 0.3 * math.sin(k / 50), 0.2]))
    sched_us = (time.perf_counter() - t0) / 200 * 1e6
    return {
        "lqr_compute_us": math_us,
        "lqr_scheduled_compute_us": sched_us,
        "lqr_controller_update_us": bench_controller_update(steps),
    }


def bench_controller_update(steps: int = 2000) -> float:
    """Mean cost [µs] of one periodic update of :class:`LqrControllerSystem`, measured through
    Drake's ``Simulator`` on a diagram of the controller with constant inputs (includes the
    event dispatch and the input evaluation)."""
    builder = DiagramBuilder()
    dut = builder.AddSystem(LqrControllerSystem())
    eq = hover_equilibrium(dut.controller.params)
    ref = np.concatenate([eq.state((0.0, 0.0, 1.0)), eq.u, np.zeros(3)])
    state = builder.AddSystem(ConstantVectorSource(eq.state((0.01, 0.0, 1.0))))
    reference = builder.AddSystem(ConstantVectorSource(ref))
    builder.Connect(state.get_output_port(), dut.get_state_input_port())
    builder.Connect(reference.get_output_port(), dut.get_reference_input_port())
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    simulator.AdvanceTo(10 * dut.sample_time)
    t0 = time.perf_counter()
    simulator.AdvanceTo((10 + steps) * dut.sample_time)
    return (time.perf_counter() - t0) / steps * 1e6


def bench_multibody(params: TiltrotorParams | None = None, quick: bool = False, repeats: int = 7, calls: int = 500,
          duration: float = 10.0, accuracy: float = 1e-6, max_step: float = 0.012) -> dict[str, float]:
    """Cost of the twin's derivative and real-time factors of both plants (a flat dict of numbers).

    ``quick`` shortens everything (3 repeats of 100 calls, 2 s simulations) for smoke tests.
    Returns, for ``multibody`` (the twin) and ``euler_lagrange`` (``TiltrotorPlant``):

    * ``*_derivative_us``: median over ``repeats`` of the mean cost of ``calls`` calls of
      ``SetContinuousState`` (a new state near hover, so caches hide nothing) followed by
      ``CalcTimeDerivatives`` [µs]; ``multibody_plant_only_derivative_us`` is the same for
      the bare MultibodyPlant inside the twin (no propellers, no force converter);
    * ``*_real_time_factor``: simulated / wall time of a ``duration`` s open-loop
      simulation from a slightly perturbed hover at u*, default integrator (RK3) at
      ``accuracy`` with steps ≤ ``max_step`` [s] (the controllers' sample time), and
      ``*_derivative_evaluations`` it took;
    * ``derivative_speedup``: Euler–Lagrange cost / twin cost, and the ``settings_*`` used.
    """
    params = params if params is not None else TiltrotorParams()
    if quick:
        repeats, calls, duration = min(repeats, 3), min(calls, 100), min(duration, 2.0)
    eq = hover_equilibrium(params)
    rng = np.random.default_rng(0)
    x_hover = eq.state((0.0, 0.0, 1.0))
    states = [x_hover + np.concatenate([np.zeros(3), rng.uniform(-0.05, 0.05, 7), rng.uniform(-0.1, 0.1, 10)])
              for _ in range(8)]
    x0 = x_hover.copy()
    x0[3:10] += 1e-3
    twin = TiltrotorMultibodyPlant(params)
    el = TiltrotorPlant(params)
    coords = twin.coordinates

    results: dict[str, float] = {}
    for name, system, to_state in (
        ("multibody", twin, lambda x: DissertationToMultibodyState(x, coords)),
        ("euler_lagrange", el, lambda x: np.asarray(x, dtype=float)),
    ):
        context = system.CreateDefaultContext()
        system.GetInputPort("control").FixValue(context, eq.u)
        results[f"{name}_derivative_us"] = _time_derivatives_us(
            system, context, [to_state(x) for x in states], repeats, calls
        )
        rtf, evaluations = _real_time_factor(system, to_state(x0), eq.u, duration, accuracy, max_step)
        results[f"{name}_real_time_factor"] = rtf
        results[f"{name}_derivative_evaluations"] = float(evaluations)
    plant = twin.get_multibody_plant()
    plant_context = plant.CreateDefaultContext()
    plant.get_actuation_input_port().FixValue(plant_context, eq.u[2:])
    results["multibody_plant_only_derivative_us"] = _time_derivatives_us(
        plant, plant_context, [DissertationToMultibodyState(x, coords) for x in states], repeats, calls
    )
    results["derivative_speedup"] = results["euler_lagrange_derivative_us"] / results["multibody_derivative_us"]
    results.update({
        "settings_repeats": float(repeats), "settings_calls": float(calls), "settings_duration_s": duration,
        "settings_rk3_accuracy": accuracy, "settings_max_step_s": max_step,
    })
    return results


def _time_derivatives_us(system, context, states: list[NDArray[np.float64]], repeats: int, calls: int) -> float:
    """Median over ``repeats`` of the mean cost of SetContinuousState + CalcTimeDerivatives [µs]."""
    derivatives = system.AllocateTimeDerivatives()
    for x in states:  # warm up (numba, caches)
        context.SetContinuousState(x)
        system.CalcTimeDerivatives(context, derivatives)
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        for k in range(calls):
            context.SetContinuousState(states[k % len(states)])  # a new state defeats the caches
            system.CalcTimeDerivatives(context, derivatives)
        samples.append((time.perf_counter() - start) / calls * 1e6)
    return statistics.median(samples)


def _real_time_factor(system, x0: NDArray[np.float64], u: NDArray[np.float64], duration: float,
                      accuracy: float, max_step: float) -> tuple[float, int]:
    simulator = Simulator(system)
    context = simulator.get_mutable_context()
    context.SetContinuousState(x0)
    system.GetInputPort("control").FixValue(context, u)
    integrator = simulator.get_mutable_integrator()
    integrator.set_target_accuracy(accuracy)
    integrator.set_maximum_step_size(max_step)
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(duration)
    wall = time.perf_counter() - start
    return duration / wall, integrator.get_num_derivative_evaluations()


def bench_terminal_cost(quick: bool = False, full: bool = False) -> dict[str, float]:
    """Solve times per backend [s] and cache-hit time [s] for both default designs (flat floats).

    The structured cvxopt backend solves both models afresh (not from the cache, ≈ 15–20 s
    each) unless ``quick``, which times only the cache hits of the committed designs; with
    ``full`` the dense cvxopt backend is timed as well (≈ 1–2 min per model).
    """
    out: dict[str, float] = {}
    for kind in ModelKind:
        settings = TerminalCostSettings(kind=kind)
        if quick:
            t0 = time.perf_counter()
            hit = solve_terminal_cost(settings=settings, write_cache=False)
            out[f"{kind.value}_cache_hit_s"] = time.perf_counter() - t0
            out[f"{kind.value}_cache_hit"] = float(hit.from_cache is not None)
            continue
        r = solve_terminal_cost(settings=settings, use_cache=False, write_cache=False)
        out[f"{kind.value}_cvxopt_structured_s"] = r.solve_time_s
        out[f"{kind.value}_decrease_margin"] = r.verification.decrease_margin
        with tempfile.TemporaryDirectory() as tmp:
            old = os.environ.get(CACHE_ENV)
            os.environ[CACHE_ENV] = tmp
            try:
                r.key = design_key(TiltrotorParams(), default_weights(), settings)
                _save(cache_dir() / cache_filename(settings, r.key), r)
                t0 = time.perf_counter()
                hit = solve_terminal_cost(settings=settings)
                out[f"{kind.value}_cache_hit_s"] = time.perf_counter() - t0
                out[f"{kind.value}_cache_hit"] = float(hit.from_cache is not None)
            finally:
                if old is None:
                    os.environ.pop(CACHE_ENV, None)
                else:
                    os.environ[CACHE_ENV] = old
        if full:
            dense = solve_terminal_cost(
                settings=TerminalCostSettings(kind=kind, backend=SdpBackend.CVXOPT_DENSE), use_cache=False, write_cache=False
            )
            out[f"{kind.value}_cvxopt_dense_s"] = dense.solve_time_s
    return out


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


#: Sweep throughput target of issue 14: 3 × the 121 NI-SSMPC 20 s cases per minute on 2 workers.
SWEEP_TARGET_CASES_PER_MIN = 3 * 121.0
#: Wall-time target of issue 14 for ``tiltrotor reproduce --jobs 2 --qp-solver daqp`` [s].
REPRODUCE_TARGET_S = 10.0


def bench_reproduce(quick: bool = False, repeats: int | None = None) -> dict[str, float]:
    """Wall time [s] of ``tiltrotor reproduce --jobs 2 --qp-solver daqp`` as a user runs it: a new process, from
    its start to its exit (imports, the 16 runs of 100 s, the 23 figures, the report), median of ``repeats``.

    Also the protocol's own count (``reproduce_protocol_s``: from after its imports to the report) and how many runs
    completed. ``repeats``: 3 (``quick``: 1). ``quick``: 12 runs of 5 s, no diagnostics (no target).
    """
    repeats = repeats if repeats is not None else (1 if quick else 3)
    extra = ["--duration", "5", "--no-diagnostics"] if quick else []
    walls, inner, runs, failed, figures = [], [], 0, 0, 0
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            cmd = [sys.executable, "-m", "tiltrotor_drake.cli", "reproduce", "--jobs", "2", "--qp-solver", "daqp",
                   "--out", tmp, "--no-progress", *extra]
            t0 = time.perf_counter()
            done = subprocess.run(cmd, capture_output=True, text=True)
            walls.append(time.perf_counter() - t0)
            if done.returncode not in (0, 1):
                raise RuntimeError(f"reproduce exited with {done.returncode}: {done.stderr.strip()[-400:]}")
            found = re.search(r"(\d+) runs in ([0-9.]+) s \((\d+) failed\)", done.stdout)
            if found:
                runs, failed = int(found.group(1)), int(found.group(3))
                inner.append(float(found.group(2)))
            figures = len(list(pathlib.Path(tmp, "figures").glob("*.png")))
    out = {"reproduce_wall_s": statistics.median(walls), "reproduce_protocol_s": statistics.median(inner) if inner
           else float("nan"), "reproduce_runs": float(runs), "reproduce_failed": float(failed),
           "reproduce_figures": float(figures), "reproduce_repeats": float(repeats)}
    if not quick:
        out["reproduce_target_s"] = REPRODUCE_TARGET_S
    return out


def targets(section: str, values: dict) -> dict[str, tuple[str, float]]:
    """Issue-14 targets of a section's figures: key → ("<=" or ">=", target value)."""
    out: dict[str, tuple[str, float]] = {}
    if section == "mpc":
        for kind in ("incremental", "nonincremental"):
            key = f"mpc_step_{kind}_daqp"
            out[f"{key}_ratio_to_raw_daqp"] = ("<=", MPC_STEP_RATIO_TARGET)
            out[f"{key}_constrained_ratio_to_raw_daqp"] = ("<=", MPC_STEP_RATIO_TARGET)
            out[f"{key}_p95_us"] = ("<=", MPC_STEP_P95_TARGET_US)
        if "closed_loop_nonincremental_daqp_target_s" in values:
            out["closed_loop_nonincremental_daqp_wall_s"] = ("<=", values["closed_loop_nonincremental_daqp_target_s"])
    if section == "sweep":
        out["sweep_2_workers_cases_per_min"] = (">=", SWEEP_TARGET_CASES_PER_MIN)
    if section == "reproduce" and "reproduce_target_s" in values:
        out["reproduce_wall_s"] = ("<=", values["reproduce_target_s"])
    return out


def format_results(results: dict[str, dict]) -> str:
    """The text ``tiltrotor bench`` prints: every figure, and beside a target the target and the ratio."""
    lines = []
    for section, values in results.items():
        lines.append(f"[{section}]")
        goals = targets(section, values)
        for key, value in values.items():
            shown = f"{value:.4g}" if isinstance(value, float) else str(value)
            if key in goals and isinstance(value, float):
                sense, goal = goals[key]
                met = value <= goal if sense == "<=" else value >= goal
                shown += f"   (target {sense} {goal:.4g}: ratio {value / goal:.2f}, {'met' if met else 'NOT met'})"
            lines.append(f"  {key:48s} {shown}")
    return "\n".join(lines)


#: (section name, "module:function") run by ``tiltrotor bench``; each returns a dict.
SECTIONS: tuple[tuple[str, str], ...] = (
    ("plant", "tiltrotor_drake.bench:bench_plant"),
    ("multibody", "tiltrotor_drake.bench:bench_multibody"),
    ("terminal_cost", "tiltrotor_drake.bench:bench_terminal_cost"),
    ("lqr", "tiltrotor_drake.bench:bench_lqr"),
    ("mpc", "tiltrotor_drake.bench:bench_mpc"),
    ("sweep", "tiltrotor_drake.bench:bench_sweep"),
    ("reproduce", "tiltrotor_drake.bench:bench_reproduce"),
)


def section_names() -> list[str]:
    """The names ``tiltrotor bench --section`` accepts."""
    return [name for name, _ in SECTIONS]


def run_benchmarks(sections: list[str] | None = None, quick: bool = False, progress: bool = False) -> dict[str, dict]:
    """Run the named sections (all by default); a section that cannot run reports why.

    An unknown section name is a ``ValueError`` listing the known ones. ``progress``
    prints one line per section on stderr as it starts and finishes.
    """
    unknown = [s for s in sections or [] if s not in section_names()]
    if unknown:
        raise ValueError(f"unknown bench section(s) {', '.join(unknown)} (choose from: {', '.join(section_names())})")
    chosen = [(name, target) for name, target in SECTIONS if not sections or name in sections]
    results: dict[str, dict] = {}
    for k, (name, target) in enumerate(chosen, start=1):
        if progress:
            print(f"bench [{k}/{len(chosen)}] {name} ...", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        results[name] = _run_section(target, quick)
        if progress:
            print(f"bench [{k}/{len(chosen)}] {name} done in {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
    return results


def _run_section(target: str, quick: bool) -> dict:
    module_name, func_name = target.split(":")
    try:
        func = getattr(importlib.import_module(module_name), func_name)
    except (ImportError, AttributeError) as err:
        return {"skipped": f"not available: {err}"}
    try:
        return func(quick=quick)
    except TypeError:
        return func()
    except Exception as err:  # a broken section must not hide the others
        return {"error": f"{type(err).__name__}: {err}"}
