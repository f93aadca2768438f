"""``MakeClosedLoopDiagram(scenario)``: the Figure 7 loop as a Drake Diagram.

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
(equilibrium, error model, weights, MPC designs) is built once per scenario
(:class:`~tiltrotor_drake.control.design.NominalDesign`) and handed to every part.

The builder reads a scenario object (the schema lives in
:mod:`tiltrotor_drake.experiments.scenarios`, a layer above this one) by its attributes
only; the choices it branches on (:class:`PlantModel`, :class:`ControllerKind`) are
defined here.
"""

from __future__ import annotations

import enum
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
from tiltrotor_drake.control.lqr import GainSchedule, LqrController, LqrDesignError, LqrGain, LqrSettings
from tiltrotor_drake.control.terminal_cost import TerminalCostError
from tiltrotor_drake.errors import DesignError
from tiltrotor_drake.model.equilibrium import Equilibrium
from tiltrotor_drake.model.params import COORDINATE_NAMES, INPUT_NAMES, STATE_NAMES
from tiltrotor_drake.model.reference_grid import ReferenceGrid
from tiltrotor_drake.model.trajectories import Trajectory
from tiltrotor_drake.systems.controllers import LqrControllerSystem
from tiltrotor_drake.systems.disturbances import DisturbanceSource, DisturbanceStep, WindGust
from tiltrotor_drake.systems.mpc_controller import MpcController
from tiltrotor_drake.systems.plant import TiltrotorPlant
from tiltrotor_drake.systems.reference import ReferenceSource
from tiltrotor_drake.systems.sensor_loop import AddSensorLoop

if TYPE_CHECKING:  # the schema is a layer above; only its attributes are read here
    from tiltrotor_drake.experiments.scenarios import Scenario
    from tiltrotor_drake.systems.meshcat_scene import LiveControls, MeshcatScene

#: Imported where used: the multibody twin and the Meshcat scene (pydrake.multibody and pydrake.geometry,
#: about 0.4 s) are not needed by a closed loop on the EL plant without Meshcat, e.g. a protocol worker's.
_SCENE = "tiltrotor_drake.systems.meshcat_scene"


# ----------------------------------------------------------------------------- choices
class PlantModel(enum.Enum):
    """Which plant simulates the vehicle."""

    EULER_LAGRANGE = "euler_lagrange"
    MULTIBODY = "multibody"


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
    diagram : the Drake Diagram (named after the scenario).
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
def MakePlant(scenario: Scenario):
    """The simulated plant of ``scenario`` (its uncertainty applied), named ``plant``."""
    params = scenario.plant_params()
    if scenario.plant_model() is PlantModel.MULTIBODY:
        from tiltrotor_drake.systems.multibody import TiltrotorMultibodyPlant

        plant = TiltrotorMultibodyPlant(params)
    else:
        plant = TiltrotorPlant(params)
    plant.set_name("plant")
    return plant


def MakeNominalDesign(scenario: Scenario) -> NominalDesign:
    """The nominal design of ``scenario`` (its nominal parameters at its controller's t_s), built
    once per process for equal parameters (:meth:`NominalDesign.cached`, read-only arrays)."""
    return NominalDesign.cached(scenario.nominal_params(), scenario.controller.sample_time)


def MakeController(scenario: Scenario, trajectory: Trajectory, design: NominalDesign,
                   reference_grid: ReferenceGrid | None = None):
    """The controller of ``scenario`` on the *nominal* model, named ``controller``.

    ``reference_grid``: the reference source's grid of ``trajectory`` at the controller's t_s
    (:attr:`ReferenceSource.grid`); an MPC reads its horizon reference from it.
    """
    kind = scenario.controller_kind()
    c = scenario.controller
    g = c.governor
    governor = ReferenceGovernor(g.position, g.velocity, g.heading, g.rejoin_rate, c.sample_time)
    if kind is ControllerKind.LQR:
        settings = LqrSettings(
            sample_time=c.sample_time,
            schedule=GainSchedule.REFERENCE_ACCELERATION if c.lqr_scheduled else GainSchedule.HOVER,
            gain=LqrGain(c.gain),
        )
        model = design.error_model if design.sample_time == c.sample_time else None
        system = LqrControllerSystem(LqrController(design.params, design.weights, settings, model=model), governor)
    else:
        mpc_kind = kind
        terminal = {"lmi": mpc.TerminalWeight.LMI, "riccati": mpc.TerminalWeight.RICCATI,
                    "none": mpc.TerminalWeight.STAGE}[c.terminal_cost]
        settings_cls = mpc.IncrementalMpcSettings if kind is ControllerKind.I_SSMPC else mpc.NonIncrementalMpcSettings
        settings = settings_cls(
            prediction_horizon=c.horizon,
            control_horizon=scenario.control_horizon(),
            sample_time=c.sample_time,
            state_constraints=c.state_constraints,
            prediction=mpc.PredictionModel.TIME_VARYING if c.time_varying_prediction else mpc.PredictionModel.FROZEN,
            backend=scenario.qp_solver(),
            constraint_horizon=c.constraint_horizon,
            box_relaxation=c.box_relaxation,
            **_input_settings(scenario),
            **_integral_settings(c),
        )
        system = MpcController(mpc.make_mpc(design.mpc_design(mpc_kind, terminal), settings),
                               initial_input=design.equilibrium.u, trajectory=trajectory,
                               equilibrium=design.equilibrium, governor=governor, reference_grid=reference_grid)
    system.set_name("controller")
    return system


