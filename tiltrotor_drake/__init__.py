"""tiltrotor_drake: a Drake toolkit for a tilt-rotor UAV carrying a cable-suspended load.

The package is layered by capability (each layer imports only the ones below it; the
contracts are checked by import-linter, see ``pyproject.toml``)::

    cli, bench            entry points
    experiments/          scenarios (YAML schema), simulate, metrics, plotting, reproduce, sweep
    systems/              Drake LeafSystems and the one closed-loop builder
    control/  sensing/    plain math: error model, LMI, MPCs, LQR | sensor models, estimators, link
    model/                parameters, dynamics, equilibrium, trajectories, vehicle description

The names below are the public API (imported on first use); deeper paths are stable too.
"""

from typing import TYPE_CHECKING

from tiltrotor_drake import _numba_cache  # noqa: F401 — first: keys numba's cache on every kernel file

#: public name → the module that defines it. They are imported on first use (PEP 562): importing a
#: submodule (``tiltrotor_drake.cli``, ``tiltrotor_drake.experiments.workers``) does not import Drake.
_PUBLIC = {
    "NominalDesign": "tiltrotor_drake.control.design",
    "Scenario": "tiltrotor_drake.experiments.scenarios",
    "chapter5_scenario": "tiltrotor_drake.experiments.scenarios",
    "load_scenario": "tiltrotor_drake.experiments.scenarios",
    "scenario_from_dict": "tiltrotor_drake.experiments.scenarios",
    "Results": "tiltrotor_drake.experiments.simulate",
    "run_scenario": "tiltrotor_drake.experiments.simulate",
    "Equilibrium": "tiltrotor_drake.model.equilibrium",
    "hover_equilibrium": "tiltrotor_drake.model.equilibrium",
    "reference_input": "tiltrotor_drake.model.equilibrium",
    "reference_state": "tiltrotor_drake.model.equilibrium",
    "COORDINATE_NAMES": "tiltrotor_drake.model.params",
    "INPUT_NAMES": "tiltrotor_drake.model.params",
    "STATE_NAMES": "tiltrotor_drake.model.params",
    "TiltrotorParams": "tiltrotor_drake.model.params",
    "ClosedLoop": "tiltrotor_drake.systems.closed_loop",
    "MakeClosedLoopDiagram": "tiltrotor_drake.systems.closed_loop",
    "TiltrotorMultibodyPlant": "tiltrotor_drake.systems.multibody",
    "TiltrotorPlant": "tiltrotor_drake.systems.plant",
    "TiltrotorPlant_": "tiltrotor_drake.systems.plant",
}

if TYPE_CHECKING:
    from tiltrotor_drake.control.design import NominalDesign
    from tiltrotor_drake.experiments.scenarios import Scenario, chapter5_scenario, load_scenario, scenario_from_dict
    from tiltrotor_drake.experiments.simulate import Results, run_scenario
    from tiltrotor_drake.model.equilibrium import Equilibrium, hover_equilibrium, reference_input, reference_state
    from tiltrotor_drake.model.params import COORDINATE_NAMES, INPUT_NAMES, STATE_NAMES, TiltrotorParams
    from tiltrotor_drake.systems.closed_loop import ClosedLoop, MakeClosedLoopDiagram
    from tiltrotor_drake.systems.multibody import TiltrotorMultibodyPlant
    from tiltrotor_drake.systems.plant import TiltrotorPlant, TiltrotorPlant_


def __getattr__(name: str):
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'tiltrotor_drake' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # once: later lookups do not come here
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_PUBLIC))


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
