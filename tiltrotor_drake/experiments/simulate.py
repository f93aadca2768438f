"""Run a scenario: build its closed-loop Diagram, simulate, and return Results (DataFrame + metrics).

``run_scenario(scenario)`` never hangs on a diverging run: a monitor stops the
simulation when the state leaves a generous envelope, turns non-finite, or the
wall-clock limit passes, and the Results say why (``status`` and ``reason``).
"""

from __future__ import annotations

import json
import math
import pathlib
import sys
import time
import warnings
from dataclasses import dataclass, field
from typing import Any

import pandas as pd
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from tqdm import tqdm

from tiltrotor_drake.errors import ArgumentParser, UsageError, nonnegative_float, positive_or_inf
from tiltrotor_drake.experiments.diagram_config import closed_loop_config
from tiltrotor_drake.experiments.metrics import InputBounds, cable_slack_warning, compute_metrics
from tiltrotor_drake.experiments.outputs import TIME_SERIES_PARQUET, RunOutput
from tiltrotor_drake.experiments.scenarios import Scenario, load_scenario
from tiltrotor_drake.model.cable import run_cable_tension
from tiltrotor_drake.model.params import COORDINATE_NAMES, INPUT_NAMES, STATE_NAMES
from tiltrotor_drake.systems.closed_loop import ClosedLoop, MakeClosedLoopDiagram, SetInitialConditions
from tiltrotor_drake.systems.config import ClosedLoopConfig

#: The run stops as "diverged" when a position leaves ±DIVERGED_POSITION_M of the reference
#: or an angle exceeds DIVERGED_ANGLE_RAD: far outside anything the controllers can recover.
DIVERGED_POSITION_M = 25.0
DIVERGED_ANGLE_RAD = 2.5
#: Simulated time between two checks of the divergence monitor [s] (rounded to a whole number of
#: controller samples: the run advances in chunks that end on sample times and checks after each).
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
        self.frame.to_parquet(paths["parquet"], **TIME_SERIES_PARQUET)
        summary = {"status": self.status, "reason": self.reason, "wall_time_s": self.wall_time,
                   "simulated_time_s": self.simulated_time, "real_time_factor": self.real_time_factor,
                   "metrics": self.metrics}
        loop = self.closed_loop
        if loop is not None and loop.terminal_cost is not None:  # the MPC's terminal cost: its box, where it came from
            summary["terminal_cost"] = loop.terminal_cost
        paths["metrics"].write_text(json.dumps(summary, indent=2, default=float))
        paths["scenario"].write_text(self.scenario.to_yaml())
        if figures and len(self.frame) > 1:
            from tiltrotor_drake.experiments.plotting import save_run_figures  # matplotlib: heavy, figures optional

            for i, p in enumerate(save_run_figures({self.scenario.name: self.frame}, out)):
                paths[f"figure_{i}"] = p
        return paths


class WallTimeLimitWarning(RuntimeWarning):
    """The run is predicted to reach its wall-clock limit before its planned duration."""


