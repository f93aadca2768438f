"""Run a scenario: build its closed-loop Diagram, simulate, and return Results (DataFrame + metrics).

``run_scenario(scenario)`` never hangs on a diverging run: a monitor stops the
simulation when the state leaves a generous envelope, turns non-finite, or the
wall-clock limit passes, and the Results say why (``status`` and ``reason``).
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys
import time
from dataclasses import dataclass, field
from typing import Any

import pandas as pd
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import EventStatus
from tqdm import tqdm

from tiltrotor_drake.experiments.metrics import InputBounds, compute_metrics
from tiltrotor_drake.experiments.scenarios import Scenario, load_scenario
from tiltrotor_drake.model.params import INPUT_NAMES
from tiltrotor_drake.systems.closed_loop import ClosedLoop, MakeClosedLoopDiagram, SetInitialConditions
from tiltrotor_drake.systems.meshcat_scene import StartMeshcatIfAvailable

#: The run stops as "diverged" when a position leaves ±DIVERGED_POSITION_M of the reference
#: or an angle exceeds DIVERGED_ANGLE_RAD: far outside anything the controllers can recover.
DIVERGED_POSITION_M = 25.0
DIVERGED_ANGLE_RAD = 2.5
#: Simulated time between two checks of the divergence monitor [s].
MONITOR_PERIOD_S = 0.1
#: φ, θ, α_r, α_l, γ₁, γ₂ (ψ may wind up freely).
_MONITORED_ANGLES = (3, 4, 6, 7, 8, 9)


@dataclass
class Results:
    """A finished (or stopped) run.

    ``frame``: one row per logged sample, one column per named signal (see
    :mod:`tiltrotor_drake.experiments.metrics`); ``metrics``: flat dict of indices; ``status``:
    ``ok``, ``diverged``, ``timeout`` or ``failed``; ``reason``: why it stopped early.
    """

    scenario: Scenario
    frame: pd.DataFrame
    metrics: dict[str, float]
    status: str = "ok"
    reason: str = ""
    wall_time: float = 0.0
    simulated_time: float = 0.0
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def closed_loop(self) -> ClosedLoop | None:
        """The :class:`~tiltrotor_drake.systems.closed_loop.ClosedLoop` that ran (None for a loaded result)."""
        return self.extras.get("closed_loop")

    @property
    def real_time_factor(self) -> float:
        return self.simulated_time / self.wall_time if self.wall_time > 0 else math.inf

    def save(self, out_dir: str | pathlib.Path, figures: bool = True) -> dict[str, pathlib.Path]:
        """Write ``timeseries.csv``, ``timeseries.parquet``, ``metrics.json``, ``scenario.yaml`` (and PNG figures)."""
        out = pathlib.Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = {
            "csv": out / "timeseries.csv",
            "parquet": out / "timeseries.parquet",
            "metrics": out / "metrics.json",
            "scenario": out / "scenario.yaml",
        }
        self.frame.to_csv(paths["csv"], index=False)
        self.frame.to_parquet(paths["parquet"], index=False)
        summary = {"status": self.status, "reason": self.reason, "wall_time_s": self.wall_time,
                   "simulated_time_s": self.simulated_time, "real_time_factor": self.real_time_factor,
                   "metrics": self.metrics}
        paths["metrics"].write_text(json.dumps(summary, indent=2, default=float))
        paths["scenario"].write_text(self.scenario.to_yaml())
        if figures and len(self.frame) > 1:
            from tiltrotor_drake.experiments.plotting import save_run_figures  # matplotlib: heavy, figures optional

            for i, p in enumerate(save_run_figures({self.scenario.name: self.frame}, out)):
                paths[f"figure_{i}"] = p
        return paths


def input_bounds(scenario: Scenario) -> InputBounds:
    a = scenario.actuators
    return InputBounds(a.thrust_min, a.thrust_max, a.torque_max)


def configure_integrator(simulator: Simulator, scenario: Scenario) -> None:
    """Set ``simulator``'s integrator from ``scenario.plant`` (scheme, fixed step or accuracy)."""
    p = scenario.plant
    if p.integrator != "runge_kutta3" or p.fixed_step is not None:  # else keep the Simulator's own RK3
        ResetIntegratorFromFlags(simulator, p.integrator, p.fixed_step if p.fixed_step is not None else p.max_step)
    integrator = simulator.get_mutable_integrator()
    integrator.set_maximum_step_size(p.fixed_step if p.fixed_step is not None else p.max_step)
    if p.fixed_step is not None:
        integrator.set_fixed_step_mode(True)
    else:
        integrator.set_target_accuracy(p.accuracy)


