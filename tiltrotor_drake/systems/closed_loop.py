"""``MakeClosedLoopDiagram(config)``: the Figure 7 loop as a Drake Diagram.

::

    reference ──► controller (LQR | I-SSMPC | NI-SSMPC, ZOH t_s) ──► saturation ──► plant
        ▲              ▲ state                                                     │ ▲
        │              └───────────────────────────────────────────────────────────┘ │
        time                                      disturbances (steps, gusts) ───────┘

Every system is named (``plant``, ``reference``, ``controller``, ``saturation``,
``disturbances``) and one vector logger (``logger``, behind the Multiplexer ``logged_signals``)
records the state, reference, applied and commanded inputs, disturbance and the controller's
per-step log at the logging period (the sensor loop adds its own loggers).
:func:`MakeClosedLoopDiagram` returns a typed :class:`ClosedLoop`; the nominal design
(equilibrium, error model, weights, MPC designs) is built once per configuration
(:class:`~tiltrotor_drake.control.design.NominalDesign`) and handed to every part.

The builder reads a :class:`~tiltrotor_drake.systems.config.ClosedLoopConfig`, one config per
part; a scenario file is mapped onto one by the experiments layer.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput, Multiplexer, Saturation, VectorLogSink

from tiltrotor_drake.control import mpc
from tiltrotor_drake.control.design import NominalDesign
from tiltrotor_drake.control.heading import ReferenceGovernor
from tiltrotor_drake.control.kinds import ControllerKind
from tiltrotor_drake.control.linearization import DEFAULT_ACCELERATION_BOX, default_weights
from tiltrotor_drake.control.lqr import LqrController, LqrDesignError, LqrSettings
from tiltrotor_drake.control.terminal_cost import TerminalCostError
from tiltrotor_drake.errors import DesignError
from tiltrotor_drake.model.equilibrium import Equilibrium
from tiltrotor_drake.model.params import COORDINATE_NAMES, INPUT_NAMES, STATE_NAMES
from tiltrotor_drake.model.reference_grid import ReferenceGrid
from tiltrotor_drake.model.trajectories import Trajectory
from tiltrotor_drake.systems.config import (
    ActuatorConfig,
    ClosedLoopConfig,
    ControllerSettings,
    DisturbanceConfig,
    InitialStateConfig,
    PlantConfig,
    PlantModel,
)
from tiltrotor_drake.systems.controllers import LqrControllerSystem
from tiltrotor_drake.systems.disturbances import DisturbanceSource
from tiltrotor_drake.systems.mpc_controller import MpcController
from tiltrotor_drake.systems.plant import TiltrotorPlant
from tiltrotor_drake.systems.reference import ReferenceSource
from tiltrotor_drake.systems.sensor_loop import AddSensorLoop, SensorLoop

if TYPE_CHECKING:
    from tiltrotor_drake.systems.meshcat_scene import LiveControls, MeshcatScene

#: Imported where used: the multibody twin and the Meshcat scene (pydrake.multibody and pydrake.geometry,
#: about 0.4 s) are not needed by a closed loop on the EL plant without Meshcat, e.g. a protocol worker's.
_SCENE = "tiltrotor_drake.systems.meshcat_scene"


#: Names of the ``reference`` logger's columns (layout of systems.reference).
REFERENCE_COLUMNS: list[str] = (
    [f"{n}_ref" for n in STATE_NAMES] + [f"{u}_ref" for u in INPUT_NAMES] + ["xdd_ref", "ydd_ref", "zdd_ref"]
)


# ----------------------------------------------------------------------------- the result
@dataclass(frozen=True, eq=False)
class LoggedSignal:
    """A logged signal: the vector logger that records it, the names of its rows (the Results
    frame's columns) and where those rows are in the logger's data (``start``; the closed loop's
    own signals share one logger behind a Multiplexer, see :func:`MakeClosedLoopDiagram`)."""

    logger: VectorLogSink
    columns: list[str]
    start: int = 0

    def data(self, root_context: Context) -> np.ndarray:
        """This signal's rows of the log (len(columns), samples)."""
        return self.logger.FindLog(root_context).data()[self.start:self.start + len(self.columns)]

    def sample_times(self, root_context: Context) -> np.ndarray:
        """The log's sample times [s]."""
        return self.logger.FindLog(root_context).sample_times()


@dataclass(eq=False)
class ClosedLoop:
    """What :func:`MakeClosedLoopDiagram` built.

    Attributes
    ----------
    diagram : the Drake Diagram (named ``config.name``).
    design : the nominal design the controller and reference were built from.
    trajectory : the reference trajectory.
    plant, reference, controller : the named subsystems.
    saturation, disturbances : the saturation and disturbance source (None when absent).
    loggers : logger name → :class:`LoggedSignal`, in the order of the Results frame:
        ``state``, ``reference``, ``input`` (applied), ``command``, then when present
        ``disturbance``, ``controller`` (the MPC log), and the sensor loop's
        ``estimate``, ``camera``, ``link_sensors``, ``link_control``. The loop's own signals share one
        logger (each signal's rows: :meth:`LoggedSignal.data`).
    log_period : the loggers' period [s].
    systems : the sensor loop's systems by name (``estimator``, ``<sensor>_sensor``,
        ``sensor_link``, ``control_link``).
    scene : the Meshcat scene (None without Meshcat).
    live_controls : the Meshcat sliders pushing the vehicle and turning the heading
        (None unless built with ``live_controls``).
    terminal_cost : what the configured MPC's terminal cost is (:func:`TerminalCostRecord`: its
        acceleration box, where the design came from, its solve time); None without the LMI.
    """

    diagram: Diagram
    design: NominalDesign
    trajectory: Trajectory
    plant: Any
    reference: ReferenceSource
    controller: LeafSystem
    saturation: Saturation | None
    disturbances: DisturbanceSource | None
    loggers: dict[str, LoggedSignal]
    log_period: float
    systems: dict[str, Any] = field(default_factory=dict)
    scene: MeshcatScene | None = None
    live_controls: LiveControls | None = None
    terminal_cost: dict[str, Any] | None = None

    @property
    def equilibrium(self) -> Equilibrium:
        """The nominal hover equilibrium."""
        return self.design.equilibrium

    @property
    def columns(self) -> list[str]:
        """Every column of :meth:`frame` after ``time``."""
        return [name for signal in self.loggers.values() for name in signal.columns]

    def frame(self, root_context: Context) -> pd.DataFrame:
        """The logged signals as one DataFrame (``time`` then :attr:`columns`); shorter logs are NaN-padded."""
        times = self.loggers["state"].sample_times(root_context)
        n = len(times)
        columns: dict[str, np.ndarray] = {"time": times}
        for signal in self.loggers.values():
            data = signal.data(root_context)
            m = min(n, data.shape[1])
            for i, name in enumerate(signal.columns):
                col = np.full(n, np.nan)
                col[:m] = data[i, :m]
                columns[name] = col
        return pd.DataFrame(columns)

    def set_initial_state(self, root_context: Context, x0: np.ndarray) -> None:
        """Put the plant at x_s(0) = ``x0`` (20, order of (2.53)) in ``root_context``."""
        plant_context = self.plant.GetMyMutableContextFromRoot(root_context)
        if hasattr(self.plant, "SetDissertationState"):
            self.plant.SetDissertationState(plant_context, x0)
        else:
            self.plant.SetState(plant_context, x0)


# ----------------------------------------------------------------------------- parts
def MakePlant(config: PlantConfig):
    """The simulated plant of ``config``, named ``plant``."""
    if config.model is PlantModel.MULTIBODY:
        from tiltrotor_drake.systems.multibody import TiltrotorMultibodyPlant

        plant = TiltrotorMultibodyPlant(config.params)
    else:
        plant = TiltrotorPlant(config.params)
    plant.set_name("plant")
    return plant


def MakeNominalDesign(config: ClosedLoopConfig) -> NominalDesign:
    """The nominal design of ``config`` (its nominal parameters at its controller's t_s, linearized along
    its reference), built once per process for equal inputs (:meth:`NominalDesign.cached`, read-only
    arrays). The weights are the dissertation's (4.43–4.45) for the vehicle, scaled by
    ``config.controller.weights`` when it names groups."""
    c = config.controller
    weights = default_weights(config.nominal_params).scaled(dict(c.weights)) if c.weights else None
    return NominalDesign.cached(config.nominal_params, c.sample_time, weights=weights, reference=config.reference,
                                terminal_reference=c.terminal_cost_reference)


def MakeController(config: ClosedLoopConfig, trajectory: Trajectory, design: NominalDesign,
                   reference_grid: ReferenceGrid | None = None):
    """The controller of ``config`` on the *nominal* model, named ``controller``.

    ``reference_grid``: the reference source's grid of ``trajectory`` at the controller's t_s
    (:attr:`ReferenceSource.grid`); an MPC reads its horizon reference from it.
    """
    c = config.controller
    g = c.governor
    governor = ReferenceGovernor(g.position, g.velocity, g.heading, g.rejoin_rate, c.sample_time)
    if c.kind is ControllerKind.LQR:
        system = _lqr_system(c, design, governor)
    else:
        system = MpcController(mpc.make_mpc(design.mpc_design(c.kind, c.terminal_cost, c.acceleration_box),
                                            MakeMpcSettings(config)),
                               initial_input=design.equilibrium.u, trajectory=trajectory,
                               equilibrium=design.equilibrium, governor=governor, reference_grid=reference_grid,
                               reference=config.reference, params=design.params)
    system.set_name("controller")
    return system


def TerminalCostRecord(config: ClosedLoopConfig, design: NominalDesign) -> dict[str, Any] | None:
    """The terminal cost of ``config``'s MPC as a run records it (None for the LQR or without the LMI):
    ``acceleration_box`` [m/s²], ``source`` (shipped / cache / solved), ``solve_time_s``, ``file``; for
    ``lmi_robust`` also ``uncertainty``, ``vertex_count``, ``largest_decrease``
    (:meth:`~tiltrotor_drake.control.design.NominalDesign.terminal_cost_record`)."""
    c = config.controller
    if c.kind is ControllerKind.LQR or c.terminal_cost not in (mpc.TerminalWeight.LMI, mpc.TerminalWeight.LMI_ROBUST):
        return None
    if c.terminal_cost is mpc.TerminalWeight.LMI_ROBUST:  # the design MakeController flies (its default u)
        return design.terminal_cost_record(c.kind, c.acceleration_box, mpc.design.DEFAULT_ROBUST_UNCERTAINTY)
    return design.terminal_cost_record(c.kind, c.acceleration_box)


def _lqr_system(c: ControllerSettings, design: NominalDesign, governor: ReferenceGovernor) -> LqrControllerSystem:
    """The LQR of ``c`` as a system (the design's error model is reused when it is sampled at t_s)."""
    settings = LqrSettings(sample_time=c.sample_time, schedule=c.lqr_schedule, gain=c.lqr_gain)
    model = design.error_model if design.sample_time == c.sample_time else None
    return LqrControllerSystem(LqrController(design.params, design.weights, settings, model=model), governor)


def MakeMpcSettings(config: ClosedLoopConfig) -> mpc.MpcSettings:
    """The MPC settings of ``config.controller``; the input bounds u_min, u_max are the actuator limits, so
    that the MPC plans within what the saturation applies (also with ``actuators.enabled`` false: they are
    the vehicle's)."""
    c, a = config.controller, config.actuators
    settings_cls = mpc.IncrementalMpcSettings if c.kind is ControllerKind.I_SSMPC else mpc.NonIncrementalMpcSettings
    horizons = {} if c.control_horizon is None else {"control_horizon": c.control_horizon}  # None: the kind's M
    return settings_cls(
        prediction_horizon=c.horizon,
        sample_time=c.sample_time,
        state_constraints=c.state_constraints,
        prediction=c.prediction,
        backend=c.qp_solver,
        constraint_horizon=c.constraint_horizon,
        box_relaxation=c.box_relaxation,
        input_lower=a.lower, input_upper=a.upper,
        arena=c.arena,
        state_box=c.state_box,
        integral_limit=c.integral_limit,
        **horizons,
    )


def _design_error(c: ControllerSettings, err: Exception) -> DesignError:
    """A controller design that does not exist at the settings of ``c``, as a one-line error naming them."""
    reason = " ".join(str(err).split())[:200]
    box = c.acceleration_box
    if isinstance(err, ImportError):
        return DesignError(f"controller.terminal_cost_box: the acceleration box {_box_text(box)} needs a "
                           f"terminal-cost design that is not cached and cannot be solved here ({reason}); install "
                           "cvxopt (pip install tiltrotor_drake[sdp]) or set terminal_cost: riccati")
    if isinstance(err, TerminalCostError) and box is not None and box != DEFAULT_ACCELERATION_BOX:
        return DesignError(f"controller.terminal_cost_box: the terminal-cost LMI (3.47) has no solution over the "
                           f"acceleration box {_box_text(box)} at t_s = {c.sample_time:g} s ({reason}); fly a slower "
                           "trajectory, set a smaller controller.terminal_cost_box, or terminal_cost: riccati")
    if isinstance(err, TerminalCostError):
        return DesignError(f"controller.terminal_cost: the terminal-cost LMI (3.47) has no solution at "
                           f"controller.sample_time = {c.sample_time:g} s ({reason}); choose another sample time "
                           "or terminal_cost: riccati")
    return DesignError(f"controller.sample_time: no stabilizing {c.kind.value} design at t_s = {c.sample_time:g} s "
                       f"({reason}); choose another sample time")


def _box_text(box: tuple[tuple[float, float], ...] | None) -> str:
    """An acceleration box as ``[[lo, hi], …] m/s²`` (None: the dissertation's)."""
    rows = box if box is not None else DEFAULT_ACCELERATION_BOX
    return "[" + ", ".join(f"[{lo:g}, {hi:g}]" for lo, hi in rows) + "] m/s²"


def MakeDisturbanceSource(config: DisturbanceConfig) -> DisturbanceSource | None:
    """The steps and gusts of ``config`` as one source named ``disturbances``, or None when there are none."""
    if not config.steps and not config.gusts:
        return None
    source = DisturbanceSource(list(config.steps), list(config.gusts), event_driven=True)  # steps switch exactly
    source.set_name("disturbances")
    return source


def InitialState(ini: InitialStateConfig, equilibrium: Equilibrium) -> np.ndarray:
    """x_s(0) of ``ini`` (20, order of (2.53))."""
    if ini.state is not None:
        return np.asarray(ini.state, dtype=float)
    x0 = equilibrium.state(ini.position) if ini.at_equilibrium else np.concatenate([ini.position, np.zeros(17)])
    x0[8:10] += np.asarray(ini.load_offset, dtype=float)
    x0[10:13] = np.asarray(ini.velocity, dtype=float)
    x0[5], x0[15] = ini.yaw, ini.yaw_rate
    return x0


# ----------------------------------------------------------------------------- the loop
def MakeClosedLoopDiagram(
    config: ClosedLoopConfig,
    meshcat=None,
    design: NominalDesign | None = None,
    controller: LeafSystem | None = None,
    trajectory: Trajectory | None = None,
    log_prediction: bool = False,
    live_controls: bool = False,
) -> ClosedLoop:
    """Build the closed loop of ``config`` and return its :class:`ClosedLoop`.

    Parameters
    ----------
    config : the loop (:class:`~tiltrotor_drake.systems.config.ClosedLoopConfig`; a scenario's is
        :func:`tiltrotor_drake.experiments.diagram_config.closed_loop_config`).
    meshcat : a Meshcat instance to draw the vehicle, reference, load trail and the
        MPC's predicted horizon in (optional).
    design : the nominal design to reuse (default: built from ``config``).
    controller : a controller system to use instead of the configured one (it must have the
        ``state`` and ``reference`` inputs and the ``control`` output; an ``mpc_log``
        output is logged when present).
    trajectory : the reference trajectory to fly instead of ``config.trajectory``.
    log_prediction : also log the MPC's ``mpc_prediction`` output (3·N predicted
        positions, columns ``pred_x_1``, ``pred_y_1``, ``pred_z_1``, …) as ``prediction``.
    live_controls : with ``meshcat``, add sliders that push the vehicle (a generalized
        force added to the disturbances, logged in the ``disturbance`` columns) and turn
        the reference heading (:class:`~tiltrotor_drake.systems.meshcat_scene.LiveControls`).
    """
    if not isinstance(config, ClosedLoopConfig):
        raise TypeError(f"MakeClosedLoopDiagram takes a ClosedLoopConfig, got {type(config).__name__} (a scenario's: "
                        "tiltrotor_drake.experiments.diagram_config.closed_loop_config(scenario))")
    builder = DiagramBuilder()
    design = design if design is not None else MakeNominalDesign(config)
    live_controls = live_controls and meshcat is not None
    trajectory = _flown_trajectory(config, trajectory, live_controls)
    plant = builder.AddSystem(MakePlant(config.plant))
    reference = _add_reference(builder, config, trajectory, design)
    configured = controller is None
    controller = _add_controller(builder, config, controller, trajectory, design, reference)
    command = controller.GetOutputPort("control")
    loop = _add_sensor_loop(builder, config, plant, controller, command, design)
    saturation, applied = _add_saturation(builder, config.actuators, loop.command if loop is not None else command)
    builder.Connect(applied, plant.GetInputPort("control"))
    if loop is not None and loop.estimator_control is not None:  # the onboard estimator knows the applied input
        builder.Connect(applied, loop.estimator_control)
    disturbances, disturbance, controls = _add_disturbances(builder, config, plant, meshcat, trajectory,
                                                            live_controls)
    logged = _logged_signals(plant, reference, controller, applied, disturbance, log_prediction)
    loggers = _add_loggers(builder, logged, config.period)
    if loop is not None:  # sensors, estimate, link counters
        for name, (logger, columns) in loop.loggers.items():
            loggers[name] = LoggedSignal(logger, list(columns))
    scene = _add_scene(builder, config, plant, meshcat, trajectory, design, controller) if meshcat is not None else None
    diagram = builder.Build()
    diagram.set_name(config.name)
    return ClosedLoop(
        diagram=diagram, design=design, trajectory=trajectory, plant=plant, reference=reference,
        controller=controller, saturation=saturation, disturbances=disturbances, loggers=loggers,
        log_period=config.period, systems=dict(loop.systems) if loop is not None else {}, scene=scene,
        live_controls=controls, terminal_cost=TerminalCostRecord(config, design) if configured else None,
    )


def _flown_trajectory(config: ClosedLoopConfig, trajectory: Trajectory | None, live_controls: bool) -> Trajectory:
    """The trajectory the loop flies: ``trajectory`` or the configured one, behind the heading slider's
    offset with live controls (it turns the reference of the reference source and the MPC alike)."""
    trajectory = trajectory if trajectory is not None else config.trajectory
    if live_controls:
        from tiltrotor_drake.systems.meshcat_scene import HeadingOffset

        trajectory = HeadingOffset(trajectory)
    return trajectory


def _add_reference(builder: DiagramBuilder, config: ClosedLoopConfig, trajectory: Trajectory,
                   design: NominalDesign) -> ReferenceSource:
    """The reference source, named ``reference``.

    Every controller (LQR, both MPCs) samples at controller.sample_time with offset 0: the reference is
    computed on that grid in chunks (ReferenceGrid), except for a HeadingOffset (live heading slider, or
    Retarget between runs), which can change under a precomputed chunk.
    """
    scene_module = sys.modules.get(_SCENE)  # not imported: no trajectory can be a HeadingOffset
    heading_offset = scene_module is not None and isinstance(trajectory, scene_module.HeadingOffset)
    grid_time = None if heading_offset else config.controller.sample_time
    return builder.AddNamedSystem("reference", ReferenceSource(trajectory, design.params, design.equilibrium,
                                                               sample_time=grid_time, reference=config.reference))


def _add_controller(builder: DiagramBuilder, config: ClosedLoopConfig, controller: LeafSystem | None,
                    trajectory: Trajectory, design: NominalDesign, reference: ReferenceSource) -> LeafSystem:
    """The configured controller (or ``controller``, renamed ``controller``), fed the reference."""
    if controller is None:
        try:
            controller = MakeController(config, trajectory, design, reference.grid)
        except (LqrDesignError, TerminalCostError, np.linalg.LinAlgError, ImportError) as err:
            raise _design_error(config.controller, err) from None
    else:
        controller.set_name("controller")
    builder.AddSystem(controller)
    builder.Connect(reference.GetOutputPort("reference"), controller.GetInputPort("reference"))
    return controller


def _add_sensor_loop(builder: DiagramBuilder, config: ClosedLoopConfig, plant, controller: LeafSystem,
                     command, design: NominalDesign) -> SensorLoop | None:
    """Sensors → estimator → (link) → the controller's ``state`` input, and the controller's ``command`` →
    (link), when the sensor loop is configured (else the plant's state feeds the controller directly)."""
    measured, loop = plant.GetOutputPort("state"), None
    if config.sensor_loop.enabled:
        loop = AddSensorLoop(builder, config.sensor_loop, measured, command,
                             InitialState(config.initial, design.equilibrium), design.equilibrium, config.period)
        measured = loop.state
    builder.Connect(measured, controller.GetInputPort("state"))
    return loop


def _add_saturation(builder: DiagramBuilder, actuators: ActuatorConfig, delivered) -> tuple[Saturation | None, Any]:
    """(the saturation named ``saturation`` or None, the port of the input applied to the plant)."""
    if not actuators.enabled:
        return None, delivered
    saturation = builder.AddNamedSystem("saturation", Saturation(np.array(actuators.lower), np.array(actuators.upper)))
    builder.Connect(delivered, saturation.get_input_port())
    return saturation, saturation.get_output_port()


def _add_disturbances(builder: DiagramBuilder, config: ClosedLoopConfig, plant, meshcat, trajectory: Trajectory,
                      live_controls: bool) -> tuple[DisturbanceSource | None, Any, LiveControls | None]:
    """(the disturbance source or None, the port of the generalized force on the plant or None, the live
    controls or None): the configured steps and gusts, plus the Meshcat sliders' push on top of them."""
    disturbances = MakeDisturbanceSource(config.disturbances)
    disturbance = None
    if disturbances is not None:
        builder.AddSystem(disturbances)
        disturbance = disturbances.get_output_port()
    controls = None
    if live_controls:
        from tiltrotor_drake.systems.meshcat_scene import AddLiveControls

        controls, disturbance = AddLiveControls(builder, meshcat, trajectory, disturbance)
    if disturbance is not None:
        builder.Connect(disturbance, plant.GetInputPort("disturbance"))
    return disturbances, disturbance, controls


def _logged_signals(plant, reference: ReferenceSource, controller: LeafSystem, applied, disturbance,
                    log_prediction: bool) -> list[tuple[str, Any, list[str]]]:
    """The loop's own signals as (logger name, port, column names), in the order of the Results frame."""
    command = controller.GetOutputPort("control")
    logged = [("state", plant.GetOutputPort("state"), STATE_NAMES),
              ("reference", reference.GetOutputPort("reference"), REFERENCE_COLUMNS),
              ("input", applied, INPUT_NAMES),
              ("command", command, [f"{u}_cmd" for u in INPUT_NAMES])]
    if disturbance is not None:
        logged.append(("disturbance", disturbance, [f"F_{c}" for c in COORDINATE_NAMES]))
    if controller.HasOutputPort("mpc_log"):
        logged.append(("controller", controller.GetOutputPort("mpc_log"), mpc.LOG_FIELDS))
    if log_prediction and controller.HasOutputPort("mpc_prediction"):
        n = controller.GetOutputPort("mpc_prediction").size() // 3
        logged.append(("prediction", controller.GetOutputPort("mpc_prediction"),
                       [f"pred_{a}_{i}" for i in range(1, n + 1) for a in "xyz"]))
    return logged


def _add_loggers(builder: DiagramBuilder, logged: list[tuple[str, Any, list[str]]],
                 period: float) -> dict[str, LoggedSignal]:
    """One Multiplexer (``logged_signals``) and one logger (``logger``) for all of ``logged``.

    Every subsystem costs the simulator on every step (time and state changes are propagated to each
    subsystem's context), and six loggers made the 100 s Chapter 5 run about 10 % slower than one (measured).
    """
    mux = builder.AddNamedSystem("logged_signals", Multiplexer([port.size() for _, port, _ in logged]))
    for i, (_, port, _) in enumerate(logged):
        builder.Connect(port, mux.get_input_port(i))
    logger = LogVectorOutput(mux.get_output_port(), builder, period)
    logger.set_name("logger")
    loggers: dict[str, LoggedSignal] = {}
    start = 0
    for name, port, columns in logged:
        loggers[name] = LoggedSignal(logger, list(columns), start)
        start += port.size()
    return loggers


def _add_scene(builder: DiagramBuilder, config: ClosedLoopConfig, plant, meshcat, trajectory: Trajectory,
               design: NominalDesign, controller: LeafSystem) -> MeshcatScene | None:
    """The Meshcat scene (vehicle, reference path, load trail) and the MPC's predicted horizon when shown."""
    from tiltrotor_drake.systems.meshcat_scene import AddMeshcatScene, PredictionPolyline

    scene = AddMeshcatScene(builder, plant, meshcat, params=config.plant.params, reference_path=trajectory,
                            reference_duration=config.duration, camera=config.scene.camera,
                            initial_position=InitialState(config.initial, design.equilibrium)[:3])
    if scene is not None and controller.HasOutputPort("mpc_prediction") and config.scene.show_prediction:
        line = builder.AddNamedSystem("prediction_polyline", PredictionPolyline(meshcat, controller.mpc.N))
        builder.Connect(controller.GetOutputPort("mpc_prediction"), line.get_input_port())
        scene.prediction = line
    return scene


def SetInitialConditions(config: ClosedLoopConfig, loop: ClosedLoop, root_context: Context) -> None:
    """Put the plant of ``loop`` at the configured initial state x_s(0)."""
    loop.set_initial_state(root_context, InitialState(config.initial, loop.equilibrium))
