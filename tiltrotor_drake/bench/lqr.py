"""The LQR section: the LQR math per step and the Drake controller's periodic update."""

from __future__ import annotations

import math
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from tiltrotor_drake.control.linearization import NX_AUGMENTED
from tiltrotor_drake.control.lqr import GainSchedule, LqrController, LqrSettings
from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.systems.controllers import LqrControllerSystem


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
