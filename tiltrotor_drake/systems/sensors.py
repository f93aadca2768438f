"""Sensors as Drake systems: each samples the plant state at its own rate with its own noise seed.

The measurement models are in :mod:`tiltrotor_drake.sensing.sensors`; this module only samples
them. A sampled sensor keeps its last sample in discrete state, updated by a periodic
event at 1/rate_hz (offset 0) and exposed with ``DeclareStateOutputPort``: a zero-order
hold. The noise of sample k is drawn from a generator seeded with (seed, sensor, k),
and k is the sample time times the rate, so a run is reproducible and a Context can be
reset or cloned freely: nothing random lives on ``self``. A sensor whose rate is
infinite is continuous: a direct-feedthrough reading taken whenever it is evaluated.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from tiltrotor_drake.model import dynamics
from tiltrotor_drake.sensing.sensors import (
    CameraModel,
    EncoderModel,
    ImuModel,
    MotionCaptureModel,
    SensorModel,
    SonarModel,
    continuous_sample,
    next_sample,
    output_size,
    sample_generator,
)


class SampledSensor(LeafSystem):
    """One sensor of :mod:`tiltrotor_drake.sensing.sensors` sampled at ``model.rate_hz``.

    Inputs
    ------
    state : 20
        True plant state (2.53) [m, rad, m/s, rad/s].

    Outputs
    -------
    measurement : size + rate channels + 1
        The last sample: channels, derivative channels (layouts in
        :mod:`tiltrotor_drake.sensing.sensors`), then the sample index k (t_k = k / rate_hz);
        −1 for a continuous sensor.

    State
    -----
    Discrete (sampled sensors only): the output vector, initialized with sample 0 by an
    initialization event, then updated every 1/rate_hz s.

    Parameters
    ----------
    model : the sensor model (rate [Hz] and noise). seed : noise seed (int); the
    constant biases of the model are drawn from it once, at construction.
    """

    def __init__(self, model: SensorModel, seed: int = 0) -> None:
        super().__init__()
        self.model = model
        self.seed = int(seed)
        self.bias = model.biases(self.seed)
        self.continuous = math.isinf(model.rate_hz)
        self._n = output_size(model)
        self._state = self.DeclareVectorInputPort(name="state", size=dynamics.NX)
        if self.continuous:
            self._output = self.DeclareVectorOutputPort(name="measurement", size=self._n, calc=self._calc_continuous)
        else:
            self.period = 1.0 / model.rate_hz
            initial = np.zeros(self._n)
            initial[-1] = -3.0  # "no sample yet"
            self._index = self.DeclareDiscreteState(BasicVector(initial))
            self.DeclareInitializationDiscreteUpdateEvent(update=self._update)
            self.DeclarePeriodicDiscreteUpdateEvent(period_sec=self.period, offset_sec=0.0, update=self._update)
            self._output = self.DeclareStateOutputPort("measurement", self._index)

    def get_state_input_port(self):
        return self._state

    def get_measurement_output_port(self):
        return self._output

    def sample_index(self, time: float) -> int:
        """k of the sample taken at ``time`` [s]."""
        return int(round(time * self.model.rate_hz))

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        k = self.sample_index(context.get_time())
        previous = context.get_discrete_state(self._index).get_value()
        if previous[-1] == k:  # already sampled at this instant (initialization, then t = 0)
            return
        x = self._state.Eval(context)
        last = None if previous[-1] < 0 else previous[:-1]
        y = next_sample(self.model, x, last, sample_generator(self.seed, self.model.kind, k), self.bias)
        discrete_state.get_mutable_vector(self._index).SetFromVector(np.append(y, float(k)))

    def _calc_continuous(self, context: Context, output: BasicVector) -> None:
        x = self._state.Eval(context)
        rng = sample_generator(self.seed, self.model.kind, int(round(context.get_time() * 1e6)))
        output.SetFromVector(np.append(continuous_sample(self.model, x, rng, self.bias), -1.0))


class ImuSensor(SampledSensor):
    """IMU: attitude solution and gyro with noise and a constant bias (Section 6.3.1.1).

    Outputs ``measurement`` (7): φ, θ, ψ [rad], ω_B [rad/s], k. See :class:`SampledSensor`
    for the ports and state; parameters in :class:`~tiltrotor_drake.sensing.sensors.ImuModel`.
    """

    def __init__(self, model: ImuModel | None = None, seed: int = 0) -> None:
        super().__init__(model if model is not None else ImuModel(), seed)


class SonarSensor(SampledSensor):
    """Altitude sonar. Outputs ``measurement`` (3): z [m], ż (finite difference) [m/s], k.

    Parameters in :class:`~tiltrotor_drake.sensing.sensors.SonarModel`.
    """

    def __init__(self, model: SonarModel | None = None, seed: int = 0) -> None:
        super().__init__(model if model is not None else SonarModel(), seed)


class MotionCaptureSensor(SampledSensor):
    """Motion-capture position. Outputs ``measurement`` (7): x, y, z [m], finite-difference velocity [m/s], k.

    Parameters in :class:`~tiltrotor_drake.sensing.sensors.MotionCaptureModel`.
    """

    def __init__(self, model: MotionCaptureModel | None = None, seed: int = 0) -> None:
        super().__init__(model if model is not None else MotionCaptureModel(), seed)


class EncoderSensor(SampledSensor):
    """Servo encoders every 12 ms. Outputs ``measurement`` (5): α_r, α_l [rad], low-passed α̇ [rad/s], k.

    Parameters in :class:`~tiltrotor_drake.sensing.sensors.EncoderModel` (5 Hz low-pass, Section 6.3.1.3).
    """

    def __init__(self, model: EncoderModel | None = None, seed: int = 0) -> None:
        super().__init__(model if model is not None else EncoderModel(), seed)


class CameraSensor(SampledSensor):
    """Load camera. Outputs ``measurement`` (5): γ₁, γ₂ [rad] from pixel centroids, frame-difference rates, k.

    Parameters in :class:`~tiltrotor_drake.sensing.sensors.CameraModel` (Section 6.4.3.2).
    """

    def __init__(self, model: CameraModel | None = None, seed: int = 0) -> None:
        super().__init__(model if model is not None else CameraModel(), seed)