def run_scenario(
    scenario: Scenario,
    meshcat=None,
    progress: bool = False,
    wall_time_limit: float | None = None,
    record: str | pathlib.Path | None = None,
) -> Results:
    """Build the closed-loop diagram of ``scenario``, simulate ``scenario.duration`` s and collect Results.

    ``meshcat``: show the run live (the vehicle, reference path, load trail and the MPC's
    predicted horizon); ``record``: with ``meshcat``, also save a self-contained HTML
    animation at this path (``Results.extras["recording"]``). ``wall_time_limit`` [s]
    stops the run with status ``timeout``.
    """
    scenario.validate()
    loop = MakeClosedLoopDiagram(scenario, meshcat=meshcat)
    diagram = loop.diagram
    simulator = Simulator(diagram)
    configure_integrator(simulator, scenario)
    root = simulator.get_mutable_context()
    SetInitialConditions(scenario, loop, root)
    plant = loop.plant
    reference = loop.trajectory
    stop = {"status": "ok", "reason": ""}
    t_start = time.perf_counter()

    # The monitor runs after every integrator step; its checks run every MONITOR_PERIOD_S of
    # simulated time (the thresholds are far outside anything recoverable, and the plant's
    # NaN guard stops a blow-up at once).
    next_check = [-math.inf]
    succeeded = EventStatus.Succeeded()
    state_port = plant.get_state_output_port()

    def monitor(context):
        t = context.get_time()
        if t < next_check[0]:
            return succeeded
        next_check[0] = t + MONITOR_PERIOD_S
        x = state_port.Eval(plant.GetMyContextFromRoot(context))
        if not math.isfinite(float(x.sum())):
            stop.update(status="diverged", reason=f"non-finite state at t = {t:.3f} s")
            return EventStatus.ReachedTermination(diagram, stop["reason"])
        ref = reference.evaluate(t).position
        dev = max(abs(float(x[0] - ref[0])), abs(float(x[1] - ref[1])), abs(float(x[2] - ref[2])))
        if dev > DIVERGED_POSITION_M:
            stop.update(status="diverged", reason=f"position {dev:.1f} m from the reference at t = {t:.3f} s")
            return EventStatus.ReachedTermination(diagram, stop["reason"])
        ang = max(abs(float(x[i])) for i in _MONITORED_ANGLES)
        if ang > DIVERGED_ANGLE_RAD:
            stop.update(status="diverged", reason=f"angle {ang:.2f} rad at t = {t:.3f} s")
            return EventStatus.ReachedTermination(diagram, stop["reason"])
        if wall_time_limit is not None and time.perf_counter() - t_start > wall_time_limit:
            stop.update(status="timeout", reason=f"wall-clock limit {wall_time_limit:g} s reached at t = {t:.3f} s")
            return EventStatus.ReachedTermination(diagram, stop["reason"])
        return succeeded

    simulator.set_monitor(monitor)
    scene = loop.scene
    if record is not None and scene is not None:
        scene.StartRecording()
    simulator.Initialize()
    bar = None
    if progress:
        bar = tqdm(total=scenario.duration, unit="sim-s", desc=scenario.name, file=sys.stderr,
                   bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} s [{elapsed}<{remaining}]")
    try:
        chunk = 1.0
        t = 0.0
        while t < scenario.duration - 1e-12 and stop["status"] == "ok":
            t = min(scenario.duration, t + chunk)
            status = simulator.AdvanceTo(t)
            if bar is not None:
                bar.update(root.get_time() - bar.n)
            if status.reason() == status.ReturnReason.kReachedTerminationCondition:
                break
    except Exception as err:  # the plant's NaN guard, a solver error…: the run failed, say why
        stop.update(status="failed", reason=f"{type(err).__name__}: {str(err).splitlines()[0]}")
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - t_start
    extras: dict[str, Any] = {"closed_loop": loop, "diagram": diagram, "simulator": simulator}
    if record is not None and scene is not None:
        extras["recording"] = scene.SaveRecording(record, root)
    frame = loop.frame(root)
    metrics = compute_metrics(frame, input_bounds(scenario)) if len(frame) > 1 else {}
    return Results(scenario, frame, metrics, stop["status"], stop["reason"], wall, root.get_time(), extras=extras)


def cli_main(argv: list[str] | None = None) -> int:
    """``tiltrotor run SCENARIO.yaml [--out DIR] [--meshcat] [--record] [--set k=v]``."""
    parser = argparse.ArgumentParser(prog="tiltrotor run", description="run one closed-loop scenario")
    parser.add_argument("scenario", help="scenario YAML (see diagrams/)")
    parser.add_argument("--out", default=None, help="output directory (default: nothing is written)")
    parser.add_argument("--meshcat", action="store_true", help="show the run in Meshcat")
    parser.add_argument("--record", action="store_true", help="save a self-contained Meshcat HTML animation in --out")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scenario field, e.g. --set controller.horizon=8")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario, args.overrides)
    except ValueError as err:
        print(f"tiltrotor run: {err}", file=sys.stderr)
        return 2
    if args.record and not args.out:
        print("tiltrotor run: --record needs --out DIR", file=sys.stderr)
        return 2
    meshcat = None
    if args.meshcat or args.record:
        meshcat = StartMeshcatIfAvailable()
        if meshcat is None:
            print("tiltrotor run: Meshcat is not available here (DRAKE_ALLOW_NETWORK?); running without it", file=sys.stderr)
    record = pathlib.Path(args.out) / "meshcat.html" if args.record and meshcat is not None else None
    results = run_scenario(scenario, meshcat=meshcat, progress=not args.no_progress, record=record)
    print(f"{scenario.name}: {results.status}{' (' + results.reason + ')' if results.reason else ''}; "
          f"{results.simulated_time:.1f} s simulated in {results.wall_time:.1f} s (RTF {results.real_time_factor:.1f})")
    keys = [f"mse_{c}" for c in ("x", "y", "z", "gamma_1", "gamma_2")] + [f"tv_{u}" for u in INPUT_NAMES]
    print("  " + "  ".join(f"{k}={results.metrics[k]:.4g}" for k in keys if k in results.metrics))
    if args.out:
        paths = results.save(args.out)
        if "recording" in results.extras:
            paths["html"] = results.extras["recording"]
        print(f"  wrote {len(paths)} files to {args.out}")
    return 0 if results.status == "ok" else 1
