"""The ``plant`` and ``actuators`` blocks: the simulated model, its integrator, the actuator limits."""

from dataclasses import dataclass

from tiltrotor_drake.experiments.schema import NONNEGATIVE, POSITIVE, between, one_of, rules
from tiltrotor_drake.systems.closed_loop import PlantModel


@rules(model=one_of(PlantModel), fixed_step=POSITIVE, accuracy=between(0.0, 1.0, low_open=True, high_open=True),
       max_step=POSITIVE)
@dataclass
class PlantConfig:
    """The simulated plant: ``model`` is ``euler_lagrange`` (default) or ``multibody`` (the SDF twin).

    ``integrator``: Drake's integration scheme (``runge_kutta3``, ``runge_kutta2``,
    ``runge_kutta5``, …). ``fixed_step`` [s]: run it with this fixed step, which must divide
    the controller's sample time; ``null``: error-controlled at ``accuracy``, steps ≤
    ``max_step`` [s]. The default RK3 at 1e-3 stays within 6.5e-7 m of RK3 at 1e-6 on the
    100 s Chapter 5 runs with 28 % fewer derivatives than at 1e-4; a fixed step needs
    t_s/2 (RK3) or RK5 at t_s for 1e-6 m, i.e. more derivatives (docs/benchmarks.md).
    """

    model: str = "euler_lagrange"
    integrator: str = "runge_kutta3"
    fixed_step: float | None = None
    accuracy: float = 1e-3
    max_step: float = 0.1


@rules(thrust_min=NONNEGATIVE, thrust_max=POSITIVE, torque_max=POSITIVE)
@dataclass
class ActuatorLimits:
    """Actuator limits (Section 4.3.4): thrust_min, thrust_max [N] of each rotor, torque_max [N·m] of each
    servo. They are the MPC's input bounds u_min, u_max and, with ``enabled``, the saturation between the
    controller and the plant."""

    thrust_min: float = 0.0
    thrust_max: float = 17.0
    torque_max: float = 2.0
    enabled: bool = True

