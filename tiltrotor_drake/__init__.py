"""tiltrotor_drake: a Drake toolkit for a tilt-rotor UAV carrying a cable-suspended load.

The package is layered by capability (each layer imports only the ones below it; the
contracts are checked by import-linter, see ``pyproject.toml``)::

    cli, bench            entry points
    experiments/          scenarios (YAML schema), simulate, metrics, plotting, reproduce, sweep
    systems/              Drake LeafSystems and the one closed-loop builder
    control/  sensing/    plain math: error model, LMI, MPCs, LQR | sensor models, estimators, link
    model/                parameters, dynamics, equilibrium, trajectories, vehicle description

The names below are the public API; deeper paths are stable too.
"""

from tiltrotor_drake import _numba_cache  # noqa: F401 — first: keys numba's cache on every kernel file
from tiltrotor_drake.control.design import NominalDesign
from tiltrotor_drake.experiments.scenarios import Scenario, chapter5_scenario, load_scenario, scenario_from_dict
from tiltrotor_drake.experiments.simulate import Results, run_scenario
from tiltrotor_drake.model.equilibrium import Equilibrium, hover_equilibrium, reference_input, reference_state
from tiltrotor_drake.model.params import COORDINATE_NAMES, INPUT_NAMES, STATE_NAMES, TiltrotorParams
from tiltrotor_drake.systems.closed_loop import ClosedLoop, MakeClosedLoopDiagram
from tiltrotor_drake.systems.multibody import TiltrotorMultibodyPlant
from tiltrotor_drake.systems.plant import TiltrotorPlant, TiltrotorPlant_

__all__ = [
    "COORDINATE_NAMES",
    "INPUT_NAMES",
    "STATE_NAMES",
    "ClosedLoop",
    "Equilibrium",
    "MakeClosedLoopDiagram",
    "NominalDesign",
    "Results",
    "Scenario",
    "TiltrotorMultibodyPlant",
    "TiltrotorParams",
    "TiltrotorPlant",
    "TiltrotorPlant_",
    "chapter5_scenario",
    "hover_equilibrium",
    "load_scenario",
    "reference_input",
    "reference_state",
    "run_scenario",
    "scenario_from_dict",
]