class CableSlackWarning(RuntimeWarning):
    """The rod's force along the load's cable reached zero or below: a real cable would go slack."""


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
    realtime_rate: float = 0.0,
    live_controls: bool = False,
) -> Results:
    """Build the closed-loop diagram of ``scenario``, simulate ``scenario.duration`` s and collect Results.

    ``meshcat``: show the run live (the vehicle, reference path, load trail and the MPC's
    predicted horizon); ``record``: with ``meshcat``, also save a self-contained HTML
    animation at this path (``Results.extras["recording"]``). ``wall_time_limit`` [s]
    (default: ``scenario.wall_time_limit``) stops the run with status ``timeout``; a
    :class:`WallTimeLimitWarning` says early on when the measured real-time factor
    predicts that the run will not finish within it. ``realtime_rate``: with ``meshcat``, pace the
    simulation at this multiple of real time (0: as fast as possible; a run slower than
    real time is not slowed further).

    The divergence and wall-clock checks run between chunks of ``AdvanceTo`` that end on controller
    sample times (and on the initial state); the Simulator itself has no monitor, so advancing
    ``Results.extras["simulator"]`` further runs without them.

    ``live_controls`` (with ``meshcat``): sliders in the Meshcat controls panel push the
    vehicle and turn the reference heading (see
    :class:`~tiltrotor_drake.systems.meshcat_scene.LiveControls`), a button pauses and
    resumes (space), another stops the recording and saves it (to ``record``, or
    a new temporary directory; the path is printed) or starts a new one (R). The
    run is recorded from the start so that it can be replayed (``Results.extras["scene"]``).
    """
    scenario.validate()
    if not (math.isfinite(realtime_rate) and realtime_rate >= 0.0):
        raise ValueError(f"realtime_rate must be >= 0 (0: as fast as possible), got {realtime_rate}")
    if wall_time_limit is None:
        wall_time_limit = scenario.wall_time_limit
    live_controls = live_controls and meshcat is not None
    config = closed_loop_config(scenario)
    loop = MakeClosedLoopDiagram(config, meshcat=meshcat, live_controls=live_controls)
    simulator = _make_simulator(scenario, config, loop, realtime_rate if meshcat is not None else 0.0)
    root = simulator.get_mutable_context()
    stop = {"status": "ok", "reason": ""}
    t_start = time.perf_counter()
    # The divergence monitor runs between chunks of AdvanceTo that end on the controller's sample times
    # (k·n·t_s, n·t_s ≈ MONITOR_PERIOD_S, computed as Drake computes its periodic event times): the
    # integrator stops there anyway, so the chunks change no step, and no Python monitor runs after
    # every integrator step (one call per step cost ~3 % of a run, measured). Its thresholds are far
    # outside anything recoverable, and the plant's NaN guard stops a blow-up at once.
    monitor = _Monitor(loop.plant.GetMyContextFromRoot(root), loop.plant, loop.trajectory, loop.reference.grid, stop,
                       t_start, wall_time_limit)
    scene = loop.scene
    buttons = _LiveButtons(meshcat, scene, scenario, record) if live_controls and scene is not None else None
    run = _ChunkedRun(scenario, simulator, monitor, buttons, _start_recording(scene, record, buttons, realtime_rate))
    simulator.Initialize()
    bar = _progress_bar(scenario) if progress else None
    try:
        run.advance(bar, _EarlyWarning(scenario.duration, t_start, wall_time_limit))
    except Exception as err:  # the plant's NaN guard, a solver error…: the run failed, say why
        stop.update(status="failed", reason=f"{type(err).__name__}: {str(err).splitlines()[0]}")
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - t_start
    extras = _close_live_run(loop, simulator, buttons, run.recording, record, root)
    frame = loop.frame(root)
    _add_cable_tension(frame, config)
    metrics = compute_metrics(frame, input_bounds(scenario)) if len(frame) > 1 else {}
    return Results(scenario, frame, metrics, stop["status"], stop["reason"], wall, root.get_time(), extras=extras)


def _add_cable_tension(frame: pd.DataFrame, config: ClosedLoopConfig) -> None:
    """The ``cable_tension`` column [N] of ``frame``: the rod's force along the cable from the logged state, applied
    input and disturbance (the simulated plant's derivative at each sample), and a :class:`CableSlackWarning`
    when it reaches zero or below."""
    if not len(frame):
        return
    disturbance = [f"F_{c}" for c in COORDINATE_NAMES]
    f_ext = frame[disturbance].to_numpy() if disturbance[0] in frame else None
    frame["cable_tension"] = run_cable_tension(config.plant.params, frame[list(STATE_NAMES)].to_numpy(),
                                               frame[list(INPUT_NAMES)].to_numpy(), f_ext)
    message = cable_slack_warning(frame)
    if message is not None:
        warnings.warn(CableSlackWarning(message), stacklevel=3)  # the caller of run_scenario


def _make_simulator(scenario: Scenario, config: ClosedLoopConfig, loop: ClosedLoop, realtime_rate: float) -> Simulator:
    """The Simulator of ``loop``: the scenario's integrator, paced at ``realtime_rate`` (0: as fast as
    possible), the plant at the initial state."""
    simulator = Simulator(loop.diagram)
    configure_integrator(simulator, scenario)
    if realtime_rate > 0.0:
        simulator.set_target_realtime_rate(realtime_rate)
    SetInitialConditions(config, loop, simulator.get_mutable_context())
    return simulator


