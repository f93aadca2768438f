"""Sampled controllers as Drake systems (the LQR baseline; MPCs live in ``mpc_controller.py``).

Every controller here has inputs ``state`` (20) and ``reference`` (27, layout in
:mod:`tiltrotor_drake.systems.reference`) and output ``control`` (4), held between samples:
the control is a discrete state updated by a periodic event every t_s and exposed with
``DeclareStateOutputPort`` (a zero-order hold).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from tiltrotor_drake.control import fast_heading, heading
from tiltrotor_drake.control.linearization import INTEGRATED_STATES
from tiltrotor_drake.control.lqr import GainSchedule, LqrController
from tiltrotor_drake.model import dynamics
from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.systems.reference import REFERENCE_SIZE, split_reference

#: An empty horizon for fast_heading.prepare / finish (the LQR has none).
_NO_HORIZON = np.empty((0, 20))


class LqrControllerSystem(LeafSystem):
    """The discrete LQR baseline with integral action (Section 4.3), sampled every t_s.

    At each sample k (t = k·t_s): x̃ = x_s − x_sr, x̃_a = [x̃; ξ(k)], u(k) = u_r − K(a)·x̃_a,
    then ξ(k+1) = ξ(k) + t_s·C·x̃ (forward Euler of (2.64)). u is held until the next sample.
    x̃ is the error to the governed reference (:class:`~tiltrotor_drake.control.heading.ReferenceGovernor`,
    the true reference while the error is inside its bounds) in the frame of its heading ψ_r
    (angle errors wrapped), and ξ, kept in the world frame, and a_r are rotated into it: the
    hover gain of ψ = 0 then holds at any heading (:mod:`tiltrotor_drake.control.heading`).

    Inputs
    ------
    state : 20
        Measured plant state x_s (2.53) [m, rad, m/s, rad/s].
    reference : 27
        [x_sr; u_r; (ẍ_r, ÿ_r, z̈_r)] from :class:`~tiltrotor_drake.systems.reference.ReferenceSource`.

    Outputs
    -------
    control : 4
        u = (f_r, f_l [N], τ_r, τ_l [N·m]), held between samples (not saturated: put a
        ``Saturation`` between the controller and the plant for actuator limits).
    integral : 4
        ξ = (∫x̃, ∫ỹ, ∫z̃ [m·s], ∫ψ̃ [rad·s]).

    State
    -----
    Discrete group 0 ``integral`` (4): ξ, initially 0.
    Discrete group 1 ``control`` (4): the held u, initially the hover input u*.
    Discrete group 2 ``governor`` (8): the governed reference's offset (0 while inside the bounds).

    Parameters
    ----------
    controller : :class:`~tiltrotor_drake.control.lqr.LqrController` (gain, sample time, schedule).
    governor : :class:`~tiltrotor_drake.control.heading.ReferenceGovernor` (default: no bounds).
    """

    #: Run the sample as one numba call when the gain is constant (the hover schedule); False: the Python path.
    use_sample_kernel: bool = True

    def __init__(self, controller: LqrController | None = None,
                 governor: heading.ReferenceGovernor | None = None) -> None:
        super().__init__()
        self.governor = governor if governor is not None else heading.ReferenceGovernor()
        self._governor_vector = fast_heading.governor_vector(self.governor)
        self.controller = controller if controller is not None else LqrController()
        if not isinstance(self.controller, LqrController):
            raise ValueError(f"controller must be an LqrController, got {type(self.controller).__name__}")
        self.sample_time = self.controller.settings.sample_time
        self._integrated = np.array(INTEGRATED_STATES)
        # A constant gain (the hover schedule) lets the whole sample be one numba call.
        self._constant_gain = None
        if self.use_sample_kernel and self.controller.settings.schedule is GainSchedule.HOVER:
            self._constant_gain = np.ascontiguousarray(self.controller.K_hover, dtype=float)
        self._out = np.zeros(16)
        self._state = self.DeclareVectorInputPort(name="state", size=dynamics.NX)
        self._reference = self.DeclareVectorInputPort(name="reference", size=REFERENCE_SIZE)
        u0 = hover_equilibrium(self.controller.params).u
        self._xi_index = self.DeclareDiscreteState(BasicVector(np.zeros(len(INTEGRATED_STATES))))
        self._u_index = self.DeclareDiscreteState(BasicVector(u0))
        self._governor_index = self.DeclareDiscreteState(heading.GOVERNOR_SIZE)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=self.sample_time, offset_sec=0.0, update=self._update)
        self._control = self.DeclareStateOutputPort("control", self._u_index)
        self._integral = self.DeclareStateOutputPort("integral", self._xi_index)

    def get_state_input_port(self):
        return self._state

    def get_reference_input_port(self):
        return self._reference

    def get_control_output_port(self):
        return self._control

    def _update(self, context, discrete_state) -> None:
        x = self._state.Eval(context)
        ref = self._reference.Eval(context)
        # Drake hands the update its discrete state preloaded with the context's: read there, one pybind call each.
        xi = discrete_state.get_value(self._xi_index)
        governor_state = discrete_state.get_value(self._governor_index)
        if self._constant_gain is not None:  # one numba call (control.fast_heading.lqr_sample); the path below is its reference
            out = self._out
            if not fast_heading.lqr_sample(x, ref, xi, governor_state, self._governor_vector, self._constant_gain,
                                           self._integrated, self.sample_time, out):
                raise RuntimeError(f"LqrControllerSystem: non-finite control at t = {context.get_time():.6g} s")
            discrete_state.set_value(self._xi_index, out[4:8])  # one pybind call per group
            discrete_state.set_value(self._u_index, out[0:4])
            discrete_state.set_value(self._governor_index, out[8:16])
            return
        x_r, u_r, acc = split_reference(ref)
        # The governed error and ξ in the heading frame of the governed reference, a_r rotated alike
        # (one fused kernel, control.fast_heading; the numpy reference is control.heading).
        x_aug, _, acc_h, governor, psi_r = fast_heading.prepare(
            x, x_r, xi, governor_state, self._governor_vector, _NO_HORIZON, acc.reshape(1, 3))
        u = u_r + self.controller.compute(x_aug, acc_h[0])
        if not np.all(np.isfinite(u)):
            raise RuntimeError(f"LqrControllerSystem: non-finite control at t = {context.get_time():.6g} s")
        xi_step = fast_heading.finish(x_aug[self._integrated], _NO_HORIZON, _NO_HORIZON, psi_r)[0]
        discrete_state.set_value(self._xi_index, xi + self.sample_time * xi_step)
        discrete_state.set_value(self._u_index, u)
        discrete_state.set_value(self._governor_index, governor)
