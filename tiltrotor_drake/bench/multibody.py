"""The multibody section: the MultibodyPlant twin's derivative and both plants' real-time factors."""

from __future__ import annotations

import statistics
import time

import numpy as np
from numpy.typing import NDArray
from pydrake.systems.analysis import Simulator

from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.systems.multibody import DissertationToMultibodyState, TiltrotorMultibodyPlant
from tiltrotor_drake.systems.plant import TiltrotorPlant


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