def _start_recording(scene, record, buttons: _LiveButtons | None, realtime_rate: float) -> bool:
    """Start recording the Meshcat scene when the run is saved (``record``) or live; whether it records."""
    recording = scene is not None and (record is not None or buttons is not None)
    if recording:
        scene.StartRecording(live=buttons is not None or realtime_rate > 0.0)
    return recording


def _progress_bar(scenario: Scenario) -> tqdm:
    return tqdm(total=scenario.duration, unit="sim-s", desc=scenario.name, file=sys.stderr,
                bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} s [{elapsed}<{remaining}]")


class _ChunkedRun:
    """The simulation of :func:`run_scenario` in chunks of AdvanceTo that end on controller sample times,
    with the monitor and the live buttons between chunks; ``recording`` says whether the scene records."""

    def __init__(self, scenario: Scenario, simulator: Simulator, monitor: _Monitor, buttons: _LiveButtons | None,
                 recording: bool) -> None:
        self.duration, self.ts = scenario.duration, scenario.controller.sample_time
        self.simulator, self.root = simulator, simulator.get_mutable_context()
        self.monitor, self.buttons, self.recording = monitor, buttons, recording

    def advance(self, bar: tqdm | None, warning: _EarlyWarning) -> None:
        """Run to the duration, or until the monitor or a termination condition stops the run."""
        root, duration, ts = self.root, self.duration, self.ts
        per_chunk = max(1, round(MONITOR_PERIOD_S / ts))  # samples per chunk; buttons answer within one
        t, k = 0.0, 0
        self.monitor(root)  # the initial state too
        while t < duration - 1e-12 and self.monitor.stop["status"] == "ok":
            if self.buttons is not None:
                self.recording = self.buttons.Poll(self.simulator, root, self.recording)
            k += per_chunk
            t = float(k) * ts
            if t > duration - 1e-12:  # the last chunk ends on the duration, not an ulp short of it
                t = duration
            status = self.simulator.AdvanceTo(t)
            if bar is not None:
                bar.update(root.get_time() - bar.n)
            if status.reason() == status.ReturnReason.kReachedTerminationCondition or not self.monitor(root):
                break
            warning(t)


class _EarlyWarning:
    """Warns once (:class:`WallTimeLimitWarning`) when the measured real-time factor predicts that the run
    will not finish within its wall-clock limit.

    The factor is measured from the end of the first chunk: that chunk carries the one-time costs (kernels
    loaded or compiled on the first sample), which must not be extrapolated over the whole run.
    """

    def __init__(self, duration: float, t_start: float, wall_time_limit: float) -> None:
        self.duration, self.t_start, self.wall_time_limit = duration, t_start, wall_time_limit
        self.rate_start: tuple[float, float] | None = None
        self.warned = not math.isfinite(wall_time_limit)

    def __call__(self, t: float) -> None:
        """After the chunk that ends at simulated time ``t``."""
        now = time.perf_counter()
        if self.rate_start is None:
            self.rate_start = (now, t)
            return
        elapsed, flown = now - self.rate_start[0], t - self.rate_start[1]
        if self.warned or not (elapsed > 2.0 or t >= 0.05 * self.duration):
            return
        self.warned = True
        planned = (now - self.t_start) + elapsed / flown * (self.duration - t)
        if planned > self.wall_time_limit:
            warnings.warn(WallTimeLimitWarning(
                f"at the measured real-time factor ({flown / max(elapsed, 1e-9):.2g}) the {self.duration:g} s run "
                f"needs about {planned:.2g} s of wall-clock time, more than wall_time_limit = "
                f"{self.wall_time_limit:g} s: it will stop early with status 'timeout' (raise --wall-time-limit)"),
                stacklevel=4)  # the caller of run_scenario