def _input_settings(scenario: Scenario) -> dict[str, Any]:
    """MpcSettings input bounds u_min, u_max: the scenario's actuator limits, so that the MPC plans
    within what the saturation applies (also with ``actuators.enabled`` false: they are the vehicle's)."""
    a = scenario.actuators
    return {"input_lower": (a.thrust_min, a.thrust_min, -a.torque_max, -a.torque_max),
            "input_upper": (a.thrust_max, a.thrust_max, a.torque_max, a.torque_max)}


def _design_error(scenario: Scenario, err: Exception) -> DesignError:
    """A controller design that does not exist at the scenario's settings, as a one-line error naming them."""
    c = scenario.controller
    reason = " ".join(str(err).split())[:200]
    if isinstance(err, TerminalCostError):
        return DesignError(f"controller.terminal_cost: the terminal-cost LMI (3.47) has no solution at "
                           f"controller.sample_time = {c.sample_time:g} s ({reason}); choose another sample time "
                           "or terminal_cost: riccati")
    return DesignError(f"controller.sample_time: no stabilizing {c.kind} design at t_s = {c.sample_time:g} s "
                       f"({reason}); choose another sample time")


def _integral_settings(c) -> dict[str, Any]:
    """MpcSettings fields for the integral-state bound of ``c`` (a ControllerConfig)."""
    lower, upper = np.array(mpc.STATE_LOWER, dtype=float), np.array(mpc.STATE_UPPER, dtype=float)
    limit = mpc.IntegralLimit(c.integral_limit)
    bound = np.inf if limit is mpc.IntegralLimit.NONE else c.integral_bound
    lower[20:], upper[20:] = -bound, bound
    return {"state_lower": tuple(lower), "state_upper": tuple(upper), "integral_limit": limit}


def MakeDisturbanceSource(scenario: Scenario) -> DisturbanceSource | None:
    """Steps and gusts of ``scenario`` as one source, or None when there are none."""
    d = scenario.disturbances
    if not d.steps and not d.gusts:
        return None
    steps = [DisturbanceStep(s.dof, s.time, s.value) for s in d.steps]
    gusts = [WindGust(g.dof, g.start, g.duration, g.value) for g in d.gusts]
    source = DisturbanceSource(steps, gusts, event_driven=True)  # steps switch at their times, exactly
    source.set_name("disturbances")
    return source


def InitialState(scenario: Scenario, equilibrium: Equilibrium) -> np.ndarray:
    """x_s(0) of ``scenario`` (20, order of (2.53))."""
    ini = scenario.initial
    if ini.state is not None:
        return np.asarray(ini.state, dtype=float)
    x0 = equilibrium.state(ini.position) if ini.at_equilibrium else np.concatenate([ini.position, np.zeros(17)])
    x0[8:10] += np.asarray(ini.load_offset, dtype=float)
    x0[10:13] = np.asarray(ini.velocity, dtype=float)
    return x0


