"""tiltrotor_drake: a Drake toolkit for a tilt-rotor UAV carrying a cable-suspended load.

The math (parameters, dynamics, equilibrium, trajectories, linear models, controllers)
lives in plain modules; the Drake systems that wire it into diagrams live in
:mod:`tiltrotor_drake.systems`.
"""

from tiltrotor_drake.equilibrium import Equilibrium, hover_equilibrium, reference_input, reference_state
from tiltrotor_drake.params import COORDINATE_NAMES, INPUT_NAMES, STATE_NAMES, TiltrotorParams
from tiltrotor_drake.systems.multibody import TiltrotorMultibodyPlant
from tiltrotor_drake.systems.plant import TiltrotorPlant, TiltrotorPlant_

__all__ = [
    "COORDINATE_NAMES",
    "INPUT_NAMES",
    "STATE_NAMES",
    "Equilibrium",
    "TiltrotorMultibodyPlant",
    "TiltrotorParams",
    "TiltrotorPlant",
    "TiltrotorPlant_",
    "hover_equilibrium",
    "reference_input",
    "reference_state",
]