def _close_live_run(loop: ClosedLoop, simulator: Simulator, buttons: _LiveButtons | None, recording: bool,
                    record, root) -> dict[str, Any]:
    """Save or stop the recording, remove the live buttons and sliders; the Results' extras."""
    scene = loop.scene
    extras: dict[str, Any] = {"closed_loop": loop, "diagram": loop.diagram, "simulator": simulator, "scene": scene}
    if recording and record is not None:
        extras["recording"] = scene.SaveRecording(record, root)
    elif recording:
        scene.visualizer.StopRecording()
    if buttons is not None:
        extras["saved_recordings"] = buttons.saved
        buttons.Remove()
    if loop.live_controls is not None:
        loop.live_controls.Remove()
    return extras


class _Monitor:
    """The divergence and wall-clock checks of :func:`run_scenario`, called between its chunks of
    AdvanceTo: False (and ``stop`` says why) when the run must stop. The reference position is read
    from the reference source's grid on sample times (``grid``, or None: evaluated)."""

    def __init__(self, plant_context, plant, reference, grid, stop: dict, t_start: float,
                 wall_time_limit: float) -> None:
        self.plant_context, self.reference, self.grid, self.stop = plant_context, reference, grid, stop
        self.t_start, self.wall_time_limit = t_start, wall_time_limit
        self.state_port = plant.get_state_output_port()

    def __call__(self, root) -> bool:
        stop, t = self.stop, root.get_time()
        x = self.state_port.Eval(self.plant_context)
        if not math.isfinite(float(x.sum())):
            stop.update(status="diverged", reason=f"non-finite state at t = {t:.3f} s")
            return False
        k = self.grid.index(t) if self.grid is not None else None  # the chunks end on the sample grid
        ref = self.grid.row(k)[0:3] if k is not None else self.reference.evaluate(t).position
        dev = max(abs(float(x[0] - ref[0])), abs(float(x[1] - ref[1])), abs(float(x[2] - ref[2])))
        if dev > DIVERGED_POSITION_M:
            stop.update(status="diverged", reason=f"position {dev:.1f} m from the reference at t = {t:.3f} s")
            return False
        ang = max(abs(float(x[i])) for i in _MONITORED_ANGLES)
        if ang > DIVERGED_ANGLE_RAD:
            stop.update(status="diverged", reason=f"angle {ang:.2f} rad at t = {t:.3f} s")
            return False
        if time.perf_counter() - self.t_start > self.wall_time_limit:
            stop.update(status="timeout", reason=f"wall-clock limit {self.wall_time_limit:g} s reached at t = {t:.3f} s")
            return False
        return True


class _LiveButtons:
    """The pause and record buttons of a live run (polled between short AdvanceTo steps)."""

    def __init__(self, meshcat, scene, scenario: Scenario, record) -> None:
        from tiltrotor_drake.systems.meshcat_scene import PAUSE_BUTTON, RECORD_BUTTON  # Meshcat only

        self.meshcat, self.scene = meshcat, scene
        self.pause, self.record = PAUSE_BUTTON, RECORD_BUTTON
        self.record_path, self.name = record, scenario.name
        self.saved: list[pathlib.Path] = []
        meshcat.AddButton(self.pause, "Space")
        meshcat.AddButton(self.record, "KeyR")
        self._clicks = {self.pause: 0, self.record: 0}

    def _new_clicks(self, name: str) -> int:
        clicks = self.meshcat.GetButtonClicks(name)
        new, self._clicks[name] = clicks - self._clicks[name], clicks
        return new

    def Poll(self, simulator, root, recording: bool) -> bool:
        """Handle clicks since the last call; return whether a recording is running."""
        if self._new_clicks(self.record) % 2:
            if recording:
                if self.record_path is None:  # nothing is written into the working directory unasked
                    import tempfile

                    self.record_path = pathlib.Path(tempfile.mkdtemp(prefix="tiltrotor_recording_")) / f"{self.name}.html"
                base = pathlib.Path(self.record_path)
                path = base if not self.saved else base.with_stem(f"{base.stem}_{len(self.saved)}")
                self.saved.append(self.scene.SaveRecording(path, root))
                print(f"saved the recording to {path}", file=sys.stderr)
                recording = False
            else:
                self.scene.visualizer.DeleteRecording()
                self.scene.StartRecording(live=True)
                print(f"recording from t = {root.get_time():.1f} s", file=sys.stderr)
                recording = True
        if self._new_clicks(self.pause) % 2:
            print(f"paused at t = {root.get_time():.1f} s (click the pause button again to resume)", file=sys.stderr)
            while not self._new_clicks(self.pause) % 2:
                time.sleep(0.05)
            simulator.ResetStatistics()  # real-time pacing restarts from now, no catching up
        return recording

    def Remove(self) -> None:
        for name in (self.pause, self.record):
            if name in self.meshcat.GetButtonNames():
                self.meshcat.DeleteButton(name)


