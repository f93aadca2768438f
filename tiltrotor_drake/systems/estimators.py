"""The onboard state estimator as a Drake system (math in :mod:`tiltrotor_drake.sensing.estimation`).

Its output is what the controllers take on their ``state`` input when the scenario
has sensors: the 20-state estimate (2.53) assembled from the attitude filter, the
translational filter, the load-angle Kalman filter and the servo encoders.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from tiltrotor_drake.model import dynamics
from tiltrotor_drake.sensing.estimation import Measurements, StateEstimator

#: Sizes of the sensor inputs (layouts in :mod:`tiltrotor_drake.sensing.sensors`, sample index last).
SENSOR_INPUTS: dict[str, int] = {"imu": 7, "sonar": 3, "position": 7, "encoders": 5, "camera": 5}


class StateEstimatorSystem(LeafSystem):
    """The full-state estimator, updated every ``estimator.settings.period`` s.

    Inputs
    ------
    imu : 7, sonar : 3, position : 7, encoders : 5, camera : 5
        The sensors' ``measurement`` outputs (layouts in :mod:`tiltrotor_drake.sensing.sensors`).
    control : 4
        The commanded input u (f_r, f_l [N], τ_r, τ_l [N·m]) that drives the load model.

    Outputs
    -------
    state_estimate : 20
        x̂ (2.53) [m, rad, m/s, rad/s]. Direct feedthrough: at an update instant it
        already includes that update (the filters' step is a deterministic function of
        the memory and the inputs), so a controller sampled at the same instant reads
        the estimate of that instant.

    State
    -----
    Discrete (:data:`~tiltrotor_drake.sensing.estimation.MEMORY_SIZE`): the estimator memory —
    tick index, initialized flag, the filters' means and covariances, the last sample
    index fused per sensor.

    Parameters
    ----------
    estimator : :class:`~tiltrotor_drake.sensing.estimation.StateEstimator` (its settings give the period).
    """

    def __init__(self, estimator: StateEstimator) -> None:
        super().__init__()
        self.estimator = estimator
        self.period = estimator.settings.period
        self._inputs = {name: self.DeclareVectorInputPort(name=name, size=n) for name, n in SENSOR_INPUTS.items()}
        self._control = self.DeclareVectorInputPort(name="control", size=dynamics.NU)
        self._index = self.DeclareDiscreteState(BasicVector(estimator.initial_memory()))
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=self.period, offset_sec=0.0, update=self._update)
        self._output = self.DeclareVectorOutputPort(name="state_estimate", size=dynamics.NX, calc=self._calc_estimate)

    def get_state_estimate_output_port(self):
        return self._output

    def _measurements(self, context: Context) -> Measurements:
        return Measurements(**{name: port.Eval(context) for name, port in self._inputs.items()})

    def _due(self, memory: np.ndarray, time: float) -> bool:
        return StateEstimator.tick(memory) * self.period <= time + 1e-9

    def _current(self, context: Context) -> tuple[np.ndarray, Measurements]:
        memory = context.get_discrete_state(self._index).get_value()
        meas = self._measurements(context)
        if self._due(memory, context.get_time()):
            memory = self.estimator.step(memory, meas, self._control.Eval(context), context.get_time())
        return memory, meas

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        memory, _ = self._current(context)
        discrete_state.get_mutable_vector(self._index).SetFromVector(memory)

    def _calc_estimate(self, context: Context, output: BasicVector) -> None:
        memory, _ = self._current(context)
        output.SetFromVector(self.estimator.estimate(memory))
