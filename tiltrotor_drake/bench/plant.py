"""The plant section: the Euler–Lagrange plant's derivative, its open-loop real-time factor and the
cost floor of a Python plant inside a Drake diagram."""

from __future__ import annotations

import math
import time

import numpy as np
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from tiltrotor_drake.bench.timing import time_call
from tiltrotor_drake.model import _generated_model
from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.systems.plant import TiltrotorPlant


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