def _keep_viewer_open(meshcat, scene) -> None:
    """After a live run: keep the Meshcat server up, replay the recording on request, until Ctrl-C."""
    from tiltrotor_drake.systems.meshcat_scene import REPLAY_BUTTON

    can_replay = scene is not None and scene.has_recording
    if can_replay:
        meshcat.AddButton(REPLAY_BUTTON, "KeyP")
        clicks = meshcat.GetButtonClicks(REPLAY_BUTTON)
    how = f"click '{REPLAY_BUTTON}' in the controls panel (or press P) to replay the run; " if can_replay else ""
    print(f"Meshcat stays open at {meshcat.web_url()}: {how}Ctrl-C to quit", file=sys.stderr, flush=True)
    try:
        while True:
            time.sleep(0.1)
            if can_replay and meshcat.GetButtonClicks(REPLAY_BUTTON) != clicks:
                clicks = meshcat.GetButtonClicks(REPLAY_BUTTON)
                scene.visualizer.PublishRecording()
    except KeyboardInterrupt:
        print("", file=sys.stderr)


def cli_main(argv: list[str] | None = None) -> int:
    """tiltrotor run SCENARIO [--out DIR] [--overwrite] [--meshcat] [--record] [--realtime-rate R] [--set KEY=VALUE].

    Every input is checked before the run starts; a bad one raises a one-line
    :class:`~tiltrotor_drake.errors.ConfigError` (``tiltrotor`` prints it, exit status 2).
    """
    args = _run_parser().parse_args(argv)
    scenario = _scenario_of(args)
    out = RunOutput(args.out, overwrite=args.overwrite) if args.out else None
    try:
        meshcat = _start_meshcat(args)
        live = args.meshcat and meshcat is not None
        results = run_scenario(scenario, meshcat=meshcat, **_run_options(args, out, meshcat, live))
        _print_summary(scenario, results)
        if out is not None:
            _write_run(results, out, scenario, args.out)
            out = None
    finally:
        if out is not None:
            out.discard()
    for path in results.extras.get("saved_recordings", []):
        print(f"  recording saved with the record button: {path}")
    if live and not args.no_wait:
        _keep_viewer_open(meshcat, results.extras.get("scene"))
    return 0 if results.status == "ok" else 1


def _run_options(args, out: RunOutput | None, meshcat, live: bool) -> dict[str, Any]:
    """The keyword arguments of :func:`run_scenario` for ``tiltrotor run``'s arguments: the progress bar, the
    recording (into ``out``'s staging folder, with a Meshcat), the pace (real time by default when live)
    and the live controls."""
    rate = args.realtime_rate if args.realtime_rate is not None else (1.0 if args.meshcat else 0.0)
    record = out.staging / "meshcat.html" if out is not None and args.record and meshcat is not None else None
    return {"progress": not args.no_progress, "record": record, "realtime_rate": rate if live else 0.0,
            "live_controls": live and not args.no_controls}


