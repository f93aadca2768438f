"""Benchmarks behind ``tiltrotor bench``: medians over repeats, reported, never asserted.

Each section is a function returning a flat dict of numbers; sections that live in
other modules are imported lazily so that ``tiltrotor bench`` reports what is
installed and says which sections it could not run.
"""

from __future__ import annotations

import importlib
import math
import statistics
import time
from collections.abc import Callable

import numpy as np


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


def bench_plant(quick: bool = False) -> dict[str, float]:
    """TiltrotorPlant: CalcTimeDerivatives cost and the real-time factor of a 10 s open-loop hover."""
    from pydrake.systems.analysis import Simulator

    from tiltrotor_drake import _generated_model
    from tiltrotor_drake.equilibrium import hover_equilibrium
    from tiltrotor_drake.params import TiltrotorParams
    from tiltrotor_drake.systems.plant import TiltrotorPlant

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
    return out


#: (section name, "module:function") run by ``tiltrotor bench``; each returns a dict.
SECTIONS: tuple[tuple[str, str], ...] = (
    ("plant", "tiltrotor_drake.bench:bench_plant"),
    ("multibody", "tiltrotor_drake.systems.multibody:bench"),
    ("terminal_cost", "tiltrotor_drake.terminal_cost:bench"),
    ("lqr", "tiltrotor_drake.control.lqr:bench"),
    ("mpc", "tiltrotor_drake.control.mpc:bench"),
    ("sweep", "tiltrotor_drake.sweep:bench"),
)


def run_benchmarks(sections: list[str] | None = None, quick: bool = False) -> dict[str, dict]:
    """Run the named sections (all by default); a section that cannot run reports why."""
    results: dict[str, dict] = {}
    for name, target in SECTIONS:
        if sections and name not in sections:
            continue
        module_name, func_name = target.split(":")
        try:
            func = getattr(importlib.import_module(module_name), func_name)
        except (ImportError, AttributeError) as err:
            results[name] = {"skipped": f"not available: {err}"}
            continue
        try:
            results[name] = func(quick=quick)
        except TypeError:
            results[name] = func()
        except Exception as err:  # a broken section must not hide the others
            results[name] = {"error": f"{type(err).__name__}: {err}"}
    return results