# ----------------------------------------------------------------------------- the loop
def MakeClosedLoopDiagram(
    scenario: Scenario,
    meshcat=None,
    design: NominalDesign | None = None,
    controller: LeafSystem | None = None,
    trajectory: Trajectory | None = None,
    log_prediction: bool = False,
    live_controls: bool = False,
) -> ClosedLoop:
    """Build the closed loop of ``scenario`` and return its :class:`ClosedLoop`.

    Parameters
    ----------
    scenario : a validated scenario (:class:`~tiltrotor_drake.experiments.scenarios.Scenario`).
    meshcat : a Meshcat instance to draw the vehicle, reference, load trail and the
        MPC's predicted horizon in (optional).
    design : the nominal design to reuse (default: built from the scenario).
    controller : a controller system to use instead of the scenario's (it must have the
        ``state`` and ``reference`` inputs and the ``control`` output; an ``mpc_log``
        output is logged when present).
    trajectory : the reference trajectory to fly instead of the scenario's.
    log_prediction : also log the MPC's ``mpc_prediction`` output (3·N predicted
        positions, columns ``pred_x_1``, ``pred_y_1``, ``pred_z_1``, …) as ``prediction``.
    live_controls : with ``meshcat``, add sliders that push the vehicle (a generalized
        force added to the disturbances, logged in the ``disturbance`` columns) and turn
        the reference heading (:class:`~tiltrotor_drake.systems.meshcat_scene.LiveControls`).
    """
    scenario.validate()
    builder = DiagramBuilder()
    design = design if design is not None else MakeNominalDesign(scenario)
    trajectory = trajectory if trajectory is not None else scenario.trajectory.build()
    live_controls = live_controls and meshcat is not None
    if live_controls:  # the heading slider turns the reference of the reference source and the MPC alike
        from tiltrotor_drake.systems.meshcat_scene import HeadingOffset

        trajectory = HeadingOffset(trajectory)
    plant = builder.AddSystem(MakePlant(scenario))
    # Every controller of a scenario (LQR, both MPCs) samples at controller.sample_time with offset 0: the
    # reference is computed on that grid in chunks (ReferenceGrid), except for a HeadingOffset (live heading
    # slider, or Retarget between runs), which can change under a precomputed chunk.
    scene_module = sys.modules.get(_SCENE)  # not imported: no trajectory can be a HeadingOffset
    heading_offset = scene_module is not None and isinstance(trajectory, scene_module.HeadingOffset)
    grid_time = None if heading_offset else scenario.controller.sample_time
    reference = builder.AddNamedSystem("reference", ReferenceSource(trajectory, design.params, design.equilibrium,
                                                                    sample_time=grid_time))
    if controller is None:
        try:
            controller = MakeController(scenario, trajectory, design, reference.grid)
        except (LqrDesignError, TerminalCostError, np.linalg.LinAlgError) as err:
            raise _design_error(scenario, err) from None
    else:
        controller.set_name("controller")
    builder.AddSystem(controller)
    builder.Connect(reference.GetOutputPort("reference"), controller.GetInputPort("reference"))
    command = controller.GetOutputPort("control")
    period = scenario.logging.period or scenario.controller.sample_time
    # Sensors → estimator → (link) → controller, and controller → (link) → saturation (sensor_loop.py).
    measured, delivered, loop = plant.GetOutputPort("state"), command, None
    if scenario.sensors.enabled or scenario.link.enabled:
        loop = AddSensorLoop(builder, scenario, measured, command, InitialState(scenario, design.equilibrium),
                             design.equilibrium, period)
        measured, delivered = loop.state, loop.command
    builder.Connect(measured, controller.GetInputPort("state"))
    a = scenario.actuators
    saturation = None
    if a.enabled:
        lower = np.array([a.thrust_min, a.thrust_min, -a.torque_max, -a.torque_max])
        upper = np.array([a.thrust_max, a.thrust_max, a.torque_max, a.torque_max])
        saturation = builder.AddNamedSystem("saturation", Saturation(lower, upper))
        builder.Connect(delivered, saturation.get_input_port())
        applied = saturation.get_output_port()
    else:
        applied = delivered
    builder.Connect(applied, plant.GetInputPort("control"))
    if loop is not None and loop.estimator_control is not None:  # the onboard estimator knows the applied input
        builder.Connect(applied, loop.estimator_control)
    disturbances = MakeDisturbanceSource(scenario)
    disturbance = None
    if disturbances is not None:
        builder.AddSystem(disturbances)
        disturbance = disturbances.get_output_port()
    controls = None
    if live_controls:  # Meshcat sliders push the vehicle on top of the scenario's disturbances
        from tiltrotor_drake.systems.meshcat_scene import AddLiveControls

        controls, disturbance = AddLiveControls(builder, meshcat, trajectory, disturbance)
    if disturbance is not None:
        builder.Connect(disturbance, plant.GetInputPort("disturbance"))

    # The loop's own signals go through one Multiplexer into one logger: every subsystem costs the
    # simulator on every step (time and state changes are propagated to each subsystem's context), and six
    # loggers made the 100 s Chapter 5 run about 10 % slower than one (measured).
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
    if loop is not None:  # sensors, estimate, link counters
        for name, (logger, columns) in loop.loggers.items():
            loggers[name] = LoggedSignal(logger, list(columns))
    scene = None
    if meshcat is not None:
        from tiltrotor_drake.systems.meshcat_scene import AddMeshcatScene, PredictionPolyline

        scene = AddMeshcatScene(builder, plant, meshcat, params=scenario.plant_params(), reference_path=trajectory,
                                reference_duration=scenario.duration, camera=scenario.visualization.camera,
                                initial_position=InitialState(scenario, design.equilibrium)[:3])
        if scene is not None and controller.HasOutputPort("mpc_prediction") and scenario.visualization.show_prediction:
            line = builder.AddNamedSystem("prediction_polyline", PredictionPolyline(meshcat, controller.mpc.N))
            builder.Connect(controller.GetOutputPort("mpc_prediction"), line.get_input_port())
            scene.prediction = line
    diagram = builder.Build()
    diagram.set_name(scenario.name)
    return ClosedLoop(
        diagram=diagram, design=design, trajectory=trajectory, plant=plant, reference=reference,
        controller=controller, saturation=saturation, disturbances=disturbances, loggers=loggers,
        log_period=period, systems=dict(loop.systems) if loop is not None else {}, scene=scene,
        live_controls=controls,
    )


def SetInitialConditions(scenario: Scenario, loop: ClosedLoop, root_context: Context) -> None:
    """Put the plant of ``loop`` at the scenario's initial state x_s(0)."""
    loop.set_initial_state(root_context, InitialState(scenario, loop.equilibrium))