def _run_parser() -> ArgumentParser:
    """The arguments of ``tiltrotor run``."""
    parser = ArgumentParser(
        prog="tiltrotor run",
        description="Run one closed-loop scenario. SCENARIO is the name of an embedded scenario "
                    "(tiltrotor list) or the path to a scenario YAML file.",
    )
    parser.add_argument("scenario", help="scenario name (see tiltrotor list) or path to a scenario YAML file")
    parser.add_argument("--out", default=None,
                        help="write the time series (CSV, Parquet), metrics.json and PNG figures to this directory "
                             "(default: write nothing); it ends up holding exactly this run's files")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace --out even if it is a non-empty folder that is not a run's output")
    parser.add_argument("--meshcat", action="store_true",
                        help="show the run live in Meshcat (the URL is printed), in real time, with sliders that push "
                             "the vehicle and turn the reference heading and buttons to pause and to record; the viewer "
                             "stays open after the run until Ctrl-C")
    parser.add_argument("--record", action="store_true",
                        help="save the run as a self-contained Meshcat HTML animation, DIR/meshcat.html (needs --out)")
    parser.add_argument("--realtime-rate", type=nonnegative_float, default=None, metavar="R",
                        help="pace the simulation at R times real time; 0 runs as fast as possible "
                             "(default: 1 with --meshcat, 0 otherwise)")
    parser.add_argument("--camera", choices=["fixed", "chase"], default=None,
                        help="Meshcat camera: fixed looks at the whole reference path, chase follows the vehicle "
                             "(default: the scenario's visualization.camera)")
    parser.add_argument("--no-controls", action="store_true",
                        help="with --meshcat, add no sliders or buttons to the Meshcat controls panel")
    parser.add_argument("--no-wait", action="store_true",
                        help="with --meshcat, exit when the run ends instead of keeping the viewer open")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scenario field, e.g. --set controller.horizon=8 (repeatable)")
    parser.add_argument("--wall-time-limit", type=positive_or_inf, default=None, metavar="S",
                        help="stop the run after S s of wall-clock time (default: the scenario's wall_time_limit)")
    parser.add_argument("--no-progress", action="store_true", help="do not show the progress bar")
    return parser


def _scenario_of(args) -> Scenario:
    """The scenario of ``tiltrotor run``'s arguments (its overrides, camera and wall-clock limit applied);
    raises when the arguments do not go together."""
    overrides = list(args.overrides) + ([f"visualization.camera={args.camera}"] if args.camera else [])
    scenario = load_scenario(args.scenario, overrides)
    if args.wall_time_limit is not None:
        scenario.wall_time_limit = args.wall_time_limit
    if args.record and not args.out:
        raise UsageError("--record needs --out DIR")
    return scenario


def _start_meshcat(args):
    """A Meshcat for ``--meshcat`` or ``--record`` (None without them, or where Meshcat is not available)."""
    if not (args.meshcat or args.record):
        return None
    from tiltrotor_drake.systems.meshcat_scene import StartMeshcatIfAvailable

    meshcat = StartMeshcatIfAvailable(quiet=not args.meshcat)  # --record alone: no viewer to point at
    if meshcat is None:
        print("tiltrotor run: Meshcat is not available here (DRAKE_ALLOW_NETWORK?); running without it",
              file=sys.stderr)
    elif args.meshcat:
        print(f"Meshcat: open {meshcat.web_url()} in a browser", file=sys.stderr, flush=True)
    return meshcat


def _print_summary(scenario: Scenario, results: Results) -> None:
    """The run's status, timing and main metrics, two lines on stdout."""
    print(f"{scenario.name}: {results.status}{' (' + results.reason + ')' if results.reason else ''}; "
          f"{results.simulated_time:.1f} s simulated in {results.wall_time:.1f} s (RTF {results.real_time_factor:.1f})")
    keys = [f"mse_{c}" for c in ("x", "y", "z", "gamma_1", "gamma_2")] + [f"tv_{u}" for u in INPUT_NAMES]
    print("  " + "  ".join(f"{k}={results.metrics[k]:.4g}" for k in keys if k in results.metrics))
    loop = results.closed_loop
    if loop is not None and loop.terminal_cost is not None:
        tc = loop.terminal_cost
        box = ", ".join(f"[{lo:g}, {hi:g}]" for lo, hi in tc["acceleration_box"])
        print(f"  terminal cost over reference accelerations [{box}] m/s² ({tc['source']}; "
              f"solved in {tc['solve_time_s']:.1f} s)")


def _write_run(results: Results, out: RunOutput, scenario: Scenario, out_dir: str) -> None:
    """Write the run's files into ``out``'s staging folder and commit it to ``out_dir``."""
    paths = results.save(out.staging)
    if "recording" in results.extras:
        paths["html"] = results.extras["recording"]
    out.commit({"scenario": scenario.name, "status": results.status, "version": _version()})
    print(f"  wrote {len(paths)} files to {out_dir}")


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("tiltrotor_drake")
    except PackageNotFoundError:
        return "unknown"
