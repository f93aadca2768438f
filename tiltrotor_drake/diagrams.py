"""``MakeClosedLoopDiagram(scenario)``: the Figure 7 loop as a Drake Diagram.

::

    reference ──► controller (LQR | I-SSMPC | NI-SSMPC, ZOH t_s) ──► saturation ──► plant
        ▲              ▲ state                                                     │ ▲
        │              └───────────────────────────────────────────────────────────┘ │
        time                                      disturbances (steps, gusts) ───────┘

Every system is named (``plant``, ``reference``, ``controller``, ``saturation``,
``disturbances``) and vector loggers record the state, reference, applied and
commanded inputs, disturbance and the controller's per-step log at the logging period.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, Saturation

from tiltrotor_drake.equilibrium import Equilibrium, hover_equilibrium
from tiltrotor_drake.params import INPUT_NAMES, STATE_NAMES
from tiltrotor_drake.scenarios import ControllerKind, PlantModel, Scenario
from tiltrotor_drake.systems.disturbances import DisturbanceSource, DisturbanceStep, WindGust
from tiltrotor_drake.systems.reference import ReferenceSource
from tiltrotor_drake.trajectories import Trajectory

#: Names of the ``reference`` logger's columns (layout of systems.reference).
REFERENCE_COLUMNS: list[str] = (
    [f"{n}_ref" for n in STATE_NAMES] + [f"{u}_ref" for u in INPUT_NAMES] + ["xdd_ref", "ydd_ref", "zdd_ref"]
)


def MakePlant(scenario: Scenario):
    """The simulated plant of ``scenario`` (its uncertainty applied), named ``plant``."""
    params = scenario.plant_params()
    if scenario.plant_model() is PlantModel.MULTIBODY:
        from tiltrotor_drake.systems.multibody import TiltrotorMultibodyPlant

        plant = TiltrotorMultibodyPlant(params)
    else:
        from tiltrotor_drake.systems.plant import TiltrotorPlant

        plant = TiltrotorPlant(params)
    plant.set_name("plant")
    return plant


def MakeController(scenario: Scenario, trajectory: Trajectory, equilibrium: Equilibrium):
    """The controller of ``scenario`` on the *nominal* model, named ``controller``."""
    kind = scenario.controller_kind()
    c = scenario.controller
    params = scenario.nominal_params()
    if kind is ControllerKind.LQR:
        from tiltrotor_drake.control.lqr import GainSchedule, LqrController, LqrSettings
        from tiltrotor_drake.systems.controllers import LqrControllerSystem

        settings = LqrSettings(
            sample_time=c.sample_time,
            schedule=GainSchedule.REFERENCE_ACCELERATION if c.lqr_scheduled else GainSchedule.HOVER,
        )
        system = LqrControllerSystem(LqrController(params, settings=settings))
    else:
        from tiltrotor_drake.control import mpc
        from tiltrotor_drake.linearization import DiscreteErrorModel
        from tiltrotor_drake.systems.mpc_controller import MpcController

        mpc_kind = mpc.ControllerKind.INCREMENTAL if kind is ControllerKind.I_SSMPC else mpc.ControllerKind.NONINCREMENTAL
        terminal = {"lmi": mpc.TerminalWeight.LMI, "riccati": mpc.TerminalWeight.RICCATI,
                    "none": mpc.TerminalWeight.STAGE}[c.terminal_cost]
        model = DiscreteErrorModel.build(params, c.sample_time)
        design = mpc.build_design(mpc_kind, params, terminal=terminal, model=model)
        settings_cls = mpc.IncrementalMpcSettings if kind is ControllerKind.I_SSMPC else mpc.NonIncrementalMpcSettings
        settings = settings_cls(
            prediction_horizon=c.horizon,
            control_horizon=scenario.control_horizon(),
            sample_time=c.sample_time,
            state_constraints=c.state_constraints,
            prediction=mpc.PredictionModel.TIME_VARYING if c.time_varying_prediction else mpc.PredictionModel.FROZEN,
            backend=scenario.qp_solver(),
            constraint_horizon=c.constraint_horizon,
            **_integral_settings(mpc, c),
        )
        system = MpcController(mpc.make_mpc(design, settings), initial_input=equilibrium.u,
                               trajectory=trajectory, equilibrium=equilibrium)
    system.set_name("controller")
    return system


def _integral_settings(mpc, c) -> dict[str, Any]:
    """MpcSettings fields for the integral-state bound of ``c`` (a ControllerConfig)."""
    lower, upper = np.array(mpc.STATE_LOWER, dtype=float), np.array(mpc.STATE_UPPER, dtype=float)
    bound = np.inf if c.integral_limit == "none" else c.integral_bound
    lower[20:], upper[20:] = -bound, bound
    limit = mpc.IntegralLimit.QP_ROWS if c.integral_limit == "qp_rows" else mpc.IntegralLimit.ANTI_WINDUP
    return {"state_lower": tuple(lower), "state_upper": tuple(upper), "integral_limit": limit}


def MakeDisturbanceSource(scenario: Scenario) -> DisturbanceSource | None:
    """Steps and gusts of ``scenario`` as one source, or None when there are none."""
    d = scenario.disturbances
    if not d.steps and not d.gusts:
        return None
    steps = [DisturbanceStep(s.dof, s.time, s.value) for s in d.steps]
    gusts = [WindGust(g.dof, g.start, g.duration, g.value) for g in d.gusts]
    source = DisturbanceSource(steps, gusts)
    source.set_name("disturbances")
    return source


def MakeClosedLoopDiagram(scenario: Scenario, meshcat=None, return_handles: bool = False) -> Diagram | tuple[Diagram, dict[str, Any]]:
    """Build the closed loop of ``scenario``; with ``return_handles`` also a dict of its parts.

    The handles are the subsystems (``plant``, ``reference``, ``controller``, …), the
    loggers (``state_logger``, ``reference_logger``, ``input_logger``, ``command_logger``,
    ``disturbance_logger``, ``controller_logger``), the column names, the trajectory and
    the equilibrium.
    """
    scenario.validate()
    builder = DiagramBuilder()
    nominal = scenario.nominal_params()
    equilibrium = hover_equilibrium(nominal)
    trajectory = scenario.trajectory.build()
    plant = builder.AddSystem(MakePlant(scenario))
    reference = builder.AddNamedSystem("reference", ReferenceSource(trajectory, nominal, equilibrium))
    controller = builder.AddSystem(MakeController(scenario, trajectory, equilibrium))
    builder.Connect(reference.GetOutputPort("reference"), controller.GetInputPort("reference"))
    command = controller.GetOutputPort("control")
    # Sensors → estimator → (link) → controller, and controller → (link) → saturation (sensor_loop.py).
    measured, delivered, loop_handles = plant.GetOutputPort("state"), command, {}
    if scenario.sensors.enabled or scenario.link.enabled:
        from tiltrotor_drake.sensor_loop import AddSensorLoop

        loop = AddSensorLoop(builder, scenario, measured, command, InitialState(scenario, equilibrium), equilibrium,
                             scenario.logging.period or scenario.controller.sample_time, loop_handles)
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
    if loop_handles.get("estimator") is not None:  # the onboard estimator knows the applied input
        builder.Connect(applied, loop.estimator_control)
    disturbances = MakeDisturbanceSource(scenario)
    if disturbances is not None:
        builder.AddSystem(disturbances)
        builder.Connect(disturbances.get_output_port(), plant.GetInputPort("disturbance"))

    period = scenario.logging.period or scenario.controller.sample_time
    handles: dict[str, Any] = {
        "plant": plant, "reference": reference, "controller": controller, "saturation": saturation,
        "disturbances": disturbances, "reference_trajectory": trajectory, "equilibrium": equilibrium,
        "reference_names": REFERENCE_COLUMNS, "log_period": period,
    }
    handles.update(loop_handles)
    handles["state_logger"] = LogVectorOutput(plant.GetOutputPort("state"), builder, period)
    handles["reference_logger"] = LogVectorOutput(reference.GetOutputPort("reference"), builder, period)
    handles["input_logger"] = LogVectorOutput(applied, builder, period)
    handles["command_logger"] = LogVectorOutput(command, builder, period)
    if disturbances is not None:
        handles["disturbance_logger"] = LogVectorOutput(disturbances.get_output_port(), builder, period)
    if controller.HasOutputPort("mpc_log"):
        from tiltrotor_drake.control.mpc import LOG_FIELDS

        handles["controller_logger"] = LogVectorOutput(controller.GetOutputPort("mpc_log"), builder, period)
        handles["controller_log_names"] = list(LOG_FIELDS)
    if meshcat is not None:
        from tiltrotor_drake.visualization import AddMeshcatScene

        scene = AddMeshcatScene(builder, plant, meshcat, params=scenario.plant_params(), reference_path=trajectory,
                                reference_duration=scenario.duration)
        handles["scene"] = scene
        if scene is not None and controller.HasOutputPort("mpc_prediction") and scenario.visualization.show_prediction:
            from tiltrotor_drake.visualization import PredictionPolyline

            line = builder.AddNamedSystem("prediction_polyline", PredictionPolyline(meshcat, controller.mpc.N))
            builder.Connect(controller.GetOutputPort("mpc_prediction"), line.get_input_port())
    diagram = builder.Build()
    diagram.set_name(scenario.name)
    return (diagram, handles) if return_handles else diagram


def InitialState(scenario: Scenario, equilibrium: Equilibrium) -> np.ndarray:
    """x_s(0) of ``scenario`` (20, order of (2.53))."""
    ini = scenario.initial
    if ini.state is not None:
        return np.asarray(ini.state, dtype=float)
    x0 = equilibrium.state(ini.position) if ini.at_equilibrium else np.concatenate([ini.position, np.zeros(17)])
    x0[8:10] += np.asarray(ini.load_offset, dtype=float)
    x0[10:13] = np.asarray(ini.velocity, dtype=float)
    return x0


def SetInitialConditions(scenario: Scenario, diagram: Diagram, handles: dict[str, Any], root_context) -> None:
    """Put the plant of a diagram made by :func:`MakeClosedLoopDiagram` at the scenario's initial state."""
    plant = handles["plant"]
    x0 = InitialState(scenario, handles["equilibrium"])
    plant_context = plant.GetMyMutableContextFromRoot(root_context)
    if hasattr(plant, "SetDissertationState"):
        plant.SetDissertationState(plant_context, x0)
    else:
        plant.SetState(plant_context, x0)
